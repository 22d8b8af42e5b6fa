#include "traction/fit/regression.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

namespace traction::fit {

QuadraticFit fit_quadratic(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw std::invalid_argument("fit_quadratic: x and y differ in length");
  for (std::size_t j = 0; j < x.size(); ++j) {
    if (!std::isfinite(x[j]) || !std::isfinite(y[j])) {
      throw std::invalid_argument("fit_quadratic: NaN or infinite value");
    }
  }
  if (std::set<double>(x.begin(), x.end()).size() < 3) {
    throw std::invalid_argument("fit_quadratic: needs at least three distinct x");
  }
  const auto n = static_cast<Eigen::Index>(x.size());
  const auto [xlo, xhi] = std::minmax_element(x.begin(), x.end());
  const double mid = 0.5 * (*xhi + *xlo);
  const double half = 0.5 * (*xhi - *xlo);

  // Vandermonde rows (1, t, t^2) in the scaled variable t = (x - mid) / half.
  Eigen::MatrixXd V(n, 3);
  Eigen::VectorXd Y(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double t = (x[static_cast<std::size_t>(j)] - mid) / half;
    V(j, 0) = 1.0;
    V(j, 1) = t;
    V(j, 2) = t * t;
    Y(j) = y[static_cast<std::size_t>(j)];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(V);
  const Eigen::Vector3d g = qr.solve(Y);

  // p(x) = g0 + g1 t + g2 t^2 with t = (x - mid)/half, expanded in powers of x.
  QuadraticFit out;
  const double inv = 1.0 / half;
  out.coeffs[2] = g(2) * inv * inv;
  out.coeffs[1] = g(1) * inv - 2.0 * g(2) * mid * inv * inv;
  out.coeffs[0] = g(0) - g(1) * mid * inv + g(2) * mid * mid * inv * inv;
  out.rank = static_cast<int>(qr.rank());

  double sse = 0.0;
  for (std::size_t j = 0; j < x.size(); ++j) {
    const double r = y[j] - out.eval(x[j]);
    sse += r * r;
  }
  out.rmse = std::sqrt(sse / static_cast<double>(x.size()));
  const auto [ylo, yhi] = std::minmax_element(y.begin(), y.end());
  const double range = *yhi - *ylo;
  // Values equal to rounding (a rate that is the same on every curve, say) have no range
  // to normalise by: the figure would be rounding noise divided by rounding noise.
  const double magnitude = std::max(std::fabs(*ylo), std::fabs(*yhi));
  out.nrmse_defined = range > 1e-9 * magnitude;
  out.nrmse = out.nrmse_defined ? out.rmse / range : 0.0;
  return out;
}

}  // namespace traction::fit
