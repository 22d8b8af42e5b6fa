#pragma once
// The set-point with an external rolling resistance that grows with slip, an option beside
// optimal_setpoint (setpoint.hpp), which the firmware example keeps:
//
//   rho_e(s) = rho_e(s_ref) + r1 (s - s_ref)          (the line, fitted to the estimates)
//   maximise J(s) = sigma kappa(s) + (1 - sigma) eta_t(s) over [s0, s1],
//   eta_t(s) = kappa(s) / D(s) (1 - s),  D = mu + rho_i the torque ratio,
//
// with kappa and D from the family's curve kappa'(s; q) as the family's reference curves
// define kappa' (RhoEGrowth):
//
//   kInRhoE    curves of the traction the estimator measures, kappa' = mu - mu(0) (e.g.
//              Brixius GT - GT(0)): kappa = kappa' - rho_e(s), D = kappa' + rho_i;
//   kInCurves  curves of the net traction above its zero-slip value, kappa' = kappa -
//              kappa(0), as the paper's model kappa = kappa' - rho_e reads with a constant
//              rho_e (data/soils.csv: Brixius NT + 1/B_n): the curve holds the growth of
//              the resistance, rho_e is the line at s = 0, and the torque the growth:
//              kappa = kappa' - rho_e(0), D = kappa' + r1 s + rho_i. The curve's index
//              is looked up with that rho_e too (lookup_point).
//
// Why: tyre-soil models put a term growing with slip into the motion resistance (Brixius
// 1987: MR = 1/B_n + 0.04 + 0.5 s / sqrt(B_n)), which eq. (14) measures as rho_e. The
// paper's constant rho_e, taken at the operating slip, then overrates kappa above that
// slip and puts the optimum too high (docs/online.md, "The closed loop on an honest plant").
// s0 (Remark 2) is the paper's, where kappa' + rho_i turns positive; with kInCurves and
// r1 < 0 a slip where D <= 0 is not a candidate. With r1 != 0 Theorem 1's concavity argument
// no longer holds, so J is searched on the grid s0 + i ds (ds = slip_step) and the best
// cell either side is refined by golden section: within tolerance of the maximiser when
// J's extrema are more than ds apart. About s1 / ds + 30 evaluations; r1 = 0 gives
// optimal_setpoint's maximiser.
//
// RhoESlopeFit<T> estimates r1 from the operating points (slip, rho_e) the estimator gives
// on one soil: the least-squares line, its slope reported (valid) only when the slips'
// standard deviation is at least min_slip_sd (a set-point change: the conventional slip to
// the first set-point, or to the full-power slip), so that noise at one slip gives no
// slope. Sums are shifted by the first point; at most kMaxPoints points.
//
// Example:
//   traction::runtime::RhoESlopeFit<double> fit;     // reset() at a new soil
//   fit.add(est.slip, est.rho_e);                     // each valid estimate
//   traction::runtime::RhoESlope<double> line = fit.line();
//   if (line.valid) {                                 // the built-in table: kInCurves
//     auto found = traction::runtime::lookup_curve(family,
//         traction::runtime::lookup_point(slip, kappa, line, RhoEGrowth::kInCurves));
//     in.params = found.params;                       // in.rho_e unused
//     sp = traction::runtime::optimal_setpoint_sloped(in, line, {}, RhoEGrowth::kInCurves);
//   }

#include <cstdint>
#include <limits>

#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"

