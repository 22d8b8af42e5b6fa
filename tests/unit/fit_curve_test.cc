// Fitting of the two-exponential model against known parameters and against an
// independent dense-grid search.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <iomanip>
#include <random>

#include "traction/calib/brixius.hpp"
#include "traction/fit/curve_fit.hpp"
#include "traction/fit/family_fit.hpp"
#include "traction/fit/field_fit.hpp"

namespace {

using traction::fit::CurveFitOptions;
using traction::fit::fit_curve;
using traction::fit::Params;
using traction::fit::Termination;
using traction::runtime::kappa_prime;

std::vector<double> slips(int n, double s1 = traction::runtime::kSlipMax) {
  std::vector<double> s;
  for (int j = 0; j < n; ++j) s.push_back(s1 * j / (n - 1));
  return s;
}

std::vector<double> sample(const Params& q, const std::vector<double>& s, double noise, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<double> y;
  for (double x : s) y.push_back(kappa_prime(q, x) + (noise > 0 ? n(rng) : 0.0));
  return y;
}

TEST(FitCurve, RecoversNoiselessTwoExponentialCurveExactly) {
  const Params truth{0.8, 0.5, 14.0, 0.3, 2.0, 0.0};
  const auto s = slips(50);
  const auto sum = fit_curve(s, sample(truth, s, 0.0, 1));
  ASSERT_EQ(sum.termination, Termination::kConverged) << sum.full_report();
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(sum.params[i], truth[i], 1e-6 * (1 + truth[i])) << i;
  EXPECT_LT(sum.nrmse, 1e-9);
}

TEST(FitCurve, NoisyCurveRecoveredWithinReportedStandardErrors) {
  const Params truth{0.8, 0.5, 14.0, 0.3, 2.0, 0.0};
  const auto s = slips(200);
  int inside = 0, total = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    const auto sum = fit_curve(s, sample(truth, s, 0.002, seed));
    ASSERT_TRUE(sum.usable()) << sum.full_report();
    ASSERT_TRUE(sum.covariance_available) << sum.covariance_message;
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(sum.std_error[i].has_value());
      // 2 sigma holds for ~95 % of the estimates if the errors are honest.
      inside += std::fabs(sum.params[i] - truth[i]) <= 2.0 * *sum.std_error[i];
      ++total;
    }
    EXPECT_NEAR(sum.rmse, 0.002, 0.0006);
  }
  const double coverage = static_cast<double>(inside) / total;
  EXPECT_GT(coverage, 0.85);
  EXPECT_LT(coverage, 1.0);
}

TEST(FitCurve, CanonicalOrderPutsTheFasterExponentialFirst) {
  const Params truth{0.8, 0.3, 2.0, 0.5, 14.0, 0.0};  // slow term written first
  const auto s = slips(60);
  CurveFitOptions o;
  o.start = Params{0.8, 0.3, 2.0, 0.5, 14.0, 0.0};
  const auto sum = fit_curve(s, sample(truth, s, 0.0, 1), {}, o);
  ASSERT_TRUE(sum.usable());
  EXPECT_GE(sum.params.b0, sum.params.b1);
  EXPECT_NEAR(sum.params.b0, 14.0, 1e-5);
  EXPECT_NEAR(sum.params.c0, 0.5, 1e-6);
}

TEST(FitCurve, CurveFallingAtHighSlipPutsSecondRateAtBoundWithoutStandardError) {
  // A falling linear term cannot be followed with q >= 0: the second exponential can
  // only bend the curve upwards, so the best fit drops it (b1 at its bound).
  const auto s = slips(50);
  std::vector<double> y;
  for (double x : s) y.push_back(0.6 * (1 - std::exp(-9.0 * x)) - 0.05 * x);
  const auto sum = fit_curve(s, y);
  ASSERT_TRUE(sum.usable()) << sum.full_report();
  EXPECT_TRUE(sum.at_bound[traction::runtime::kB1]) << sum.full_report();
  EXPECT_TRUE(sum.at_bound[traction::runtime::kC1]) << sum.full_report();
  for (int i = 0; i < 5; ++i) EXPECT_EQ(sum.std_error[i].has_value(), !sum.at_bound[i]) << i;
  EXPECT_TRUE(sum.covariance_available) << sum.covariance_message;
}

