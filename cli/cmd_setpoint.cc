// calibrate setpoint: what the embedded runtime, with a family (--calibration or the
// built-in table), would do with one estimated operating point (look-up, then the
// optimal set-point), as JSON. It runs exactly the runtime's code in double; nothing
// here re-implements it.

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "calibration_source.hpp"
#include "commands.hpp"
#include "traction/calib/delta_method.hpp"
#include "traction/calib/setpoint_answer.hpp"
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

}  // namespace

int run_setpoint(const SetpointArgs& args) {
  if (!args.quiet && args.slip > 1.0 && args.slip <= 100.0) {
    std::fprintf(stderr, "calibrate setpoint: note: slip %g is above 1; slip is a fraction (%g %% is %g)\n",
                 args.slip, args.slip, args.slip / 100.0);
  }
  calib::CalibrationFile table;
  try {
    table = load_calibration(args.calibration);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
  const rt::Family<double> family = rt::Family<double>::make(table.calibration);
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
  out["family"] = {{"status", rt::status_name(family.status())},
                   {"n", family.size()},
                   {"s1", family.slip_max()},
                   {"min_slip", family.min_slip()},
                   {"min_spread", family.min_spread()},
                   {"model", rt::model_name(table.model)},
                   {"method", table.method},
                   {"input_sha256", table.input_sha256},
                   {"source", table.file}};
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace traction::cli
