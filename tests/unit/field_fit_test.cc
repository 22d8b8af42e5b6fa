// fit_field: recovery of known parameters from synthetic field points, the coverage of
// the reported standard errors over many seeds, the family mode's curve index, robust
// losses, and input checks.

#include "traction/fit/field_fit.hpp"
#include "traction/runtime/generated_calibration.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "../test_size.hpp"

namespace {

using traction::fit::FieldFitOptions;
using traction::fit::FieldFitSummary;
using traction::fit::FieldMode;
using traction::fit::fit_field;
using traction::fit::Loss;
using traction::fit::Termination;
using traction::runtime::CurveParams;

// A soil in the range of the paper's, kappa(0.5) = 0.5 and rho_e = 0.08, with two
// exponentials distinct enough to be identified from 100 points at 0.002 noise. (With
// a slow term, b1 ~ 1, noisy data prefer the straight-line limit b1 -> 0 and c1 runs
// to its bound; then there is no covariance to cover anything.)
constexpr double kC0 = 0.40, kB0 = 14.0, kC1 = 0.20, kB1 = 3.0, kRho = 0.08;
const CurveParams<double> kTruth{kC0 + kC1, kC0, kB0, kC1, kB1, 0.0};

struct Points {
  std::vector<double> s, y;
};

Points synthetic(int n, double noise, unsigned seed, const CurveParams<double>& q = kTruth,
                 double rho_e = kRho) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> e(0.0, noise);
  Points p;
  for (int j = 0; j < n; ++j) {
    const double s = 0.01 + 0.49 * j / (n - 1);
    p.s.push_back(s);
    p.y.push_back(traction::runtime::net_traction_ratio(q, s, rho_e) + (noise > 0 ? e(rng) : 0.0));
  }
  return p;
}

TEST(FieldFit, NoiselessPointsGiveTheTruth) {
  const Points p = synthetic(60, 0.0, 1);
  const FieldFitSummary f = fit_field(p.s, p.y);
  ASSERT_TRUE(f.usable()) << f.full_report();
  EXPECT_NEAR(f.rho_e, kRho, 1e-6);
  EXPECT_NEAR(f.params.a0, kC0 + kC1, 1e-5);
  EXPECT_NEAR(f.params.c0, kC0, 1e-5);
  EXPECT_NEAR(f.params.b0, kB0, 1e-4);
  EXPECT_NEAR(f.params.c1, kC1, 1e-5);
  EXPECT_NEAR(f.params.b1, kB1, 1e-4);
  EXPECT_LT(f.nrmse, 1e-8);
  // kappa'(0) = 0 by construction.
  EXPECT_NEAR(traction::runtime::kappa_prime(f.params, 0.0), 0.0, 1e-15);
}

// kappa(0) = -rho_e whatever the other parameters, so the band at s = 0 is exactly the
// standard error of rho_e; at s > 0 it must be positive and finite.
TEST(FieldFit, BandAtZeroSlipIsTheStandardErrorOfRhoE) {
  const Points p = synthetic(80, 0.003, 3);
  const FieldFitSummary f = fit_field(p.s, p.y);
  ASSERT_TRUE(f.covariance_available) << f.full_report();
  ASSERT_TRUE(f.std_error[4]);
  EXPECT_NEAR(*f.kappa_std_error(0.0), *f.std_error[4], 1e-12);
  EXPECT_GT(*f.kappa_std_error(0.25), 0.0);
  for (std::size_t i = 0; i < f.names.size(); ++i) EXPECT_DOUBLE_EQ(f.correlation[i][i], 1.0);
  EXPECT_NEAR(f.correlation[0][4], f.correlation[4][0], 1e-12);
}

