// The options of a calibration in the tool's terms (calibration_request.hpp).

#include "traction/calib/calibration_request.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <optional>
#include <stdexcept>

#include "traction/io/errors.hpp"
#include "traction/io/number.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/thread_pool.hpp"

namespace traction::calib {

namespace {

// The index of a parameter name (a0, c0, b0, c1, b1, d), or -1.
int param_index(const std::string& name) {
  for (int i = 0; i < runtime::kParamCount; ++i)
    if (name == runtime::kParamNames[i]) return i;
  return -1;
}

std::optional<double> number(const std::string& text, bool allow_inf) {
  if (allow_inf && text == "inf") return std::numeric_limits<double>::infinity();
  return io::parse_finite_number(text);
}

// Splits "NAME=VALUE,NAME=VALUE" and calls take(option, index, value) for each item;
// the reason in `error` when an item has no '=' or an unknown name.
template <class Take>
bool for_each_item(const std::string& list, const char* option, std::string& error, Take take) {
  std::size_t at = 0;
  while (at <= list.size()) {
    const std::size_t end = std::min(list.find(',', at), list.size());
    const std::string item = list.substr(at, end - at);
    const std::size_t eq = item.find('=');
    const int i = eq == std::string::npos ? -1 : param_index(item.substr(0, eq));
    if (i < 0) {
      error = fmt::format("{} '{}': expected NAME=... with NAME one of a0, c0, b0, c1, b1, d", option, item);
      return false;
    }
    if (!take(i, item.substr(eq + 1), item)) return false;
    at = end + 1;
  }
  return true;
}

bool apply_fit_controls(const CalibrationRequest& args, fit::CurveFitOptions& o, std::string& error) {
  const bool paper_model = args.model == "two_exponential";
  auto in_model = [&](int i, const char* option) {
    if (i == runtime::kD && paper_model) {
      error = fmt::format("{}: d is not a parameter of the model two_exponential (use --model "
                          "two_exponential_linear or auto)", option);
      return false;
    }
    return true;
  };
  if (!args.fix.empty() && !for_each_item(args.fix, "--fix", error, [&](int i, const std::string& v, const std::string& item) {
        const std::optional<double> x = number(v, false);
        if (!x) {
          error = fmt::format("--fix '{}': '{}' is not a finite number", item, v);
          return false;
        }
        o.fixed[i] = *x;
        return in_model(i, "--fix");
      })) {
    return false;
  }
  if (!args.bounds.empty() &&
      !for_each_item(args.bounds, "--bounds", error, [&](int i, const std::string& v, const std::string& item) {
        const std::size_t colon = v.find(':');
        const std::optional<double> lo = colon == std::string::npos ? std::nullopt : number(v.substr(0, colon), false);
        const std::optional<double> hi = colon == std::string::npos ? std::nullopt : number(v.substr(colon + 1), true);
        if (!lo || !hi) {
          error = fmt::format("--bounds '{}': expected NAME=LOWER:UPPER, numbers (UPPER may be inf)", item);
          return false;
        }
        o.lower[i] = *lo;
        o.upper[i] = *hi;
        return in_model(i, "--bounds");
      })) {
    return false;
  }
  std::string why;
  if (!o.IsValid(&why)) {
    error = "--fix/--bounds: " + why;
    return false;
  }
  return true;
}

bool apply_starts(const CalibrationRequest& args, fit::CurveFitOptions& o,
                  std::map<std::string, std::array<std::optional<double>, runtime::kParamCount>>& per_curve,
                  std::string& error) {
  for (const std::string& value : args.start) {
    const std::size_t colon = value.rfind(':');
    const std::string label = colon == std::string::npos ? "" : value.substr(0, colon);
    if (colon != std::string::npos && label.empty()) {
      error = fmt::format("--start '{}': expected LABEL:NAME=VALUE,... or NAME=VALUE,...", value);
      return false;
    }
    auto& target = label.empty() ? o.user_start : per_curve[label];
    if (!for_each_item(value.substr(colon == std::string::npos ? 0 : colon + 1), "--start", error,
                       [&](int i, const std::string& v, const std::string& item) {
                         const std::optional<double> x = number(v, false);
                         if (!x || *x < 0.0) {
                           error = fmt::format("--start '{}': '{}' is not a finite number >= 0", item, v);
                           return false;
                         }
                         if (i == runtime::kD && args.model == "two_exponential") {
                           error = "--start: d is not a parameter of the model two_exponential";
                           return false;
                         }
                         target[i] = *x;
                         return true;
                       })) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool calibration_options(const CalibrationRequest& request, CalibrationOptions& options, std::string& error) {
  if (request.method != "joint" && request.method != "paper") {
    error = fmt::format("method '{}': expected paper or joint", request.method);
    return false;
  }
  if (request.model != "two_exponential" && request.model != "two_exponential_linear" && request.model != "auto") {
    error = fmt::format("model '{}': expected two_exponential, two_exponential_linear or auto", request.model);
    return false;
  }
  options.method = request.method == "joint" ? Method::kJoint : Method::kPaper;
  options.model = request.model == "two_exponential_linear" ? runtime::CurveModel::kTwoExponentialLinear
                                                            : runtime::CurveModel::kTwoExponential;
  options.fit.solver.max_iterations = request.max_iterations;
  options.fit.random_starts = request.starts;
  options.fit.seed = request.seed;
  options.provenance = request.provenance;
  return apply_fit_controls(request, options.fit, error) &&
         apply_starts(request, options.fit, options.curve_start, error);
}

CalibrationResult run_calibration(const CurveSet& set, const CalibrationRequest& request,
                                  const std::function<void(const std::string&)>& progress,
                                  const std::function<void(const std::string&)>& phase_done) {
  CalibrationOptions opts;
  if (std::string why; !calibration_options(request, opts, why)) throw std::invalid_argument(why);
  for (const auto& start : opts.curve_start) {
    const std::string& label = start.first;
    if (std::none_of(set.curves.begin(), set.curves.end(), [&](const ReferenceCurve& c) { return c.label == label; }))
      throw io::InputError(set.file, 0, fmt::format("--start names the curve '{}', which the file does not have", label));
  }
  opts.progress = progress;
  opts.phase_done = phase_done;
  fit::ThreadPool pool(request.jobs > 0 ? request.jobs : fit::ThreadPool::hardware_threads());
  opts.fit.pool = &pool;
  return request.model == "auto" ? calibrate_auto_model(set, opts) : calibrate(set, opts);
}

nlohmann::json calibration_report(const CalibrationResult& r, const CurveSet& set) {
  nlohmann::json report = calibration_report(r);
  if (r.has_family) {
    const ModelScore family = score_model(set, r);
    report["family_goodness"] = goodness_json(family.goodness);
    report["family_goodness"]["points"] = family.points;
    report["family_goodness"]["parameters"] = family.parameters;
  }
  return report;
}

}  // namespace traction::calib
