#pragma once
// The true optimal slip of a true traction curve, by a dense grid: the reference the
// set-point benchmarks (bench/setpoint_accuracy, bench/calibration_robustness) compare
// the runtime's set-point with. Independent of the runtime's search (no derivatives,
// no bracketing), so that an error in either shows.
//
//   maximise over s on points + 1 evenly spaced slips of [0, s1]:
//     J(s) = sigma kappa(s) + (1 - sigma) eta_t(s),
//     kappa(s) = kappa'(s) - rho_e,  eta_t(s) = kappa(s) / (kappa'(s) + rho_i) (1 - s)
//
// with eta_t taken as 0 where kappa' + rho_i <= 0 (there it is undefined, eq. 27).
// The argmax is within s1 / (2 points) of the continuous one (2.5e-6 with the defaults).
//
// Example:
//   double s_opt = traction::corpus::dense_grid_setpoint(
//       [](double s) { return traction::calib::brixius_kappa_prime(20.0, s); }, 0.05, 0.04, 0.25, 0.5);

#include <functional>

namespace traction::corpus {

inline constexpr int kSetpointGridPoints = 100000;

double dense_grid_setpoint(const std::function<double(double)>& kappa_prime, double rho_e, double rho_i,
                           double sigma, double s1, int points = kSetpointGridPoints);

}  // namespace traction::corpus