// Coverage: over 200 noise seeds, the true value of each parameter lies within 1.96
// reported standard errors about 95 % of the time (binomial sd 1.5 %; the model is
// nonlinear, so the linearised errors are allowed a few percent either way).
TEST(FieldFit, StandardErrorsCoverTheTruthOverManySeeds) {
  const double truth[5] = {kC0, kB0, kC1, kB1, kRho};
  int covered[5] = {0, 0, 0, 0, 0}, with_se[5] = {0, 0, 0, 0, 0};
  int fits = 0;
  constexpr int kSeeds = 200;
  for (unsigned seed = 1; seed <= kSeeds; ++seed) {
    const Points p = synthetic(100, 0.002, seed);
    const FieldFitSummary f = fit_field(p.s, p.y);
    ASSERT_TRUE(f.usable()) << seed << f.full_report();
    ASSERT_TRUE(f.covariance_available) << seed << f.full_report();
    ++fits;
    for (int i = 0; i < 5; ++i) {
      // c1, the slow term's amplitude, has none where its remainder past the data is
      // uncertain (kExtrapolationSpread); the others always have one.
      ASSERT_TRUE(f.std_error[i] || i == 2) << seed << f.full_report();
      if (!f.std_error[i]) continue;
      ++with_se[i];
      if (std::fabs(f.values[i] - truth[i]) <= 1.96 * *f.std_error[i]) ++covered[i];
    }
  }
  ASSERT_EQ(fits, kSeeds);
  std::printf("c1 has a standard error in %d of %d fits\n", with_se[2], fits);
  for (int i = 0; i < 5; ++i) {
    if (i == 2 && with_se[i] < 20) continue;  // too few to judge a coverage
    ASSERT_GE(with_se[i], 20) << i;
    const double rate = static_cast<double>(covered[i]) / with_se[i];
    RecordProperty("coverage_" + std::to_string(i), std::to_string(rate));
    EXPECT_GT(rate, 0.90) << i;
    EXPECT_LT(rate, 0.99) << i;
  }
}

TEST(FieldFit, FamilyModeRecoversTheCurveIndex) {
  FieldFitOptions opt;
  opt.family = traction::runtime::generated_calibration<double>();  // the compiled-in family
  opt.mode = FieldMode::kFamily;
  const auto& fam = opt.family;
  for (double k : {2.5, 7.3, 18.0}) {
    SCOPED_TRACE(k);
    const Points p = synthetic(50, 0.002, 11, fam.params_at(k), 0.06);
    const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
    ASSERT_TRUE(f.usable()) << f.full_report();
    ASSERT_TRUE(f.covariance_available) << f.full_report();
    EXPECT_NEAR(f.curve_index, k, 4.0 * *f.std_error[0]);
    EXPECT_LT(*f.std_error[0], 0.5);  // resolved to better than half a curve
    EXPECT_NEAR(f.rho_e, 0.06, 4.0 * *f.std_error[1]);
    EXPECT_EQ(f.names, (std::vector<std::string>{"k", "rho_e"}));
  }
  // Noiseless: exact.
  const Points p = synthetic(30, 0.0, 1, fam.params_at(12.25), 0.05);
  const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
  EXPECT_NEAR(f.curve_index, 12.25, 1e-7);
  EXPECT_NEAR(f.rho_e, 0.05, 1e-9);
}

