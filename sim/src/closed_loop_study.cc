#include "traction/sim/closed_loop_study.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "traction/calib/brixius.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint_slope.hpp"
#include "traction/sim/simulation.hpp"
#include "traction/sim/traction_model.hpp"

namespace traction::sim {

namespace {

constexpr double kTraceInterval = 1.0;  // s: the study reads no trace
constexpr double kBoundTolerance = 1e-3;

StudyPoint point_at(const PlantParams& p, const Soil& soil, double slip, double sigma) {
  const SteadyState ss = steady_state(p, soil, slip);
  StudyPoint out;
  out.slip = slip;
  if (!ss.valid) return out;
  out.objective = plant_objective(ss, sigma);
  out.p_tr_kw = ss.p_tr / 1e3;
  out.productivity_ha_h = ss.productivity_ha_h;
  out.valid = true;
  return out;
}

}  // namespace

Soil study_soil(const Scenario& base, const runtime::Family<double>& family, const StudyCase& c, double cone_index) {
  Soil s;
  s.cone_index = cone_index;
  // The draft's soil factor F_i is the texture's (the base scenario's first soil).
  s.draft_factor = base.soils.at(base.schedule.front().soil).draft_factor;
  s.track = c.track;
  if (c.plant != TractionModel::kFamily) return s;
  // The mean wheel at the static load (no draft).
  const AxleLoads l = wheel_loads(base.plant, 0.0, 0.0);
  double load = 0.0, radius = 0.0;
  for (int j = 0; j < kWheels; ++j) load += l.load[j] / kWheels, radius += l.radius[j] / kWheels;
  const runtime::TyreParams<double>& t = base.plant.tyre.tyre;
  const double bn = brixius_mobility(cone_index, t.width, 2.0 * t.r0, base.plant.tyre.section_height, t.r0 - radius, load);
  // The family's curve through the built-in table's curve of that B_n (NT + 1/B_n) at 10 %.
  constexpr double kAt = 0.10;
  const runtime::LookupResult<double> found =
      runtime::lookup_curve(family, runtime::OperatingPoint<double>{kAt, calib::brixius_net_traction(bn, kAt), 1.0 / bn});
  const double k = found.upd_con() ? found.index
                   : found.status == runtime::Status::kBelowFamily ? 1.0
                                                                   : static_cast<double>(family.size());
  s.q = family.params_at(k);
  s.rho_e = 1.0 / bn;
  return s;
}

runtime::Calibration<double> model_calibration(TractionModel m) {
  constexpr int kPoints = 50;
  if (m == TractionModel::kFamily) throw std::invalid_argument("the family plant has no curves of its own");
  const bool wl = m == TractionModel::kWismerLuth;
  calib::CurveSet set;
  set.file = wl ? "Wismer-Luth curves" : "Brixius curves as measured";
  const auto add = [&](const std::string& label, const auto& kappa_prime) {
    calib::ReferenceCurve c;
    c.label = label;
    for (int j = 0; j < kPoints; ++j) {
      const double s = calib::reference_slip(j, kPoints);
      c.slip.push_back(s);
      c.kappa_prime.push_back(kappa_prime(s));
    }
    set.curves.push_back(std::move(c));
  };
  if (wl) {
    for (const double cn : kWismerLuthNumerics)
      add(fmt::format("Cn={}", cn), [&](double s) { return wismer_luth_gross_traction(cn, s); });
  } else {
    for (const double bn : kBrixiusMobilities)
      add(fmt::format("Bn={}", bn), [&](double s) {
        return calib::brixius_gross_traction(bn, s) - calib::brixius_gross_traction(bn, 0.0);
      });
  }
  const calib::CalibrationResult r = calib::calibrate(set);
  if (!r.ok) throw calib::CalibrationError(set.file + " give no valid family: " + r.refusal);
  return r.calibration;
}

namespace {

// The family at the plant's optimum: row.inside and row.ideal_setpoint (see StudyRow).
void judge_family(const Scenario& sc, const runtime::Family<double>& family, const Soil& soil, double sigma,
                  double optimum, StudyRow& row) {
  const double s1 = family.slip_max();
  const runtime::OperatingPoint<double> seen{optimum, plant_kappa(sc.plant, soil, optimum),
                                             plant_rho_e(sc.plant, soil, optimum)};
  // With supervisor.rho_e_slope the true local slope of rho_e (central difference), and
  // the look-up with the rho_e the family's curves are shifted by (lookup_point).
  constexpr double kH = 1e-4;
  const runtime::RhoESlope<double> line{
      optimum, seen.rho_e,
      (plant_rho_e(sc.plant, soil, optimum + kH) - plant_rho_e(sc.plant, soil, optimum - kH)) / (2.0 * kH), true};
  const runtime::RhoEGrowth growth =
      sc.supervisor.rho_e_slope_in_curves ? runtime::RhoEGrowth::kInCurves : runtime::RhoEGrowth::kInRhoE;
  const runtime::LookupResult<double> ideal = runtime::lookup_curve(
      family, sc.supervisor.rho_e_slope ? runtime::lookup_point(seen.slip, seen.kappa, line, growth) : seen);
  // And where the supervisor looks up first, before any slope is known: what 10 % slip
  // control reaches, with rho_e as measured there; with rho_e(s) in the curves'
  // convention a failure above the family there is looked up again with the line's rho_e
  // at s = 0 once the probe has measured its slope (the true local one here), where the
  // engine's power lets the probe move the slip by twice rho_e_slope_min_sd.
  const double s10 = row.conventional.slip;
  const runtime::OperatingPoint<double> seen10{s10, plant_kappa(sc.plant, soil, s10), plant_rho_e(sc.plant, soil, s10)};
  const runtime::LookupResult<double> first = runtime::lookup_curve(family, seen10);
  const runtime::RhoESlope<double> line10{
      s10, seen10.rho_e, (plant_rho_e(sc.plant, soil, s10 + kH) - plant_rho_e(sc.plant, soil, s10 - kH)) / (2.0 * kH),
      true};
  const bool probed = sc.supervisor.rho_e_slope && growth == runtime::RhoEGrowth::kInCurves &&
                      first.status == runtime::Status::kAboveFamily &&
                      std::min(s10 + sc.supervisor.rho_e_probe_step, full_power_slip(sc.plant, soil)) - s10 >=
                          2.0 * sc.supervisor.rho_e_slope_min_sd;
  const bool inside10 =
      first.upd_con() ||
      (probed &&
       runtime::lookup_curve(family, runtime::lookup_point(seen10.slip, seen10.kappa, line10, growth)).upd_con());
  row.inside = ideal.upd_con() && inside10;
  if (ideal.upd_con()) {
    const runtime::SetpointInput<double> in{ideal.params, seen.rho_e, sc.supervisor.config.rho_i, sigma, s1};
    const runtime::SetpointResult<double> sp = sc.supervisor.rho_e_slope
                                                   ? runtime::optimal_setpoint_sloped(in, line, {}, growth)
                                                   : runtime::optimal_setpoint(in);
    if (sp.status == runtime::Status::kOk) row.ideal_setpoint = sp.setpoint;
  }
}

// The case's runs (on its soil from the start, from the start soil onto it, and at 10 %
// slip with the supervisor off) into row; a run that cannot start is absent.
void read_runs(const Scenario& sc, const runtime::Family<double>& family, double sigma, StudyRow& row) {
  const Soil& soil = sc.soils.at("case");
  const double s1 = family.slip_max();
  const auto attempt = [&](const Scenario& x) -> std::optional<RunResult> {
    try {
      return run_scenario(x, family);
    } catch (const std::invalid_argument&) {
      return std::nullopt;
    }
  };
  Scenario on_soil = sc;
  on_soil.soils = {{"case", soil}};
  on_soil.schedule = {SoilChange{0.0, "case", 0.0}};
  on_soil.duration = kSettleTime;
  const std::optional<RunResult> still = attempt(on_soil);
  const std::optional<RunResult> change = attempt(sc);
  Scenario fixed = on_soil;
  fixed.supervisor.enabled = false;
  if (const std::optional<RunResult> ten = attempt(fixed)) {
    row.conventional_run = ten->phases.back().settled;
    row.has_conventional_run = true;
  }
  if (change) row.replan_s = change->phases.back().update_delay;
  const std::optional<RunResult>& used = still ? still : change;
  if (!used) return;
  row.ran = true;
  row.from_change_run = !still;
  const PhaseResult& ph = used->phases.back();
  row.setpoint = ph.settled.setpoint;
  row.slip = ph.settled.slip;
  row.reached_run = ph.settled;
  double last_failure = 0.0;
  for (const FailedUpdate& f : used->failures)
    if (f.time > ph.begin || (still && f.time >= ph.begin)) {
      ++row.failed_updates;
      row.failure = f.status;
      last_failure = f.time;
    }
  for (const SetpointUpdate& u : used->updates)
    if (row.failed_updates > 0 && u.time > last_failure) row.replanned_after_failures = true;
  row.setpoint_at_bound = row.setpoint >= s1 - kBoundTolerance;
  row.at_setpoint = point_at(sc.plant, soil, row.setpoint, sigma);
}

}  // namespace

StudyRow run_study_case(const Scenario& base, const runtime::Family<double>& family, const StudyCase& c) {
  StudyRow row;
  row.c = c;
  Scenario sc = base;
  sc.name = fmt::format("study {} CI {:.0f} kPa sigma {} {}", traction_model_name(c.plant), c.cone_index / 1e3,
                        c.sigma, c.calibration);
  sc.plant.traction = c.plant;
  sc.supervisor.enabled = true;
  sc.supervisor.config.sigma = c.sigma;
  sc.supervisor.config.conventional_setpoint = kConventionalSlip;
  sc.family.source = FamilySource::kSubparameters;
  StudyCase start = c;
  if (c.plant == TractionModel::kJanosiHanamoto)
    start.track = c.track_soil == "wet_clay" ? kTrackLoam : kTrackWetClay;
  sc.soils = {{"start", study_soil(base, family, start, c.cone_index < kSoftFirmSplit ? kStartFirm : kStartSoft)},
              {"case", study_soil(base, family, c, c.cone_index)}};
  sc.schedule = {SoilChange{0.0, "start", 0.0}, SoilChange{kChangeTime, "case", 0.0}};
  sc.duration = kChangeTime + kSettleTime;
  sc.trace_interval = kTraceInterval;

  const Soil& soil = sc.soils.at("case");
  const double s1 = family.slip_max();
  const PlantOptimum opt = plant_optimum(sc.plant, soil, c.sigma, s1);
  row.optimum = point_at(sc.plant, soil, opt.slip, c.sigma);
  row.optimum_beyond_power_limit = opt.beyond_power_limit;
  row.optimum_at_stall_limit = opt.at_stall_limit;
  // What 10 % slip control reaches: 10 %, or the full-power slip where that is lower.
  row.conventional = point_at(sc.plant, soil, std::min(kConventionalSlip, full_power_slip(sc.plant, soil)), c.sigma);
  judge_family(sc, family, soil, c.sigma, opt.slip, row);
  read_runs(sc, family, c.sigma, row);
  return row;
}

std::vector<StretchResult> field_stretches(const Scenario& sc, const RunResult& run) {
  std::vector<StretchResult> out;
  const auto& pts = sc.field.profile;
  if (pts.empty()) return out;
  const auto add = [&](double begin, double end, double ci) {
    StretchResult st;
    st.begin = begin;
    st.end = end;
    st.cone_index = ci;
    out.push_back(st);
  };
  if (pts.front().first > 0.0) add(0.0, pts.front().first, pts.front().second);
  for (std::size_t i = 0; i + 1 < pts.size(); ++i)
    if (pts[i + 1].second == pts[i].second && pts[i + 1].first > pts[i].first)
      add(pts[i].first, pts[i + 1].first, pts[i].second);
  add(pts.back().first, INFINITY, pts.back().second);

  Soil soil = sc.soils.at(sc.schedule.front().soil);
  for (StretchResult& st : out) {
    bool seen = false;
    for (const TraceRow& r : run.trace) {
      if (r.distance < st.begin || r.distance >= st.end) continue;
      if (!seen) st.enter = r.time;
      st.leave = r.time;
      seen = true;
    }
    if (!seen) continue;
    long n = 0;
    for (const TraceRow& r : run.trace) {
      if (r.distance < st.begin || r.distance >= st.end || r.time < st.leave - sc.report.settle_window) continue;
      st.setpoint += r.setpoint;
      st.slip += r.vehicle_slip;
      ++n;
    }
    st.setpoint /= static_cast<double>(n);
    st.slip /= static_cast<double>(n);
    st.settled = st.leave - st.enter >= kStretchSettle;
    soil.cone_index = st.cone_index;
    st.optimum = plant_optimum(sc.plant, soil, sc.supervisor.config.sigma);
  }
  return out;
}

namespace {
// The cone index in kPa, or the track soil's name.
std::string soil_label(const StudyCase& c) {
  return c.plant == TractionModel::kJanosiHanamoto ? c.track_soil : fmt::format("{:.0f}", c.cone_index / 1e3);
}
}  // namespace

std::string study_table(const std::vector<StudyRow>& rows) {
  std::string s = fmt::format("{:<12} {:>6} {:>5} {:<12} {:>7} {:>6} {:>6} {:>6} {:>6} {:>7} {:>7} {:>8} {:>8} {:>5}  {}\n",
                              "plant", "CI kPa", "sigma", "calibration", "family", "opt %", "ideal", "set-pt", "error",
                              "J loss", "replan", "P_tr +%", "prod +%", "fails", "note");
  for (const StudyRow& r : rows) {
    if (!r.ran) {
      s += fmt::format("{:<12} {:>6} {:>5.2f} {:<12}  not run: the tractor cannot pull the implement at 10 % slip\n",
                       traction_model_name(r.c.plant), soil_label(r.c), r.c.sigma, r.c.calibration);
      continue;
    }
    const bool gains = r.has_gains();
    const auto gain = [&](double g) { return gains ? fmt::format("{:+.1f}", 100.0 * g) : std::string("-"); };
    std::string note;
    if (r.optimum_beyond_power_limit) note += "optimum beyond the full-power slip; ";
    if (r.optimum_at_stall_limit) note += "optimum at the least slip that moves the implement; ";
    if (!r.at_setpoint.valid) note += "no steady state at the set-point (the tractor stalls); ";
    if (r.setpoint_at_bound) note += "SET-POINT AT s1; ";
    if (!r.inside) note += "outside the family (at the optimum or at 10 % slip); ";
    if (r.failed_updates > 0)
      note += fmt::format("UPD_CON = 0 ({} look-ups, {}), {}; ", r.failed_updates, runtime::status_name(r.failure),
                          r.replanned_after_failures ? "then a new set-point" : "set-point kept");
    if (!r.replan_s) note += "no re-plan after the change; ";
    if (!r.conventional.valid) note += "no steady state at 10 % slip; ";
    if (r.from_change_run) note += "set-point from the change run; ";
    s += fmt::format("{:<12} {:>6} {:>5.2f} {:<12} {:>7} {:>6.2f} {:>6} {:>6.2f} {:>+6.2f} {:>7} {:>7} {:>8} {:>8} {:>5}  {}\n",
                     traction_model_name(r.c.plant), soil_label(r.c), r.c.sigma, r.c.calibration,
                     r.inside ? "inside" : "outside", 100.0 * r.optimum.slip,
                     r.ideal_setpoint ? fmt::format("{:.2f}", 100.0 * *r.ideal_setpoint) : std::string("-"),
                     100.0 * r.setpoint,
                     100.0 * r.setpoint_error(),
                     r.at_setpoint.valid ? fmt::format("{:.2f}%", 100.0 * r.objective_loss()) : std::string("-"),
                     r.replan_s ? fmt::format("{:.2f} s", *r.replan_s) : std::string("-"), gain(r.p_tr_gain()),
                     gain(r.productivity_gain()), r.failed_updates, note);
  }
  return s;
}

std::string study_csv(const std::vector<StudyRow>& rows) {
  // Empty cells where a figure has no steady state to stand on.
  const auto cell = [](bool ok, double x) { return ok ? fmt::format("{}", x) : std::string(); };
  std::string s =
      "plant,cone_index_kpa,sigma,calibration,ran,inside,optimum_slip,ideal_setpoint,setpoint,slip,setpoint_error,"
      "objective_loss,replan_s,p_tr_gain,productivity_gain,failed_updates,setpoint_at_bound,"
      "optimum_beyond_power_limit,optimum_at_stall_limit,from_change_run,stalls,track_soil\n";
  for (const StudyRow& r : rows) {
    const bool gains = r.has_gains();
    s += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", traction_model_name(r.c.plant),
                     r.c.cone_index / 1e3, r.c.sigma, r.c.calibration, r.ran ? 1 : 0, r.inside ? 1 : 0, r.optimum.slip,
                     r.ideal_setpoint ? fmt::format("{}", *r.ideal_setpoint) : "", r.setpoint, r.slip,
                     r.setpoint_error(), cell(r.at_setpoint.valid, r.objective_loss()),
                     r.replan_s ? fmt::format("{}", *r.replan_s) : "", cell(gains, r.p_tr_gain()),
                     cell(gains, r.productivity_gain()), r.failed_updates, r.setpoint_at_bound ? 1 : 0,
                     r.optimum_beyond_power_limit ? 1 : 0, r.optimum_at_stall_limit ? 1 : 0,
                     r.from_change_run ? 1 : 0, r.ran && !r.at_setpoint.valid ? 1 : 0, r.c.track_soil);
  }
  return s;
}

}  // namespace traction::sim
