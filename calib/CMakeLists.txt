# The calibration pipeline: reference data and its readers, the three stages of the
# paper, the code generator, reports and their figures.
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)  # the principal axes of the delta method
find_path(FCCP_INCLUDE_DIR libfccp/csv.h REQUIRED)

add_library(traction_calib STATIC
  src/csv_support.cc
  src/csv_dialect.cc
  src/brixius.cc
  src/curves_csv.cc
  src/pipeline.cc
  src/stage1.cc
  src/data_checks.cc
  src/regressions.cc
  src/family_check.cc
  src/family_methods.cc
  src/model_selection.cc
  src/codegen.cc
  src/report.cc
  src/field_data.cc
  src/vehicle.cc
  src/calibration_file.cc
  src/delta_method.cc
  src/fit_warnings.cc
  src/calibration_request.cc
  src/setpoint_answer.cc
  src/operating_points_csv.cc)
add_library(traction::calib ALIAS traction_calib)
set_target_properties(traction_calib PROPERTIES EXPORT_NAME calib)
target_include_directories(traction_calib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(traction_calib SYSTEM PRIVATE ${FCCP_INCLUDE_DIR})
# fast-cpp-csv-parser reads on a second thread unless told otherwise; reading in the
# calling thread keeps a read error (InputStream's limit) an ordinary exception.
target_compile_definitions(traction_calib PRIVATE CSV_IO_NO_THREAD)
# csv.h copies file names with strncpy into a buffer it terminates itself.
target_compile_options(traction_calib PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-truncation>)
target_link_libraries(traction_calib
  PUBLIC traction_io traction_fit traction_runtime nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt $<BUILD_INTERFACE:Eigen3::Eigen> $<BUILD_INTERFACE:traction_warnings>)
if(TRACTION_INSTALL)
  install(TARGETS traction_calib EXPORT tractionFitTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endif()
