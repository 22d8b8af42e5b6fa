// Curves that neighbour each other closer than their noise at s1 (a common plateau,
// Wismer-Luth with large C_n, values rounded to 2 decimals) are ordered by their level
// and calibrate; a family that does not follow its curves is refused, whatever made it.
// The data are made here with the corpus's portable random numbers
// (tests/corpus/curve_corpus.hpp), so every standard library draws the same sets.

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "curve_corpus.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/runtime/model.hpp"

namespace {

using namespace traction;
using ::testing::HasSubstr;
using Curves = std::vector<std::pair<std::string, std::function<double(double)>>>;

constexpr int kSeeds = 30;

// 26 slips in [0, 0.5] of each curve, kappa' plus N(0, sd) noise, written to `decimals`.
calib::CurveSet curve_set(const Curves& curves, double sd, int decimals, std::uint64_t seed) {
  corpus::Random rng(corpus::splitmix64(seed));
  std::string t = "curve,slip,kappa_prime\n";
  for (const auto& [label, f] : curves)
    for (int j = 0; j <= 25; ++j) {
      const double s = 0.5 * j / 25;
      const double y = f(s) + (sd > 0.0 ? sd * rng.normal() : 0.0);
      t += fmt::format("{},{},{:.{}f}\n", label, s, y, decimals);
    }
  return calib::parse_curves_csv(t, fmt::format("set{}.csv", seed));
}

Curves wismer_luth() {
  Curves c;
  for (double cn : {10.0, 15.0, 20.0, 30.0, 45.0, 60.0})
    c.push_back({fmt::format("Cn={}", cn), [cn](double s) { return 0.75 * (1.0 - std::exp(-0.3 * cn * s)); }});
  return c;
}

Curves common_plateau() {
  Curves c;
  for (double rate : {5.0, 8.0, 12.0, 18.0, 27.0, 40.0})
    c.push_back({fmt::format("c={}", rate), [rate](double s) { return 0.7 * (1.0 - std::exp(-rate * s)); }});
  return c;
}

// The family's NRMSE on a curve's points, each curve at its index, from the points and
// the runtime's model (not the pipeline's figure).
double family_nrmse(const calib::CalibrationResult& r, const calib::CurveSet& set, const calib::CurveResult& c) {
  const calib::ReferenceCurve& d = set.curve(c.label);
  const fit::Params q = r.calibration.params_at(c.family_index);
  double sse = 0.0;
  for (std::size_t l = 0; l < d.slip.size(); ++l) {
    const double e = d.kappa_prime[l] - runtime::kappa_prime(q, d.slip[l]);
    sse += e * e;
  }
  const auto [lo, hi] = std::minmax_element(d.kappa_prime.begin(), d.kappa_prime.end());
  return std::sqrt(sse / static_cast<double>(d.slip.size())) / (*hi - *lo);
}

// Every seed calibrates, in the true order, and the family follows each curve nearly as
// well as the curve's own fit (within 0.2 pp of its NRMSE).
void expect_calibrates(const Curves& truth, double sd, int decimals) {
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const calib::CurveSet set = curve_set(truth, sd, decimals, static_cast<std::uint64_t>(seed));
    const calib::CalibrationResult r = calib::calibrate(set);
    ASSERT_TRUE(r.ok) << "seed " << seed << ": " << r.refusal;
    ASSERT_EQ(r.curves.size(), truth.size());
    for (std::size_t j = 0; j < truth.size(); ++j) {
      EXPECT_EQ(r.curves[j].label, truth[j].first) << "seed " << seed << ": the curves are out of their true order";
      EXPECT_LT(family_nrmse(r, set, r.curves[j]), r.curves[j].fit.nrmse + 0.002) << "seed " << seed << " " << truth[j].first;
    }
  }
}

TEST(OrderByEvidence, WismerLuthWithLargeCnCalibratesOnEverySeed) { expect_calibrates(wismer_luth(), 0.003, 3); }

