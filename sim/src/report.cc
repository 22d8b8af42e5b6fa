#include "traction/sim/report.hpp"

#include <fmt/format.h>

#include <cmath>

#include "traction/calib/atomic_file.hpp"
#include "traction/calib/plot.hpp"
#include "traction/runtime/setpoint.hpp"

namespace traction::sim {

namespace {

using nlohmann::json;
const char* const kControls[3] = {"conventional", "optimal", "full_power"};

json row_json(const OperatingPoint& op) {
  return {{"s", op.slip},           {"kappa", op.kappa},         {"eta_t", op.eta_t},
          {"p_tr_kw", op.p_tr_kw},  {"p_loss_kw", op.p_loss_kw}, {"productivity_ha_h", op.productivity_ha_h},
          {"setpoint", op.setpoint}, {"p_drive_kw", op.p_drive_kw}, {"speed", op.speed}};
}
json row_json(const PublishedRow& r) {
  return {{"s", r.slip},          {"kappa", r.kappa},         {"eta_t", r.eta_t},
          {"p_tr_kw", r.p_tr_kw}, {"p_loss_kw", r.p_loss_kw}, {"productivity_ha_h", r.productivity_ha_h}};
}
json delta_json(const OperatingPoint& op, const PublishedRow& r) {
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

}  // namespace

std::string trace_csv(const RunResult& run) {
  std::string s =
      "t,soil,v,v_measured,omega_rl,omega_rr,omega_fl,omega_fr,slip_rl,slip_rr,slip_fl,slip_fr,"
      "slip,slip_estimated,setpoint,torque_rl,torque_rr,torque_fl,torque_fr,torque_rear,torque_front,"
      "load_rl,load_rr,load_fl,load_fr,kappa,kappa_estimated,rho_e,rho_e_estimated,estimate_valid,"
      "draft,p_drive_kw,p_tr_kw,supervisor_phase,supervisor_event,supervisor_status\n";
  for (const TraceRow& r : run.trace) {
    s += fmt::format("{:.4f},{},{:.6f},{:.6f}", r.time, run.soil_names[static_cast<std::size_t>(r.soil)], r.speed,
                     r.speed_measured);
    for (double w : r.omega) s += fmt::format(",{:.6f}", w);
    for (double x : r.slip) s += fmt::format(",{:.6f}", x);
    s += fmt::format(",{:.6f},{:.6f},{:.6f}", r.vehicle_slip, r.estimated_slip, r.setpoint);
    for (double m : r.torque) s += fmt::format(",{:.2f}", m);
    s += fmt::format(",{:.2f},{:.2f}", 0.5 * (r.torque[0] + r.torque[1]), 0.5 * (r.torque[2] + r.torque[3]));
    for (double f : r.load) s += fmt::format(",{:.1f}", f);
    s += fmt::format(",{:.6f},{:.6f},{:.6f},{:.6f},{},{:.1f},{:.4f},{:.4f},{},{},{}\n", r.kappa, r.kappa_estimated,
                     r.rho_e, r.rho_e_estimated, r.estimate_valid ? 1 : 0, r.draft, r.p_drive / 1e3, r.p_tr / 1e3,
                     runtime::phase_name(r.phase), runtime::event_name(r.event), runtime::status_name(r.status));
  }
  return s;
}

json summary_json(const Study& study) {
  const Scenario& sc = study.scenario;
  json j;
  j["scenario"] = sc.name;
  j["setpoint_updates"] = json::array();
  for (const SetpointUpdate& u : study.run.updates)
    j["setpoint_updates"].push_back({{"t", u.time}, {"setpoint", u.setpoint}, {"kappa", u.kappa},
                                     {"rho_e", u.rho_e}, {"slip", u.slip}, {"index", u.index}});
  j["failed_updates"] = json::array();
  for (const FailedUpdate& f : study.run.failures)
    j["failed_updates"].push_back({{"t", f.time}, {"status", runtime::status_name(f.status)}});
  for (const SoilReport& s : study.soils) {
    json e;
    for (int c = 0; c < 3; ++c) {
      e[kControls[c]] = row_json(row_of(s, c));
      if (s.published[c]) {
        e["published"][kControls[c]] = row_json(*s.published[c]);
        e["delta"][kControls[c]] = delta_json(row_of(s, c), *s.published[c]);
      }
    }
    e["setpoint_delay_s"] = optional_json(s.update_delay);
    e["online_nrmse"] = {{"kappa", s.has_curve ? json(s.nrmse_kappa) : json()},
                         {"kappa_prime", s.has_curve ? json(s.nrmse_kappa_prime) : json()},
                         {"paper_bound", 0.013}};
    e["true_optimum"] = s.true_optimum;
    e["model_full_power_slip"] = s.model_full_power_slip;
    e["lookup_at_true_optimum"] = {{"scenario_family", runtime::status_name(s.scenario_family_lookup)},
                                   {"generated_family", runtime::status_name(s.generated_family_lookup)}};
    const Soil& soil = sc.soils.at(s.name);
    json q;
    for (int i = 0; i < runtime::kParamCount; ++i) q[runtime::kParamNames[i]] = soil.q[i];
    e["curve"] = {{"params", q}, {"rho_e", soil.rho_e}, {"draft_factor", soil.draft_factor}};
    j["soils"][s.name] = e;
  }
  json sub;
  for (int i = 0; i < runtime::kParamCount; ++i)
    sub[runtime::kParamNames[i]] = {study.calibration.sub[i][0], study.calibration.sub[i][1],
                                    study.calibration.sub[i][2]};
  j["family"] = {{"source", scenario_json(sc)["family"]["source"]},
                 {"n", study.calibration.n},
                 {"s1", study.calibration.s1},
                 {"subparameters", sub}};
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

std::string summary_table(const Study& study) {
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
      s += fmt::format("{:<4} {:<13} {} {} {} {} {} {}\n", r.name, kControls[c],
                       cell(op.slip, pub, &PublishedRow::slip, 100.0, 1), cell(op.kappa, pub, &PublishedRow::kappa, 1.0, 3),
                       cell(op.eta_t, pub, &PublishedRow::eta_t, 100.0, 1),
                       cell(op.p_tr_kw, pub, &PublishedRow::p_tr_kw, 1.0, 1),
                       cell(op.p_loss_kw, pub, &PublishedRow::p_loss_kw, 1.0, 1),
                       cell(op.productivity_ha_h, pub, &PublishedRow::productivity_ha_h, 1.0, 2));
    }
  }
  s += "(cells: simulated/published, then the difference)\n";
  for (const SoilReport& r : study.soils) {
    s += fmt::format("soil {:<3}: new set-point {} after the change; online NRMSE kappa {} kappa' {} (paper: "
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

std::vector<std::filesystem::path> write_outputs(const Study& study, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  std::vector<std::filesystem::path> written;
  const auto write = [&](const char* name, const std::string& text) {
    calib::write_file_atomically(dir / name, text);
    written.push_back(dir / name);
  };
  write("trace.csv", trace_csv(study.run));
  write("summary.json", summary_json(study).dump(2) + "\n");
  return written;
}

}  // namespace traction::sim
