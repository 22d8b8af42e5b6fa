#include "traction/sim/scenario.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "embedded_data.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/io/json_reader.hpp"
#include "traction/calib/pipeline.hpp"

namespace traction::sim {

namespace {

using nlohmann::json;

using Reader = io::JsonReader;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kCurveBiasTolerance = 1e-9;
constexpr double kDegPerRad = 57.29577951308232;

// The scenario's keys, one entry each, read and written from these tables: the object a
// key sits in (a dotted path, "" for the top level), its name, where it lives and, for a
// number, its range (open_lo: the lower bound excluded) and the file's unit over the
// struct's (kW: 1e3). A table per kind of value: numbers, integers, booleans, seeds,
// choices, strings, point lists and the schedule's entries. Soils have their own table
// (kSoilKeys); family.subparameters is read beside them.
struct NumberKey {
  const char* object;
  const char* name;
  double& (*at)(Scenario&);
  double lo, hi;
  bool open_lo;
  double unit;
};
struct IntegerKey {
  const char* object;
  const char* name;
  int& (*at)(Scenario&);
  int lo, hi;
};
struct BooleanKey {
  const char* object;
  const char* name;
  bool& (*at)(Scenario&);
};

#define TRACTION_AT(type, member) [](Scenario& x) -> type& { return x.member; }
#define TRACTION_CHANNEL(ch)                                                                  \
  NumberKey{"sensors." #ch, "noise", TRACTION_AT(double, sensors.ch.noise), 0.0, kInf, false, 1.0}, \
      NumberKey{"sensors." #ch, "delay", TRACTION_AT(double, sensors.ch.delay), 0.0, 1.0, false, 1.0}
const NumberKey kNumberKeys[] = {
    {"", "duration", TRACTION_AT(double, duration), 0.0, 3600.0, true, 1.0},
    {"", "time_step", TRACTION_AT(double, time_step), 1e-5, 0.01, false, 1.0},
    {"", "trace_interval", TRACTION_AT(double, trace_interval), 0.0, 10.0, true, 1.0},
    {"", "slip_speed_floor", TRACTION_AT(double, plant.slip_speed_floor), 0.0, 1.0, true, 1.0},
    {"plant.track", "length", TRACTION_AT(double, plant.track.length), 0.0, 20.0, true, 1.0},
    {"plant.track", "width", TRACTION_AT(double, plant.track.width), 0.0, 5.0, true, 1.0},
    {"vehicle", "mass", TRACTION_AT(double, plant.vehicle.mass), 0.0, 1e5, true, 1.0},
    {"vehicle", "wheelbase", TRACTION_AT(double, plant.vehicle.wheelbase), 0.0, 20.0, true, 1.0},
    {"vehicle", "front_share", TRACTION_AT(double, plant.vehicle.front_share), 0.0, 1.0, true, 1.0},
    {"vehicle", "cg_height", TRACTION_AT(double, plant.vehicle.cg_height), 0.0, 10.0, false, 1.0},
    {"vehicle", "hitch_height", TRACTION_AT(double, plant.vehicle.hitch_height), 0.0, 10.0, false, 1.0},
    {"vehicle", "hitch_offset", TRACTION_AT(double, plant.vehicle.hitch_offset), 0.0, 20.0, false, 1.0},
    {"vehicle", "vertical_draft_ratio", TRACTION_AT(double, plant.vehicle.vertical_draft_ratio), 0.0, 1.0, false, 1.0},
    {"vehicle", "gravity", TRACTION_AT(double, plant.vehicle.gravity), 0.0, 100.0, true, 1.0},
    {"tyre", "r0", TRACTION_AT(double, plant.tyre.tyre.r0), 0.0, 5.0, true, 1.0},
    {"tyre", "width", TRACTION_AT(double, plant.tyre.tyre.width), 0.0, 5.0, true, 1.0},
    {"tyre", "pressure", TRACTION_AT(double, plant.tyre.tyre.pressure), 0.0, 10.0, true, 1.0},
    {"tyre", "inertia", TRACTION_AT(double, plant.tyre.inertia), 0.0, 1e4, true, 1.0},
    {"tyre", "rho_i", TRACTION_AT(double, plant.tyre.rho_i), 0.0, runtime::kMaxRho, false, 1.0},
    {"tyre", "section_height", TRACTION_AT(double, plant.tyre.section_height), 0.0, 5.0, true, 1.0},
    {"drive", "power_limit_kw", TRACTION_AT(double, plant.drive.power_limit), 0.0, 1e5, true, 1e3},
    {"drive", "max_torque", TRACTION_AT(double, plant.drive.max_torque), 0.0, 1e6, true, 1.0},
    {"drive", "time_constant", TRACTION_AT(double, plant.drive.time_constant), 0.0, 1.0, false, 1.0},
    {"implement", "width", TRACTION_AT(double, plant.implement.width), 0.0, 50.0, true, 1.0},
    {"implement", "depth", TRACTION_AT(double, plant.implement.depth), 0.0, 1.0, true, 1.0},
    {"implement", "A", TRACTION_AT(double, plant.implement.a), 0.0, 1e5, false, 1.0},
    {"implement", "B", TRACTION_AT(double, plant.implement.b), 0.0, 1e5, false, 1.0},
    {"implement", "C", TRACTION_AT(double, plant.implement.c), 0.0, 1e5, false, 1.0},
    TRACTION_CHANNEL(speed),
    TRACTION_CHANNEL(wheel_speed),
    TRACTION_CHANNEL(torque),
    TRACTION_CHANNEL(load),
    TRACTION_CHANNEL(draft),
    {"slip_controller", "kp", TRACTION_AT(double, slip_controller.kp), 0.0, 1e7, false, 1.0},
    {"slip_controller", "ki", TRACTION_AT(double, slip_controller.ki), 0.0, 1e8, true, 1.0},
    {"slip_controller", "tracking_time", TRACTION_AT(double, slip_controller.tracking_time), 0.0, 100.0, false, 1.0},
    // cutoff_hz's upper bound, the Nyquist frequency, is checked with the time step.
    {"estimator", "cutoff_hz", TRACTION_AT(double, estimator.cutoff_hz), 0.0, kInf, true, 1.0},
    {"estimator", "mass", TRACTION_AT(double, estimator.mass), 0.0, 1e5, false, 1.0},
    {"estimator.kalman", "mu_rate", TRACTION_AT(double, estimator.kalman.mu_rate), 0.0, 1e3, false, 1.0},
    {"estimator.kalman", "rho_e_rate", TRACTION_AT(double, estimator.kalman.rho_e_rate), 0.0, 1e3, false, 1.0},
    {"estimator.kalman", "settle_time", TRACTION_AT(double, estimator.kalman.settle_time), 0.0, 3600.0, true, 1.0},
    {"estimator.kalman", "change_threshold", TRACTION_AT(double, estimator.kalman.change_threshold), 0.0, 1e3, false, 1.0},
    {"estimator.kalman", "change_window", TRACTION_AT(double, estimator.kalman.change_window), 0.0, 3600.0, true, 1.0},
    {"supervisor", "period", TRACTION_AT(double, supervisor.period), 0.0, 10.0, true, 1.0},
    {"supervisor", "rho_e_slope_min_sd", TRACTION_AT(double, supervisor.rho_e_slope_min_sd), 0.0, 1.0, true, 1.0},
    {"supervisor", "rho_e_probe_step", TRACTION_AT(double, supervisor.rho_e_probe_step), 0.0, 0.5, false, 1.0},
    {"supervisor", "sigma", TRACTION_AT(double, supervisor.config.sigma), 0.0, 1.0, false, 1.0},
    {"supervisor", "rho_i", TRACTION_AT(double, supervisor.config.rho_i), 0.0, runtime::kMaxRho, false, 1.0},
    {"supervisor", "conventional_setpoint", TRACTION_AT(double, supervisor.config.conventional_setpoint), 0.0, 0.95, false, 1.0},
    {"supervisor", "collection_time", TRACTION_AT(double, supervisor.config.collection_time), 0.0, 3600.0, false, 1.0},
    {"supervisor", "delta_kappa", TRACTION_AT(double, supervisor.config.delta_kappa), 0.0, 1.0, false, 1.0},
    {"supervisor", "hold_time", TRACTION_AT(double, supervisor.config.hold_time), 0.0, 3600.0, false, 1.0},
    {"supervisor", "window_interval", TRACTION_AT(double, supervisor.config.window_interval), 0.0, runtime::kMaxWindowInterval, true, 1.0},
    {"supervisor", "replan_threshold", TRACTION_AT(double, supervisor.config.replan_threshold), 0.0, 1.0, false, 1.0},
    {"supervisor", "outlier_threshold", TRACTION_AT(double, supervisor.config.fit.outlier_threshold), 1.0, 100.0, false, 1.0},
    {"supervisor", "scale_floor", TRACTION_AT(double, supervisor.config.fit.scale_floor), 0.0, 1.0, true, 1.0},
    {"family", "margin_below", TRACTION_AT(double, family.margin_below), 0.0, 1.0, true, 1.0},
    {"family", "margin_above", TRACTION_AT(double, family.margin_above), 1.0, 3.0, false, 1.0},
    {"report", "settle_window", TRACTION_AT(double, report.settle_window), 0.0, 3600.0, true, 1.0},
    {"report", "reference_duration", TRACTION_AT(double, report.reference_duration), 0.0, 3600.0, true, 1.0},
    {"field", "sd_kpa", TRACTION_AT(double, field.sd), 0.0, 1e5, false, 1e3},
    {"field", "correlation_length", TRACTION_AT(double, field.correlation_length), 0.0, 1e5, false, 1.0},
};
const IntegerKey kIntegerKeys[] = {
    {"supervisor", "min_points", TRACTION_AT(int, supervisor.config.fit.min_points), runtime::kMinWindowPoints, kSimWindowPoints},
    {"family", "points_per_curve", TRACTION_AT(int, family.points_per_curve), calib::kMinPointsPerCurve, 10000},
    {"family", "n_curves", TRACTION_AT(int, family.n_curves), 3, runtime::kMaxCurves},
};
const BooleanKey kBooleanKeys[] = {
    {"supervisor", "enabled", TRACTION_AT(bool, supervisor.enabled)},
    {"supervisor", "rho_e_slope", TRACTION_AT(bool, supervisor.rho_e_slope)},
    {"supervisor", "rho_e_slope_in_curves", TRACTION_AT(bool, supervisor.rho_e_slope_in_curves)},
};

// A seed: a whole number a double holds exactly.
struct SeedKey {
  const char* object;
  const char* name;
  std::uint64_t& (*at)(Scenario&);
};
const SeedKey kSeedKeys[] = {
    {"", "seed", TRACTION_AT(std::uint64_t, seed)},
    {"field", "seed", TRACTION_AT(std::uint64_t, field.seed)},
};

struct StringKey {
  const char* object;
  const char* name;
  std::string& (*at)(Scenario&);
};
const StringKey kStringKeys[] = {
    {"", "name", TRACTION_AT(std::string, name)},
};

// A choice: the file's words and the values they stand for.
struct Option {
  const char* word;
  int value;
};
struct ChoiceKey {
  const char* object;
  const char* name;
  std::vector<Option> options;
  int (*get)(const Scenario&);
  void (*set)(Scenario&, int);
};
#define TRACTION_OPTION(word, value) Option{word, static_cast<int>(value)}
#define TRACTION_CHOICE(object, name, member, ...)                                                   \
  ChoiceKey {                                                                                        \
    object, name, {__VA_ARGS__}, [](const Scenario& x) { return static_cast<int>(x.member); },       \
        [](Scenario& x, int v) { x.member = static_cast<decltype(x.member)>(v); }                    \
  }
const ChoiceKey kChoiceKeys[] = {
    TRACTION_CHOICE("", "base", base, TRACTION_OPTION("default", ScenarioBase::kDefault),
                    TRACTION_OPTION("paper", ScenarioBase::kPaper)),
    TRACTION_CHOICE("plant", "traction", plant.traction, TRACTION_OPTION("family", TractionModel::kFamily),
                    TRACTION_OPTION("asabe_d497", TractionModel::kAsabeD497),
                    TRACTION_OPTION("wismer_luth", TractionModel::kWismerLuth),
                    TRACTION_OPTION("janosi_hanamoto", TractionModel::kJanosiHanamoto)),
    TRACTION_CHOICE("estimator", "method", estimator.method, TRACTION_OPTION("butterworth", EstimatorMethod::kButterworth),
                    TRACTION_OPTION("kalman", EstimatorMethod::kKalman)),
    TRACTION_CHOICE("supervisor", "lookup", supervisor.config.lookup,
                    TRACTION_OPTION("newton", runtime::LookupMethod::kHalley),
                    TRACTION_OPTION("scan", runtime::LookupMethod::kScan)),
    TRACTION_CHOICE("supervisor", "identification", supervisor.config.identification,
                    TRACTION_OPTION("single_point", runtime::Identification::kSinglePoint),
                    TRACTION_OPTION("window", runtime::Identification::kWindow)),
    TRACTION_CHOICE("family", "source", family.source, TRACTION_OPTION("soils", FamilySource::kSoils),
                    TRACTION_OPTION("generated", FamilySource::kGenerated),
                    TRACTION_OPTION("subparameters", FamilySource::kSubparameters)),
    TRACTION_CHOICE("family", "method", family.method, TRACTION_OPTION("paper", calib::Method::kPaper),
                    TRACTION_OPTION("joint", calib::Method::kJoint)),
};
#undef TRACTION_CHOICE
#undef TRACTION_OPTION

// A list of [x, y] pairs, each in the file's units over the struct's.
using Points = std::vector<std::pair<double, double>>;
struct PointsKey {
  const char* object;
  const char* name;
  Points& (*at)(Scenario&);
  double unit_x, unit_y;
  const char* form;  // what a point is, for the message
};
const PointsKey kPointsKeys[] = {
    {"field", "cone_index", TRACTION_AT(Points, field.profile), 1.0, 1e3,
     "[distance m, cone index kPa]"},
};

// The entries of "soil_schedule" (an array that replaces the base's whole).
struct ScheduleNumberKey {
  const char* name;
  double SoilChange::*at;
};
const ScheduleNumberKey kScheduleNumberKeys[] = {{"time", &SoilChange::time}, {"ramp", &SoilChange::ramp}};
constexpr const char* kScheduleSoilKey = "soil";
#undef TRACTION_CHANNEL
#undef TRACTION_AT

const char* option_word(const ChoiceKey& k, int value) {
  for (const Option& o : k.options)
    if (o.value == value) return o.word;
  throw std::logic_error(std::string("no word for a value of the scenario's key '") + k.name + "'");
}

const ChoiceKey& choice_key(const char* object, const char* name) {
  for (const ChoiceKey& k : kChoiceKeys)
    if (std::strcmp(k.object, object) == 0 && std::strcmp(k.name, name) == 0) return k;
  throw std::logic_error(std::string("the scenario's key table has no '") + name + "'");
}

void read_choice(Reader& r, const ChoiceKey& k, Scenario& sc) {
  std::string word = option_word(k, k.get(sc));
  r.string(k.name, word);
  std::string words;
  for (const Option& o : k.options) {
    if (word == o.word) {
      k.set(sc, o.value);
      return;
    }
    words += (words.empty() ? "'" : ", '") + std::string(o.word) + "'";
  }
  r.fail(r.where(k.name), "= '" + word + "' is not one of " + words);
}

void read_schedule(Reader& r, Scenario& sc) {
  const json* j = r.array("soil_schedule");
  if (!j) return;
  if (j->empty()) r.fail("key 'soil_schedule'", "must have at least one entry");
  if (j->size() > kMaxScheduleEntries)
    r.fail("key 'soil_schedule'", fmt::format("has {} entries; at most {}", j->size(), kMaxScheduleEntries));
  sc.schedule.clear();
  for (std::size_t i = 0; i < j->size(); ++i) {
    Reader e((*j)[i], fmt::format("soil_schedule[{}]", i), r.file());
    SoilChange c;
    for (const ScheduleNumberKey& k : kScheduleNumberKeys) e.number(k.name, c.*k.at, 0.0, kInf);
    e.string(kScheduleSoilKey, c.soil);
    e.finish();
    sc.schedule.push_back(c);
  }
}

// The table's keys of one object, read by its reader.
void read_keys(Reader& r, const char* object, Scenario& sc) {
  for (const NumberKey& k : kNumberKeys) {
    if (std::strcmp(k.object, object) != 0) continue;
    double x = k.at(sc) / k.unit;
    r.number(k.name, x, k.lo, k.hi, k.open_lo);
    k.at(sc) = x * k.unit;
  }
  for (const IntegerKey& k : kIntegerKeys)
    if (std::strcmp(k.object, object) == 0) r.integer(k.name, k.at(sc), k.lo, k.hi);
  for (const BooleanKey& k : kBooleanKeys)
    if (std::strcmp(k.object, object) == 0) r.boolean(k.name, k.at(sc));
  for (const SeedKey& k : kSeedKeys) {
    if (std::strcmp(k.object, object) != 0) continue;
    double x = static_cast<double>(k.at(sc));
    r.number(k.name, x, 0.0, 9007199254740992.0);
    if (x != std::floor(x)) r.fail(r.where(k.name), fmt::format("= {} must be a whole number", x));
    k.at(sc) = static_cast<std::uint64_t>(x);
  }
  for (const StringKey& k : kStringKeys)
    if (std::strcmp(k.object, object) == 0) r.string(k.name, k.at(sc));
  for (const ChoiceKey& k : kChoiceKeys)
    if (std::strcmp(k.object, object) == 0) read_choice(r, k, sc);
  for (const PointsKey& k : kPointsKeys) {
    if (std::strcmp(k.object, object) != 0) continue;
    const json* a = r.array(k.name);
    if (!a) continue;
    if (a->size() > kMaxScheduleEntries)
      r.fail(r.where(k.name), fmt::format("has {} points; at most {}", a->size(), kMaxScheduleEntries));
    Points& points = k.at(sc);
    points.clear();
    for (std::size_t i = 0; i < a->size(); ++i) {
      const json& pt = (*a)[i];
      if (!pt.is_array() || pt.size() != 2 || !pt[0].is_number() || !pt[1].is_number() ||
          !std::isfinite(pt[0].get<double>()) || !std::isfinite(pt[1].get<double>()))
        r.fail(fmt::format("key '{}[{}]'", r.child(k.name), i), std::string("must be ") + k.form);
      points.emplace_back(pt[0].get<double>() * k.unit_x, pt[1].get<double>() * k.unit_y);
    }
  }
  if (object[0] == '\0') read_schedule(r, sc);
}

// The object at a dotted path of j, made where it is missing.
json& object_at(json& j, const char* path) {
  json* at = &j;
  std::string rest = path;
  while (!rest.empty()) {
    const std::size_t dot = rest.find('.');
    at = &(*at)[rest.substr(0, dot)];
    rest = dot == std::string::npos ? std::string() : rest.substr(dot + 1);
  }
  return *at;
}

// Every key of the table, written into j. The accessors only read here.
void write_keys(json& j, const Scenario& sc) {
  Scenario& x = const_cast<Scenario&>(sc);
  for (const NumberKey& k : kNumberKeys) object_at(j, k.object)[k.name] = k.at(x) / k.unit;
  for (const IntegerKey& k : kIntegerKeys) object_at(j, k.object)[k.name] = k.at(x);
  for (const BooleanKey& k : kBooleanKeys) object_at(j, k.object)[k.name] = k.at(x);
  for (const SeedKey& k : kSeedKeys) object_at(j, k.object)[k.name] = k.at(x);
  for (const StringKey& k : kStringKeys) object_at(j, k.object)[k.name] = k.at(x);
  for (const ChoiceKey& k : kChoiceKeys) object_at(j, k.object)[k.name] = option_word(k, k.get(sc));
  for (const PointsKey& k : kPointsKeys) {
    json points = json::array();
    for (const auto& [px, py] : k.at(x)) points.push_back({px / k.unit_x, py / k.unit_y});
    object_at(j, k.object)[k.name] = points;
  }
  json schedule = json::array();
  for (const SoilChange& c : sc.schedule) {
    json e;
    for (const ScheduleNumberKey& k : kScheduleNumberKeys) e[k.name] = c.*k.at;
    e[kScheduleSoilKey] = c.soil;
    schedule.push_back(e);
  }
  j["soil_schedule"] = schedule;
}

// The keys of one soil, read and written from this table as the scenario's are.
struct SoilKey {
  const char* object;  // "" or "track"
  const char* name;
  double& (*at)(Soil&);
  double lo, hi;
  bool open_lo;
  double unit;
};
#define TRACTION_AT(member) [](Soil& x) -> double& { return x.member; }
const SoilKey kSoilKeys[] = {
    {"", "a0", TRACTION_AT(q.a0), 0.0, 1000.0, false, 1.0},
    {"", "c0", TRACTION_AT(q.c0), 0.0, 1000.0, false, 1.0},
    {"", "b0", TRACTION_AT(q.b0), 0.0, 1000.0, false, 1.0},
    {"", "c1", TRACTION_AT(q.c1), 0.0, 1000.0, false, 1.0},
    {"", "b1", TRACTION_AT(q.b1), 0.0, 1000.0, false, 1.0},
    {"", "d", TRACTION_AT(q.d), 0.0, 1000.0, false, 1.0},
    {"", "rho_e", TRACTION_AT(rho_e), 0.0, runtime::kMaxRho, false, 1.0},
    {"", "draft_factor", TRACTION_AT(draft_factor), 0.0, 10.0, true, 1.0},
    {"", "cone_index_kpa", TRACTION_AT(cone_index), 0.0, 1e5, false, 1e3},
    {"track", "cohesion_kpa", TRACTION_AT(track.cohesion), 0.0, 1e4, false, 1e3},
    {"track", "friction_angle_deg", TRACTION_AT(track.friction_angle), 0.0, 60.0, false, 1.0 / kDegPerRad},
    {"track", "shear_modulus_m", TRACTION_AT(track.shear_modulus), 0.0, 1.0, true, 1.0},
    {"track", "k_c", TRACTION_AT(track.k_c), 0.0, 1e6, false, 1e3},
    {"track", "k_phi", TRACTION_AT(track.k_phi), 0.0, 1e7, false, 1e3},
    {"track", "n", TRACTION_AT(track.n), 0.0, 3.0, true, 1.0},
};
#undef TRACTION_AT

void read_soil_keys(Reader& r, const char* object, Soil& soil) {
  for (const SoilKey& k : kSoilKeys) {
    if (std::strcmp(k.object, object) != 0) continue;
    double x = k.at(soil) / k.unit;
    r.number(k.name, x, k.lo, k.hi, k.open_lo);
    k.at(soil) = x * k.unit;
  }
}

json soil_json(const Soil& soil) {
  Soil& x = const_cast<Soil&>(soil);  // the accessors only read here
  json j;
  for (const SoilKey& k : kSoilKeys) (k.object[0] == '\0' ? j : j[k.object])[k.name] = k.at(x) / k.unit;
  return j;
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
  read_soil_keys(r, "", soil);
  if (const json* t = r.object("track")) {
    Reader k(*t, r.child("track"), file);
    read_soil_keys(k, "track", soil);
    k.finish();
    if (!(soil.track.k_c > 0.0 || soil.track.k_phi > 0.0)) k.fail("key '" + r.child("track") + "'", "needs k_c > 0 or k_phi > 0");
  }
  r.finish();
  const double bias = runtime::kappa_prime(soil.q, 0.0);
  if (!(std::fabs(bias) <= kCurveBiasTolerance))
    r.fail("soil '" + path + "'", fmt::format("has kappa'(0) = a0 - c0 - c1 = {:.6g}: the curve must be bias-free "
                                              "(the bias is rho_e)", bias));
}

// The plant: vehicle, tyre, drive and implement.
void read_plant(Reader& r, const std::string& file, Scenario& sc) {
  PlantParams& p = sc.plant;
  if (const json* j = r.object("plant")) {
    Reader m(*j, "plant", file);
    read_keys(m, "plant", sc);
    if (const json* t = m.object("track")) {
      Reader k(*t, "plant.track", file);
      read_keys(k, "plant.track", sc);
      k.finish();
    }
    m.finish();
  }
  if (const json* j = r.object("vehicle")) {
    Reader v(*j, "vehicle", file);
    read_keys(v, "vehicle", sc);
    v.finish();
  }
  if (const json* j = r.object("tyre")) {
    Reader t(*j, "tyre", file);
    read_keys(t, "tyre", sc);
    t.finish();
  }
  if (const json* j = r.object("drive")) {
    Reader d(*j, "drive", file);
    read_keys(d, "drive", sc);
    d.finish();
  }
  if (const json* j = r.object("implement")) {
    Reader m(*j, "implement", file);
    read_keys(m, "implement", sc);
    m.finish();
    if (!(p.implement.b > 0.0 || p.implement.c > 0.0))
      m.fail("key 'implement'", "needs B > 0 or C > 0: a draft that does not grow with speed leaves the speed undetermined");
  }
}

void read_supervisor(Reader& r, const std::string& file, Scenario& sc) {
  SupervisorSpec& sup = sc.supervisor;
  if (const json* j = r.object("supervisor")) {
    Reader s(*j, "supervisor", file);
    read_keys(s, "supervisor", sc);
    s.finish();
    const double steps = sup.period / sc.time_step;
    if (std::fabs(steps - std::round(steps)) > 1e-6)
      s.fail("key 'supervisor.period'", fmt::format("= {} must be a multiple of time_step = {}", sup.period, sc.time_step));
  }
}

void read_family(Reader& r, const std::string& file, Scenario& sc) {
  FamilySpec& fam = sc.family;
  if (const json* j = r.object("family")) {
    Reader f(*j, "family", file);
    read_keys(f, "family", sc);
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
}

// "field": {"cone_index": [[distance m, kPa], ...], "sd_kpa", "correlation_length", "seed"}.
void read_field(Reader& r, const std::string& file, Scenario& sc) {
  const json* j = r.object("field");
  if (!j) return;
  Reader f(*j, "field", file);
  read_keys(f, "field", sc);
  f.finish();
  if (sc.field.profile.empty() && sc.field.sd > 0.0)
    f.fail("key 'field.sd_kpa'", "needs the profile 'field.cone_index' it varies around");
}

// The field's random part, drawn once every key is read (over the run's whole reach).
void make_scenario_field(const Reader& r, Scenario& sc) {
  ConeIndexField& f = sc.field;
  if (!f.enabled()) {
    ConeIndexField none;
    none.sd = f.sd;
    none.correlation_length = f.correlation_length;
    none.seed = f.seed;
    f = none;
    return;
  }
  try {
    f = make_field(f.profile, f.sd, f.correlation_length, f.seed, sc.duration * kMaxFieldSpeed);
  } catch (const std::invalid_argument& e) {
    r.fail("key 'field'", e.what());
  }
}

// The loop around the runtime: sensors, slip controller, estimator, and the report.
void read_loop(Reader& r, const std::string& file, Scenario& sc) {
  if (const json* j = r.object("sensors")) {
    Reader s(*j, "sensors", file);
    for (const char* ch : {"speed", "wheel_speed", "torque", "load", "draft"}) {
      if (const json* c = s.object(ch)) {
        Reader t(*c, s.child(ch), file);
        read_keys(t, ("sensors." + std::string(ch)).c_str(), sc);
        t.finish();
      }
    }
    s.finish();
  }
  if (const json* j = r.object("slip_controller")) {
    Reader s(*j, "slip_controller", file);
    read_keys(s, "slip_controller", sc);
    s.finish();
  }
  if (const json* j = r.object("estimator")) {
    Reader s(*j, "estimator", file);
    read_keys(s, "estimator", sc);
    if (!(sc.estimator.cutoff_hz <= 0.5 / sc.time_step))
      s.fail(s.where("cutoff_hz"), fmt::format("= {} must be at most the Nyquist frequency 0.5 / time_step = {}",
                                               sc.estimator.cutoff_hz, 0.5 / sc.time_step));
    if (const json* k = s.object("kalman")) {
      Reader t(*k, "estimator.kalman", file);
      read_keys(t, "estimator.kalman", sc);
      t.finish();
    }
    s.finish();
  }
  if (const json* j = r.object("report")) {
    Reader s(*j, "report", file);
    read_keys(s, "report", sc);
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
  read_keys(r, "", sc);
  read_plant(r, file, sc);
  // The supervisor before the soils: soils fitted from the published rows use its sigma
  // for the reported optimum, and the tyre's rho_i.
  read_supervisor(r, file, sc);
  read_family(r, file, sc);
  read_soils(r, file, sc);
  read_field(r, file, sc);
  read_loop(r, file, sc);
  r.finish();
  make_scenario_field(r, sc);
  check_scenario(r, sc);
}

const Scenario& builtin_scenario(ScenarioBase base) {
  // Each read over the struct's values with no soils, so that it holds its own alone.
  const auto read = [](const char* text, const char* file, ScenarioBase b) {
    Scenario sc;
    sc.soils.clear();
    sc.base = b;
    read_scenario(io::parse_json(text, file), file, sc);
    return sc;
  };
  static const Scenario defaults = read(detail::kDefaultScenarioJson, "tractor_6t5.json", ScenarioBase::kDefault);
  static const Scenario paper = read(detail::kPaperScenarioJson, "paper.json", ScenarioBase::kPaper);
  return base == ScenarioBase::kPaper ? paper : defaults;
}

// The key "base": its words name the built-in scenarios.
const ChoiceKey& base_key() { return choice_key("", "base"); }

}  // namespace

const char* estimator_method_name(EstimatorMethod m) {
  return option_word(choice_key("estimator", "method"), static_cast<int>(m));
}

const std::string& default_scenario_text() {
  static const std::string text = detail::kDefaultScenarioJson;
  return text;
}

std::vector<std::string> builtin_scenario_names() {
  std::vector<std::string> names;
  for (const Option& o : base_key().options) names.emplace_back(o.word);
  return names;
}

Scenario parse_scenario(const std::string& json_text, const std::string& name) {
  const json root = io::parse_json(json_text, name);
  // The base first: the file's other keys are merged over it. A bad "base" is reported
  // by the reader below, as any bad key.
  ScenarioBase base = ScenarioBase::kDefault;
  if (root.is_object() && root.contains("base") && root["base"].is_string())
    for (const Option& o : base_key().options)
      if (root["base"].get<std::string>() == o.word) base = static_cast<ScenarioBase>(o.value);
  Scenario sc = builtin_scenario(base);
  read_scenario(root, name, sc);
  return sc;
}

Scenario default_scenario() { return builtin_scenario(ScenarioBase::kDefault); }

Scenario paper_scenario() { return builtin_scenario(ScenarioBase::kPaper); }

std::string paper_reference_mismatch(const Scenario& sc, const std::string& soil) {
  const json mine = scenario_json(sc);
  const json paper = scenario_json(paper_scenario());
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
  for (const Option& o : base_key().options)
    if (path == o.word) return builtin_scenario(static_cast<ScenarioBase>(o.value));
  Scenario sc = parse_scenario(io::read_input_file(path), path);
  sc.file = path;
  return sc;
}

json scenario_json(const Scenario& sc) {
  json j;
  write_keys(j, sc);
  for (const auto& [name, soil] : sc.soils) j["soils"][name] = soil_json(soil);
  const FamilySpec& f = sc.family;
  json sub;
  for (int i = 0; i < runtime::kParamCount; ++i)
    sub[runtime::kParamNames[i]] = {f.subparameters.sub[i][0], f.subparameters.sub[i][1], f.subparameters.sub[i][2]};
  sub["n"] = f.subparameters.n;
  sub["s1"] = f.subparameters.s1;
  j["family"]["subparameters"] = sub;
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
