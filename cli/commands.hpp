#pragma once
// The subcommands of `calibrate`. calibrate.cc parses the command line (the only
// translation unit that sees CLI11) and calls one of these; each returns the process
// exit code and reports problems on stderr.

#include <string>
#include <vector>

namespace traction::cli {

// calibrate --curves FILE [--out PATH] [--report PATH] [--plots DIR]
struct CalibrateArgs {
  std::string curves;
  std::string out = "generated/traction_params.hpp";
  std::string report;  // empty: no JSON report
  std::string plots;   // empty: no plots
  bool quiet = false;
};
int run_calibrate(const CalibrateArgs& args);

// calibrate reference --bn 7,10,... [--points 50]
struct ReferenceArgs {
  std::vector<double> bn;
  int points = 50;
};
int run_reference(const ReferenceArgs& args);

}  // namespace traction::cli
