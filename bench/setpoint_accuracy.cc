// Set-point accuracy against soils the calibration never saw (issue: "the set-point
// accuracy that matters").
//
// For Brixius soils at mobility numbers that are not among the reference curves
// (rho_e = 1/B_n, rho_i = 0.04, docs/method.md section 9), at operating slips from 5 % to
// 40 % and sigma = 0, 0.25, 0.5, 0.75, the runtime looks the curve up from the one
// operating point (s, kappa(s)) and computes its set-point; the true optimum of the true
// curve comes from a dense grid (10^5 points, tests/corpus/true_setpoint.hpp). Printed: the worst |error| in slip
// percentage points per soil and sigma, for every curve model and calibration method
// (a joint family that the checks refuse falls back to the paper's and is not listed
// twice), and first for the tool's default options (`calibrate --curves data/soils.csv`:
// the model --model auto picks); written
// (--out-dir DIR, default setpoint_accuracy/): accuracy.csv and accuracy.png.
//
// Run: ./build/bench/setpoint_accuracy [--out-dir DIR]

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "traction_source_paths.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/calibration_request.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/io/plot.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "true_setpoint.hpp"

namespace {

using namespace traction;

constexpr double kS1 = runtime::kSlipMax;
constexpr double kRhoI = calib::kBrixiusRhoI;
const double kHeldOut[] = {5.0, 8.0, 12.0, 17.0, 25.0, 35.0, 55.0, 70.0, 120.0};
const double kSigma[] = {0.0, 0.25, 0.5, 0.75};

// The true optimum of the true Brixius curve: the dense grid shared with
// bench/calibration_robustness (tests/corpus/true_setpoint.hpp).
double true_optimum(double bn, double sigma) {
  return corpus::dense_grid_setpoint([bn](double s) { return calib::brixius_kappa_prime(bn, s); },
                                     calib::brixius_rho_e(bn), kRhoI, sigma, kS1);
}

struct Method {
  std::string name;
  runtime::Family<double> family;
};

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path out = "setpoint_accuracy";
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--out-dir") == 0 && i + 1 < argc) out = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s [--out-dir DIR]\n", argv[0]);
      return 2;
    }
  }
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  std::vector<Method> methods;
  {
    const calib::CalibrationRequest defaults;
    const calib::CalibrationResult r = calib::run_calibration(set, defaults);
    if (r.ok) {
      methods.push_back({fmt::format("default: {} -> {}/{}", defaults.model, runtime::model_name(r.options.model),
                                     calib::to_string(r.method_used)),
                         runtime::Family<double>::make(r.calibration)});
    }
  }
  for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
    for (calib::Method m : {calib::Method::kPaper, calib::Method::kJoint}) {
      calib::CalibrationOptions o;
      o.method = m;
      o.model = model;
      const calib::CalibrationResult r = calib::calibrate(set, o);
      if (!r.ok || r.method_used != m) continue;  // no joint family was valid: it is the paper's
      const bool linear = model == runtime::CurveModel::kTwoExponentialLinear;
      methods.push_back({std::string(linear ? "linear/" : "two-exp/") + calib::to_string(m),
                         runtime::Family<double>::make(r.calibration)});
    }
  }

  std::string csv = "method,bn,sigma,operating_slip,upd_con,status,setpoint,true_setpoint,error_pp\n";
  std::vector<io::Series> series;
  std::printf("worst |set-point error| in slip percentage points over operating slips 5..40 %%\n");
  std::printf("(n/N: look-ups with UPD_CON = 1 of N; '-' where none)\n\n");
  for (const Method& m : methods) {
    std::printf("%-14s", m.name.c_str());
    for (double sg : kSigma) std::printf("   sigma=%-4.2f    ", sg);
    std::printf("\n");
    double worst_inside = 0.0;
    for (double bn : kHeldOut) {
      std::printf("  B_n=%-6g ", bn);
      for (double sg : kSigma) {
        const double truth = true_optimum(bn, sg);
        double worst = 0.0;
        int ok = 0, total = 0;
        std::vector<double> xs, errs;
        for (int p = 0; p <= 14; ++p) {
          const double s = 0.05 + 0.025 * p;
          const runtime::OperatingPoint<double> op{s, calib::brixius_net_traction(bn, s), 1.0 / bn};
          const auto look = runtime::lookup_curve(m.family, op);
          ++total;
          double sp = 0.0, err = 0.0;
          if (look.upd_con()) {
            const auto r = runtime::optimal_setpoint<double>({look.params, 1.0 / bn, kRhoI, sg, kS1});
            if (r.status == runtime::Status::kOk) {
              ++ok;
              sp = r.setpoint;
              err = 100.0 * (sp - truth);
              worst = std::max(worst, std::fabs(err));
              xs.push_back(100.0 * s);
              errs.push_back(err);
            }
          }
          csv += fmt::format("{},{},{},{},{},{},{},{},{}\n", m.name, bn, sg, s, look.upd_con() ? 1 : 0,
                             runtime::status_name(look.status), sp, truth, err);
        }
        if (ok > 0) std::printf("%5.2f (%2d/%2d)   ", worst, ok, total);
        else std::printf("  -   (%2d/%2d)   ", ok, total);
        if (ok > 0 && bn > 7.0 && bn < 80.0) worst_inside = std::max(worst_inside, worst);
        if (sg == 0.25 && !xs.empty()) {
          series.push_back({fmt::format("{} B_n={}", m.name, bn), xs, errs,
                            m.name.rfind("linear", 0) == 0 ? io::Style::kLinesPoints : io::Style::kDashed, {}});
        }
      }
      std::printf("\n");
    }
    std::printf("  worst inside the family's range (7 < B_n < 80): %.2f pp\n\n", worst_inside);
  }
  io::OutputSet outputs;
  outputs.make_directory(out);
  outputs.stage(out / "accuracy.csv", csv);
  io::Figure fig{"Set-point error against the true optimum, σ = 0.25 (held-out Brixius soils)",
                    "operating slip at the look-up [%]", "set-point − true optimum [slip points]"};
  fig.series = series;
  fig.legend_outside = true;
  io::render(fig, out / "accuracy.png", io::Staging(outputs));
  outputs.commit();
  std::printf("wrote %s/accuracy.csv and accuracy.png\n", out.string().c_str());
  return 0;
}
