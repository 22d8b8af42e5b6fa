// R^2, adjusted R^2, reduced chi^2, correlation warnings and user start values of the
// curve fits, against independent computations: at a least-squares optimum whose
// amplitudes and offset are free, the residuals are orthogonal to the fitted values and
// to a constant, so R^2 equals the squared (weighted) correlation of data and fit; the
// correlations come from a central-difference Jacobian.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <string>

#include "curve_corpus.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/curve_fit.hpp"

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

// Whether the warnings name exactly the curves of r whose central-difference correlation
// of two free parameters exceeds 0.99 in magnitude; the number of such curves.
int expect_warnings_match(const traction::calib::CalibrationResult& r,
                          const std::function<const std::vector<double>&(const std::string&)>& slips) {
  const std::vector<std::string> warnings = traction::calib::correlation_warnings(r);
  int expected = 0;
  for (const auto& c : r.curves) {
    if (!c.fit.covariance_available) continue;
    std::vector<int> free;
    const Eigen::MatrixXd rho = central_difference_correlation(c.fit, slips(c.label), free);
    double highest = 0.0;
    for (Eigen::Index i = 0; i < rho.rows(); ++i)
      for (Eigen::Index j = i + 1; j < rho.cols(); ++j) highest = std::max(highest, std::fabs(rho(i, j)));
    const bool warned = std::any_of(warnings.begin(), warnings.end(), [&](const std::string& w) {
      return w.rfind("curve '" + c.label + "':", 0) == 0;
    });
    EXPECT_EQ(warned, highest > 0.99) << c.label << " highest |r| " << highest;
    expected += highest > 0.99 ? 1 : 0;
  }
  EXPECT_EQ(static_cast<int>(warnings.size()), expected);
  return expected;
}

TEST(FitStatistics, CorrelationWarningsNameExactlyTheCurvesWithCorrelatedParameters) {
  // Six Wismer-Luth curves (one exponential and noise) fitted with two: the second term
  // is barely identified on some.
  const std::string dir = std::string(TRACTION_TEST_DATA_DIR) + "/curves/";
  const auto set = traction::calib::read_curves_csv(dir + "wismer_luth.csv");
  EXPECT_GE(expect_warnings_match(traction::calib::calibrate(set),
                                  [&](const std::string& l) -> const std::vector<double>& { return set.curve(l).slip; }),
            1);
  // Forty corpus curves of five source models: correlations from 0.5 to 1.
  traction::calib::CalibrationResult r;
  std::map<std::string, std::vector<double>> slip;
  for (int i = 0; i < 40; ++i) {
    const auto c = traction::corpus::generate_curve(7, i);
    traction::calib::CurveResult cr;
    cr.label = "c" + std::to_string(i);
    cr.fit = fit::fit_curve(c.slip, c.kappa_prime);
    slip[cr.label] = c.slip;
    r.curves.push_back(cr);
  }
  const int warned = expect_warnings_match(r, [&](const std::string& l) -> const std::vector<double>& { return slip[l]; });
  EXPECT_GE(warned, 3);
  EXPECT_LE(warned, 37);
  // The shipped Brixius curves fit as one exponential with three clear parameters.
  EXPECT_TRUE(traction::calib::correlation_warnings(
                  traction::calib::calibrate(traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) +
                                                                               "/data/soils.csv")))
                  .empty());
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
