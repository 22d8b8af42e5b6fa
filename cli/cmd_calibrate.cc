// calibrate --curves FILE: the offline calibration, from reference curves to the
// generated header. Every output is written only after every check has passed, and
// atomically, so a failed run leaves the previous header, report and figures intact.

#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "commands.hpp"
#include "traction/calib/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"

namespace traction::cli {

namespace {
std::string read_existing(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

int run_calibrate(const CalibrateArgs& args) {
  try {
    const calib::CurveSet set = calib::read_curves_csv(args.curves);
    calib::CalibrationOptions opts;
    opts.method = args.method == "joint" ? calib::Method::kJoint : calib::Method::kPaper;
    opts.model = args.model == "two_exponential_linear" ? runtime::CurveModel::kTwoExponentialLinear
                                                        : runtime::CurveModel::kTwoExponential;
    if (!args.quiet) {
      std::printf("calibrate: %zu curves from %s\n", set.curves.size(), args.curves.c_str());
      opts.progress = [](const std::string& line) {
        std::printf("  %s\n", line.c_str());
        std::fflush(stdout);
      };
    }
    const calib::CalibrationResult result = calib::calibrate(set, opts);
    // A refused run still writes its diagnostics (the report says "ok": false and every
    // family it tried; the figures show the fits and the best family tried), never
    // the header.
    if (!args.plots.empty()) {
      calib::write_calibration_plots(result, set, args.plots);
      if (!args.quiet) std::printf("  figures in %s/\n", args.plots.c_str());
    }
    if (!args.report.empty()) {
      calib::write_file_atomically(args.report, calib::calibration_report(result).dump(2) + "\n");
      if (!args.quiet) std::printf("  report %s%s\n", args.report.c_str(), result.ok ? "" : " (diagnostics of a refused run)");
    }
    if (!result.ok) {
      std::fprintf(stderr, "calibrate: error: %s\n", result.refusal.c_str());
      if (args.report.empty()) std::fprintf(stderr, "calibrate: --report PATH writes every method tried and why it was refused\n");
      return 1;
    }
    const std::string header = calib::generate_header(result);
    const bool unchanged = read_existing(args.out) == header;
    calib::write_file_atomically(args.out, header);
    if (!args.quiet) {
      std::printf("%s", calib::calibration_summary(result).c_str());
      std::printf("wrote %s%s\n", args.out.c_str(), unchanged ? " (unchanged)" : "");
    }
    return 0;
  } catch (const calib::InputError& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace traction::cli
