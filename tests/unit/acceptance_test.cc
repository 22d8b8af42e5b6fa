// The acceptance rule of a family as calib and fit apply it (runtime::
// visit_family_conditions on their grids), against independent references: dense
// grids and finite differences of kappa'.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

#include "traction_source_paths.hpp"
#include "reference_fit.hpp"
#include "runtime_test_families.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/constrained_family.hpp"
#include "traction/runtime/family.hpp"

namespace {

namespace rt = traction::runtime;
using ::testing::HasSubstr;
using traction::calib::CalibrationOptions;
using traction::calib::check_family;
using traction::calib::FamilyCheck;

// a0 = c0 = 0.30 + 0.02 k, b0 = 8 + 0.1 k: one exponential, ordered, valid.
rt::Calibration<double> simple_family() {
  rt::Calibration<double> cal{};
  cal.n = 25;
  cal.s1 = 0.5;
  const double a[3] = {0.30, 0.02, 0.0}, b0[3] = {8.0, 0.1, 0.0};
  for (int j = 0; j < 3; ++j) cal.sub[rt::kA0][j] = a[j], cal.sub[rt::kC0][j] = a[j], cal.sub[rt::kB0][j] = b0[j];
  return cal;
}

// Curves that cross near s = 0.015, where the spread is below 20 % of spread(s1).
rt::Calibration<double> folded_below_threshold() {
  return rt::testing::family_through({0.40, 0.40, 15.0, 0.0, 0.0, 0.0}, {0.60, 0.60, 10.0, 0.0, 0.0, 0.0},
                                     {0.80, 0.80, 7.0, 0.0, 0.0, 0.0});
}

double spread(const rt::Calibration<double>& cal, double s) {
  return rt::kappa_prime(cal.params_at(cal.n), s) - rt::kappa_prime(cal.params_at(1.0), s);
}

// df/dk by a central difference of kappa'(s; q(k)): independent of the runtime's jet.
double dkappa_dk(const rt::Calibration<double>& cal, double k, double s) {
  const double h = 1e-5;
  return (rt::kappa_prime(cal.params_at(k + h), s) - rt::kappa_prime(cal.params_at(k - h), s)) / (2.0 * h);
}

TEST(Acceptance, KappaAtS1MustBePositiveOnEveryMember) {
  const CalibrationOptions o;
  FamilyCheck check;
  for (double eps : {-1e-6, 1e-6}) {
    auto cal = simple_family();
    cal.sub[rt::kA0][0] += eps - rt::kappa_prime(cal.params_at(1.0), cal.s1);
    const std::string why = check_family(cal, o, check);
    EXPECT_NEAR(check.min_kappa_at_s1, eps, 1e-12);
    if (eps < 0) {
      EXPECT_THAT(why, HasSubstr("condition 3: kappa'(s1) = -1e-06 <= 0 at k = 1.000"));
      EXPECT_EQ(rt::Family<double>::make(cal).status(), rt::Status::kNoTraction);
    } else {
      EXPECT_EQ(why, "");
    }
  }
}

// Below the threshold the look-up refuses, so no order is asked there; the check starts
// where the spread first reaches it (a dense scan is the reference).
TEST(Acceptance, OrderIsCheckedFromWhereTheLookUpAnswers) {
  const auto cal = folded_below_threshold();
  ASSERT_LT(spread(cal, 0.01), 0.0);  // the fold is real
  const CalibrationOptions o;
  FamilyCheck check;
  EXPECT_EQ(check_family(cal, o, check), "");
  const double threshold = rt::kDefaultMinSpreadFraction * spread(cal, cal.s1);
  double first = cal.s1;
  for (int g = 0; g <= 500000; ++g)
    if (spread(cal, cal.s1 * g / 500000) >= threshold) {
      first = cal.s1 * g / 500000;
      break;
    }
  EXPECT_NEAR(check.monotone_from_slip, first, 1e-6);
  EXPECT_GT(check.monotone_from_slip, 0.05);
  // The smallest df/dk on the checked range, against finite differences on a finer grid.
  double lowest = std::numeric_limits<double>::infinity();
  for (int b = 0; b <= 400; ++b) {
    const double s = check.monotone_from_slip + (cal.s1 - check.monotone_from_slip) * b / 400;
    if (spread(cal, s) < threshold) continue;
    for (int a = 0; a <= 960; ++a) lowest = std::min(lowest, dkappa_dk(cal, 1.0 + 24.0 * a / 960, s));
  }
  EXPECT_GT(check.min_dkappa_dk, 0.0);
  EXPECT_NEAR(check.min_dkappa_dk, lowest, 1e-3 * lowest);
}

traction::fit::FamilyConditions margins(double dkappa_dk) {
  traction::fit::FamilyConditions c;
  c.n = 25;
  c.s1 = 0.5;
  c.slip_from = 0.05;  // at s = 0 these families' curves all start at kappa' = 0
  c.min_dkappa_dk = [dkappa_dk](double) { return dkappa_dk; };
  c.min_param.fill(0.0);
  c.max_param.fill(100.0);
  c.min_slope_term = 1e-3;
  c.min_kappa_at_s1 = 1e-3;
  return c;
}

// The fit's feasibility test fails exactly the indices whose worst slip falls below the
// margin, at that slip, on its grid of 8 (n - 1) + 1 indices and 96 slips over
// [slip_from, s1] (finite differences are the reference; points within 1e-7 of the
// margin are left out, where the difference's error could decide).
TEST(Acceptance, FitConditionsFailWhereADenseReferenceFails) {
  const double margin = 0.01;
  const auto folded = rt::testing::family_through({0.36, 0.36, 6.0, 0.0, 0.0, 0.0}, {0.80, 0.80, 8.0, 0.0, 0.0, 0.0},
                                                  {0.86, 0.86, 3.0, 0.0, 0.0, 0.0});
  const auto c = margins(margin);
  std::set<int> failing, clear;
  for (int a = 0; a <= 8 * 24; ++a) {
    double worst = std::numeric_limits<double>::infinity();
    for (int b = 0; b < 96; ++b) worst = std::min(worst, dkappa_dk(folded, 1.0 + a / 8.0, 0.05 + 0.45 * b / 95) - margin);
    if (std::fabs(worst) > 1e-7) (worst < 0 ? failing : clear).insert(a);
  }
  ASSERT_GT(failing.size(), 10u);
  ASSERT_GT(clear.size(), 10u);
  std::set<int> reported;
  for (const auto& p : traction::fit::failed_conditions(folded, c)) {
    if (p.kind != traction::fit::ConditionPoint::kMonotone) continue;
    const int a = static_cast<int>(std::lround((p.k - 1.0) * 8.0));
    reported.insert(a);
    EXPECT_NEAR(p.value, dkappa_dk(folded, p.k, p.s) - margin, 1e-7);
  }
  for (int a : failing) EXPECT_TRUE(reported.count(a)) << "k = " << 1.0 + a / 8.0;
  for (int a : clear) EXPECT_FALSE(reported.count(a)) << "k = " << 1.0 + a / 8.0;
}

// Condition 1 at the exact minimum, conditions 2 and 3 against their margins; a fixed
// row is not asked; invalid conditions are an error, not "no failure".
TEST(Acceptance, FitConditionsNameEachBrokenCondition) {
  using P = traction::fit::ConditionPoint;
  auto c = margins(1e-6);
  auto cal = simple_family();
  EXPECT_TRUE(traction::fit::failed_conditions(cal, c).empty());
  auto dipped = cal;  // b0(k) = 1e-4 (k - 13)^2 - 1e-3 + ... dips below 0 at k = 13
  dipped.sub[rt::kB0][0] = -1e-3 + 1e-4 * 169.0, dipped.sub[rt::kB0][1] = -2e-4 * 13.0, dipped.sub[rt::kB0][2] = 1e-4;
  bool vertex = false;
  for (const P& p : traction::fit::failed_conditions(dipped, c))
    if (p.kind == P::kParam && p.param == rt::kB0 && std::fabs(p.k - 13.0) < 1e-9) vertex = std::fabs(p.value + 1e-3) < 1e-12;
  EXPECT_TRUE(vertex);
  c.fixed_row[rt::kB0] = true;
  for (const P& p : traction::fit::failed_conditions(dipped, c)) EXPECT_NE(p.kind, P::kParam);
  c.fixed_row[rt::kB0] = false;

  auto dry = cal;  // kappa'(s1) below its margin 1e-3 for k < about 1.5
  dry.sub[rt::kA0][0] += 5e-4 - rt::kappa_prime(cal.params_at(1.0), cal.s1);
  std::set<double> low;
  for (const P& p : traction::fit::failed_conditions(dry, c))
    if (p.kind == P::kKappaAtS1) low.insert(p.k);
  std::set<double> expected;
  for (int a = 0; a <= 8 * 24; ++a)
    if (rt::kappa_prime(dry.params_at(1.0 + a / 8.0), dry.s1) < 1e-3) expected.insert(1.0 + a / 8.0);
  EXPECT_FALSE(expected.empty());
  EXPECT_EQ(low, expected);

  c.slip_from = c.s1;
  EXPECT_THROW(traction::fit::failed_conditions(cal, c), std::invalid_argument);
}

// A fold between the fine grid's slips: tests/data/curves/fold_between_solver_slips.csv
// (corpus set 182: Wismer-Luth C_n 15..90, close neighbours, digitised, noise sd 0.0042).
// Solved under the conditions on the fine grid alone, the joint families from two of the
// starts had d kappa'/dk = -6.7e-8 at slip 0.0026 (k = 25), between its slips 0 and
// 0.0053, where the acceptance grid starts; refused after the fit. Every family the
// constrained fits report as feasible passes the acceptance check.
TEST(Acceptance, ConstrainedFitsHoldTheOrderOnTheAcceptanceGrid) {
  const auto set = traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) +
                                                    "/tests/data/curves/fold_between_solver_slips.csv");
  for (rt::CurveModel model : {rt::CurveModel::kTwoExponential, rt::CurveModel::kTwoExponentialLinear}) {
    CalibrationOptions o;
    o.model = model;
    const auto r = traction::calib::calibrate(set, o);
    EXPECT_TRUE(r.ok) << r.refusal;
    int constrained = 0;
    for (const auto& a : r.attempts) {
      if (a.detail.find("SLSQP") == std::string::npos || a.detail.find("still fail") != std::string::npos) continue;
      ++constrained;
      EXPECT_THAT(a.detail, ::testing::Not(HasSubstr("does not increase with k"))) << a.method;
    }
    EXPECT_GE(constrained, 2) << rt::model_name(model);
  }
}

