// The realistic-curves corpus and the dense multi-start reference (tests/corpus/):
// what they promise, checked on their own, since other tests and the robustness
// benchmark measure the calibration against them.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "curve_corpus.hpp"
#include "reference_fit.hpp"
#include "../test_size.hpp"

namespace {

using namespace traction;

constexpr std::uint64_t kSeed = 20261216;

TEST(CurveCorpus, SameSeedSameSetsAndEverySetReadsBack) {
  for (int i = 0; i < 40; ++i) {
    const corpus::GeneratedSet a = corpus::generate_set(kSeed, i);
    const corpus::GeneratedSet b = corpus::generate_set(kSeed, i);
    EXPECT_EQ(a.csv, b.csv) << a.name();
    EXPECT_EQ(a.set.curves.size(), a.truth.size()) << a.name();
    EXPECT_GE(a.set.curves.size(), 3u);
    EXPECT_LE(a.set.curves.size(), 13u);  // 12 soils plus a copy
  }
  EXPECT_NE(corpus::generate_set(kSeed, 0).csv, corpus::generate_set(kSeed + 1, 0).csv);
}

TEST(CurveCorpus, OrderedSetsAreOrderedAtEverySlip) {
  for (int i = 0; i < 80; ++i) {
    const corpus::GeneratedSet g = corpus::generate_set(kSeed, i);
    if (g.expect != corpus::Expect::kCalibrate) continue;
    std::vector<corpus::TrueCurve> sorted = g.truth;
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a(0.5) < b(0.5); });
    for (std::size_t j = 1; j < sorted.size(); ++j) {
      for (int k = 1; k <= 300; ++k) {
        const double s = 0.6 * k / 300;
        ASSERT_GT(sorted[j](s), sorted[j - 1](s)) << g.describe() << " at s = " << s;
      }
    }
    EXPECT_TRUE(corpus::find_crossings(g.truth, 0.0, 0.6, 0.0).empty()) << g.describe();
  }
}

// No spacing rule: the ordinary ordered sets (not only those with close neighbours)
// hold neighbours closer at s = 0.5 than 0.02 and than 6 noise sd. Of the 100 ordinary
// ordered sets among the first 160, 80 have such a pair.
TEST(CurveCorpus, OrdinaryOrderedSetsAreNotSpacedApart) {
  int ordinary = 0, close = 0;
  for (int i = 0; i < 160; ++i) {
    const corpus::GeneratedSet g = corpus::generate_set(kSeed, i);
    if (g.expect != corpus::Expect::kCalibrate || g.close_neighbours) continue;
    ++ordinary;
    std::vector<double> at_half;
    for (const corpus::TrueCurve& c : g.truth) at_half.push_back(c(0.5));
    std::sort(at_half.begin(), at_half.end());
    double gap = 1.0;
    for (std::size_t j = 1; j < at_half.size(); ++j) gap = std::min(gap, at_half[j] - at_half[j - 1]);
    close += gap < std::max(0.02, 6 * g.degradation.noise_sd);
  }
  EXPECT_EQ(ordinary, 100);
  EXPECT_GE(close, 70) << close << " of " << ordinary;
}

// The sets with close neighbours hold what the spacing of the others hides: true
// neighbours closer at s = 0.5 than the noise sd or half the last written decimal.
TEST(CurveCorpus, CloseNeighbourSetsHaveNeighboursCloserThanTheNoiseAtHalfSlip) {
  int close = 0, within_noise = 0;
  for (int i = 0; i < 160; ++i) {
    const corpus::GeneratedSet g = corpus::generate_set(kSeed, i);
    EXPECT_EQ(g.close_neighbours, i % 8 == 6) << g.describe();
    if (!g.close_neighbours) continue;
    ++close;
    std::vector<double> at_half;
    for (const corpus::TrueCurve& c : g.truth) at_half.push_back(c(0.5));
    std::sort(at_half.begin(), at_half.end());
    double gap = 1.0;
    for (std::size_t j = 1; j < at_half.size(); ++j) gap = std::min(gap, at_half[j] - at_half[j - 1]);
    const double resolution = g.degradation.decimals > 0 ? 0.5 * std::pow(10.0, -g.degradation.decimals) : 0.0;
    within_noise += gap < std::max(g.degradation.noise_sd, resolution);
  }
  EXPECT_EQ(close, 20);
  EXPECT_GE(within_noise, 15) << within_noise << " of " << close;
}

