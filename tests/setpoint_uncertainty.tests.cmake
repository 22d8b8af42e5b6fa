# `calibrate setpoint` with measurement standard errors of the operating point, against
# the spread of the set-points of drawn operating points, all answered by one
# `setpoint --points` (setpoint_uncertainty.sh).
set(setpoint_uncertainty_work ${CMAKE_CURRENT_BINARY_DIR}/setpoint_uncertainty)
file(MAKE_DIRECTORY ${setpoint_uncertainty_work})
add_test(NAME cli.setpoint_measurement_uncertainty_matches_draws
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/setpoint_uncertainty.sh $<TARGET_FILE:calibrate> 200
         WORKING_DIRECTORY ${setpoint_uncertainty_work})
set_tests_properties(cli.setpoint_measurement_uncertainty_matches_draws PROPERTIES LABELS cli TIMEOUT 120)

# `calibrate setpoint --points`: each row the single-point answer, bit for bit; bad files
# refused with FILE:LINE (setpoint_batch.sh).
set(setpoint_batch_work ${CMAKE_CURRENT_BINARY_DIR}/setpoint_batch)
file(MAKE_DIRECTORY ${setpoint_batch_work})
add_test(NAME setpoint_points_match_the_single_answers
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/setpoint_batch.sh $<TARGET_FILE:calibrate>
         WORKING_DIRECTORY ${setpoint_batch_work})
set_tests_properties(setpoint_points_match_the_single_answers PROPERTIES LABELS cli TIMEOUT 120)
