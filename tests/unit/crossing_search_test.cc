// The crossing check's bound (calib/src/data_checks.cc): skipping the pairs it shows
// cannot cross leaves the same crossings, with the same figures, in the same order, as
// examining every pair's profile, on corpus sets after stage 1 and on random sets of
// many curves closer than their noise.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "curve_corpus.hpp"
#include "pipeline_internal.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/runtime/model.hpp"
#include "../test_size.hpp"

namespace {

namespace calib = traction::calib;
namespace corpus = traction::corpus;
namespace fit = traction::fit;
namespace runtime = traction::runtime;

struct Found {
  int pairs = 0;      // crossing pairs, over every set
  int examined = 0;   // sets compared
};

// The bounded search against every pair's profile on one stage-1 result.
void expect_same_crossings(const calib::CurveSet& set, const calib::CalibrationOptions& o,
                           const calib::CalibrationResult& r, const std::string& what, Found& found) {
  const auto all = calib::detail::find_crossings(set, o, r, true);
  const auto bounded = calib::detail::find_crossings(set, o, r, false);
  ASSERT_EQ(bounded.size(), all.size()) << what;
  for (std::size_t p = 0; p < all.size(); ++p) {
    const auto &x = all[p], &y = bounded[p];
    EXPECT_EQ(y.a, x.a) << what;
    EXPECT_EQ(y.b, x.b) << what;
    EXPECT_EQ(y.below, x.below) << what;
    EXPECT_EQ(y.below_s, x.below_s) << what;
    EXPECT_EQ(y.below_noise, x.below_noise) << what;
    EXPECT_EQ(y.above, x.above) << what;
    EXPECT_EQ(y.above_s, x.above_s) << what;
    EXPECT_EQ(y.above_noise, x.above_noise) << what;
  }
  found.pairs += static_cast<int>(all.size());
  ++found.examined;
}

TEST(CrossingSearch, BoundedSearchFindsEveryPairsCrossingsOnCorpusSets) {
  Found found;
  const int sets = traction::test::test_size(40, 10);
  for (int index = 0; index < sets; ++index) {
    const corpus::GeneratedSet g = corpus::generate_set(20261216, index);
    for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
      calib::CalibrationOptions o;
      o.model = model;
      calib::CalibrationResult r;
      try {
        calib::detail::fit_stage1(g.set, o, r);
      } catch (const calib::detail::Refusal&) {
        continue;  // a curve without a usable fit: no crossing check
      }
      expect_same_crossings(g.set, o, r, g.describe(), found);
    }
  }
  EXPECT_GE(found.examined, traction::test::test_size(60, 15));
  EXPECT_GE(found.pairs, traction::test::test_size(10, 2));  // the corpus's crossing sets are among them
}

// n curves of one shape whose levels are spaced by about their noise, with rates, second
// terms and linear terms that differ from curve to curve, so that neighbours cross by
// little more or less than the noise and far ones do not; data over ranges of their own,
// some of them short (a pair's common range then spans few of the bound's cells, so a
// crossing can lie wholly between two of its nodes), some curves with covariances,
// some without a second opinion.
struct RandomSet {
  calib::CurveSet set;
  calib::CalibrationResult r;
};

// Steep sets: digitised curves (noise 10^-6 to 10^-5) that rise at rates of 50 to 300
// and cross within a few of the bound's cells of zero slip, where their curvature, not
// the chord between the nodes, decides whether they cross.
RandomSet random_set(corpus::Random& random, int n, runtime::CurveModel model, bool steep) {
  RandomSet s;
  s.set.file = "random.csv";
  const double noise = steep ? std::exp(random.uniform(std::log(1e-6), std::log(1e-5)))
                             : std::exp(random.uniform(std::log(2e-4), std::log(5e-3)));
  const double b0 = steep ? random.uniform(50.0, 300.0) : random.uniform(4.0, 30.0);
  for (int c = 0; c < n; ++c) {
    calib::ReferenceCurve d;
    d.label = "R" + std::to_string(c + 1);
    d.first_line = static_cast<unsigned>(2 + 30 * c);
    const bool short_range = steep ? random.uniform() < 0.8 : random.uniform() < 0.3;
    const double lo = steep || random.uniform() < 0.5 ? 0.0 : random.uniform(0.0, 0.25);
    const double hi = short_range ? lo + (steep ? random.uniform(0.002, 0.02) : random.uniform(0.01, 0.08))
                                  : random.uniform(0.3, 0.6);
    const int points = (steep ? 20 : 2) + static_cast<int>(random.uniform() * (steep ? 100 : 25));
    for (int l = 0; l < points; ++l) d.slip.push_back(lo + (hi - lo) * l / (points - 1));
    d.kappa_prime.assign(d.slip.size(), 0.0);
    s.set.curves.push_back(d);

    calib::CurveResult cr;
    cr.label = d.label;
    cr.first_line = d.first_line;
    const double level = 0.4 + noise * (c + random.uniform(-1.5, 1.5));
    fit::CurveFitSummary f;
    f.termination = fit::Termination::kConverged;
    f.params = {level, 0.7 * level * (1.0 + random.uniform(-0.05, 0.05)), b0 * (1.0 + random.uniform(-0.2, 0.2) * (steep ? 3.0 : 1.0)),
                random.uniform() < 0.5 ? 0.0 : 0.3 * level * random.uniform(), random.uniform(0.5, 3.0), 0.0};
    if (model == runtime::CurveModel::kTwoExponentialLinear || random.uniform() < 0.2)
      f.params.d = random.uniform() < 0.5 ? 0.0 : random.uniform(0.0, 0.05);
    f.rmse = noise * random.uniform(0.2, 1.0);
    if (random.uniform() < 0.5) {
      f.covariance_available = true;
      for (int i = 0; i < runtime::kParamCount; ++i)
        if (random.uniform() < 0.8) f.std_error[static_cast<std::size_t>(i)] = 0.05 * std::fabs(f.params[i]) * random.uniform();
      // A correlation matrix: the Gram matrix of random unit vectors.
      std::array<std::array<double, 3>, runtime::kParamCount> v{};
      for (auto& row : v) {
        double norm = 0.0;
        for (double& x : row) x = random.normal(), norm += x * x;
        for (double& x : row) x /= std::sqrt(norm);
      }
      for (int i = 0; i < runtime::kParamCount; ++i)
        for (int k = 0; k < runtime::kParamCount; ++k)
          f.correlation[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] =
              v[static_cast<std::size_t>(i)][0] * v[static_cast<std::size_t>(k)][0] +
              v[static_cast<std::size_t>(i)][1] * v[static_cast<std::size_t>(k)][1] +
              v[static_cast<std::size_t>(i)][2] * v[static_cast<std::size_t>(k)][2];
    }
    cr.fit = f;
    cr.shape = f;
    fit::CurveFitSummary one = f;
    one.params.c1 = one.params.b1 = 0.0;
    one.params.a0 += random.uniform(-1.0, 1.0) * noise;
    one.covariance_available = false;
    if (random.uniform() < 0.15) one.termination = fit::Termination::kInvalidInput;
    cr.one_exponential = one;
    cr.shape_one_exponential = one;
    cr.kappa_at_s1 = runtime::kappa_prime(f.params, 0.5);
    s.r.curves.push_back(cr);
  }
  return s;
}