TEST(CurveCorpus, RefusedSetsCarryWhatIsWrongWithThem) {
  std::set<corpus::Expect> kinds;
  for (int i = 0; i < 40; ++i) {
    const corpus::GeneratedSet g = corpus::generate_set(kSeed, i);
    kinds.insert(g.expect);
    if (g.expect == corpus::Expect::kCrossing) {
      ASSERT_FALSE(g.crossings.empty()) << g.describe();
      // At least one pair crosses by 0.02 on both sides; every listed pair crosses.
      EXPECT_FALSE(corpus::find_crossings(g.truth, 0.03, 0.5, 0.02).empty()) << g.describe();
      const auto crossing = corpus::find_crossings(g.truth, 0.03, 0.5, 0.0);
      for (const auto& c : g.crossings)
        EXPECT_TRUE(std::any_of(crossing.begin(), crossing.end(), [&](const corpus::Crossing& x) {
          return x.first == c.first && x.second == c.second;
        })) << g.describe() << ": " << c.first << " and " << c.second;
      for (const auto& c : g.crossings) EXPECT_GT(c.slip, 0.03) << g.describe();
    }
    if (g.expect == corpus::Expect::kCopy || g.expect == corpus::Expect::kNearCopy) {
      const calib::ReferenceCurve *orig = nullptr, *copy = nullptr;
      for (const auto& c : g.set.curves) {
        if (c.label == g.copy_of) orig = &c;
        if (c.label == g.copy_label) copy = &c;
      }
      ASSERT_TRUE(orig && copy) << g.describe();
      ASSERT_EQ(orig->slip, copy->slip);
      for (std::size_t j = 0; j < orig->slip.size(); ++j) {
        const double diff = copy->kappa_prime[j] - orig->kappa_prime[j];
        if (g.expect == corpus::Expect::kCopy) EXPECT_EQ(diff, 0.0);
        else EXPECT_NEAR(diff, 1e-6, 1e-12);
      }
    }
  }
  EXPECT_EQ(kinds.size(), 4u);
}

TEST(CurveCorpus, TrueCurvesStartAtZeroAndWismerLuthIsItsFormula) {
  const std::array<double, 4> jh{0.7, 0.02};
  EXPECT_EQ(corpus::true_kappa_prime(corpus::SourceModel::kJanosiHanamoto, jh, 0.0), 0.0);
  EXPECT_NEAR(corpus::true_kappa_prime(corpus::SourceModel::kJanosiHanamoto, jh, 1e-9), 0.0, 1e-7);
  // s L / K = 0.3 * 0.5 / 0.02 = 7.5: 0.7 (1 - (1 - e^-7.5) / 7.5)
  EXPECT_NEAR(corpus::true_kappa_prime(corpus::SourceModel::kJanosiHanamoto, jh, 0.3),
              0.7 * (1 - (1 - std::exp(-7.5)) / 7.5), 1e-15);
  EXPECT_NEAR(corpus::true_kappa_prime(corpus::SourceModel::kWismerLuth, {20.0}, 0.2),
              0.75 * (1 - std::exp(-0.3 * 20 * 0.2)), 1e-15);
}

// The reference on curves whose optimum is known: exact model curves (cost 0 at the
// true parameters) and a single exponential, where the second term must vanish.
TEST(ReferenceFit, FindsTheExactParametersOfModelCurves) {
  std::vector<double> s;
  for (int j = 0; j < 30; ++j) s.push_back(0.5 * j * j / (29.0 * 29.0));
  const fit::Params truths[] = {{0.8, 0.5, 14.0, 0.3, 2.0, 0.0}, {0.62, 0.6, 25.0, 0.0, 0.0, 0.0},
                                {1.1, 0.7, 9.0, 0.4, 0.9, 0.25}, {0.55, 0.5, 180.0, 0.05, 6.0, 0.0}};
  for (const fit::Params& q : truths) {
    std::vector<double> y;
    for (double x : s) y.push_back(runtime::kappa_prime(q, x));
    corpus::ReferenceOptions o;
    o.model = q.d > 0 ? runtime::CurveModel::kTwoExponentialLinear : runtime::CurveModel::kTwoExponential;
    const corpus::ReferenceFit r = corpus::reference_fit(s, y, o);
    EXPECT_LT(r.rmse, 1e-8) << q.b0 << " " << q.b1;
    for (double x : {0.0, 0.1, 0.25, 0.5}) EXPECT_NEAR(runtime::kappa_prime(r.params, x), runtime::kappa_prime(q, x), 1e-7);
  }
}

// Finer grids and more starts do not find a lower cost on corpus curves: the defaults
// have converged (measured on 200 curves: at most 2e-8 relative; checked on 10 here).
TEST(ReferenceFit, DefaultsAgreeWithAFourTimesDenserSearch) {
  for (int i = 0; i < test::test_size(10, 3); ++i) {
    const corpus::GeneratedCurve c = corpus::generate_curve(kSeed, i);
    for (auto m : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
      corpus::ReferenceOptions o;
      o.model = m;
      const double cost = corpus::reference_fit(c.slip, c.kappa_prime, o).cost;
      o.grid_per_decade *= 4;
      o.refine_starts *= 4;
      const double dense = corpus::reference_fit(c.slip, c.kappa_prime, o).cost;
      EXPECT_LE(cost, dense * (1 + 1e-7) + 1e-13) << c.describe() << " " << runtime::model_name(m);
    }
  }
}

}  // namespace
