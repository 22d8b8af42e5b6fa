// `calibrate`: the command-line front end. This is the only translation unit that
// includes CLI11; the work of each subcommand is in cmd_*.cc.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "commands.hpp"

int main(int argc, char** argv) {
  using namespace traction::cli;
  CLI::App app{
      "Optimal traction control toolchain (Osinenko et al. 2015).\n"
      "Without a subcommand: fit reference kappa'-curves and write the constexpr header\n"
      "of the 15 subparameters the embedded runtime uses."};
  app.set_version_flag("--version", "calibrate 0.1.0");
  app.require_subcommand(0, 1);

  CalibrateArgs cal;
  app.add_option("--curves", cal.curves,
                 "reference curves CSV: header curve,slip,kappa_prime; slip a fraction in [0, 1]")
      ->check(CLI::ExistingFile);
  app.add_option("--out", cal.out, "generated header to write (atomically)")->capture_default_str();
  app.add_option("--report", cal.report, "write a JSON report of every fit and regression");
  app.add_option("--plots", cal.plots, "directory for figures (PNG via gnuplot), created if missing");
  app.add_flag("-q,--quiet", cal.quiet, "no progress or summary on stdout");

  ReferenceArgs ref;
  CLI::App* reference = app.add_subcommand(
      "reference", "print reference curves from the Brixius (1987) equations as a curves CSV");
  reference->add_option("--bn", ref.bn, "mobility numbers, comma separated (e.g. 7,10,15,20,30,45,80)")
      ->delimiter(',')
      ->required()
      ->check(CLI::Validator(
          [](std::string& v) {
            char* end = nullptr;
            const double x = std::strtod(v.c_str(), &end);
            return (end != v.c_str() && *end == '\0' && x > 0.0 && x < 1e6)
                       ? std::string()
                       : "mobility number " + v + " is not a positive number";
          },
          "POSITIVE"));
  reference->add_option("--points", ref.points, "points per curve, evenly spaced over 0..50 % slip")
      ->capture_default_str()
      ->check(CLI::Range(3, 100000));

  CLI11_PARSE(app, argc, argv);

  if (*reference) return run_reference(ref);
  if (cal.curves.empty()) {
    std::fputs("calibrate: --curves FILE is required (or a subcommand); see --help\n", stderr);
    return 2;
  }
  return run_calibrate(cal);
}