TEST(CrossingSearch, BoundedSearchFindsEveryPairsCrossingsAmongManyCloseCurves) {
  corpus::Random random(24);
  Found found;
  for (int trial = 0; trial < 60; ++trial) {
    const runtime::CurveModel model =
        trial % 2 == 0 ? runtime::CurveModel::kTwoExponential : runtime::CurveModel::kTwoExponentialLinear;
    const RandomSet s = random_set(random, 40, model, trial % 3 == 2);
    calib::CalibrationOptions o;
    o.model = model;
    expect_same_crossings(s.set, o, s.r, "trial " + std::to_string(trial), found);
  }
  EXPECT_GE(found.pairs, 400);
}

}  // namespace

// A pair whose difference dips below -noise only between two nodes of the bound's grid
// (0 to 0.5 in 256 cells, set by a third curve): d(s) = b - a has its minimum at s*, the
// middle of a cell, where two rates 300 and 200 balance, and rises above the noise away
// from it; the pair's common range is 0.016 wide, so its own grid sees the dip. The
// bound must take the curvature between the nodes into account to keep the pair.
TEST(CrossingSearch, ACrossingBetweenTheNodesOfTheBoundIsFound) {
  const double h = 0.5 / 256, s_star = 5.5 * h, rmse = 1e-5, noise = 3.0 * rmse, dip = noise + 1e-4;
  const double ba = 300.0, bb = 200.0, c0a = 0.28;
  const double c0b = c0a * ba / bb * std::exp(-(ba - bb) * s_star);  // d'(s*) = 0
  const double k = c0a * ba * std::exp(-ba * s_star);
  const double a0 = 0.4, a0b = a0 - dip + k * (1.0 / bb - 1.0 / ba);  // d(s*) = -dip
  const auto summary = [&](const fit::Params& q) {
    fit::CurveFitSummary f;
    f.termination = fit::Termination::kConverged;
    f.params = q;
    f.rmse = rmse;
    return f;
  };
  const fit::Params qa{a0, c0a, ba, 0.0, 0.0, 0.0}, qb{a0b, c0b, bb, 0.0, 0.0, 0.0}, qc{0.9, 0.5, 10.0, 0.0, 0.0, 0.0};
  calib::CurveSet set;
  set.file = "between_nodes.csv";
  calib::CalibrationResult r;
  const std::vector<std::pair<std::string, fit::Params>> curves{{"A", qa}, {"B", qb}, {"C", qc}};
  for (const auto& [label, q] : curves) {
    calib::ReferenceCurve d;
    d.label = label;
    const double lo = label == "C" ? 0.0 : s_star - 0.008, hi = label == "C" ? 0.5 : s_star + 0.008;
    for (int l = 0; l <= 160; ++l) d.slip.push_back(lo + (hi - lo) * l / 160);
    d.kappa_prime.assign(d.slip.size(), 0.0);
    set.curves.push_back(d);
    calib::CurveResult c;
    c.label = label;
    c.fit = c.shape = summary(q);  // no second opinion (its one-exponential fits unusable)
    r.curves.push_back(c);
  }
  // The dip is wholly between the nodes around s*: there b - a is within the noise.
  const double d_at = runtime::kappa_prime(qb, s_star) - runtime::kappa_prime(qa, s_star);
  ASSERT_NEAR(d_at, -dip, 1e-12);
  for (double node : {5.0 * h, 6.0 * h}) {
    const double d = runtime::kappa_prime(qb, node) - runtime::kappa_prime(qa, node);
    ASSERT_GT(d, -noise) << node;
  }
  const calib::CalibrationOptions o;
  const auto all = calib::detail::find_crossings(set, o, r, true);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].a->label, "A");
  EXPECT_NEAR(all[0].below_s, s_star, 1e-4);
  Found found;
  expect_same_crossings(set, o, r, "between the nodes", found);
}
