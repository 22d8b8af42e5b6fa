# Spreadsheet input (table_format.hpp) through the real executable: each dialect of
# tests/data/spreadsheet/ (make_spreadsheets.py) calibrates to the summary the documented
# file gives, or is refused with the documented message (file, line, the fix).

set(sheet_dir ${CMAKE_CURRENT_SOURCE_DIR}/data/spreadsheet)
set(sheet_work ${CMAKE_CURRENT_BINARY_DIR}/cli_spreadsheet)
set(field_data_dir ${CMAKE_CURRENT_SOURCE_DIR}/data/field)

# Lines that name the input or follow the solver's path (iterations, which of equal-cost
# attempts won) rather than the result.
set(sheet_drop_curves "curves from|^input |^wrote |stage 1 \\[|  family: |^joint fit of")
# Rounding apart: the solver's stopping figures and its iteration count from a start at the
# optimum to 1e-15 (0 or 1 step); the fit, its errors and the set-points are compared.
set(sheet_drop_field "points from|termination:|Levenberg-Marquardt iterations:")

function(same_summary name drop reference dialect)
  add_test(NAME cli.spreadsheet.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DREFERENCE=${reference}"
                   "-DDIALECT=${dialect}" "-DDROP=${drop}" "-DWORKDIR=${sheet_work}/${name}" ${ARGN}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_same_summary.cmake)
  set_tests_properties(cli.spreadsheet.${name} PROPERTIES LABELS cli)
endfunction()

# The paper's model: its fits are not exact, so the summary's figures do not hang on the
# last bit that a percent column's conversion moves (the linear model fits Brixius's
# curves exactly, to standard errors of rounding, 1e-15).
set(soils "--curves;${PROJECT_SOURCE_DIR}/data/soils.csv;--model;two_exponential;--out;@WORK@/reference.hpp")
function(same_curves name)
  same_summary(${name} "${sheet_drop_curves}" "${soils}"
               "--curves;${sheet_dir}/curves_${name}.csv;--model;two_exponential;--out;@WORK@/dialect.hpp;${ARGN}")
endfunction()
same_curves(semicolon)  # ';', decimal comma, CRLF, Slip [%], capitalised names
same_curves(tab)        # tabs, slip (-)
same_curves(excel)      # trailing empty cells, an empty row, a blank line
same_curves(renamed --columns curve=Soil,slip=Slip,kappa_prime=K --slip-unit percent)

set(field_vehicle "--vehicle;${field_data_dir}/vehicle.json")
same_summary(log_semicolon "${sheet_drop_field}" "field;--data;${field_data_dir}/log.csv;${field_vehicle}"
             "field;--data;${sheet_dir}/log_semicolon.csv;${field_vehicle}"
             "-DEXPECT_STDERR=note: .*log_semicolon.csv: columns not used: engine_rpm")
same_summary(points_semicolon "${sheet_drop_field}" "field;--data;${field_data_dir}/points.csv"
             "field;--data;${sheet_dir}/points_semicolon.csv")

function(bad_sheet name file regex)
  cli_case(spreadsheet.bad.${name} nonzero "${regex}" --curves ${sheet_dir}/${file}.csv --out @OUT@ ${ARGN})
endfunction()
bad_sheet(renamed_without_columns curves_renamed
          "curves_renamed.csv:1: header has an unknown column 'Soil': expected 'curve,slip,kappa_prime\\[,weight\\]' .*--columns NAME=soil")
bad_sheet(percent_without_unit curves_renamed
          "curves_renamed.csv:3: slip 1.0204081632653061 is outside \\[0, 1\\]: it looks like percent; write the header 'slip \\[%\\]' or pass --slip-unit percent"
          --columns curve=soil,slip=Slip,kappa_prime=K)
bad_sheet(two_slips curves_two_slips "curves_two_slips.csv:1: header has two columns for 'slip': 'slip' and 'Slip \\[%\\]'; keep one")
bad_sheet(unknown_unit curves_bad_unit
          "curves_bad_unit.csv:1: column 'slip \\[mm\\]' has the unit \\[mm\\]; it takes \\[-\\], \\[1\\], \\[fraction\\], \\[%\\], \\[percent\\]")
bad_sheet(unit_conflict curves_semicolon
          "curves_semicolon.csv:1: the header says 'Slip \\[%\\]' and --slip-unit says fraction: drop one of them" --slip-unit fraction)
bad_sheet(percent_of_fractions curves_excel
          "curves_excel.csv:1: slip is read as percent, but no slip is above 1 %: the slips look like fractions; drop --slip-unit percent"
          --slip-unit percent)
bad_sheet(columns_not_a_column curves_tab "curves_tab.csv:1: --columns names 'foo', which is not a column of this file" --columns foo=bar)
bad_sheet(columns_renamed_away curves_tab
          "curves_tab.csv:1: header has the column 'slip \\(-\\)', and --columns slip=Schlupf names another for it" --columns slip=Schlupf)
cli_case(spreadsheet.bad.columns_syntax 2 "^calibrate: error: --columns: 'curve' is not NAME=COLUMN"
         --curves ${sheet_dir}/curves_tab.csv --out @OUT@ --columns curve)
cli_case(spreadsheet.bad.slip_unit_value 2 "--slip-unit: percents not in"
         --curves ${sheet_dir}/curves_tab.csv --out @OUT@ --slip-unit percents)

function(bad_log name regex)
  cli_case(spreadsheet.bad.${name} nonzero "${regex}" field --data ${sheet_dir}/${name}.csv ${field_vehicle}
           --report @WORK@/report.json)
endfunction()
bad_log(log_rpm "log_rpm.csv:1: in 289 of 289 moving samples v / \\(omega r0\\) is 0.105 times .*the wheel speeds look like rpm; write the headers 'omega_rl \\[rpm\\]'")
bad_log(log_kmh "log_kmh.csv:1: in 294 of 294 moving samples v / \\(omega r0\\) is 3.6 times .*the travel speed looks like km/h; write the header 'speed \\[km/h\\]'")
bad_log(log_ms "log_ms.csv:1: the log's time step is 10 s, .*the time looks like milliseconds; write the header 'time \\[ms\\]'")
cli_case(spreadsheet.bad.log_slip_unit nonzero "log_semicolon.csv:1: a sensor log has no slip column: --slip-unit is for points files"
         field --data ${sheet_dir}/log_semicolon.csv ${field_vehicle} --slip-unit percent)