namespace traction::runtime {

// rho_e(s) = at + slope (s - slip); valid false: no slope known.
template <typename T>
struct RhoESlope {
  T slip = T(0);
  T at = T(0);
  T slope = T(0);
  bool valid = false;
};

// Where the family's reference curves put the resistance's growth with slip (see above).
enum class RhoEGrowth : std::uint8_t { kInRhoE, kInCurves };

template <typename T>
T rho_e_at(const RhoESlope<T>& line, T s) noexcept {
  return line.at + line.slope * (s - line.slip);
}

// The operating point (slip, kappa) with the rho_e the family's curves are shifted by:
// the line at the slip (kInRhoE) or at s = 0 (kInCurves). lookup_curve checks it.
template <typename T>
OperatingPoint<T> lookup_point(T slip, T kappa, const RhoESlope<T>& line, RhoEGrowth growth) noexcept {
  return OperatingPoint<T>{slip, kappa, rho_e_at(line, growth == RhoEGrowth::kInCurves ? T(0) : slip)};
}

template <typename T>
class RhoESlopeFit {
 public:
  static constexpr std::uint32_t kMaxPoints = 1u << 24;  // beyond: the sums stop (still a line)

  explicit RhoESlopeFit(T min_slip_sd = T(0.004)) noexcept : min_slip_sd_(min_slip_sd) {}
  void reset() noexcept { n_ = 0; }
  // A point with a finite slip in [-1, 1] and a finite rho_e in [-kMaxRho, kMaxRho]; others are ignored.
  void add(T slip, T rho_e) noexcept {
    if (!detail::in_range(slip, T(-1), T(1)) || !detail::in_range(rho_e, T(-kMaxRho), T(kMaxRho)) || n_ >= kMaxPoints)
      return;
    if (n_ == 0) {
      s_ref_ = slip;
      r_ref_ = rho_e;
      ss_ = sr_ = sss_ = ssr_ = T(0);
    }
    const T x = slip - s_ref_, y = rho_e - r_ref_;
    ++n_;
    ss_ += x;
    sr_ += y;
    sss_ += x * x;
    ssr_ += x * y;
  }
  std::uint32_t points() const noexcept { return n_; }
  // The mean point (slip, at) from one point on; the slope and valid once the slips spread.
  RhoESlope<T> line() const noexcept {
    RhoESlope<T> out;
    if (n_ == 0) return out;
    const T n = T(n_);
    const T mx = ss_ / n, my = sr_ / n;
    out.slip = s_ref_ + mx;
    out.at = r_ref_ + my;
    const T var = sss_ / n - mx * mx;
    if (n_ < 2 || !(var >= min_slip_sd_ * min_slip_sd_)) return out;
    out.slope = (ssr_ / n - mx * my) / var;
    out.valid = detail::finite(out.slope) && detail::in_range(out.slope, T(-kMaxRho), T(kMaxRho));
    if (!out.valid) out.slope = T(0);
    return out;
  }

