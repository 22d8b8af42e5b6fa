#include "traction/sim/simulation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "traction/calib/pipeline.hpp"
#include "traction/runtime/estimator.hpp"
#include "traction/runtime/kalman.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/setpoint_slope.hpp"
#include "traction/sim/sensors.hpp"
#include "traction/sim/slip_controller.hpp"

namespace traction::sim {

namespace {

constexpr int kProgressCalls = 50;

struct Window {
  double begin = 0.0, end = 0.0;
  long samples = 0;
  long power_limited = 0;  // samples at the drive train's power limit
  double slip = 0.0, setpoint = 0.0, kappa = 0.0, p_tr = 0.0, p_drive = 0.0, speed = 0.0;

  void add(double t, const Plant& plant, double sp, bool at_power_limit) {
    if (t < begin || t >= end) return;
    ++samples;
    power_limited += at_power_limit ? 1 : 0;
    slip += plant.vehicle_slip();
    setpoint += sp;
    kappa += plant.vehicle_kappa();
    p_tr += plant.power().traction;
    p_drive += plant.power().drive;
    speed += plant.speed();
  }
  OperatingPoint result(double width) const {
    OperatingPoint op;
    if (samples == 0) {
      op.missing = fmt::format("no step of the run lies in the settled window [{:g}, {:g}) s: the soil does not settle "
                               "before the phase ends",
                               begin, end);
      return op;
    }
    const double n = static_cast<double>(samples);
    op.slip = slip / n;
    op.setpoint = setpoint / n;
    op.kappa = kappa / n;
    op.eta_t = p_tr / p_drive;
    op.p_tr_kw = p_tr / n / 1e3;
    op.p_drive_kw = p_drive / n / 1e3;
    op.p_loss_kw = op.p_drive_kw - op.p_tr_kw;
    op.speed = speed / n;
    op.productivity_ha_h = op.speed * width * 3600.0 / 1e4;
    op.power_limited_share = static_cast<double>(power_limited) / n;
    return op;
  }
};

// The scenario's estimator, either kind, behind one update().
class ScenarioEstimator {
 public:
  explicit ScenarioEstimator(const Scenario& sc);
  bool configured() const {
    return kalman_ ? kalman_->configured() : butterworth_->configured();
  }
  runtime::Estimate<double> update(const runtime::EstimatorInput<double>& y) {
    return kalman_ ? kalman_->update(y) : butterworth_->update(y);
  }

