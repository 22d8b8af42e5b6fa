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
#include <cstdlib>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "traction_source_paths.hpp"
#include "curve_corpus.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/runtime/model.hpp"

namespace {

using namespace traction;
using ::testing::HasSubstr;
using Curves = std::vector<std::pair<std::string, std::function<double(double)>>>;

// Seeds per reproduction: 5 in CI; TRACTION_ORDER_SEEDS=30 for the figure in
// docs/calibration.md.
int seeds() {
  const char* e = std::getenv("TRACTION_ORDER_SEEDS");
  const int n = e ? std::atoi(e) : 0;
  return n > 0 ? n : 5;
}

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

// The paper's curve model, named: the tests hold for it whatever the default is.
calib::CalibrationOptions paper_model() {
  calib::CalibrationOptions o;
  o.model = runtime::CurveModel::kTwoExponential;
  return o;
}

// Every seed calibrates, in the true order, and the family follows each curve nearly as
// well as the curve's own fit (within 0.2 pp of its NRMSE).
void expect_calibrates(const Curves& truth, double sd, int decimals) {
  for (int seed = 1; seed <= seeds(); ++seed) {
    const calib::CurveSet set = curve_set(truth, sd, decimals, static_cast<std::uint64_t>(seed));
    const calib::CalibrationResult r = calib::calibrate(set, paper_model());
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
TEST(OrderByEvidence, TiedKappaAtS1AreOrderedByLevelAndSaidSo) {
  const calib::CurveSet set = curve_set(wismer_luth(), 0.0, 2, 1);
  EXPECT_EQ(set.curve("Cn=45").kappa_prime.back(), 0.75);
  EXPECT_EQ(set.curve("Cn=60").kappa_prime.back(), 0.75);
  const calib::CalibrationResult r = calib::calibrate(set, paper_model());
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
  calib::CalibrationOptions o = paper_model();
  o.method = calib::Method::kPaper;
  const calib::CalibrationResult paper = calib::calibrate(set, o);
  EXPECT_FALSE(paper.ok);
  EXPECT_THAT(paper.refusal, HasSubstr("does not follow curve 'Cn=6' (line 2)"));
  EXPECT_THAT(paper.refusal, HasSubstr("--method joint"));
  const calib::CalibrationResult joint = calib::calibrate(set, paper_model());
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

// The crossing rule is two-sided. Wismer-Luth soils C_n = 8, 14, 24 and one more curve,
// 26 slips, noise sd 0.003, 3 decimals. 'x' = 0.7 (1 - e^(-9 s)) lies 0.031 above
// C_n = 24 at s = 0.086 and 0.037 below it at s = 0.5 (true curves): refused, naming
// the pair and a slip on each side of their crossing (s = 0.27), and the remedy it names
// (remove either curve) calibrates. 'y' = 0.7 (1 - e^(-8 s)) touches C_n = 24 from above
// by at most 0.0041 (s = 0.045, about one noise sd) and lies 0.042 below it at s = 0.5:
// one side within the noise is no crossing, and the set calibrates with 'y' below C_n = 24.
Curves with_fourth(double rate, const std::string& label) {
  Curves c;
  for (double cn : {8.0, 14.0, 24.0})
    c.push_back({fmt::format("Cn={}", cn), [cn](double s) { return 0.75 * (1.0 - std::exp(-0.3 * cn * s)); }});
  c.push_back({label, [rate](double s) { return 0.7 * (1.0 - std::exp(-rate * s)); }});
  return c;
}

// The set without curve `label`.
calib::CurveSet without(const calib::CurveSet& set, const std::string& label) {
  calib::CurveSet out = set;
  out.curves.erase(std::remove_if(out.curves.begin(), out.curves.end(),
                                  [&](const calib::ReferenceCurve& c) { return c.label == label; }),
                   out.curves.end());
  return out;
}

TEST(CrossingRule, APairAboveEachOtherBeyondTheNoiseOnBothSidesIsRefusedWithAWorkingRemedy) {
  for (int seed = 1; seed <= seeds(); ++seed) {
    for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
      calib::CalibrationOptions o;
      o.model = model;
      const calib::CurveSet set = curve_set(with_fourth(9.0, "x"), 0.003, 3, static_cast<std::uint64_t>(seed));
      const calib::CalibrationResult r = calib::calibrate(set, o);
      ASSERT_FALSE(r.ok) << "seed " << seed;
      EXPECT_THAT(r.refusal, HasSubstr("curves 'Cn=24' (line 54) and 'x' (line 80) cross")) << r.refusal;
      EXPECT_THAT(r.refusal, ::testing::AnyOf(HasSubstr("remove 'Cn=24' or 'x'"), HasSubstr("remove 'x' or 'Cn=24'")))
          << r.refusal;
      EXPECT_THAT(r.refused_curves, ::testing::UnorderedElementsAre("Cn=24", "x"));
      ASSERT_EQ(r.refused_at_slips.size(), 2u);
      const auto [lo, hi] = std::minmax(r.refused_at_slips[0], r.refused_at_slips[1]);
      EXPECT_LT(lo, 0.2) << "seed " << seed << ": 'x' above, before the crossing at 0.27";
      EXPECT_GT(hi, 0.35) << "seed " << seed << ": 'x' below, after it";
      for (const char* remedy : {"x", "Cn=24"}) {
        const calib::CalibrationResult fixed = calib::calibrate(without(set, remedy), o);
        EXPECT_TRUE(fixed.ok) << "seed " << seed << ", without '" << remedy << "': " << fixed.refusal;
      }
    }
  }
}

TEST(CrossingRule, APairThatTouchesWithinTheNoiseOnOneSideCalibrates) {
  for (int seed = 1; seed <= seeds(); ++seed) {
    for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
      calib::CalibrationOptions o;
      o.model = model;
      const calib::CurveSet set = curve_set(with_fourth(8.0, "y"), 0.003, 3, static_cast<std::uint64_t>(seed));
      const calib::CalibrationResult r = calib::calibrate(set, o);
      ASSERT_TRUE(r.ok) << "seed " << seed << ": " << r.refusal;
      std::vector<std::string> order;
      for (const calib::CurveResult& c : r.curves) order.push_back(c.label);
      EXPECT_THAT(order, ::testing::ElementsAre("Cn=8", "Cn=14", "y", "Cn=24")) << "seed " << seed;
    }
  }
}

// A side that one point holds is no crossing: corpus set 78 (one exponential with a
// plateau common to the set, digitised) has curve 'D', whose linear-model fit steps up
// at slip 0.012 on the strength of its one point at 0.017 (a misread slip on the steep
// start), 0.014 above its neighbour 'E', more than their fits' residuals; 'E' lies above
// 'D' by 0.029 at slip 0.16. The true curves are ordered: the set calibrates.
TEST(CrossingRule, ASideThatOnePointHoldsIsNoCrossing) {
  const corpus::GeneratedSet g = corpus::generate_set(20261216, 78);
  ASSERT_EQ(g.expect, corpus::Expect::kCalibrate) << g.describe();
  ASSERT_TRUE(g.close_neighbours) << g.describe();
  calib::CalibrationOptions o;
  o.model = runtime::CurveModel::kTwoExponentialLinear;
  const calib::CalibrationResult r = calib::calibrate(g.set, o);
  EXPECT_TRUE(r.ok) << g.describe() << ": " << r.refusal;
}

// The one-exponential fits are a second opinion on each side: in
// tests/data/curves/digitised_steep_start.csv (corpus set 104: ordered Schreiber-Kutzbach
// soils, digitised, true 'soil 5' above 'soil 6' by 0.002 at slip 0.02) the fit of
// 'soil 6', which has no point between slips 0.011 and 0.053, overshoots there: 0.149
// at slip 0.021 against a true 0.129, 0.025 above 'soil 5', beyond their noise (0.010)
// at 4 points. Its one-exponential fit does not see it, nor, with the paper's model,
// where both curves are compared by their linear-model fits, the linear model with one
// exponential: the set calibrates with either model.
TEST(CrossingRule, TheOneExponentialFitsAreASecondOpinionOnEachSide) {
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/tests/data/curves/digitised_steep_start.csv");
  for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
    calib::CalibrationOptions o;
    o.model = model;
    const calib::CalibrationResult r = calib::calibrate(set, o);
    EXPECT_TRUE(r.ok) << runtime::model_name(model) << ": " << r.refusal;
  }
}

// A crossing below where the look-up starts is a crossing: in
// tests/data/curves/crossing_at_steep_start.csv (corpus set 63, Schreiber-Kutzbach, 3
// decimals, noise sd 0.0047) 'c2' lies 0.04-0.06 below 'c3' at slips 0.03-0.10 (true
// curves: 0.05 at 0.05) and 0.19 above it at 0.5. The family's spread reaches the
// look-up's threshold only at slip 0.119, above which 'c2' is below 'c3' at no point of
// the data beyond the noise: refused, naming the pair, with either model.
TEST(CrossingRule, ACrossingBelowWhereTheLookUpStartsIsRefused) {
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/tests/data/curves/crossing_at_steep_start.csv");
  for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
    calib::CalibrationOptions o;
    o.model = model;
    const calib::CalibrationResult r = calib::calibrate(set, o);
    ASSERT_FALSE(r.ok) << runtime::model_name(model);
    EXPECT_THAT(r.refusal, HasSubstr("cross")) << r.refusal;
    EXPECT_THAT(r.refused_curves, ::testing::Contains("c2")) << r.refusal;
    const double below_at = *std::min_element(r.refused_at_slips.begin(), r.refused_at_slips.end());
    EXPECT_LT(below_at, 0.119) << r.refusal;
  }
}