 private:
  T min_slip_sd_;
  std::uint32_t n_ = 0;
  T s_ref_ = T(0), r_ref_ = T(0);
  T ss_ = T(0), sr_ = T(0), sss_ = T(0), ssr_ = T(0);
};

namespace detail {

// kInCurves as kInRhoE with mu = kappa' + r1 s: kappa = mu - rho_e(s) = kappa' - rho_e(0).
// A slip where D <= 0 scores -inf (only kInCurves with r1 < 0 has one past s0).
template <unsigned Terms, typename T>
Objective<T> sloped_objective(const SetpointInput<T>& in, const RhoESlope<T>& r, RhoEGrowth growth, T s) noexcept {
  SetpointInput<T> at = in;
  at.rho_e = rho_e_at(r, s);
  const T mu = kappa_prime<Terms>(in.params, s) + (growth == RhoEGrowth::kInCurves ? r.slope * s : T(0));
  Objective<T> o = objective_at(at, s, mu);
  if (!(mu + in.rho_i > T(0))) o.value = -std::numeric_limits<T>::infinity();
  return o;
}

}  // namespace detail

// in.rho_e is replaced by the line; the line's rho_e at s_ref (kInRhoE) or at 0 (kInCurves)
// must lie in [0, kMaxRho] and its slope in [-kMaxRho, kMaxRho] (kOutOfRange), else the
// checks of optimal_setpoint.
template <typename T, unsigned Terms = kAllTerms>
SetpointResult<T> optimal_setpoint_sloped(const SetpointInput<T>& in, const RhoESlope<T>& line,
                                          const SetpointOptions<T>& options = SetpointOptions<T>{},
                                          RhoEGrowth growth = RhoEGrowth::kInRhoE) noexcept {
  static_assert(std::is_floating_point_v<T>, "optimal_setpoint_sloped works in float or double");
  SetpointResult<T> r{};
  if (!detail::all_finite(line.slip, line.at, line.slope)) {
    r.status = Status::kNotFinite;
    return r;
  }
  SetpointInput<T> checked = in;
  checked.rho_e = growth == RhoEGrowth::kInCurves ? rho_e_at(line, T(0)) : line.at;
  r.status = detail::check_setpoint_input<Terms>(checked, options);
  if (r.status != Status::kOk) return r;
  if (!(growth == RhoEGrowth::kInRhoE || growth == RhoEGrowth::kInCurves) || !line.valid || !detail::in_range(line.slope, T(-kMaxRho), T(kMaxRho)) || !detail::in_range(line.slip, T(-1), T(1))) {
    r.status = Status::kOutOfRange;
    return r;
  }
  ++r.evaluations;
  if (!detail::has_traction(kappa_prime<Terms>(in.params, in.s1), in.rho_i)) {
    r.status = Status::kNoTraction;
    return r;
  }
  const T s0 = detail::lower_bound_s0<Terms>(in, options.slip_step, r.evaluations);
  const T ds = options.slip_step;
  T best = in.s1;
  T best_j = detail::sloped_objective<Terms>(in, line, growth, in.s1).value;
  ++r.evaluations;
  for (int i = 0; i < kMaxSlipSteps; ++i) {
    const T x = s0 + T(i) * ds;
    if (!(x < in.s1)) break;
    const T j = detail::sloped_objective<Terms>(in, line, growth, x).value;
    ++r.evaluations;
    if (j > best_j) {
      best_j = j;
      best = x;
    }
  }
  T lo = best - ds > s0 ? best - ds : s0;
  T hi = best + ds < in.s1 ? best + ds : in.s1;
  const T ratio = T(0.6180339887498948482);
  T x1 = hi - ratio * (hi - lo), x2 = lo + ratio * (hi - lo);
  T j1 = detail::sloped_objective<Terms>(in, line, growth, x1).value;
  T j2 = detail::sloped_objective<Terms>(in, line, growth, x2).value;
  r.evaluations += 2;
  for (int it = 0; it < kMaxSetpointIterations && hi - lo > T(2) * options.tolerance; ++it) {
    if (j1 < j2) {
      lo = x1;
      x1 = x2;
      j1 = j2;
      x2 = lo + ratio * (hi - lo);
      j2 = detail::sloped_objective<Terms>(in, line, growth, x2).value;
    } else {
      hi = x2;
      x2 = x1;
      j2 = j1;
      x1 = hi - ratio * (hi - lo);
      j1 = detail::sloped_objective<Terms>(in, line, growth, x1).value;
    }
    ++r.evaluations;
  }
  // The cell's end where the grid's best lies at s0 or s1 and J keeps rising towards it.
  T s = lo + (hi - lo) / T(2);
  const detail::Objective<T> mid = detail::sloped_objective<Terms>(in, line, growth, s);
  ++r.evaluations;
  const detail::Objective<T> at = mid.value >= best_j ? mid : detail::sloped_objective<Terms>(in, line, growth, best);
  if (!(mid.value >= best_j)) s = best;
  if (!detail::finite(at.value) || !(hi - lo <= T(2) * options.tolerance || s == best)) {
    r.status = detail::finite(at.value) ? Status::kNotConverged : Status::kNotFinite;
    return r;
  }
  r.s0 = s0;
  r.setpoint = s;
  r.kappa = at.kappa;
  r.efficiency = at.efficiency;
  r.objective = at.value;
  return r;
}

}  // namespace traction::runtime