 private:
  std::optional<runtime::TractionEstimator<double>> butterworth_;
  std::optional<runtime::KalmanTractionEstimator<double>> kalman_;
};

runtime::EstimatorConfig<double> estimator_config(const Scenario& sc) {
  runtime::EstimatorConfig<double> c;
  c.sample_time = sc.time_step;
  c.mass = sc.estimator.mass > 0.0 ? sc.estimator.mass : sc.plant.vehicle.mass;
  for (auto& w : c.wheel) w = {sc.plant.tyre.tyre, sc.plant.tyre.inertia, sc.plant.tyre.rho_i};
  c.cutoff_hz = sc.estimator.cutoff_hz;
  c.gravity = sc.plant.vehicle.gravity;
  return c;
}

// The Kalman filter's noise levels are the sensors' (floored: a noiseless channel would
// make R singular).
runtime::KalmanTuning<double> kalman_tuning(const Scenario& sc) {
  constexpr double kFloor = 1e-6;
  runtime::KalmanTuning<double> t = sc.estimator.kalman;
  t.wheel_speed_noise = std::max(kFloor, sc.sensors.wheel_speed.noise);
  t.speed_noise = std::max(kFloor, sc.sensors.speed.noise);
  t.torque_noise = sc.sensors.torque.noise;
  t.load_noise = sc.sensors.load.noise;
  t.draft_noise = sc.sensors.draft.noise;
  return t;
}

ScenarioEstimator::ScenarioEstimator(const Scenario& sc) {
  if (sc.estimator.method == EstimatorMethod::kKalman)
    kalman_.emplace(estimator_config(sc), kalman_tuning(sc));
  else
    butterworth_.emplace(estimator_config(sc));
}

// supervisor.rho_e_slope: the set-point planned with the line rho_e(s) fitted to the
// estimates since the last soil change (or the first curve), once their slips spread
// enough; until then the last soil's slope through the new soil's mean operating point,
// and before any slope the supervisor's own set-point. With rho_e_slope_in_curves the
// curve is looked up again at the supervisor's last look-up point with the line's rho_e at
// s = 0 (runtime::lookup_point); a look-up that fails there is recorded once per point
// and line as a failed update (UPD_CON = 0), and the supervisor's set-point is held.
//
// The supervisor's own look-up uses the rho_e measured at the slip, so on a soil whose
// curves at that slip lie above the family while its curve read with rho_e(0) lies inside
// it, it fails before any slope can be known (the set-point never moves). Then (kInCurves,
// a failure above the family) this plans on its own: with a slope (the last soil's) at
// once, else after raising the set-point by rho_e_probe_step until the slips spread and
// the line has one (for at most kProbeTime: where the engine's power holds the slip, the
// probe cannot move it, and the supervisor's set-point is held again); it looks the curve up with the line's rho_e at s = 0 and holds it until
// the supervisor finds a curve of its own. An estimate more than delta_kappa off that
// curve is a soil change (the supervisor's test): the line restarts. A look-up that fails
// with the line too is recorded once, and the supervisor's set-point is held again.
//
// The line is one soil's: a soil's rho_e step taken for growth with slip would give it a
// slope several times the soil's and a negative rho_e(0). So it restarts at the
// supervisor's soil change and where the estimates' rho_e drifts more than kRhoEStep off
// it (low-passed over kDriftTime: a change the supervisor's kappa test did not see; the
// look-up point is then the new soil's first estimate), and takes points only after
// kSettleTime, while rho_e and the slip settle together on the new soil.
constexpr double kProbeTime = 3.0;  // s
constexpr double kRhoEStep = 0.01;  // rho_e off the line: several times the estimates' scatter at one slip
constexpr double kDriftTime = 0.5;  // s
constexpr double kSettleTime = 1.0;  // s

class SlopedSetpoint {
 public:
  struct Step {
    runtime::Status failed = runtime::Status::kOk;  // a look-up that failed (kOk: none, or already recorded)
    bool own_update = false;                        // a set-point planned on its own curve: first, or after a change
    double index = 0.0;                             // that curve's
  };
  explicit SlopedSetpoint(const Scenario& sc)
      : enabled_(sc.supervisor.rho_e_slope),
        growth_(sc.supervisor.rho_e_slope_in_curves ? runtime::RhoEGrowth::kInCurves : runtime::RhoEGrowth::kInRhoE),
        probe_step_(sc.supervisor.rho_e_probe_step),
        period_(sc.supervisor.period),
        fit_(sc.supervisor.rho_e_slope_min_sd) {}
  template <typename State>
  Step step(const runtime::Family<double>& family, const runtime::SupervisorConfig<double>& cfg, const State& state,
            const runtime::SupervisorOutput<double>& out, const runtime::Estimate<double>& est) {
    if (!enabled_) return {};
    const bool updated = out.event == runtime::Event::kUpdated;
    const bool failed = out.event == runtime::Event::kUpdateFailed;
    if (updated && (out.trigger == runtime::Trigger::kSoilChange || out.trigger == runtime::Trigger::kFitQuality))
      restart_line();
    if ((updated || failed) && out.trigger != runtime::Trigger::kStrategy) {
      looked_up_ = {est.slip, est.kappa};
      if (!own_) reported_ = false;
    }
    if (updated && out.trigger != runtime::Trigger::kStrategy) own_ = probing_ = false;
    if (failed && out.status == runtime::Status::kAboveFamily && growth_ == runtime::RhoEGrowth::kInCurves && !own_) {
      own_ = true;
      own_planned_ = planned_ = probing_ = probe_over_ = reported_ = false;
      probe_time_ = 0.0;
      if (out.trigger == runtime::Trigger::kSoilChange) fit_.reset();  // the new soil's points from here
      probe_setpoint_ = std::min(state.setpoint + probe_step_, family.slip_max());
    }
    take(est);
    if (own_ && own_planned_ && est.ok() &&
        std::fabs(est.kappa - (family.kappa_prime(own_index_, est.slip) - own_rho_e0_)) > cfg.delta_kappa) {
      fit_.reset();  // left the curve: a soil change
      own_planned_ = planned_ = probe_over_ = reported_ = false;
      probe_time_ = 0.0;
      looked_up_ = {est.slip, est.kappa};
    }
    if (!own_ && (!state.has_curve || state.phase != runtime::Phase::kTracking)) {
      planned_ = false;
      return {};
    }
    runtime::RhoESlope<double> line = fit_.line();
    if (line.valid) {
      if (std::fabs(drift_) < 0.5 * kRhoEStep) last_slope_ = line.slope;
      has_slope_ = true;
      line.slope = last_slope_;
    } else if (has_slope_ && fit_.points() > 0) {
      line.slope = last_slope_;
      line.valid = true;
    } else {
      probing_ = own_ && !probe_over_ && probe_step_ > 0.0 && probe_time_ < kProbeTime;
      if (probing_) probe_time_ += period_;
      return {};
    }
    probing_ = false;
    runtime::CurveParams<double> q = state.params;
    if (growth_ == runtime::RhoEGrowth::kInCurves) {
      const runtime::LookupResult<double> found = runtime::lookup_curve(
          family, runtime::lookup_point(looked_up_[0], looked_up_[1], line, growth_), cfg.lookup);
      if (!found.upd_con()) {
        planned_ = own_planned_ = false;
        probe_over_ = true;
        if (reported_) return {};
        reported_ = true;
        return {found.status, false};
      }
      q = found.params;
      own_index_ = found.index;
      own_rho_e0_ = runtime::rho_e_at(line, 0.0);
    }
    const runtime::SetpointResult<double> sp = runtime::optimal_setpoint_sloped(
        runtime::SetpointInput<double>{q, line.at, cfg.rho_i, cfg.sigma, family.slip_max()}, line, cfg.search,
        growth_);
    Step r;
    if (sp.status == runtime::Status::kOk) {
      setpoint_ = sp.setpoint;
      planned_ = true;
      r.own_update = own_ && !own_planned_;
      r.index = own_index_;
      own_planned_ = own_;
    }
    return r;
  }
  double setpoint(double supervisor_setpoint) const {
    return planned_ ? setpoint_ : probing_ ? probe_setpoint_ : supervisor_setpoint;
  }
  // The set-point is this planner's on a curve of its own, not the supervisor's held one.
  bool planning_on_own_curve() const { return own_ && own_planned_; }

