# --calibration FILE through the real executable: a report or a generated header as the
# family of setpoint, setpoint-plots, field --mode family and simulate; bad files named
# with file, line and problem (exit 1, nothing written). The comparison with the
# compiled-in answer is cli.calibration_file_matches_compiled_in (calib.tests.cmake).
set(calibration_data ${CMAKE_CURRENT_SOURCE_DIR}/data/calibration)
set(calibration_work ${CMAKE_CURRENT_BINARY_DIR}/cli_calibration)
set(committed_report ${PROJECT_SOURCE_DIR}/generated/traction_params.report.json)
set(setpoint_point --slip 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)

# Headers of another shape: the committed header with one change each.
file(READ ${PROJECT_SOURCE_DIR}/generated/traction_params.hpp committed_header)
set(bad_headers ${calibration_work}/bad)
function(bad_header name from to)
  string(REPLACE "${from}" "${to}" text "${committed_header}")
  if(text STREQUAL committed_header)
    message(FATAL_ERROR "bad_header(${name}): '${from}' is not in generated/traction_params.hpp")
  endif()
  file(WRITE ${bad_headers}/${name} "${text}")
endfunction()
bad_header(schema4.hpp "kSchemaVersion = 3;" "kSchemaVersion = 4;")
bad_header(unknown_declaration.hpp "inline constexpr double kSlipMax = 0.5;"
           "inline constexpr double kSlipMax = 0.5;\ninline constexpr double kSlipMin = 0.0;")
# The committed table has a d row: named as the paper's model, it is refused.
bad_header(model_mismatch.hpp "kModel[] = \"two_exponential_linear\";" "kModel[] = \"two_exponential\";")

function(bad_calibration name regex)
  cli_case(calibration.bad.${name} 1 "^calibrate: error: ${regex}"
           setpoint ${setpoint_point} --calibration ${ARGN})
endfunction()
bad_calibration(schema4.hpp "[^\n]*schema4\\.hpp:[0-9]+: the header is of schema version 4; this tool reads version 3"
                ${bad_headers}/schema4.hpp)
bad_calibration(unknown_declaration.hpp "[^\n]*unknown_declaration\\.hpp:[0-9]+: not a line of a generated traction_params\\.hpp \\(schema 3\\): expected '// kappa'"
                ${bad_headers}/unknown_declaration.hpp)
bad_calibration(model_mismatch.hpp "[^\n]*model_mismatch\\.hpp: the model two_exponential has no linear term"
                ${bad_headers}/model_mismatch.hpp)
bad_calibration(refused.json "[^\n]*refused\\.json: the report is of a calibration that was refused"
                ${calibration_data}/refused.json)
bad_calibration(not_json.json "[^\n]*not_json\\.json:4: not valid JSON" ${calibration_data}/not_json.json)
cli_case(calibration.bad.curves_file nonzero "soils\\.csv:1: not a line of a generated traction_params\\.hpp"
         setpoint ${setpoint_point} --calibration ${PROJECT_SOURCE_DIR}/data/soils.csv)
cli_case(calibration.bad.missing nonzero "no_such\\.json"
         setpoint ${setpoint_point} --calibration ${calibration_data}/no_such.json)

# A linear-model report and header of data/soils.csv, for the subcommands below.
set(linear ${calibration_work}/linear)
file(MAKE_DIRECTORY ${calibration_work})
add_test(NAME cli.calibration.linear_family
         COMMAND ${CMAKE_COMMAND} -E chdir ${PROJECT_SOURCE_DIR} $<TARGET_FILE:calibrate> --curves data/soils.csv
                 --model two_exponential_linear -q --out ${linear}.hpp --report ${linear}.json)
set_tests_properties(cli.calibration.linear_family PROPERTIES LABELS cli FIXTURES_SETUP linear_family)

function(linear_case name stdout_regex)
  add_test(NAME cli.calibration.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${ARGN}" -DEXPECT_EXIT=0
                   "-DEXPECT_STDOUT=${stdout_regex}" -DWORKDIR=${calibration_work}/${name}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
  set_tests_properties(cli.calibration.${name} PROPERTIES LABELS cli FIXTURES_REQUIRED linear_family)
endfunction()
linear_case(setpoint_linear_header "\"d\": 0\\.07.*\"setpoint\": 0\\.1722.*\"model\": \"two_exponential_linear\""
            setpoint ${setpoint_point} --calibration ${linear}.hpp)
# field: the family of --calibration, and the set-point table's strategies of --sigma.
linear_case(field_family_linear "in the family.*sigma 0\\.1 .*sigma 0\\.6 "
            field --data ${CMAKE_CURRENT_SOURCE_DIR}/data/field/points.csv --mode family --calibration ${linear}.json --sigma 0.1,0.6
            --report @WORK@/field.json)
linear_case(simulate_linear "the supervisor's family is .*linear\\.json.*set-point updates"
            simulate --scenario ${CMAKE_CURRENT_SOURCE_DIR}/data/sim/short.json --calibration ${linear}.json --out-dir @WORK@/out)
find_program(TRACTION_GNUPLOT gnuplot)
if(TRACTION_GNUPLOT)
  linear_case(setpoint_plots_linear "wrote"
              setpoint-plots --calibration ${linear}.json --map-sigma 0.5 --plots @WORK@/plots)
endif()

# The set-point's standard error (delta method) from a report's covariance; a header has
# none and says why.
function(uncertainty_case name stdout_regex)
  add_test(NAME cli.calibration.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${ARGN}" -DEXPECT_EXIT=0
                   "-DEXPECT_STDOUT=${stdout_regex}" -DWORKDIR=${calibration_work}/${name}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
  set_tests_properties(cli.calibration.${name} PROPERTIES LABELS cli)
endfunction()
uncertainty_case(setpoint_std_error_from_report
                 "\"uncertainty\": {[^}]*\"setpoint_std_error\": 1\\.7[0-9]*e-05[^}]*\"index_std_error\": 0\\.05[0-9]+"
                 setpoint ${setpoint_point} --calibration ${committed_report})
uncertainty_case(setpoint_std_error_none_for_header
                 "\"setpoint_std_error\": null[^}]*header holds no covariance"
                 setpoint ${setpoint_point} --calibration ${PROJECT_SOURCE_DIR}/generated/traction_params.hpp)
