# traction_generate_params(TARGET <target> CURVES <file.csv>
#                          [METHOD paper|joint] [MODEL two_exponential|two_exponential_linear]
#                          [OUTPUT_DIR <dir>] [CALIBRATE <executable target or path>])
#
# Builds <target> with its own table: at build time `calibrate --curves <file.csv>` writes
# OUTPUT_DIR/traction_params.hpp (default ${CMAKE_CURRENT_BINARY_DIR}/traction_params/<target>),
# re-run whenever the CSV or the calibrate executable changes, and OUTPUT_DIR goes to the
# front of <target>'s include path, before any installed traction_params.hpp, so that
# <traction/runtime/generated_calibration.hpp> compiles in this table. <target> is linked
# to traction::runtime.
#
# calibrate is, in this order: CALIBRATE; the variable TRACTION_CALIBRATE_EXECUTABLE (a
# host tool when the firmware is cross-compiled); the target traction::calibrate
# (find_package(traction COMPONENTS calibrate), or this source tree added without
# TRACTION_RUNTIME_ONLY).
function(traction_generate_params)
  cmake_parse_arguments(PARSE_ARGV 0 arg "" "TARGET;CURVES;METHOD;MODEL;OUTPUT_DIR;CALIBRATE" "")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "traction_generate_params: unknown arguments ${arg_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT arg_TARGET OR NOT TARGET ${arg_TARGET})
    message(FATAL_ERROR "traction_generate_params: TARGET must name an existing target (got '${arg_TARGET}')")
  endif()
  if(NOT arg_CURVES)
    message(FATAL_ERROR "traction_generate_params: CURVES <file.csv> is required")
  endif()
  get_filename_component(curves "${arg_CURVES}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
  if(NOT EXISTS "${curves}")
    message(FATAL_ERROR "traction_generate_params: the curves file ${curves} does not exist")
  endif()
  if(NOT arg_METHOD)
    set(arg_METHOD joint)
  endif()
  if(NOT arg_MODEL)
    set(arg_MODEL two_exponential)
  endif()
  if(NOT arg_OUTPUT_DIR)
    set(arg_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/traction_params/${arg_TARGET}")
  endif()
  get_filename_component(out_dir "${arg_OUTPUT_DIR}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_BINARY_DIR}")

  if(arg_CALIBRATE)
    set(tool "${arg_CALIBRATE}")
  elseif(TRACTION_CALIBRATE_EXECUTABLE)
    set(tool "${TRACTION_CALIBRATE_EXECUTABLE}")
  elseif(TARGET traction::calibrate)
    set(tool traction::calibrate)
  else()
    message(FATAL_ERROR "traction_generate_params: no calibrate executable: use "
                        "find_package(traction COMPONENTS runtime calibrate), or set "
                        "TRACTION_CALIBRATE_EXECUTABLE to the host's calibrate")
  endif()
  if(TARGET ${tool})
    get_target_property(aliased ${tool} ALIASED_TARGET)
    if(aliased)
      set(tool ${aliased})
    endif()
    # The executable's file: the command re-runs when the tool is rebuilt or reinstalled.
    set(command $<TARGET_FILE:${tool}>)
    set(tool_depends ${tool} $<TARGET_FILE:${tool}>)
  else()
    set(command "${tool}")
    set(tool_depends "${tool}")
  endif()

  set(header "${out_dir}/traction_params.hpp")
  add_custom_command(
    OUTPUT "${header}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${out_dir}"
    COMMAND ${command} --curves "${curves}" --method ${arg_METHOD} --model ${arg_MODEL} --out "${header}" -q
    DEPENDS "${curves}" ${tool_depends}
    COMMENT "Calibrating ${arg_TARGET}'s table from ${arg_CURVES}"
    VERBATIM)
  add_custom_target(${arg_TARGET}_traction_params DEPENDS "${header}")
  add_dependencies(${arg_TARGET} ${arg_TARGET}_traction_params)

  get_target_property(type ${arg_TARGET} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    set(scope INTERFACE)
  elseif(type STREQUAL "EXECUTABLE")
    set(scope PRIVATE)
  else()
    set(scope PUBLIC)
  endif()
  target_include_directories(${arg_TARGET} BEFORE ${scope} "${out_dir}")
  target_link_libraries(${arg_TARGET} ${scope} traction::runtime)
endfunction()