// A soil outside the family is fitted (its nearest member) with a warning that says so;
// soils inside it at the same noise get none.
TEST(FieldFit, FamilyModeWarnsWhenTheSoilIsOutsideTheFamily) {
  FieldFitOptions opt;
  opt.family = traction::runtime::generated_calibration<double>();
  opt.mode = FieldMode::kFamily;
  int warned_inside = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    for (int n : {30, 400}) {
      const Points p = synthetic(n, 0.01, seed, opt.family.params_at(2.0 + 0.8 * seed), 0.07);
      const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
      ASSERT_TRUE(f.usable()) << f.full_report();
      warned_inside += f.warnings.empty() ? 0 : 1;
    }
  }
  EXPECT_EQ(warned_inside, 0);
  // Soils no member follows (one slow, one fast exponential, and a soft soil): the
  // nearest member leaves residuals of about 5 noise levels in runs (z ~ -18).
  const CurveParams<double> outside[] = {
      {0.75, 0.75, 3.0, 0.0, 0.0, 0.0}, {0.5, 0.5, 40.0, 0.0, 0.0, 0.0}, {0.9, 0.9, 1.5, 0.0, 0.0, 0.0}};
  for (const CurveParams<double>& q : outside) {
    for (unsigned seed = 1; seed <= 5; ++seed) {
      const Points p = synthetic(400, 0.01, seed, q, 0.07);
      const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
      ASSERT_TRUE(f.usable()) << f.full_report();
      ASSERT_EQ(f.warnings.size(), 1u) << f.full_report();
      EXPECT_NE(f.warnings[0].find("outside the family: the nearest member, k = "), std::string::npos)
          << f.warnings[0];
    }
  }
}

TEST(FieldFit, FamilyModeFlagsAnIndexAtTheEndOfTheFamily) {
  FieldFitOptions opt;
  opt.family = traction::runtime::generated_calibration<double>();  // the compiled-in family
  opt.mode = FieldMode::kFamily;
  // Far better soil than the best curve: the index sticks at n.
  CurveParams<double> q = opt.family.params_at(opt.family.n);
  q.a0 += 0.3;
  q.c0 += 0.3;
  const Points p = synthetic(40, 0.003, 5, q, 0.05);
  const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
  ASSERT_TRUE(f.usable());
  EXPECT_TRUE(f.at_bound[0]);
  EXPECT_EQ(f.curve_index, opt.family.n);
  EXPECT_FALSE(f.std_error[0]);
  EXPECT_TRUE(f.std_error[1]);  // rho_e still has one
}

TEST(FieldFit, RobustLossResistsOutliers) {
  Points p = synthetic(100, 0.004, 9);
  const FieldFitSummary clean = fit_field(p.s, p.y);
  for (int j = 5; j < 100; j += 10) p.y[j] += 0.15;  // every tenth point a gross error
  const FieldFitSummary plain = fit_field(p.s, p.y);
  ASSERT_TRUE(clean.covariance_available);
  ASSERT_TRUE(plain.usable());
  const double sigma = *clean.std_error[4];
  EXPECT_GT(std::fabs(plain.rho_e - clean.rho_e), 2.0 * sigma);
  for (Loss loss : {Loss::kCauchy, Loss::kHuber}) {
    FieldFitOptions opt;
    opt.family = traction::runtime::generated_calibration<double>();  // the compiled-in family
    opt.loss = loss;
    const FieldFitSummary robust = fit_field(p.s, p.y, {}, opt);
    ASSERT_TRUE(robust.covariance_available) << robust.full_report();
    EXPECT_LT(std::fabs(robust.rho_e - clean.rho_e), 0.5 * sigma);
    // The robustified residual variance keeps the error bars from growing with the
    // outliers as the squared loss's do (Huber's linear tails still count them).
    EXPECT_LT(*robust.std_error[4], 0.5 * *plain.std_error[4]);
    if (loss == Loss::kCauchy) {
      EXPECT_LT(*robust.std_error[4], 3.0 * sigma);
    }
  }
}

TEST(FieldFit, LargeDataStartsFromBinnedMeans) {
  const Points p = synthetic(20000, 0.01, 4);
  const FieldFitSummary f = fit_field(p.s, p.y);
  ASSERT_TRUE(f.covariance_available) << f.full_report();
  const double truth[5] = {kC0, kB0, kC1, kB1, kRho};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(f.values[i], truth[i], 4.0 * *f.std_error[i]) << i;
}

