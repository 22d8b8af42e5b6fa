#include "traction/calib/delta_method.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace traction::calib {

std::string weak_hold_caveat(bool constrained, double held_se) {
  if (!constrained || held_se >= kSignificantHold) return {};
  return fmt::format("the covariance is restricted to conditions of the family that bind, but they hold the estimate "
                     "only {:.2f} standard errors from the unconstrained step (below {}, the one-sided 5 % test): the "
                     "data do not tell whether they bind, and where refits end on both sides of them the standard "
                     "error can understate the spread (docs/accuracy.md)",
                     held_se, kSignificantHold);
}

DeltaMethodResult delta_method(const runtime::Calibration<double>& cal, const SubparameterCovarianceMatrix& cov,
                               const FamilyFunction& f) {
  constexpr int kS = runtime::kSubparamsPerParam;
  DeltaMethodResult out;
  out.caveat = weak_hold_caveat(cov.constrained, cov.held_se);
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
  const auto moved_by = [&](Eigen::Index e, double h) {
    runtime::Calibration<double> moved = cal;
    for (Eigen::Index a = 0; a < m; ++a) {
      const int b = vars[static_cast<std::size_t>(a)];
      moved.sub[b / kS][b % kS] += h * eig.eigenvectors()(a, e);
    }
    std::optional<std::vector<double>> y = f(moved);
    ++out.evaluations;
    if (y && y->size() != ny) y.reset();
    return y;
  };
  for (Eigen::Index e = 0; e < m; ++e) {
    const double lambda = eig.eigenvalues()(e);
    if (!(lambda > 0.0)) continue;  // a direction without variance adds none
    // Central differences; where a side leaves the families the runtime accepts (a
    // family fitted at a condition's margin, such as d kappa'/dk >= margin), a step a
    // kDeltaShrink-th as long; then the one-sided difference from the side that is
    // accepted, the derivative of f along the axis from within the accepted families.
    const double h = kDeltaStep * std::sqrt(lambda);
    std::optional<std::vector<double>> up = moved_by(e, h), down = moved_by(e, -h);
    double step = h;
    if (!up || !down) {
      std::optional<std::vector<double>> up2 = moved_by(e, h / kDeltaShrink), down2 = moved_by(e, -h / kDeltaShrink);
      if (up2 && down2) {
        up = up2;
        down = down2;
        step = h / kDeltaShrink;
      }
    }
    std::vector<double> slope(ny);
    if (up && down) {
      for (std::size_t o = 0; o < ny; ++o) slope[o] = ((*up)[o] - (*down)[o]) / (2.0 * step);  // g . v_e
    } else if (up || down) {
      const std::vector<double>& side = up ? *up : *down;
      for (std::size_t o = 0; o < ny; ++o) slope[o] = (up ? 1.0 : -1.0) * (side[o] - (*y0)[o]) / step;
      ++out.one_sided;
    } else {
      out.message = fmt::format("the computation fails when the subparameters move by +- {} and +- {} of a standard "
                                "error along principal axis {} of their covariance",
                                kDeltaStep, kDeltaStep / kDeltaShrink, e);
      return out;
    }
    for (std::size_t o = 0; o < ny; ++o) var[o] += lambda * slope[o] * slope[o];
  }
  for (double v : var) out.std_error.push_back(std::sqrt(v));
  out.available = true;
  return out;
}

}  // namespace traction::calib
