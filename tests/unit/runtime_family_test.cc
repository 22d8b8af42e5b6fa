// Family::make: the checks a calibration must pass before the runtime uses it.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "runtime_test_families.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/generated_calibration.hpp"

namespace traction::runtime {
namespace {

constexpr double kConventionalSlip = 0.10;

using testing::biased_family;
using testing::compiled_family;
using testing::one_exponential_family;
using testing::two_exponential_family;

TEST(RuntimeFamily, CompiledInFamilyPassesEveryCheck) {
  const auto d = Family<double>::make(generated_calibration<double>());
  EXPECT_EQ(d.status(), Status::kOk) << status_message(d.status());
  const auto f = Family<float>::make(generated_calibration<float>());
  EXPECT_EQ(f.status(), Status::kOk) << status_message(f.status());
  EXPECT_EQ(d.size(), traction::generated::kCurveCount);
  EXPECT_DOUBLE_EQ(d.slip_max(), traction::generated::kSlipMax);
  EXPECT_GT(d.min_slip(), 0.0);
  EXPECT_LT(d.min_slip(), kConventionalSlip) << "the look-up must work at the conventional set-point";
}

TEST(RuntimeFamily, TestFamiliesPass) {
  for (const auto& cal : {two_exponential_family(), one_exponential_family(), biased_family()}) {
    const auto fam = Family<double>::make(cal);
    EXPECT_EQ(fam.status(), Status::kOk) << status_message(fam.status());
  }
  EXPECT_GE(testing::random_families(50, 7).size(), 50u);
}

TEST(RuntimeFamily, DerivativeInIndexMatchesFiniteDifference) {
  for (const auto& cal : {compiled_family(), two_exponential_family(), biased_family()}) {
    const auto fam = Family<double>::make(cal);
    for (double k = 1.0; k <= fam.size(); k += 0.37) {
      for (double s : {0.01, 0.1, 0.3, 0.5}) {
        const double h = 1e-6;
        const double fd = (fam.kappa_prime(k + h, s) - fam.kappa_prime(k - h, s)) / (2 * h);
        const FamilyValue<double> v = fam.value(k, s);
        EXPECT_NEAR(v.d_dk, fd, 1e-8) << "k " << k << " s " << s;
        EXPECT_DOUBLE_EQ(v.kappa_prime, fam.kappa_prime(k, s));
      }
    }
  }
}

TEST(RuntimeFamily, SecondDerivativeInIndexMatchesFiniteDifference) {
  // d2f/dk2 (the look-up's Halley steps) against the second difference of f itself.
  std::vector<Calibration<double>> cals = {compiled_family(), two_exponential_family(), biased_family()};
  for (const auto& c : testing::random_families(10, 3)) cals.push_back(c);
  for (const auto& cal : cals) {
    const auto fam = Family<double>::make(cal);
    ASSERT_TRUE(fam.ok());
    for (double k = 1.5; k <= fam.size() - 0.5; k += 0.37) {
      for (double s : {0.01, 0.1, 0.3, 0.5}) {
        const double h = 1e-3;
        const double fd2 =
            (fam.kappa_prime(k + h, s) - 2 * fam.kappa_prime(k, s) + fam.kappa_prime(k - h, s)) / (h * h);
        EXPECT_NEAR(fam.value(k, s).d2_dk2, fd2, 1e-6 * (1 + std::fabs(fd2))) << "k " << k << " s " << s;
      }
    }
  }
}

TEST(RuntimeFamily, MinSlipIsWhereTheSpreadReachesItsThreshold) {
  for (const auto& cal : {compiled_family(), two_exponential_family()}) {
    const auto fam = Family<double>::make(cal);
    ASSERT_TRUE(fam.ok());
    EXPECT_NEAR(fam.min_spread(), kDefaultMinSpreadFraction * fam.spread(fam.slip_max()), 1e-15);
    EXPECT_GT(fam.min_slip(), 0.0);
    EXPECT_LT(fam.min_slip(), fam.slip_max());
    EXPECT_NEAR(fam.spread(fam.min_slip()), fam.min_spread(), 1e-12);
    // A stricter threshold moves it to higher slip.
    const auto strict = Family<double>::make(cal, 0.5);
    EXPECT_GT(strict.min_slip(), fam.min_slip());
  }
}

TEST(RuntimeFamily, RejectsNonFiniteAndOutOfRangeCalibrations) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, -inf}) {
    auto cal = two_exponential_family();
    cal.sub[kB0][1] = bad;
    EXPECT_EQ(Family<double>::make(cal).status(), Status::kNotFinite);
    cal = two_exponential_family();
    cal.s1 = bad;
    EXPECT_EQ(Family<double>::make(cal).status(), Status::kNotFinite);
    EXPECT_EQ(Family<double>::make(two_exponential_family(), bad).status(), Status::kNotFinite);
  }
  for (int n : {-1, 0, 1, kMaxCurves + 1}) {
    auto cal = two_exponential_family();
    cal.n = n;
    EXPECT_EQ(Family<double>::make(cal).status(), Status::kOutOfRange) << n;
  }
  for (double s1 : {0.0, -0.1, 1.0, 2.0}) {
    auto cal = two_exponential_family();
    cal.s1 = s1;
    EXPECT_EQ(Family<double>::make(cal).status(), Status::kOutOfRange) << s1;
  }
  for (double r : {0.0, 1.0, -0.2}) {
    EXPECT_EQ(Family<double>::make(two_exponential_family(), r).status(), Status::kOutOfRange);
  }
}