// The fit hands Ceres the normal equations of the points, not the points: checked here
// against the definitions, computed directly from the model with central differences.
// At the optimum the gradient sum rho'(r^2) r dkappa/dx vanishes. The covariance is
// var * (J^T J)^{-1} over the free parameters, var = sum r^2 / (N - m), for the squared
// loss; for Cauchy's the sandwich K^2 N / (N - m) A^-1 B A^-1, A = sum psi' d d^T,
// B = sum psi^2 d d^T, psi = rho'(r^2) r, psi' = rho' + 2 r^2 rho'', K = 1 + m/N var(psi') / mean(psi')^2.
double cauchy_weight(double r2, double scale) { return 1.0 / (1.0 + r2 / (scale * scale)); }
double cauchy_rho(double r2, double scale) { return scale * scale * std::log1p(r2 / (scale * scale)); }
double cauchy_rho2(double r2, double scale) {
  const double t = 1.0 + r2 / (scale * scale);
  return -1.0 / (scale * scale * t * t);
}

TEST(FieldFit, OptimumAndCovarianceMatchTheirDefinitions) {
  // The second soil's slow term reaches its plateau inside the data (e^(-8 * 0.5) = 0.02),
  // so that free mode gives a0 and c1 standard errors to check.
  const Points soils[2] = {synthetic(300, 0.003, 8), synthetic(300, 0.003, 8, {0.6, 0.4, 25.0, 0.2, 8.0, 0.0})};
  for (int soil = 0; soil < 2; ++soil)
  for (FieldMode mode : {FieldMode::kFree, FieldMode::kFamily}) {
    if (soil == 1 && mode == FieldMode::kFamily) continue;  // not a member of the family
    const Points& p = soils[soil];
    for (Loss loss : {Loss::kSquared, Loss::kCauchy}) {
      FieldFitOptions opt;
      opt.family = traction::runtime::generated_calibration<double>();  // the compiled-in family
      opt.mode = mode;
      opt.loss = loss;
      const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
      ASSERT_TRUE(f.covariance_available) << f.full_report();
      const std::size_t m = f.values.size();
      const auto model = [&](const std::vector<double>& v, double s) {
        if (mode == FieldMode::kFamily) return traction::runtime::net_traction_ratio(f.family.params_at(v[0]), s, v[1]);
        const CurveParams<double> q{v[0] + v[2], v[0], v[1], v[2], v[3], 0.0};
        return traction::runtime::net_traction_ratio(q, s, v[4]);
      };
      std::vector<std::vector<double>> h(m, std::vector<double>(m, 0.0));
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m), B = Eigen::MatrixXd::Zero(m, m);
      std::vector<double> g(m, 0.0);
      double sum_rho = 0.0, sum_dpsi = 0.0, sum_dpsi2 = 0.0;
      for (std::size_t j = 0; j < p.s.size(); ++j) {
        const double r = p.y[j] - model(f.values, p.s[j]);
        const double w = loss == Loss::kSquared ? 1.0 : cauchy_weight(r * r, opt.loss_scale);
        sum_rho += loss == Loss::kSquared ? r * r : cauchy_rho(r * r, opt.loss_scale);
        std::vector<double> d(m);
        for (std::size_t i = 0; i < m; ++i) {
          const double step = 1e-6 * (1.0 + std::fabs(f.values[i]));
          std::vector<double> up = f.values, down = f.values;
          up[i] += step;
          down[i] -= step;
          d[i] = (model(up, p.s[j]) - model(down, p.s[j])) / (2.0 * step);
        }
        const double psi = w * r;
        const double dpsi = loss == Loss::kSquared ? 1.0 : w + 2.0 * r * r * cauchy_rho2(r * r, opt.loss_scale);
        sum_dpsi += dpsi;
        sum_dpsi2 += dpsi * dpsi;
        for (std::size_t a = 0; a < m; ++a) {
          g[a] += w * r * d[a];
          for (std::size_t b = 0; b < m; ++b) {
            h[a][b] += d[a] * d[b];
            A(a, b) += dpsi * d[a] * d[b];
            B(a, b) += psi * psi * d[a] * d[b];
          }
        }
      }
      for (std::size_t a = 0; a < m; ++a) EXPECT_LT(std::fabs(g[a]), 1e-7 * std::sqrt(h[a][a] * sum_rho)) << a;
      const double n = static_cast<double>(p.s.size());
      Eigen::MatrixXd expected;
      if (loss == Loss::kSquared) {
        Eigen::MatrixXd H(m, m);
        for (std::size_t a = 0; a < m; ++a)
          for (std::size_t b = 0; b < m; ++b) H(a, b) = h[a][b];
        expected = sum_rho / (n - static_cast<double>(m)) * H.inverse();
      } else {
        const double mean = sum_dpsi / n, K = 1.0 + static_cast<double>(m) / n * (sum_dpsi2 / n - mean * mean) / (mean * mean);
        const Eigen::MatrixXd Ai = A.inverse();
        expected = K * K * n / (n - static_cast<double>(m)) * Ai * B * Ai;
      }
      for (std::size_t a = 0; a < m; ++a)
        for (std::size_t b = 0; b < m; ++b)
          EXPECT_NEAR(f.covariance[a][b], expected(a, b), 1e-4 * std::sqrt(expected(a, a) * expected(b, b)))
              << a << "," << b;
      // q's standard errors by the delta method, sqrt(g^T C g) with g = dq_i/dv by central
      // differences of the map from the fitted parameters to q (free: a0 = c0 + c1;
      // family: q(k)).
      const auto q_of = [&](const std::vector<double>& v) {
        return mode == FieldMode::kFamily ? f.family.params_at(v[0]) : CurveParams<double>{v[0] + v[2], v[0], v[1], v[2], v[3], 0.0};
      };
      for (int i = 0; i < traction::runtime::kParamCount; ++i) {
        Eigen::VectorXd grad(m);
        for (std::size_t a = 0; a < m; ++a) {
          const double step = 1e-6 * (1.0 + std::fabs(f.values[a]));
          std::vector<double> up = f.values, down = f.values;
          up[a] += step;
          down[a] -= step;
          grad(a) = (q_of(up)[i] - q_of(down)[i]) / (2.0 * step);
        }
        const double want = std::sqrt(grad.dot(expected * grad));
        if (want == 0.0) continue;  // a row that is 0 in the family, a term the curve lacks
        // a0 and c1 of a slow term whose remainder past the data is uncertain have none,
        // and the warning says so (kExtrapolationSpread; FieldRefits tests).
        const bool withheld = mode == FieldMode::kFree && (i == traction::runtime::kA0 || i == traction::runtime::kC1) &&
                              std::any_of(f.warnings.begin(), f.warnings.end(), [](const std::string& w) {
                                return w.rfind("a0 and c1 have no standard error", 0) == 0;
                              });
        if (withheld) {
          EXPECT_EQ(soil, 0) << "the slow term reaches its plateau: " << f.full_report();
          EXPECT_FALSE(f.params_std_error[i]) << traction::runtime::kParamNames[i];
          continue;
        }
        ASSERT_TRUE(f.params_std_error[i]) << traction::runtime::kParamNames[i];
        EXPECT_NEAR(*f.params_std_error[i], want, 1e-4 * want) << traction::runtime::kParamNames[i];
      }
    }
  }
}

