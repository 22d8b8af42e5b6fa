// calibrate --curves FILE: the offline calibration, from reference curves to the
// generated header. The outputs are one transaction (io::OutputSet): checked before
// the calibration runs, staged beside their targets, renamed into place only when every
// step succeeded, so a failed run leaves the previous header, report and figures intact.

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <limits>
#include <optional>
#include <filesystem>
#include <string>
#include <vector>

#include "commands.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/io/number.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/thread_pool.hpp"

namespace traction::cli {

namespace {

// The outputs a refused calibration still writes (to their own paths); the header is in
// no group of its own and is committed only with a result.
const std::string kDiagnostics = "diagnostics";

// --timings: the CPU seconds (of every thread) and the wall seconds from one lap to the
// next, printed on stderr at the end of the run.
class PhaseTimes {
 public:
  explicit PhaseTimes(bool on) : on_(on) {}
  void lap(const std::string& phase) {
    if (!on_) return;
    const std::clock_t cpu = std::clock();
    const auto wall = std::chrono::steady_clock::now();
    laps_.push_back({phase, static_cast<double>(cpu - cpu_) / CLOCKS_PER_SEC,
                     std::chrono::duration<double>(wall - wall_).count()});
    cpu_ = cpu;
    wall_ = wall;
  }
  void print() const {
    if (!on_) return;
    double cpu = 0.0, wall = 0.0;
    std::fprintf(stderr, "calibrate: timings, CPU / wall seconds:\n");
    for (const Lap& l : laps_) {
      std::fprintf(stderr, "  %-48s %8.3f / %8.3f\n", l.phase.c_str(), l.cpu, l.wall);
      cpu += l.cpu;
      wall += l.wall;
    }
    std::fprintf(stderr, "  %-48s %8.3f / %8.3f\n", "total", cpu, wall);
  }

 private:
  struct Lap {
    std::string phase;
    double cpu, wall;
  };
  bool on_;
  std::clock_t cpu_ = std::clock();
  std::chrono::steady_clock::time_point wall_ = std::chrono::steady_clock::now();
  std::vector<Lap> laps_;
};

}  // namespace

bool table_options(const std::string& slip_unit, const std::string& columns, calib::TableOptions& options,
                   std::string& error) {
  if (!slip_unit.empty() && !calib::parse_slip_unit(slip_unit, options.slip_unit)) {
    error = "--slip-unit: '" + slip_unit + "' is not percent or fraction";
    return false;
  }
  return columns.empty() || calib::parse_column_names(columns, options.columns, error);
}

int run_calibrate(const CalibrateArgs& args) {
  PhaseTimes times(args.timings);
  io::OutputSet outputs;
  try {
    // Every output is checked against the input and the file system before the
    // calibration runs, and nothing is replaced before commit().
    outputs.add_input(args.curves);
    outputs.check(args.out);
    if (!args.report.empty()) outputs.check(args.report);
    if (!args.plots.empty()) {
      outputs.make_directory(args.plots);
      for (const std::string& name : calib::calibration_plot_files(io::parse_image_formats(args.plot_format)))
        outputs.check(std::filesystem::path(args.plots) / name);
    }
    calib::TableOptions table;
    if (std::string why; !table_options(args.slip_unit, args.columns, table, why)) throw std::invalid_argument(why);
    const calib::CurveSet set = calib::read_curves_csv(args.curves, table);
    times.lap("reading " + args.curves);
    std::function<void(const std::string&)> progress;
    if (!args.quiet) {
      std::printf("calibrate: %zu curves from %s\n", set.curves.size(), args.curves.c_str());
      progress = [](const std::string& line) {
        std::printf("  %s\n", line.c_str());
        std::fflush(stdout);
      };
    }
    std::function<void(const std::string&)> phase_done;
    if (args.timings) phase_done = [&times](const std::string& phase) { times.lap(phase); };
    const calib::CalibrationResult result = calib::run_calibration(set, args, progress, phase_done);
    times.lap("model choice");
    for (const std::string& w : result.warnings) std::fprintf(stderr, "calibrate: warning: %s\n", w.c_str());
    // A refused run still writes its diagnostics (the report says "ok": false and every
    // family it tried; the figures show the fits and the best family tried), never
    // the header: only the diagnostics group is committed.
    if (!args.plots.empty()) {
      calib::write_calibration_plots(result, set, args.plots, io::Staging(outputs, kDiagnostics),
                                     io::parse_image_formats(args.plot_format));
    }
    if (!args.report.empty()) outputs.stage(args.report, calib::calibration_report(result, set).dump(2) + "\n", kDiagnostics);
    if (!result.ok) {
      outputs.commit({kDiagnostics});
      if (!args.quiet && !args.plots.empty()) std::printf("  figures in %s/\n", args.plots.c_str());
      if (!args.quiet && !args.report.empty()) {
        std::printf("  report %s (diagnostics of a refused run)\n", args.report.c_str());
      }
      times.lap("diagnostics written");
      times.print();
      std::fprintf(stderr, "calibrate: error: %s\n", result.refusal.c_str());
      if (args.report.empty()) std::fprintf(stderr, "calibrate: --report PATH writes every method tried and why it was refused\n");
      return 1;
    }
    const std::string header = calib::generate_header(
        result, args.language == "c" ? calib::HeaderFormat::kC : calib::HeaderFormat::kCpp);
    const bool unchanged = io::file_holds(args.out, header);
    outputs.stage(args.out, header);
    outputs.commit();
    if (!args.quiet) {
      if (!args.plots.empty()) std::printf("  figures in %s/\n", args.plots.c_str());
      if (!args.report.empty()) std::printf("  report %s\n", args.report.c_str());
      std::printf("%s", calib::calibration_summary(result).c_str());
      // The family's fit to every point, beside the per-curve fits'.
      const calib::ModelScore family = calib::score_model(set, result);
      std::printf("family on all %d points (%d parameters): %s\n", family.points, family.parameters,
                  calib::goodness_text(family.goodness).c_str());
      std::printf("wrote %s%s\n", args.out.c_str(), unchanged ? " (unchanged)" : "");
    }
    times.lap("outputs written, summary");
    times.print();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace traction::cli
