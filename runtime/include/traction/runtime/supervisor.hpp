#pragma once
// The supervisor of docs/method.md section 6 (paper Fig. 8): it sits between the estimator
// and the slip controller and decides, once per control period, which slip set-point
// the controller holds.
//
//            +-------------+   dt, collection_time over    +----------+
//   start -> | kCollecting | ----------------------------> |          | <-+ |dk| <= dkappa:
//            | conventional|                               | kTracking|   | keep set-point
//            +-------------+   look-up + set-point ok:     |          | --+
//                              set-point := s*, kappa_ref  +----------+
//                              := kappa (also on the first      |   ^
//                              valid estimate after collection) |   | hold_time (STD_T)
//                                     look-up or set-point fails|   | over: try again
//                                                               v   |
//                                                          +----------+
//                                                          | kHolding | keep set-point
//                                                          +----------+
//
// Why each part:
//   - Collection (default 5 s at the conventional 10 % set-point, as in the paper's
//     scenario): the estimator's filters need time to settle before their output is
//     worth a look-up.
//   - The dkappa threshold (default 0.075, the paper's): a look-up is triggered only
//     when the estimated kappa lies more than dkappa off the held curve at the
//     estimate's slip, i.e. when the soil has noticeably changed (left_held_curve; the
//     paper compares with kappa at the last update, see there why not). Lower values
//     react to smaller soil changes and to more noise.
//   - The hold (STD_T, default 1 s; the paper gives no value): after a failed look-up
//     (UPD_CON = 0) or set-point computation, nothing is retried for hold_time, so that
//     a point outside the family does not cost a look-up every period.
//   - Whenever nothing valid is known -- during collection, on a failed update, on an
//     estimate flagged invalid, on a rejected input -- the previous set-point stays.
//     The output set-point is always a finite slip in [0, s1].
//   - A change of sigma or rho_i in the configuration (operator input, tyre pressure)
//     re-optimises the set-point on the curve found last, without waiting for the soil
//     to change; this goes beyond the paper, which leaves the set-point until the next
//     look-up.
//
// Multi-point identification (Identification::kWindow, beyond the paper; needs a state
// with a window, SupervisorState<T, W> with W >= fit.min_points). The supervisor keeps the
// W most recent window points, each the mean of the valid estimates over one
// window_interval (default 50 ms: consecutive 10 ms estimates are correlated through
// the estimator's 5 Hz filters anyway, and the block mean keeps the ring short), in
// every phase. A curve comes from fit_window() (window_fit.hpp: least squares over all
// points in k, rho_e in closed form, outliers dropped); the paper's single-point look-up
// on the current estimate is the fallback when the window gives none. Re-planning:
//   - soil change: the current estimate leaves the held curve (left_held_curve, the
//     single point's test too). The window is emptied (its points belong to the old soil) and the curve is fitted
//     once it holds W points of the new one, W window_interval later;
//   - fit quality: each time the window has been renewed (W new points), it is fitted
//     and the set-point re-planned only if the held curve lies further from the window's
//     curve than replan_threshold and than kReplanSignificance standard errors of the
//     window's curve (curve_gap, RMS over the window's slips). This follows slow soil
//     changes (ramps) that never move kappa by delta_kappa at once, and leaves the
//     set-point alone while the data agree with the held curve. A window that gives no
//     curve there (e.g. below the family) changes nothing: event kNone with its status;
//   - refinement: a curve is only sure near the slips it was fitted at (the family's
//     shape is not the soil's). When a new set-point lies more than kRefineSlip from the
//     window's mean slip (e.g. the first curve, found at the conventional 10 %), the
//     window is refitted once it holds only points at the new set-point, and planned on.
// SupervisorOutput::trigger says which of these (or the strategy, or the first curve)
// caused an update.
//
// The caller owns everything: a SupervisorConfig (may change between steps), a
// SupervisorState (small, trivially copyable; no globals, no clock), and a Family.
// supervisor_step() advances time by the dt it is given, so it runs identically in a
// timer interrupt, in a simulation, or in a replay of logged data.
//
// Example (a 100 Hz control task):
//   namespace rt = traction::runtime;
//   static const auto family = rt::Family<float>::make(rt::generated_calibration<float>());
//   static rt::SupervisorConfig<float> config;       // sigma 0.25, rho_i 0.04, ...
//   static rt::SupervisorState<float> state = rt::supervisor_start(config);
//   void control_task() {
//     rt::Measurement<float> m{est.slip, est.kappa, est.rho_e, est.status.first()};
//     rt::SupervisorOutput<float> out = rt::supervisor_step(family, config, state, 0.01f, m);
//     slip_controller_set(out.setpoint);
//   }