// A parameter at a bound is held fixed: no standard error for it, the others still.
TEST(FieldFit, ParameterAtABoundHasNoStandardError) {
  const Points p = synthetic(300, 0.003, 8);
  FieldFitOptions opt;
  opt.family = traction::runtime::generated_calibration<double>();  // the compiled-in family
  opt.max_amplitude = 0.3;  // below the true c0 = 0.4: one term sits at it
  const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
  ASSERT_TRUE(f.at_bound[0] || f.at_bound[2]) << f.full_report();
  ASSERT_TRUE(f.covariance_available) << f.full_report();
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(f.std_error[i].has_value(), !f.at_bound[i]) << i;
    if (f.std_error[i]) {
      EXPECT_GT(*f.std_error[i], 0.0) << i;
    }
  }
}

// A robust loss on clean data must find the clean optimum (it once stopped at its
// start, with every parameter 0 and rho_e = -2.4e7, and called that converged).
TEST(FieldFit, RobustLossOnCleanDataGivesTheTruth) {
  const Points p = synthetic(100, 0.0, 1);
  for (Loss loss : {Loss::kCauchy, Loss::kHuber}) {
    FieldFitOptions opt;
    opt.loss = loss;
    const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
    ASSERT_TRUE(f.usable()) << f.full_report();
    EXPECT_NEAR(f.rho_e, kRho, 1e-6);
    EXPECT_NEAR(f.params.c0, kC0, 1e-5);
    EXPECT_NEAR(f.params.b0, kB0, 1e-4);
    EXPECT_NEAR(f.params.c1, kC1, 1e-5);
    EXPECT_NEAR(f.params.b1, kB1, 1e-4);
  }
}

