// R^2, adjusted R^2, reduced chi^2, the correlations a degenerate-fit warning names and user start values of the
// curve fits, against independent computations: at a least-squares optimum whose
// amplitudes and offset are free, the residuals are orthogonal to the fitted values and
// to a constant, so R^2 equals the squared (weighted) correlation of data and fit; the
// correlations come from a central-difference Jacobian.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "traction_source_paths.hpp"
#include "curve_corpus.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/curve_fit.hpp"
#include "../test_size.hpp"

namespace {

namespace fit = traction::fit;
namespace rt = traction::runtime;
constexpr int kP = rt::kParamCount;

// Weighted squared correlation of y and yhat.
double squared_correlation(const std::vector<double>& y, const std::vector<double>& yhat, const std::vector<double>& w) {
  double sw = 0, my = 0, mf = 0;
  for (std::size_t j = 0; j < y.size(); ++j) sw += w[j], my += w[j] * y[j], mf += w[j] * yhat[j];
  my /= sw, mf /= sw;
  double syy = 0, sff = 0, syf = 0;
  for (std::size_t j = 0; j < y.size(); ++j) {
    syy += w[j] * (y[j] - my) * (y[j] - my);
    sff += w[j] * (yhat[j] - mf) * (yhat[j] - mf);
    syf += w[j] * (y[j] - my) * (yhat[j] - mf);
  }
  return syf * syf / (syy * sff);
}

// Whether every amplitude that contributes (and a0) is free: the orthogonality above holds.
bool linear_part_free(const fit::CurveFitSummary& f) {
  for (int i : {rt::kA0, rt::kC0, rt::kC1, rt::kD})
    if (f.params[i] != 0.0 && !f.is_free(i)) return false;
  return f.is_free(rt::kA0);
}

TEST(FitStatistics, RSquaredIsTheSquaredCorrelationOfDataAndFitOnACorpus) {
  std::mt19937_64 rng(20261222);
  std::uniform_real_distribution<double> weight(0.2, 5.0);
  int compared = 0;
  double worst = 0.0;
  for (int i = 0; i < 40; ++i) {
    const auto c = traction::corpus::generate_curve(20261222, i);
    std::vector<double> w(c.slip.size(), 1.0);
    if (i % 2 == 1) {  // every other curve weighted, the weights scaled to mean 1 as the readers do
      double sum = 0.0;
      for (double& x : w) sum += (x = weight(rng));
      for (double& x : w) x *= static_cast<double>(w.size()) / sum;
    }
    const fit::CurveFitSummary f = fit::fit_curve(c.slip, c.kappa_prime, i % 2 ? w : std::vector<double>{});
    ASSERT_TRUE(f.usable()) << c.describe();
    if (!linear_part_free(f)) continue;
    std::vector<double> yhat;
    double rss = 0.0;
    int p = 0;
    for (std::size_t j = 0; j < c.slip.size(); ++j) {
      yhat.push_back(rt::kappa_prime(f.params, c.slip[j]));
      rss += w[j] * (c.kappa_prime[j] - yhat.back()) * (c.kappa_prime[j] - yhat.back());
    }
    for (int k = 0; k < kP; ++k) p += f.is_free(k) ? 1 : 0;
    const double n = static_cast<double>(c.slip.size());
    const double r2 = squared_correlation(c.kappa_prime, yhat, w);
    // Noiseless curves fit to rounding (1 - R^2 near 1e-16): an absolute floor.
    const double tol = std::max(1e-6 * (1.0 - r2), 1e-12);
    worst = std::max(worst, std::fabs((1.0 - f.goodness.r2) - (1.0 - r2)) / std::max(1.0 - r2, 1e-12));
    EXPECT_NEAR(1.0 - f.goodness.r2, 1.0 - r2, tol) << c.describe();
    EXPECT_NEAR(f.goodness.adjusted_r2, 1.0 - (1.0 - r2) * (n - 1.0) / (n - p), tol) << c.describe();
    EXPECT_NEAR(f.goodness.reduced_chi2, rss / (n - p), 1e-9 * rss / (n - p)) << c.describe();
    ++compared;
  }
  EXPECT_GE(compared, 20);
  RecordProperty("worst_relative_difference_of_1_minus_r2", std::to_string(worst));
  std::printf("compared %d curves, worst relative difference of 1 - R^2: %.3g\n", compared, worst);
}

TEST(FitStatistics, UndefinedWhereThereAreNoDegreesOfFreedomOrNoSpread) {
  const fit::GoodnessOfFit flat = fit::goodness_of_fit(0.0, {0.3, 0.3, 0.3}, {}, 1);
  EXPECT_TRUE(std::isnan(flat.r2));
  EXPECT_TRUE(std::isnan(flat.adjusted_r2));
  EXPECT_EQ(flat.reduced_chi2, 0.0);
  const fit::GoodnessOfFit saturated = fit::goodness_of_fit(0.0, {0.1, 0.2, 0.4}, {}, 3);
  EXPECT_EQ(saturated.r2, 1.0);
  EXPECT_TRUE(std::isnan(saturated.adjusted_r2));
  EXPECT_TRUE(std::isnan(saturated.reduced_chi2));
  // By hand: y = 0, 1, 2 (mean 1, TSS 2), RSS 0.5, p = 2: R^2 0.75, adjusted
  // 1 - 0.25 * 2 / 1 = 0.5, chi^2 0.5 / 1; weights 1, 2, 1: mean 1, TSS 2 again.
  const fit::GoodnessOfFit hand = fit::goodness_of_fit(0.5, {0.0, 1.0, 2.0}, {}, 2);
  EXPECT_DOUBLE_EQ(hand.r2, 0.75);
  EXPECT_DOUBLE_EQ(hand.adjusted_r2, 0.5);
  EXPECT_DOUBLE_EQ(hand.reduced_chi2, 0.5);
  EXPECT_DOUBLE_EQ(fit::goodness_of_fit(0.5, {0.0, 1.0, 2.0}, {1.0, 2.0, 1.0}, 2).r2, 0.75);
}

// Correlations of the free parameters from s^2 (J^T J)^-1, J by central differences.
Eigen::MatrixXd central_difference_correlation(const fit::CurveFitSummary& f, const std::vector<double>& s,
                                               std::vector<int>& free) {
  free.clear();
  for (int i = 0; i < kP; ++i)
    if (f.is_free(i)) free.push_back(i);
  Eigen::MatrixXd J(static_cast<Eigen::Index>(s.size()), static_cast<Eigen::Index>(free.size()));
  for (std::size_t j = 0; j < s.size(); ++j)
    for (std::size_t c = 0; c < free.size(); ++c) {
      const int i = free[c];
      const double h = 1e-6 * std::max(1.0, std::fabs(f.params[i]));
      fit::Params up = f.params, down = f.params;
      up[i] += h, down[i] -= h;
      J(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(c)) =
          (rt::kappa_prime(up, s[j]) - rt::kappa_prime(down, s[j])) / (2.0 * h);
    }
  const Eigen::MatrixXd cov = (J.transpose() * J).inverse();
  const Eigen::VectorXd d = cov.diagonal().cwiseSqrt().cwiseInverse();
  return d.asDiagonal() * cov * d.asDiagonal();
}

// A degenerate-fit warning names, with each undetermined parameter (SE above 100 %, or
// a term whose 95 % interval contains 0), exactly the free parameters whose
// central-difference correlation with it exceeds 0.99 in magnitude; a high correlation
// between parameters the points determine is not warned about. Counts the curves of r of
// each kind: {undetermined with a correlated partner, correlated yet determined}.
std::array<int, 2> expect_correlations_named(const traction::calib::CalibrationResult& r,
                                             const traction::calib::CurveSet& set) {
  std::array<int, 2> count{};
  for (const auto& c : r.curves) {
    if (!c.fit.covariance_available) continue;
    std::string warning;
    for (const std::string& w : r.warnings)
      if (w.rfind("curve '" + c.label + "' (line", 0) == 0) warning = w;
    std::vector<int> free;
    const Eigen::MatrixXd rho = central_difference_correlation(c.fit, set.curve(c.label).slip, free);
    const double t = fit::student_t_quantile(0.975, c.fit.dof);
    int named = 0;
    bool correlated = false, undetermined_any = false;
    for (std::size_t a = 0; a < free.size(); ++a) {
      const int i = free[a];
      const double q = std::fabs(c.fit.params[i]), se = *c.fit.std_error[static_cast<std::size_t>(i)];
      const bool term = i == rt::kC0 || i == rt::kC1 || i == rt::kD;
      const bool undetermined = se > q || (term && t * se >= q);
      undetermined_any = undetermined_any || undetermined;
      for (std::size_t b = 0; b < free.size(); ++b) {
        if (a == b || !(std::fabs(rho(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b))) > 0.99)) continue;
        correlated = true;
        if (!undetermined) continue;
        ++named;
        EXPECT_NE(warning.find(std::string(rt::kParamNames[free[b]]) + " (r = "), std::string::npos)
            << c.label << " " << rt::kParamNames[i] << ": " << warning;
      }
    }
    int said = 0;
    for (std::size_t at = warning.find(" (r = "); at != std::string::npos; at = warning.find(" (r = ", at + 1)) ++said;
    EXPECT_EQ(said, named) << c.label << ": " << warning;
    if (named > 0) ++count[0];
    if (correlated && !undetermined_any) {
      ++count[1];
      EXPECT_EQ(warning.find("correlated"), std::string::npos) << c.label << ": " << warning;
    }
  }
  return count;
}

