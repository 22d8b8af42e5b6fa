// Held curve terms (model.hpp CurveTerm): a Family or set-point instantiated without the
// second exponential or the linear term must give what the full form gives for curves
// that have neither, refuse curves that have them, and the generated header's terms
// must be what its rows say.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "runtime_test_families.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"

namespace traction::runtime {
namespace {

using testing::compiled_family;
using testing::one_exponential_family;
using testing::two_exponential_family;

// A few roundings of a sum of terms of order 1.
template <typename T>
T near(T x) {
  return T(8) * std::numeric_limits<T>::epsilon() * (T(1) + std::fabs(x));
}

// The reduced family (Terms) against the full one on random k and s: f, df/dk, d2f/dk2,
// q(k); then look-ups and set-points on random points, statuses equal, results within
// their tolerances.
template <typename T, unsigned Terms>
void expect_same_as_full(const Calibration<double>& cal, unsigned seed) {
  const auto full = Family<T>::make(cal.cast<T>());
  const auto reduced = Family<T, Terms>::make(cal.cast<T>());
  ASSERT_EQ(full.status(), Status::kOk);
  ASSERT_EQ(reduced.status(), Status::kOk);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const T n = T(full.size());
  for (int i = 0; i < 2000; ++i) {
    const T k = T(1) + (n - T(1)) * T(unit(rng));
    const T s = full.slip_max() * T(unit(rng));
    const FamilyValue<T> a = full.value(k, s), b = reduced.value(k, s);
    EXPECT_NEAR(b.kappa_prime, a.kappa_prime, near(a.kappa_prime)) << "k " << k << " s " << s;
    EXPECT_NEAR(b.d_dk, a.d_dk, near(a.d_dk));
    EXPECT_NEAR(b.d2_dk2, a.d2_dk2, near(a.d2_dk2));
    EXPECT_NEAR(reduced.kappa_prime(k, s), full.kappa_prime(k, s), near(a.kappa_prime));
    const CurveParams<T> qa = full.params_at(k), qb = reduced.params_at(k);
    for (int p = 0; p < kParamCount; ++p) EXPECT_EQ(qb[p], qa[p]) << kParamNames[p];
    const CurveJet<T> ja = curve_jet<kJetSlip>(qa, s), jb = curve_jet<kJetSlip, Terms>(qb, s);
    EXPECT_NEAR(jb.ds, ja.ds, near(ja.ds));
    EXPECT_NEAR(jb.dss, ja.dss, near(ja.dss) * T(16));
    EXPECT_NEAR(jb.dsss, ja.dsss, near(ja.dsss) * T(256));
  }
  const T tol = default_setpoint_tolerance<T>();
  int setpoints = 0;
  for (int i = 0; i < 500; ++i) {
    const T s = full.min_slip() + (full.slip_max() - full.min_slip()) * T(unit(rng));
    const T rho_e = T(0.3 * unit(rng));
    const T k = T(1) + (n - T(1)) * T(unit(rng));
    const OperatingPoint<T> op{s, full.kappa_prime(k, s) - rho_e, rho_e};
    const LookupResult<T> la = lookup_curve(full, op), lb = lookup_curve(reduced, op);
    ASSERT_EQ(lb.status, la.status);
    if (!la.upd_con()) continue;
    EXPECT_NEAR(lb.index, la.index, T(4) * detail::index_tolerance<T>(full.size()));
    const SetpointInput<T> in{la.params, rho_e, T(0.1 * unit(rng)), T(unit(rng)), full.slip_max()};
    const SetpointResult<T> sa = optimal_setpoint<T>(in), sb = optimal_setpoint<T, Terms>(in);
    ASSERT_EQ(sb.status, sa.status);
    if (sa.status != Status::kOk) continue;
    ++setpoints;
    EXPECT_NEAR(sb.setpoint, sa.setpoint, T(2) * tol);
  }
  EXPECT_GT(setpoints, 400);
}

TEST(RuntimeTerms, OneExponentialFamilyWithoutItsHeldTermsIsTheFullForm) {
  expect_same_as_full<double, 0u>(one_exponential_family(), 1);
  expect_same_as_full<float, 0u>(one_exponential_family(), 2);
  expect_same_as_full<double, kTermLinear>(one_exponential_family(), 3);
}

TEST(RuntimeTerms, TwoExponentialFamilyWithoutTheLinearTermIsTheFullForm) {
  expect_same_as_full<double, kTermSecondExp>(two_exponential_family(), 4);
  expect_same_as_full<float, kTermSecondExp>(two_exponential_family(), 5);
}

TEST(RuntimeTerms, CompiledFamilyAsGenerated) {
  expect_same_as_full<double, generated_terms()>(compiled_family(), 6);
  expect_same_as_full<float, generated_terms()>(compiled_family(), 7);
}

TEST(RuntimeTerms, GeneratedTermsAreTheHeadersNonZeroRows) {
  const Calibration<double> cal = compiled_family();
  const auto nonzero = [&](int i) { return cal.sub[i][0] != 0.0 || cal.sub[i][1] != 0.0 || cal.sub[i][2] != 0.0; };
  EXPECT_EQ((generated_terms() & kTermSecondExp) != 0u, nonzero(kC1) || nonzero(kB1));
  EXPECT_EQ((generated_terms() & kTermLinear) != 0u, nonzero(kD));
  EXPECT_EQ(GeneratedFamily<double>::make(cal).status(), Status::kOk);
}

TEST(RuntimeTerms, FamilyWithATermItHoldsIsRejected) {
  EXPECT_EQ((Family<double, 0u>::make(two_exponential_family()).status()), Status::kOutOfRange);
  EXPECT_EQ((Family<float, kTermLinear>::make(two_exponential_family().cast<float>()).status()), Status::kOutOfRange);
  Calibration<double> linear = one_exponential_family();
  linear.sub[kD][0] = 1e-3;
  EXPECT_EQ((Family<double, kTermSecondExp>::make(linear).status()), Status::kOutOfRange);
  EXPECT_EQ(Family<double>::make(linear).status(), Status::kOk);
}

TEST(RuntimeTerms, SetpointForACurveWithAHeldTermIsOutOfRange) {
  const SetpointInput<double> plain{{0.6, 0.6, 8.0, 0.0, 0.0, 0.0}, 0.05, 0.04, 0.3, 0.5};
  EXPECT_EQ((optimal_setpoint<double, 0u>(plain).status), Status::kOk);
  SetpointInput<double> second = plain;
  second.params.c1 = 0.05;
  second.params.b1 = 0.7;
  EXPECT_EQ((optimal_setpoint<double, 0u>(second).status), Status::kOutOfRange);
  EXPECT_EQ((optimal_setpoint<double, kTermSecondExp>(second).status), Status::kOk);
  SetpointInput<double> linear = plain;
  linear.params.d = 0.05;
  const SetpointInput<float> linear_f{{0.6f, 0.6f, 8.0f, 0.0f, 0.0f, 0.05f}, 0.05f, 0.04f, 0.3f, 0.5f};
  EXPECT_EQ((optimal_setpoint<float, kTermSecondExp>(linear_f).status), Status::kOutOfRange);
  EXPECT_EQ((optimal_setpoint<double, kTermLinear>(linear).status), Status::kOk);
  EXPECT_EQ((optimal_setpoint<double, kTermLinear>(second).status), Status::kOutOfRange);
}

}  // namespace
}  // namespace traction::runtime
