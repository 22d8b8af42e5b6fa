// calibrate setpoint: what the embedded runtime, with a family (--calibration or the
// built-in table), would do with one estimated operating point (look-up, then the
// optimal set-point), as JSON; with --points FILE the same for every row of a file, as
// CSV with the same fields. It runs exactly the runtime's code in double; nothing
// here re-implements it.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <exception>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "calibration_source.hpp"
#include "commands.hpp"
#include "traction/calib/delta_method.hpp"
#include "traction/calib/operating_points_csv.hpp"
#include "traction/calib/setpoint_answer.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/io/provenance.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/status.hpp"

namespace traction::cli {

using calib::Answer;
using calib::answer;
using calib::lookup_method;
using calib::search_options;

namespace {

namespace rt = traction::runtime;
using json = nlohmann::ordered_json;  // keys in the order written: upd_con first

json params_json(const rt::CurveParams<double>& q) {
  json p = json::object();
  for (int i = 0; i < rt::kParamCount; ++i) p[rt::kParamNames[i]] = q[i];
  return p;
}

// JSON has no NaN or infinity; an input that is one is shown as its text.
json number_or_text(double x) {
  if (std::isfinite(x)) return x;
  return std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
}

// The set-point and the looked-up index of `args` with another calibration or operating
// point, the search at its finest tolerance so that differences are the inputs', not the
// search's; none where the family or the set-point fails.
struct FineSetpoint {
  const SetpointArgs& args;
  rt::SetpointOptions<double> fine;
  std::optional<std::vector<double>> operator()(const rt::Calibration<double>& cal, double slip, double kappa,
                                                double rho_e) const {
    const rt::Family<double> f = rt::Family<double>::make(cal);
    std::optional<std::vector<double>> y;
    if (!f.ok()) return y;
    const Answer b = answer(f, slip, kappa, rho_e, args.rho_i, args.sigma, lookup_method(args.lookup), fine);
    if (b.status == rt::Status::kOk) y = std::vector<double>{b.setpoint.setpoint, b.lookup.index};
    return y;
  }
};

// The independent parts of the standard errors found so far: their variances add.
struct ErrorParts {
  json parts = json::object();        // per part {setpoint, index}, null when unavailable
  std::vector<std::string> missing;   // why each null part is missing
  std::vector<std::string> caveats;   // what a part that is given may not hold
  double var_sp = 0.0, var_index = 0.0;
  int evaluations = 0;
};

// The calibration's part, from the table's subparameter covariance (calib/delta_method.hpp).
void add_calibration_part(const calib::CalibrationFile& table, const SetpointArgs& args, const FineSetpoint& at,
                          ErrorParts& e) {
  if (!table.covariance) {
    e.parts["calibration"] = nullptr;
    e.missing.push_back("the calibration's: " + table.covariance_message);
    return;
  }
  const calib::DeltaMethodResult d = calib::delta_method(
      table.calibration, *table.covariance,
      [&](const rt::Calibration<double>& cal) { return at(cal, args.slip, args.kappa, args.rho_e); });
  e.evaluations = d.evaluations;
  if (!d.available) {
    e.parts["calibration"] = nullptr;
    e.missing.push_back("the calibration's: " + d.message);
    return;
  }
  e.parts["calibration"] = {{"setpoint", d.std_error[0]}, {"index", d.std_error[1]}};
  if (!d.caveat.empty()) e.caveats.push_back("the calibration's part may understate: " + d.caveat);
  e.var_sp += d.std_error[0] * d.std_error[0];
  e.var_index += d.std_error[1] * d.std_error[1];
}

// The part of each operating-point estimate given a standard error, by central
// differences of the same look-up and search (step kDeltaStep standard errors).
void add_input_parts(const calib::CalibrationFile& table, const SetpointArgs& args, const FineSetpoint& at,
                     ErrorParts& e) {
  const struct {
    const char* name;
    double sd;
    int which;
  } inputs[] = {{"slip", args.slip_sd, 0}, {"kappa", args.kappa_sd, 1}, {"rho_e", args.rho_e_sd, 2}};
  for (const auto& in : inputs) {
    if (!(in.sd > 0.0)) continue;
    const double h = calib::kDeltaStep * in.sd;
    std::optional<std::vector<double>> side[2];
    for (int sgn = 0; sgn < 2; ++sgn) {
      double x[3] = {args.slip, args.kappa, args.rho_e};
      x[in.which] += sgn == 0 ? h : -h;
      side[sgn] = at(table.calibration, x[0], x[1], x[2]);
    }
    if (!side[0] || !side[1]) {
      e.parts[in.name] = nullptr;
      e.missing.push_back(fmt::format("{}'s: the set-point fails when {} moves by {} of its standard error", in.name,
                                      in.name, calib::kDeltaStep));
      continue;
    }
    const double g_sp = ((*side[0])[0] - (*side[1])[0]) / (2.0 * h);
    const double g_index = ((*side[0])[1] - (*side[1])[1]) / (2.0 * h);
    e.parts[in.name] = {{"setpoint", std::fabs(g_sp) * in.sd}, {"index", std::fabs(g_index) * in.sd}};
    e.var_sp += g_sp * g_sp * in.sd * in.sd;
    e.var_index += g_index * g_index * in.sd * in.sd;
  }
}

// The standard errors of the set-point and of the looked-up index: the calibration's
// part and the operating-point estimates' parts, independent, so their variances add.
// `parts` says which it holds.
json uncertainty_json(const calib::CalibrationFile& table, const SetpointArgs& args, const Answer& a) {
  json u;
  u["method"] = "delta method: sqrt(g^T C g), C the subparameters' covariance given the reference curves' indices, "
                "g by central differences of the look-up and set-point search along its principal axes; plus "
                "(d setpoint / d x)^2 sd_x^2 for each input x given --slip-sd, --kappa-sd or --rho-e-sd";
  const auto none = [&](const std::string& why) {
    u["setpoint_std_error"] = nullptr;
    u["index_std_error"] = nullptr;
    u["message"] = why;
    return u;
  };
  if (a.status != rt::Status::kOk) return none("no set-point");
  FineSetpoint at{args, search_options(args.search)};
  at.fine.tolerance = rt::min_setpoint_tolerance<double>();
  ErrorParts e;
  add_calibration_part(table, args, at, e);
  add_input_parts(table, args, at, e);
  std::vector<std::string> holds;
  for (const auto& [name, part] : e.parts.items())
    if (!part.is_null()) holds.push_back(name);
  std::string message;
  for (std::size_t i = 0; i < e.missing.size(); ++i) message += (i ? "; " : "without ") + e.missing[i];
  for (const std::string& c : e.caveats) message += (message.empty() ? "" : "; ") + c;
  if (holds.empty()) {
    none(message);
  } else {
    u["setpoint_std_error"] = std::sqrt(e.var_sp);
    u["index_std_error"] = std::sqrt(e.var_index);
    if (!message.empty()) u["message"] = message;
  }
  u["holds"] = holds;
  u["parts"] = e.parts;
  if (e.evaluations > 0) u["evaluations"] = e.evaluations;
  return u;
}

// The answer for the operating point of `args`: every field of the single-point JSON.
json point_json(const calib::CalibrationFile& table, const rt::Family<double>& family, const SetpointArgs& args) {
  const rt::SetpointOptions<double> so = search_options(args.search);
  const Answer a = answer(family, args.slip, args.kappa, args.rho_e, args.rho_i, args.sigma,
                          lookup_method(args.lookup), so);
  const bool found = a.lookup.upd_con();
  const bool ok = a.status == rt::Status::kOk;

  json out;
  out["upd_con"] = ok ? 1 : 0;
  out["status"] = rt::status_name(a.status);
  out["reason"] = rt::status_message(a.status);
  out["index"] = found ? json(a.lookup.index) : json(nullptr);
  out["params"] = found ? params_json(a.lookup.params) : json(nullptr);
  out["setpoint"] = ok ? json(a.setpoint.setpoint) : json(nullptr);
  out["s0"] = ok ? json(a.setpoint.s0) : json(nullptr);
  out["kappa_at_setpoint"] = ok ? json(a.setpoint.kappa) : json(nullptr);
  out["eta_t_at_setpoint"] = ok ? json(a.setpoint.efficiency) : json(nullptr);
  out["uncertainty"] = uncertainty_json(table, args, a);
  out["input"] = {{"slip", number_or_text(args.slip)},   {"kappa", number_or_text(args.kappa)},
                  {"rho_e", number_or_text(args.rho_e)}, {"rho_i", args.rho_i},
                  {"sigma", args.sigma},
                  {"slip_sd", args.slip_sd},
                  {"kappa_sd", args.kappa_sd},
                  {"rho_e_sd", args.rho_e_sd}};
  out["lookup"] = {{"method", args.lookup},
                   {"status", rt::status_name(a.lookup.status)},
                   {"evaluations", a.lookup.evaluations}};
  out["search"] = {{"method", args.search},
                   {"tolerance", so.tolerance},
                   {"status", found ? rt::status_name(a.setpoint.status) : "not_run"},
                   {"evaluations", a.setpoint.evaluations}};
  return out;
}

json family_json(const calib::CalibrationFile& table, const rt::Family<double>& family) {
  return {{"status", rt::status_name(family.status())},
          {"n", family.size()},
          {"s1", family.slip_max()},
          {"min_slip", family.min_slip()},
          {"min_spread", family.min_spread()},
          {"model", rt::model_name(table.model)},
          {"method", table.method},
          {"input_sha256", table.input_sha256},
          {"source", table.file}};
}

// The CSV columns of --points: the fields of point_json, nested ones flattened.
struct BatchColumn {
  const char* name;
  const char* path;  // JSON pointer into point_json
};
std::vector<BatchColumn> batch_columns() {
  std::vector<BatchColumn> c = {{"line", ""},
                                {"slip", "/input/slip"},
                                {"kappa", "/input/kappa"},
                                {"rho_e", "/input/rho_e"},
                                {"rho_i", "/input/rho_i"},
                                {"sigma", "/input/sigma"},
                                {"slip_sd", "/input/slip_sd"},
                                {"kappa_sd", "/input/kappa_sd"},
                                {"rho_e_sd", "/input/rho_e_sd"},
                                {"upd_con", "/upd_con"},
                                {"status", "/status"},
                                {"reason", "/reason"},
                                {"index", "/index"}};
  static const std::vector<std::string> params = [] {
    std::vector<std::string> v;
    for (int i = 0; i < rt::kParamCount; ++i) v.push_back(std::string("/params/") + rt::kParamNames[i]);
    return v;
  }();
  for (int i = 0; i < rt::kParamCount; ++i) c.push_back({rt::kParamNames[i], params[static_cast<std::size_t>(i)].c_str()});
  const BatchColumn rest[] = {{"setpoint", "/setpoint"},
                              {"s0", "/s0"},
                              {"kappa_at_setpoint", "/kappa_at_setpoint"},
                              {"eta_t_at_setpoint", "/eta_t_at_setpoint"},
                              {"setpoint_std_error", "/uncertainty/setpoint_std_error"},
                              {"index_std_error", "/uncertainty/index_std_error"},
                              {"uncertainty_holds", "/uncertainty/holds"},
                              {"uncertainty_message", "/uncertainty/message"},
                              {"uncertainty_evaluations", "/uncertainty/evaluations"},
                              {"setpoint_std_error_calibration", "/uncertainty/parts/calibration/setpoint"},
                              {"setpoint_std_error_slip", "/uncertainty/parts/slip/setpoint"},
                              {"setpoint_std_error_kappa", "/uncertainty/parts/kappa/setpoint"},
                              {"setpoint_std_error_rho_e", "/uncertainty/parts/rho_e/setpoint"},
                              {"lookup_method", "/lookup/method"},
                              {"lookup_status", "/lookup/status"},
                              {"lookup_evaluations", "/lookup/evaluations"},
                              {"search_method", "/search/method"},
                              {"search_tolerance", "/search/tolerance"},
                              {"search_status", "/search/status"},
                              {"search_evaluations", "/search/evaluations"}};
  c.insert(c.end(), std::begin(rest), std::end(rest));
  return c;
}

// One CSV cell of a JSON value: a number as the JSON writes it (the same digits, so the
// same double), a text quoted when it must be, a list joined by spaces, null or absent empty.
std::string cell(const json& v) {
  if (v.is_null()) return "";
  if (v.is_array()) {
    std::string out;
    for (const json& x : v) out += (out.empty() ? "" : " ") + x.get<std::string>();
    return out;
  }
  if (!v.is_string()) return v.dump();
  const std::string& s = v.get_ref<const std::string&>();
  if (s.find_first_of(",\"\n\r#") == std::string::npos) return s;
  std::string out = "\"";
  for (char ch : s) out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

json at(const json& j, const char* path) {
  const json::json_pointer p(path);
  return j.contains(p) ? j.at(p) : json(nullptr);
}

int run_batch(const SetpointArgs& args, const calib::CalibrationFile& table, const rt::Family<double>& family) {
  io::OutputSet outputs;
  outputs.add_input(args.points);
  if (!args.calibration.empty()) outputs.add_input(args.calibration);
  if (!args.out.empty()) outputs.check(args.out);
  const std::vector<calib::OperatingPoint> points = calib::read_operating_points_csv(args.points);
  const std::vector<BatchColumn> columns = batch_columns();
  const json fam = family_json(table, family);
  std::string text = io::provenance_comment(args.provenance) +
                     fmt::format("# family: {}\n# one row per operating point of {}; slips, set-points, s0 and eta_t as fractions\n",
                                 fam.dump(), args.points);
  for (std::size_t k = 0; k < columns.size(); ++k) text += (k ? "," : "") + std::string(columns[k].name);
  text += "\n";
  SetpointArgs row = args;
  for (const calib::OperatingPoint& p : points) {
    row.slip = p.slip;
    row.kappa = p.kappa;
    row.rho_e = p.rho_e;
    row.rho_i = p.rho_i.value_or(args.rho_i);
    row.sigma = p.sigma.value_or(args.sigma);
    row.slip_sd = p.slip_sd.value_or(args.slip_sd);
    row.kappa_sd = p.kappa_sd.value_or(args.kappa_sd);
    row.rho_e_sd = p.rho_e_sd.value_or(args.rho_e_sd);
    const json j = point_json(table, family, row);
    text += std::to_string(p.line);
    for (std::size_t k = 1; k < columns.size(); ++k) text += "," + cell(at(j, columns[k].path));
    text += "\n";
  }
  if (args.out.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return std::fflush(stdout) == 0 ? 0 : 1;
  }
  outputs.stage(args.out, text);
  outputs.commit();
  return 0;
}

}  // namespace

int run_setpoint(const SetpointArgs& args) {
  const bool batch = !args.points.empty();
  if (!batch && !args.quiet && args.slip > 1.0 && args.slip <= 100.0) {
    std::fprintf(stderr, "calibrate setpoint: note: slip %g is above 1; slip is a fraction (%g %% is %g)\n",
                 args.slip, args.slip, args.slip / 100.0);
  }
  try {
    const calib::CalibrationFile table = load_calibration(args.calibration);
    const rt::Family<double> family = rt::Family<double>::make(table.calibration);
    if (batch) return run_batch(args, table, family);
    json out = point_json(table, family, args);
    out["family"] = family_json(table, family);
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace traction::cli