TEST(FitStatistics, UndeterminedParametersNameTheirCorrelatedPartners) {
  namespace calib = traction::calib;
  // Six Wismer-Luth curves (one exponential and noise) fitted with two: the second term
  // is barely identified on some.
  const auto wismer = calib::read_curves_csv(std::string(TRACTION_TEST_DATA_DIR) + "/curves/wismer_luth.csv");
  std::array<int, 2> total = expect_correlations_named(calib::calibrate(wismer), wismer);
  EXPECT_GE(total[0], 1);
  // Corpus sets of five source models, with either curve model.
  int sets = 0;
  const int wanted = traction::test::test_size(10, 2);
  for (int i = 0; sets < wanted; ++i) {
    const auto g = traction::corpus::generate_set(21, i);
    if (g.expect != traction::corpus::Expect::kCalibrate) continue;
    ++sets;
    for (rt::CurveModel m : {rt::CurveModel::kTwoExponential, rt::CurveModel::kTwoExponentialLinear}) {
      calib::CalibrationOptions o;
      o.model = m;
      const std::array<int, 2> n = expect_correlations_named(calib::calibrate(g.set, o), g.set);
      total[0] += n[0], total[1] += n[1];
    }
  }
  // Measured: 46 curves with an undetermined parameter and its correlated partners, 30
  // correlated yet determined (no warning).
  EXPECT_GE(total[0], traction::test::test_size(40, 1));
  EXPECT_GE(total[1], traction::test::test_size(25, 1));
  // The shipped Brixius curves under the linear model (the default's choice): a0 and d
  // correlate at 0.9947 on every curve, and every parameter is determined.
  const auto soils = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  calib::CalibrationOptions linear;
  linear.model = rt::CurveModel::kTwoExponentialLinear;
  const std::array<int, 2> shipped = expect_correlations_named(calib::calibrate(soils, linear), soils);
  EXPECT_EQ(shipped[0], 0);
  EXPECT_EQ(shipped[1], 7);
}