TEST(FitCurve, UnidentifiableParametersGetNoStandardError) {
  // Three points at each of two slips: the fit takes its one-exponential canonical form
  // (c1 = b1 = d = 0), and a0, c0, b0 cannot be told apart from two abscissae.
  auto points = [](std::initializer_list<double> slips_at) {
    std::pair<std::vector<double>, std::vector<double>> p;
    for (double x : slips_at)
      for (int r = 0; r < 3; ++r) {
        p.first.push_back(x);
        p.second.push_back(0.8 - 0.5 * std::exp(-14 * x) - 0.3 * std::exp(-2 * x) + 1e-4 * r);
      }
    return p;
  };
  const auto [s2, y2] = points({0.1, 0.4});
  const auto two = fit_curve(s2, y2);
  ASSERT_TRUE(two.usable()) << two.full_report();
  EXPECT_FALSE(two.covariance_available) << two.full_report();
  EXPECT_FALSE(two.covariance_message.empty());
  for (int i = 0; i < traction::runtime::kParamCount; ++i) EXPECT_FALSE(two.std_error[i].has_value()) << i;

  // At three slips the same three parameters are identified: each free one has a
  // finite, positive standard error and each one at a bound none.
  const auto [s3, y3] = points({0.1, 0.2, 0.4});
  const auto three = fit_curve(s3, y3);
  ASSERT_TRUE(three.usable()) << three.full_report();
  EXPECT_TRUE(three.covariance_available) << three.covariance_message;
  int free_count = 0;
  for (int i = 0; i < traction::runtime::kParamCount; ++i) {
    EXPECT_EQ(three.std_error[i].has_value(), !three.at_bound[i]) << i;
    if (three.std_error[i]) {
      EXPECT_TRUE(std::isfinite(*three.std_error[i]) && *three.std_error[i] > 0.0) << i;
      ++free_count;
    }
  }
  EXPECT_EQ(free_count, 3) << three.full_report();
}

// Independent reference for the Brixius curves: their best bounded fit has b1 at its
// bound (the falling linear term cannot be followed with q >= 0), so the optimum is
// a0 - c0 exp(-b0 s); a dense grid over b0 with the linear part solved exactly gives
// the smallest NRMSE that model can reach.
double dense_grid_best_nrmse(const std::vector<double>& s, const std::vector<double>& y) {
  double best = std::numeric_limits<double>::infinity();
  for (int g = 0; g <= 40000; ++g) {
    const double b = 0.001 * g;
    double su = 0, suu = 0, sy = 0, suy = 0;
    for (std::size_t j = 0; j < s.size(); ++j) {
      const double u = std::exp(-b * s[j]);
      su += u; suu += u * u; sy += y[j]; suy += u * y[j];
    }
    const double n = static_cast<double>(s.size());
    const double det = n * suu - su * su;
    if (std::fabs(det) < 1e-300) continue;
    // y ~ a0 - c0 u
    const double a0 = (sy * suu - su * suy) / det;
    const double c0 = -(n * suy - su * sy) / det;
    if (a0 < 0 || c0 < 0) continue;
    double sse = 0;
    for (std::size_t j = 0; j < s.size(); ++j) {
      const double r = y[j] - (a0 - c0 * std::exp(-b * s[j]));
      sse += r * r;
    }
    const auto [lo, hi] = std::minmax_element(y.begin(), y.end());
    best = std::min(best, std::sqrt(sse / n) / (*hi - *lo));
  }
  return best;
}

class BrixiusFit : public ::testing::TestWithParam<double> {};

TEST_P(BrixiusFit, MatchesDenseGridOptimumAndStaysInBounds) {
  const double bn = GetParam();
  std::vector<double> s, y;
  for (int j = 0; j < 50; ++j) {
    s.push_back(traction::calib::reference_slip(j, 50));
    y.push_back(traction::calib::brixius_kappa_prime(bn, s.back()));
  }
  const auto sum = fit_curve(s, y);
  ASSERT_EQ(sum.termination, Termination::kConverged) << sum.full_report();
  for (int i = 0; i < 5; ++i) EXPECT_GE(sum.params[i], 0.0);
  const double grid = dense_grid_best_nrmse(s, y);
  EXPECT_LE(sum.nrmse, grid * (1 + 1e-5)) << std::setprecision(17) << "grid " << grid << " fit " << sum.nrmse;
  EXPECT_GE(sum.nrmse, grid * 0.98) << "better than the single-exponential optimum by a lot: "
                                       "the bounds were broken?";
}

INSTANTIATE_TEST_SUITE_P(ReferenceSet, BrixiusFit, ::testing::Values(7.0, 10.0, 15.0, 20.0, 30.0, 45.0, 80.0));

