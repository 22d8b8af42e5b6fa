#pragma once
// Curve look-up: which curve of the calibrated family passes through one estimated
// operating point (docs/method.md section 4, "Run time"; paper Fig. 7).
//
// The estimator gives slip s, the net traction ratio kappa (with its bias) and the
// external rolling resistance rho_e. The family's curves carry no bias, so the point
// is shifted to kappa' = kappa + rho_e (26) and the look-up solves
//
//   f(k, s) = kappa'(s; q(k)) = kappa'       for the real index k in [1, n].
//
// Because f rises strictly with k at every slip where look-ups are allowed (checked
// when the Family is made, see family.hpp), the solution exists exactly when
// f(1, s) <= kappa' <= f(n, s), and is then unique. Two methods:
//
//   LookupMethod::kScan    the paper's reference: walk the n integer curves until two
//                          neighbours bracket kappa', interpolate the index linearly
//                          between them. O(n) curve evaluations; the result is exact
//                          only where f is linear in k between the neighbours, so the
//                          curve q(k) it returns passes the point only approximately:
//                          to 2e-4 in kappa' at worst for the shipped 25-curve family
//                          (20 000 random points), while k itself can be off by up to
//                          0.13 near min_slip, where the curves bunch together.
//   LookupMethod::kHalley  the exact method, default: Halley's method on k inside the
//                          bracket [1, n] (bracketed_newton.hpp; f, df/dk and d2f/dk2
//                          share two exp calls), started from the root of the cubic
//                          Hermite model of f through the two end evaluations
//                          (hermite_start), falling back to bisection whenever a step
//                          would leave the bracket or shrink it too slowly. It stops at
//                          |k - k*| <= index_tolerance(n) (2.5e-9 for n = 25 in double,
//                          1.2e-5 in float) or a residual at the rounding level of f:
//                          for the shipped family after 2 evaluations past the ends in
//                          float (3 in double; the secant/tangent start with Newton
//                          steps needed up to 5 and 6). Bisection alone would need
//                          log2(n / tol) ~ 33 steps; after kMaxLookupIterations it
//                          reports Status::kNotConverged rather than a loose index.
//
// Both methods share the checks, in this order, so that they agree on UPD_CON:
//   family rejected at make()                   -> kInvalidFamily
//   s, kappa or rho_e NaN or infinite           -> kNotFinite
//   s outside [0, s1], |kappa| > kMaxAbsKappa,
//   rho_e outside [0, kMaxRho]                  -> kOutOfRange
//   spread(s) < min_spread (family.hpp)         -> kSlipTooSmall
//   kappa' < f(1, s) / kappa' > f(n, s)         -> kBelowFamily / kAboveFamily
// and only kOk (UPD_CON = 1) comes with an index and parameters; otherwise they are 0.
//
// Example:
//   const auto family = traction::runtime::Family<double>::make(
//       traction::runtime::generated_calibration<double>());
//   traction::runtime::LookupResult<double> r =
//       traction::runtime::lookup_curve(family, {/*slip*/ 0.12, /*kappa*/ 0.30, /*rho_e*/ 0.05});
//   if (r.upd_con()) use(r.index, r.params);   // else: keep the set-point, see r.status

#include <cstdint>
#include <limits>

#include "traction/runtime/attributes.hpp"
#include "traction/runtime/bracketed_newton.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/constants.hpp"
#include "traction/runtime/model.hpp"
#include "traction/runtime/status.hpp"

namespace traction::runtime {

enum class LookupMethod : std::uint8_t { kHalley, kScan };

// kMaxAbsKappa and kMaxRho, the limits of plausible estimates, are in constants.hpp.
inline constexpr int kMaxLookupIterations = 64;

// One estimated operating point, as the estimator produces it.
template <typename T>
struct OperatingPoint {
  T slip;   // s, fraction (0.12 = 12 %)
  T kappa;  // estimated net traction ratio, with its bias: kappa(0) = -rho_e
  T rho_e;  // estimated external rolling resistance coefficient
};

template <typename T>
struct LookupResult {
  Status status = Status::kInvalidFamily;
  T index = T(0);            // k in [1, n]; 0 unless status == kOk
  CurveParams<T> params{};   // q(k); all 0 unless status == kOk
  T kappa_prime = T(0);      // the shifted point kappa + rho_e the curve was fitted to
  int evaluations = 0;       // curve evaluations spent (for benchmarks and tests)