// The linear model's a0 and d on Brixius curves with measurement noise (kappa' = NT +
// 1/B_n at the 50 slips of data/soils.csv, B_n = 7, 20, 80, noise sd 0.003): correlated at
// 0.9947, as on the shipped curves, yet each is determined as its standard error says:
// the spread of 300 refits on fresh noise is the mean SE within 2.3 % (measured ratios
// 0.977-1.007), and the SE is 1.2-2.5 % of a0 and 11-37 % of d, below the 100 % at which
// a fit is called degenerate. A correlation alone is nothing a user must act on.
TEST(FitStatistics, LinearModelsCorrelatedA0AndDAreDeterminedAsTheirErrorsSay) {
  std::mt19937_64 rng(20261222);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::vector<double> s(50);
  for (int j = 0; j < 50; ++j) s[static_cast<std::size_t>(j)] = 0.5 * j / 49.0;
  for (double bn : {7.0, 20.0, 80.0}) {
    fit::CurveFitOptions o;
    o.model = rt::CurveModel::kTwoExponentialLinear;
    o.fixed[rt::kC1] = o.fixed[rt::kB1] = 0.0;  // Brixius's form: one exponential and a line
    const int n = 300;
    std::array<double, 2> sum{}, sum2{}, se{};
    double r = 0.0;
    for (int k = 0; k < n; ++k) {
      std::vector<double> y(s.size());
      for (std::size_t j = 0; j < s.size(); ++j) y[j] = traction::calib::brixius_kappa_prime(bn, s[j]) + noise(rng);
      const fit::CurveFitSummary f = fit::fit_curve(s, y, {}, o);
      ASSERT_TRUE(f.covariance_available) << bn;
      for (int p = 0; p < 2; ++p) {
        const int i = p == 0 ? rt::kA0 : rt::kD;
        sum[p] += f.params[i], sum2[p] += f.params[i] * f.params[i];
        se[p] += *f.std_error[static_cast<std::size_t>(i)] / n;
      }
      r += f.correlation[rt::kA0][rt::kD] / n;
    }
    EXPECT_GT(r, 0.99) << bn;
    for (int p = 0; p < 2; ++p) {
      const double spread = std::sqrt((sum2[p] - sum[p] * sum[p] / n) / (n - 1));
      const double truth = sum[p] / n;
      EXPECT_NEAR(spread / se[p], 1.0, 0.06) << bn << (p == 0 ? " a0" : " d");
      EXPECT_LT(se[p], (p == 0 ? 0.03 : 0.45) * std::fabs(truth)) << bn << (p == 0 ? " a0" : " d");
    }
  }
}

