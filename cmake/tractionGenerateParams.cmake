# traction_generate_params(TARGET <target> CURVES <file.csv>
#                          [METHOD paper|joint] [MODEL two_exponential|two_exponential_linear|auto]
#                          [FIX <name>=<value>...] [BOUNDS <name>=<lower>:<upper>...]
#                          [MAX_ITERATIONS <n>] [STARTS <n>] [SEED <n>]
#                          [REPORT <file.json>] [PLOTS <dir>] [LANGUAGE CXX|C]
#                          [OUTPUT_DIR <dir>] [CALIBRATE <executable target or path>])
#
# Builds <target> with its own table: at build time `calibrate --curves <file.csv>` writes
# OUTPUT_DIR/traction_params.hpp (LANGUAGE C: traction_params.h, plain C for
# <traction/c/traction.h>; default OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/traction_params/<target>),
# re-run whenever the CSV or the calibrate executable changes, and OUTPUT_DIR goes to the
# front of <target>'s include path, before any installed table, so that
# <traction/runtime/generated_calibration.hpp> compiles in this table. <target> is linked
# to traction::runtime (LANGUAGE C: traction::c, the C interface).
#
# METHOD and MODEL are calibrate's --method and --model, with its defaults: joint, and auto
# (both curve models, the one of least AICc kept; MODEL two_exponential keeps the paper's).
# FIX, BOUNDS, MAX_ITERATIONS, STARTS and SEED are calibrate's --fix, --bounds,
# --max-iterations, --starts and --seed (FIX and BOUNDS: a list, or one comma-separated
# item list as on the command line); REPORT and PLOTS write calibrate's report and
# figures (relative paths: to ${CMAKE_CURRENT_BINARY_DIR}). Every argument is checked
# here, at configure time; the header names no path, so two build trees make the same
# bytes.
#
# calibrate is, in this order: CALIBRATE; the variable TRACTION_CALIBRATE_EXECUTABLE (a
# host tool when the firmware is cross-compiled); the target traction::calibrate
# (find_package(traction COMPONENTS calibrate), or this source tree added without
# TRACTION_RUNTIME_ONLY).

# Splits the items of FIX or BOUNDS (a CMake list and/or comma-separated) into `out`,
# each NAME=VALUE with NAME a parameter of `model`; FATAL_ERROR naming the item otherwise.
function(_traction_param_items keyword model items out)
  string(REPLACE "," ";" items "${items}")
  set(number "^(0|[1-9][0-9]*)?(\\.[0-9]*)?([eE][-+]?[0-9]+)?$")
  set(checked)
  foreach(item IN LISTS items)
    if(NOT item MATCHES "^(a0|c0|b0|c1|b1|d)=(.*)$")
      message(FATAL_ERROR "traction_generate_params: ${keyword} '${item}': expected NAME=... with NAME one of "
                          "a0, c0, b0, c1, b1, d")
    endif()
    set(name ${CMAKE_MATCH_1})
    set(value "${CMAKE_MATCH_2}")
    if(name STREQUAL "d" AND model STREQUAL "two_exponential")
      message(FATAL_ERROR "traction_generate_params: ${keyword} '${item}': d is not a parameter of the model "
                          "two_exponential (MODEL two_exponential_linear or auto)")
    endif()
    if(keyword STREQUAL "FIX")
      if(NOT value MATCHES "${number}" OR NOT value MATCHES "[0-9]")
        message(FATAL_ERROR "traction_generate_params: FIX '${item}': '${value}' is not a number >= 0")
      endif()
    else()
      if(NOT value MATCHES "^([^:]*):([^:]*)$")
        message(FATAL_ERROR "traction_generate_params: BOUNDS '${item}': expected NAME=LOWER:UPPER")
      endif()
      set(lower "${CMAKE_MATCH_1}")
      set(upper "${CMAKE_MATCH_2}")
      if(NOT lower MATCHES "${number}" OR NOT lower MATCHES "[0-9]" OR
         (NOT upper STREQUAL "inf" AND (NOT upper MATCHES "${number}" OR NOT upper MATCHES "[0-9]")))
        message(FATAL_ERROR "traction_generate_params: BOUNDS '${item}': expected NAME=LOWER:UPPER, numbers "
                            ">= 0 (UPPER may be inf)")
      endif()
      if(NOT upper STREQUAL "inf" AND lower GREATER upper)
        message(FATAL_ERROR "traction_generate_params: BOUNDS '${item}': LOWER is above UPPER")
      endif()
    endif()
    list(APPEND checked "${item}")
  endforeach()
  list(JOIN checked "," joined)
  set(${out} "${joined}" PARENT_SCOPE)
endfunction()

