// `calibrate`: the command-line front end. This is the only translation unit that
// includes CLI11; the work of each subcommand is in cmd_*.cc.
//
// Exit codes: 0 success (and --help, --version); 1 bad input or a failed fit (the
// subcommands); 2 usage: an unknown, missing or invalid option, reported here as
// "calibrate: error: ..." with a suggestion for a mistyped name (CLI11's own codes,
// 105 to 109, never reach the shell).

#include <CLI/CLI.hpp>

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "traction/io/provenance.hpp"
#include "traction/io/number.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/io/plot.hpp"
#include "traction/sim/scenario.hpp"

namespace {

constexpr int kUsageError = 2;

// --plot-format png,svg,pdf on a command that writes figures.
void add_plot_format(CLI::App* app, std::string& formats) {
  app->add_option("--plot-format", formats, "image formats of the figures, comma separated: png, svg, pdf")
      ->capture_default_str()
      ->check([](const std::string& value) {
        try {
          traction::io::parse_image_formats(value);
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
        return std::string();
      });
}

// Levenshtein distance: the number of single-character edits from a to b.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// "; did you mean --curves for --curve?" when an argument the command did not take (in
// CLI11's message, or left over when it stopped at an earlier problem such as a missing
// required option) is at most two edits from a name it knows: an option of the
// subcommand given (or of the root), or a subcommand.
std::string suggestion(const CLI::App& app, const std::string& message) {
  const auto chosen = app.get_subcommands();
  const CLI::App& scope = chosen.empty() ? app : *chosen.front();
  std::vector<std::string> words = scope.remaining();
  const std::string marker = "not expected: ";
  if (const auto at = message.find(marker); at != std::string::npos) {
    std::string list = message.substr(at + marker.size());
    for (std::size_t end; !list.empty(); list = end == std::string::npos ? "" : list.substr(end + 1)) {
      end = list.find(' ');
      words.push_back(list.substr(0, end));
    }
  }
  std::vector<std::string> names;
  for (const CLI::Option* o : scope.get_options())
    if (!o->get_group().empty())  // not a hidden old spelling (renamed)
      for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
  if (chosen.empty())
    for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(s->get_name());
  std::string best, typed;
  std::size_t best_distance = 3;  // at most two edits away
  for (const std::string& w : words) {
    if (w.rfind('-', 0) != 0 && !chosen.empty()) continue;  // a value, not a name
    for (const std::string& n : names) {
      const std::size_t d = edit_distance(w, n);
      if (d < best_distance) best_distance = d, best = n, typed = w;
    }
  }
  return best.empty() ? std::string() : "; did you mean " + best + " for " + typed + "?";
}

// A tuning value must be a finite number in [lo, hi]; CLI::Range alone lets NaN through.
CLI::Validator finite_in(double lo, double hi) {
  char range[64];
  std::snprintf(range, sizeof range, "[%g, %g]", lo, hi);
  return CLI::Validator(
      [lo, hi, text = std::string(range)](std::string& v) {
        const std::optional<double> x = traction::io::parse_finite_number(v);
        return (x && *x >= lo && *x <= hi) ? std::string() : v + " is not a number in " + text;
      },
      std::string("NUMBER in ") + range);
}

// An estimate may be anything the runtime answers with a status (nan, inf, out of
// range), but it must be a number: CLI11 alone reads '' as 0.
CLI::Validator a_number() {
  return CLI::Validator(
      [](std::string& v) { return traction::io::parse_number(v) ? std::string() : "'" + v + "' is not a number"; },
      "NUMBER");
}

// An option name that now means something else in this subcommand: given, it is a usage
// error naming the new spelling (checked while parsing, before the required options, so
// the message is the first thing the user sees), never a silent write elsewhere. Hidden
// from --help and from the suggestions.
void renamed(CLI::App* sub, const std::string& old_name, const std::string& message) {
  sub->add_option_function<std::string>(old_name, [message](const std::string&) { throw CLI::ValidationError(message); })
      ->expected(0, 1)
      ->trigger_on_parse()
      ->group("");
}

// --calibration FILE on every subcommand that uses a family (calibration_source.hpp).
void add_calibration(CLI::App* sub, std::string& path) {
  sub->add_option("--calibration", path,
                  "family to use: a report of `calibrate --report` (JSON) or a generated header; "
                  "default: the built-in table, the header this build compiled in")
      ->check(CLI::ExistingFile);
}

// --slip-unit and --columns of a command that reads a table (table_format.hpp); checked
// by table_options before anything is read.
void add_table_options(CLI::App* sub, std::string& slip_unit, std::string& columns, const std::string& names) {
  sub->add_option("--slip-unit", slip_unit,
                  "unit of the slip column: percent or fraction; default: as the header says ('slip [%]' is "
                  "percent), else a fraction")
      ->check(CLI::IsMember({"percent", "fraction"}));
  sub->add_option("--columns", columns,
                  "names of the file's columns where they are not the documented ones (" + names +
                      "), e.g. curve=Soil,slip=Slip; compared in any case, without the unit");
}

// The main job's options, on the root command (no subcommand).
void add_calibrate(CLI::App& app, traction::cli::CalibrateArgs& cal) {
  app.add_option("--curves", cal.curves,
                 "reference curves CSV: header curve,slip,kappa_prime; slip a fraction in [0, 1]")
      ->check(CLI::ExistingFile);
  app.add_option("--out", cal.out, "generated header to write (atomically)")->capture_default_str();
  app.add_option("--report", cal.report, "write a JSON report of every fit and regression");
  app.add_option("--plots", cal.plots, "directory for figures (via gnuplot, --plot-format), created if missing");
  add_plot_format(&app, cal.plot_format);
  app.add_option("--method", cal.method,
                 "paper: the paper's three stages; joint: the 18 subparameters fitted directly to "
                 "all reference points under the method's conditions, from several starts")
      ->check(CLI::IsMember({"paper", "joint"}))
      ->capture_default_str();
  app.add_option("--model", cal.model,
                 "auto (default): both models through the whole method, the one of least AICc on all points "
                 "kept (a difference below 2 goes to two_exponential), each model's AICc, BIC and residual "
                 "statistics printed; two_exponential: the paper's kappa'(s) = a0 - c0 e^(-b0 s) - c1 e^(-b1 s); "
                 "two_exponential_linear: with a falling term - d s, for curves that fall again at high slip")
      ->check(CLI::IsMember({"two_exponential", "two_exponential_linear", "auto"}))
      ->capture_default_str();
  app.add_option("--max-iterations", cal.max_iterations,
                 "iteration limit of every Levenberg-Marquardt solve: each start of each curve fit and each "
                 "joint fit (a fit that reaches it is reported as such)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  app.add_option("--fix", cal.fix,
                 "parameters held at a value in every curve fit and as a constant row (v, 0, 0) of the family, "
                 "e.g. c1=0,b1=0 for one exponential; names a0, c0, b0, c1, b1, d (d: the linear model only)");
  app.add_option("--bounds", cal.bounds,
                 "bounds LOWER:UPPER of parameters, e.g. b0=0:100,c0=0:3; LOWER >= 0 (the paper's q >= 0), UPPER "
                 "finite for c0, b0, c1, b1 and possibly inf for a0, d; defaults: c0, c1 in [0, 5], b0, b1 in "
                 "[0, 200], a0, d in [0, inf]; b0 is the faster term (b1 <= b0)");
  app.add_option("--starts", cal.starts,
                 "extra Levenberg-Marquardt starts per curve fit besides the deterministic start search: rate "
                 "pairs drawn log-uniform within the bounds, seeded by --seed")
      ->capture_default_str()
      ->check(CLI::Range(0, 10000));
  app.add_option("--seed", cal.seed, "seed of the --starts draws (curve j of the fit order uses seed + j); the same "
                                     "seed gives the same output")
      ->capture_default_str();
  app.add_option("--jobs", cal.jobs,
                 "threads for the independent fits (each curve's starts, the one-exponential fits, the joint "
                 "method's starts); default: the machine's; the output is the same bytes for any number")
      ->check(CLI::Range(1, 1024));
  app.add_option("--language", cal.language,
                 "language of the header --out writes: cpp, traction_params.hpp for the C++ runtime; c, the same "
                 "table as plain C data (float) for <traction/c/traction.h>")
      ->check(CLI::IsMember({"cpp", "c"}))
      ->capture_default_str();
  app.add_option("--start", cal.start,
                 "start values of the curve fits (scipy's p0), e.g. b0=8,c0=0.6 for every curve or 'Bn=7:b0=8' for "
                 "one; one more start of the polish besides the start search, the best fit kept; repeatable");
  add_table_options(&app, cal.slip_unit, cal.columns, "curve, slip, kappa_prime, weight");
  app.add_flag("-q,--quiet", cal.quiet, "no progress or summary on stdout");
  app.add_flag("--timings", cal.timings,
               "print the CPU and wall seconds of each phase (reading, each model's stages and family fits, the "
               "outputs) on stderr");
}

CLI::App* add_reference(CLI::App& app, traction::cli::ReferenceArgs& ref) {
  CLI::App* reference = app.add_subcommand(
      "reference", "print reference curves from the Brixius (1987) equations as a curves CSV");
  reference->add_option("--bn", ref.bn, "mobility numbers, comma separated (e.g. 7,10,15,20,30,45,80)")
      ->delimiter(',')
      ->required()
      ->check(CLI::Validator(
          [](std::string& v) {
            const std::optional<double> x = traction::io::parse_finite_number(v);
            return (x && *x > 0.0 && *x < 1e6)
                       ? std::string()
                       : "mobility number " + v + " is not a positive number";
          },
          "POSITIVE"));
  reference->add_option("--points", ref.points, "points per curve, evenly spaced over 0..50 % slip")
      ->capture_default_str()
      ->check(CLI::Range(3, 100000));
  return reference;
}

CLI::App* add_setpoint(CLI::App& app, traction::cli::SetpointArgs& sp) {
  CLI::App* setpoint = app.add_subcommand(
      "setpoint",
      "look up the curve of a family (--calibration, or the built-in table) through one estimated operating point and\n"
      "print the optimal slip set-point as JSON (upd_con 0 with a status when there is none);\n"
      "with --points FILE the same for every operating point of the file, one CSV row each");
  CLI::Option* points = setpoint->add_option(
      "--points", sp.points,
      "CSV of operating points, header slip,kappa,rho_e[,rho_i][,sigma][,slip_sd][,kappa_sd][,rho_e_sd]; a column "
      "left out takes the option's value");
  CLI::Option* out = setpoint->add_option("--out", sp.out, "file for the CSV of --points (default stdout)");
  out->needs(points);
  // Required without --points: given, its callback (run before the requirements are
  // checked) lifts them.
  std::vector<CLI::Option*> estimates = {
      setpoint->add_option("--slip", sp.slip, "estimated slip, fraction (0.12 = 12 %)"),
      setpoint->add_option("--kappa", sp.kappa, "estimated net traction ratio kappa (with its bias)"),
      setpoint->add_option("--rho-e", sp.rho_e, "estimated external rolling resistance rho_e")};
  for (CLI::Option* o : estimates) o->required()->check(a_number())->excludes(points);
  points->each([estimates](const std::string&) {
    for (CLI::Option* o : estimates) o->required(false);
  });
  setpoint->add_option("--rho-i", sp.rho_i, "internal rolling resistance of the tyre rho_i")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  setpoint->add_option("--sigma", sp.sigma, "strategy: 0 efficiency ... 1 pull")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  setpoint->add_option("--lookup", sp.lookup, "newton: exact, safeguarded Newton/Halley steps on the continuous index; scan: the paper's O(n) scan")
      ->capture_default_str()
      ->check(CLI::IsMember({"newton", "scan"}));
  setpoint->add_option("--search", sp.search, "newton: safeguarded Newton/Halley steps on J'; golden: golden-section search")
      ->capture_default_str()
      ->check(CLI::IsMember({"newton", "golden"}));
  setpoint->add_option("--slip-sd", sp.slip_sd, "standard error of the estimated slip, propagated into the set-point's")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  setpoint->add_option("--kappa-sd", sp.kappa_sd, "standard error of the estimated kappa, propagated likewise")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  setpoint->add_option("--rho-e-sd", sp.rho_e_sd, "standard error of the estimated rho_e, propagated likewise")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  add_calibration(setpoint, sp.calibration);
  setpoint->add_flag("-q,--quiet", sp.quiet, "no notes on stderr (such as a slip that looks like percent)");
  return setpoint;
}

CLI::App* add_setpoint_plots(CLI::App& app, traction::cli::SetpointPlotsArgs& spp) {
  CLI::App* setpoint_plots = app.add_subcommand(
      "setpoint-plots",
      "draw the set-point against sigma for five soils of a family (--calibration, or the built-in table), and a map of\n"
      "the set-point over (slip, kappa); images via gnuplot (--plot-format), with the data as CSV beside it");
  setpoint_plots->add_option("--plots", spp.plots, "directory for the figures and their CSV data, created if missing")
      ->required();
  add_plot_format(setpoint_plots, spp.plot_format);
  renamed(setpoint_plots, "--out",
          "setpoint-plots writes its figures with --plots DIR (--out names one file, the header of `calibrate fit`)");
  setpoint_plots->add_option("--rho-e", spp.rho_e, "external rolling resistance of the soils")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  setpoint_plots->add_option("--rho-i", spp.rho_i, "internal rolling resistance of the tyre")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  setpoint_plots->add_option("--map-sigma", spp.map_sigma, "strategies of the maps, comma separated")
      ->delimiter(',')
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  add_calibration(setpoint_plots, spp.calibration);
  setpoint_plots->add_flag("-q,--quiet", spp.quiet, "no summary on stdout");
  return setpoint_plots;
}

CLI::App* add_field(CLI::App& app, traction::cli::FieldArgs& field_args) {
  CLI::App* field = app.add_subcommand(
      "field",
      "fit measured traction data (points slip,kappa or a sensor log through the estimator):\n"
      "kappa(s) = kappa'(s; q) - rho_e, standard errors, set-points, plots; see docs/online.md");
  field->add_option("--data", field_args.data, "points CSV (slip,kappa[,weight]) or sensor-log CSV (time,...)")
      ->required()
      ->check(CLI::ExistingFile);
  field->add_option("--format", field_args.format, "auto: a 'time' column means a log")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "points", "log"}));
  field->add_option("--vehicle", field_args.vehicle, "vehicle JSON (mass, tyres, inertias), needed for a log")
      ->check(CLI::ExistingFile);
  field->add_option("--rho-i", field_args.rho_i, "internal rolling resistance for the set-points (and tyres without one)")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  field->add_option("--mode", field_args.mode, "free: fit q and rho_e; family: fit k and rho_e in the family of --calibration")
      ->capture_default_str()
      ->check(CLI::IsMember({"free", "family"}));
  add_calibration(field, field_args.calibration);
  field->add_option("--sigma", field_args.sigma, "strategies of the set-point table, comma separated (0 efficiency ... 1 pull)")
      ->delimiter(',')
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  field->add_option("--loss", field_args.loss, "robust loss")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  field->add_option("--loss-scale", field_args.loss_scale, "residual at which a robust loss bends")
      ->capture_default_str()
      ->check(finite_in(1e-9, 10.0));
  field->add_option("--point-interval", field_args.point_interval, "log: seconds between kept points")
      ->capture_default_str()
      ->check(finite_in(0.0, 3600.0));
  field->add_option("--report", field_args.report, "write a JSON report (atomically)");
  field->add_option("--plots", field_args.plots, "directory for the field_fit and field_efficiency figures");
  add_plot_format(field, field_args.plot_format);
  CLI::Option* append = field->add_option(
      "--append-to-curves", field_args.append_to_curves,
      "add the fitted kappa'-curve (50 points over 0..s1) to a curves CSV for `calibrate --curves`");
  field->add_option("--label", field_args.label, "curve label for --append-to-curves")->needs(append);
  append->needs(field->get_option("--label"));
  add_table_options(field, field_args.slip_unit, field_args.columns,
                    "points: slip, kappa, weight; logs: time, torque_rl, ..., speed, ...");
  field->add_flag("-q,--quiet", field_args.quiet, "no summary on stdout");
  return field;
}

