# `calibrate --curves` through the real executable: the main job, its determinism, and
# every kind of bad input (message with file, line and problem; exit 1; the existing
# header untouched).

set(curves_dir ${CMAKE_CURRENT_SOURCE_DIR}/data/curves)
set(cli_work ${CMAKE_CURRENT_BINARY_DIR}/cli)

function(cli_case name expect_exit stderr_regex)
  add_test(NAME cli.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${ARGN}"
                   -DEXPECT_EXIT=${expect_exit} "-DEXPECT_STDERR=${stderr_regex}"
                   -DWORKDIR=${cli_work}/${name} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
  set_tests_properties(cli.${name} PROPERTIES LABELS cli)
endfunction()

function(bad_curves name regex)
  cli_case(bad_curves.${name} nonzero "${regex}"
           --curves ${curves_dir}/${name}.csv --out @OUT@ --report @WORK@/report.json)
endfunction()

# Data no valid family can follow: refused with the reason, the header untouched, and
# the diagnostics written (a report that says "ok": false, and the fit figures).
function(refused_curves name regex)
  add_test(NAME cli.refused_curves.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate>
                   "-DARGS=--curves;${curves_dir}/${name}.csv;--out;@OUT@;--report;@WORK@/report.json;--plots;@WORK@/plots"
                   -DEXPECT_EXIT=nonzero "-DEXPECT_STDERR=${regex}"
                   "-DEXPECT_FILES=report.json;plots/fits.png;plots/fits.csv"
                   "-DEXPECT_FILE_REGEX=report.json;\"ok\": false.*\"refusal\""
                   -DWORKDIR=${cli_work}/refused_${name} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
  set_tests_properties(cli.refused_curves.${name} PROPERTIES LABELS cli)
endfunction()

bad_curves(empty "empty.csv: the file is empty")
bad_curves(no_header "no_header.csv: the file is empty: expected the header row")
bad_curves(header_missing_row "header_missing_row.csv:1: header has an unknown column 'a'")
bad_curves(wrong_header "wrong_header.csv:1: header has an unknown column 'kappa'")
bad_curves(non_numeric "non_numeric.csv:7: '0.3x' in column 'slip' is not a number")
bad_curves(nan_value "nan_value.csv:7: 'nan' in column 'kappa_prime' is not a finite number")
bad_curves(inf_value "inf_value.csv:7: 'inf' in column 'slip' is not a finite number")
bad_curves(percent_slip "percent_slip.csv:3: slip 5 is outside \\[0, 1\\]: it looks like percent")
bad_curves(kappa_percent "kappa_percent.csv:3: kappa_prime .* it looks like percent; write the header .kappa_prime \\[%\\]")
bad_curves(two_curves "two_curves.csv: 2 curve\\(s\\) found; the quadratic regressions need at least 3")
bad_curves(too_few_points "too_few_points.csv:22: curve 'c' has 4 points")
bad_curves(repeated_slip "repeated_slip.csv:12: curve 'a' repeats slip 0.1 \\(first at line 4\\)")
refused_curves(same_kappa_at_s1 "same_kappa_at_s1.csv: curves 'a' \\(line 2\\) and 'b' \\(line 12\\) hold the same curve")
bad_curves(label_quote "label_quote.csv:2: a quote opens a cell that is not closed on this line")
bad_curves(label_comment "label_comment.csv:2: curve label has a comment delimiter")
bad_curves(label_newline "label_newline.csv:2: a quote opens a cell that is not closed")
bad_curves(extra_cell "extra_cell.csv:12: too many cells")
refused_curves(crossing_family "crossing_family.csv: curves 'fast' \\(line 2\\) and 'mid' \\(line 42\\) cross: .* 2 pairs cross .*; removing 'fast' leaves none")
cli_case(bad_curves.missing_file nonzero "(does not exist|not found|cannot open)"
         --curves ${curves_dir}/no_such_file.csv --out @OUT@)
cli_case(bad_out_dir nonzero "no_such_dir/x.hpp: directory .* does not exist"
         --curves ${PROJECT_SOURCE_DIR}/data/soils.csv --out @WORK@/no_such_dir/x.hpp)

# --timings names every phase with its CPU and wall seconds, in the order they run, and the total.
add_test(NAME calibrate_timings_name_each_phase
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate>
                 "-DARGS=--curves;${PROJECT_SOURCE_DIR}/data/soils.csv;--out;@OUT@;-q;--timings"
                 -DEXPECT_EXIT=0
                 "-DEXPECT_STDERR=reading [^\n]*soils.csv +[0-9.]+ / +[0-9.]+\n  two_exponential: stage 1 .*two_exponential: joint family .*two_exponential: family covariance .*two_exponential_linear: stage 1 .*two_exponential_linear: family covariance .*outputs written, summary +[0-9.]+ / +[0-9.]+\n  total +[0-9.]+ / +[0-9.]+\n$"
                 -DWORKDIR=${cli_work}/timings -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
set_tests_properties(calibrate_timings_name_each_phase PROPERTIES LABELS cli)

# The main job writes a header identical to the committed one.
add_test(NAME cli.calibrate_reproduces_committed_header
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate>
                 -DSOURCE=${PROJECT_SOURCE_DIR} -DWORKDIR=${cli_work}/reproduce
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_reproduce.cmake)
set_tests_properties(cli.calibrate_reproduces_committed_header PROPERTIES LABELS cli)

# Every output records what made it.
add_test(NAME cli.outputs_record_their_provenance
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> -DSOURCE=${PROJECT_SOURCE_DIR}
                 -DVERSION=${PROJECT_VERSION} -DWORKDIR=${cli_work}/provenance
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_provenance.cmake)
set_tests_properties(cli.outputs_record_their_provenance PROPERTIES LABELS cli)

# The reference data is what `calibrate reference` prints.
add_test(NAME cli.reference_reproduces_soils_csv
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> -DSOURCE=${PROJECT_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_reference.cmake)
cli_case(reference_bad_bn 2 "mobility number -3 is not a positive number" reference --bn 7,-3)

# The generated header compiles on its own, strictly.
add_test(NAME generated_header_compiles_standalone
         COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -Wall -Wextra -Werror -pedantic -fsyntax-only
                 -x c++ ${PROJECT_SOURCE_DIR}/generated/traction_params.hpp)

# calibrate with a built-in table of another schema version (check_schema_change.cmake):
# calibrate_schema99 is calibrate's objects with the committed header, its schema version
# changed to 99 and a declaration added, as the built-in table.
set(schema_dir ${CMAKE_CURRENT_BINARY_DIR}/schema_change)
file(READ ${PROJECT_SOURCE_DIR}/generated/traction_params.hpp committed_header)
string(REGEX REPLACE "kSchemaVersion = [0-9]+;" "kSchemaVersion = 99;" other_header "${committed_header}")
string(REPLACE "inline constexpr int kCurveCount" "inline constexpr int kFutureField = 1;\ninline constexpr int kCurveCount"
               other_header "${other_header}")
if(NOT other_header MATCHES "kSchemaVersion = 99;" OR NOT other_header MATCHES "kFutureField")
  message(FATAL_ERROR "could not make a header of another schema from generated/traction_params.hpp")
endif()
file(MAKE_DIRECTORY ${schema_dir}/schema99)
file(WRITE ${schema_dir}/new_header.tmp "${other_header}")
file(COPY_FILE ${schema_dir}/new_header.tmp ${schema_dir}/schema99/traction_params.hpp ONLY_IF_DIFFERENT)
traction_calibrate_executable(calibrate_schema99 ${schema_dir}/schema99/traction_params.hpp)
add_test(NAME calib.schema_change_rebuild
         COMMAND ${CMAKE_COMMAND} -DCALIBRATE=$<TARGET_FILE:calibrate_schema99> -DOTHER=${schema_dir}/schema99
                 -DCXX=${CMAKE_CXX_COMPILER} -DSOURCE=${PROJECT_SOURCE_DIR} -DWORKDIR=${schema_dir}/run
                 -DPARAMS_DIR=${TRACTION_PARAMS_DIR}
                 "-DINCLUDES=$<JOIN:$<TARGET_PROPERTY:calibrate_cli,INCLUDE_DIRECTORIES>,|>|$<JOIN:$<TARGET_PROPERTY:traction_fit,INCLUDE_DIRECTORIES>,|>|$<JOIN:$<TARGET_PROPERTY:traction_calib,INCLUDE_DIRECTORIES>,|>|$<JOIN:$<TARGET_PROPERTY:traction_sim,INCLUDE_DIRECTORIES>,|>"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_schema_change.cmake)
set_tests_properties(calib.schema_change_rebuild PROPERTIES LABELS calib)

# --calibration against the compiled-in answer (check_calibration_file.cmake): the
# firmware-like program of the consumer tests, built here with the committed header.
add_executable(compiled_setpoint ${CMAKE_CURRENT_SOURCE_DIR}/consumer/firmware_consumer.cc)
target_link_libraries(compiled_setpoint PRIVATE traction::params traction_warnings)
add_test(NAME cli.calibration_file_matches_compiled_in
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> -DCOMPILED=$<TARGET_FILE:compiled_setpoint>
                 -DPROGRAM=${CMAKE_CURRENT_SOURCE_DIR}/consumer/firmware_consumer.cc -DCXX=${CMAKE_CXX_COMPILER}
                 -DSOURCE=${PROJECT_SOURCE_DIR} -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR}/calibration_file
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_calibration_file.cmake)
set_tests_properties(cli.calibration_file_matches_compiled_in PROPERTIES LABELS cli)

# The calibration's figures, written from the shipped curves and then
# checked for what each must show (check_figures.cmake).
add_test(NAME cli.calibration_plots
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate>
                 "-DARGS=--curves;${PROJECT_SOURCE_DIR}/data/soils.csv;--out;@OUT@;--plots;@WORK@/plots;-q"
                 -DEXPECT_EXIT=0 "-DEXPECT_FILES=plots/fits.png;plots/family.png;plots/parameters.png"
                 -DWORKDIR=${cli_work}/calibration_plots -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
set_tests_properties(cli.calibration_plots PROPERTIES LABELS cli FIXTURES_SETUP calibration_plots)
add_test(NAME cli.calibration_plots_written
         COMMAND ${CMAKE_COMMAND} -DFIGURES=${cli_work}/calibration_plots/plots
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_figures.cmake)
set_tests_properties(cli.calibration_plots_written PROPERTIES LABELS cli FIXTURES_REQUIRED calibration_plots)

# The same bytes whatever the number of threads (--jobs): the shipped curves, and curves
# of another source model with the linear model and random starts.
foreach(case IN ITEMS "soils|${PROJECT_SOURCE_DIR}/data/soils.csv|"
                      "wismer_luth_starts|${curves_dir}/wismer_luth.csv|--model,two_exponential_linear,--starts,4")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 file)
  list(GET parts 2 extra)
  add_test(NAME cli.jobs_give_the_same_bytes.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> -DCURVES=${file} -DWORKDIR=${cli_work}/jobs_${name}
                   "-DARGS=${extra}" -P ${CMAKE_CURRENT_SOURCE_DIR}/check_jobs.cmake)
  set_tests_properties(cli.jobs_give_the_same_bytes.${name} PROPERTIES LABELS cli)
endforeach()
