#pragma once
// Checks of a set-point result shared by tests/invariants/runtime_invariants.cc and
// fuzz/fuzz_runtime.cc: every figure of a kOk result finite and in range, and the
// set-point the maximiser of J against a grid computed from the definition.

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "traction/runtime/model.hpp"
#include "traction/runtime/setpoint.hpp"

namespace traction::checks {

namespace rt = traction::runtime;

// A set-point result: kOk with every figure finite and the set-point in [s0, s1], or a
// status with the figures 0.
template <typename T>
bool setpoint_ok(const rt::SetpointResult<T>& r, T s1, long i, const char* which) {
  const bool ok = r.status == rt::Status::kOk
                      ? std::isfinite(r.setpoint) && std::isfinite(r.s0) && std::isfinite(r.kappa) &&
                            std::isfinite(r.efficiency) && std::isfinite(r.objective) && r.s0 >= T(0) &&
                            r.setpoint >= r.s0 && r.setpoint <= s1
                      : r.setpoint == T(0) && r.kappa == T(0) && r.efficiency == T(0) && r.objective == T(0);
  if (!ok)
    std::fprintf(stderr, "%s set-point %ld: %s, set-point %g in [%g, %g], kappa %g, eta_t %g, J %g\n", which, i,
                rt::status_name(r.status), static_cast<double>(r.setpoint), static_cast<double>(r.s0),
                static_cast<double>(s1), static_cast<double>(r.kappa), static_cast<double>(r.efficiency),
                static_cast<double>(r.objective));
  return ok;
}

// J at the set-point is at least J on a grid of 65 slips over [s0, s1], computed here in
// double from the definition (26)-(28), less what the set-point's tolerance allows: within
// tol of the maximiser, J is at most L tol below its maximum, L = |J'| bounded by twice
// the grid's steepest difference quotient; plus float's rounding of J.
template <typename T>
bool maximises(const rt::SetpointInput<T>& in, const rt::SetpointResult<T>& r, T tol, long i, const char* which) {
  const auto j_at = [&](double s) {
    const rt::CurveParams<double> q{in.params.a0, in.params.c0, in.params.b0, in.params.c1, in.params.b1, in.params.d};
    const double kp = rt::kappa_prime(q, s);
    const double kappa = kp - static_cast<double>(in.rho_e);
    const double sigma = static_cast<double>(in.sigma);
    return sigma * kappa + (1.0 - sigma) * kappa / (kp + static_cast<double>(in.rho_i)) * (1.0 - s);
  };
  const double s0 = static_cast<double>(r.s0), s1 = static_cast<double>(in.s1);
  const double at = j_at(static_cast<double>(r.setpoint));
  double grid[65], slope = 0.0;
  for (int k = 0; k <= 64; ++k) {
    grid[k] = j_at(s0 + (s1 - s0) * k / 64.0);
    if (k > 0) slope = std::max(slope, std::fabs(grid[k] - grid[k - 1]) / ((s1 - s0) / 64.0));
  }
  const double rounding = sizeof(T) >= sizeof(double) ? 1e-12 : 1e-5;
  const double allowance = 2.0 * slope * static_cast<double>(tol) + rounding * (1.0 + std::fabs(at));
  for (int k = 0; k <= 64; ++k) {
    const double s = s0 + (s1 - s0) * k / 64.0;
    const double j = grid[k];
    if (j > at + allowance) {
      const rt::CurveParams<T>& q = in.params;
      std::fprintf(stderr,
                   "%s set-point %ld: J(%g) = %.9g < J(%g) = %.9g (q = %.17g %.17g %.17g %.17g %.17g %.17g, sigma %.17g, "
                   "rho_e %.17g, rho_i %.17g)\n",
                   which, i, static_cast<double>(r.setpoint), at, s, j, static_cast<double>(q.a0),
                   static_cast<double>(q.c0), static_cast<double>(q.b0), static_cast<double>(q.c1),
                   static_cast<double>(q.b1), static_cast<double>(q.d), static_cast<double>(in.sigma),
                   static_cast<double>(in.rho_e), static_cast<double>(in.rho_i));
      return false;
    }
  }
  return true;
}

}  // namespace traction::checks
