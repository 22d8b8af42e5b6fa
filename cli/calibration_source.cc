#include "calibration_source.hpp"

namespace traction::cli {

const char* builtin_table_text();  // builtin_table.cc, written by cmake/embed_text.cmake

calib::CalibrationFile load_calibration(const std::string& path) {
  if (path.empty()) return calib::parse_calibration(builtin_table_text(), kBuiltinTableName);
  return calib::read_calibration_file(path);
}

}  // namespace traction::cli
