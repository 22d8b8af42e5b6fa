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

#include "traction_source_paths.hpp"
#include "../test_size.hpp"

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
using namespace traction::io;

const std::string kSoils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";

struct Point {
  double slip, kappa, rho_e, sigma;
};

std::optional<std::vector<double>> setpoint_at(const rt::Calibration<double>& cal, const Point& p) {
  const rt::Family<double> f = rt::Family<double>::make(cal);
  if (!f.ok()) return std::nullopt;
  const auto look = rt::lookup_curve(f, {p.slip, p.kappa, p.rho_e}, rt::LookupMethod::kHalley);
  if (!look.upd_con()) return std::nullopt;
  rt::SetpointOptions<double> so;
  so.tolerance = rt::min_setpoint_tolerance<double>();
  const auto sp = rt::optimal_setpoint(rt::SetpointInput<double>{look.params, p.rho_e, 0.04, p.sigma, f.slip_max()}, so);
  if (sp.status != rt::Status::kOk) return std::nullopt;
  return std::vector<double>{sp.setpoint, look.index};
}

// 40 replicates of the shipped curves' stage-1 fits under `model` plus noise, each
// calibrated by the joint method; the set-point SE of `setpoint --calibration` at two
// operating points against the sd of the replicates' set-points, and each
// subparameter's standard error against the sd of its refits.
void refit_and_compare(rt::CurveModel model) {
  const int kReplicates = traction::test::test_size(40, 5);
  constexpr double kNoise = 0.003;  // about the shipped curves' residual sd
  const CurveSet truth = read_curves_csv(kSoils);
  CalibrationOptions o;
  o.model = model;
  o.method = Method::kJoint;
  const CalibrationResult fitted = calibrate(truth, o);
  ASSERT_TRUE(fitted.ok);
  const Point points[] = {{0.12, 0.30, 0.05, 0.25}, {0.15, 0.45, 0.06, 0.25}};
  std::mt19937_64 rng(20261222);
  std::normal_distribution<double> e(0.0, kNoise);
  std::vector<double> sp[2], se[2], sub[kSubparameterCount], sub_se[kSubparameterCount], curve, curve_se, curve_lin;
  int refused = 0, no_cov[2] = {0, 0}, no_delta[2] = {0, 0}, alone[kSubparameterCount] = {};
  std::string why_cov, why_delta;
  for (int rep = 0; rep < kReplicates; ++rep) {
    std::string t = "curve,slip,kappa_prime\n";
    for (const CurveResult& c : fitted.curves) {
      const ReferenceCurve& d = truth.curve(c.label);
      for (double s : d.slip) {
        char row[96];
        const double v = rt::kappa_prime(c.fit.params, s) + e(rng);
        std::snprintf(row, sizeof row, "%s,%.6g,%.6g\n", c.label.c_str(), s, v);
        t += row;
      }
    }
    const CalibrationResult r = calibrate(parse_curves_csv(t, "replicate.csv"), o);
    if (!r.ok) {
      ++refused;
      continue;
    }
    const auto& cov = r.subparameter_covariance;
    if (cov.available) {
      for (int b = 0; b < kSubparameterCount; ++b) {
        const auto u = static_cast<std::size_t>(b);
        if (cov.held[u] || !(cov.matrix[u][u] > 0.0)) continue;
        sub[b].push_back(r.calibration.sub[b / 3][b % 3]);
        sub_se[b].push_back(std::sqrt(cov.matrix[u][u]));
        alone[b] += cov.first_order[u] ? 0 : 1;
      }
    }
    const CalibrationFile file = parse_calibration(calibration_report(r).dump(), "replicate.json");
    // The family's curve at a fixed index, as `calibrate eval --k 12 --slip 0.1` gives it.
    const auto at_k12 = [](const rt::Calibration<double>& cal) {
      return std::optional<std::vector<double>>{{rt::kappa_prime(cal.params_at(12.0), 0.1)}};
    };
    curve.push_back((*at_k12(file.calibration))[0]);
    if (file.covariance) {
      const DeltaMethodResult d = delta_method(file.calibration, *file.covariance, at_k12);
      if (d.available) curve_se.push_back(d.std_error[0]);
    }
    if (cov.available) {
      SubparameterCovarianceMatrix lin;
      for (int a = 0; a < kSubparameterCount; ++a) {
        const auto ua = static_cast<std::size_t>(a);
        lin.defined[ua] = !cov.held[ua];
        for (int b = 0; b < kSubparameterCount; ++b) lin.matrix[ua][static_cast<std::size_t>(b)] = cov.linearised[ua][static_cast<std::size_t>(b)];
      }
      const DeltaMethodResult d = delta_method(file.calibration, lin, at_k12);
      if (d.available) curve_lin.push_back(d.std_error[0]);
    }
    for (int i = 0; i < 2; ++i) {
      const auto y = setpoint_at(file.calibration, points[i]);
      if (!y) continue;
      sp[i].push_back((*y)[0]);
      if (file.covariance) {
        const DeltaMethodResult d = delta_method(file.calibration, *file.covariance,
                                                 [&](const rt::Calibration<double>& cal) { return setpoint_at(cal, points[i]); });
        if (d.available) se[i].push_back(d.std_error[0]);
        else ++no_delta[i], why_delta = d.message;
      } else {
        ++no_cov[i], why_cov = file.covariance_message;
      }
    }
  }
  if (traction::test::small_size()) {  // each refit answered; the spreads need the full count
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(sp[i].size(), static_cast<std::size_t>(kReplicates - refused));
      EXPECT_EQ(no_delta[i], 0) << why_delta;
    }
    return;
  }
  const auto sd_of = [](const std::vector<double>& v) {
    double mean = 0.0, ss = 0.0;
    for (double x : v) mean += x / static_cast<double>(v.size());
    for (double x : v) ss += (x - mean) * (x - mean);
    return std::sqrt(ss / static_cast<double>(v.size() - 1));
  };
  const auto rms_of = [](const std::vector<double>& v) {
    double ms = 0.0;
    for (double x : v) ms += x * x / static_cast<double>(v.size());
    return std::sqrt(ms);
  };
  // A subparameter's standard error is quoted only where the cost is quadratic along
  // the axes that carry it (first_order); it is then within 15 % of its refits' spread.
  // The others trade against the curve indices along a curved valley, where neither the
  // linearised covariance (3-30 x the spread) nor its rescaling (0.05-1 x) measures it:
  // they must be flagged in most replicates.
  for (int b = 0; b < kSubparameterCount; ++b) {
    if (sub[b].size() < 20) continue;
    const double ratio = rms_of(sub_se[b]) / sd_of(sub[b]);
    std::printf("%s: %zu replicates, SE / sd of refits %.3f, flagged not identifiable alone in %d\n",
                subparameter_name(b / 3, b % 3).c_str(), sub[b].size(), ratio, alone[b]);
    if (2 * alone[b] <= static_cast<int>(sub[b].size())) {
      EXPECT_NEAR(ratio, 1.0, 0.15) << subparameter_name(b / 3, b % 3);
    }
  }
  std::printf("kappa'(0.1) at k = 12: %zu refits, sd %.4g; %zu SEs, rms %.4g, ratio %.3f\n", curve.size(), sd_of(curve),
              curve_se.size(), rms_of(curve_se), rms_of(curve_se) / sd_of(curve));
  std::printf("kappa'(0.1) at k = 12, linearised marginal block: %zu SEs, rms %.4g, ratio %.3f\n", curve_lin.size(),
              rms_of(curve_lin), rms_of(curve_lin) / sd_of(curve));
  // Why `calibrate eval --k` gives no standard error: the member at a fixed k is another
  // soil in each refit. The rescaled matrix gives 0.10-0.15 of its spread; the linearised
  // block is no stable figure either (0.97 and 1.68 for the two models here, and it moves
  // by 0.2 with the rounding of the fits), so it is printed, not held.
  EXPECT_LT(rms_of(curve_se) / sd_of(curve), 0.5);
  for (int i = 0; i < 2; ++i) {
    const double sd = sd_of(sp[i]), ratio = rms_of(se[i]) / sd;
    std::printf("point %d: %zu set-points, sd %.4g; %zu SEs, rms %.4g, ratio %.3f; %d without a covariance (%s); "
                "%d where the delta method fails (%s); %d refused\n",
                i, sp[i].size(), sd, se[i].size(), rms_of(se[i]), ratio, no_cov[i], why_cov.c_str(), no_delta[i],
                why_delta.c_str(), refused);
    EXPECT_EQ(sp[i].size(), static_cast<std::size_t>(kReplicates - refused));
    // 40 refits estimate an sd to 11 %.
    EXPECT_NEAR(ratio, 1.0, 0.15);
    // Without one: a joint fit whose Jacobian is rank-deficient (a second exponential
    // whose rate the points do not determine) has no covariance, and says so; where
    // there is one, the delta method's steps stay within the accepted families.
    EXPECT_GE(static_cast<double>(se[i].size()), 0.6 * static_cast<double>(sp[i].size()));
    if (no_cov[i] > 0) {
      EXPECT_NE(why_cov.find("rank-deficient"), std::string::npos) << why_cov;
    }
    EXPECT_EQ(no_delta[i], 0) << why_delta;
  }
}

TEST(SetpointRefits, LinearModelStandardErrorMatchesTheSpreadOfRefits) {
  refit_and_compare(rt::CurveModel::kTwoExponentialLinear);
}

TEST(SetpointRefits, PaperModelStandardErrorMatchesTheSpreadOfRefits) {
  refit_and_compare(rt::CurveModel::kTwoExponential);
}

}  // namespace