  bool upd_con() const noexcept { return status == Status::kOk; }
};

namespace detail {

// The index k in [j, j+1] between the first pair of neighbouring integer curves that
// brackets y (paper Fig. 7). Precondition: f(1, s) = f_first <= y <= f(n, s) = f_last;
// the ends are already evaluated, so the scan costs n - 2 more evaluations at most.
template <typename T, unsigned Terms>
T scan_index(const Family<T, Terms>& family, T s, T y, T f_first, T f_last, int& evaluations) noexcept {
  const int n = family.size();
  T f_prev = f_first;
  for (int j = 1; j < n; ++j) {
    const T f_next = j + 1 == n ? f_last : family.kappa_prime(T(j + 1), s);
    if (j + 1 < n) ++evaluations;
    if (y <= f_next) {
      const T width = f_next - f_prev;  // > 0 on a checked family
      return T(j) + (width > T(0) ? (y - f_prev) / width : T(0));
    }
    f_prev = f_next;
  }
  return T(n);
}

// Tolerance on the index: |k - k*| <= n max(4 eps, 1e-10), i.e. 2.5e-9 for 25 curves in
// double and 1.2e-5 (a few ulps of 25) in float.
template <typename T>
constexpr T index_tolerance(int n) noexcept {
  const T four_eps = T(4) * std::numeric_limits<T>::epsilon();
  return T(n) * (four_eps > T(1e-10) ? four_eps : T(1e-10));
}

// Newton steps on the look-up's cubic model below, from the secant root: the model is a
// polynomial, so a step costs a few multiplications, not a curve evaluation (for the
// shipped family three are as good as ten, two cost 0.1 evaluations more on average).
inline constexpr int kModelSteps = 3;

// Where to start Newton's method on g(k) = f(k, s) - y: the root of the cubic Hermite
// interpolant of g through its values and slopes at the bracket's ends,
//   P(t) = g_lo + m_lo t + (3 (g_hi - g_lo) - 2 m_lo - m_hi) t^2 + (2 (g_lo - g_hi) + m_lo + m_hi) t^3,
// k = lo + t (hi - lo), m = (hi - lo) g'. The two end evaluations are made anyway (the
// bracket and the statuses need them), and f's dependence on k is smooth (q(k) is
// quadratic), so this root is close: within 0.044 of the index for the shipped family
// (100 000 random points) where the secant/tangent start is up to 2.8 away. Its
// Newton steps start from the secant root. The result is only a start: if it is NaN
// or outside (lo, hi), bracketed_newton starts in the middle.
template <typename T>
T hermite_start(T lo, T hi, RootValue<T> a, RootValue<T> b) noexcept {
  const T h = hi - lo;
  const T m0 = h * a.slope;
  const T m1 = h * b.slope;
  const T c2 = T(3) * (b.g - a.g) - T(2) * m0 - m1;
  const T c3 = T(2) * (a.g - b.g) + m0 + m1;
  T t = a.g / (a.g - b.g);  // the secant root
  for (int i = 0; i < kModelSteps; ++i)
    t -= (a.g + t * (m0 + t * (c2 + t * c3))) / (m0 + t * (T(2) * c2 + T(3) * c3 * t));
  return lo + h * t;
}

// The exact index by bracketed Newton on g(k) = f(k, s) - y, g(1) < 0 < g(n), on the
// family's slice at s (Family::slice: the linear term folded once for every evaluation).
template <typename T, unsigned Terms>
TRACTION_ALWAYS_INLINE inline Status newton_index(const Family<T, Terms>& family, const typename Family<T, Terms>::Slice& at,
                                                  T y, const FamilyValue<T>& first, const FamilyValue<T>& last, T& k,
                                                  int& evaluations) noexcept {
  using std::fabs;
  const auto g = [&](T x) noexcept {
    const FamilyValue<T> v = family.value(at, x);
    return RootValue<T>{v.kappa_prime - y, v.d_dk, v.d2_dk2};
  };
  T lo = T(1);
  T hi = T(family.size());
  // f is a sum of terms of order 1: |g| within a couple of ulps of 1 + |y| is rounding,
  // its sign meaningless, and the bracket could not shrink further anyway.
  const T noise = T(2) * std::numeric_limits<T>::epsilon() * (T(1) + fabs(y));
  const RootValue<T> at_lo{first.kappa_prime - y, first.d_dk};
  const RootValue<T> at_hi{last.kappa_prime - y, last.d_dk};
  const Status st = bracketed_newton<true>(g, lo, hi, hermite_start(lo, hi, at_lo, at_hi),
                                     index_tolerance<T>(family.size()), noise, kMaxLookupIterations, evaluations);
  k = lo + (hi - lo) / T(2);
  return st;
}

}  // namespace detail

template <typename T, unsigned Terms>
LookupResult<T> lookup_curve(const Family<T, Terms>& family, const OperatingPoint<T>& point,
                             LookupMethod method = LookupMethod::kHalley) noexcept {
  // A refusal is a zeroed result with its status (and the evaluations spent); the
  // accepted one is built once at the end (a zeroed result first costs a memset call).
  const auto refused = [](Status st, int evaluations) noexcept {
    LookupResult<T> r{};
    r.status = st;
    r.evaluations = evaluations;
    return r;
  };
  if (family.status() != Status::kOk) return refused(Status::kInvalidFamily, 0);
  const T s = point.slip;
  if (!detail::all_finite(s, point.kappa, point.rho_e)) return refused(Status::kNotFinite, 0);
  if (!detail::in_range(s, T(0), family.slip_max()) ||
      !detail::in_range(point.kappa, T(-kMaxAbsKappa), T(kMaxAbsKappa)) ||
      !detail::in_range(point.rho_e, T(0), T(kMaxRho)))
    return refused(Status::kOutOfRange, 0);
  const T y = point.kappa + point.rho_e;
  // The ends with their slopes in k: the bracket, and the Newton method's start.
  const auto at = family.slice(s);
  const FamilyValue<T> first = family.value(at, T(1));
  const FamilyValue<T> last = family.value(at, T(family.size()));
  int evaluations = 2;
  if (last.kappa_prime - first.kappa_prime < family.min_spread()) return refused(Status::kSlipTooSmall, evaluations);
  if (y < first.kappa_prime) return refused(Status::kBelowFamily, evaluations);
  if (y > last.kappa_prime) return refused(Status::kAboveFamily, evaluations);

  T k = T(0);
  if (method == LookupMethod::kScan) {
    k = detail::scan_index(family, s, y, first.kappa_prime, last.kappa_prime, evaluations);
  } else if (y == first.kappa_prime || y == last.kappa_prime) {
    k = y == first.kappa_prime ? T(1) : T(family.size());
  } else {
    const Status st = detail::newton_index(family, at, y, first, last, k, evaluations);
    if (st != Status::kOk) return refused(st, evaluations);
  }
  return LookupResult<T>{Status::kOk, k, family.params_at(k), y, evaluations};
}

}  // namespace traction::runtime
