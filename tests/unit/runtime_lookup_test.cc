// Curve look-up: inversion of the family, agreement of the paper's scan with the exact
// method, and a status (never a NaN) for every input that has no answer.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "runtime_test_families.hpp"
#include "traction/runtime/lookup.hpp"

namespace traction::runtime {
namespace {

std::vector<Calibration<double>> all_families() {
  std::vector<Calibration<double>> fams = {testing::compiled_family(),
                                           testing::two_exponential_family(),
                                           testing::one_exponential_family(),
                                           testing::biased_family()};
  for (const auto& c : testing::random_families(40, 11)) fams.push_back(c);
  return fams;
}

// Random (k, s) with s where the look-up is allowed; the point is then on curve k.
struct Case {
  double k, s, rho_e;
};
std::vector<Case> cases_for(const Family<double>& fam, int count, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Case> out;
  while (static_cast<int>(out.size()) < count) {
    const double s = fam.min_slip() + (fam.slip_max() - fam.min_slip()) * u(rng);
    if (fam.spread(s) < fam.min_spread()) continue;
    out.push_back({1.0 + (fam.size() - 1) * u(rng), s, 0.2 * u(rng)});
  }
  return out;
}

TEST(RuntimeLookup, NewtonInvertsTheFamilyTo1e6) {
  std::mt19937 rng(1);
  int checked = 0;
  for (const auto& cal : all_families()) {
    const auto fam = Family<double>::make(cal);
    ASSERT_TRUE(fam.ok());
    for (const Case& c : cases_for(fam, 250, rng)) {
      const double kappa = fam.kappa_prime(c.k, c.s) - c.rho_e;
      const LookupResult<double> r = lookup_curve(fam, {c.s, kappa, c.rho_e});
      ASSERT_TRUE(r.upd_con()) << status_name(r.status) << " k " << c.k << " s " << c.s;
      ASSERT_NEAR(r.index, c.k, 1e-6) << "s " << c.s;
      EXPECT_LE(r.evaluations, 2 + kMaxLookupIterations);
      const CurveParams<double> q = fam.params_at(c.k);
      for (int i = 0; i < kParamCount; ++i) EXPECT_NEAR(r.params[i], q[i], 1e-5 * (1 + q[i]));
      // |dkappa'| <= (df/dk) |dk| <= (df/dk) index_tolerance.
      EXPECT_NEAR(kappa_prime(r.params, c.s), kappa + c.rho_e,
                  1.01 * fam.value(c.k, c.s).d_dk * detail::index_tolerance<double>(fam.size()) + 1e-15);
      ++checked;
    }
  }
  EXPECT_GT(checked, 10000);
}

TEST(RuntimeLookup, NewtonNeedsFewEvaluations) {
  std::mt19937 rng(2);
  const auto fam = Family<double>::make(testing::compiled_family());
  int total = 0, worst = 0, count = 0;
  for (const Case& c : cases_for(fam, 2000, rng)) {
    const auto r = lookup_curve(fam, {c.s, fam.kappa_prime(c.k, c.s) - c.rho_e, c.rho_e});
    ASSERT_TRUE(r.upd_con());
    total += r.evaluations;
    worst = std::max(worst, r.evaluations);
    ++count;
  }
  // The two ends, the start from their cubic Hermite model and Halley steps: measured
  // 4.96 on average and 5 at worst (the secant/tangent start with Newton steps needed
  // 6.8 and 8).
  EXPECT_LT(static_cast<double>(total) / count, 5.5);
  EXPECT_LE(worst, 6);
}

TEST(RuntimeLookup, StepFollowsTheLocalQuadratic) {
  // The look-up's bracketed_newton step is Halley's, then one Newton step on the local quadratic
  // model g + g' d + g'' d^2 / 2: on a g whose curvature is constant the second point is
  // far closer to the root than Halley's step alone (measured: 0.001-0.03 of its error
  // for starts 0.4-0.8 away).
  for (const double start : {0.6, 1.4, 1.8}) {
    std::vector<double> points;
    const auto value = [](double x) {
      const double d = x - 1.0;
      return detail::RootValue<double>{d - 0.3 * d * d, 1.0 - 0.6 * d, -0.6};
    };
    const auto g = [&](double x) {
      points.push_back(x);
      return value(x);
    };
    double lo = 0.0, hi = 2.0;
    int evaluations = 0;
    ASSERT_EQ(detail::bracketed_newton<true>(g, lo, hi, start, 1e-9, 0.0, 40, evaluations), Status::kOk);
    ASSERT_GE(points.size(), 2u);
    const auto v = value(start);
    const double halley = start - 2 * v.g * v.slope / (2 * v.slope * v.slope - v.g * v.curvature);
    EXPECT_LT(std::fabs(points[1] - 1.0), 0.05 * std::fabs(halley - 1.0)) << "start " << start;
  }
}

TEST(RuntimeLookup, LinearFamilyNeedsFewEvaluationsInFloat) {
  // The linear model's family (data/soils.csv) bunches towards k = n at small slip, where
  // the Hermite start is up to 0.35 off and f(k) is close to a quadratic: Halley's step
  // alone left a third Newton evaluation (5 in all) for about 1 look-up in 500 of the
  // firmware's sweep; with the quadratic model's step none needs more than 4.
  std::mt19937 rng(7);
  const auto fd = Family<double>::make(testing::linear_family());
  const auto ff = Family<float, kTermLinear>::make(testing::linear_family().cast<float>());
  ASSERT_TRUE(ff.ok());
  int worst = 0, count = 0;
  for (const Case& c : cases_for(fd, 20000, rng)) {
    const float s = static_cast<float>(c.s), rho_e = static_cast<float>(c.rho_e);
    if (ff.spread(s) < ff.min_spread()) continue;
    const auto r = lookup_curve(ff, {s, ff.kappa_prime(static_cast<float>(c.k), s) - rho_e, rho_e});
    ASSERT_TRUE(r.upd_con()) << status_name(r.status);
    EXPECT_NEAR(r.index, c.k, 2e-3);
    worst = std::max(worst, r.evaluations);
    ++count;
  }
  EXPECT_GT(count, 19000);
  EXPECT_LE(worst, 4);
}

TEST(RuntimeLookup, ScanAgreesWithNewton) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const auto& cal : all_families()) {
    const auto fam = Family<double>::make(cal);
    for (int i = 0; i < 1000; ++i) {
      // Points inside, near and outside the family, at any slip, so that the two
      // methods also agree on UPD_CON = 0 and its reason.
      const double s = fam.slip_max() * u(rng);
      const double kp = -0.1 + 1.1 * u(rng);
      const double rho_e = 0.1 * u(rng);
      const OperatingPoint<double> p{s, kp - rho_e, rho_e};
      const auto fast = lookup_curve(fam, p, LookupMethod::kHalley);
      const auto scan = lookup_curve(fam, p, LookupMethod::kScan);
      ASSERT_EQ(fast.status, scan.status) << "s " << s << " kappa' " << kp;
      if (!fast.upd_con()) continue;
      // Same bracketing pair of integer curves ...
      EXPECT_LE(std::floor(scan.index), fast.index + 1e-9);
      EXPECT_GE(std::floor(scan.index) + 1.0, fast.index - 1e-9);
      // ... and the curve found by linear interpolation between them passes close to
      // the point (its index can differ more where the curves bunch together).
      EXPECT_NEAR(kappa_prime(scan.params, s), kp, 1e-3) << "s " << s;
      EXPECT_NEAR(scan.index, fast.index, 0.25) << "s " << s;
      EXPECT_LE(scan.evaluations, fam.size());
    }
  }
}