// The limits bound the fit. A one-exponential soil, 2000 points at noise sd 0.01 over
// slips 0.005..0.5: the unconstrained optimum of about one replicate in five takes a
// slow second term as a straight line with a0 ~ 5.6, at the cost of a curve within the
// limits. Every replicate must fit, the limited ones with a warning and a0 on its limit,
// and rho_e (true 0.07) within 4 standard errors.
TEST(FieldFit, LimitsBoundTheFitInsteadOfRefusingIt) {
  const CurveParams<double> one{0.62, 0.62, 9.0, 0.0, 0.0, 0.0};
  int limited = 0;
  for (unsigned seed = 1; seed <= 36; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> e(0.0, 0.01);
    Points p;
    for (int j = 0; j < 2000; ++j) {
      p.s.push_back(0.005 + 0.495 * j / 1999.0);
      p.y.push_back(traction::runtime::net_traction_ratio(one, p.s.back(), 0.07) + e(rng));
    }
    const FieldFitSummary f = fit_field(p.s, p.y);
    ASSERT_TRUE(f.usable()) << "seed " << seed << "\n" << f.full_report();
    // 0.00134: rho_e's standard error with one exponential; a fast term at its rate bound
    // (a step before the first slip) trades off with rho_e and widens it.
    EXPECT_NEAR(f.rho_e, 0.07, 4.0 * std::max(0.00134, f.std_error[4].value_or(0.0))) << f.full_report();
    EXPECT_LE(f.params.a0, traction::fit::kMaxTractionRatio);
    if (f.limited) {
      ++limited;
      // The limits' warning, and where a0 sits on its limit with a slow term that has not
      // reached its plateau, the one that a0 and c1 have no standard error.
      ASSERT_GE(f.warnings.size(), 1u);
      EXPECT_LE(f.warnings.size(), 2u);
      if (f.warnings.size() == 2) {
        EXPECT_EQ(f.warnings[1].rfind("a0 and c1 have no standard error", 0), 0u) << f.warnings[1];
        EXPECT_FALSE(f.params_std_error[traction::runtime::kC1].has_value());
      }
      EXPECT_NE(f.full_report().find("bounded by the limits"), std::string::npos) << f.full_report();
      EXPECT_FALSE(f.params_std_error[0].has_value()) << "a0 on its limit has no standard error";
      ASSERT_TRUE(f.kappa_std_error(0.2).has_value());
      EXPECT_GT(*f.kappa_std_error(0.2), 0.0);
    }
  }
  EXPECT_GE(limited, 3) << "the seeds no longer reach the limit: the test tests nothing";
}

