#include "traction/sim/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "traction/io/atomic_file.hpp"
#include "traction/io/plot.hpp"
#include "traction/io/provenance.hpp"
#include "traction/runtime/setpoint.hpp"

namespace traction::sim {

namespace {

using nlohmann::json;
const char* const kControls[3] = {"conventional", "optimal", "full_power"};

// A window without steps (OperatingPoint::missing) has no figures: null, with the reason.
json row_json(const OperatingPoint& op) {
  if (!op.missing.empty())
    return {{"s", nullptr},          {"kappa", nullptr},       {"eta_t", nullptr},
            {"p_tr_kw", nullptr},    {"p_loss_kw", nullptr},   {"productivity_ha_h", nullptr},
            {"setpoint", nullptr},   {"p_drive_kw", nullptr},  {"speed", nullptr},
            {"missing", op.missing}};
  return {{"s", op.slip},           {"kappa", op.kappa},         {"eta_t", op.eta_t},
          {"p_tr_kw", op.p_tr_kw},  {"p_loss_kw", op.p_loss_kw}, {"productivity_ha_h", op.productivity_ha_h},
          {"setpoint", op.setpoint}, {"p_drive_kw", op.p_drive_kw}, {"speed", op.speed}};
}
json row_json(const PublishedRow& r) {
  return {{"s", r.slip},          {"kappa", r.kappa},         {"eta_t", r.eta_t},
          {"p_tr_kw", r.p_tr_kw}, {"p_loss_kw", r.p_loss_kw}, {"productivity_ha_h", r.productivity_ha_h}};
}
json delta_json(const OperatingPoint& op, const PublishedRow& r) {
  if (!op.missing.empty()) return nullptr;
  return {{"s", op.slip - r.slip},
          {"kappa", op.kappa - r.kappa},
          {"eta_t", op.eta_t - r.eta_t},
          {"p_tr_kw", op.p_tr_kw - r.p_tr_kw},
          {"p_loss_kw", op.p_loss_kw - r.p_loss_kw},
          {"productivity_ha_h", op.productivity_ha_h - r.productivity_ha_h}};
}
const OperatingPoint& row_of(const SoilReport& s, int c) {
  return c == 0 ? s.conventional : c == 1 ? s.optimal : s.full_power;
}
json optional_json(const std::optional<double>& x) { return x ? json(*x) : json(); }

// The set-point of the scenario run is beyond what the engine gives on this soil: the
// settled window spent most of its time at the power limit, the set-point above the
// soil's full-power slip (plant.hpp), so the slip stays below it by the engine's limit,
// not by a control error.
bool setpoint_beyond_power(const SoilReport& r) {
  return r.optimal.power_limited_share > 0.5 && r.optimal.setpoint > r.model_full_power_slip;
}

}  // namespace

std::string trace_csv(const RunResult& run, const io::Provenance& made_by) {
  std::string s = io::provenance_comment(made_by) +
      "t,soil,v,v_measured,omega_rl,omega_rr,omega_fl,omega_fr,slip_rl,slip_rr,slip_fl,slip_fr,"
      "slip,slip_estimated,setpoint,torque_rl,torque_rr,torque_fl,torque_fr,torque_rear,torque_front,"
      "load_rl,load_rr,load_fl,load_fr,kappa,kappa_estimated,rho_e,rho_e_estimated,estimate_valid,"
      "draft,p_drive_kw,p_tr_kw,supervisor_phase,supervisor_event,supervisor_status,power_limited\n";
  for (const TraceRow& r : run.trace) {
    s += fmt::format("{:.4f},{},{:.6f},{:.6f}", r.time, run.soil_names[static_cast<std::size_t>(r.soil)], r.speed,
                     r.speed_measured);
    for (double w : r.omega) s += fmt::format(",{:.6f}", w);
    for (double x : r.slip) s += fmt::format(",{:.6f}", x);
    s += fmt::format(",{:.6f},{:.6f},{:.6f}", r.vehicle_slip, r.estimated_slip, r.setpoint);
    for (double m : r.torque) s += fmt::format(",{:.2f}", m);
    s += fmt::format(",{:.2f},{:.2f}", 0.5 * (r.torque[0] + r.torque[1]), 0.5 * (r.torque[2] + r.torque[3]));
    for (double f : r.load) s += fmt::format(",{:.1f}", f);
    s += fmt::format(",{:.6f},{:.6f},{:.6f},{:.6f},{},{:.1f},{:.4f},{:.4f},{},{},{},{}\n", r.kappa, r.kappa_estimated,
                     r.rho_e, r.rho_e_estimated, r.estimate_valid ? 1 : 0, r.draft, r.p_drive / 1e3, r.p_tr / 1e3,
                     runtime::phase_name(r.phase), runtime::event_name(r.event), runtime::status_name(r.status),
                     r.power_limited ? 1 : 0);
  }
  return s;
}

namespace {

// One soil's entry of summary.json: the three controls beside the published rows, the
// power limit, the set-point delay, the online NRMSE and the soil's curve.
json soil_summary_json(const Scenario& sc, const SoilReport& s) {
  json e;
  for (int c = 0; c < 3; ++c) {
    e[kControls[c]] = row_json(row_of(s, c));
    if (s.published[c]) {
      e["published"][kControls[c]] = row_json(*s.published[c]);
      e["delta"][kControls[c]] = delta_json(row_of(s, c), *s.published[c]);
    }
  }
  e["published_reference"] = s.no_reference.empty() ? json("Osinenko et al. 2015 (sim/data/published_soils.csv)")
                                                    : json("none: " + s.no_reference);
  e["power_limit"] = {{"limited_s", s.power_limited_s},
                      {"settled_share", s.optimal.power_limited_share},
                      {"full_power_slip", s.model_full_power_slip},
                      {"setpoint_beyond_power", setpoint_beyond_power(s)}};
  e["setpoint_delay_s"] = optional_json(s.update_delay);
  e["online_nrmse"] = {{"kappa", s.has_curve ? json(s.nrmse_kappa) : json()},
                       {"kappa_prime", s.has_curve ? json(s.nrmse_kappa_prime) : json()},
                       {"paper_bound", 0.013},
                       {"family_floor", s.nrmse_floor}};
  e["true_optimum"] = s.true_optimum;
  e["model_full_power_slip"] = s.model_full_power_slip;
  e["stalls"] = s.stalls;  // the supervised set-point lies below the least slip that pulls the implement
  e["least_pulling_slip"] = std::isnan(s.least_pulling_slip) ? json() : json(s.least_pulling_slip);
  e["lookup_at_true_optimum"] = {{"scenario_family", runtime::status_name(s.scenario_family_lookup)},
                                 {"generated_family", runtime::status_name(s.generated_family_lookup)}};
  const Soil& soil = sc.soils.at(s.name);
  json q;
  for (int i = 0; i < runtime::kParamCount; ++i) q[runtime::kParamNames[i]] = soil.q[i];
  e["curve"] = {{"params", q}, {"rho_e", soil.rho_e}, {"draft_factor", soil.draft_factor}};
  return e;
}

}  // namespace

json summary_json(const Study& study, const io::Provenance& made_by) {
  const Scenario& sc = study.scenario;
  json j;
  j["scenario"] = sc.name;
  j["provenance"] = io::provenance_json(made_by, sc.file.empty() ? std::vector<std::string>{} : std::vector<std::string>{sc.file});
  j["provenance"]["seed"] = sc.seed;
  j["setpoint_updates"] = json::array();
  for (const SetpointUpdate& u : study.run.updates)
    j["setpoint_updates"].push_back({{"t", u.time}, {"setpoint", u.setpoint}, {"kappa", u.kappa},
                                     {"rho_e", u.rho_e}, {"slip", u.slip}, {"index", u.index},
                                     {"trigger", runtime::trigger_name(u.trigger)}});
  j["failed_updates"] = json::array();
  for (const FailedUpdate& f : study.run.failures)
    j["failed_updates"].push_back({{"t", f.time}, {"status", runtime::status_name(f.status)}});
  for (const SoilReport& s : study.soils) j["soils"][s.name] = soil_summary_json(sc, s);
  json sub;
  for (int i = 0; i < runtime::kParamCount; ++i)
    sub[runtime::kParamNames[i]] = {study.calibration.sub[i][0], study.calibration.sub[i][1],
                                    study.calibration.sub[i][2]};
  j["family"] = {{"source", scenario_json(sc)["family"]["source"]},
                 {"n", study.calibration.n},
                 {"s1", study.calibration.s1},
                 {"subparameters", sub}};
  j["identification_comparison"] = json::array();
  for (const IdentificationRow& row : study.identification) {
    const PhaseResult& ph = row.phase;
    const bool settled = ph.settled.missing.empty();
    j["identification_comparison"].push_back(
        {{"estimator", estimator_method_name(row.estimator)},
         {"identification", runtime::identification_name(row.identification)},
         {"soil", ph.soil},
         {"begin", ph.begin},
         {"online_nrmse_kappa", ph.has_curve ? json(ph.nrmse_kappa) : json()},
         {"setpoint", settled ? json(ph.settled.setpoint) : json()},
         {"true_optimum", ph.true_optimum},
         {"setpoint_error", settled ? json(ph.settled.setpoint - ph.true_optimum) : json()},
         {"setpoint_delay_s", optional_json(ph.update_delay)},
         {"ideal_setpoint", optional_json(ph.ideal_setpoint)},
         {"ideal_nrmse_kappa", optional_json(ph.ideal_nrmse)},
         {"replans", ph.replans}});
    if (!settled) j["identification_comparison"].back()["missing"] = ph.settled.missing;
  }
  const PowerFlow& e = study.run.energy;
  j["energy_mj"] = {{"drive", e.drive / 1e6},
                    {"traction", e.traction / 1e6},
                    {"slip_loss", e.slip_loss / 1e6},
                    {"tyre_rolling_loss", e.tyre_rolling_loss / 1e6},
                    {"soil_rolling_loss", e.soil_rolling_loss / 1e6},
                    {"kinetic_change", e.kinetic / 1e6},
                    {"balance_residual", (e.drive - e.traction - e.losses() - e.kinetic) / 1e6}};
  j["steps"] = study.run.steps;
  return j;
}

std::string stall_warnings(const Study& study) {
  std::string s;
  for (const SoilReport& r : study.soils) {
    if (!r.stalls) continue;
    s += std::isnan(r.least_pulling_slip)
             ? fmt::format("soil {:<3}: THE TRACTOR STALLS: it pulls the implement at no slip on this soil\n", r.name)
             : fmt::format("soil {:<3}: THE TRACTOR STALLS: the set-point {:.2f} % lies below {:.2f} %, the least slip "
                           "at which it pulls the implement on this soil; the supervised figures are a stalling "
                           "tractor's\n",
                           r.name, 100.0 * r.optimal.setpoint, 100.0 * r.least_pulling_slip);
  }
  return s;
}

namespace {

// The simulated rows beside the published ones, and which soils have a reference.
std::string published_cells(const Study& study) {
  std::string s = fmt::format("{:<4} {:<13} {:>16} {:>16} {:>14} {:>16} {:>16} {:>16}\n", "soil", "control",
                              "s %", "kappa", "eta_t %", "P_tr kW", "P_loss kW", "ha/h");
  const auto cell = [](double sim, const std::optional<PublishedRow>& pub, double PublishedRow::*field,
                       double scale, int digits) {
    if (!pub) return fmt::format("{:>16.{}f}", sim * scale, digits);
    const double p = (*pub).*field;
    return fmt::format("{:>7.{}f}/{:<.{}f}{:+.{}f}", sim * scale, digits, p * scale, digits, (sim - p) * scale,
                       digits);
  };
  for (const SoilReport& r : study.soils) {
    for (int c = 0; c < 3; ++c) {
      const OperatingPoint& op = row_of(r, c);
      const std::optional<PublishedRow>& pub = r.published[c];
      if (!op.missing.empty()) {
        s += fmt::format("{:<4} {:<13} no figures: {}\n", r.name, kControls[c], op.missing);
        continue;
      }
      s += fmt::format("{:<4} {:<13} {} {} {} {} {} {}\n", r.name, kControls[c],
                       cell(op.slip, pub, &PublishedRow::slip, 100.0, 1), cell(op.kappa, pub, &PublishedRow::kappa, 1.0, 3),
                       cell(op.eta_t, pub, &PublishedRow::eta_t, 100.0, 1),
                       cell(op.p_tr_kw, pub, &PublishedRow::p_tr_kw, 1.0, 1),
                       cell(op.p_loss_kw, pub, &PublishedRow::p_loss_kw, 1.0, 1),
                       cell(op.productivity_ha_h, pub, &PublishedRow::productivity_ha_h, 1.0, 2));
    }
  }
  for (const SoilReport& r : study.soils) {
    if (r.no_reference.empty())
      s += fmt::format("soil {:<3}: cells simulated/published (the paper's rows), then the difference\n", r.name);
    else
      s += fmt::format("soil {:<3}: no published reference ({}); the cells are the simulation's alone\n", r.name,
                       r.no_reference);
  }
  return s;
}

// The time at the power limit per soil, and whether the set-point was beyond it.
std::string power_limit_lines(const Study& study) {
  std::string s;
  const double kw = study.scenario.plant.drive.power_limit / 1e3;
  for (const SoilReport& r : study.soils) {
    if (r.power_limited_s <= 0.0) continue;
    s += fmt::format("soil {:<3}: the drive train was at its {:g} kW power limit for {:.2f} s", r.name, kw,
                     r.power_limited_s);
    s += setpoint_beyond_power(r)
             ? fmt::format("; the set-point {:.2f} % is beyond what the engine gives on this soil (full-power slip "
                           "{:.2f} %): the slip settled at {:.2f} %, held there by the power limit, not by a control "
                           "error\n",
                           100.0 * r.optimal.setpoint, 100.0 * r.model_full_power_slip, 100.0 * r.optimal.slip)
             : fmt::format(" (transient: {:.0f} % of the settled window)\n", 100.0 * r.optimal.power_limited_share);
  }
  return s;
}

// Per soil: when the set-point came, the believed curve's NRMSE, the look-ups at the optimum.
std::string replan_lines(const Study& study) {
  std::string s;
  for (const SoilReport& r : study.soils) {
    s += fmt::format("soil {:<3}: new set-point {} after the soil change (first soil: after collection); online NRMSE kappa {} kappa' {} (paper: "
                     "below 1.3 %); optimum of the true curve {:.2f} %; look-up at it: scenario family {}, "
                     "compiled-in family {}\n",
                     r.name, r.update_delay ? fmt::format("{:.2f} s", *r.update_delay) : std::string("never"),
                     r.has_curve ? fmt::format("{:.2f} %", 100.0 * r.nrmse_kappa) : std::string("-"),
                     r.has_curve ? fmt::format("{:.2f} %", 100.0 * r.nrmse_kappa_prime) : std::string("-"),
                     100.0 * r.true_optimum, runtime::status_name(r.scenario_family_lookup),
                     runtime::status_name(r.generated_family_lookup));
  }
  return s;
}

// A soil change the single-point look-up does not see: kappa at the held slip moved by
// less than delta_kappa, so the supervisor plans on with the curve it held before.
std::string not_replanned_lines(const Study& study) {
  std::string s;
  const runtime::SupervisorConfig<double>& sup = study.scenario.supervisor.config;
  if (study.scenario.supervisor.enabled && sup.identification == runtime::Identification::kSinglePoint)
    for (std::size_t i = 1; i < study.run.phases.size(); ++i) {
      const PhaseResult& prev = study.run.phases[i - 1];
      const PhaseResult& ph = study.run.phases[i];
      if (ph.update_delay || ph.soil == prev.soil || !ph.settled.missing.empty() || !prev.settled.missing.empty())
        continue;
      const double moved = std::fabs(ph.settled.kappa - prev.settled.kappa);
      if (moved >= sup.delta_kappa) continue;
      s += fmt::format("soil {:<3}: not re-planned after the change from {}: kappa at the held slip moved by {:.3f}, "
                       "less than delta_kappa {:.3f}, so the single-point look-up kept the curve it held{}; "
                       "\"identification\": \"window\" re-plans on such a change\n",
                       ph.soil, prev.soil, moved, sup.delta_kappa,
                       ph.has_curve ? fmt::format(" (its NRMSE against this soil {:.2f} %, the paper's rule: below 1.3 %)",
                                                  100.0 * ph.nrmse_kappa)
                                    : std::string());
    }
  return s;
}

// Look-ups that failed (UPD_CON = 0): the set-point is kept, which the reader must know.
std::string failed_lookup_lines(const Study& study) {
  std::string s;
  for (const PhaseResult& ph : study.run.phases) {
    int n = 0;
    runtime::Status last = runtime::Status::kOk;
    double last_time = 0.0;
    for (const FailedUpdate& f : study.run.failures)
      if (f.time >= ph.begin && f.time < ph.end) ++n, last = f.status, last_time = f.time;
    if (n == 0) continue;
    const bool recovered = ph.update_delay && ph.begin + *ph.update_delay > last_time;
    s += fmt::format("soil {:<3}: UPD_CON = 0 on {} look-up(s) from {:.2f} s (last: {}, {}); the set-point was kept{}\n",
                     ph.soil, n, ph.begin, runtime::status_name(last), runtime::status_message(last),
                     recovered ? fmt::format(" until a look-up succeeded {:.2f} s after the phase began", *ph.update_delay)
                               : fmt::format(" to the phase's end, {:.2f} %", 100.0 * ph.settled.setpoint));
  }
  return s;
}

}  // namespace

std::string summary_table(const Study& study) {
  return published_cells(study) + power_limit_lines(study) + replan_lines(study) + not_replanned_lines(study) +
         failed_lookup_lines(study) + stall_warnings(study) + identification_table(study);
}

std::string identification_table(const Study& study) {
  const auto pct = [](const std::optional<double>& x) {
    return x ? fmt::format("{:.2f}", 100.0 * *x) : std::string("-");
  };
  std::string s = fmt::format("\n{:<4} {:<11} {:<13} {:>7} {:>7} {:>7} {:>10} {:>7} {:>9} {:>8} {:>8}\n", "soil",
                              "estimator", "curve from", "NRMSE%", "ideal", "floor", "set-pt %", "ideal", "optimum",
                              "delay s", "re-plans");
  for (const IdentificationRow& row : study.identification) {
    const PhaseResult& ph = row.phase;
    double floor = 0.0;
    for (const SoilReport& r : study.soils)
      if (r.name == ph.soil) floor = r.nrmse_floor;
    const std::optional<double> setpoint =
        ph.settled.missing.empty() ? std::optional<double>(ph.settled.setpoint) : std::nullopt;
    s += fmt::format("{:<4} {:<11} {:<13} {:>7} {:>7} {:>7.2f} {:>10} {:>7} {:>9.2f} {:>8} {:>8}\n", ph.soil,
                     estimator_method_name(row.estimator), runtime::identification_name(row.identification),
                     ph.has_curve ? pct(ph.nrmse_kappa) : std::string("-"), pct(ph.ideal_nrmse), 100.0 * floor,
                     pct(setpoint), pct(ph.ideal_setpoint), 100.0 * ph.true_optimum,
                     ph.update_delay ? fmt::format("{:.2f}", *ph.update_delay) : std::string("never"), ph.replans);
  }
  s += "(estimator: butterworth = the paper's low-pass + W(z) chain, kalman = runtime/kalman.hpp; curve from: "
       "single_point = the paper's look-up, window = least squares over the last estimates; NRMSE: "
       "of the believed kappa curve at the phase's end; ideal: with a perfect estimate at the settled slip, the "
       "family's curve through the true point, its NRMSE and optimum; floor: the best NRMSE any curve of the "
       "family reaches, rho_e free; set-pt: settled set-point; optimum: of the true curve; delay: phase start "
       "(first: end of collection) to the first new set-point; re-plans: later updates for a soil change that "
       "was not there)\n";
  return s;
}

namespace {

using io::Figure;
using io::Series;
using io::Style;

std::vector<double> slip_grid(double s1, int n = 101) {
  std::vector<double> s;
  for (int i = 0; i < n; ++i) s.push_back(s1 * i / (n - 1));
  return s;
}

// The soil changes as dotted lines; with `labelled`, each soil's name at the top of its span.
std::string soil_change_arrows(const Scenario& sc, bool labelled = false) {
  std::string extra;
  for (std::size_t i = 1; i < sc.schedule.size(); ++i)
    extra += fmt::format("set arrow from {0},graph 0 to {0},graph 1 nohead dt 3 lc rgb 'gray40'\n", sc.schedule[i].time);
  if (labelled) {
    for (const SoilChange& change : sc.schedule)
      extra += fmt::format("set label \"soil {}\" at {},graph 0.92 left offset 0.5,0 front tc rgb 'gray30'\n",
                           io::plain(change.soil), change.time);
  }
  return extra;
}

// The spans of the trace with the drive train at its power limit, shaded; "" if none.
// Gaps under 0.1 s (sensor noise dithering about the limit) are closed.
std::string power_limited_spans(const std::vector<TraceRow>& trace) {
  constexpr double kGap = 0.1;  // s
  std::string extra;
  for (std::size_t i = 0; i < trace.size(); ++i) {
    if (!trace[i].power_limited) continue;
    const std::size_t begin = i;
    for (std::size_t j = i + 1; j < trace.size() && trace[j].time - trace[i].time <= kGap; ++j)
      if (trace[j].power_limited) i = j;
    extra += fmt::format("set object rect from {},graph 0 to {},graph 1 behind fc rgb '#f4c7c3' fs solid noborder\n",
                         trace[begin].time, trace[i].time);
  }
  return extra;
}

// A column of the trace against time (valid_only: rows with a valid estimate).
template <class Get>
Series trace_series(const std::vector<TraceRow>& trace, Get get, bool valid_only) {
  Series s;
  for (const TraceRow& r : trace) {
    if (valid_only && !r.estimate_valid) continue;
    s.x.push_back(r.time);
    s.y.push_back(get(r));
  }
  return s;
}

Series named(Series s, std::string title, int c, Style st = Style::kLines) {
  s.title = std::move(title);
  s.color = c;
  s.style = st;
  return s;
}

using Written = std::vector<std::filesystem::path>;

void add(Written& written, const Written& more) { written.insert(written.end(), more.begin(), more.end()); }

// Whether any soil has the paper's rows as its reference (paper_reference_mismatch).
bool any_published(const Study& study) {
  return std::any_of(study.soils.begin(), study.soils.end(),
                     [](const SoilReport& r) { return r.no_reference.empty(); });
}

void plot_soils(const Study& study, const std::filesystem::path& dir, const io::Staging& to,
                const io::ImageFormats& formats,
                Written& written) {
  const Scenario& sc = study.scenario;
  const double rho_i = sc.supervisor.config.rho_i;
  const std::vector<double> grid = slip_grid(study.calibration.s1);

  // Fig. 9: the soils' curves, and the published rows on them.
  Figure kappa_fig{any_published(study) ? "Net traction ratio of the soils (lines) and the published rows (points)"
                                        : "Net traction ratio of the soils (no published reference for this scenario)",
                   io::axis::kSlip, io::axis::kKappa};
  Figure eta_fig{"Traction efficiency, eq. (6)", io::axis::kSlip, io::axis::kEtaT};
  int colour = 1;
  for (const SoilReport& r : study.soils) {
    const Soil& soil = sc.soils.at(r.name);
    Series k{"soil " + io::plain(r.name), io::percent(grid), {}, Style::kLines, {}, colour};
    Series e{"soil " + io::plain(r.name), io::percent(grid), {}, Style::kLines, {}, colour};
    for (double s : grid) {
      k.y.push_back(plant_kappa(sc.plant, soil, s));
      if (sc.plant.traction != TractionModel::kFamily) {
        // The tyre-soil plant's own eta_t, only where the tractor moves the implement.
        if (s == grid.front()) e.x.clear();
        const SteadyState ss = steady_state(sc.plant, soil, s);
        if (ss.valid) e.x.push_back(100.0 * s), e.y.push_back(100.0 * ss.eta_t);
      } else {
        e.y.push_back(s > 0.0 ? 100.0 * runtime::traction_efficiency(soil.q, s, soil.rho_e, rho_i) : 0.0);
      }
    }
    Series kp{"", {}, {}, Style::kPoints, {}, colour}, ep{"", {}, {}, Style::kPoints, {}, colour};
    for (const auto& pub : r.published) {
      if (!pub) continue;
      kp.x.push_back(100.0 * pub->slip);
      kp.y.push_back(pub->kappa);
      ep.x.push_back(100.0 * pub->slip);
      ep.y.push_back(100.0 * pub->eta_t);
    }
    kappa_fig.series.push_back(k);
    kappa_fig.series.push_back(kp);
    eta_fig.series.push_back(e);
    eta_fig.series.push_back(ep);
    ++colour;
  }
  eta_fig.extra = "set yrange [0:100]\n";
  add(written, io::render_stack({kappa_fig, eta_fig}, dir / "traction_curves", to, formats));
}

void plot_setpoint_vs_sigma(const Study& study, const std::filesystem::path& dir, const io::Staging& to,
                            const io::ImageFormats& formats,
                            Written& written) {
  const Scenario& sc = study.scenario;
  const double rho_i = sc.supervisor.config.rho_i;
  const double s1 = study.calibration.s1;

  // Fig. 10: optimal slip against the strategy, on the true curves.
  Figure sigma_fig{fmt::format("Optimal slip set-point against σ (true curves); dots: closed loop{} at σ = {}",
                               any_published(study) ? ", circles: paper" : "", sc.supervisor.config.sigma),
                   io::axis::kSigma, io::axis::kSetpoint};
  sigma_fig.legend_outside = true;
  int colour = 1;
  for (const SoilReport& r : study.soils) {
    const Soil& soil = sc.soils.at(r.name);
    Series line{"soil " + io::plain(r.name), {}, {}, Style::kLines, {}, colour};
    for (int i = 0; i <= 40; ++i) {
      const double sigma = i / 40.0;
      if (sc.plant.traction != TractionModel::kFamily) {  // the tyre-soil plant's own optimum
        const PlantOptimum opt = plant_optimum(sc.plant, soil, sigma, s1);
        if (!opt.valid) continue;
        line.x.push_back(sigma);
        line.y.push_back(100.0 * opt.slip);
        continue;
      }
      const runtime::SetpointResult<double> sp =
          runtime::optimal_setpoint(runtime::SetpointInput<double>{soil.q, soil.rho_e, rho_i, sigma, s1});
      if (sp.status != runtime::Status::kOk) continue;
      line.x.push_back(sigma);
      line.y.push_back(100.0 * sp.setpoint);
    }
    sigma_fig.series.push_back(line);
    sigma_fig.series.push_back({"closed loop " + io::plain(r.name), {sc.supervisor.config.sigma}, {100.0 * r.optimal.setpoint},
                                Style::kMarkers, {}, colour});
    if (r.published[1])
      sigma_fig.series.push_back({"paper " + io::plain(r.name), {sc.supervisor.config.sigma}, {100.0 * r.published[1]->slip},
                                  Style::kOpenMarkers, {}, colour});
    ++colour;
  }
  add(written, io::render(sigma_fig, dir / "setpoint_vs_sigma", to, formats));
}

void plot_traces(const Study& study, const std::filesystem::path& dir, const io::Staging& to,
                 const io::ImageFormats& formats,
                 Written& written) {
  const Scenario& sc = study.scenario;

  // Figs. 11 and 12: the closed-loop traces.
  const auto column = [&](auto get, bool valid_only = false) { return trace_series(study.run.trace, get, valid_only); };
  const std::string arrows = soil_change_arrows(sc);
  Figure speed{"Travel speed (dotted: soil changes)", io::axis::kTime, io::axis::kSpeed};
  speed.series = {named(column([](const TraceRow& r) { return r.speed_measured; }), "measured", 2, Style::kDashed),
                  named(column([](const TraceRow& r) { return r.speed; }), "true", 1)};
  Figure slips{"Slip: set-point, vehicle (true, estimated), rear and front wheels", io::axis::kTime, io::axis::kSlip};
  slips.series = {named(column([](const TraceRow& r) { return 100.0 * r.slip[0]; }), "rear left", 3, Style::kDashed),
                  named(column([](const TraceRow& r) { return 100.0 * r.slip[2]; }), "front left", 4, Style::kDashed),
                  named(column([](const TraceRow& r) { return 100.0 * r.estimated_slip; }, true), "estimated", 2),
                  named(column([](const TraceRow& r) { return 100.0 * r.vehicle_slip; }), "vehicle", 1),
                  named(column([](const TraceRow& r) { return 100.0 * r.setpoint; }), "set-point", 7)};
  Figure torque{"Drive torque per wheel (load transfer: rear above front)", io::axis::kTime, io::axis::kTorque};
  torque.series = {named(column([](const TraceRow& r) { return 0.5 * (r.torque[0] + r.torque[1]); }), "rear", 1),
                   named(column([](const TraceRow& r) { return 0.5 * (r.torque[2] + r.torque[3]); }), "front", 2)};
  for (Figure* f : {&speed, &slips, &torque}) f->extra = arrows;
  speed.extra = soil_change_arrows(sc, true);
  for (Figure* f : {&speed, &slips, &torque}) f->legend_outside = true;
  if (const std::string spans = power_limited_spans(study.run.trace); !spans.empty()) {
    slips.title += "; shaded: at the drive train's power limit";
    slips.extra += spans;
  }
  add(written, io::render_stack({speed, slips, torque}, dir / "closed_loop", to, formats));

  Figure rho{"External rolling resistance: estimated and true (dotted: soil changes)", io::axis::kTime,
             io::axis::kRhoE};
  rho.series = {named(column([](const TraceRow& r) { return r.rho_e_estimated; }, true), "estimated", 2),
                named(column([](const TraceRow& r) { return r.rho_e; }), "true", 1)};
  Figure kap{"Net traction ratio: estimated and true", io::axis::kTime, io::axis::kKappa};
  kap.series = {named(column([](const TraceRow& r) { return r.kappa_estimated; }, true), "estimated", 2),
                named(column([](const TraceRow& r) { return r.kappa; }), "true", 1)};
  rho.extra = soil_change_arrows(sc, true);
  kap.extra = arrows;
  rho.legend_outside = kap.legend_outside = true;
  add(written, io::render_stack({rho, kap}, dir / "estimates", to, formats));
}

void plot_believed_curves(const Study& study, const std::filesystem::path& dir, const io::Staging& to,
                          const io::ImageFormats& formats,
                          Written& written) {
  const Scenario& sc = study.scenario;
  const std::vector<double> grid = slip_grid(study.calibration.s1);

  // Fig. 13: what the supervisor believes at the end of each phase against the truth.
  Figure curves{"κ-curves: believed by the supervisor at the end of each phase (dashed) and true", io::axis::kSlip,
                io::axis::kKappa};
  int colour = 1;
  for (const PhaseResult& ph : study.run.phases) {
    const Soil& soil = sc.soils.at(ph.soil);
    Series truth{"true " + io::plain(ph.soil), io::percent(grid), {}, Style::kLines, {}, colour};
    Series believed{fmt::format("believed {} (NRMSE {:.2f} %)", io::plain(ph.soil), 100.0 * ph.nrmse_kappa), {}, {},
                    Style::kDashed, {}, colour};
    for (double s : grid) {
      truth.y.push_back(plant_kappa(sc.plant, soil, s));
      if (ph.has_curve) {
        believed.x.push_back(100.0 * s);
        believed.y.push_back(runtime::kappa_prime(ph.believed, s) - ph.believed_rho_e);
      }
    }
    curves.series.push_back(truth);
    curves.series.push_back(believed);
    ++colour;
  }
  add(written, io::render(curves, dir / "estimated_curves", to, formats));
}

void write_plots(const Study& study, const std::filesystem::path& dir, const io::Staging& to,
                 const io::ImageFormats& formats,
                 Written& written) {
  plot_soils(study, dir, to, formats, written);
  plot_setpoint_vs_sigma(study, dir, to, formats, written);
  plot_traces(study, dir, to, formats, written);
  plot_believed_curves(study, dir, to, formats, written);
}

}  // namespace

std::vector<std::string> output_files(const io::ImageFormats& formats) {
  std::vector<std::string> files = {"trace.csv", "summary.json"};
  for (const char* stem : {"traction_curves", "setpoint_vs_sigma", "closed_loop", "estimates", "estimated_curves"})
    for (std::string& f : io::figure_files(stem, formats)) files.push_back(std::move(f));
  return files;
}

std::vector<std::filesystem::path> write_outputs(const Study& study, const std::filesystem::path& dir,
                                                 const io::Provenance& made_by, const io::Staging& to,
                                                 const io::ImageFormats& formats) {
  to.directory(dir);
  std::vector<std::filesystem::path> written;
  const auto write = [&](const char* name, const std::string& text) {
    to.write(dir / name, text);
    written.push_back(dir / name);
  };
  write("trace.csv", trace_csv(study.run, made_by));
  write("summary.json", summary_json(study, made_by).dump(2) + "\n");
  write_plots(study, dir, to, formats, written);
  return written;
}

}  // namespace traction::sim
