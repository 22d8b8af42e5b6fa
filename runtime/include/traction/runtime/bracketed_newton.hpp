#pragma once
// The root finder behind the fast look-up (root in the curve index k) and the fast
// set-point (root of the objective's slope in s): Newton's method kept inside a bracket.
//
// Given g increasing through its root on [lo, hi], g(lo) < 0 < g(hi), with g and g'
// known at both ends, it
//   - starts half-way between the secant root and the nearer end's tangent root: for a
//     g of one convexity the two lie on either side of the root, so the start is
//     within half their distance of it (measured: 10 % fewer evaluations than either);
//   - takes Newton steps while they stay inside the bracket and at least halve the
//     step before last, and bisects otherwise, so the worst case is bisection's
//     log2((hi - lo) / tol) steps and the usual case quadratic convergence;
//   - when a Newton step gets shorter than the tolerance, evaluates one tolerance
//     beyond the Newton target instead, so that the bracket closes from both sides;
// and stops when the bracket is at most 2 tol wide (the root is then within tol of
// its middle) or |g| <= noise (the sign of g is rounding). Every point it evaluates is
// strictly inside the bracket, so it can never return a value outside [lo, hi].

#include <cmath>

#include "traction/runtime/status.hpp"

namespace traction::runtime::detail {

template <typename T>
struct RootValue {
  T g;      // function value
  T slope;  // its derivative
};

// On kOk, [lo, hi] is the final bracket (lo == hi if a point with |g| <= noise was hit).
// G: RootValue<T>(T x) noexcept. At most max_iterations evaluations of g.
template <typename T, typename G>
Status bracketed_newton(const G& g, T& lo, T& hi, RootValue<T> at_lo, RootValue<T> at_hi, T tol,
                        T noise, int max_iterations, int& evaluations) noexcept {
  using std::fabs;
  const auto inside = [&](T x) { return x > lo && x < hi; };
  T x = lo + (hi - lo) * at_lo.g / (at_lo.g - at_hi.g);  // secant root
  {
    const T tangent_lo = lo - at_lo.g / at_lo.slope;
    const T tangent_hi = hi - at_hi.g / at_hi.slope;
    const T tangent = fabs(tangent_lo - x) < fabs(tangent_hi - x) ? tangent_lo : tangent_hi;
    if (inside(tangent)) x = x + (tangent - x) / T(2);  // false for NaN (zero slope)
  }
  if (!inside(x)) x = lo + (hi - lo) / T(2);
  T last_step = hi - lo;
  for (int it = 0; it < max_iterations; ++it) {
    const RootValue<T> v = g(x);
    ++evaluations;
    if (fabs(v.g) <= noise) {
      lo = hi = x;
      return Status::kOk;
    }
    (v.g < T(0) ? lo : hi) = x;
    if (hi - lo <= T(2) * tol) return Status::kOk;
    T next = x - v.g / v.slope;
    if (!(v.slope > T(0)) || !inside(next) || fabs(T(2) * v.g) > fabs(last_step * v.slope)) {
      next = lo + (hi - lo) / T(2);
    } else if (fabs(next - x) < tol) {
      next += next > x ? tol : -tol;
      if (!inside(next)) next = lo + (hi - lo) / T(2);
    }
    last_step = next - x;
    x = next;
  }
  return Status::kNotConverged;
}

}  // namespace traction::runtime::detail