// Finite subparameters whose q(k) overflows inside [1, n] (fuzz_runtime: a look-up then
// answered UPD_CON = 1 with q = inf): at an end (b2 k^2) or only at a concave vertex.
TEST(RuntimeFamily, RejectsSubparametersWhoseCurveParameterOverflows) {
  auto cal = two_exponential_family();
  cal.sub[kA0][2] = 1e306;  // q(25) = 6e308
  EXPECT_EQ(Family<double>::make(cal).status(), Status::kNotFinite);
  cal = two_exponential_family();
  const double c = 2e306;  // q(k) = c (26 k - k^2): 5e307 at k = 1 and 25, 3.4e308 at k = 13
  cal.sub[kC0][0] = 0.0;
  cal.sub[kC0][1] = 26.0 * c;
  cal.sub[kC0][2] = -c;
  ASSERT_TRUE(std::isfinite(cal.params_at(1.0).c0) && std::isfinite(cal.params_at(25.0).c0));
  ASSERT_FALSE(std::isfinite(cal.params_at(13.0).c0));
  EXPECT_EQ(Family<double>::make(cal).status(), Status::kNotFinite);
  auto f = Family<float>::make(two_exponential_family().cast<float>());
  EXPECT_TRUE(f.ok());
}

TEST(RuntimeFamily, RejectsParametersThatGoNegativeInsideTheRange) {
  // c1(k) = 0.02 - 0.004 (k - 1) + 0.0002 (k - 1)^2 dips to -0.0 at its vertex k = 11:
  // both ends are positive, only the exact vertex test catches it.
  auto cal = two_exponential_family();
  const double v = 11.0, depth = -1e-4, curvature = 2e-4;
  cal.sub[kC1][2] = curvature;
  cal.sub[kC1][1] = -2.0 * curvature * v;
  cal.sub[kC1][0] = depth + curvature * v * v;
  ASSERT_GT(cal.params_at(1.0).c1, 0.0);
  ASSERT_GT(cal.params_at(cal.n).c1, 0.0);
  EXPECT_EQ(Family<double>::make(cal).status(), Status::kNegativeParameter);
}

// Condition 1 holds for every row, the linear term's d included: each row in turn is
// replaced by 2e-4 (k - 11)^2 - 1e-4 (both ends positive, -1e-4 at the vertex).
TEST(RuntimeFamily, EveryRowIsCheckedForNegativeValues) {
  for (const Calibration<double>& base : {two_exponential_family(), testing::linear_family()}) {
    for (int i = 0; i < kParamCount; ++i) {
      auto cal = base;
      const double v = 11.0, curvature = 2e-4;
      cal.sub[i][0] = -1e-4 + curvature * v * v;
      cal.sub[i][1] = -2.0 * curvature * v;
      cal.sub[i][2] = curvature;
      ASSERT_GT(cal.params_at(1.0)[i], 0.0);
      ASSERT_GT(cal.params_at(cal.n)[i], 0.0);
      EXPECT_EQ(Family<double>::make(cal).status(), Status::kNegativeParameter) << kParamNames[i];
    }
  }
}

TEST(RuntimeFamily, RejectsFamiliesThatAreNotOrderedByIndex) {
  // Reversed: the best soil first.
  const auto reversed = testing::family_through({0.86, 0.76, 11.0, 0.10, 0.5, 0.0},
                                                {0.62, 0.54, 8.0, 0.08, 0.6, 0.0},
                                                {0.36, 0.30, 6.0, 0.06, 0.8, 0.0});
  EXPECT_EQ(Family<double>::make(reversed).status(), Status::kNotMonotone);
  // Ordered at s1 but folded in the middle: curve 13 is better than curve 25 at 20 %.
  const auto folded = testing::family_through({0.36, 0.36, 6.0, 0.0, 0.0, 0.0},
                                              {0.80, 0.80, 8.0, 0.0, 0.0, 0.0},
                                              {0.86, 0.86, 3.0, 0.0, 0.0, 0.0});
  EXPECT_EQ(Family<double>::make(folded).status(), Status::kNotMonotone);
}

TEST(RuntimeFamily, DefaultFamilyIsRejectedUntilMade) {
  constexpr Family<float> unset{};
  static_assert(unset.status() == Status::kInvalidFamily);
  Family<double> later;
  EXPECT_FALSE(later.ok());
  later = Family<double>::make(two_exponential_family());
  EXPECT_TRUE(later.ok());
}

TEST(RuntimeFamily, CastKeepsTheFamily) {
  const auto d = Family<double>::make(two_exponential_family());
  const auto f = Family<float>::make(two_exponential_family().cast<float>());
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f.min_slip(), d.min_slip(), 1e-4);
  for (double k = 1.0; k <= 25.0; k += 2.5)
    EXPECT_NEAR(f.kappa_prime(static_cast<float>(k), 0.2f), d.kappa_prime(k, 0.2), 1e-6);
}

}  // namespace
}  // namespace traction::runtime
