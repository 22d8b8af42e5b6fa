#pragma once
// The optimal slip set-point for one curve (docs/method.md section 5, eq. 28):
//
//   maximise over s in [s0, s1]:  J(s) = sigma kappa(s) + (1 - sigma) eta_t(s),
//   kappa(s)  = kappa'(s; q) - rho_e                            (26)
//   eta_t(s)  = kappa(s) / (kappa(s) + rho_e + rho_i) (1 - s)   (27)
//
// sigma = 0 asks for the most efficient slip, sigma = 1 for the most pull (which is
// s1 when kappa increases, i.e. for the paper's model, and the peak of kappa for a curve
// with the falling linear term d s).
//
// Why it is well posed (Theorem 1). If (1) q >= 0, (2) the exponential terms do not
// both vanish (c0 b0 > 0 or c1 b1 > 0) and (3) kappa(s1) + rho_e + rho_i > 0, then
// kappa is strictly increasing and strictly concave in s. Right of s~, the zero of
// D(s) = kappa(s) + rho_e + rho_i = kappa'(s) + rho_i, with rho = rho_e + rho_i >= 0 and
// derivatives in s written _s, h = kappa / D = 1 - rho / D is increasing and concave:
// h_ss = rho (D_ss D - 2 D_s^2) / D^3 <= 0, as D_s = kappa_s > 0 and D_ss = kappa_ss < 0.
// So eta_t = h (1 - s) has eta_t_ss = h_ss (1 - s) - 2 h_s <= 0 for s < 1, and J, a
// convex combination of concave functions, is concave with a unique maximiser on
// (s~, s1]. The three conditions are checked and reported (kNegativeParameter,
// kFlatCurve, kNoTraction) instead of returning a number.
//
// With the linear term (d > 0, runtime/model.hpp) kappa may peak inside [0, s1] and the
// argument above holds only up to the peak s_p. Past it kappa_s < 0, so h_s < 0, and
// wherever kappa >= 0 also h >= 0, hence J_s = sigma kappa_s + (1 - sigma)(h_s (1 - s) - h)
// < 0: J falls from the peak on. Where kappa drops below 0, at s_e, J(s_e) = 0 and J < 0
// beyond. So with pull (kappa > 0 somewhere) the maximiser s* is unique and lies in
// [s0, min(s1, s_p)], where kappa rises and is concave, so J is concave, and F below has
// one sign change on [s0, s_e], at s*. The search runs on [s0, s1] as for d = 0, and its
// answer x is certified by kappa(x) > 0 (one compare, no peak and no log): x lies in
// (s_b, s_e), s_b kappa's zero left of the peak, where F > 0 left of s* and F < 0
// right of it, so the sign change of F that the search's last bracket shows (points
// within tolerance of x) is s*'s; and pull at x shows that J's maximum is J(s*) > 0,
// above J <= 0 past s_e. Golden section's answer is certified the same way: J rises
// strictly up to s*, so a step can drop s* from its bracket only when both its points lie
// past s_e, and then its answer has kappa < 0. Without the certificate (kappa(x) <= 0: a
// root of F past s_e, or a soil with no pull at any slip, where h < 0 and J can rise,
// fall and rise again towards s1, measured on random curves of that kind) the maximiser
// is found on a grid over [s0, s1] and refined (grid_bracket).
//
// Every figure of a kOk result is finite: a positive but tiny D (a denormal a0 or
// rho_i) that would overflow eta_t gives kNotFinite.
//
// Lower bound s0 (Remark 2). A fitted curve need not pass exactly through
// kappa'(0) = 0, so D(0) can be <= 0 and J undefined at small slip. s0 is the first
// point of the grid 0, ds, 2 ds, ... (ds = slip_step, default 0.5 %) with D(s0) > 0,
// as in the paper; the grid has at most s1 / ds <= kMaxSlipSteps points.
//
// Search. J is concave on [s0, s1], so J' = J_s is non-increasing and the maximiser s*
// is  s0 if J'(s0) <= 0,   s1 if J'(s1) >= 0,   else the root of J' in (s0, s1).
// Both methods start from the test at s1 (so sigma = 1, where J' = kappa_s > 0, gives
// exactly s1), test s0 where they need to (s0 exactly when J'(s0) <= 0), and return a
// point that a sign change of J' shows to be within tolerance of s*:
//
//   |setpoint - s*| <= tolerance       (default 1e-6 in double, 1e-3 in float)
//
// and the set-point can never leave [s0, s1].
//   SearchMethod::kHalley         default. For a curve with either held term present
//                                 (the generic path): Halley's method (Newton's with
//                                 the second derivative)
//                                 for the root of F = J' D^2, which has the sign and
//                                 root of J' but not its 1/D^2 pole just left of s0,
//                                 with analytic derivatives (the same exp calls as J),
//                                 from one Newton step of ln F's form at s1
//                                 (log_newton_start), inside the bracket
//                                 (bracketed_newton.hpp: bisection when a step leaves it
//                                 or stalls; the last point placed a quarter tolerance
//                                 beyond the target so that the bracket closes from both
//                                 sides). It stops when the bracket is at most one
//                                 tolerance wide and returns the point it evaluated
//                                 last, whose kappa' it has. Typically 3 evaluations in
//                                 the search, plus s1's and s0's.
//                                 For the one-exponential curve (Terms without the
//                                 second exponential, with or without the linear
//                                 term, as the compiled-in family): the root of F from
//                                 a cubic in u = c0 exp(-b0 s) (one_exponential_root:
//                                 no exp, two logs in float), accepted when F changes
//                                 sign within
//                                 tol / 8 of it (two evaluations of F alone); golden
//                                 section if it does not (never, on the corpus).
//   SearchMethod::kGoldenSection  the paper's suggestion (Kiefer 1953), for reference:
//                                 one evaluation of J per step, bracket shrinking by
//                                 0.618 per step, about 28 steps for 1e-6 on [0, 0.5];
//                                 it stops at a bracket of two tolerances and returns
//                                 its middle. It compares J values, which agree to
//                                 rounding within about sqrt(eps) of s*, so it cannot
//                                 resolve finer than ~1e-8 (double) or ~3e-4 (float);
//                                 the other methods work on the sign of J' and have no
//                                 such floor.
//
// Terms (model.hpp CurveTerm, all by default): optimal_setpoint<T, Terms> evaluates the
// curve without the terms Terms holds (compile-time; the supervisor passes its Family's),
// and answers kOutOfRange for a q that has them (c1 or b1 != 0 without the second
// exponential, d != 0 without the linear term), checked with the other ranges.
//
// Example:
//   traction::runtime::SetpointInput<double> in{r.params, /*rho_e*/ 0.05, /*rho_i*/ 0.04,
//                                                /*sigma*/ 0.25, family.slip_max()};
//   traction::runtime::SetpointResult<double> sp = traction::runtime::optimal_setpoint(in);
//   if (sp.status == traction::runtime::Status::kOk) slip_controller.set(sp.setpoint);

