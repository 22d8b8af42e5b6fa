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
#include "setpoint_answer.hpp"
#include "traction/calib/delta_method.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/status.hpp"

namespace traction::cli {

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

// The standard errors of the set-point and of the looked-up index from the table's
// subparameter covariance (calib/delta_method.hpp), with the search at its finest
// tolerance so that the differences are the family's, not the search's.
json uncertainty_json(const calib::CalibrationFile& table, const SetpointArgs& args, const Answer& a) {
  json u;
  u["method"] = "delta method: sqrt(g^T C g), C the subparameters' covariance given the reference curves' indices, "
                "g by central differences of the look-up and set-point search along its principal axes";
  auto unavailable = [&](const std::string& why) {
    u["setpoint_std_error"] = nullptr;
    u["index_std_error"] = nullptr;
    u["message"] = why;
    return u;
  };
  if (a.status != rt::Status::kOk) return unavailable("no set-point");
  if (!table.covariance) return unavailable(table.covariance_message);
  rt::SetpointOptions<double> fine = search_options(args.search);
  fine.tolerance = rt::min_setpoint_tolerance<double>();
  const calib::DeltaMethodResult d =
      calib::delta_method(table.calibration, *table.covariance, [&](const rt::Calibration<double>& cal) {
        const rt::Family<double> f = rt::Family<double>::make(cal);
        std::optional<std::vector<double>> y;
        if (!f.ok()) return y;
        const Answer b = answer(f, args.slip, args.kappa, args.rho_e, args.rho_i, args.sigma,
                                lookup_method(args.lookup), fine);
        if (b.status == rt::Status::kOk) y = std::vector<double>{b.setpoint.setpoint, b.lookup.index};
        return y;
      });
  if (!d.available) return unavailable(d.message);
  u["setpoint_std_error"] = d.std_error[0];
  u["index_std_error"] = d.std_error[1];
  u["evaluations"] = d.evaluations;
  return u;
}

}  // namespace

runtime::LookupMethod lookup_method(const std::string& name) {
  return name == "scan" ? runtime::LookupMethod::kScan : runtime::LookupMethod::kNewton;
}

runtime::SetpointOptions<double> search_options(const std::string& name) {
  runtime::SetpointOptions<double> opt;
  opt.method = name == "golden" ? runtime::SearchMethod::kGoldenSection : runtime::SearchMethod::kNewton;
  return opt;
}

Answer answer(const runtime::Family<double>& family, double slip, double kappa, double rho_e,
              double rho_i, double sigma, runtime::LookupMethod lm,
              const runtime::SetpointOptions<double>& so) {
  Answer a;
  a.lookup = runtime::lookup_curve(family, {slip, kappa, rho_e}, lm);
  a.status = a.lookup.status;
  if (a.lookup.upd_con()) {
    a.setpoint = runtime::optimal_setpoint(
        runtime::SetpointInput<double>{a.lookup.params, rho_e, rho_i, sigma, family.slip_max()}, so);
    a.status = a.setpoint.status;
  }
  return a;
}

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
                  {"sigma", args.sigma}};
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