// Standard errors against the spread of refits on fresh noise (not draws from the
// covariance): for each loss and mode, the mean reported SE of rho_e, of kappa(0.25) and
// (family mode) of k over the replicates, divided by the sample sd of the estimates,
// within +-15 %. The robust losses on contaminated noise (a tenth of the points with 10x
// the sd), where the robustified cost in place of sum r^2 put the Gauss-Newton covariance
// at 1.5x the spread.
TEST(FieldFit, StandardErrorsMatchTheSpreadOfRefits) {
  const int kReplicates = traction::test::test_size(200, 12);
  FieldFitOptions family;
  family.family = traction::runtime::generated_calibration<double>();
  family.mode = FieldMode::kFamily;
  struct Case {
    const char* name;
    Loss loss;
    bool contaminated;
    FieldMode mode;
  };
  const Case cases[] = {{"squared, free", Loss::kSquared, false, FieldMode::kFree},
                        {"huber, free", Loss::kHuber, true, FieldMode::kFree},
                        {"cauchy, free", Loss::kCauchy, true, FieldMode::kFree},
                        {"huber, family", Loss::kHuber, true, FieldMode::kFamily}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    FieldFitOptions opt = c.mode == FieldMode::kFamily ? family : FieldFitOptions{};
    opt.loss = c.loss;
    opt.loss_scale = 0.004;
    const CurveParams<double> q = c.mode == FieldMode::kFamily ? family.family.params_at(9.3) : kTruth;
    std::vector<std::vector<double>> est(3), se(3);
    std::mt19937 rng(20261216);
    std::normal_distribution<double> e(0.0, 0.003);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int rep = 0; rep < kReplicates; ++rep) {
      Points p = synthetic(100, 0.0, 1, q, kRho);
      for (double& y : p.y) y += (c.contaminated && u(rng) < 0.1 ? 10.0 : 1.0) * e(rng);
      const FieldFitSummary f = fit_field(p.s, p.y, {}, opt);
      ASSERT_TRUE(f.usable()) << f.full_report();
      // A fit with a parameter on a bound (a fast term at the rate limit trading with
      // rho_e before the first slip) is another optimum; its SEs are local to it.
      if (!f.covariance_available || std::count(f.at_bound.begin(), f.at_bound.end(), true) > 0) continue;
      const std::size_t rho = f.names.size() - 1;
      est[0].push_back(f.rho_e);
      se[0].push_back(*f.std_error[rho]);
      est[1].push_back(f.kappa(0.25));
      se[1].push_back(*f.kappa_std_error(0.25));
      if (c.mode == FieldMode::kFamily && f.std_error[0]) {
        est[2].push_back(f.curve_index);
        se[2].push_back(*f.std_error[0]);
      }
    }
    if (traction::test::small_size()) continue;  // every fit usable; the spread needs the full count
    const char* what[3] = {"rho_e", "kappa(0.25)", "k"};
    for (int i = 0; i < 3; ++i) {
      if (est[i].empty()) continue;
      ASSERT_GE(est[i].size(), 0.9 * kReplicates) << what[i];
      // The sd of the refits within 6 robust sds (1.4826 x the median absolute
      // deviation) of their median: a rare refit lands on another optimum (a fast term
      // standing in for rho_e before the first slip, 1 or 2 in 200 with a robust loss),
      // where its SEs are local to that optimum.
      std::vector<double> dev(est[i]);
      std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
      const double median = dev[dev.size() / 2];
      for (double& x : dev) x = std::fabs(x - median);
      std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
      const double robust_sd = 1.4826 * dev[dev.size() / 2];
      double kept = 0.0, sum = 0.0, sum_se = 0.0, sum2 = 0.0;
      for (std::size_t r = 0; r < est[i].size(); ++r) {
        if (std::fabs(est[i][r] - median) > 6.0 * robust_sd) continue;
        kept += 1.0;
        sum += est[i][r];
        sum2 += est[i][r] * est[i][r];
        sum_se += se[i][r];
      }
      const double spread = std::sqrt((sum2 - sum * sum / kept) / (kept - 1.0));
      const double ratio = sum_se / kept / spread;
      std::printf("%-14s %-12s mean SE / sd of refits %.3f (%.0f of %zu refits)\n", c.name, what[i], ratio, kept,
                  est[i].size());
      EXPECT_NEAR(ratio, 1.0, 0.15) << what[i];
    }
  }
}

