# `calibrate eval` and `calibrate --start` through the real executable.

add_test(NAME cli.eval.matches_the_report
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate>
                 -DREPORT=${PROJECT_SOURCE_DIR}/generated/traction_params.report.json
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_eval.cmake)
set_tests_properties(cli.eval.matches_the_report PROPERTIES LABELS cli)
set(eval_report ${PROJECT_SOURCE_DIR}/generated/traction_params.report.json)

# A successful run whose stdout must match a regex.
function(cli_stdout name stdout_regex)
  add_test(NAME cli.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${ARGN}" -DEXPECT_EXIT=0
                   "-DEXPECT_STDOUT=${stdout_regex}" -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR}/cli/${name}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
  set_tests_properties(cli.${name} PROPERTIES LABELS cli)
endfunction()
# A family member at a fixed index has no standard error, and stderr says why (its
# spread over recalibrations is 7-10 x what the covariance gives: SetpointRefits*).
cli_stdout(eval.member "^slip,kappa_prime\n0,4\\.0349[0-9]*e-05\n0\\.1,0\\.38496[0-9]*\n$"
           eval --calibration ${eval_report} --k 12 --slip 0,0.1)
cli_case(eval.member_has_no_standard_error 0 "no standard error at a fixed index: the calibration places the reference curves' indices, so k = 12 is another soil"
         eval --calibration ${eval_report} --k 12 --slip 0,0.1)
cli_case(eval.header_has_no_curves 1 "holds no stored curves \\(a header\\): give --k" eval --curve Bn=7 --slip 0.1)
cli_case(eval.unknown_curve 1 "holds no curve 'X'; its curves: Bn=7, Bn=10" eval --calibration ${eval_report} --curve X --slip 0.1)
cli_case(eval.k_outside 1 "--k 30 is outside the family's curve indices \\[1, 25\\]" eval --calibration ${eval_report} --k 30 --slip 0.1)
cli_case(eval.needs_k_or_curve 2 "eval needs --k K or --curve LABEL" eval --slip 0.1)

set(start_soils --curves ${PROJECT_SOURCE_DIR}/data/soils.csv --model two_exponential --out @OUT@)
# Start values are one more start: on these curves the search's optimum of the paper's
# model stays.
cli_stdout(start.all_curves "Bn=7  +R\\^2 0\\.997361, adjusted R\\^2 0\\.997249.*family on all 350 points \\(14 parameters\\): R\\^2 0\\.9998"
           ${start_soils} --start b0=8,c0=0.6)
cli_stdout(start.one_curve "Bn=7  +R\\^2 0\\.997361" ${start_soils} --start Bn=7:b0=8 --start Bn=80:a0=0.85)
cli_case(start.unknown_curve nonzero "soils.csv: --start names the curve 'Bn=8', which the file does not have"
         ${start_soils} --start Bn=8:b0=8)
cli_case(start.negative 2 "--start 'b0=-1': '-1' is not a finite number >= 0" ${start_soils} --start b0=-1)
cli_case(start.unknown_name 2 "--start 'k=1': expected NAME=... with NAME one of a0" ${start_soils} --start k=1)
