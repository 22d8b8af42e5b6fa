// The joint fits run on slip bins above 512 points a curve (calib's joint_data): on a
// realistic large input the binned optimum must be the all-points one within a small
// fraction of a residual variance of the all-points cost.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "curve_corpus.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/family_fit.hpp"

namespace {

namespace fit = traction::fit;
namespace rt = traction::runtime;

// 3000 points a curve of a corpus set's true curves: irregular slips rounded to 6
// decimals, kappa' with noise 0.004 rounded to 4, rows of the curves interleaved.
traction::calib::CurveSet large_set(const traction::corpus::GeneratedSet& g) {
  traction::corpus::Random random(11);
  struct Row {
    double order;
    std::string text;
  };
  std::vector<Row> rows;
  for (const auto& t : g.truth)
    for (int l = 0; l < 3000; ++l) {
      // One irregular slip in each of 3000 cells (the reader refuses a repeated slip).
      const double s = std::round((0.02 + 0.48 * (l + random.uniform(0.05, 0.95)) / 3000.0) * 1e6) / 1e6;
      const double y = std::round((t(s) + 0.004 * random.normal()) * 1e4) / 1e4;
      rows.push_back({random.uniform(), t.label + "," + std::to_string(s) + "," + std::to_string(y) + "\n"});
    }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.order < b.order; });
  std::string csv = "curve,slip,kappa_prime\n";
  for (const Row& r : rows) csv += r.text;
  return traction::calib::parse_curves_csv(csv, "large.csv");
}

// Measured: the binned optimum's all-points cost 3.4e-4 to 1.1e-3 residual variances
// above the all-points optimum's on these sets (three source models), so within
// sqrt(2 * 1.1e-3) = 0.05 standard errors of it along any axis: a polish on every point
// would not move the family by more.
TEST(JointBins, BinnedOptimumIsTheAllPointsOptimumOnALargeNoisyInput) {
  int compared = 0;
  for (int index = 0; index < 30 && compared < 3; ++index) {
    const traction::corpus::GeneratedSet g = traction::corpus::generate_set(2025, index);
    if (g.expect != traction::corpus::Expect::kCalibrate || g.close_neighbours) continue;
    const traction::calib::CurveSet set = large_set(g);
    traction::calib::CalibrationOptions o;
    o.model = rt::CurveModel::kTwoExponential;
    const traction::calib::CalibrationResult r = traction::calib::calibrate(set, o);
    if (!r.ok || r.method_used != traction::calib::Method::kJoint || r.subparameter_covariance.constrained) continue;
    // A joint fit stopped at its iteration limit is no optimum, binned or not, and says so
    // (close curves at 2 decimals: 1.9 residual variances above the all-points optimum).
    if (r.joint.termination == fit::Termination::kNoConvergence) {
      EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(),
                              [](const std::string& w) { return w.find("iteration limit") != std::string::npos; }))
          << g.describe();
      continue;
    }
    std::vector<fit::IndexedCurve> all;
    double binned_cost = 0.0;
    for (std::size_t j = 0; j < r.curves.size(); ++j) {
      const auto& d = set.curve(r.curves[j].label);
      ASSERT_GT(d.slip.size(), 512u);
      all.push_back({d.slip, d.kappa_prime, r.curves[j].family_index, j > 0 && j + 1 < r.curves.size(), {}});
      const rt::CurveParams<double> q = r.calibration.params_at(r.curves[j].family_index);
      for (std::size_t l = 0; l < d.slip.size(); ++l) {
        const double e = d.kappa_prime[l] - rt::kappa_prime(q, d.slip[l]);
        binned_cost += 0.5 * e * e;
      }
    }
    fit::FamilyFitOptions fo;
    for (int i = 0; i < rt::kParamCount; ++i) {
      const auto& b = r.calibration.sub[i];
      fo.fixed_rows[i] = b[1] == 0.0 && b[2] == 0.0 && b[0] != 0.0;
    }
    const fit::FamilyFitSummary full = fit::fit_family(all, r.calibration, fo);
    ASSERT_TRUE(full.usable()) << full.message;
    // The residual variance of the all-points fit (the report's needs an identifiable
    // covariance, which close curves may not have).
    std::size_t points = 0;
    for (const auto& c : all) points += c.slip.size();
    const double s2 = 2.0 * full.final_cost / static_cast<double>(points);
    EXPECT_LE(full.final_cost, binned_cost * (1.0 + 1e-12)) << g.describe();
    EXPECT_LT((binned_cost - full.final_cost) / s2, 3e-3) << g.describe();
    ++compared;
  }
  EXPECT_EQ(compared, 3);
}

}  // namespace
