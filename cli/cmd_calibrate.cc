// calibrate --curves FILE: the offline calibration, from reference curves to the
// generated header. The outputs are one transaction (calib::OutputSet): checked before
// the calibration runs, staged beside their targets, renamed into place only when every
// step succeeded, so a failed run leaves the previous header, report and figures intact.

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <optional>
#include <filesystem>
#include <string>

#include "commands.hpp"
#include "traction/calib/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/errors.hpp"
#include "traction/calib/number.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/thread_pool.hpp"

namespace traction::cli {

namespace {

// The outputs a refused calibration still writes (to their own paths); the header is in
// no group of its own and is committed only with a result.
const std::string kDiagnostics = "diagnostics";

// The index of a parameter name (a0, c0, b0, c1, b1, d), or -1.
int param_index(const std::string& name) {
  for (int i = 0; i < runtime::kParamCount; ++i)
    if (name == runtime::kParamNames[i]) return i;
  return -1;
}

std::optional<double> number(const std::string& text, bool allow_inf) {
  if (allow_inf && text == "inf") return std::numeric_limits<double>::infinity();
  return calib::parse_finite_number(text);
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

}  // namespace

bool apply_fit_controls(const CalibrateArgs& args, fit::CurveFitOptions& o, std::string& error) {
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

bool apply_starts(const CalibrateArgs& args, fit::CurveFitOptions& o,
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

bool table_options(const std::string& slip_unit, const std::string& columns, calib::TableOptions& options,
                   std::string& error) {
  if (!slip_unit.empty() && !calib::parse_slip_unit(slip_unit, options.slip_unit)) {
    error = "--slip-unit: '" + slip_unit + "' is not percent or fraction";
    return false;
  }
  return columns.empty() || calib::parse_column_names(columns, options.columns, error);
}

int run_calibrate(const CalibrateArgs& args) {
  calib::OutputSet outputs;
  const calib::OutputSet::Scope staged(outputs);  // every file read is an input
  try {
    // Every output is checked against the input and the file system before the
    // calibration runs, and nothing is replaced before commit().
    outputs.add_input(args.curves);
    outputs.check(args.out);
    if (!args.report.empty()) outputs.check(args.report);
    if (!args.plots.empty()) {
      outputs.make_directory(args.plots);
      for (const std::string& name : calib::calibration_plot_files()) outputs.check(std::filesystem::path(args.plots) / name);
    }
    calib::TableOptions table;
    if (std::string why; !table_options(args.slip_unit, args.columns, table, why)) throw std::invalid_argument(why);
    const calib::CurveSet set = calib::read_curves_csv(args.curves, table);
    calib::CalibrationOptions opts;
    opts.method = args.method == "joint" ? calib::Method::kJoint : calib::Method::kPaper;
    opts.model = args.model == "two_exponential_linear" ? runtime::CurveModel::kTwoExponentialLinear
                                                        : runtime::CurveModel::kTwoExponential;
    opts.fit.solver.max_iterations = args.max_iterations;
    opts.fit.random_starts = args.starts;
    opts.fit.seed = args.seed;
    fit::ThreadPool pool(args.jobs > 0 ? args.jobs : fit::ThreadPool::hardware_threads());
    opts.fit.pool = &pool;
    if (std::string why; !apply_fit_controls(args, opts.fit, why) || !apply_starts(args, opts.fit, opts.curve_start, why))
      throw std::invalid_argument(why);
    for (const auto& [label, values] : opts.curve_start) {
      if (std::none_of(set.curves.begin(), set.curves.end(), [&](const calib::ReferenceCurve& c) { return c.label == label; }))
        throw calib::InputError(args.curves, 0, fmt::format("--start names the curve '{}', which the file does not have", label));
    }
    if (!args.quiet) {
      std::printf("calibrate: %zu curves from %s\n", set.curves.size(), args.curves.c_str());
      opts.progress = [](const std::string& line) {
        std::printf("  %s\n", line.c_str());
        std::fflush(stdout);
      };
    }
    const calib::CalibrationResult result =
        args.model == "auto" ? calib::calibrate_auto_model(set, opts) : calib::calibrate(set, opts);
    for (const std::string& w : result.warnings) std::fprintf(stderr, "calibrate: warning: %s\n", w.c_str());
    // A refused run still writes its diagnostics (the report says "ok": false and every
    // family it tried; the figures show the fits and the best family tried), never
    // the header: only the diagnostics group is committed.
    if (!args.plots.empty()) {
      const calib::OutputSet::Scope plots(outputs, kDiagnostics);
      calib::write_calibration_plots(result, set, args.plots);
    }
    // The family's fit to every point, beside the per-curve fits'.
    const calib::ModelScore family = result.has_family ? calib::score_model(set, result) : calib::ModelScore{};
    if (!args.report.empty()) {
      nlohmann::json report = calib::calibration_report(result);
      if (result.has_family) {
        report["family_goodness"] = calib::goodness_json(family.goodness);
        report["family_goodness"]["points"] = family.points;
        report["family_goodness"]["parameters"] = family.parameters;
      }
      outputs.stage(args.report, report.dump(2) + "\n", kDiagnostics);
    }
    if (!result.ok) {
      outputs.commit({kDiagnostics});
      if (!args.quiet && !args.plots.empty()) std::printf("  figures in %s/\n", args.plots.c_str());
      if (!args.quiet && !args.report.empty()) {
        std::printf("  report %s (diagnostics of a refused run)\n", args.report.c_str());
      }
      std::fprintf(stderr, "calibrate: error: %s\n", result.refusal.c_str());
      if (args.report.empty()) std::fprintf(stderr, "calibrate: --report PATH writes every method tried and why it was refused\n");
      return 1;
    }
    const std::string header = calib::generate_header(
        result, args.language == "c" ? calib::HeaderFormat::kC : calib::HeaderFormat::kCpp);
    const bool unchanged = calib::file_holds(args.out, header);
    outputs.stage(args.out, header);
    outputs.commit();
    if (!args.quiet) {
      if (!args.plots.empty()) std::printf("  figures in %s/\n", args.plots.c_str());
      if (!args.report.empty()) std::printf("  report %s\n", args.report.c_str());
      std::printf("%s", calib::calibration_summary(result).c_str());
      std::printf("family on all %d points (%d parameters): %s\n", family.points, family.parameters,
                  calib::goodness_text(family.goodness).c_str());
      std::printf("wrote %s%s\n", args.out.c_str(), unchanged ? " (unchanged)" : "");
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace traction::cli
