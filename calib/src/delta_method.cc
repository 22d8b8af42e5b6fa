#include "traction/calib/delta_method.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace traction::calib {

DeltaMethodResult delta_method(const runtime::Calibration<double>& cal, const SubparameterCovarianceMatrix& cov,
                               const FamilyFunction& f) {
  constexpr int kS = runtime::kSubparamsPerParam;
  DeltaMethodResult out;
  const std::optional<std::vector<double>> y0 = f(cal);
  ++out.evaluations;
  if (!y0) {
    out.message = "the computation fails at the family itself";
    return out;
  }
  std::vector<int> vars;  // the subparameters with a covariance
  for (int b = 0; b < kSubparameterCount; ++b)
    if (cov.defined[static_cast<std::size_t>(b)]) vars.push_back(b);
  const auto m = static_cast<Eigen::Index>(vars.size());
  Eigen::MatrixXd c(m, m);
  for (Eigen::Index a = 0; a < m; ++a)
    for (Eigen::Index b = 0; b < m; ++b)
      c(a, b) = cov.matrix[static_cast<std::size_t>(vars[static_cast<std::size_t>(a)])]
                          [static_cast<std::size_t>(vars[static_cast<std::size_t>(b)])];
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c);
  if (eig.info() != Eigen::Success) {
    out.message = "the eigen-decomposition of the covariance failed";
    return out;
  }
  const std::size_t ny = y0->size();
  std::vector<double> var(ny, 0.0);
  for (Eigen::Index e = 0; e < m; ++e) {
    const double lambda = eig.eigenvalues()(e);
    if (!(lambda > 0.0)) continue;  // a direction without variance adds none
    const double h = kDeltaStep * std::sqrt(lambda);
    std::optional<std::vector<double>> side[2];
    for (int sgn = 0; sgn < 2; ++sgn) {
      runtime::Calibration<double> moved = cal;
      for (Eigen::Index a = 0; a < m; ++a) {
        const int b = vars[static_cast<std::size_t>(a)];
        moved.sub[b / kS][b % kS] += (sgn == 0 ? h : -h) * eig.eigenvectors()(a, e);
      }
      side[sgn] = f(moved);
      ++out.evaluations;
      if (!side[sgn] || side[sgn]->size() != ny) {
        out.message = fmt::format("the computation fails when the subparameters move by {} {} of a standard error "
                                  "along principal axis {} of their covariance",
                                  sgn == 0 ? "+" : "-", kDeltaStep, e);
        return out;
      }
    }
    for (std::size_t o = 0; o < ny; ++o) {
      const double slope = ((*side[0])[o] - (*side[1])[o]) / (2.0 * h);  // g . v_e
      var[o] += lambda * slope * slope;
    }
  }
  for (double v : var) out.std_error.push_back(std::sqrt(v));
  out.available = true;
  return out;
}

}  // namespace traction::calib
