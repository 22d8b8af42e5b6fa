#include "true_setpoint.hpp"

namespace traction::corpus {

double dense_grid_setpoint(const std::function<double(double)>& kappa_prime, double rho_e, double rho_i,
                           double sigma, double s1, int points) {
  double best = -1e300, arg = 0.0;
  for (int i = 0; i <= points; ++i) {
    const double s = s1 * i / points;
    const double kp = kappa_prime(s);
    const double kappa = kp - rho_e;
    const double denom = kp + rho_i;
    const double eta = denom > 0.0 ? kappa / denom * (1.0 - s) : 0.0;
    const double j = sigma * kappa + (1.0 - sigma) * eta;
    if (j > best) best = j, arg = s;
  }
  return arg;
}

}  // namespace traction::corpus