TEST(RuntimeLookup, ScanIsExactOnIntegerCurves) {
  const auto fam = Family<double>::make(testing::compiled_family());
  for (int k = 1; k <= fam.size(); ++k) {
    const double s = 0.3;
    const auto r = lookup_curve(fam, {s, fam.kappa_prime(k, s) - 0.05, 0.05}, LookupMethod::kScan);
    ASSERT_TRUE(r.upd_con());
    EXPECT_NEAR(r.index, k, 1e-9);
  }
}

TEST(RuntimeLookup, FamilyEndsAreInsideJustBeyondAreOutside) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  const double s = 0.25, n = fam.size();
  for (LookupMethod m : {LookupMethod::kHalley, LookupMethod::kScan}) {
    EXPECT_NEAR(lookup_curve(fam, {s, fam.kappa_prime(1.0, s), 0.0}, m).index, 1.0, 1e-9);
    EXPECT_NEAR(lookup_curve(fam, {s, fam.kappa_prime(n, s), 0.0}, m).index, n, 1e-9);
    EXPECT_EQ(lookup_curve(fam, {s, fam.kappa_prime(1.0, s) - 1e-9, 0.0}, m).status,
              Status::kBelowFamily);
    EXPECT_EQ(lookup_curve(fam, {s, fam.kappa_prime(n, s) + 1e-9, 0.0}, m).status,
              Status::kAboveFamily);
  }
}

TEST(RuntimeLookup, RhoEShiftsThePoint) {
  const auto fam = Family<double>::make(testing::two_exponential_family());
  const double s = 0.2, k = 9.5;
  const double kp = fam.kappa_prime(k, s);
  for (double rho_e : {0.0, 0.03, 0.12}) {
    const auto r = lookup_curve(fam, {s, kp - rho_e, rho_e});
    EXPECT_NEAR(r.index, k, detail::index_tolerance<double>(fam.size()));
    EXPECT_DOUBLE_EQ(r.kappa_prime, kp);
  }
}

