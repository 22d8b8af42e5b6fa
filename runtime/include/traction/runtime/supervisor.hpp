#pragma once
// The supervisor of method.md section 6 (paper Fig. 8): it sits between the estimator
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
//     when the estimated kappa has moved by more than dkappa from its value at the last
//     update, i.e. when the soil has noticeably changed. Lower values react to smaller
//     soil changes and to more noise.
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
//     rt::Measurement<float> m{est.slip, est.kappa, est.rho_e, est.valid};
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

namespace traction::runtime {

enum class Phase : std::uint8_t {
  kCollecting,  // initial data collection: the conventional set-point
  kTracking,    // watching kappa; updates when it moves by more than delta_kappa
  kHolding,     // after a failed update: no new attempt for hold_time
};

// What one step did.
enum class Event : std::uint8_t {
  kNone,          // nothing to do this period
  kUpdated,       // a new set-point was computed (status kOk)
  kUpdateFailed,  // a look-up or set-point computation failed (status says why); holding
  kRejected,      // an input of this step was unusable (status says which); nothing changed
};

constexpr const char* phase_name(Phase p) noexcept {
  return p == Phase::kCollecting ? "collecting" : p == Phase::kTracking ? "tracking" : "holding";
}
constexpr const char* event_name(Event e) noexcept {
  return e == Event::kNone          ? "none"
         : e == Event::kUpdated     ? "updated"
         : e == Event::kUpdateFailed ? "update_failed"
                                     : "rejected";
}

// The 4WD slip set-point of conventional slip control (method.md section 1).
inline constexpr double kConventionalSetpoint = 0.10;

template <typename T>
struct SupervisorConfig {
  T sigma = T(0.25);                                // strategy: 0 efficiency ... 1 pull
  T rho_i = T(0.04);                                // internal rolling resistance of the tyres
  T conventional_setpoint = T(kConventionalSetpoint);  // slip during collection, in [0, s1]
  T collection_time = T(5);                         // s
  T delta_kappa = T(0.075);                         // look-up trigger on |kappa - kappa_ref|
  T hold_time = T(1);                               // STD_T, s
  LookupMethod lookup = LookupMethod::kNewton;
  SetpointOptions<T> search{};
};

// One estimator output. `valid` is the estimator's own verdict (standstill, missing
// signal, filters not settled); the supervisor also checks the numbers.
template <typename T>
struct Measurement {
  T slip;
  T kappa;  // vehicle net traction ratio, with its bias
  T rho_e;
  bool valid;
};

// Start from supervisor_start(config). The member defaults only make the state
// constant-initialisable, so that a firmware can keep it in a global without a static
// constructor; on its own a default state is one whose collection time is already over.
template <typename T>
struct SupervisorState {
  T setpoint = T(kConventionalSetpoint);  // what the slip controller holds
  T timer = T(0);            // remaining collection or hold time, s
  T kappa_at_update = T(0);  // kappa estimate at the last successful look-up
  T rho_e_at_update = T(0);  // and the rho_e estimate then
  T sigma_used = T(0);       // strategy and rho_i the set-point was computed with
  T rho_i_used = T(0);
  T index = T(0);            // curve index of the last successful look-up (0: none yet)
  CurveParams<T> params{};
  Phase phase = Phase::kCollecting;
  bool has_curve = false;
};

template <typename T>
struct SupervisorOutput {
  T setpoint;
  Phase phase;
  Event event;
  Status status;
};

// kOk when every field of the configuration is finite and in range for a family whose
// slip range is [0, s1].
template <typename T>
Status check_config(const SupervisorConfig<T>& c, T s1) noexcept {
  const T all[] = {c.sigma, c.rho_i, c.conventional_setpoint, c.collection_time, c.delta_kappa,
                   c.hold_time};
  for (T x : all)
    if (!detail::finite(x)) return Status::kNotFinite;
  const Status st = detail::check_setpoint_options(c.search, s1);
  if (st != Status::kOk) return st;
  if (!detail::in_range(c.sigma, T(0), T(1)) || !detail::in_range(c.rho_i, T(0), T(kMaxRho)) ||
      !detail::in_range(c.conventional_setpoint, T(0), s1) || c.collection_time < T(0) ||
      c.delta_kappa < T(0) || c.hold_time < T(0) ||
      !(c.lookup == LookupMethod::kNewton || c.lookup == LookupMethod::kScan))
    return Status::kOutOfRange;
  return Status::kOk;
}

// The state at power-up: collecting, at the conventional set-point (or at the
// conventional 10 % if the configured one is not a finite slip).
template <typename T>
SupervisorState<T> supervisor_start(const SupervisorConfig<T>& c) noexcept {
  static_assert(std::is_floating_point_v<T>, "the supervisor works in float or double");
  SupervisorState<T> s{};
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

template <typename T>
SupervisorOutput<T> output(const SupervisorState<T>& s, Event e, Status st) noexcept {
  return SupervisorOutput<T>{s.setpoint, s.phase, e, st};
}

// Re-optimises on the stored curve, or (with a measurement) looks up a new one first.
template <typename T>
SupervisorOutput<T> update(const Family<T>& family, const SupervisorConfig<T>& c,
                           SupervisorState<T>& s, const Measurement<T>* m) noexcept {
  LookupResult<T> found{};
  found.status = Status::kOk;
  if (m != nullptr) found = lookup_curve(family, OperatingPoint<T>{m->slip, m->kappa, m->rho_e}, c.lookup);
  const CurveParams<T> q = m != nullptr ? found.params : s.params;
  const T rho_e = m != nullptr ? m->rho_e : s.rho_e_at_update;
  SetpointResult<T> sp{};
  sp.status = found.status;
  if (found.upd_con()) {
    sp = optimal_setpoint(SetpointInput<T>{q, rho_e, c.rho_i, c.sigma, family.slip_max()}, c.search);
  }
  s.sigma_used = c.sigma;
  s.rho_i_used = c.rho_i;
  if (sp.status != Status::kOk) {
    s.phase = Phase::kHolding;
    s.timer = c.hold_time;
    return output(s, Event::kUpdateFailed, sp.status);
  }
  if (m != nullptr) {
    s.kappa_at_update = m->kappa;
    s.rho_e_at_update = m->rho_e;
    s.index = found.index;
    s.params = found.params;
    s.has_curve = true;
  }
  s.setpoint = sp.setpoint;
  s.phase = Phase::kTracking;
  return output(s, Event::kUpdated, Status::kOk);
}

}  // namespace detail

// One control period of length dt (s, > 0). Returns the set-point to hold now.
template <typename T>
SupervisorOutput<T> supervisor_step(const Family<T>& family, const SupervisorConfig<T>& c,
                                    SupervisorState<T>& s, T dt, const Measurement<T>& m) noexcept {
  if (!family.ok()) return detail::output(s, Event::kRejected, Status::kInvalidFamily);
  const Status config = check_config(c, family.slip_max());
  if (config != Status::kOk) return detail::output(s, Event::kRejected, config);
  if (!detail::finite(dt)) return detail::output(s, Event::kRejected, Status::kNotFinite);
  if (!(dt > T(0))) return detail::output(s, Event::kRejected, Status::kOutOfRange);

  if (s.phase != Phase::kTracking) {
    if (s.phase == Phase::kCollecting) s.setpoint = c.conventional_setpoint;
    s.timer -= dt;
    if (s.timer > T(0)) return detail::output(s, Event::kNone, Status::kOk);
    s.timer = T(0);
    s.phase = Phase::kTracking;
  }

  if (s.has_curve && (c.sigma != s.sigma_used || c.rho_i != s.rho_i_used))
    return detail::update(family, c, s, static_cast<const Measurement<T>*>(nullptr));

  if (!m.valid) return detail::output(s, Event::kRejected, Status::kNoEstimate);
  if (!detail::finite(m.slip) || !detail::finite(m.kappa) || !detail::finite(m.rho_e))
    return detail::output(s, Event::kRejected, Status::kNotFinite);
  using std::fabs;
  if (s.has_curve && !(fabs(m.kappa - s.kappa_at_update) > c.delta_kappa))
    return detail::output(s, Event::kNone, Status::kOk);
  return detail::update(family, c, s, &m);
}

}  // namespace traction::runtime
