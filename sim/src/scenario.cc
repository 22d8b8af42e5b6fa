#include "traction/sim/scenario.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "embedded_data.hpp"
#include "traction/calib/atomic_file.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/errors.hpp"
#include "traction/calib/json_reader.hpp"
#include "traction/calib/pipeline.hpp"

namespace traction::sim {

namespace {

using nlohmann::json;

using Reader = calib::JsonReader;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kCurveBiasTolerance = 1e-9;
constexpr double kDegPerRad = 57.29577951308232;

void read_channel(Reader& parent, const char* key, ChannelSpec& c) {
  if (const json* j = parent.object(key)) {
    Reader r(*j, parent.child(key), parent.file());
    r.number("noise", c.noise, 0.0, kInf);
    r.number("delay", c.delay, 0.0, 1.0);
    r.finish();
  }
}

void read_soil(const json& j, const std::string& path, const std::string& file, double rho_i, double s1,
               double sigma, Soil& soil) {
  Reader r(j, path, file);
  std::string published;
  r.string("published", published);
  if (!published.empty()) {
    try {
      const SoilFit fit = fit_published_soil(published_rows(), published, rho_i, sigma, s1);
      soil.q = fit.soil.q;
      soil.rho_e = fit.soil.rho_e;
    } catch (const std::exception& e) {
      r.fail(r.where("published"), fmt::format("= '{}': {}", published, e.what()));
    }
  }
  for (int i = 0; i < runtime::kParamCount; ++i) r.number(runtime::kParamNames[i], soil.q[i], 0.0, 1000.0);
  r.number("rho_e", soil.rho_e, 0.0, runtime::kMaxRho);
  r.number("draft_factor", soil.draft_factor, 0.0, 10.0, true);
  double ci_kpa = soil.cone_index / 1e3;
  r.number("cone_index_kpa", ci_kpa, 0.0, 1e5);
  soil.cone_index = ci_kpa * 1e3;
  if (const json* t = r.object("track")) {
    Reader k(*t, r.child("track"), file);
    TrackSoil& ts = soil.track;
    double c_kpa = ts.cohesion / 1e3, phi_deg = ts.friction_angle * kDegPerRad, k_c = ts.k_c / 1e3, k_phi = ts.k_phi / 1e3;
    k.number("cohesion_kpa", c_kpa, 0.0, 1e4);
    k.number("friction_angle_deg", phi_deg, 0.0, 60.0);
    k.number("shear_modulus_m", ts.shear_modulus, 0.0, 1.0, true);
    k.number("k_c", k_c, 0.0, 1e6);
    k.number("k_phi", k_phi, 0.0, 1e7);
    k.number("n", ts.n, 0.0, 3.0, true);
    k.finish();
    ts.cohesion = c_kpa * 1e3;
    ts.friction_angle = phi_deg / kDegPerRad;
    ts.k_c = k_c * 1e3;
    ts.k_phi = k_phi * 1e3;
    if (!(ts.k_c > 0.0 || ts.k_phi > 0.0)) k.fail("key '" + r.child("track") + "'", "needs k_c > 0 or k_phi > 0");
  }
  r.finish();
  const double bias = runtime::kappa_prime(soil.q, 0.0);
  if (!(std::fabs(bias) <= kCurveBiasTolerance))
    r.fail("soil '" + path + "'", fmt::format("has kappa'(0) = a0 - c0 - c1 = {:.6g}: the curve must be bias-free "
                                              "(the bias is rho_e)", bias));
}

// The plant: vehicle, tyre, drive and implement.
void read_plant(Reader& r, const std::string& file, PlantParams& p) {
  if (const json* j = r.object("plant")) {
    Reader m(*j, "plant", file);
    m.choice("traction", p.traction, {{"family", TractionModel::kFamily}, {"asabe_d497", TractionModel::kAsabeD497},
                                      {"wismer_luth", TractionModel::kWismerLuth},
                                      {"janosi_hanamoto", TractionModel::kJanosiHanamoto}});
    if (const json* t = m.object("track")) {
      Reader k(*t, "plant.track", file);
      k.number("length", p.track.length, 0.0, 20.0, true);
      k.number("width", p.track.width, 0.0, 5.0, true);
      k.finish();
    }
    m.finish();
  }
  if (const json* j = r.object("vehicle")) {
    Reader v(*j, "vehicle", file);
    v.number("mass", p.vehicle.mass, 0.0, 1e5, true);
    v.number("wheelbase", p.vehicle.wheelbase, 0.0, 20.0, true);
    v.number("front_share", p.vehicle.front_share, 0.0, 1.0, true);
    v.number("cg_height", p.vehicle.cg_height, 0.0, 10.0);
    v.number("hitch_height", p.vehicle.hitch_height, 0.0, 10.0);
    v.number("hitch_offset", p.vehicle.hitch_offset, 0.0, 20.0);
    v.number("vertical_draft_ratio", p.vehicle.vertical_draft_ratio, 0.0, 1.0);
    v.number("gravity", p.vehicle.gravity, 0.0, 100.0, true);
    v.finish();
  }
  if (const json* j = r.object("tyre")) {
    Reader t(*j, "tyre", file);
    t.number("r0", p.tyre.tyre.r0, 0.0, 5.0, true);
    t.number("width", p.tyre.tyre.width, 0.0, 5.0, true);
    t.number("pressure", p.tyre.tyre.pressure, 0.0, 10.0, true);
    t.number("inertia", p.tyre.inertia, 0.0, 1e4, true);
    t.number("rho_i", p.tyre.rho_i, 0.0, runtime::kMaxRho);
    t.number("section_height", p.tyre.section_height, 0.0, 5.0, true);
    t.finish();
  }
  if (const json* j = r.object("drive")) {
    Reader d(*j, "drive", file);
    double kw = p.drive.power_limit / 1e3;
    d.number("power_limit_kw", kw, 0.0, 1e5, true);
    p.drive.power_limit = kw * 1e3;
    d.number("max_torque", p.drive.max_torque, 0.0, 1e6, true);
    d.number("time_constant", p.drive.time_constant, 0.0, 1.0);
    d.finish();
  }
  if (const json* j = r.object("implement")) {
    Reader m(*j, "implement", file);
    m.number("width", p.implement.width, 0.0, 50.0, true);
    m.number("depth", p.implement.depth, 0.0, 1.0, true);
    m.number("A", p.implement.a, 0.0, 1e5);
    m.number("B", p.implement.b, 0.0, 1e5);
    m.number("C", p.implement.c, 0.0, 1e5);
    m.finish();
    if (!(p.implement.b > 0.0 || p.implement.c > 0.0))
      m.fail("key 'implement'", "needs B > 0 or C > 0: a draft that does not grow with speed leaves the speed undetermined");
  }
  r.number("slip_speed_floor", p.slip_speed_floor, 0.0, 1.0, true);
}

void read_supervisor(Reader& r, const std::string& file, Scenario& sc) {
  SupervisorSpec& sup = sc.supervisor;
  runtime::SupervisorConfig<double>& cfg = sup.config;
  if (const json* j = r.object("supervisor")) {
    Reader s(*j, "supervisor", file);
    s.boolean("enabled", sup.enabled);
    s.number("period", sup.period, 0.0, 10.0, true);
    s.boolean("rho_e_slope", sup.rho_e_slope);
    s.number("rho_e_slope_min_sd", sup.rho_e_slope_min_sd, 0.0, 1.0, true);
    s.number("sigma", cfg.sigma, 0.0, 1.0);
    s.number("rho_i", cfg.rho_i, 0.0, runtime::kMaxRho);
    s.number("conventional_setpoint", cfg.conventional_setpoint, 0.0, 0.95);
    s.number("collection_time", cfg.collection_time, 0.0, 3600.0);
    s.number("delta_kappa", cfg.delta_kappa, 0.0, 1.0);
    s.number("hold_time", cfg.hold_time, 0.0, 3600.0);
    s.choice("lookup", cfg.lookup, {{"newton", runtime::LookupMethod::kNewton}, {"scan", runtime::LookupMethod::kScan}});
    s.choice("identification", cfg.identification,
             {{"single_point", runtime::Identification::kSinglePoint}, {"window", runtime::Identification::kWindow}});
    s.number("window_interval", cfg.window_interval, 0.0, runtime::kMaxWindowInterval, true);
    s.number("replan_threshold", cfg.replan_threshold, 0.0, 1.0);
    s.number("outlier_threshold", cfg.fit.outlier_threshold, 1.0, 100.0);
    s.number("scale_floor", cfg.fit.scale_floor, 0.0, 1.0, true);
    s.integer("min_points", cfg.fit.min_points, runtime::kMinWindowPoints, kSimWindowPoints);
    s.finish();
    const double steps = sup.period / sc.time_step;
    if (std::fabs(steps - std::round(steps)) > 1e-6)
      s.fail("key 'supervisor.period'", fmt::format("= {} must be a multiple of time_step = {}", sup.period, sc.time_step));
  }
}

void read_family(Reader& r, const std::string& file, FamilySpec& fam) {
  if (const json* j = r.object("family")) {
    Reader f(*j, "family", file);
    f.choice("source", fam.source, {{"soils", FamilySource::kSoils}, {"generated", FamilySource::kGenerated},
                                    {"subparameters", FamilySource::kSubparameters}});
    f.number("margin_below", fam.margin_below, 0.0, 1.0, true);
    f.number("margin_above", fam.margin_above, 1.0, 3.0);
    f.integer("points_per_curve", fam.points_per_curve, calib::kMinPointsPerCurve, 10000);
    f.integer("n_curves", fam.n_curves, 3, runtime::kMaxCurves);
    f.choice("method", fam.method, {{"paper", calib::Method::kPaper}, {"joint", calib::Method::kJoint}});
    if (const json* sub = f.object("subparameters")) {
      Reader s(*sub, "family.subparameters", file);
      for (int i = 0; i < runtime::kParamCount; ++i) {
        const char* key = runtime::kParamNames[i];
        if (const json* row = s.array(key)) {
          if (row->size() != runtime::kSubparamsPerParam)
            s.fail(s.where(key), fmt::format("must hold {} numbers, not {}", runtime::kSubparamsPerParam, row->size()));
          for (int k = 0; k < runtime::kSubparamsPerParam; ++k) {
            const json& x = (*row)[static_cast<std::size_t>(k)];
            if (!x.is_number() || !std::isfinite(x.get<double>()))
              s.fail(fmt::format("key '{}[{}]'", s.child(key), k), "must be a finite number");
            fam.subparameters.sub[i][k] = x.get<double>();
          }
        }
      }
      s.integer("n", fam.subparameters.n, 2, runtime::kMaxCurves);
      s.number("s1", fam.subparameters.s1, 0.0, 0.95, true);
      s.finish();
    }
    f.finish();
  }
}

// The soils and the schedule of soil changes.
void read_soils(Reader& r, const std::string& file, Scenario& sc) {
  if (const json* j = r.object("soils")) {
    if (j->empty()) r.fail("key 'soils'", "must define at least one soil");
    for (auto it = j->begin(); it != j->end(); ++it) {
      calib::check_label(it.key(), file, 0, "soil name");
      read_soil(it.value(), "soils." + it.key(), file, sc.plant.tyre.rho_i, 0.5, sc.supervisor.config.sigma, sc.soils[it.key()]);
    }
  }
  if (const json* j = r.array("soil_schedule")) {
    if (j->empty()) r.fail("key 'soil_schedule'", "must have at least one entry");
    if (j->size() > kMaxScheduleEntries)
      r.fail("key 'soil_schedule'", fmt::format("has {} entries; at most {}", j->size(), kMaxScheduleEntries));
    sc.schedule.clear();
    for (std::size_t i = 0; i < j->size(); ++i) {
      const std::string path = fmt::format("soil_schedule[{}]", i);
      Reader e((*j)[i], path, file);
      SoilChange c;
      e.number("time", c.time, 0.0, kInf);
      e.string("soil", c.soil);
      e.number("ramp", c.ramp, 0.0, kInf);
      e.finish();
      sc.schedule.push_back(c);
    }
  }
}

// "field": {"cone_index": [[distance m, kPa], ...], "sd_kpa", "correlation_length", "seed"}.
void read_field(Reader& r, const std::string& file, Scenario& sc) {
  const json* j = r.object("field");
  if (!j) return;
  Reader f(*j, "field", file);
  std::vector<std::pair<double, double>> profile;
  for (const auto& [d, ci] : sc.field.profile) profile.emplace_back(d, ci / 1e3);
  if (const json* a = f.array("cone_index")) {
    if (a->size() > kMaxScheduleEntries)
      f.fail("key 'field.cone_index'", fmt::format("has {} points; at most {}", a->size(), kMaxScheduleEntries));
    profile.clear();
    for (std::size_t i = 0; i < a->size(); ++i) {
      const json& pt = (*a)[i];
      if (!pt.is_array() || pt.size() != 2 || !pt[0].is_number() || !pt[1].is_number())
        f.fail(fmt::format("key 'field.cone_index[{}]'", i), "must be [distance m, cone index kPa]");
      profile.emplace_back(pt[0].get<double>(), pt[1].get<double>());
    }
  }
  double sd_kpa = sc.field.sd / 1e3, length = sc.field.correlation_length;
  double seed = static_cast<double>(sc.field.seed);
  f.number("sd_kpa", sd_kpa, 0.0, 1e5);
  f.number("correlation_length", length, 0.0, 1e5);
  f.number("seed", seed, 0.0, 9007199254740992.0);
  f.finish();
  if (profile.empty()) {
    if (sd_kpa > 0.0) f.fail("key 'field.sd_kpa'", "needs the profile 'field.cone_index' it varies around");
    sc.field = ConeIndexField{};
    sc.field.seed = static_cast<std::uint64_t>(seed);
    sc.field.sd = sd_kpa * 1e3;
    sc.field.correlation_length = length;
    return;
  }
  for (auto& pt : profile) pt.second *= 1e3;
  try {
    sc.field = make_field(profile, sd_kpa * 1e3, length, static_cast<std::uint64_t>(seed),
                          sc.duration * kMaxFieldSpeed);
  } catch (const std::invalid_argument& e) {
    f.fail("key 'field'", e.what());
  }
}

// The loop around the runtime: sensors, slip controller, estimator, and the report.
void read_loop(Reader& r, const std::string& file, Scenario& sc) {
  if (const json* j = r.object("sensors")) {
    Reader s(*j, "sensors", file);
    read_channel(s, "speed", sc.sensors.speed);
    read_channel(s, "wheel_speed", sc.sensors.wheel_speed);
    read_channel(s, "torque", sc.sensors.torque);
    read_channel(s, "load", sc.sensors.load);
    read_channel(s, "draft", sc.sensors.draft);
    s.finish();
  }
  if (const json* j = r.object("slip_controller")) {
    Reader s(*j, "slip_controller", file);
    s.number("kp", sc.slip_controller.kp, 0.0, 1e7);
    s.number("ki", sc.slip_controller.ki, 0.0, 1e8, true);
    s.number("tracking_time", sc.slip_controller.tracking_time, 0.0, 100.0);
    s.finish();
  }
  if (const json* j = r.object("estimator")) {
    Reader s(*j, "estimator", file);
    s.number("cutoff_hz", sc.estimator.cutoff_hz, 0.0, 0.5 / sc.time_step, true);
    s.number("mass", sc.estimator.mass, 0.0, 1e5);
    s.choice("method", sc.estimator.method,
             {{"butterworth", EstimatorMethod::kButterworth}, {"kalman", EstimatorMethod::kKalman}});
    if (const json* k = s.object("kalman")) {
      Reader t(*k, "estimator.kalman", file);
      t.number("mu_rate", sc.estimator.kalman.mu_rate, 0.0, 1e3);
      t.number("rho_e_rate", sc.estimator.kalman.rho_e_rate, 0.0, 1e3);
      t.number("settle_time", sc.estimator.kalman.settle_time, 0.0, 3600.0, true);
      t.number("change_threshold", sc.estimator.kalman.change_threshold, 0.0, 1e3);
      t.number("change_window", sc.estimator.kalman.change_window, 0.0, 3600.0, true);
      t.finish();
    }
    s.finish();
  }
  if (const json* j = r.object("report")) {
    Reader s(*j, "report", file);
    s.number("settle_window", sc.report.settle_window, 0.0, 3600.0, true);
    s.number("reference_duration", sc.report.reference_duration, 0.0, 3600.0, true);
    s.finish();
    if (sc.report.settle_window >= sc.report.reference_duration)
      s.fail("key 'report.settle_window'", "must be shorter than report.reference_duration");
  }
}

// Cross-checks, after every key has been read. The work a scenario asks for is bounded,
// so that no accepted file takes hours or fills the disk.
void check_scenario(const Reader& r, const Scenario& sc) {
  if (sc.field.enabled() && (sc.plant.traction == TractionModel::kFamily || sc.plant.traction == TractionModel::kJanosiHanamoto))
    r.fail("key 'field'", fmt::format("needs a plant on the cone index (plant.traction asabe_d497 or wismer_luth): '{}' "
                                      "has none", traction_model_name(sc.plant.traction)));
  const double steps = sc.duration / sc.time_step;
  if (steps > kMaxSteps)
    r.fail("key 'duration'", fmt::format("/ time_step = {:.4g} steps; at most {:.4g} in one run", steps, kMaxSteps));
  const double rows = sc.duration / std::max(sc.trace_interval, sc.time_step);
  if (rows > kMaxTraceRows)
    r.fail("key 'trace_interval'", fmt::format("= {} gives {:.4g} trace rows; at most {:.4g} (a larger interval)",
                                               sc.trace_interval, rows, kMaxTraceRows));
  for (std::size_t i = 0; i < sc.schedule.size(); ++i) {
    const SoilChange& c = sc.schedule[i];
    const std::string path = fmt::format("key 'soil_schedule[{}]", i);
    if (sc.soils.count(c.soil) == 0) r.fail(path + ".soil'", fmt::format("= '{}' is not a soil defined under 'soils'", c.soil));
    // What each soil must give: a curve where the plant or the family is made of curves,
    // a cone index where the plant is a tyre-soil model.
    const Soil& soil = sc.soils.at(c.soil);
    const bool needs_curve = sc.plant.traction == TractionModel::kFamily || sc.family.source == FamilySource::kSoils;
    if (needs_curve && !(runtime::slope_term(soil.q) > 0.0))
      r.fail("soil 'soils." + c.soil + "'", "has a flat curve: c0 b0 and c1 b1 are both 0");
    const bool on_cone_index = sc.plant.traction == TractionModel::kAsabeD497 || sc.plant.traction == TractionModel::kWismerLuth;
    if (on_cone_index && !sc.field.enabled() && !(soil.cone_index > 0.0))
      r.fail("soil 'soils." + c.soil + "'", fmt::format("needs cone_index_kpa > 0 for the plant's traction '{}'",
                                                      traction_model_name(sc.plant.traction)));
    if (i == 0 && c.time != 0.0) r.fail(path + ".time'", "must be 0: the schedule says which soil the run starts on");
    if (i > 0 && !(c.time >= sc.schedule[i - 1].time + sc.schedule[i - 1].ramp))
      r.fail(path + ".time'", fmt::format("= {} is before the previous change has ended", c.time));
    if (i == 0 && c.ramp != 0.0) r.fail(path + ".ramp'", "must be 0 for the starting soil");
    // A phase the run never reaches, or whose ramp outlasts the run, has no figures.
    if (i > 0 && !(c.time < sc.duration))
      r.fail(path + ".time'", fmt::format("= {} is not before the end of the run (duration = {} s): soil '{}' would never "
                                          "be reached",
                                          c.time, sc.duration, c.soil));
    if (i > 0 && !(c.time + c.ramp < sc.duration))
      r.fail(path + ".ramp'", fmt::format("= {}: the change to soil '{}' ends at {} s, not before the end of the run "
                                          "(duration = {} s), so the soil never settles",
                                          c.ramp, c.soil, c.time + c.ramp, sc.duration));
  }
}

void read_scenario(const json& root, const std::string& file, Scenario& sc) {
  Reader r(root, "", file);
  r.string("name", sc.name);
  r.number("duration", sc.duration, 0.0, 3600.0, true);
  r.number("time_step", sc.time_step, 1e-5, 0.01);
  r.number("trace_interval", sc.trace_interval, 0.0, 10.0, true);
  double seed = static_cast<double>(sc.seed);
  r.number("seed", seed, 0.0, 9007199254740992.0);
  sc.seed = static_cast<std::uint64_t>(seed);
  read_plant(r, file, sc.plant);
  // The supervisor before the soils: soils fitted from the published rows use its sigma
  // for the reported optimum, and the tyre's rho_i.
  read_supervisor(r, file, sc);
  read_family(r, file, sc.family);
  read_soils(r, file, sc);
  read_field(r, file, sc);
  read_loop(r, file, sc);
  r.finish();
  check_scenario(r, sc);
}

}  // namespace

const char* estimator_method_name(EstimatorMethod m) {
  return m == EstimatorMethod::kKalman ? "kalman" : "butterworth";
}

const std::string& default_scenario_text() {
  static const std::string text = detail::kDefaultScenarioJson;
  return text;
}

Scenario parse_scenario(const std::string& json_text, const std::string& name) {
  static const Scenario defaults = [] {
    Scenario sc;
    sc.soils.clear();
    read_scenario(calib::parse_json(default_scenario_text(), "default_scenario.json"), "default_scenario.json", sc);
    return sc;
  }();
  Scenario sc = defaults;
  read_scenario(calib::parse_json(json_text, name), name, sc);
  return sc;
}

Scenario default_scenario() { return parse_scenario("{}", "default_scenario.json"); }

std::string paper_reference_mismatch(const Scenario& sc, const std::string& soil) {
  const json mine = scenario_json(sc);
  const json paper = scenario_json(default_scenario());
  for (const char* key : {"plant", "field", "vehicle", "tyre", "drive", "implement", "slip_speed_floor"})
    if (mine[key] != paper[key]) return fmt::format("the scenario's '{}' is not the paper's", key);
  for (const char* key : {"enabled", "sigma", "rho_i", "conventional_setpoint", "rho_e_slope"})
    if (mine["supervisor"][key] != paper["supervisor"][key])
      return fmt::format("the scenario's 'supervisor.{}' is not the paper's", key);
  if (!paper["soils"].contains(soil)) return fmt::format("soil '{}' is not one of the paper's soils I, II, III", soil);
  if (mine["soils"][soil] != paper["soils"][soil]) return fmt::format("soil '{}' is not the paper's soil {}", soil, soil);
  return {};
}

Scenario load_scenario(const std::string& path) {
  Scenario sc = parse_scenario(calib::read_input_file(path), path);
  sc.file = path;
  return sc;
}

json scenario_json(const Scenario& sc) {
  const PlantParams& p = sc.plant;
  json j;
  j["name"] = sc.name;
  j["duration"] = sc.duration;
  j["time_step"] = sc.time_step;
  j["trace_interval"] = sc.trace_interval;
  j["seed"] = sc.seed;
  j["plant"] = {{"traction", traction_model_name(p.traction)},
                {"track", {{"length", p.track.length}, {"width", p.track.width}}}};
  j["vehicle"] = {{"mass", p.vehicle.mass},
                  {"wheelbase", p.vehicle.wheelbase},
                  {"front_share", p.vehicle.front_share},
                  {"cg_height", p.vehicle.cg_height},
                  {"hitch_height", p.vehicle.hitch_height},
                  {"hitch_offset", p.vehicle.hitch_offset},
                  {"vertical_draft_ratio", p.vehicle.vertical_draft_ratio},
                  {"gravity", p.vehicle.gravity}};
  j["tyre"] = {{"r0", p.tyre.tyre.r0},         {"width", p.tyre.tyre.width}, {"pressure", p.tyre.tyre.pressure},
               {"inertia", p.tyre.inertia}, {"rho_i", p.tyre.rho_i}, {"section_height", p.tyre.section_height}};
  j["drive"] = {{"power_limit_kw", p.drive.power_limit / 1e3},
                {"max_torque", p.drive.max_torque},
                {"time_constant", p.drive.time_constant}};
  j["implement"] = {{"width", p.implement.width}, {"depth", p.implement.depth}, {"A", p.implement.a},
                    {"B", p.implement.b},         {"C", p.implement.c}};
  j["slip_speed_floor"] = p.slip_speed_floor;
  for (const auto& [name, soil] : sc.soils) {
    json s;
    for (int i = 0; i < runtime::kParamCount; ++i) s[runtime::kParamNames[i]] = soil.q[i];
    s["rho_e"] = soil.rho_e;
    s["draft_factor"] = soil.draft_factor;
    s["cone_index_kpa"] = soil.cone_index / 1e3;
    s["track"] = {{"cohesion_kpa", soil.track.cohesion / 1e3},
                  {"friction_angle_deg", soil.track.friction_angle * kDegPerRad},
                  {"shear_modulus_m", soil.track.shear_modulus},
                  {"k_c", soil.track.k_c / 1e3},
                  {"k_phi", soil.track.k_phi / 1e3},
                  {"n", soil.track.n}};
    j["soils"][name] = s;
  }
  j["soil_schedule"] = json::array();
  for (const SoilChange& c : sc.schedule) j["soil_schedule"].push_back({{"time", c.time}, {"soil", c.soil}, {"ramp", c.ramp}});
  json profile = json::array();
  for (const auto& [d, ci] : sc.field.profile) profile.push_back({d, ci / 1e3});
  j["field"] = {{"cone_index", profile},
                {"sd_kpa", sc.field.sd / 1e3},
                {"correlation_length", sc.field.correlation_length},
                {"seed", sc.field.seed}};
  const auto channel = [](const ChannelSpec& c) { return json{{"noise", c.noise}, {"delay", c.delay}}; };
  j["sensors"] = {{"speed", channel(sc.sensors.speed)},
                  {"wheel_speed", channel(sc.sensors.wheel_speed)},
                  {"torque", channel(sc.sensors.torque)},
                  {"load", channel(sc.sensors.load)},
                  {"draft", channel(sc.sensors.draft)}};
  j["slip_controller"] = {{"kp", sc.slip_controller.kp},
                          {"ki", sc.slip_controller.ki},
                          {"tracking_time", sc.slip_controller.tracking_time}};
  j["estimator"] = {{"method", estimator_method_name(sc.estimator.method)},
                    {"cutoff_hz", sc.estimator.cutoff_hz},
                    {"mass", sc.estimator.mass},
                    {"kalman",
                     {{"mu_rate", sc.estimator.kalman.mu_rate},
                      {"rho_e_rate", sc.estimator.kalman.rho_e_rate},
                      {"settle_time", sc.estimator.kalman.settle_time},
                      {"change_threshold", sc.estimator.kalman.change_threshold},
                      {"change_window", sc.estimator.kalman.change_window}}}};
  const runtime::SupervisorConfig<double>& cfg = sc.supervisor.config;
  j["supervisor"] = {{"enabled", sc.supervisor.enabled},
                     {"period", sc.supervisor.period},
                     {"rho_e_slope", sc.supervisor.rho_e_slope},
                     {"rho_e_slope_min_sd", sc.supervisor.rho_e_slope_min_sd},
                     {"sigma", cfg.sigma},
                     {"rho_i", cfg.rho_i},
                     {"conventional_setpoint", cfg.conventional_setpoint},
                     {"collection_time", cfg.collection_time},
                     {"delta_kappa", cfg.delta_kappa},
                     {"hold_time", cfg.hold_time},
                     {"lookup", cfg.lookup == runtime::LookupMethod::kScan ? "scan" : "newton"},
                     {"identification", runtime::identification_name(cfg.identification)},
                     {"window_interval", cfg.window_interval},
                     {"replan_threshold", cfg.replan_threshold},
                     {"outlier_threshold", cfg.fit.outlier_threshold},
                     {"scale_floor", cfg.fit.scale_floor},
                     {"min_points", cfg.fit.min_points}};
  const FamilySpec& f = sc.family;
  json sub;
  for (int i = 0; i < runtime::kParamCount; ++i)
    sub[runtime::kParamNames[i]] = {f.subparameters.sub[i][0], f.subparameters.sub[i][1], f.subparameters.sub[i][2]};
  sub["n"] = f.subparameters.n;
  sub["s1"] = f.subparameters.s1;
  j["family"] = {{"source", f.source == FamilySource::kSoils       ? "soils"
                            : f.source == FamilySource::kGenerated ? "generated"
                                                                   : "subparameters"},
                 {"margin_below", f.margin_below},
                 {"margin_above", f.margin_above},
                 {"points_per_curve", f.points_per_curve},
                 {"n_curves", f.n_curves},
                 {"method", calib::to_string(f.method)},
                 {"subparameters", sub}};
  j["report"] = {{"settle_window", sc.report.settle_window},
                 {"reference_duration", sc.report.reference_duration}};
  return j;
}

calib::CurveSet family_reference_curves(const Scenario& sc) {
  // The schedule's soils, worst first by kappa'(s1).
  std::vector<std::string> names;
  for (const SoilChange& c : sc.schedule)
    if (std::find(names.begin(), names.end(), c.soil) == names.end()) names.push_back(c.soil);
  std::sort(names.begin(), names.end(), [&](const std::string& a, const std::string& b) {
    return runtime::kappa_prime(sc.soils.at(a).q, runtime::kSlipMax) < runtime::kappa_prime(sc.soils.at(b).q, runtime::kSlipMax);
  });
  // Reference curves in parameter space: the soils, the mean q of each pair of
  // neighbours, and the worst and best soils with a0, c0, c1 scaled by the margins. All
  // stay of the form (17) and bias-free, and single-exponential soils give a
  // single-exponential family (c1 = b1 = 0, like the compiled-in one); mixing the curves
  // themselves would put a second exponential into every other curve, which the
  // quadratic regressions cannot follow (c1(k) turns negative).
  const auto scaled = [](runtime::CurveParams<double> q, double f) {
    q.a0 *= f;
    q.c0 *= f;
    q.c1 *= f;
    return q;
  };
  const auto mean = [](const runtime::CurveParams<double>& x, const runtime::CurveParams<double>& y) {
    runtime::CurveParams<double> q{};
    for (int i = 0; i < runtime::kParamCount; ++i) q[i] = 0.5 * (x[i] + y[i]);
    return q;
  };
  std::vector<std::pair<std::string, runtime::CurveParams<double>>> curves;
  curves.emplace_back(fmt::format("{}x{}", sc.family.margin_below, names.front()),
                      scaled(sc.soils.at(names.front()).q, sc.family.margin_below));
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0)
      curves.emplace_back(fmt::format("mean({},{})", names[i - 1], names[i]),
                          mean(sc.soils.at(names[i - 1]).q, sc.soils.at(names[i]).q));
    curves.emplace_back(names[i], sc.soils.at(names[i]).q);
  }
  curves.emplace_back(fmt::format("{}x{}", sc.family.margin_above, names.back()),
                      scaled(sc.soils.at(names.back()).q, sc.family.margin_above));

  calib::CurveSet set;
  set.file = "scenario '" + sc.name + "' soils";
  for (const auto& [label, q] : curves) {
    calib::ReferenceCurve c;
    c.label = label;
    for (int k = 0; k < sc.family.points_per_curve; ++k) {
      const double s = runtime::kSlipMax * k / (sc.family.points_per_curve - 1);
      c.slip.push_back(s);
      c.kappa_prime.push_back(runtime::kappa_prime(q, s));
    }
    set.curves.push_back(std::move(c));
  }
  return set;
}

runtime::Calibration<double> scenario_calibration(const Scenario& sc,
                                                  const runtime::Calibration<double>* firmware) {
  switch (sc.family.source) {
    case FamilySource::kGenerated:
      if (firmware == nullptr)
        throw calib::CalibrationError("the scenario's family source 'generated' needs the firmware's table");
      return *firmware;
    case FamilySource::kSubparameters: return sc.family.subparameters;
    case FamilySource::kSoils: break;
  }
  calib::CalibrationOptions opt;
  opt.n_curves = sc.family.n_curves;
  opt.method = sc.family.method;
  const calib::CalibrationResult r = calib::calibrate(family_reference_curves(sc), opt);
  if (!r.ok) throw calib::CalibrationError("the scenario's soils give no valid family: " + r.refusal);
  return r.calibration;
}

}  // namespace traction::sim
