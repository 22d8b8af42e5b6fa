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

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "traction/runtime/family.hpp"
#include "traction/runtime/model.hpp"

namespace traction::calib {

// The name of subparameter B_ir in a report, "<q_i>_<r>" (e.g. "b0_2"): the one the
// report writes and this reader reads.
std::string subparameter_name(int param, int power);

inline constexpr int kSubparameterCount = runtime::kParamCount * runtime::kSubparamsPerParam;

// Covariance of the subparameters B_ir, at i * kSubparamsPerParam + r; `defined` false
// for a held one (its row and column are 0).
struct SubparameterCovarianceMatrix {
  std::array<std::array<double, kSubparameterCount>, kSubparameterCount> matrix{};
  std::array<bool, kSubparameterCount> defined{};
  // Restricted to binding conditions (the report's `constrained`), which hold the
  // estimate held_se standard errors from the unconstrained step (`binding_held_se`):
  // what delta_method needs to tell whether its result is a figure (delta_method.hpp).
  bool constrained = false;
  double held_se = 0.0;
};

// A reference curve's own fit as a report stores it: curves[].label, params, and where
// the fit had one its covariance (over the free parameters), dof and reduced chi^2.
struct StoredCurve {
  std::string label;
  runtime::CurveParams<double> params{};
  bool has_covariance = false;
  std::array<std::array<double, runtime::kParamCount>, runtime::kParamCount> covariance{};
  std::array<bool, runtime::kParamCount> free{};  // has a row in the covariance
  int dof = 0;
  double reduced_chi2 = 0.0;
};

struct CalibrationFile {
  runtime::Calibration<double> calibration{};
  std::vector<StoredCurve> curves;  // a report's per-curve fits; none in a header
  // From a report's subparameter_covariance when it holds one (the joint method's),
  // conditional on the reference curves' fitted indices (C_BB - C_Bk C_kk^-1 C_kB); a
  // header, a paper-method report or an older report has none: `covariance_message`
  // says why.
  std::optional<SubparameterCovarianceMatrix> covariance;
  std::string covariance_message;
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