function(traction_generate_params)
  cmake_parse_arguments(PARSE_ARGV 0 arg ""
    "TARGET;CURVES;METHOD;MODEL;MAX_ITERATIONS;STARTS;SEED;REPORT;PLOTS;LANGUAGE;OUTPUT_DIR;CALIBRATE" "FIX;BOUNDS")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "traction_generate_params: unknown arguments ${arg_UNPARSED_ARGUMENTS}")
  endif()
  if(arg_KEYWORDS_MISSING_VALUES)
    message(FATAL_ERROR "traction_generate_params: ${arg_KEYWORDS_MISSING_VALUES} given without a value")
  endif()
  if(NOT arg_TARGET OR NOT TARGET ${arg_TARGET})
    message(FATAL_ERROR "traction_generate_params: TARGET must name an existing target (got '${arg_TARGET}')")
  endif()
  if(NOT arg_CURVES)
    message(FATAL_ERROR "traction_generate_params: CURVES <file.csv> is required")
  endif()
  get_filename_component(curves "${arg_CURVES}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
  if(NOT EXISTS "${curves}" OR IS_DIRECTORY "${curves}")
    message(FATAL_ERROR "traction_generate_params: the curves file ${curves} does not exist")
  endif()
  if(NOT DEFINED arg_METHOD)
    set(arg_METHOD joint)
  endif()
  if(NOT arg_METHOD MATCHES "^(paper|joint)$")
    message(FATAL_ERROR "traction_generate_params: METHOD '${arg_METHOD}' is not paper or joint (lower case, as "
                        "calibrate's --method)")
  endif()
  if(NOT DEFINED arg_MODEL)
    set(arg_MODEL auto)
  endif()
  if(NOT arg_MODEL MATCHES "^(two_exponential|two_exponential_linear|auto)$")
    message(FATAL_ERROR "traction_generate_params: MODEL '${arg_MODEL}' is not two_exponential, "
                        "two_exponential_linear or auto")
  endif()
  set(options --method ${arg_METHOD} --model ${arg_MODEL})
  if(arg_FIX)
    _traction_param_items(FIX ${arg_MODEL} "${arg_FIX}" fix)
    list(APPEND options --fix "${fix}")
  endif()
  if(arg_BOUNDS)
    _traction_param_items(BOUNDS ${arg_MODEL} "${arg_BOUNDS}" bounds)
    list(APPEND options --bounds "${bounds}")
  endif()
  if(DEFINED arg_MAX_ITERATIONS)
    if(NOT arg_MAX_ITERATIONS MATCHES "^[1-9][0-9]*$" OR arg_MAX_ITERATIONS GREATER 1000000)
      message(FATAL_ERROR "traction_generate_params: MAX_ITERATIONS '${arg_MAX_ITERATIONS}' is not an integer "
                          "in [1, 1000000]")
    endif()
    list(APPEND options --max-iterations ${arg_MAX_ITERATIONS})
  endif()
  if(DEFINED arg_STARTS)
    if(NOT arg_STARTS MATCHES "^(0|[1-9][0-9]*)$" OR arg_STARTS GREATER 10000)
      message(FATAL_ERROR "traction_generate_params: STARTS '${arg_STARTS}' is not an integer in [0, 10000]")
    endif()
    list(APPEND options --starts ${arg_STARTS})
  endif()
  if(DEFINED arg_SEED)
    # At most 19 digits: every such number fits calibrate's 64-bit seed.
    if(NOT arg_SEED MATCHES "^(0|[1-9][0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?[0-9]?)$")
      message(FATAL_ERROR "traction_generate_params: SEED '${arg_SEED}' is not an integer in [0, 10^19)")
    endif()
    if(NOT arg_STARTS)
      message(FATAL_ERROR "traction_generate_params: SEED without STARTS > 0 has no effect (it seeds the "
                          "random starts)")
    endif()
    list(APPEND options --seed ${arg_SEED})
  endif()
  if(NOT DEFINED arg_LANGUAGE)
    set(arg_LANGUAGE CXX)
  endif()
  if(arg_LANGUAGE STREQUAL "CXX")
    set(header_name traction_params.hpp)
    set(runtime traction::runtime)
  elseif(arg_LANGUAGE STREQUAL "C")
    set(header_name traction_params.h)
    set(runtime traction::c)
    list(APPEND options --language c)
  else()
    message(FATAL_ERROR "traction_generate_params: LANGUAGE '${arg_LANGUAGE}' is not CXX or C")
  endif()
  if(NOT TARGET ${runtime})
    message(FATAL_ERROR "traction_generate_params: LANGUAGE ${arg_LANGUAGE} needs the target ${runtime}")
  endif()
  if(NOT arg_OUTPUT_DIR)
    set(arg_OUTPUT_DIR "${CMAKE_CURRENT_BINARY_DIR}/traction_params/${arg_TARGET}")
  endif()
  get_filename_component(out_dir "${arg_OUTPUT_DIR}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_BINARY_DIR}")
  set(header "${out_dir}/${header_name}")
  set(outputs "${header}")
  foreach(kind REPORT PLOTS)
    if(DEFINED arg_${kind})
      get_filename_component(path "${arg_${kind}}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_BINARY_DIR}")
      if(path STREQUAL curves OR path STREQUAL header)
        message(FATAL_ERROR "traction_generate_params: ${kind} ${path} is the curves file or the table")
      endif()
      string(TOLOWER ${kind} option)
      list(APPEND options --${option} "${path}")
      if(kind STREQUAL "REPORT")
        list(APPEND outputs "${path}")
      endif()
    endif()
  endforeach()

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
    if(NOT EXISTS "${tool}")
      message(FATAL_ERROR "traction_generate_params: the calibrate executable ${tool} does not exist")
    endif()
    set(command "${tool}")
    set(tool_depends "${tool}")
  endif()

  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory "${out_dir}"
    COMMAND ${command} --curves "${curves}" ${options} --out "${header}" -q
    DEPENDS "${curves}" ${tool_depends}
    COMMENT "Calibrating ${arg_TARGET}'s table from ${arg_CURVES}"
    VERBATIM)
  add_custom_target(${arg_TARGET}_traction_params DEPENDS ${outputs})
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
  target_link_libraries(${arg_TARGET} ${scope} ${runtime})
endfunction()
