# `calibrate setpoint` with measurement standard errors of the operating point, against
# the spread of the set-points of drawn operating points (setpoint_uncertainty.sh).
set(setpoint_uncertainty_work ${CMAKE_CURRENT_BINARY_DIR}/setpoint_uncertainty)
file(MAKE_DIRECTORY ${setpoint_uncertainty_work})
add_test(NAME cli.setpoint_measurement_uncertainty_matches_draws
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/setpoint_uncertainty.sh $<TARGET_FILE:calibrate> 200
         WORKING_DIRECTORY ${setpoint_uncertainty_work})
set_tests_properties(cli.setpoint_measurement_uncertainty_matches_draws PROPERTIES LABELS cli TIMEOUT 120)