TEST(FitStatistics, UserStartValuesStartAPolish) {
  // A curve whose fast rate (b0 = 60) a polish from the default start does not reach in
  // three iterations; from the user's start at the truth it is at the optimum at once.
  const fit::Params truth{0.6, 0.35, 60.0, 0.25, 4.0, 0.0};
  std::vector<double> s, y;
  for (int j = 0; j < 40; ++j) {
    s.push_back(0.5 * j / 39.0);
    y.push_back(rt::kappa_prime(truth, s.back()) + 0.001 * std::sin(7.0 * j));
  }
  fit::CurveFitOptions o;
  o.global_search = false;
  o.solver.max_iterations = 3;
  const fit::CurveFitSummary plain = fit::fit_curve(s, y, {}, o);
  for (int i = 0; i < kP - 1; ++i) o.user_start[i] = truth[i];
  const fit::CurveFitSummary started = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(started.usable());
  EXPECT_LT(started.final_cost, 0.5 * plain.final_cost) << plain.brief_report() << "\n" << started.brief_report();
  EXPECT_NEAR(started.params.b0, 60.0, 3.0);
  std::string why;
  o.user_start[rt::kB0] = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("start value of b0"), std::string::npos) << why;
}

TEST(FitStatistics, BandsEqualTheClosedFormOfTheLinearModel) {
  // With both rates held, kappa' = a0 - c0 e^(-b0 s) - c1 e^(-b1 s) is linear in
  // (a0, c0, c1): ordinary least squares gives the bands in closed form,
  //   SE(s) = sqrt(x^T s^2 (X^T X)^-1 x),  x = (1, -e^(-b0 s), -e^(-b1 s)).
  const double b0 = 12.0, b1 = 2.0;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.004);
  std::vector<double> s, y;
  for (int j = 0; j < 30; ++j) {
    s.push_back(0.02 + 0.5 * j / 29.0);
    y.push_back(0.7 - 0.45 * std::exp(-b0 * s.back()) - 0.2 * std::exp(-b1 * s.back()) + noise(rng));
  }
  fit::CurveFitOptions o;
  o.fixed[rt::kB0] = b0;
  o.fixed[rt::kB1] = b1;
  const fit::CurveFitSummary f = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(f.usable() && f.covariance_available) << f.full_report();
  const auto row = [&](double x) { return Eigen::Vector3d(1.0, -std::exp(-b0 * x), -std::exp(-b1 * x)); };
  Eigen::MatrixXd X(static_cast<Eigen::Index>(s.size()), 3);
  Eigen::VectorXd Y(static_cast<Eigen::Index>(s.size()));
  for (std::size_t j = 0; j < s.size(); ++j) X.row(static_cast<Eigen::Index>(j)) = row(s[j]), Y(static_cast<Eigen::Index>(j)) = y[j];
  const Eigen::Vector3d beta = (X.transpose() * X).ldlt().solve(X.transpose() * Y);
  const double s2 = (Y - X * beta).squaredNorm() / (static_cast<double>(s.size()) - 3.0);
  const Eigen::Matrix3d C = s2 * (X.transpose() * X).inverse();
  const double t = fit::student_t_quantile(0.975, static_cast<int>(s.size()) - 3);
  EXPECT_NEAR(t, 2.052, 1e-3);  // t_{0.975, 27}, printed tables
  for (double x : {0.0, 0.05, 0.2, 0.5, 0.6}) {
    const auto b = fit::curve_band(f, x);
    ASSERT_TRUE(b.has_value());
    const double fit_x = row(x).dot(beta), se = std::sqrt(row(x).dot(C * row(x))), pred = std::sqrt(se * se + s2);
    EXPECT_NEAR(b->fit, fit_x, 1e-9) << x;
    EXPECT_NEAR(b->std_error, se, 1e-6 * se) << x;
    EXPECT_NEAR(b->confidence[0], fit_x - t * se, 1e-6 * se) << x;
    EXPECT_NEAR(b->confidence[1], fit_x + t * se, 1e-6 * se) << x;
    EXPECT_NEAR(b->prediction[0], fit_x - t * pred, 1e-6 * pred) << x;
    EXPECT_NEAR(b->prediction[1], fit_x + t * pred, 1e-6 * pred) << x;
  }
  // A point of weight 4 has a quarter of the residual variance.
  const auto heavy = fit::curve_band(f, 0.2, 4.0);
  const double se = std::sqrt(row(0.2).dot(C * row(0.2)));
  EXPECT_NEAR(heavy->prediction[1] - heavy->fit, t * std::sqrt(se * se + s2 / 4.0), 1e-6 * se);
}

}  // namespace
