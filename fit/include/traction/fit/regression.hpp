#pragma once
// Quadratic least-squares regression by the Vandermonde matrix (docs/method.md eqs. 21-24):
//
//   y_j ~ p0 + p1 x_j + p2 x_j^2,   V = [1 x_j x_j^2]_j,   p = argmin ||V p - y||_2
//
// solved with a column-pivoting Householder QR (Eigen) on V with x scaled to [-1, 1]
// first, so that the conditioning does not depend on the units of x, and the
// coefficients mapped back to x.
//
// Example:
//   auto r = traction::fit::fit_quadratic({0.3, 0.5, 0.7, 0.8}, {1.0, 1.4, 2.1, 2.5});
//   double y = r.eval(0.6);

#include <array>
#include <string>
#include <vector>

namespace traction::fit {

struct QuadraticFit {
  std::array<double, 3> coeffs{};  // p0, p1, p2
  double rmse = 0.0;
  // eq. (20) on the regressed values: rmse / (max y - min y). Undefined (the values
  // are all equal to rounding, for example a parameter at its bound on every curve) when
  // nrmse_defined is false; nrmse is then 0 and rmse says how close the fit is.
  double nrmse = 0.0;
  bool nrmse_defined = true;
  int rank = 3;

  double eval(double x) const noexcept { return coeffs[0] + (coeffs[1] + coeffs[2] * x) * x; }
};

// Needs at least three distinct x. Throws std::invalid_argument otherwise, or on NaN.
QuadraticFit fit_quadratic(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace traction::fit
