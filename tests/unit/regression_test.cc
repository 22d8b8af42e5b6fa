// The Vandermonde regression against a direct normal-equations solve in long double.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "traction/fit/regression.hpp"

namespace {

using traction::fit::fit_quadratic;

std::array<long double, 3> normal_equations(const std::vector<double>& x, const std::vector<double>& y) {
  long double A[3][4] = {};
  for (std::size_t j = 0; j < x.size(); ++j) {
    const long double p[3] = {1.0L, x[j], static_cast<long double>(x[j]) * x[j]};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) A[r][c] += p[r] * p[c];
      A[r][3] += p[r] * y[j];
    }
  }
  for (int c = 0; c < 3; ++c)  // Gauss-Jordan; the normal matrix is positive definite
    for (int r = 0; r < 3; ++r) {
      if (r == c) continue;
      const long double f = A[r][c] / A[c][c];
      for (int k = 0; k < 4; ++k) A[r][k] -= f * A[c][k];
    }
  return {A[0][3] / A[0][0], A[1][3] / A[1][1], A[2][3] / A[2][2]};
}

TEST(Regression, AgreesWithDirectLeastSquares) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.3, 0.9), e(-0.01, 0.01);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<double> x, y;
    for (int j = 0; j < 7; ++j) {
      x.push_back(u(rng));
      y.push_back(2.0 - 3.0 * x.back() + 1.5 * x.back() * x.back() + e(rng));
    }
    const auto r = fit_quadratic(x, y);
    const auto ref = normal_equations(x, y);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.coeffs[i], static_cast<double>(ref[i]), 1e-7) << i;
    EXPECT_TRUE(r.nrmse_defined);
    EXPECT_EQ(r.rank, 3);
  }
}

TEST(Regression, ExactQuadraticIsReproduced) {
  std::vector<double> x, y;
  for (int k = 1; k <= 25; ++k) {
    x.push_back(k);
    y.push_back(0.3 + 0.02 * k - 1e-4 * k * k);
  }
  const auto r = fit_quadratic(x, y);
  EXPECT_NEAR(r.coeffs[0], 0.3, 1e-12);
  EXPECT_NEAR(r.coeffs[1], 0.02, 1e-13);
  EXPECT_NEAR(r.coeffs[2], -1e-4, 1e-14);
  EXPECT_LT(r.nrmse, 1e-12);
}

TEST(Regression, ConstantValuesHaveUndefinedNrmseNotNaN) {
  const auto r = fit_quadratic({1, 2, 3, 4}, {0, 0, 0, 0});
  EXPECT_FALSE(r.nrmse_defined);
  EXPECT_EQ(r.nrmse, 0.0);
  EXPECT_EQ(r.rmse, 0.0);
  for (double c : r.coeffs) EXPECT_FALSE(std::isnan(c));
}

TEST(Regression, ValuesEqualToRoundingHaveUndefinedNrmse) {
  // A rate fitted as 7.5 on every curve, to the last few bits.
  const auto r = fit_quadratic({0.3, 0.5, 0.7, 0.8}, {7.5, 7.5 + 8e-15, 7.5 - 4e-15, 7.5});
  EXPECT_FALSE(r.nrmse_defined);
  EXPECT_TRUE(fit_quadratic({0.3, 0.5, 0.7, 0.8}, {7.5, 7.6, 7.55, 7.5}).nrmse_defined);
}

TEST(Regression, RefusesTooFewDistinctPointsAndNaN) {
  EXPECT_THROW(fit_quadratic({1, 1, 2}, {1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(fit_quadratic({1, 2, 3}, {1, std::nan(""), 3}), std::invalid_argument);
  EXPECT_THROW(fit_quadratic({1, 2, 3}, {1, 2}), std::invalid_argument);
}

}  // namespace