CLI::App* add_eval(CLI::App& app, traction::cli::EvalArgs& ev) {
  CLI::App* eval = app.add_subcommand(
      "eval", "print kappa'(s) of a family member (--k) or of a report's stored reference curve (--curve) as CSV");
  add_calibration(eval, ev.calibration);
  CLI::Option* k = eval->add_option("--k", ev.k, "curve index of the family member, in [1, n]")->check(finite_in(-1e9, 1e9));
  CLI::Option* curve = eval->add_option("--curve", ev.curve, "label of a stored curve (--calibration REPORT.json)");
  k->excludes(curve);
  eval->add_option("--slip", ev.slip, "slips to evaluate at, comma separated fractions (0,0.01,0.02)")
      ->required()
      ->delimiter(',')
      ->check(finite_in(0.0, 1.0));
  eval->add_flag("-q,--quiet", ev.quiet, "no notes on stderr");
  eval->callback([eval] {
    if (eval->count("--k") + eval->count("--curve") == 0) throw CLI::ValidationError("eval needs --k K or --curve LABEL");
  });
  return eval;
}

CLI::App* add_simulate(CLI::App& app, traction::cli::SimulateArgs& sim) {
  CLI::App* simulate = app.add_subcommand(
      "simulate",
      "closed-loop simulation of the paper's study (plant, sensors, estimator, supervisor,\n"
      "slip control, soil changes): trace.csv, summary.json and figures; see docs/online.md");
  simulate
      ->add_option("--scenario", sim.scenario,
                   "a built-in scenario by name ('default': the 6.5 t tractor, 'paper': the paper's study), or a "
                   "scenario JSON merged over the built-in one its \"base\" names (see --print-scenario)")
      ->check(CLI::IsMember(traction::sim::builtin_scenario_names()) | CLI::ExistingFile);
  simulate->add_option("--out-dir", sim.out_dir,
                       "directory for trace.csv, summary.json and the figures, created if missing (needed for a run)");
  add_plot_format(simulate, sim.plot_format);
  renamed(simulate, "--out",
          "simulate writes its results with --out-dir DIR (--out names one file, the header of `calibrate fit`)");
  simulate->add_flag("--print-scenario", sim.print_scenario, "print the full scenario as JSON and exit");
  simulate->add_flag("--fit-soils", sim.fit_soils, "print how soils I-III are fitted to the published rows and exit");
  simulate->add_flag("-q,--quiet", sim.quiet, "no progress or summary on stdout");
  simulate->add_option("--calibration", sim.calibration,
                       "run the supervisor with this table (a report or a generated header; the scenario's "
                       "family source becomes \"generated\"); default: the scenario's family, and the built-in "
                       "table for \"generated\"")
      ->check(CLI::ExistingFile);
  return simulate;
}

