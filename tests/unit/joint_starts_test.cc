// The joint method's starts: which are run, and that a start left out cannot win.

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "traction_source_paths.hpp"
#include "curve_corpus.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/family_fit.hpp"
#include "traction/fit/regression.hpp"

namespace {

namespace rt = traction::runtime;
namespace calib = traction::calib;
namespace fit = traction::fit;

const std::string kOneExponentialStart = "joint from one-exponential curve fits spread over k by kappa'50";

calib::CalibrationResult calibrate_two_exponential(const calib::CurveSet& set) {
  calib::CalibrationOptions o;
  o.model = rt::CurveModel::kTwoExponential;
  return calib::calibrate(set, o);
}

bool tried(const calib::CalibrationResult& r, const std::string& method) {
  return std::any_of(r.attempts.begin(), r.attempts.end(),
                     [&](const calib::MethodAttempt& a) { return a.method == method; });
}

bool second_terms_vanish(const calib::CalibrationResult& r) {
  return std::all_of(r.curves.begin(), r.curves.end(), [](const calib::CurveResult& c) {
    return c.fit.params[rt::kC1] == 0.0 && c.fit.params[rt::kB1] == 0.0;
  });
}

// The half sum of squares of the family's curves at their indices over every point.
double joint_cost(const calib::CurveSet& set, const calib::CalibrationResult& r, const rt::Calibration<double>& cal,
                  const std::vector<double>& index) {
  double sse = 0.0;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const calib::ReferenceCurve& d = set.curve(r.curves[j].label);
    const rt::CurveParams<double> q = cal.params_at(index[j]);
    for (std::size_t l = 0; l < d.slip.size(); ++l) {
      const double e = d.kappa_prime[l] - rt::kappa_prime(q, d.slip[l]);
      sse += (d.weight.empty() ? 1.0 : d.weight[l]) * e * e;
    }
  }
  return 0.5 * sse;
}

// Levenberg-Marquardt on every point from the curve fits `pick` chooses, each
// parameter a quadratic of k over the curves spread by kappa'50 (the joint method's
// spread starts), the ends held at k = 1 and n.
fit::FamilyFitSummary from_spread(const calib::CurveSet& set, const calib::CalibrationResult& r,
                                  fit::Params (*pick)(const calib::CurveResult&)) {
  const std::size_t m = r.curves.size();
  const double n = r.calibration.n, xa = r.curves.front().stage2_x, xb = r.curves.back().stage2_x;
  std::vector<double> spread;
  for (const calib::CurveResult& c : r.curves) spread.push_back(std::clamp(1.0 + (n - 1.0) * (c.stage2_x - xa) / (xb - xa), 1.0, n));
  rt::Calibration<double> start = r.paper_calibration;
  for (int i = 0; i < rt::kParamCount; ++i) {
    std::vector<double> qi;
    for (const calib::CurveResult& c : r.curves) qi.push_back(pick(c)[i]);
    const fit::QuadraticFit qf = fit::fit_quadratic(spread, qi);
    for (int s = 0; s < rt::kSubparamsPerParam; ++s) start.sub[i][s] = qf.coeffs[static_cast<std::size_t>(s)];
  }
  std::vector<fit::IndexedCurve> curves;
  for (std::size_t j = 0; j < m; ++j) {
    const calib::ReferenceCurve& d = set.curve(r.curves[j].label);
    curves.push_back({d.slip, d.kappa_prime, spread[j], j > 0 && j + 1 < m, d.weight});
  }
  return fit::fit_family(curves, start, {});
}

// Where every two-exponential curve fit has no second term, the one-exponential spread
// start is not run: run here by hand, it ends at the cost of the two-exponential spread
// start within 1e-12 (measured: 1.2e-15 relative on the corpus sets where the rule
// applies, the subparameters within 1.7e-6), so it cannot win. On these sets it is the
// best start when it is run.
TEST(JointStarts, SkippedOneExponentialStartCannotWin) {
  const std::vector<std::pair<unsigned, int>> sets = {{2024, 5}, {2024, 29}, {7, 24}, {7, 25}, {7, 34}};
  for (const auto& [seed, index] : sets) {
    const traction::corpus::GeneratedSet g = traction::corpus::generate_set(seed, index);
    const calib::CalibrationResult r = calibrate_two_exponential(g.set);
    ASSERT_TRUE(r.ok) << g.describe();
    ASSERT_TRUE(second_terms_vanish(r)) << g.describe();
    EXPECT_FALSE(tried(r, kOneExponentialStart)) << g.describe();
    const fit::FamilyFitSummary one =
        from_spread(g.set, r, [](const calib::CurveResult& c) { return c.one_exponential.params; });
    const fit::FamilyFitSummary two = from_spread(g.set, r, [](const calib::CurveResult& c) { return c.fit.params; });
    ASSERT_TRUE(one.usable() && two.usable()) << g.describe();
    const double cost_one = joint_cost(g.set, r, one.calibration, one.index);
    const double cost_two = joint_cost(g.set, r, two.calibration, two.index);
    EXPECT_NEAR(cost_one, cost_two, 1e-12 * cost_two) << g.describe();
  }
}

// The rule leaves the start in wherever a curve fit has a second term, and takes it out
// on the shipped soils (seven one-exponential Brixius fits).
TEST(JointStarts, OneExponentialStartRunsWhereACurveFitHasASecondTerm) {
  const traction::corpus::GeneratedSet g = traction::corpus::generate_set(2024, 1);
  const calib::CalibrationResult r = calibrate_two_exponential(g.set);
  ASSERT_FALSE(second_terms_vanish(r)) << g.describe();
  EXPECT_TRUE(tried(r, kOneExponentialStart)) << g.describe();
  const calib::CalibrationResult soils = calibrate_two_exponential(calib::read_curves_csv(TRACTION_SOURCE_DIR "/data/soils.csv"));
  ASSERT_TRUE(soils.ok);
  ASSERT_TRUE(second_terms_vanish(soils));
  EXPECT_FALSE(tried(soils, kOneExponentialStart));
  EXPECT_TRUE(tried(soils, "joint from the curve fits spread over k by kappa'50"));
}

}  // namespace
