#pragma once
// The subcommands of `calibrate`. calibrate.cc parses the command line (the only
// translation unit that sees CLI11) and calls one of these; each returns the process
// exit code and reports problems on stderr.

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "traction/calib/calibration_request.hpp"
#include "traction/calib/table_format.hpp"
#include "traction/io/provenance.hpp"
#include "traction/fit/curve_fit.hpp"

namespace traction::cli {

// calibrate --curves FILE [--out PATH] [--report PATH] [--plots DIR]
// The fitting controls (method, model, --fix, --bounds, --start, ...) are the
// calibration request's (calib/calibration_request.hpp).
struct CalibrateArgs : calib::CalibrationRequest {
  std::string curves;
  std::string out = "generated/traction_params.hpp";
  std::string report;  // empty: no JSON report
  std::string plots;   // empty: no plots
  std::string plot_format = "png";  // --plot-format png,svg,pdf: the figures' image formats
  std::string language = "cpp";  // cpp | c: the header's language
  std::string slip_unit;  // --slip-unit percent|fraction; empty: as the header says
  std::string columns;    // --columns curve=Soil,slip=Slip
  bool quiet = false;
  bool timings = false;  // --timings: each phase's CPU and wall seconds on stderr
};
int run_calibrate(const CalibrateArgs& args);

// --slip-unit and --columns of a command that reads a table (calibrate, field); false
// with the reason, naming the option.
bool table_options(const std::string& slip_unit, const std::string& columns, calib::TableOptions& options,
                   std::string& error);

// calibrate reference --bn 7,10,... [--points 50]
struct ReferenceArgs {
  std::vector<double> bn;
  int points = 50;
};
int run_reference(const ReferenceArgs& args);

// --calibration FILE (setpoint, setpoint-plots, field --mode family, simulate): the
// family to use, a report of `calibrate --report` or a generated header; empty: the
// built-in table (calibration_source.hpp).

// The internal rolling resistance of the tyre where a command is not told (--rho-i):
// a radial tractor tyre on soil.
inline constexpr double kDefaultRhoI = 0.04;

// calibrate setpoint --slip S --kappa K --rho-e RE [--rho-i RI] [--sigma SIG] [--calibration FILE]
// The estimates (slip, kappa, rho_e) go to the runtime unchecked: it answers bad ones
// with a status (exit 0); the tuning (rho_i, sigma) is checked by the parser.
struct SetpointArgs {
  double slip = 0.0;
  double kappa = 0.0;
  double rho_e = 0.0;
  double rho_i = kDefaultRhoI;
  double sigma = 0.25;
  // Standard errors of the operating point's estimates (0: exact), independent of each
  // other and of the calibration; the answer's uncertainty holds those given.
  double slip_sd = 0.0;
  double kappa_sd = 0.0;
  double rho_e_sd = 0.0;
  std::string lookup = "newton";  // newton | scan
  std::string search = "newton";  // newton | golden
  std::string calibration;
  std::string points;  // --points FILE: one answer per row (operating_points_csv.hpp), as CSV
  std::string out;     // --out FILE for the CSV of --points; empty: stdout
  bool quiet = false;  // no note on stderr (the JSON answer is the output)
  io::Provenance provenance;  // the command line the CSV of --points names
};
int run_setpoint(const SetpointArgs& args);

// calibrate setpoint-plots --plots DIR [--rho-e RE] [--rho-i RI] [--map-sigma S1,S2,...]
// Option names mean one kind of thing across the CLI: --out FILE the one file a command
// writes (the header), --report FILE a JSON report, --plots DIR figures with their CSV
// data, --out-dir DIR a directory of results (simulate).
struct SetpointPlotsArgs {
  std::string plots;
  std::string plot_format = "png";
  double rho_e = 0.06;
  double rho_i = kDefaultRhoI;
  std::vector<double> map_sigma = {0.25, 0.75};  // one map per strategy
  std::string calibration;
  bool quiet = false;
  io::Provenance provenance;  // the command line the CSVs name
};
int run_setpoint_plots(const SetpointPlotsArgs& args);

// calibrate field --data FILE [--vehicle JSON] [--rho-i RI] [--mode free|family]
//                 [--loss none|huber|cauchy] [--report PATH] [--plots DIR]
//                 [--append-to-curves FILE --label L]
struct FieldArgs {
  std::string data;
  std::string format = "auto";  // auto | points | log
  std::string vehicle;          // JSON, for logs
  double rho_i = kDefaultRhoI;
  std::string mode = "free";    // free | family
  std::string calibration;      // family mode's family; its s1 bounds the set-points
  std::vector<double> sigma = {0.0, 0.25, 0.5, 0.75, 1.0};  // strategies of the set-point table
  std::string loss = "none";    // none | huber | cauchy
  double loss_scale = 0.01;
  double point_interval = 0.1;  // s
  std::string report;
  std::string plots;
  std::string plot_format = "png";
  std::string append_to_curves;
  std::string label;
  std::string slip_unit;  // points files: --slip-unit percent|fraction
  std::string columns;    // --columns slip=Schlupf,... or time=t,speed=v_gnss,...
  bool quiet = false;
  io::Provenance provenance;  // the command line the report names
};
int run_field(const FieldArgs& args);

// calibrate eval [--calibration FILE] (--k K | --curve LABEL) --slip 0,0.01,...: CSV
// slip,kappa_prime of a family member (with std_error when the table has a covariance)
// or of a report's stored curve.
struct EvalArgs {
  std::string calibration;
  double k = 0.0;
  std::string curve;
  std::vector<double> slip;
  bool quiet = false;
};
int run_eval(const EvalArgs& args);

// calibrate simulate --out-dir DIR [--scenario FILE.json] [--calibration FILE] | --print-scenario | --fit-soils
struct SimulateArgs {
  std::string scenario;  // empty: the built-in paper scenario
  std::string out_dir;  // no default: a run writes only where it is told (never into the current tree unasked)
  std::string plot_format = "png";
  bool print_scenario = false;  // print the full scenario as JSON and stop
  bool fit_soils = false;       // print the soil fits from the published rows and stop
  std::string calibration;      // set: the supervisor runs with this table (family source "generated")
  bool quiet = false;
  io::Provenance provenance;  // the command line the trace and the summary name
};
int run_simulate(const SimulateArgs& args);

}  // namespace traction::cli
