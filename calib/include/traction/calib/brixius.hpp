#pragma once
// Reference traction curves from the Brixius (1987) bias-ply tyre equations, as carried
// in ASABE D497 (docs/method.md section 9), indexed by the mobility number B_n:
//
//   GT(s) = 0.88 (1 - exp(-0.1 B_n)) (1 - exp(-7.5 s)) + 0.04     gross traction ratio
//   MR(s) = 1/B_n + 0.04 + 0.5 s / sqrt(B_n)                       motion resistance ratio
//   NT(s) = GT(s) - MR(s)                                          net traction ratio
//
// Read against the paper's quantities, NT(0) = -1/B_n, so rho_e = 1/B_n, the constant
// 0.04 plays the part of rho_i, and the bias-free curve is kappa'(s) = NT(s) + 1/B_n.
// These curves stand in for the paper's Soehne (1964) curves, which are not public.
//
// Example:
//   double kp = traction::calib::brixius_kappa_prime(20.0, 0.15);
//   std::string csv = traction::calib::brixius_reference_csv({7, 10, 15, 20, 30, 45, 80}, 50);

#include <string>
#include <vector>

namespace traction::calib {

double brixius_net_traction(double bn, double slip);
double brixius_gross_traction(double bn, double slip);
double brixius_kappa_prime(double bn, double slip);
inline double brixius_rho_e(double bn) { return 1.0 / bn; }
inline constexpr double kBrixiusRhoI = 0.04;

// Slip of point j of `points` evenly spaced over [0, s1]: s_j = s1 * j / (points - 1).
double reference_slip(int j, int points, double s1 = 0.5);

// The curves CSV (header curve,slip,kappa_prime) for the given mobility numbers, one
// curve per B_n labelled "Bn=<value>", numbers written so that they read back exactly.
// Throws std::invalid_argument for B_n <= 0 or not finite, or points < 3.
std::string brixius_reference_csv(const std::vector<double>& bn, int points);

}  // namespace traction::calib
