#pragma once
// Operating points file: the input of `calibrate setpoint --points`, one estimated
// operating point per row.
//
//   # comment lines start with '#'; blank lines are skipped
//   slip,kappa,rho_e[,rho_i][,sigma][,slip_sd][,kappa_sd][,rho_e_sd]
//   0.12,0.30,0.05
//   0.15,0.45,0.06
//
// `slip`, `kappa` and `rho_e` are the estimates (any finite number: the runtime answers
// one it cannot use with a status, as for `--slip`, `--kappa`, `--rho-e`); the optional
// columns are per-point values of the options of the same name (finite, in [0, 1]), and
// a point of a file without one takes the option's value. The table dialect is that of
// every reader (table_format.hpp): ',', ';' or tab, names in any case; slip and its sd
// take [-] or [%], the ratios (kappa, rho_e, rho_i and their sds) [-] or [%], sigma no
// unit or [-].
//
// Example:
//   auto points = traction::calib::read_operating_points_csv("ops.csv", {});
//   for (const auto& p : points) std::cout << p.line << ' ' << p.slip << '\n';

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "traction/calib/table_format.hpp"

namespace traction::calib {

// The most rows a file may hold: the answers of all are written as one output.
inline constexpr std::size_t kMaxOperatingPoints = 1000000;

struct OperatingPoint {
  unsigned line = 0;  // in the file, for messages
  double slip = 0.0, kappa = 0.0, rho_e = 0.0;
  // The optional columns, in the file's order above; empty where the file has none.
  std::optional<double> rho_i, sigma, slip_sd, kappa_sd, rho_e_sd;
};

// Reads and checks an operating points file. Throws InputError (file, line, problem) on a
// missing or empty file, a wrong header, a cell that is not a finite number, an optional
// value outside [0, 1], no rows, or more than kMaxOperatingPoints rows.
std::vector<OperatingPoint> read_operating_points_csv(const std::string& path, const TableOptions& options = {});

}  // namespace traction::calib