 private:
  // An estimate into the line, once the soil has settled.
  void take(const runtime::Estimate<double>& est) {
    if (settle_left_ > 0.0) {
      settle_left_ -= period_;
      return;
    }
    if (!est.ok()) return;
    if (relook_) looked_up_ = {est.slip, est.kappa};  // the new soil's point, with its own line
    relook_ = false;
    follow_line(est);
    fit_.add(est.slip, est.rho_e);
  }
  // The estimates' rho_e against the line at their slips, low-passed over kDriftTime: a
  // drift beyond kRhoEStep is a soil change the supervisor's kappa test did not see (the
  // line restarts; the slope kept is the last one fitted before the drift began).
  void follow_line(const runtime::Estimate<double>& est) {
    const runtime::RhoESlope<double> line = fit_.line();
    if (!line.valid && !(has_slope_ && fit_.points() > 0)) {
      drift_ = 0.0;
      return;
    }
    runtime::RhoESlope<double> used = line;
    used.slope = line.valid ? line.slope : last_slope_;
    drift_ += (est.rho_e - runtime::rho_e_at(used, est.slip) - drift_) * std::min(1.0, period_ / kDriftTime);
    if (std::fabs(drift_) <= kRhoEStep) return;
    restart_line();
    relook_ = true;
  }
  // A new soil's line: its points once the estimates have settled on it.
  void restart_line() {
    fit_.reset();
    drift_ = 0.0;
    settle_left_ = kSettleTime;
  }
  double settle_left_ = 0.0;
  bool relook_ = false;
  double drift_ = 0.0;
  bool enabled_;
  runtime::RhoEGrowth growth_;
  double probe_step_;
  double period_;
  runtime::RhoESlopeFit<double> fit_;
  std::array<double, 2> looked_up_{};  // slip, kappa of the supervisor's last look-up
  bool reported_ = false;
  double last_slope_ = 0.0;
  bool has_slope_ = false;
  double setpoint_ = 0.0;
  bool planned_ = false;
  // Planning after the supervisor's look-up failed above the family.
  bool own_ = false;
  bool own_planned_ = false;  // on the curve own_index_, rho_e(0) own_rho_e0_
  double own_index_ = 0.0, own_rho_e0_ = 0.0;
  bool probing_ = false, probe_over_ = false;
  double probe_setpoint_ = 0.0;
  double probe_time_ = 0.0;
};

// The soil at time t: the last schedule entry at or before t, blended with the one
// before it while its ramp runs.
SoilBlend soil_at(const Scenario& sc, double t, int& index) {
  std::size_t i = 0;
  while (i + 1 < sc.schedule.size() && sc.schedule[i + 1].time <= t) ++i;
  const SoilChange& c = sc.schedule[i];
  index = static_cast<int>(i);
  const Soil& to = sc.soils.at(c.soil);
  if (i > 0 && c.ramp > 0.0 && t < c.time + c.ramp)
    return {sc.soils.at(sc.schedule[i - 1].soil), to, (t - c.time) / c.ramp};
  return {to, to, 0.0};
}

// The true curve of a soil under the scenario's plant: the soil's own curve for kFamily,
// the tyre-soil model's steady-state kappa(s) and load-weighted rho_e(s) otherwise.
struct Truth {
  const PlantParams& plant;
  const Soil& soil;
  bool family() const { return plant.traction == TractionModel::kFamily; }
  double kappa(double s) const { return plant_kappa(plant, soil, s); }
  double rho_e(double s) const { return plant_rho_e(plant, soil, s); }
  double kappa_prime(double s) const { return family() ? runtime::kappa_prime(soil.q, s) : kappa(s) + rho_e(s); }
};

// argmax J on the true curve for the supervisor's strategy: for kFamily the runtime's
// optimal_setpoint on the soil's curve (the paper's reading), else the plant's own
// optimum over its steady states (plant.hpp).
double true_optimum(const Truth& truth, const runtime::SupervisorConfig<double>& cfg, double s1) {
  if (!truth.family()) return plant_optimum(truth.plant, truth.soil, cfg.sigma, s1).slip;
  return runtime::optimal_setpoint(
             runtime::SetpointInput<double>{truth.soil.q, truth.soil.rho_e, cfg.rho_i, cfg.sigma, s1})
      .setpoint;
}

double nrmse_against(const runtime::CurveParams<double>& q, double rho_e, const Truth& truth, bool bias_free,
                     double s1, int points) {
  double sse = 0.0, lo = INFINITY, hi = -INFINITY;
  for (int k = 0; k < points; ++k) {
    const double s = s1 * k / (points - 1);
    const double t = bias_free ? truth.kappa_prime(s) : truth.kappa(s);
    const double b = runtime::kappa_prime(q, s) - (bias_free ? 0.0 : rho_e);
    sse += (b - t) * (b - t);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  return std::sqrt(sse / points) / (hi - lo);
}

double nrmse_floor_against(const runtime::Family<double>& family, const Truth& truth, int points) {
  const double s1 = family.slip_max();
  const int steps = 100 * (family.size() - 1);
  double best = INFINITY;
  for (int i = 0; i <= steps; ++i) {
    const double k = 1.0 + static_cast<double>(family.size() - 1) * i / steps;
    const runtime::CurveParams<double> q = family.params_at(k);
    double offset = 0.0;  // the rho_e that minimises the squared error: the mean difference
    for (int j = 0; j < points; ++j) {
      const double s = s1 * j / (points - 1);
      offset += (runtime::kappa_prime(q, s) - truth.kappa(s)) / points;
    }
    best = std::min(best, nrmse_against(q, offset, truth, false, s1, points));
  }
  return best;
}

const PlantParams kFamilyPlant{};

}  // namespace

double curve_nrmse(const runtime::CurveParams<double>& q, double rho_e, const Soil& truth, bool bias_free,
                   double s1, int points) {
  return nrmse_against(q, rho_e, Truth{kFamilyPlant, truth}, bias_free, s1, points);
}

double family_nrmse_floor(const runtime::Family<double>& family, const Soil& truth, int points) {
  return nrmse_floor_against(family, Truth{kFamilyPlant, truth}, points);
}

namespace {

// The phases of the schedule and their settled windows (the last settle_window seconds,
// after the ramp), and the schedule's soil names in order of appearance.
std::vector<Window> start_phases(const Scenario& sc, RunResult& out) {
  for (const SoilChange& c : sc.schedule)
    if (std::find(out.soil_names.begin(), out.soil_names.end(), c.soil) == out.soil_names.end())
      out.soil_names.push_back(c.soil);
  std::vector<Window> windows;
  for (std::size_t i = 0; i < sc.schedule.size(); ++i) {
    PhaseResult ph;
    ph.soil = sc.schedule[i].soil;
    ph.begin = sc.schedule[i].time;
    ph.end = i + 1 < sc.schedule.size() ? std::min(sc.schedule[i + 1].time, sc.duration) : sc.duration;
    out.phases.push_back(ph);
    Window w;
    w.end = ph.end;
    w.begin = std::max(ph.begin + sc.schedule[i].ramp, ph.end - sc.report.settle_window);
    windows.push_back(w);
  }
  return windows;
}

// What one step of the loop has, for its trace row.
struct StepState {
  double time;
  int soil;
  double setpoint;
  const runtime::EstimatorInput<double>& measured;
  const runtime::Estimate<double>& estimate;
  runtime::Phase phase;
  runtime::Event event;
  runtime::Status status;
  bool power_limited;
};

TraceRow trace_row(const Plant& plant, const StepState& st) {
  TraceRow r{};
  r.time = st.time;
  r.soil = st.soil;
  r.distance = plant.distance();
  r.speed = plant.speed();
  r.speed_measured = st.measured.speed;
  r.omega = plant.omega();
  r.slip = plant.slip();
  r.torque = plant.torque();
  r.load = plant.loads().load;
  r.vehicle_slip = plant.vehicle_slip();
  r.estimated_slip = st.estimate.slip;
  r.setpoint = st.setpoint;
  r.kappa = plant.vehicle_kappa();
  r.kappa_estimated = st.estimate.kappa;
  r.rho_e = plant.rho_e();
  r.rho_e_estimated = st.estimate.rho_e;
  r.estimate_valid = st.estimate.ok();
  r.draft = plant.draft();
  r.p_drive = plant.power().drive;
  r.p_tr = plant.power().traction;
  r.phase = st.phase;
  r.event = st.event;
  r.status = st.status;
  r.power_limited = st.power_limited;
  return r;
}

// Per phase, after the run: the settled figures, the delay to its first set-point, the
// re-plans, the true optimum, the ideal look-up at the settled slip and the NRMSE of the
// curve believed at its end.
void analyse_phases(const Scenario& sc, const runtime::Family<double>& family, const std::vector<Window>& windows,
                    RunResult& out) {
  const runtime::SupervisorConfig<double>& sup_cfg = sc.supervisor.config;
  for (std::size_t i = 0; i < out.phases.size(); ++i) {
    PhaseResult& ph = out.phases[i];
    ph.settled = windows[i].result(sc.plant.implement.width);
    const double from = sc.supervisor.enabled ? std::max(ph.begin, sup_cfg.collection_time) : ph.begin;
    bool first_update = true;
    for (const SetpointUpdate& u : out.updates) {
      if (!(u.time >= from && u.time < ph.end)) continue;
      if (first_update) ph.update_delay = u.time - from;
      if (!first_update && (u.trigger == runtime::Trigger::kSoilChange || u.trigger == runtime::Trigger::kFitQuality))
        ++ph.replans;
      first_update = false;
    }
    const Truth truth{sc.plant, sc.soils.at(ph.soil)};
    ph.true_optimum = true_optimum(truth, sup_cfg, family.slip_max());
    const double at = ph.settled.slip;
    const double rho_e_at = truth.rho_e(at);
    const runtime::LookupResult<double> ideal =
        runtime::lookup_curve(family, runtime::OperatingPoint<double>{at, truth.kappa(at), rho_e_at});
    if (ph.settled.missing.empty() && ideal.upd_con()) {  // at the settled slip: none without one
      const runtime::SetpointResult<double> sp = runtime::optimal_setpoint(runtime::SetpointInput<double>{
          ideal.params, rho_e_at, sup_cfg.rho_i, sup_cfg.sigma, family.slip_max()});
      if (sp.status == runtime::Status::kOk) ph.ideal_setpoint = sp.setpoint;
      ph.ideal_nrmse = nrmse_against(ideal.params, rho_e_at, truth, false, family.slip_max(), 50);
    }
    if (ph.has_curve) {
      ph.nrmse_kappa = nrmse_against(ph.believed, ph.believed_rho_e, truth, false, family.slip_max(), 50);
      ph.nrmse_kappa_prime = nrmse_against(ph.believed, ph.believed_rho_e, truth, true, family.slip_max(), 50);
    }
  }
}

// The first soil of the run, at the field's start where the cone index follows the distance.
Soil first_soil(const Scenario& sc) {
  Soil first = sc.soils.at(sc.schedule.front().soil);
  if (sc.field.enabled()) first.cone_index = sc.field.at(0.0);
  return first;
}

// Start where the closed loop would settle: at the set-point, or at the slip where the
// drive train's power runs out if that comes first.
SteadyState starting_state(const Scenario& sc, const Soil& first) {
  const double start_slip = std::min(sc.supervisor.config.conventional_setpoint, full_power_slip(sc.plant, first));
  const SteadyState start = steady_state(sc.plant, first, start_slip);
  if (!start.valid)
    throw std::invalid_argument("the tractor cannot pull the implement on soil '" + sc.schedule.front().soil +
                                "' at the starting slip: kappa m g is below the draft at standstill");
  return start;
}

// The supervisor's state through a run: the runtime's, the sloped planning on top of it,
// its last output and the event the next trace row shows.
struct Supervision {
  runtime::SupervisorState<double, kSimWindowPoints>& state;
  SlopedSetpoint& sloped;
  runtime::SupervisorOutput<double>& last;
  runtime::Event& pending;
};
struct SupervisorTick {
  double time, period;
};

// One supervisor period: set-point updates and failed look-ups go into out.
void supervise(const runtime::Family<double>& family, const runtime::SupervisorConfig<double>& sup_cfg,
               SupervisorTick tick, const runtime::Estimate<double>& est, Supervision sup, RunResult& out) {
  const double t = tick.time;
  const runtime::Measurement<double> m{est.slip, est.kappa, est.rho_e, est.status.first()};
  sup.last = runtime::supervisor_step(family, sup_cfg, sup.state, tick.period, m);
  const SlopedSetpoint::Step sloped_step = sup.sloped.step(family, sup_cfg, sup.state, sup.last, est);
  if (sloped_step.failed != runtime::Status::kOk) out.failures.push_back({t, sloped_step.failed});
  if (sloped_step.own_update)
    out.updates.push_back({t, sup.sloped.setpoint(sup.state.setpoint), est.kappa, est.rho_e, est.slip,
                           sloped_step.index,
                           sup.state.has_curve ? runtime::Trigger::kSoilChange : runtime::Trigger::kFirst});
  if (sup.last.event != runtime::Event::kNone) sup.pending = sup.last.event;
  if (sup.last.event == runtime::Event::kUpdated)
    out.updates.push_back({t, sup.last.setpoint, est.kappa, est.rho_e, est.slip, sup.state.index, sup.last.trigger});
  // The supervisor's failures while the set-point is planned on a curve of its own keep nothing.
  if (sup.last.event == runtime::Event::kUpdateFailed && !sup.sloped.planning_on_own_curve())
    out.failures.push_back({t, sup.last.status});
}

// What the supervisor believes at a phase's end.
void hold_belief(const runtime::SupervisorState<double, kSimWindowPoints>& state, PhaseResult& ph) {
  ph.has_curve = state.has_curve;
  ph.believed = state.params;
  ph.believed_rho_e = state.rho_e_at_update;
  ph.believed_index = state.index;
}

}  // namespace

RunResult run_scenario(const Scenario& sc, const runtime::Family<double>& family, const Progress& progress) {
  const double dt = sc.time_step;
  const long steps = std::lround(sc.duration / dt);
  const runtime::SupervisorConfig<double>& sup_cfg = sc.supervisor.config;
  const bool supervised = sc.supervisor.enabled;
  RunResult out;
  std::vector<Window> windows = start_phases(sc, out);
  const auto soil_index = [&](const std::string& name) {
    return static_cast<int>(std::find(out.soil_names.begin(), out.soil_names.end(), name) - out.soil_names.begin());
  };

  const Soil first = first_soil(sc);
  const SteadyState start = starting_state(sc, first);

  Plant plant(sc.plant, {first, first, 0.0}, start);
  Sensors sensors(sc.sensors, dt, sc.seed);
  ScenarioEstimator estimator(sc);
  if (!estimator.configured()) throw std::invalid_argument("the estimator rejects the scenario's configuration");
  SlipController tcs(sc.slip_controller, sc.plant, start.torque);
  runtime::SupervisorState<double, kSimWindowPoints> state = runtime::supervisor_start<kSimWindowPoints>(sup_cfg);
  SlopedSetpoint sloped(sc);
  const long sup_every = std::max(1L, std::lround(sc.supervisor.period / dt));
  const long trace_every = std::max(1L, std::lround(sc.trace_interval / dt));
  const long progress_every = std::max(1L, steps / kProgressCalls);

  runtime::SupervisorOutput<double> last{state.setpoint, state.phase, runtime::Event::kNone, runtime::Status::kOk,
                                         runtime::Trigger::kNone};
  runtime::Event pending = runtime::Event::kNone;
  for (long n = 0; n < steps; ++n) {
    const double t = static_cast<double>(n) * dt;
    int phase = 0;
    SoilBlend here = soil_at(sc, t, phase);
    if (sc.field.enabled()) here.from.cone_index = here.to.cone_index = sc.field.at(plant.distance());
    plant.set_soil(here);
    const runtime::EstimatorInput<double> y = sensors.sample(plant);
    const runtime::Estimate<double> est = estimator.update(y);
    if (supervised && n % sup_every == 0)
      supervise(family, sup_cfg, {t, static_cast<double>(sup_every) * dt}, est, {state, sloped, last, pending}, out);
    const double setpoint = supervised ? sloped.setpoint(state.setpoint) : sup_cfg.conventional_setpoint;
    const DriveCommand applied = plant.limit_commands(tcs.command(setpoint, y));
    tcs.applied(applied.torque, dt);
    if (n % trace_every == 0) {
      const int soil = soil_index(sc.schedule[static_cast<std::size_t>(phase)].soil);
      const runtime::Phase shown = supervised ? state.phase : runtime::Phase::kCollecting;
      out.trace.push_back(trace_row(plant, {t, soil, setpoint, y, est, shown, pending, last.status, applied.power_limited}));
      pending = runtime::Event::kNone;
    }
    windows[static_cast<std::size_t>(phase)].add(t, plant, setpoint, applied.power_limited);
    PhaseResult& ph = out.phases[static_cast<std::size_t>(phase)];
    if (applied.power_limited) ph.power_limited_s += dt;
    if (t + dt >= ph.end - 0.5 * dt) hold_belief(state, ph);  // the phase's last step
    plant.step(dt, applied);
    if (progress && (n + 1) % progress_every == 0) progress(plant.time(), sc.duration);
  }
  analyse_phases(sc, family, windows, out);
  out.energy = plant.energy();
  out.steps = steps;
  return out;
}

Study run_study(const Scenario& sc, const runtime::Calibration<double>& firmware, const Progress& progress) {
  Study study;
  study.scenario = sc;
  study.calibration = scenario_calibration(sc, &firmware);
  const runtime::Family<double> family = runtime::Family<double>::make(study.calibration);
  if (!family.ok())
    throw calib::CalibrationError(std::string("the scenario's curve family: ") +
                                  runtime::status_message(family.status()));
  const runtime::Family<double> generated = runtime::Family<double>::make(firmware);
  study.run = run_scenario(sc, family, progress);

  const runtime::SupervisorConfig<double>& cfg = sc.supervisor.config;
  const auto fixed_run = [&](const std::string& soil, double setpoint) {
    Scenario ref = sc;
    ref.schedule = {SoilChange{0.0, soil, 0.0}};
    ref.duration = sc.report.reference_duration;
    ref.supervisor.enabled = false;
    ref.supervisor.config.conventional_setpoint = setpoint;
    try {
      return run_scenario(ref, family).phases.front().settled;
    } catch (const std::invalid_argument& e) {  // the tractor cannot pull the implement at this slip
      OperatingPoint none;
      none.missing = e.what();
      return none;
    }
  };
  const char* const controls[3] = {"conventional", "optimal", "full_power"};
  for (const std::string& name : study.run.soil_names) {
    SoilReport rep;
    rep.name = name;
    const Soil& soil = sc.soils.at(name);
    rep.conventional = fixed_run(name, cfg.conventional_setpoint);
    rep.model_full_power_slip = full_power_slip(sc.plant, soil);
    rep.full_power = fixed_run(name, rep.model_full_power_slip);
    for (const PhaseResult& ph : study.run.phases) {
      if (ph.soil != name) continue;
      rep.optimal = ph.settled;
      rep.update_delay = ph.update_delay;
      rep.has_curve = ph.has_curve;
      rep.nrmse_kappa = ph.nrmse_kappa;
      rep.nrmse_kappa_prime = ph.nrmse_kappa_prime;
      rep.power_limited_s = ph.power_limited_s;
      break;
    }
    rep.least_pulling_slip = least_pulling_slip(sc.plant, soil);
    rep.stalls = rep.optimal.missing.empty() && !(rep.optimal.setpoint >= rep.least_pulling_slip);
    rep.no_reference = paper_reference_mismatch(sc, name);
    for (int c = 0; c < 3 && rep.no_reference.empty(); ++c) {
      for (const PublishedRow& r : published_rows())
        if (r.soil == name && r.control == controls[c]) rep.published[c] = r;
    }
    const Truth truth{sc.plant, soil};
    const double opt = true_optimum(truth, cfg, family.slip_max());
    rep.true_optimum = opt;
    rep.nrmse_floor = nrmse_floor_against(family, truth, 50);
    const runtime::OperatingPoint<double> point{opt, truth.kappa(opt), truth.rho_e(opt)};
    rep.scenario_family_lookup = runtime::lookup_curve(family, point).status;
    rep.generated_family_lookup = runtime::lookup_curve(generated, point).status;
    study.soils.push_back(rep);
  }

  // The same scenario with each estimator and identification, for the comparison table.
  for (const EstimatorMethod method : {EstimatorMethod::kButterworth, EstimatorMethod::kKalman}) {
    for (const runtime::Identification mode :
         {runtime::Identification::kSinglePoint, runtime::Identification::kWindow}) {
      Scenario variant = sc;
      variant.estimator.method = method;
      variant.supervisor.config.identification = mode;
      const bool same = mode == cfg.identification && method == sc.estimator.method;
      const RunResult run = same ? study.run : run_scenario(variant, family);
      for (const PhaseResult& ph : run.phases) study.identification.push_back({method, mode, ph});
    }
  }
  return study;
}

}  // namespace traction::sim
