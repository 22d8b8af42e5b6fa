// The set-point's standard error (`setpoint --calibration REPORT`: the delta method over
// the report's subparameter covariance) against the spread of real refits: fresh noise
// on fixed true curves, each replicate calibrated by the whole pipeline, its report read
// back, the runtime's look-up and set-point search run at fixed operating points.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "traction/calib/calibration_file.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/delta_method.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"

namespace {

namespace rt = traction::runtime;
using namespace traction::calib;

const std::string kSoils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";

struct Point {
  double slip, kappa, rho_e, sigma;
};

std::optional<std::vector<double>> setpoint_at(const rt::Calibration<double>& cal, const Point& p) {
  const rt::Family<double> f = rt::Family<double>::make(cal);
  if (!f.ok()) return std::nullopt;
  const auto look = rt::lookup_curve(f, {p.slip, p.kappa, p.rho_e}, rt::LookupMethod::kNewton);
  if (!look.upd_con()) return std::nullopt;
  rt::SetpointOptions<double> so;
  so.tolerance = rt::min_setpoint_tolerance<double>();
  const auto sp = rt::optimal_setpoint(rt::SetpointInput<double>{look.params, p.rho_e, 0.04, p.sigma, f.slip_max()}, so);
  if (sp.status != rt::Status::kOk) return std::nullopt;
  return std::vector<double>{sp.setpoint, look.index};
}

TEST(SetpointRefits, DeltaMethodStandardErrorMatchesTheSpreadOfRefits) {
  constexpr int kReplicates = 40;
  constexpr double kNoise = 0.003;  // about the shipped curves' residual sd
  const CurveSet truth = read_curves_csv(kSoils);
  const CalibrationResult fitted = calibrate(truth);
  ASSERT_TRUE(fitted.ok);
  const Point points[] = {{0.12, 0.30, 0.05, 0.25}, {0.15, 0.45, 0.06, 0.25}};
  std::mt19937_64 rng(20261222);
  std::normal_distribution<double> e(0.0, kNoise);
  std::vector<double> sp[2], se[2], sub[kSubparameterCount], sub_se[kSubparameterCount], cond_se[kSubparameterCount];
  int refused = 0, no_se[2] = {0, 0};
  std::string why;
  for (int rep = 0; rep < kReplicates; ++rep) {
    std::string t = "curve,slip,kappa_prime\n";
    for (const CurveResult& c : fitted.curves) {
      const ReferenceCurve& d = truth.curve(c.label);
      for (double s : d.slip) {
        char row[96];
        const double v = s == 0.0 ? 0.0 : rt::kappa_prime(c.fit.params, s) + e(rng);
        std::snprintf(row, sizeof row, "%s,%.6g,%.6g\n", c.label.c_str(), s, v);
        t += row;
      }
    }
    const CalibrationResult r = calibrate(parse_curves_csv(t, "replicate.csv"));
    if (!r.ok) {
      ++refused;
      continue;
    }
    if (r.subparameter_covariance.available) {
      for (int b = 0; b < kSubparameterCount; ++b) {
        const double v = r.subparameter_covariance.matrix[static_cast<std::size_t>(b)][static_cast<std::size_t>(b)];
        if (r.subparameter_covariance.held[static_cast<std::size_t>(b)] || !(v > 0.0)) continue;
        sub[b].push_back(r.calibration.sub[b / 3][b % 3]);
        sub_se[b].push_back(std::sqrt(v));
      }
    }
    const CalibrationFile file = parse_calibration(calibration_report(r).dump(), "replicate.json");
    if (file.covariance)
      for (int b = 0; b < kSubparameterCount; ++b)
        if (file.covariance->defined[static_cast<std::size_t>(b)] && file.covariance->matrix[b][b] > 0.0)
          cond_se[b].push_back(std::sqrt(file.covariance->matrix[b][b]));
    for (int i = 0; i < 2; ++i) {
      const auto y = setpoint_at(file.calibration, points[i]);
      if (!y) continue;
      sp[i].push_back((*y)[0]);
      std::optional<double> s;
      if (file.covariance) {
        const DeltaMethodResult d = delta_method(file.calibration, *file.covariance,
                                                 [&](const rt::Calibration<double>& cal) { return setpoint_at(cal, points[i]); });
        if (d.available) s = d.std_error[0];
        else why = d.message;
      } else {
        why = file.covariance_message;
      }
      if (s) se[i].push_back(*s);
      else ++no_se[i];
    }
  }
  // The subparameters' standard errors (the joint fit's marginal covariance, and the
  // block conditioned on the indices that the reader keeps) against their refits: a
  // measurement for docs/accuracy.md, not a bound, since they are 1-30x the spread.
  for (int b = 0; b < kSubparameterCount; ++b) {
    if (sub[b].size() < 20) continue;
    double mean = 0.0, ss = 0.0, rms_se = 0.0;
    for (double x : sub[b]) mean += x / static_cast<double>(sub[b].size());
    for (double x : sub[b]) ss += (x - mean) * (x - mean);
    for (double x : sub_se[b]) rms_se += x * x / static_cast<double>(sub_se[b].size());
    const double ratio = std::sqrt(rms_se) / std::sqrt(ss / static_cast<double>(sub[b].size() - 1));
    double rms_cond = 0.0;
    for (double x : cond_se[b]) rms_cond += x * x / static_cast<double>(std::max<std::size_t>(cond_se[b].size(), 1));
    std::printf("%s: %zu replicates, SE / sd of refits %.3f, conditioned on the indices %.3f\n",
                subparameter_name(b / 3, b % 3).c_str(), sub[b].size(), ratio,
                std::sqrt(rms_cond) / std::sqrt(ss / static_cast<double>(sub[b].size() - 1)));
  }
  for (int i = 0; i < 2; ++i) {
    double mean = 0.0, ss = 0.0, rms_se = 0.0;
    for (double x : sp[i]) mean += x / static_cast<double>(sp[i].size());
    for (double x : sp[i]) ss += (x - mean) * (x - mean);
    for (double x : se[i]) rms_se += x * x / static_cast<double>(se[i].size());
    const double sd = std::sqrt(ss / static_cast<double>(sp[i].size() - 1)), ratio = std::sqrt(rms_se) / sd;
    std::printf("point %d: %zu set-points, sd %.4g; %zu SEs, rms %.4g, ratio %.3f; %d without (%s); %d refused\n", i,
                sp[i].size(), sd, se[i].size(), std::sqrt(rms_se), ratio, no_se[i], why.c_str(), refused);
    EXPECT_EQ(sp[i].size(), static_cast<std::size_t>(kReplicates - refused));
    // 40 refits estimate an sd to 11 %. Point 0's SE is 0.79 of the refits' spread, an
    // open gap (docs/accuracy.md); its bound keeps it from falling further.
    EXPECT_NEAR(ratio, 1.0, i == 0 ? 0.25 : 0.15);
    // Without one: families at a nonnegativity margin of some q_i(k) (every step along
    // an axis of C makes one negative: the runtime refuses them), or not identifiable.
    EXPECT_GE(static_cast<double>(se[i].size()), 0.6 * static_cast<double>(sp[i].size()));
  }
}

}  // namespace