// Schreiber-Kutzbach soils (a falling linear part), 2 decimals, noise sd 0.0035,
// digitised (three curves of a corpus set): 'C' lies 0.055 above 'B' at slip 0.038 and
// 0.037 below it at 0.477 (the true curves cross at 0.33). The paper's model cannot fall again, so its fit
// of 'C' stays near B at the end, and its residuals (the misfit) hide the crossing; the
// check compares the linear model's fits where they lower AICc: refused with either model.
constexpr const char* kFallingPair = R"(curve,slip,kappa_prime
B,0.0,0.0
B,0.057,0.3
B,0.108,0.44
B,0.16,0.51
B,0.202,0.54
B,0.218,0.54
B,0.276,0.57
B,0.295,0.57
B,0.35,0.58
B,0.383,0.59
B,0.431,0.6
B,0.477,0.6
C,0.0,-0.01
C,0.012,0.14
C,0.041,0.29
C,0.057,0.35
C,0.082,0.43
C,0.109,0.49
C,0.121,0.52
C,0.142,0.54
C,0.18,0.56
C,0.198,0.57
C,0.233,0.58
C,0.266,0.58
C,0.292,0.58
C,0.304,0.58
C,0.335,0.58
C,0.351,0.59
C,0.368,0.57
C,0.389,0.57
C,0.4,0.58
C,0.411,0.58
C,0.45,0.57
C,0.463,0.57
C,0.5,0.56
D,0.000,0.00
D,0.019,0.07
D,0.034,0.11
D,0.041,0.13
D,0.062,0.18
D,0.078,0.21
D,0.094,0.24
D,0.104,0.25
D,0.125,0.28
D,0.148,0.31
D,0.165,0.33
D,0.182,0.34
D,0.197,0.35
D,0.210,0.36
D,0.230,0.37
D,0.245,0.37
D,0.266,0.38
D,0.288,0.39
D,0.301,0.40
D,0.325,0.40
D,0.347,0.41
D,0.362,0.40
D,0.377,0.41
D,0.402,0.42
D,0.405,0.41
D,0.413,0.42
D,0.425,0.42
D,0.437,0.42
D,0.442,0.42
D,0.455,0.42
D,0.473,0.43
D,0.481,0.43
D,0.503,0.43
)";

TEST(CrossingRule, CurvesThatFallAgainAreComparedByFitsThatFollowThem) {
  const calib::CurveSet set = calib::parse_curves_csv(kFallingPair, "falling.csv");
  for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
    calib::CalibrationOptions o;
    o.model = model;
    const calib::CalibrationResult r = calib::calibrate(set, o);
    EXPECT_FALSE(r.ok) << runtime::model_name(model);
    EXPECT_THAT(r.refusal, HasSubstr("curves 'B' (line 2) and 'C' (line 14) cross")) << r.refusal;
  }
}

}  // namespace
