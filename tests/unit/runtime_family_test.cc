// Family::make: the checks a calibration must pass before the runtime uses it.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>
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

// The look-up evaluates on the family's slice at its slip, with the linear term folded
// into a0's row: f, df/dk and d2f/dk2 against the curve model on q(k) with every term
// (curve_jet, unfolded) and against differences of it, on the linear model's family in
// double and float; f agrees with Family::kappa_prime to the bit.
template <typename T, unsigned Terms>
void expect_slice_is_the_curve(const Calibration<double>& cal) {
  const auto fam = Family<T, Terms>::make(cal.cast<T>());
  ASSERT_TRUE(fam.ok()) << status_message(fam.status());
  const Calibration<double> ref = cal;
  const auto curve = [&](double k, double s) { return kappa_prime(ref.params_at(k), s); };
  const double eps = std::numeric_limits<T>::epsilon();
  for (double k = 1.0; k <= fam.size(); k += 0.37) {
    for (double s : {0.0, 0.01, 0.1, 0.3, 0.5}) {
      const auto at = fam.slice(T(s));
      const FamilyValue<T> v = fam.value(at, T(k));
      EXPECT_EQ(v.kappa_prime, fam.kappa_prime(T(k), T(s))) << "k " << k << " s " << s;
      EXPECT_NEAR(v.kappa_prime, curve(k, s), 16 * eps) << "k " << k << " s " << s;
      const double h = 1e-3;
      const double fd = (curve(k + h, s) - curve(k - h, s)) / (2 * h);
      const double fd2 = (curve(k + h, s) - 2 * curve(k, s) + curve(k - h, s)) / (h * h);
      EXPECT_NEAR(v.d_dk, fd, 1e-7 + 64 * eps) << "k " << k << " s " << s;
      EXPECT_NEAR(v.d2_dk2, fd2, 1e-6 + 64 * eps) << "k " << k << " s " << s;
    }
  }
}