TEST(OrderByEvidence, CurvesWithACommonPlateauCalibrateOnEverySeed) { expect_calibrates(common_plateau(), 0.003, 3); }

// Two decimals and no noise: kappa'(0.5) of C_n = 45 and 60 both read 0.75, so
// kappa'50 cannot order them; their levels do, and stage 2 says it regresses on them.
TEST(OrderByEvidence, TiedKappa50AreOrderedByLevelAndSaidSo) {
  const calib::CurveSet set = curve_set(wismer_luth(), 0.0, 2, 1);
  EXPECT_EQ(set.curve("Cn=45").kappa_prime.back(), 0.75);
  EXPECT_EQ(set.curve("Cn=60").kappa_prime.back(), 0.75);
  const calib::CalibrationResult r = calib::calibrate(set);
  ASSERT_TRUE(r.ok) << r.refusal;
  EXPECT_TRUE(r.stage2_on_level);
  EXPECT_THAT(::testing::PrintToString(r.warnings), HasSubstr("regresses on the levels"));
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    EXPECT_EQ(r.curves[j].label, wismer_luth()[j].first);
    EXPECT_LT(family_nrmse(r, set, r.curves[j]), r.curves[j].fit.nrmse + 0.002) << r.curves[j].label;
  }
}

// The paper's three stages on Wismer-Luth curves with noise follow the softest curve to
// NRMSE 64 % (its own fit: 0.5 %): refused, naming the curve, the figures and the
// joint method, which calibrates the same set.
TEST(OrderByEvidence, APaperFamilyThatDoesNotFollowItsCurvesIsRefused) {
  Curves truth;
  for (double cn : {6.0, 10.0, 16.0, 25.0, 40.0, 60.0})
    truth.push_back({fmt::format("Cn={}", cn), [cn](double s) { return 0.75 * (1.0 - std::exp(-0.3 * cn * s)); }});
  const calib::CurveSet set = curve_set(truth, 0.003, 4, 1);
  calib::CalibrationOptions o;
  o.method = calib::Method::kPaper;
  const calib::CalibrationResult paper = calib::calibrate(set, o);
  EXPECT_FALSE(paper.ok);
  EXPECT_THAT(paper.refusal, HasSubstr("does not follow curve 'Cn=6' (line 2)"));
  EXPECT_THAT(paper.refusal, HasSubstr("--method joint"));
  const calib::CalibrationResult joint = calib::calibrate(set);
  ASSERT_TRUE(joint.ok) << joint.refusal;
  for (const calib::CurveResult& c : joint.curves) EXPECT_LT(family_nrmse(joint, set, c), c.fit.nrmse + 0.002) << c.label;
}

// Brixius sets of the corpus through the paper's method (the issue's "curve 'b0' of a
// Brixius set: family 395.7 %"): with the linear model, sets 140, 145, 290 and 325 give
// regressions that miss a curve by 24-133 % NRMSE. Each is refused with the remedy or
// written with every curve within the acceptance rule (docs/calibration.md), its family
// NRMSE computed here from the points.
TEST(OrderByEvidence, PaperFamiliesOfBrixiusSetsFollowTheirCurvesOrAreRefused) {
  for (int index : {140, 145, 290, 325}) {
    const corpus::GeneratedSet g = corpus::generate_set(20261216, index);
    ASSERT_EQ(g.model, corpus::SourceModel::kBrixius) << g.describe();
    for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
      calib::CalibrationOptions o;
      o.method = calib::Method::kPaper;
      o.model = model;
      const calib::CalibrationResult r = calib::calibrate(g.set, o);
      if (!r.ok) {
        EXPECT_THAT(r.refusal, HasSubstr("--method joint")) << g.describe();
        continue;
      }
      for (const calib::CurveResult& c : r.curves)
        EXPECT_LE(family_nrmse(r, g.set, c), 3 * c.fit.nrmse + 0.10) << g.describe() << " " << c.label;
    }
  }
}

}  // namespace
