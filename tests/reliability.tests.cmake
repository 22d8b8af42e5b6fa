# What a hostile or careless user can do to the files of a run, through the
# real executable: tests/reliability.sh, one CTest per case, named after what it protects.

find_program(TRACTION_BASH bash)
find_program(TRACTION_GNUPLOT gnuplot)
if(TRACTION_BASH AND TRACTION_GNUPLOT)
  foreach(case IN ITEMS
          planted_links_are_never_followed
          stale_temporaries_of_killed_runs_are_removed
          output_that_is_an_input_is_refused
          special_outputs_are_never_replaced
          symlinked_output_is_written_through
          failed_run_writes_nothing
          refused_calibration_writes_diagnostics_never_the_header
          runs_sharing_a_plots_directory_both_succeed
          hostile_names_reach_gnuplot_as_plain_strings
          inputs_are_read_with_limits
          labels_are_refused_unless_plain
          numbers_and_options_that_would_mislead_are_refused
          field_weights_and_sampling_that_would_mislead_are_refused
          field_fits_that_would_mislead_are_refused
          scenario_work_is_bounded
          links_of_other_users_are_not_followed
          descriptors_are_written_not_replaced
          every_input_is_registered
          concurrent_appends_keep_every_curve
          failed_device_write_replaces_nothing
          nul_bytes_and_lone_crs_are_refused
          failed_writes_to_stdout_fail
          figures_are_complete_or_not_written
          bidi_file_names_do_not_reach_the_header
          json_inputs_are_bounded
          smaller_promises_hold
          every_figure_is_checked_before_the_work)
    add_test(NAME reliability.${case}
             COMMAND ${TRACTION_BASH} ${CMAKE_CURRENT_SOURCE_DIR}/reliability.sh $<TARGET_FILE:calibrate>
                     ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/reliability/${case} ${case})
    set_tests_properties(reliability.${case} PROPERTIES LABELS "cli;reliability" TIMEOUT 120)
  endforeach()
endif()
