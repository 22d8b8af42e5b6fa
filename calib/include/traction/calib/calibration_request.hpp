#pragma once
// A calibration as `calibrate --curves` runs it, from its options in the tool's terms
// (the same text for --fix, --bounds and --start in every front end: the command line
// and the Python module), and its report as `--report` writes it.
//
// Example:
//   traction::calib::CalibrationRequest req;
//   req.fix = "c1=0,b1=0";
//   auto set = traction::calib::read_curves_csv("data/soils.csv");
//   traction::calib::CalibrationResult r = traction::calib::run_calibration(set, req);
//   std::string json = traction::calib::calibration_report(r, set).dump(2);

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "traction/calib/pipeline.hpp"

namespace traction::calib {

struct CalibrationRequest {
  std::string method = "joint";            // paper | joint
  // auto: both models through the whole method, the one of least AICc kept (pipeline.hpp);
  // two_exponential keeps the paper's model.
  std::string model = "auto";  // two_exponential | two_exponential_linear | auto
  int max_iterations = fit::LeastSquaresOptions{}.max_iterations;  // per Levenberg-Marquardt solve
  std::string fix;     // c1=0,b1=0
  std::string bounds;  // b0=0:100,c0=0:3 (upper may be inf)
  int starts = 0;      // random Levenberg-Marquardt starts per curve fit
  std::uint64_t seed = fit::kDefaultSeed;
  std::vector<std::string> start;  // b0=8,c0=0.6 (every curve) or 'LABEL:b0=8' (one)
  int jobs = 0;  // threads of the fits; 0: the machine's (the result is the same bytes for any)
  io::Provenance provenance;  // what the report names as the command that made it
};

// The pipeline's options of `request`; false with the reason, naming the option
// (--fix, --bounds, --start), on an unknown method, model or parameter name, a value that
// is not a number, a parameter the model does not have (d with two_exponential), or
// options that CurveFitOptions::IsValid refuses.
bool calibration_options(const CalibrationRequest& request, CalibrationOptions& options, std::string& error);

// calibrate() (calibrate_auto_model() for model "auto") of `set` with the options of
// `request`, `progress` and `phase_done` (CalibrationOptions; may be empty). Throws
// std::invalid_argument for bad options and InputError when --start names a curve the
// set does not have.
CalibrationResult run_calibration(const CurveSet& set, const CalibrationRequest& request,
                                  const std::function<void(const std::string&)>& progress = {},
                                  const std::function<void(const std::string&)>& phase_done = {});

// The report of `calibrate --report`: calibration_report(r) with family_goodness, the
// family's fit to every point of `set`, where the run has a family.
nlohmann::json calibration_report(const CalibrationResult& r, const CurveSet& set);

}  // namespace traction::calib