TEST(RuntimeFamily, SliceWithTheLinearTermFoldedIsTheCurve) {
  expect_slice_is_the_curve<double, kAllTerms>(testing::linear_family());
  expect_slice_is_the_curve<double, kTermLinear>(testing::linear_family());
  expect_slice_is_the_curve<float, kTermLinear>(testing::linear_family());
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

// The status the definition of a valid family (visit_family_conditions on the runtime's
// grid) gives: that of the first condition it finds broken, as family.hpp documents them.
template <typename T>
Status definition_status(const Calibration<T>& cal, T fraction = T(kDefaultMinSpreadFraction)) {
  Status st = Status::kOk;
  visit_family_conditions<kAllTerms>(cal, runtime_condition_grid(fraction), NoMargins<T>{},
                                     [&st](const ConditionValue<T>& c) {
                                       if (c.holds()) return true;
                                       st = c.condition == FamilyCondition::kParam       ? Status::kNegativeParameter
                                            : c.condition == FamilyCondition::kSlopeTerm ? Status::kFlatCurve
                                            : c.condition == FamilyCondition::kKappaAtS1 ? Status::kNoTraction
                                                                                          : Status::kNotMonotone;
                                       return false;
                                     });
  return st;
}

// Ordered where the look-up answers, folded below its threshold: the worst soil rises
// faster at first (b0 = 15 against 7), so the curves cross near s = 0.015, where the
// spread is still below 20 % of spread(s1).
Calibration<double> folded_below_threshold() {
  return testing::family_through({0.40, 0.40, 15.0, 0.0, 0.0, 0.0}, {0.60, 0.60, 10.0, 0.0, 0.0, 0.0},
                                 {0.80, 0.80, 7.0, 0.0, 0.0, 0.0});
}

// Families on both sides of each condition's boundary, from random accepted ones:
// a row dipping to -eps, 0 or +eps at an inner vertex (condition 1); c0 b0 reaching
// eps at one index of a one-exponential family (condition 2); a0 shifted so that
// kappa'(s1) at k = 1 is -eps or +eps (condition 3); a0's slope in k lowered until
// df/dk's grid minimum is -eps or +eps (order), and the family reversed.
std::vector<Calibration<double>> boundary_corpus() {
  std::vector<Calibration<double>> out = testing::random_families(40, 2025u);
  const std::size_t accepted = out.size();
  std::mt19937 rng(77u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t f = 0; f < accepted; ++f) {
    const Calibration<double> base = out[f];
    const double n = base.n;
    for (double eps : {-1e-3, -1e-9, 1e-9, 1e-3}) {
      auto dip = base;  // row i: its own values plus a parabola with an inner minimum eps
      const int i = static_cast<int>(6 * u(rng)) % kParamCount;
      const double v = 1.0 + (n - 1.0) * (0.2 + 0.6 * u(rng)), c = 1e-3;
      dip.sub[i][0] = eps + c * v * v, dip.sub[i][1] = -2.0 * c * v, dip.sub[i][2] = c;
      out.push_back(dip);

      auto flat = base;  // c1 = b1 = 0, c0(k) = eps' + 1e-4 (k - v)^2 with eps' >= 0
      flat.sub[kC1][0] = flat.sub[kC1][1] = flat.sub[kC1][2] = 0.0;
      flat.sub[kB1][0] = flat.sub[kB1][1] = flat.sub[kB1][2] = 0.0;
      const double at = std::round(v * kMonotoneIndexSamples) / kMonotoneIndexSamples;  // a grid index
      flat.sub[kC0][0] = std::fabs(eps) * (eps > 0 ? 1.0 : 0.0) + 1e-4 * at * at;
      flat.sub[kC0][1] = -2e-4 * at, flat.sub[kC0][2] = 1e-4;
      out.push_back(flat);

      auto dry = base;  // kappa'(s1; q(1)) = eps: a0 moves by a constant, df/dk stays
      dry.sub[kA0][0] += eps - kappa_prime(base.params_at(1.0), base.s1);
      out.push_back(dry);

      auto tilted = base;  // df/dk's minimum on the runtime's grid lowered to about eps
      const auto fam = Family<double>::make(base);
      double lowest = std::numeric_limits<double>::infinity();
      for (int b = 0; b <= kMonotoneSlipSamples; ++b) {
        const double s = base.s1 * b / kMonotoneSlipSamples;
        if (fam.spread(s) < fam.min_spread()) continue;
        for (int a = 0; a <= kMonotoneIndexSamples * (base.n - 1); ++a)
          lowest = std::min(lowest, fam.value(1.0 + a / double(kMonotoneIndexSamples), s).d_dk);
      }
      tilted.sub[kA0][1] += eps - lowest;
      out.push_back(tilted);
    }
    auto reversed = base;  // k -> n + 1 - k
    for (auto& row : reversed.sub) {
      const double b0 = row[0], b1 = row[1], b2 = row[2], m = n + 1.0;
      row[0] = b0 + b1 * m + b2 * m * m, row[1] = -b1 - 2.0 * b2 * m, row[2] = b2;
    }
    out.push_back(reversed);
  }
  out.push_back(folded_below_threshold());
  return out;
}

// The runtime's embedded check and the definition agree on every family of the corpus,
// in double and in float, and the corpus reaches every outcome many times.
TEST(RuntimeFamily, EmbeddedCheckAgreesWithTheDefinition) {
  std::map<Status, int> seen;
  for (const Calibration<double>& cal : boundary_corpus()) {
    const Status twin = Family<double>::make(cal).status();
    EXPECT_EQ(twin, definition_status(cal)) << status_name(twin);
    ++seen[twin];
    const Status twin_f = Family<float>::make(cal.cast<float>()).status();
    EXPECT_EQ(twin_f, definition_status(cal.cast<float>())) << status_name(twin_f);
  }
  for (Status s : {Status::kOk, Status::kNegativeParameter, Status::kFlatCurve, Status::kNoTraction,
                   Status::kNotMonotone})
    EXPECT_GE(seen[s], 20) << status_name(s);
}

// Where the family's spread is below the threshold the look-up refuses, so no order is
// asked there: a family folded only there is valid, and refused without the gate.
TEST(RuntimeFamily, OrderIsRequiredOnlyWhereTheLookUpAnswers) {
  const auto cal = folded_below_threshold();
  const auto fam = Family<double>::make(cal);
  ASSERT_EQ(fam.status(), Status::kOk) << status_name(fam.status());
  EXPECT_LT(fam.spread(0.01), 0.0);  // the fold is real
  EXPECT_EQ(definition_status(cal), Status::kOk);
  EXPECT_EQ(definition_status(cal, 0.0), Status::kNotMonotone);
  EXPECT_EQ(Family<float>::make(cal.cast<float>()).status(), Status::kOk);
}

// The first slip where a spread reaches its threshold, against closed forms:
// A (1 - e^(-b s)) reaches r A (1 - e^(-b s1)) at -ln(1 - r (1 - e^(-b s1))) / b.
TEST(RuntimeFamily, SpreadThresholdSlipMatchesItsClosedForm) {
  for (double b : {2.0, 8.0, 30.0})
    for (double r : {0.05, 0.2, 0.7})
      for (int samples : {1, 7, 64, 1000}) {
        const double s1 = 0.5, A = 0.6;
        const auto spread = [&](double s) { return A * (1.0 - std::exp(-b * s)); };
        const double exact = -std::log(1.0 - r * (1.0 - std::exp(-b * s1))) / b;
        EXPECT_NEAR(slip_where_spread_reaches(spread, s1, r * spread(s1), samples), exact, 1e-15)
            << b << " " << r << " " << samples;
        const auto spread_f = [&](float s) { return float(A) * (1.0f - std::exp(-float(b) * s)); };
        EXPECT_NEAR(slip_where_spread_reaches(spread_f, 0.5f, float(r) * spread_f(0.5f), samples), exact, 3e-7);
      }
  const auto rising = [](double s) { return s; };
  EXPECT_EQ(slip_where_spread_reaches(rising, 0.5, 0.0, 64), 0.0);  // reached at 0
  EXPECT_EQ(slip_where_spread_reaches(rising, 0.5, 0.6, 64), 0.5);  // never reached
}

// A spread that rises through the threshold, dips below it and rises again: the scan
// finds the first crossing (0.05); one step, a plain bisection over [0, s1], a later one.
TEST(RuntimeFamily, SpreadThresholdSlipIsTheFirstCrossing) {
  const auto spread = [](double s) {
    return s < 0.1 ? 10.0 * s : s < 0.25 ? 1.0 - 0.8 * (s - 0.1) / 0.15 : 0.2 + 0.8 * (s - 0.25) / 0.25;
  };
  EXPECT_NEAR(slip_where_spread_reaches(spread, 0.5, 0.5, 64), 0.05, 1e-15);
  EXPECT_NEAR(slip_where_spread_reaches(spread, 0.5, 0.5, 1), 0.34375, 1e-15);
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