// Curves that share a plateau (tests/data/curves/common_plateau_two_decimals.csv: three
// curves, 2 decimals, fitted kappa'(0.5) 0.771-0.775): the spread at s1 is about zero,
// so a margin of d kappa'/dk scaled by it vanishes (1e-11), below float's rounding of
// d kappa'/dk (7e-8) and between the runtime's grid slips, and the linear model's
// constrained families were refused after the fit. Against references that share no
// code with the calibration: each curve's dense multi-start optimum
// (tests/corpus/reference_fit.hpp) and a dense scan of the family over k.
TEST(Acceptance, ACommonPlateauAtTwoDecimalsCalibratesWithBothModels) {
  const auto set = traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) +
                                                    "/tests/data/curves/common_plateau_two_decimals.csv");
  for (rt::CurveModel model : {rt::CurveModel::kTwoExponential, rt::CurveModel::kTwoExponentialLinear}) {
    CalibrationOptions o;
    o.model = model;
    const auto r = traction::calib::calibrate(set, o);
    ASSERT_TRUE(r.ok) << rt::model_name(model) << ": " << r.refusal;
    EXPECT_EQ(r.method_used, traction::calib::Method::kJoint);
    EXPECT_TRUE(rt::Family<double>::make(r.calibration).ok());
    EXPECT_TRUE(rt::Family<float>::make(r.calibration.cast<float>()).ok());
    // A family the constrained fit calls feasible is one the runtime accepts in double
    // (its grid is among the fit's); float is held by the margin where look-ups answer,
    // and every family is checked in float before it is written.
    for (const auto& a : r.attempts) {
      if (a.detail.find("SLSQP") != std::string::npos && a.detail.find("still fail") == std::string::npos) {
        EXPECT_THAT(a.detail, ::testing::Not(HasSubstr("the runtime refuses this family:"))) << a.method;
      }
    }
    traction::corpus::ReferenceOptions ro = traction::corpus::ReferenceOptions::of(o.fit);
    ro.model = model;
    double worst_gap = -std::numeric_limits<double>::infinity();
    for (const auto& c : set.curves) {
      const double optimum = traction::corpus::reference_fit(c.slip, c.kappa_prime, ro).nrmse;
      const auto [lo, hi] = std::minmax_element(c.kappa_prime.begin(), c.kappa_prime.end());
      double best = std::numeric_limits<double>::infinity();
      for (int a = 0; a <= 2400; ++a) {
        const auto q = r.calibration.params_at(1.0 + (r.calibration.n - 1.0) * a / 2400.0);
        double sse = 0.0;
        for (std::size_t l = 0; l < c.slip.size(); ++l) sse += std::pow(c.kappa_prime[l] - rt::kappa_prime(q, c.slip[l]), 2);
        best = std::min(best, std::sqrt(sse / static_cast<double>(c.slip.size())) / (*hi - *lo));
      }
      worst_gap = std::max(worst_gap, 100.0 * (best - optimum));
    }
    std::printf("%s: worst family NRMSE - curve optimum %.3f pp\n", rt::model_name(model), worst_gap);
    EXPECT_LT(worst_gap, 0.05) << rt::model_name(model);  // measured 0.023 and 0.010
  }
}

}  // namespace
