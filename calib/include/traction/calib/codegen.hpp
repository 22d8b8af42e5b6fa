#pragma once
// The code generator: a calibration becomes generated/traction_params.hpp, the header
// the embedded runtime compiles in (runtime/include/traction/runtime/generated_calibration.hpp).
//
// The output is a pure function of the input file's bytes, its file name and the
// calibration's options: no time stamp, no commit, no path, no command line of the run
// (its "regenerate with" line is made from the options), numbers printed as the
// shortest decimal literal that reads back to the same double, so the same input file
// gives the same bytes from any directory and for any --out. The header records the SHA-256 of
// the input file, so `sha256sum data/soils.csv` tells which data made it, and a schema
// version that the runtime checks with a static_assert.
//
// Example:
//   auto result = traction::calib::calibrate(traction::calib::read_curves_csv("data/soils.csv"));
//   std::string text = traction::calib::generate_header(result);

#include <string>

#include "traction/calib/pipeline.hpp"

namespace traction::calib {

// Must equal traction::runtime::kGeneratedSchemaVersion; a test checks that it does.
// 2: six rows (the linear term d) and kModel naming the curve model.
inline constexpr int kHeaderSchemaVersion = 3;

// kCpp: traction_params.hpp for the C++ runtime; kC: traction_params.h, the same
// table as plain C data for the C interface (runtime/include/traction/c/traction.h),
// its numbers rounded to float as the C++ runtime's float family rounds them.
enum class HeaderFormat { kCpp, kC };

std::string generate_header(const CalibrationResult& result, HeaderFormat format = HeaderFormat::kCpp);

// The header's "regenerate with" line: `calibrate --curves NAME --method M --model M`
// and every fitting control that differs from its default (--fix, --bounds,
// --max-iterations, --starts with --seed), NAME the input's file name when it obeys the
// label rules (check_label), else CURVES.csv; `--language c` for kC.
std::string regeneration_command(const CalibrationResult& result, HeaderFormat format = HeaderFormat::kCpp);

// The generator's own text, in fmt syntax, for the reader of headers
// (calibration_file.cc), which accepts exactly what these templates write: the header,
// whose {curve_lines}, {regression_lines} and {subparameter_rows} are lines of the
// three line templates.
struct HeaderTemplate {
  std::string header;
  const char* curve_line;
  const char* regression_line;
  const char* subparameter_row;
};
HeaderTemplate header_template();

// A C++ double literal that reads back exactly to v (shortest round-trip form, always
// with a '.' or an exponent). Throws std::invalid_argument for NaN or inf.
std::string cpp_double_literal(double v);

}  // namespace traction::calib
