# One command line: exit codes 0 success, 1 bad input or a failed fit,
# 2 usage; one error prefix "calibrate: error:"; a suggestion for a mistyped name;
# --version on every subcommand; -q where a subcommand prints more than its output;
# simulate writes only where --out-dir says; an option name means one kind of thing
# everywhere (--out FILE, --report FILE, --plots DIR, --out-dir DIR).
set(usage_point --slip 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)
cli_case(usage.mistyped_option 2 "^calibrate: error: .*--curve; did you mean --curves for --curve\\?"
         --curve ${PROJECT_SOURCE_DIR}/data/soils.csv)
cli_case(usage.mistyped_subcommand 2 "^calibrate: error: .*setpont; did you mean setpoint for setpont\\?" setpont)
cli_case(usage.mistyped_subcommand_option 2 "^calibrate: error: --slip is required; did you mean --slip for --slipp\\?"
         setpoint --slipp 0.12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)
cli_case(usage.invalid_value 2 "^calibrate: error: --sigma: 2 is not a number in \\[0, 1\\]" setpoint ${usage_point} --sigma 2)
cli_case(usage.no_curves 2 "^calibrate: error: --curves FILE is required")
cli_case(usage.simulate_without_out 2 "^calibrate: error: simulate needs --out-dir DIR" simulate)
# The old spellings of a directory, --out DIR, name the new one (exit 2) and write nothing.
cli_case(usage.simulate_old_out 2 "^calibrate: error: simulate writes its results with --out-dir DIR"
         simulate --scenario ${CMAKE_CURRENT_SOURCE_DIR}/data/sim/short.json --out @WORK@/o)
cli_case(usage.setpoint_plots_old_out 2 "^calibrate: error: setpoint-plots writes its figures with --plots DIR"
         setpoint-plots --out @WORK@/o)
cli_case(usage.old_out_without_value 2 "^calibrate: error: simulate writes its results with --out-dir DIR"
         simulate --out)
# usage_ok(NAME ARGS CHECK): a run of ARGS (a list) that exits 0 and passes CHECK, a
# -DEXPECT_STDOUT=... or -DEXPECT_FILE_REGEX=... of run_cli_case.cmake.
function(usage_ok name args check)
  add_test(NAME cli.usage.${name} COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${args}"
           -DEXPECT_EXIT=0 "${check}" -DWORKDIR=${cli_work}/${name} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
  set_tests_properties(cli.usage.${name} PROPERTIES LABELS cli)
endfunction()
foreach(sub setpoint setpoint-plots field simulate reference fit)
  usage_ok(version_${sub} "${sub};--version" "-DEXPECT_STDOUT=^calibrate ${PROJECT_VERSION} \\([^ ]+\\)\n$")
endforeach()
# Bad input is exit 1 with the same prefix, in every subcommand.
cli_case(usage.bad_input_main 1 "^calibrate: error: .*empty\\.csv: the file is empty"
         --curves ${CMAKE_CURRENT_SOURCE_DIR}/data/curves/empty.csv --out @OUT@)
cli_case(usage.bad_input_setpoint 1 "^calibrate: error: .*refused\\.json"
         setpoint ${usage_point} --calibration ${CMAKE_CURRENT_SOURCE_DIR}/data/calibration/refused.json)
cli_case(usage.bad_input_field 1 "^calibrate: error: .*empty\\.csv" field --data ${CMAKE_CURRENT_SOURCE_DIR}/data/field/empty.csv)
cli_case(usage.bad_input_simulate 1 "^calibrate: error: .*not_json\\.json"
         simulate --scenario ${CMAKE_CURRENT_SOURCE_DIR}/data/sim/not_json.json --out-dir @WORK@/out)
# -q: setpoint keeps its note on a percent-looking slip to itself; stderr stays empty.
cli_case(usage.quiet_setpoint 0 "^$" setpoint -q --slip 12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)
cli_case(usage.note_without_quiet 0 "slip 12 is above 1" setpoint --slip 12 --kappa 0.45 --rho-e 0.05 --rho-i 0.04)
# The main job as a subcommand: `calibrate fit` writes the committed header.
usage_ok(fit_subcommand_is_the_main_job "fit;--curves;${PROJECT_SOURCE_DIR}/data/soils.csv;--out;@WORK@/fit.hpp;-q"
         "-DEXPECT_FILE_REGEX=fit.hpp;regenerate with: calibrate --curves soils.csv --method joint --model auto\n.*kInputSha256\\[\\] = \"359ddf1d6c5a3bed")
cli_case(usage.fit_without_curves 2 "^calibrate: error: --curves FILE is required" fit)
# --rho-i means the same everywhere: optional, 0.04 unless given.
usage_ok(setpoint_rho_i_defaults_as_elsewhere "setpoint;--slip;0.12;--kappa;0.45;--rho-e;0.05"
         "-DEXPECT_STDOUT=\"rho_i\": 0.04[,\n]")