#include <cstdint>
#include <limits>
#include <type_traits>

#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/status.hpp"
#include "traction/runtime/window_fit.hpp"

namespace traction::runtime {

// How the supervisor finds the curve.
enum class Identification : std::uint8_t {
  kSinglePoint,  // the paper: look-up from the current estimate (lookup.hpp)
  kWindow,       // least squares over a window of recent estimates (window_fit.hpp)
};

constexpr const char* identification_name(Identification i) noexcept {
  return i == Identification::kSinglePoint ? "single_point" : "window";
}

// Re-plan on fit quality only when the held curve lies this many standard errors of the
// window's curve away from it (and further than replan_threshold).
inline constexpr double kReplanSignificance = 3.0;
// A curve found at slips further than this from the set-point planned on it is found
// again at the new set-point (Trigger::kRefinement): kWindow refits the window once it
// holds only points there; kSinglePoint looks up again hold_time later.
inline constexpr double kRefineSlip = 0.01;
// Longest window_interval: an hour; beyond, the window would describe no current soil.
inline constexpr double kMaxWindowInterval = 3600.0;

enum class Phase : std::uint8_t {
  kCollecting,  // initial data collection: the conventional set-point
  kTracking,    // watching kappa; updates when it leaves the held curve by more than delta_kappa
  kHolding,     // after a failed update: no new attempt for hold_time
};

// What one step did.
enum class Event : std::uint8_t {
  kNone,          // nothing to do this period
  kUpdated,       // a new set-point was computed (status kOk)
  kUpdateFailed,  // a look-up or set-point computation failed (status says why); holding
  kRejected,      // an input of this step was unusable (status says which); nothing changed
};

// Why an update was made (kUpdated and kUpdateFailed; kNone otherwise).
enum class Trigger : std::uint8_t {
  kNone,
  kFirst,        // no curve yet: after collection, or after failed attempts
  kSoilChange,   // the estimate lies more than delta_kappa off the held curve
  kFitQuality,   // kWindow: the window's curve departs from the held one
  kRefinement,   // kWindow: the planned refit once the window holds only points at the new set-point
  kStrategy,     // sigma or rho_i changed: re-optimised on the held curve
};

constexpr const char* trigger_name(Trigger t) noexcept {
  return t == Trigger::kNone          ? "none"
         : t == Trigger::kFirst       ? "first"
         : t == Trigger::kSoilChange  ? "soil_change"
         : t == Trigger::kFitQuality  ? "fit_quality"
         : t == Trigger::kRefinement  ? "refinement"
                                      : "strategy";
}

constexpr const char* phase_name(Phase p) noexcept {
  return p == Phase::kCollecting ? "collecting" : p == Phase::kTracking ? "tracking" : "holding";
}
constexpr const char* event_name(Event e) noexcept {
  return e == Event::kNone          ? "none"
         : e == Event::kUpdated     ? "updated"
         : e == Event::kUpdateFailed ? "update_failed"
                                     : "rejected";
}

// The 4WD slip set-point of conventional slip control (docs/method.md section 1).
inline constexpr double kConventionalSetpoint = 0.10;

template <typename T>
struct SupervisorConfig {
  T sigma = T(0.25);                                // strategy: 0 efficiency ... 1 pull
  T rho_i = T(0.04);                                // internal rolling resistance of the tyres
  T conventional_setpoint = T(kConventionalSetpoint);  // slip during collection, in [0, s1]
  T collection_time = T(5);                         // s
  T delta_kappa = T(0.075);                         // look-up trigger: kappa this far off the held curve
  T hold_time = T(1);                               // STD_T, s
  LookupMethod lookup = LookupMethod::kHalley;
  SetpointOptions<T> search{};
  Identification identification = Identification::kSinglePoint;
  T window_interval = T(0.05);   // s averaged into one window point (kWindow)
  T replan_threshold = T(0.01);  // kappa: fit-quality re-plan when the curves differ more (kWindow)
  WindowFitOptions<T> fit{};     // outlier rejection and fewest points (kWindow)
};

// One estimator output. `status` is the estimator's own verdict (kOk, or why not:
// standstill, missing signal, filters not settled; Estimate::status.first()); the
// supervisor also checks the numbers.
template <typename T>
struct Measurement {
  T slip;
  T kappa;  // vehicle net traction ratio, with its bias
  T rho_e;
  Status status;
};

namespace detail {
// The window part of the state: nothing for W = 0 (empty base, no bytes), so a state
// without a window is as small as the paper's supervisor needs.
template <typename T, int W>
struct WindowState {
  PointWindow<T, W> window{};
  T block_slip = T(0);  // sums of the current window_interval's valid estimates
  T block_kappa_prime = T(0);
  T block_rho_e = T(0);
  T block_time = T(0);  // s into the current interval
  std::uint16_t block_count = 0;
  std::uint8_t fresh = 0;       // points pushed since the last fit or emptying
  bool change_pending = false;  // soil change seen; fit when the window is full again
  bool refine_pending = false;  // the set-point moved away from the window's slips; refit once renewed
};
template <typename T>
struct WindowState<T, 0> {};
}  // namespace detail

// Start from supervisor_start(config). The member defaults only make the state
// constant-initialisable, so that a firmware can keep it in a global without a static
// constructor; on its own a default state is one whose collection time is already over.
// W: window points for Identification::kWindow (0: single point only; the state then
// has the paper's 56 bytes in float). Each point costs 3 T.
template <typename T, int W = 0>
struct SupervisorState : detail::WindowState<T, W> {
  static constexpr int kWindowPoints = W;
  T setpoint = T(kConventionalSetpoint);  // what the slip controller holds
  T timer = T(0);            // remaining collection or hold time, or wait for the pending look-up, s
  T kappa_at_update = T(0);  // kappa estimate at the last successful look-up
  T rho_e_at_update = T(0);  // and the rho_e estimate then
  T sigma_used = T(0);       // strategy and rho_i the set-point was computed with
  T rho_i_used = T(0);
  T index = T(0);            // curve index of the last successful look-up (0: none yet)
  CurveParams<T> params{};
  Phase phase = Phase::kCollecting;
  bool has_curve = false;
  bool lookup_pending = false;  // kSinglePoint: curve found far from the set-point; look up again there
};

template <typename T>
struct SupervisorOutput {
  T setpoint;
  Phase phase;
  Event event;
  Status status;
  Trigger trigger;
};

// kOk when every field of the configuration is finite and in range for a family whose
// slip range is [0, s1].
template <typename T>
Status check_config(const SupervisorConfig<T>& c, T s1) noexcept {
  // One expression, as in check_setpoint_input: a loop over a copy costs the M4F a stack
  // copy and a branch per value.
  if (!detail::all_finite(c.sigma, c.rho_i, c.conventional_setpoint, c.collection_time, c.delta_kappa, c.hold_time,
                          c.window_interval, c.replan_threshold))
    return Status::kNotFinite;
  Status st = detail::check_setpoint_options(c.search, s1);
  if (st != Status::kOk) return st;
  st = check_window_fit_options(c.fit);
  if (st != Status::kOk) return st;
  if (!detail::in_range(c.sigma, T(0), T(1)) || !detail::in_range(c.rho_i, T(0), T(kMaxRho)) ||
      !detail::in_range(c.conventional_setpoint, T(0), s1) || c.collection_time < T(0) ||
      c.delta_kappa < T(0) || c.hold_time < T(0) ||
      !(c.lookup == LookupMethod::kHalley || c.lookup == LookupMethod::kScan) ||
      !(c.identification == Identification::kSinglePoint || c.identification == Identification::kWindow) ||
      !(c.window_interval > T(0) && c.window_interval <= T(kMaxWindowInterval)) || c.replan_threshold < T(0))
    return Status::kOutOfRange;
  return Status::kOk;
}

// The state at power-up: collecting, at the conventional set-point (or at the
// conventional 10 % if the configured one is not a finite slip).
template <int W = 0, typename T>
SupervisorState<T, W> supervisor_start(const SupervisorConfig<T>& c) noexcept {
  static_assert(std::is_floating_point_v<T>, "the supervisor works in float or double");
  SupervisorState<T, W> s{};
  const bool usable = detail::in_range(c.conventional_setpoint, T(0), T(1));
  s.setpoint = usable ? c.conventional_setpoint : T(kConventionalSetpoint);
  s.timer = detail::in_range(c.collection_time, T(0), std::numeric_limits<T>::max())
                ? c.collection_time
                : T(0);
  s.phase = Phase::kCollecting;
  s.has_curve = false;
  return s;
}

namespace detail {

template <typename T, int W>
SupervisorOutput<T> output(const SupervisorState<T, W>& s, Event e, Status st, Trigger t = Trigger::kNone) noexcept {
  return SupervisorOutput<T>{s.setpoint, s.phase, e, st, t};
}

// A curve to plan on: from a look-up or a window fit.
template <typename T>
struct FoundCurve {
  Status status;
  T index;
  CurveParams<T> params;
  T rho_e;
};

template <typename T, unsigned Terms>
FoundCurve<T> look_up(const Family<T, Terms>& family, const SupervisorConfig<T>& c, const Measurement<T>& m) noexcept {
  const LookupResult<T> r = lookup_curve(family, OperatingPoint<T>{m.slip, m.kappa, m.rho_e}, c.lookup);
  return FoundCurve<T>{r.status, r.index, r.params, m.rho_e};
}

// Plans on a found curve (and keeps it, with kappa_ref, the estimate's kappa now), or
// with found == nullptr re-optimises on the stored curve.
template <typename T, int W, unsigned Terms>
SupervisorOutput<T> update(const Family<T, Terms>& family, const SupervisorConfig<T>& c, SupervisorState<T, W>& s,
                           const FoundCurve<T>* found, T kappa_ref, Trigger why) noexcept {
  const CurveParams<T> q = found != nullptr ? found->params : s.params;
  const T rho_e = found != nullptr ? found->rho_e : s.rho_e_at_update;
  SetpointResult<T> sp{};
  sp.status = found != nullptr ? found->status : Status::kOk;
  if (sp.status == Status::kOk) {
    sp = optimal_setpoint<T, Terms>(SetpointInput<T>{q, rho_e, c.rho_i, c.sigma, family.slip_max()}, c.search);
  }
  s.sigma_used = c.sigma;
  s.rho_i_used = c.rho_i;
  if (sp.status != Status::kOk) {
    s.phase = Phase::kHolding;
    s.timer = c.hold_time;
    return output(s, Event::kUpdateFailed, sp.status, why);
  }
  if (found != nullptr) {
    s.kappa_at_update = kappa_ref;
    s.rho_e_at_update = found->rho_e;
    s.index = found->index;
    s.params = found->params;
    s.has_curve = true;
  }
  s.setpoint = sp.setpoint;
  s.phase = Phase::kTracking;
  return output(s, Event::kUpdated, Status::kOk, why);
}

// Adds a valid estimate to the current window_interval, and the interval's mean to the
// window when it is over.
template <typename T, int W, unsigned Terms>
void collect(const Family<T, Terms>& family, const SupervisorConfig<T>& c, SupervisorState<T, W>& s, T dt,
             const Measurement<T>& m) noexcept {
  const WindowPoint<T> p{m.slip, m.kappa + m.rho_e, m.rho_e};
  if (m.status == Status::kOk && check_point(p, family.slip_max()) == Status::kOk && s.block_count < 0xFFFF) {
    s.block_slip += p.slip;
    s.block_kappa_prime += p.kappa_prime;
    s.block_rho_e += p.rho_e;
    ++s.block_count;
  }
  s.block_time += dt;
  // The interval ends on the step nearest to window_interval: the sum of dt's drifts by
  // rounding (5 x 0.01f < 0.05f), which would otherwise add a step to each interval.
  if (s.block_time + dt / T(2) < c.window_interval) return;
  if (s.block_count > 0) {
    const T n = T(s.block_count);
    s.window.push(WindowPoint<T>{s.block_slip / n, s.block_kappa_prime / n, s.block_rho_e / n});
    if (s.fresh < 0xFF) ++s.fresh;
  }
  s.block_slip = s.block_kappa_prime = s.block_rho_e = s.block_time = T(0);
  s.block_count = 0;
}

// The soil-change test of both identifications: the estimate lies more than delta_kappa
// off the held curve at its own slip, |kappa - (f(k, s) - rho_e)| > delta_kappa, with k
// and rho_e of the last update. The paper compares kappa with its value at the last
// update instead, which depends on when the estimator delivered that value: taken while
// the slip still settled on the new set-point (a lagging or withheld estimate), kappa
// moves along the curve afterwards, and that test fires without a soil change or misses
// a real one by the amount it moved.
template <typename T, int W, unsigned Terms>
bool left_held_curve(const Family<T, Terms>& family, const SupervisorConfig<T>& c, const SupervisorState<T, W>& s,
                     const Measurement<T>& m) noexcept {
  using std::fabs;
  return fabs(m.kappa - (family.kappa_prime(s.index, m.slip) - s.rho_e_at_update)) > c.delta_kappa;
}

// Mean slip of the window's points (a non-empty window).
template <typename T, int W>
T window_slip(const PointWindow<T, W>& w) noexcept {
  T sum = T(0);
  for (int j = 0; j < w.size(); ++j) sum += w[j].slip;
  return sum / T(w.size());
}

// kWindow in the tracking phase, with a valid, finite estimate m.
template <typename T, int W, unsigned Terms>
SupervisorOutput<T> window_step(const Family<T, Terms>& family, const SupervisorConfig<T>& c, SupervisorState<T, W>& s,
                                const Measurement<T>& m) noexcept {
  using std::fabs;
  if (s.has_curve && !s.change_pending) {
    if (left_held_curve(family, c, s, m)) {  // the soil changed: the window is the old soil's
      s.window.clear();
      s.block_slip = s.block_kappa_prime = s.block_rho_e = s.block_time = T(0);
      s.block_count = 0;
      s.fresh = 0;
      s.change_pending = true;
      s.refine_pending = false;
      return output(s, Event::kNone, Status::kOk);
    }
  }
  const Trigger why = !s.has_curve       ? Trigger::kFirst
                      : s.change_pending ? Trigger::kSoilChange
                      : s.refine_pending ? Trigger::kRefinement
                                         : Trigger::kFitQuality;
  const bool renewed = s.fresh >= W;
  const bool due = why == Trigger::kFirst || why == Trigger::kSoilChange || renewed;
  if (!s.window.full() || !due) return output(s, Event::kNone, Status::kOk);
  s.fresh = 0;
  const WindowFit<T> fit = fit_window(family, s.window, c.fit);
  const bool planned = why != Trigger::kFitQuality;
  if (fit.ok()) {
    if (!planned) {
      const T gap = curve_gap(family, s.window, s.index, s.rho_e_at_update, fit.index, fit.rho_e);
      if (!(gap > c.replan_threshold && gap > T(kReplanSignificance) * fit.kappa_error))
        return output(s, Event::kNone, Status::kOk);
    }
    s.change_pending = false;
    s.refine_pending = false;
    const FoundCurve<T> found{Status::kOk, fit.index, fit.params, fit.rho_e};
    const SupervisorOutput<T> out = update(family, c, s, &found, m.kappa, why);
    // A curve found at slips far from the new set-point is refitted once the window
    // holds only points at the set-point, where the curve matters.
    if (out.event == Event::kUpdated && why != Trigger::kRefinement &&
        fabs(s.setpoint - window_slip(s.window)) > T(kRefineSlip))
      s.refine_pending = true;
    return out;
  }
  s.refine_pending = false;
  if (!planned || why == Trigger::kRefinement) return output(s, Event::kNone, fit.status);  // keep the held curve
  s.change_pending = false;
  const FoundCurve<T> found = look_up(family, c, m);  // the paper's method as the fallback
  return update(family, c, s, &found, m.kappa, why);
}

}  // namespace detail

// One control period of length dt (s, > 0). Returns the set-point to hold now.
template <typename T, int W, unsigned Terms>
SupervisorOutput<T> supervisor_step(const Family<T, Terms>& family, const SupervisorConfig<T>& c,
                                    SupervisorState<T, W>& s, T dt, const Measurement<T>& m) noexcept {
  if (!family.ok()) return detail::output(s, Event::kRejected, Status::kInvalidFamily);
  const Status config = check_config(c, family.slip_max());
  if (config != Status::kOk) return detail::output(s, Event::kRejected, config);
  if (!detail::finite(dt)) return detail::output(s, Event::kRejected, Status::kNotFinite);
  if (!(dt > T(0))) return detail::output(s, Event::kRejected, Status::kOutOfRange);
  const bool windowed = c.identification == Identification::kWindow;
  if (windowed && W < c.fit.min_points) return detail::output(s, Event::kRejected, Status::kOutOfRange);
  if constexpr (W > 0) {
    if (windowed) detail::collect(family, c, s, dt, m);
  }

  if (s.phase != Phase::kTracking) {
    if (s.phase == Phase::kCollecting) s.setpoint = c.conventional_setpoint;
    s.timer -= dt;
    if (s.timer > T(0)) return detail::output(s, Event::kNone, Status::kOk);
    s.timer = T(0);
    s.phase = Phase::kTracking;
  } else if (s.lookup_pending) {
    s.timer -= dt;  // the wait for the single point's look-up at the new set-point
  }

  if (s.has_curve && (c.sigma != s.sigma_used || c.rho_i != s.rho_i_used))
    return detail::update(family, c, s, static_cast<const detail::FoundCurve<T>*>(nullptr), s.kappa_at_update,
                          Trigger::kStrategy);

  if (m.status != Status::kOk) return detail::output(s, Event::kRejected, Status::kNoEstimate);
  if (!detail::finite(m.slip) || !detail::finite(m.kappa) || !detail::finite(m.rho_e))
    return detail::output(s, Event::kRejected, Status::kNotFinite);
  if constexpr (W > 0) {
    if (windowed) return detail::window_step(family, c, s, m);
  }
  // The single point. A curve found at a slip far from the set-point planned on it (the
  // first, at the conventional set-point; one found while the loop still settles after a
  // soil change, from an estimate taken in the transient) is looked up once more
  // hold_time later, when the loop and the estimator have settled at the new set-point,
  // where the curve matters; the change test waits for that look-up.
  using std::fabs;
  const bool refine = s.lookup_pending && !(s.timer > T(0));
  const bool changed = s.has_curve && !s.lookup_pending && detail::left_held_curve(family, c, s, m);
  if (s.has_curve && !changed && !refine) return detail::output(s, Event::kNone, Status::kOk);
  const detail::FoundCurve<T> found = detail::look_up(family, c, m);
  const Trigger why = !s.has_curve ? Trigger::kFirst : changed ? Trigger::kSoilChange : Trigger::kRefinement;
  s.lookup_pending = false;
  const SupervisorOutput<T> out = detail::update(family, c, s, &found, m.kappa, why);
  if (out.event == Event::kUpdated && why != Trigger::kRefinement && fabs(s.setpoint - m.slip) > T(kRefineSlip)) {
    s.lookup_pending = true;
    s.timer = c.hold_time;
  }
  return out;
}

}  // namespace traction::runtime
