# The embedded runtime's build rules as tests: each header compiles on its own, every
# entry point compiles for float and double without exceptions and RTTI under -Werror,
# misuse fails to compile with the intended message (the firmware example's tests are in
# firmware.tests.cmake).

set(runtime_dir ${PROJECT_SOURCE_DIR}/runtime/include/traction/runtime)
set(runtime_compile_dir ${CMAKE_CURRENT_SOURCE_DIR}/compile)
set(runtime_out ${CMAKE_CURRENT_BINARY_DIR}/runtime_compile)
file(MAKE_DIRECTORY ${runtime_out})

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(runtime_strict -std=c++17 -O2 -fno-exceptions -fno-rtti -Wall -Wextra -Wpedantic -Wshadow
      -Wconversion -Wno-sign-conversion -Wdouble-promotion -Werror
      -I${PROJECT_SOURCE_DIR}/runtime/include)

  # Each header is self-contained (includes what it uses).
  file(GLOB runtime_headers CONFIGURE_DEPENDS ${runtime_dir}/*.hpp)
  foreach(header IN LISTS runtime_headers)
    get_filename_component(name ${header} NAME_WE)
    set(probe ${runtime_out}/include_${name}.cc)
    file(CONFIGURE OUTPUT ${probe} CONTENT "#include <traction/runtime/${name}.hpp>\n")
    add_test(NAME runtime.header.${name}
             COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} -I${PROJECT_SOURCE_DIR}/generated
                     -fsyntax-only ${probe})
    set_tests_properties(runtime.header.${name} PROPERTIES LABELS compile)
  endforeach()

  add_test(NAME runtime.compile.float_double_no_exceptions
           COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} -I${PROJECT_SOURCE_DIR}/generated
                   -c ${runtime_compile_dir}/runtime_embedded.cc -o ${runtime_out}/embedded.o)
  add_test(NAME runtime.compile.misuse_control
           COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} -I${PROJECT_SOURCE_DIR}/generated
                   -c ${runtime_compile_dir}/runtime_misuse.cc -o ${runtime_out}/misuse.o)
  set_tests_properties(runtime.compile.float_double_no_exceptions runtime.compile.misuse_control
                       PROPERTIES LABELS compile)

  # A test passes only if the compiler prints the intended static_assert message (a
  # typo that fails to compile for another reason does not count).
  function(runtime_compile_fail name regex)
    add_test(NAME runtime.compile_fail.${name}
             COMMAND ${CMAKE_CXX_COMPILER} ${runtime_strict} ${ARGN}
                     -fsyntax-only ${runtime_compile_dir}/runtime_misuse.cc)
    set_tests_properties(runtime.compile_fail.${name} PROPERTIES LABELS compile
                         PASS_REGULAR_EXPRESSION "${regex}")
  endfunction()
  set(generated_include -I${PROJECT_SOURCE_DIR}/generated)
  runtime_compile_fail(calibration_int "a Calibration holds real subparameters"
                       ${generated_include} -DMISUSE_INT_CALIBRATION)
  runtime_compile_fail(family_int "a (Family|Calibration) (is|holds)"
                       ${generated_include} -DMISUSE_INT_FAMILY)
  runtime_compile_fail(setpoint_int "optimal_setpoint works in float or double"
                       ${generated_include} -DMISUSE_INT_SETPOINT)
  runtime_compile_fail(supervisor_int "the supervisor works in float or double"
                       ${generated_include} -DMISUSE_INT_SUPERVISOR)
  runtime_compile_fail(schema_version "written for another schema version"
                       -I${runtime_compile_dir}/runtime_wrong_schema)
  runtime_compile_fail(fast_math "do not compile with -ffast-math"
                       ${generated_include} -ffast-math)
endif()


# `calibrate setpoint` and `calibrate setpoint-plots` through the real executable: an
# answer (UPD_CON 1 or 0) exits 0; only bad arguments exit non-zero.
if(TARGET calibrate)
  function(setpoint_cli_case name expect_exit stdout_regex stderr_regex)
    add_test(NAME cli.setpoint.${name}
             COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:calibrate> "-DARGS=${ARGN}"
                     -DEXPECT_EXIT=${expect_exit} "-DEXPECT_STDOUT=${stdout_regex}"
                     "-DEXPECT_STDERR=${stderr_regex}"
                     -DWORKDIR=${CMAKE_CURRENT_BINARY_DIR}/cli_setpoint/${name}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli_case.cmake)
    set_tests_properties(cli.setpoint.${name} PROPERTIES LABELS cli)
  endfunction()
  set(point --kappa 0.30 --rho-e 0.05 --rho-i 0.04)
  setpoint_cli_case(found 0
    "\"upd_con\": 1,.*\"status\": \"ok\".*\"index\": [0-9.]+,.*\"a0\":.*\"setpoint\": 0\\.[0-9]+,.*\"s0\": 0"
    "^$" setpoint --slip 0.12 ${point} --sigma 0.25)
  setpoint_cli_case(paper_methods_agree 0 "\"upd_con\": 1,.*\"method\": \"scan\".*\"method\": \"golden\""
    "^$" setpoint --slip 0.12 ${point} --lookup scan --search golden)
  # sigma 1 maximises kappa: on the built-in table (the linear model) its peak before s1,
  # ln(c0 b0 / d) / b0 = 0.46034788160248 for the curve this point finds, to within the
  # search's tolerance 1e-6 (the pattern holds 0.4603478 to 0.4603488).
  setpoint_cli_case(sigma_one_is_kappas_peak 0 "\"setpoint\": 0\\.460347[89][0-9]*,|\"setpoint\": 0\\.460348[0-8][0-9]*," "^$"
                    setpoint --slip 0.12 ${point} --sigma 1)
  setpoint_cli_case(nan_slip 0 "\"upd_con\": 0,.*\"status\": \"not_finite\".*\"index\": null.*\"setpoint\": null"
    "^$" setpoint --slip nan ${point})
  setpoint_cli_case(inf_kappa 0 "\"upd_con\": 0,.*\"status\": \"not_finite\"" "^$"
    setpoint --slip 0.12 --kappa inf --rho-e 0.05 --rho-i 0.04)
  setpoint_cli_case(negative_slip 0 "\"upd_con\": 0,.*\"status\": \"out_of_range\"" "^$"
    setpoint --slip -0.1 ${point})
  setpoint_cli_case(slip_too_small 0 "\"upd_con\": 0,.*\"status\": \"slip_too_small\"" "^$"
    setpoint --slip 0.005 ${point})
  setpoint_cli_case(above_family 0 "\"upd_con\": 0,.*\"status\": \"above_family\"" "^$"
    setpoint --slip 0.12 --kappa 0.95 --rho-e 0.02 --rho-i 0.04)
  setpoint_cli_case(bad_sigma nonzero "^$" "--sigma: 1.5 is not a number in \\[0, 1\\]"
    setpoint --slip 0.12 ${point} --sigma 1.5)
  setpoint_cli_case(nan_rho_i nonzero "^$" "--rho-i: nan is not a number in \\[0, 1\\]"
    setpoint --slip 0.12 --kappa 0.3 --rho-e 0.05 --rho-i nan)
  setpoint_cli_case(missing_slip nonzero "^$" "--slip is required" setpoint ${point})
  setpoint_cli_case(not_a_number nonzero "^$" "--slip: '0.1x' is not a number"
    setpoint --slip 0.1x ${point})
  setpoint_cli_case(unknown_method nonzero "^$" "--lookup: bisect not in \\{newton,scan\\}"
    setpoint --slip 0.12 ${point} --lookup bisect)

  setpoint_cli_case(plots 0 "wrote .*setpoint_vs_sigma" "^$" setpoint-plots --plots @WORK@/figures)
  set_tests_properties(cli.setpoint.plots PROPERTIES FIXTURES_SETUP setpoint_plots)
  set(figures ${CMAKE_CURRENT_BINARY_DIR}/cli_setpoint/plots/figures)
  add_test(NAME cli.setpoint.plots_written
           COMMAND ${CMAKE_COMMAND} -DFIGURES=${figures} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_figures.cmake)
  set_tests_properties(cli.setpoint.plots_written PROPERTIES LABELS cli FIXTURES_REQUIRED setpoint_plots)
endif()