// What was printed must have reached stdout whole: a short write (a full disk, a closed
// pipe or descriptor) is exit 1 with the reason, never exit 0 with part of the output.
int with_stdout_checked(int code) {
  const bool ok = std::fflush(stdout) == 0 && !std::ferror(stdout);
  const int error = errno;
  if (std::fclose(stdout) == 0 && ok) return code;
  std::fprintf(stderr, "calibrate: error: cannot write to stdout: %s\n", std::strerror(ok ? errno : error));
  return 1;
}

int dispatch(int argc, char** argv);

}  // namespace

int main(int argc, char** argv) {
  // A closed pipe is a write error (EPIPE) reported with the others, not a silent death.
  ::signal(SIGPIPE, SIG_IGN);
  return with_stdout_checked(dispatch(argc, argv));
}

namespace {

int dispatch(int argc, char** argv) {
  using namespace traction::cli;
  CLI::App app{
      "Optimal traction control toolchain (Osinenko et al. 2015).\n"
      "Without a subcommand: fit reference kappa'-curves and write the constexpr header\n"
      "of the 18 subparameters (6 parameters x 3 coefficients) the embedded runtime uses.\n"
      "Exit codes: 0 success, 1 bad input or a failed fit, 2 usage."};
  const std::string version =
      std::string("calibrate ") + traction::io::version() + " (" + traction::io::git_describe() + ")";
  app.set_version_flag("--version", version);
  app.require_subcommand(0, 1);

  // Every output that names its command line gets it from here.
  const traction::io::Provenance provenance = traction::io::provenance_of(argc, argv);
  CalibrateArgs cal;
  cal.provenance = provenance;
  ReferenceArgs ref;
  SetpointArgs sp;
  sp.provenance = provenance;
  SetpointPlotsArgs spp;
  spp.provenance = provenance;
  FieldArgs field_args;
  field_args.provenance = provenance;
  SimulateArgs sim;
  sim.provenance = provenance;
  add_calibrate(app, cal);
  // The main job as a subcommand too, with the same options: `calibrate fit --curves F`.
  CLI::App* fit = app.add_subcommand("fit", "the main job (the same as without a subcommand): fit reference "
                                            "kappa'-curves and write the constexpr header");
  add_calibrate(*fit, cal);
  CLI::App* reference = add_reference(app, ref);
  CLI::App* setpoint = add_setpoint(app, sp);
  CLI::App* setpoint_plots = add_setpoint_plots(app, spp);
  CLI::App* field = add_field(app, field_args);
  CLI::App* simulate = add_simulate(app, sim);
  EvalArgs ev;
  CLI::App* eval = add_eval(app, ev);

  // --version on every subcommand too.
  for (CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) sub->set_version_flag("--version", version);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "calibrate: error: %s%s\nRun with --help for more information.\n", e.what(),
                 suggestion(app, e.what()).c_str());
    return kUsageError;
  }

  std::string why;
  if (*field) {
    if (traction::calib::TableOptions check; !traction::cli::table_options(field_args.slip_unit, field_args.columns, check, why)) {
      std::fprintf(stderr, "calibrate: error: %s\nRun with --help for more information.\n", why.c_str());
      return kUsageError;
    }
    return run_field(field_args);
  }
  if (*simulate) return run_simulate(sim);
  if (*reference) return run_reference(ref);
  if (*eval) return run_eval(ev);
  if (*setpoint) return run_setpoint(sp);
  if (*setpoint_plots) return run_setpoint_plots(spp);
  if (cal.curves.empty()) {
    std::fputs("calibrate: error: --curves FILE is required (or a subcommand)\nRun with --help for more information.\n",
               stderr);
    return kUsageError;
  }
  // --fix and --bounds together, before anything is read: a bad one is a usage error.
  if (traction::calib::TableOptions check; !traction::cli::table_options(cal.slip_unit, cal.columns, check, why)) {
    std::fprintf(stderr, "calibrate: error: %s\nRun with --help for more information.\n", why.c_str());
    return kUsageError;
  }
  if (traction::calib::CalibrationOptions check; !traction::calib::calibration_options(cal, check, why)) {
    std::fprintf(stderr, "calibrate: error: %s\nRun with --help for more information.\n", why.c_str());
    return kUsageError;
  }
  return run_calibrate(cal);
}

}  // namespace
