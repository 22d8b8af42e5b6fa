// The ends of the set-point's search interval, against their definitions: Remark 2's s0
// where D = kappa' + rho_i first is positive, and the end of the pull for a falling curve
// (d > 0). Runtime headers only, like every test of traction_runtime_tests.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "traction/runtime/setpoint.hpp"

namespace traction::runtime {
namespace {

// J(s) from model.hpp's definitions (26)-(28).
double objective(const SetpointInput<double>& in, double s) {
  return in.sigma * net_traction_ratio(in.params, s, in.rho_e) +
         (1.0 - in.sigma) * traction_efficiency(in.params, s, in.rho_e, in.rho_i);
}

double grid_argmax(const SetpointInput<double>& in, double lo, double hi, int points) {
  double best_s = lo, best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < points; ++i) {
    const double s = lo + (hi - lo) * i / (points - 1);
    if (objective(in, s) > best) best = objective(in, s), best_s = s;
  }
  return best_s;
}

// Remark 2's s0 needs D = kappa' + rho_i > 0, strictly: a bias-free curve (kappa'(0) = 0
// exactly, dyadic parameters) with rho_e = rho_i = sigma = 0 has D(0) = 0, where
// eta_t = 0 / 0. J = eta_t = 1 - s on (0, s1], so the set-point is s0 = ds.
TEST(RuntimeSetpointBounds, LowerBoundNeedsAStrictlyPositiveD) {
  const SetpointInput<double> in{CurveParams<double>{0.75, 0.5, 8.0, 0.25, 0.5, 0.0}, 0.0, 0.0, 0.0, 0.5};
  ASSERT_EQ(kappa_prime(in.params, 0.0), 0.0);
  for (SearchMethod m : {SearchMethod::kHalley, SearchMethod::kGoldenSection}) {
    SetpointOptions<double> opt;
    opt.method = m;
    const SetpointResult<double> r = optimal_setpoint(in, opt);
    ASSERT_EQ(r.status, Status::kOk);
    EXPECT_EQ(r.s0, 0.005);
    EXPECT_NEAR(r.setpoint, 0.005, opt.tolerance);
    EXPECT_NEAR(r.efficiency, 1.0 - r.setpoint, 1e-12);
    EXPECT_NEAR(r.objective, 1.0 - r.setpoint, 1e-12);
    EXPECT_NEAR(r.kappa, kappa_prime(in.params, r.setpoint), 1e-15);
  }
}

// A falling curve (d > 0) whose net pull kappa = kappa' - rho_e drops below 0 before s1
// while kappa' itself stays positive: the search ends where kappa does, not kappa'.
// Every such problem against a dense grid.
TEST(RuntimeSetpointBounds, FallingCurveSearchEndsWhereThePullEnds) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int cases = 0;
  for (int i = 0; i < 3000; ++i) {
    const double a0 = 0.4 + 0.5 * u(rng);
    const CurveParams<double> q{a0, a0, 5.0 + 15.0 * u(rng), 0.0, 0.0, 0.2 + 0.6 * u(rng)};
    const SetpointInput<double> in{q, 0.05 + 0.35 * u(rng), 0.01 + 0.2 * u(rng), 0.5 * u(rng), 0.9};
    double peak = -1.0;
    for (int j = 0; j <= 900; ++j) peak = std::max(peak, kappa_prime(q, 0.001 * j) - in.rho_e);
    if (!(peak > 0.0 && kappa_prime(q, in.s1) - in.rho_e < 0.0 && kappa_prime(q, in.s1) > 0.0)) continue;
    const SetpointResult<double> r = optimal_setpoint(in);
    ASSERT_EQ(r.status, Status::kOk);
    ++cases;
    const double best = grid_argmax(in, r.s0, in.s1, 20001);
    ASSERT_LE(objective(in, best) - r.objective, 1e-9) << "set-point " << r.setpoint << ", grid " << best;
    ASSERT_GE(r.kappa, 0.0);
  }
  EXPECT_GT(cases, 300);
}

}  // namespace
}  // namespace traction::runtime