TEST(FitCurve, PublishedOrientationFiguresForTheShippedCurves) {
  // docs/accuracy.md: an independent bounded fit gives ~1.4 % (B_n = 7) to ~0.14 % (80).
  auto nrmse_for = [](double bn) {
    std::vector<double> s, y;
    for (int j = 0; j < 50; ++j) {
      s.push_back(traction::calib::reference_slip(j, 50));
      y.push_back(traction::calib::brixius_kappa_prime(bn, s.back()));
    }
    return fit_curve(s, y).nrmse;
  };
  EXPECT_NEAR(nrmse_for(7.0), 0.014, 0.001);
  EXPECT_NEAR(nrmse_for(80.0), 0.0014, 0.0002);
}

TEST(FitCurve, SameInputSameBits) {
  const auto s = slips(50);
  const auto y = sample(Params{0.7, 0.4, 11.0, 0.3, 1.5, 0.0}, s, 0.003, 9);
  const auto a = fit_curve(s, y);
  const auto b = fit_curve(s, y);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(a.params[i], b.params[i]);
}

TEST(FitCurve, InvalidInputIsReportedNotFitted) {
  const auto s = slips(10);
  auto y = sample(Params{0.7, 0.7, 9.0, 0.0, 0.0, 0.0}, s, 0.0, 1);
  auto bad = y;
  bad[3] = std::nan("");
  EXPECT_EQ(fit_curve(s, bad).termination, Termination::kInvalidInput);
  EXPECT_EQ(fit_curve({0.1, 0.2}, {0.1, 0.2}).termination, Termination::kInvalidInput);
  EXPECT_EQ(fit_curve(s, {0.1}).termination, Termination::kInvalidInput);
  EXPECT_EQ(fit_curve(s, y, std::vector<double>(s.size(), -1.0)).termination, Termination::kInvalidInput);
  EXPECT_FALSE(fit_curve(s, bad).usable());
}

TEST(FitCurve, IterationLimitIsReportedAsNoConvergence) {
  const auto s = slips(50);
  CurveFitOptions o;
  o.global_search = false;
  o.solver.max_iterations = 1;
  o.start = Params{0.1, 0.1, 1.0, 0.1, 0.5, 0.0};
  const auto sum = fit_curve(s, sample(Params{0.8, 0.5, 14.0, 0.3, 2.0, 0.0}, s, 0.0, 1), {}, o);
  EXPECT_EQ(sum.termination, Termination::kNoConvergence) << sum.full_report();
  EXPECT_FALSE(sum.message.empty());
}

}  // namespace

// Options with an owner: every solver refuses options it cannot use, naming why.
TEST(FitOptions, InvalidOptionsAreRefusedWithTheirReason) {
  std::string why;
  EXPECT_TRUE(traction::fit::LeastSquaresOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(traction::fit::kFieldFitRules.IsValid(&why)) << why;
  traction::fit::LeastSquaresOptions rules;
  rules.max_iterations = 0;
  EXPECT_FALSE(rules.IsValid(&why));
  EXPECT_NE(why.find("max_iterations"), std::string::npos) << why;
  rules = {};
  rules.gradient_tolerance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(rules.IsValid(nullptr));

  const auto s = slips(20);
  std::vector<double> y;
  for (double x : s) y.push_back(0.6 * (1 - std::exp(-9.0 * x)));
  CurveFitOptions o;
  o.upper[traction::runtime::kC0] = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  auto sum = fit_curve(s, y, {}, o);
  EXPECT_EQ(sum.termination, Termination::kInvalidInput);
  EXPECT_NE(sum.message.find("the upper bound of c0"), std::string::npos) << sum.message;
  o = {};
  o.start = traction::fit::Params{0.5, -0.1, 9.0, 0.0, 0.0, 0.0};
  EXPECT_EQ(fit_curve(s, y, {}, o).termination, Termination::kInvalidInput);
  o = {};
  o.solver.parameter_tolerance = 0.0;
  EXPECT_EQ(fit_curve(s, y, {}, o).termination, Termination::kInvalidInput);
  EXPECT_TRUE(CurveFitOptions{}.IsValid(nullptr));

  traction::fit::FieldFitOptions f;
  EXPECT_TRUE(f.IsValid(&why)) << why;
  f.solver.max_iterations = -3;
  EXPECT_FALSE(f.IsValid(&why));
  traction::fit::FamilyFitOptions fam;
  EXPECT_TRUE(fam.IsValid(&why)) << why;
  fam.solver.function_tolerance = 2.0;
  EXPECT_FALSE(fam.IsValid(&why));
}
