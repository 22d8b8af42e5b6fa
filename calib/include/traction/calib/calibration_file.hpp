#pragma once
// A calibration read at run time from a file, so that the tools can use any table, not
// only the one compiled into the firmware: the JSON report of `calibrate --report`, or a
// header written by `calibrate --out` (generated/traction_params.hpp). Nothing here
// includes the generated header, so the tool builds whatever schema that header has.
//
// The header is read by a strict reader of the shape codegen.cc writes (declarations
// `inline constexpr TYPE NAME = VALUE;` in namespace traction::generated, comments,
// include guards), never compiled: a header of another schema version, an unknown
// declaration, a missing or repeated one, a number that is not finite is an InputError
// naming the file and line. Both forms are then checked as the runtime checks a family
// (runtime::Family::make) and against their model (the paper's model has d = 0).
//
// Example:
//   traction::calib::CalibrationFile f = traction::calib::read_calibration_file("report.json");
//   auto family = traction::runtime::Family<double>::make(f.calibration);

#include <string>

#include "traction/runtime/family.hpp"
#include "traction/runtime/model.hpp"

namespace traction::calib {

struct CalibrationFile {
  runtime::Calibration<double> calibration{};
  runtime::CurveModel model = runtime::CurveModel::kTwoExponential;
  std::string method;        // paper | joint, as the file says
  std::string input_sha256;  // of the curves file the calibration was made from
  std::string format;        // "report" or "header"
  std::string file;          // the name used in messages
};

// The calibration in `text`: a JSON object (first non-blank character '{') is read as a
// report, anything else as a generated header. `name` is the file name for messages.
CalibrationFile parse_calibration(const std::string& text, const std::string& name);

// parse_calibration of a file read with read_input_file's limits.
CalibrationFile read_calibration_file(const std::string& path);

}  // namespace traction::calib