#include <cstdint>
#include <limits>
#include <type_traits>

#include "traction/runtime/attributes.hpp"
#include "traction/runtime/bracketed_newton.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/model.hpp"
#include "traction/runtime/status.hpp"

namespace traction::runtime {

enum class SearchMethod : std::uint8_t { kHalley, kGoldenSection };

inline constexpr int kMaxSlipSteps = 1024;
inline constexpr int kMaxSetpointIterations = 64;

// Magnitudes of q far beyond any traction curve, refused (kOutOfRange): a0, c0, c1 and d
// above kMaxCurveLevel (kappa' is a ratio below 1.5), b0 and b1 above kMaxCurveRate per
// unit slip (the fit's default bound is 200). The search is shown to converge up to them
// (RuntimeSetpoint.SteepAndOutsizedCurvesConvergeInBothSearches); beyond, D^2 in
// F = J' D^2 overflows (a0 = 1e155 in double) and the search would read the sign of inf - inf.
inline constexpr double kMaxCurveLevel = 1e6;
inline constexpr double kMaxCurveRate = 1e8;
// Theorem 1's condition 2 with a margin (kFlatCurve below it): the curve's slope at zero
// slip, c0 b0 + c1 b1, at least this (real soils: 3 to 40). A curve of 1e-231 passes
// "> 0" but squares to 0 in F, whose sign the search reads.
inline constexpr double kMinCurveSlope = 1e-3;
// Theorem 1's condition 3 with the same kind of margin (kNoTraction below it): D(s1) =
// kappa'(s1) + rho_i at least this (real soils: 0.3 to 1). A curve near 1e-303 with rho_i
// as small passes "> 0", but its rise from s0 lies where exp underflows and the search
// reads steps of 0.
inline constexpr double kMinTraction = 1e-3;

// Tolerances on the set-point in slip (fraction). The float default is ten times finer
// than any slip controller holds a set-point, and coarser than what golden-section can
// resolve in float; the smallest accepted tolerance keeps the bounded iteration count
// sufficient: 0.618^64 * 0.5 < 2e-14.
template <typename T>
constexpr T default_setpoint_tolerance() noexcept {
  return sizeof(T) >= sizeof(double) ? T(1e-6) : T(1e-3);
}
template <typename T>
constexpr T min_setpoint_tolerance() noexcept {
  return sizeof(T) >= sizeof(double) ? T(1e-9) : T(1e-4);
}

template <typename T>
struct SetpointOptions {
  T slip_step = T(0.005);  // Remark 2's ds; at least s1 / kMaxSlipSteps
  T tolerance = default_setpoint_tolerance<T>();
  SearchMethod method = SearchMethod::kHalley;
};

// One problem (28): a curve, the rolling resistances, the strategy and the slip range.
template <typename T>
struct SetpointInput {
  CurveParams<T> params;  // q, e.g. LookupResult::params
  T rho_e;                // external rolling resistance, in [0, kMaxRho]
  T rho_i;                // internal (tyre) rolling resistance, in [0, kMaxRho]
  T sigma;                // strategy in [0, 1]: 0 efficiency ... 1 pull
  T s1;                   // upper slip bound, in (0, 1); Family::slip_max()
};

template <typename T>
struct SetpointResult {
  Status status = Status::kOutOfRange;
  T setpoint = T(0);    // optimal slip s*, within tolerance; 0 unless status == kOk
  T s0 = T(0);          // lower bound of the search (Remark 2)
  T kappa = T(0);       // kappa(setpoint)
  T efficiency = T(0);  // eta_t(setpoint)
  T objective = T(0);   // J(setpoint)
  int evaluations = 0;  // curve evaluations (two exp calls each)
};

namespace detail {

// Theorem 1's condition 3 with its margin, on D(s1) = kappa'(s1) + rho_i.
template <typename T>
constexpr bool has_traction(T kappa_prime_at_s1, T rho_i) noexcept {
  return kappa_prime_at_s1 + rho_i >= T(kMinTraction);
}

// J(s) and what it is made of; requires D = kappa' + rho_i > 0, true on [s0, s1].
template <typename T>
struct Objective {
  T value;  // J
  T kappa;
  T efficiency;
};
// From kappa'(s) when it is known already (kp), else from an evaluation of the curve.
template <typename T>
Objective<T> objective_at(const SetpointInput<T>& in, T s, T kp) noexcept {
  Objective<T> o{};
  o.kappa = kp - in.rho_e;
  o.efficiency = o.kappa / (kp + in.rho_i) * (T(1) - s);
  o.value = in.sigma * o.kappa + (T(1) - in.sigma) * o.efficiency;
  return o;
}
template <unsigned Terms = kAllTerms, typename T>
Objective<T> objective(const SetpointInput<T>& in, T s) noexcept {
  return objective_at(in, s, kappa_prime<Terms>(in.params, s));
}

// What Halley's method works on. J' = sigma k1 + (1 - sigma) (h' (1 - s) - h) with
// h = kappa / D, h' = rho k1 / D^2, rho = rho_e + rho_i, has a pole of order 2 where D
// reaches 0 just left of s0, which ruins the steps and the first secant near s0.
// F = J' D^2 has the sign and the root of J' on [s0, s1] (D > 0 there), no pole, and no
// division, which also keeps the dependency chain of an iteration short. With the
// curve's slip derivatives k1, k2, k3 (D' = kappa' = k1):
//   F   = sigma k1 D^2 + w (rho k1 (1 - s) - kappa D),                    w = 1 - sigma
//   F'  = sigma D (k2 D + 2 k1^2) + w (rho (k2 (1 - s) - k1) - k1 (D + kappa))
//   F'' = sigma (k3 D^2 + 6 k1 k2 D + 2 k1^3) + w (rho (k3 (1 - s) - 2 k2) - k2 (D + kappa) - 2 k1^2).
// kappa' and its slope come along, for the objective at the end and the search's
// upper bound. Derivatives = false: F alone (F' = F'' = 0), where only its sign is asked.
template <typename T>
struct SlopeValue {
  RootValue<T> f;  // F, F', F''
  T kappa_prime;   // kappa'(s)
  T k1;            // kappa'_s(s)
  T k2;            // kappa'_ss(s)
};
template <unsigned Terms = kAllTerms, bool Derivatives = true, typename T>
SlopeValue<T> slope(const SetpointInput<T>& in, T s) noexcept {
  // The curve and its first three slip derivatives at s: two exp calls (one when the
  // second exponential is held).
  const CurveJet<T> c = curve_jet<kJetSlip, Terms>(in.params, s);
  const T rho = in.rho_e + in.rho_i;
  const T d = c.value + in.rho_i;
  const T kappa = c.value - in.rho_e;
  const T w = T(1) - in.sigma;
  const T k1 = c.ds, k2 = c.dss, k3 = c.dsss;
  const T f = in.sigma * k1 * d * d + w * (rho * k1 * (T(1) - s) - kappa * d);
  if constexpr (!Derivatives) return SlopeValue<T>{RootValue<T>{f, T(0), T(0)}, c.value, k1, T(0)};
  const T df = in.sigma * d * (k2 * d + T(2) * k1 * k1) + w * (rho * (k2 * (T(1) - s) - k1) - k1 * (d + kappa));
  const T ddf = in.sigma * (k3 * d * d + T(6) * k1 * k2 * d + T(2) * k1 * k1 * k1) +
                w * (rho * (k3 * (T(1) - s) - T(2) * k2) - k2 * (d + kappa) - T(2) * k1 * k1);
  return SlopeValue<T>{RootValue<T>{f, df, ddf}, c.value, k1, k2};
}

template <typename T>
Status check_setpoint_options(const SetpointOptions<T>& opt, T s1) noexcept {
  if (!finite(opt.slip_step) || !finite(opt.tolerance) || !finite(s1)) return Status::kNotFinite;
  if (!(s1 > T(0) && s1 < T(1)) || !in_range(opt.slip_step, s1 / T(kMaxSlipSteps), s1) ||
      !in_range(opt.tolerance, min_setpoint_tolerance<T>(), s1) ||
      !(opt.method == SearchMethod::kHalley || opt.method == SearchMethod::kGoldenSection))
    return Status::kOutOfRange;
  return Status::kOk;
}

template <unsigned Terms = kAllTerms, typename T>
Status check_setpoint_input(const SetpointInput<T>& in, const SetpointOptions<T>& opt) noexcept {
  const CurveParams<T>& q = in.params;
  // One expression, not a loop over a copy of them: at -Os on the M4F gcc copied the
  // nine values to the stack and branched back per value, 3 times the compares' cycles.
  if (!all_finite(q.a0, q.c0, q.b0, q.c1, q.b1, q.d, in.rho_e, in.rho_i, in.sigma)) return Status::kNotFinite;
  const Status st = check_setpoint_options(opt, in.s1);
  if (st != Status::kOk) return st;
  // The held terms' parameters are 0 (fits_terms): their limits cost the firmware nothing.
  bool outsized = q.a0 > T(kMaxCurveLevel) || q.c0 > T(kMaxCurveLevel) || q.b0 > T(kMaxCurveRate);
  if constexpr ((Terms & kTermSecondExp) != 0u) outsized = outsized || q.c1 > T(kMaxCurveLevel) || q.b1 > T(kMaxCurveRate);
  if constexpr ((Terms & kTermLinear) != 0u) outsized = outsized || q.d > T(kMaxCurveLevel);
  if (!in_range(in.sigma, T(0), T(1)) || !in_range(in.rho_e, T(0), T(kMaxRho)) ||
      !in_range(in.rho_i, T(0), T(kMaxRho)) || !fits_terms<Terms>(q) || outsized)
    return Status::kOutOfRange;
  bool negative = q.a0 < T(0) || q.c0 < T(0) || q.b0 < T(0);
  if constexpr ((Terms & kTermSecondExp) != 0u) negative = negative || q.c1 < T(0) || q.b1 < T(0);
  if constexpr ((Terms & kTermLinear) != 0u) negative = negative || q.d < T(0);
  if (negative) return Status::kNegativeParameter;
  if (!(slope_term(q) >= T(kMinCurveSlope))) return Status::kFlatCurve;
  // Condition 3, kappa'(s1) + rho_i >= kMinTraction (kNoTraction), is tested by optimal_setpoint on
  // the evaluation at s1 that the search needs anyway.
  return Status::kOk;
}

// Remark 2: first grid slip i * ds with kappa'(s) + rho_i > 0 (s1 if the grid jumps
// past it; condition 3 guarantees D(s1) > 0).
template <unsigned Terms = kAllTerms, typename T>
T lower_bound_s0(const SetpointInput<T>& in, T ds, int& evaluations) noexcept {
  const CurveParams<T>& q = in.params;
  T s = T(0);
  T kp = q.a0 - q.c0 - q.c1;  // kappa'(0), exactly, without the exp calls
  for (int i = 1; i <= kMaxSlipSteps + 1; ++i) {
    ++evaluations;
    if (kp + in.rho_i > T(0)) return s;
    s = T(i) * ds;
    if (s >= in.s1) break;
    kp = kappa_prime<Terms>(q, s);
  }
  return in.s1;
}

// Where Halley's search starts: one Newton step from the upper end hi (evaluated anyway)
// on H = ln(k1 A / (w kappa D)), A = sigma D^2 + w rho (1 - s). Where kappa > 0, H has
// the sign of F = k1 A - w kappa D, and the root lies there (where kappa <= 0, J' > 0).
// Unlike F, which is small near s0 (D^2 is) and rises before it falls, H is close to
// linear in s: ln k1 is linear for one exponential, and the rest tends to the constant
// ln(sigma / w) as D grows. Its slope, over the common denominator k1 kappa D A:
//   H' = k2 / k1 + A' / A - k1 / kappa - k1 / D,   A' = 2 sigma D k1 - w rho.
// NaN (kappa = 0 at a falling curve's end) makes the caller start from s0's side.
template <typename T>
T log_newton_start(const SetpointInput<T>& in, T s, const SlopeValue<T>& v) noexcept {
  const T w = T(1) - in.sigma;
  const T rho = in.rho_e + in.rho_i;
  const T d = v.kappa_prime + in.rho_i;
  const T kappa = v.kappa_prime - in.rho_e;
  const T a = in.sigma * d * d + w * rho * (T(1) - s);
  const T da = T(2) * in.sigma * d * v.k1 - w * rho;
  const T kd = kappa * d;
  const T den = v.k1 * kd * a;
  const T num = (v.k2 * a + da * v.k1) * kd - v.k1 * v.k1 * (d + kappa) * a;
  return s - logarithm(v.k1 * a / (w * kd)) * den / num;
}

template <typename T>
TRACTION_ALWAYS_INLINE inline RootValue<T> negated(const RootValue<T>& v) noexcept {
  return RootValue<T>{-v.g, -v.slope, -v.curvature};
}

// Halley's method on -F (increasing through the root) over [lo, hi], F(lo) > 0 > F(hi),
// from `start`. F(lo) need not have been evaluated: J' is non-increasing, so any point
// with F > 0 shows F(s0) > 0. The point it evaluated last is an end of the final
// bracket; it is returned in `at` with kappa' there, so that the objective needs no
// further evaluation: bracketed_newton closes the bracket to 2 (tol / 2) = tol, so that
// point is within tol of s*.
template <unsigned Terms = kAllTerms, typename T>
TRACTION_ALWAYS_INLINE inline Status halley_search(const SetpointInput<T>& in, T tol, T& lo, T& hi, T start, T& at, T& kappa_prime_at,
                     int& evaluations) noexcept {
  const auto g = [&](T s) noexcept {
    const SlopeValue<T> v = slope<Terms>(in, s);
    at = s;
    kappa_prime_at = v.kappa_prime;
    return negated(v.f);
  };
  return bracketed_newton(g, lo, hi, start, tol / T(2), T(0), kMaxSetpointIterations, evaluations);
}

template <unsigned Terms = kAllTerms, typename T>
Status golden_search(const SetpointInput<T>& in, T tol, T& lo, T& hi, int& evaluations) noexcept {
  const T ratio = T(0.6180339887498948482);  // 1 / golden ratio
  T x1 = hi - ratio * (hi - lo);
  T x2 = lo + ratio * (hi - lo);
  T j1 = objective<Terms>(in, x1).value;
  T j2 = objective<Terms>(in, x2).value;
  evaluations += 2;
  for (int it = 0; it < kMaxSetpointIterations; ++it) {
    if (hi - lo <= T(2) * tol) return Status::kOk;
    if (j1 < j2) {  // s* is right of x1
      lo = x1;
      x1 = x2;
      j1 = j2;
      x2 = lo + ratio * (hi - lo);
      j2 = objective<Terms>(in, x2).value;
    } else {
      hi = x2;
      x2 = x1;
      j2 = j1;
      x1 = hi - ratio * (hi - lo);
      j1 = objective<Terms>(in, x1).value;
    }
    ++evaluations;
  }
  return hi - lo <= T(2) * tol ? Status::kOk : Status::kNotConverged;
}

// A curve that falls again (d > 0) without a certified answer (see optimal_setpoint): the
// maximiser of J over [lo, hi] = [s0, s1], where J need not be unimodal. The best of the
// grid lo + i ds (ds = slip_step) and hi; the grid cells either side of it, returned in
// [lo, hi], are where optimal_setpoint's golden section refines it: within tolerance of
// the maximiser when J's extrema are more than one ds apart (the grid cannot tell closer
// ones apart). D > 0 on [s0, s1]: D is concave and positive at both ends.
template <unsigned Terms, typename T>
void grid_bracket(const SetpointInput<T>& in, const SetpointOptions<T>& opt, T& lo, T& hi, int& evaluations) noexcept {
  const T ds = opt.slip_step;
  const T from = lo, to = hi;
  T best = from;
  T best_j = -std::numeric_limits<T>::infinity();
  // The grid's points, then s1 (one evaluation site: gcc inlines the objective once).
  for (int i = 0; i <= kMaxSlipSteps; ++i) {
    T x = from + T(i) * ds;
    const bool last = !(x < to);
    if (last) x = to;
    const T j = objective<Terms>(in, x).value;
    ++evaluations;
    if (j > best_j) {
      best_j = j;
      best = x;
    }
    if (last) break;
  }
  lo = best - ds > from ? best - ds : from;
  hi = best + ds < to ? best + ds : to;
}

// Whether Terms leaves the one-exponential curve kappa' = a0 - c0 exp(-b0 s) - d s (no
// second exponential; the linear term held or not), the compiled-in family's, for which
// the search below needs no curve evaluation to find the root.
template <unsigned Terms>
constexpr bool one_exponential() noexcept {
  return (Terms & kTermSecondExp) == 0u;
}

// The root of F on [s0, hi] for the one-exponential curve, without exp. In
// u = c0 exp(-b0 s), which falls from u(s0) to u(hi), k1 = b0 u - d, D = A - u and
// kappa = K - u (A = a0 - d s + rho_i, K = a0 - d s - rho_e), so F is a cubic in u but for
// the slip s = ln(c0 / u) / b0 in (1 - s), A and K. With s held at a guess t there, F is
//   P(u; t) = sigma (b0 u - d)(A - u)^2 + w rho (1 - t)(b0 u - d) - w (K - u)(A - u)
//           = p3 u^3 + p2 u^2 + p1 u + p0,   p3 = sigma b0,  p2 = -(2 p3 A + w + sigma d),
//     p1 = p3 A^2 + w (K + A) + 2 sigma d A + w rho b0 (1 - t),
//     p0 = -w K A - sigma d A^2 - w rho d (1 - t),
// whose root u(t) near the last one (Halley's method, from u(hi): a few multiplications)
// gives phi(t) = ln(c0 / u(t)) / b0, one log. s* is the fixed point of phi, and
// phi'(t) = P_t / (b0 u P_u) (implicit differentiation; P_t = -w rho b0 u for d = 0, else
//   P_t = -(b0 u - d)(2 sigma d (A - u) + w rho) + w d (A + K - 2 u))
// is at hand, so each step is Newton's on phi(t) - t:
//   t <- t + (phi(t) - t) b0 u P_u / (b0 u P_u - P_t).
// Measured (host, about 100 000 interior optima of the sweep's kinds, against golden
// section at 1e-9): within 1.3e-6 in float after two steps from t = s1 (0.006 after one),
// far inside the check of one_exponential_search
// (RuntimeSetpoint.OneExponentialSearchMatchesADenseGridAndItsCheckHolds asserts the check
// never fails there, with and without d). A failed step gives NaN or a poor value, which
// the caller's check refuses. u_hi = c0 exp(-b0 hi) = a0 - d hi - kappa'(hi).
template <unsigned Terms, typename T>
T one_exponential_root(const SetpointInput<T>& in, T hi, T u_hi) noexcept {
  constexpr bool linear = (Terms & kTermLinear) != 0u;
  const CurveParams<T>& q = in.params;
  const T w = T(1) - in.sigma;
  const T p3 = in.sigma * q.b0;
  const T w_rho = w * (in.rho_e + in.rho_i);
  const T inv_b = T(1) / q.b0;
  const T inv_c = T(1) / q.c0;
  constexpr bool wide = sizeof(T) >= sizeof(double);
  constexpr int kSteps = wide ? 3 : 2;  // double: to its 1e-6 tolerance
  // Halley steps on the cubic: 3 from u(hi), then per fixed-point step 2 in float, 1 in
  // double, whose third fixed-point step starts within about 1e-5 of the root (float's
  // second from 6e-3: with 1 the root moves by up to 4e-3 on the linear table).
  constexpr int kRefine = wide ? 1 : 2;
  T u = u_hi;
  T t = hi;
  for (int j = 0; j < kSteps; ++j) {
    T a = q.a0 + in.rho_i;
    T k = q.a0 - in.rho_e;
    if constexpr (linear) a -= q.d * t, k -= q.d * t;
    T p2 = -(T(2) * p3 * a + w);
    T p1 = p3 * a * a + w * (k + a) + w_rho * q.b0 * (T(1) - t);
    T p0 = -w * k * a;
    if constexpr (linear) {
      const T sd = in.sigma * q.d;
      p2 -= sd;
      p1 += T(2) * sd * a;
      p0 -= sd * a * a + w_rho * q.d * (T(1) - t);
    }
    // P'(u) written out twice: as a lambda gcc at -Os called it, 200 cycles more.
    T dp = T(0);
    for (int i = 0; i < (j == 0 ? 3 : kRefine); ++i) {
      const T p = ((p3 * u + p2) * u + p1) * u + p0;
      dp = (T(3) * p3 * u + T(2) * p2) * u + p1;
      u -= T(2) * p * dp / (T(2) * dp * dp - p * (T(6) * p3 * u + T(2) * p2));
    }
    dp = (T(3) * p3 * u + T(2) * p2) * u + p1;
    const T phi = -logarithm(u * inv_c) * inv_b;
    // b0 u P_u / (b0 u P_u - P_t); for d = 0 it is P_u / (P_u + w rho).
    T gain = dp / (dp + w_rho);
    if constexpr (linear) {
      const T bu = q.b0 * u;
      const T dt = w * q.d * (a + k - T(2) * u) - (bu - q.d) * (T(2) * in.sigma * q.d * (a - u) + w_rho);
      gain = bu * dp / (bu * dp - dt);
    }
    t += (phi - t) * gain;
  }
  return t;
}

// The search for the one-exponential curve on [s0, hi], F(hi) < 0 known, u_hi as for
// one_exponential_root. kHalley: x, the root above, is checked: F(x - delta) > 0 >
// F(x + delta), delta = tol / 8 (two evaluations of F's sign; F(hi) < 0 stands in past
// hi), puts s* in (x - delta, x + delta) (for d > 0 with optimal_setpoint's certificate,
// pull at x - delta), so x - delta, whose kappa' the check has, is
// within 2 delta = tol / 4 of it. At x - delta <= s0 the check is at s0, and F(s0) <= 0
// makes s0 the optimum, as in Halley's search. True when that settles the set-point `s`
// and kappa' there (`kp`); false when the check fails (on none of the corpus' points:
// the root is within 1.3e-6, delta 1.25e-4 in float), and for kGoldenSection past s0:
// then optimal_setpoint runs golden section on [s0, hi].
template <unsigned Terms, typename T>
bool one_exponential_search(const SetpointInput<T>& in, const SetpointOptions<T>& opt, T s0, T hi, T u_hi, T& s,
                            T& kp, int& evaluations) noexcept {
  const bool newton = opt.method == SearchMethod::kHalley;
  const T delta = opt.tolerance / T(8);
  T x = s0;
  if (newton) {
    x = one_exponential_root<Terms>(in, hi, u_hi);
    if (!(x > s0)) x = s0;  // NaN too
    if (!(x < hi)) x = hi;
  }
  s = x - delta > s0 ? x - delta : s0;
  const SlopeValue<T> at_left = slope<Terms, false>(in, s);
  ++evaluations;
  kp = at_left.kappa_prime;
  if (s == s0 && !(at_left.f.g > T(0))) return true;
  if (newton && at_left.f.g > T(0)) {
    if (!(x + delta < hi)) return true;
    ++evaluations;
    if (slope<Terms, false>(in, x + delta).f.g < T(0)) return true;
  }
  return false;
}

}  // namespace detail

template <typename T, unsigned Terms = kAllTerms>
SetpointResult<T> optimal_setpoint(const SetpointInput<T>& in,
                                   const SetpointOptions<T>& options = SetpointOptions<T>{}) noexcept {
  static_assert(std::is_floating_point_v<T>, "optimal_setpoint works in float or double");
  SetpointResult<T> r{};
  r.status = detail::check_setpoint_input<Terms>(in, options);
  if (r.status != Status::kOk) return r;

  // The slope at s1 also answers condition 3 (kNoTraction): one evaluation for both.
  // The one-exponential search asks only F's sign there.
  constexpr bool one_exp = detail::one_exponential<Terms>();
  const detail::SlopeValue<T> at_s1 = detail::slope<Terms, !one_exp>(in, in.s1);
  ++r.evaluations;
  if (!detail::has_traction(at_s1.kappa_prime, in.rho_i)) {
    r.status = Status::kNoTraction;
    return r;
  }
  T lo = detail::lower_bound_s0<Terms>(in, options.slip_step, r.evaluations);
  T hi = in.s1;
  r.s0 = lo;
  // The set-point and kappa' there: s1's when s0 = s1; every search below sets both.
  T s = lo;
  T kp = at_s1.kappa_prime;
  // Every path that falls back to golden section leaves its bracket in [lo, hi] and sets
  // this: one call site, so that gcc inlines golden_search once.
  bool golden = false;
  if constexpr (one_exp) {
    if (lo < hi && !(at_s1.f.g < T(0))) {
      s = hi;
      kp = at_s1.kappa_prime;
    } else if (lo < hi) {
      golden = !detail::one_exponential_search<Terms>(in, options, lo, hi,
                                                      in.params.a0 - in.params.d * hi - at_s1.kappa_prime, s, kp,
                                                      r.evaluations);
    }
  } else if (lo < hi) {
    const detail::SlopeValue<T>& at_hi = at_s1;
    if (!(at_hi.f.g < T(0))) {
      s = hi;
      kp = at_hi.kappa_prime;
    } else {
      const bool golden_method = options.method == SearchMethod::kGoldenSection;
      T start = golden_method ? lo : detail::log_newton_start(in, hi, at_hi);
      // F(s0) > 0 is golden section's bracket. Halley's search needs F(s0) only where its
      // start is no guide (at or left of s0, or NaN: the root is at or near s0, as for
      // sigma = rho = 0; then it starts from s0's secant and tangent), or where it found
      // no point with F > 0 (its bracket closed on s0). F(s0) <= 0 makes s0 the optimum.
      bool s0_tested = false;
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 0 ? !(start > lo) : !s0_tested && lo == r.s0) {
          const detail::SlopeValue<T> at_lo = detail::slope<Terms>(in, r.s0);
          ++r.evaluations;
          s0_tested = true;
          if (!(at_lo.f.g > T(0))) {
            s = r.s0;
            kp = at_lo.kappa_prime;
            break;
          }
          if (golden_method) {
            golden = true;
            break;
          }
          start = detail::secant_tangent_start(lo, hi, detail::negated(at_lo.f), detail::negated(at_hi.f));
        }
        if (pass == 0)
          r.status = detail::halley_search<Terms>(in, options.tolerance, lo, hi, start, s, kp, r.evaluations);
      }
    }
  }
  // Golden section where a path above asked for it; then, for a curve that falls again
  // (d > 0), whose search ran on [s0, s1] where F may have roots past kappa's zero s_e and
  // J need not be unimodal: pull at the answer (kappa > 0) certifies it (see the head of
  // this file; for golden section too: it can lose s* only to a bracket past s_e); else
  // the grid over [s0, s1] brackets the maximiser for a second golden section (also after
  // a Halley search that did not converge: the grid's answer then stands).
  for (int pass = 0; pass < 2; ++pass) {
    if (golden) {
      r.status = detail::golden_search<Terms>(in, options.tolerance, lo, hi, r.evaluations);
      s = lo + (hi - lo) / T(2);
      kp = kappa_prime<Terms>(in.params, s);
      ++r.evaluations;
    }
    if constexpr ((Terms & kTermLinear) != 0u) {
      if (!(kp - in.rho_e > T(0)) && pass == 0 && in.params.d > T(0) && r.s0 < in.s1) {
        lo = r.s0;
        hi = in.s1;
        detail::grid_bracket<Terms>(in, options, lo, hi, r.evaluations);
        golden = true;
        continue;
      }
    }
    break;
  }
  if (r.status != Status::kOk) {
    r.s0 = T(0);
    return r;
  }
  const detail::Objective<T> at = detail::objective_at(in, s, kp);
  // A D = kappa' + rho_i that is positive but tiny (a denormal a0 or rho_i) overflows
  // eta_t = kappa / D (1 - s). J is finite exactly when kappa and eta_t are (w eta_t and
  // sigma kappa are NaN for an infinite factor even where the weight is 0).
  if (!detail::finite(at.value)) {
    r.status = Status::kNotFinite;
    r.s0 = T(0);
    return r;
  }
  r.setpoint = s;
  r.kappa = at.kappa;
  r.efficiency = at.efficiency;
  r.objective = at.value;
  return r;
}

}  // namespace traction::runtime