TEST(RuntimeLookup, SlipTooSmallBelowTheSpreadThreshold) {
  const auto fam = Family<double>::make(testing::compiled_family());
  for (LookupMethod m : {LookupMethod::kHalley, LookupMethod::kScan}) {
    for (double s : {0.0, 0.25 * fam.min_slip(), 0.999 * fam.min_slip()}) {
      const auto r = lookup_curve(fam, {s, fam.kappa_prime(3.0, s), 0.0}, m);
      EXPECT_EQ(r.status, Status::kSlipTooSmall) << s;
    }
    EXPECT_TRUE(lookup_curve(fam, {1.001 * fam.min_slip(), fam.kappa_prime(3.0, 1.001 * fam.min_slip()), 0.0}, m)
                    .upd_con());
  }
}

TEST(RuntimeLookup, BadInputsGiveAStatusNeverANumber) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const auto fam = Family<double>::make(testing::compiled_family());
  const auto expect_no_number = [](const LookupResult<double>& r, Status want) {
    EXPECT_EQ(r.status, want);
    EXPECT_FALSE(r.upd_con());
    EXPECT_EQ(r.index, 0.0);
    for (int i = 0; i < kParamCount; ++i) EXPECT_EQ(r.params[i], 0.0);
  };
  for (LookupMethod m : {LookupMethod::kHalley, LookupMethod::kScan}) {
    for (double bad : {nan, inf, -inf}) {
      expect_no_number(lookup_curve(fam, {bad, 0.3, 0.05}, m), Status::kNotFinite);
      expect_no_number(lookup_curve(fam, {0.2, bad, 0.05}, m), Status::kNotFinite);
      expect_no_number(lookup_curve(fam, {0.2, 0.3, bad}, m), Status::kNotFinite);
    }
    expect_no_number(lookup_curve(fam, {-0.01, 0.3, 0.05}, m), Status::kOutOfRange);
    expect_no_number(lookup_curve(fam, {fam.slip_max() + 1e-9, 0.3, 0.05}, m), Status::kOutOfRange);
    expect_no_number(lookup_curve(fam, {0.2, 1.5, 0.05}, m), Status::kOutOfRange);
    expect_no_number(lookup_curve(fam, {0.2, -1.5, 0.05}, m), Status::kOutOfRange);
    expect_no_number(lookup_curve(fam, {0.2, 0.3, -0.01}, m), Status::kOutOfRange);
    expect_no_number(lookup_curve(fam, {0.2, 0.3, 1.5}, m), Status::kOutOfRange);
    expect_no_number(lookup_curve(fam, {0.2, -0.9, 0.0}, m), Status::kBelowFamily);
    expect_no_number(lookup_curve(fam, {0.2, 0.99, 0.0}, m), Status::kAboveFamily);
  }
  // A rejected family answers nothing.
  auto cal = testing::compiled_family();
  cal.n = 1;
  expect_no_number(lookup_curve(Family<double>::make(cal), {0.2, 0.3, 0.05}), Status::kInvalidFamily);
}

TEST(RuntimeLookup, FloatAgreesWithDouble) {
  std::mt19937 rng(4);
  for (const auto& cal : {testing::compiled_family(), testing::two_exponential_family()}) {
    const auto fd = Family<double>::make(cal);
    const auto ff = Family<float>::make(cal.cast<float>());
    ASSERT_TRUE(ff.ok());
    for (const Case& c : cases_for(fd, 2000, rng)) {
      const float s = static_cast<float>(c.s), rho_e = static_cast<float>(c.rho_e);
      const float kappa = ff.kappa_prime(static_cast<float>(c.k), s) - rho_e;
      if (ff.spread(s) < ff.min_spread()) continue;  // the threshold itself rounds
      for (LookupMethod m : {LookupMethod::kHalley, LookupMethod::kScan}) {
        const auto rf = lookup_curve(ff, {s, kappa, rho_e}, m);
        const auto rd = lookup_curve(fd, {c.s, static_cast<double>(kappa), c.rho_e}, m);
        ASSERT_TRUE(rf.upd_con()) << status_name(rf.status);
        ASSERT_TRUE(rd.upd_con());
        // kappa carries float rounding (6e-8); dk = dkappa / (df/dk) with df/dk >= ~1e-3.
        EXPECT_NEAR(rf.index, rd.index, 2e-3) << "k " << c.k << " s " << c.s;
        if (m == LookupMethod::kHalley) {
          EXPECT_NEAR(rf.index, c.k, 2e-3);
        }
      }
    }
  }
}

}  // namespace
}  // namespace traction::runtime