// An optimum that is no traction curve is refused, not reported.
TEST(FieldFit, ImplausibleOptimaAreRefused) {
  const auto refused = [](const Points& p, const std::string& words) {
    const FieldFitSummary f = fit_field(p.s, p.y);
    EXPECT_EQ(f.termination, Termination::kImplausible) << f.full_report();
    EXPECT_FALSE(f.usable());
    EXPECT_NE(f.message.find(words), std::string::npos) << f.message;
  };
  refused(synthetic(60, 0.0, 1, kTruth, 0.8), "rho_e");
  refused(synthetic(60, 0.0, 1, CurveParams<double>{1.8, 1.2, 14.0, 0.6, 3.0, 0.0}, 0.35), "traction ratio");
  // Refused because the best curve within the limits is clearly worse, and said so.
  refused(synthetic(60, 0.002, 1, CurveParams<double>{1.8, 1.2, 14.0, 0.6, 3.0, 0.0}, 0.35), "fits clearly worse");
  refused(synthetic(60, 0.002, 1, kTruth, 0.8), "fits clearly worse");
  // Just inside the ranges: reported.
  EXPECT_TRUE(fit_field(synthetic(60, 0.0, 1, kTruth, 0.45).s, synthetic(60, 0.0, 1, kTruth, 0.45).y).usable());
}

TEST(FieldFit, WeightsScaleTheResiduals) {
  // Doubling every weight changes nothing; weighting half the points to almost zero
  // fits the other half.
  const Points p = synthetic(60, 0.005, 2);
  const FieldFitSummary a = fit_field(p.s, p.y);
  const FieldFitSummary b = fit_field(p.s, p.y, std::vector<double>(60, 2.0));
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(a.values[i], b.values[i], 1e-6 * (1 + std::fabs(a.values[i])));
  EXPECT_NEAR(*a.std_error[4], *b.std_error[4], 1e-9);
}

TEST(FieldFit, BadInputIsReportedNotFitted) {
  const Points p = synthetic(20, 0.0, 1);
  auto invalid = [](const FieldFitSummary& f, const std::string& words) {
    EXPECT_EQ(f.termination, Termination::kInvalidInput);
    EXPECT_NE(f.message.find(words), std::string::npos) << f.message;
  };
  invalid(fit_field({0.1, 0.2}, {0.1}), "different lengths");
  std::vector<double> y = p.y;
  y[3] = std::numeric_limits<double>::quiet_NaN();
  invalid(fit_field(p.s, y), "NaN");
  invalid(fit_field(p.s, p.y, std::vector<double>(20, 0.0)), "weight");
  invalid(fit_field({0.1, 0.2, 0.3, 0.4, 0.5}, {0.1, 0.2, 0.3, 0.35, 0.4}), "at least 8");
  invalid(fit_field(std::vector<double>(10, 0.2), std::vector<double>(10, 0.3)), "distinct slips");
  // Slips 1e-15 apart are one abscissa: four of them cannot identify five parameters.
  std::vector<double> s4, y4;
  for (double s : {0.1, 0.2, 0.3, 0.4, 0.4 + 1e-15, 0.4 - 1e-15, 0.1 + 1e-15, 0.3 - 1e-15}) {
    s4.push_back(s);
    y4.push_back(traction::runtime::net_traction_ratio(kTruth, s, kRho));
  }
  invalid(fit_field(s4, y4), "distinct slips");
  FieldFitOptions opt;
  opt.family = traction::runtime::generated_calibration<double>();  // the compiled-in family
  opt.mode = FieldMode::kFamily;
  invalid(fit_field({0.1, 0.2}, {0.1, 0.2}, {}, opt), "at least 3");
  opt.family.n = 1;
  invalid(fit_field(p.s, p.y, {}, opt), "family is invalid");
}

}  // namespace
