# `calibrate field` through the real executable: points and sensor logs fitted, the
# report's contents, family mode, robust losses, figures, appending to a curves file,
# and every kind of bad input (message with file, line and problem; exit 1; no report
# left behind). Data: tests/data/field/ (make_field_data.py writes points.csv, log.csv).

set(field_dir ${CMAKE_CURRENT_SOURCE_DIR}/data/field)
set(field_work ${CMAKE_CURRENT_BINARY_DIR}/cli_field)

function(field_check name)
  add_test(NAME cli.field.${name}
           COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> -DCASE=${name} -DDATA=${field_dir}
                   -DWORKDIR=${field_work}/${name} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_field.cmake)
  set_tests_properties(cli.field.${name} PROPERTIES LABELS cli)
endfunction()
field_check(points)
field_check(log)
field_check(family)
field_check(robust)
field_check(append)
find_program(TRACTION_GNUPLOT gnuplot)
if(TRACTION_GNUPLOT)
  field_check(plots)
endif()

function(bad_field name regex)
  cli_case(field.bad.${name} nonzero "${regex}" field --data ${field_dir}/${name}.csv
           --vehicle ${field_dir}/vehicle.json --report @WORK@/report.json ${ARGN})
endfunction()
bad_field(unsorted_time "unsorted_time.csv:5: time 0.02 is not after 0.03 \\(line 4\\)")
bad_field(repeated_time "repeated_time.csv:4: time 0.01 is not after 0.01 \\(line 3\\)")
bad_field(non_numeric "non_numeric.csv:3: '2.0x' in column 'speed' is not a number")
bad_field(missing_column "missing_column.csv:1: header has no column 'draft'")
bad_field(one_row "one_row.csv: 1 data row\\(s\\): a log needs at least two samples")
bad_field(nan_time "nan_time.csv:2: 'nan' in column 'time' is not a finite number")
bad_field(standstill "standstill.csv: 0 points; free mode needs at least 8 .*skipped: standstill 260")
bad_field(too_few_points "too_few_points.csv: 5 points; free mode needs at least 8")
bad_field(percent_slip "percent_slip.csv:3: slip 5 is outside \\[-1, 1\\]: it looks like percent")
bad_field(nan_point "nan_point.csv:3: 'nan' in column 'kappa' is not a finite number")
bad_field(wrong_header "wrong_header.csv:1: header has an unknown column 'kapa'")
bad_field(negative_weight "negative_weight.csv:3: weight -2 is not positive")
bad_field(empty "empty.csv: the file is empty")
cli_case(field.bad.log_without_vehicle nonzero "log.csv: a sensor log needs the vehicle parameters"
         field --data ${field_dir}/log.csv --report @WORK@/report.json)
foreach(vehicle syntax unknown_key no_mass overflow)
  set(regex_syntax "vehicle_syntax.json:3: not valid JSON")
  set(regex_unknown_key "vehicle_unknown_key.json: unknown key 'wheelbase' \\(known: ")
  set(regex_no_mass "vehicle_no_mass.json: key 'mass' is missing")
  set(regex_overflow "vehicle_overflow.json: not valid JSON \\(a number out of the range of double")
  cli_case(field.bad.vehicle_${vehicle} nonzero "${regex_${vehicle}}" field --data ${field_dir}/log.csv
           --vehicle ${field_dir}/vehicle_${vehicle}.json --report @WORK@/report.json)
endforeach()
cli_case(field.bad.label_without_append 2 "--label requires --append-to-curves"
         field --data ${field_dir}/points.csv --label x)
