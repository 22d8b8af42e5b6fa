#pragma once
// Internal to fit/: the residuals of the kappa'-model with exact derivatives, shared by
// every fit of the library (reference curves and field data).
//
// A block covers a run of points so that a least-squares fit of 10^6 points makes a
// few thousand residual blocks, not a million; robust losses act on a block's squared
// norm, so callers use one point per block with a robust loss.

#include <ceres/ceres.h>

#include <cmath>
#include <cstddef>

namespace traction::fit::detail {

// Parametrisations of the six parameter blocks (each of size 1):
//  kReference: (a0, c0, b0, c1, b1, d), model y = a0 - c0 e^{-b0 s} - c1 e^{-b1 s} - d s
//              (eq. 17 with the linear term; the paper's model holds d at 0)
//  kBiasFree:  (rho_e, c0, b0, c1, b1, d), a0 = c0 + c1 so that kappa'(0) = 0, and the
//              model is the biased curve y = kappa(s) = kappa'(s) - rho_e (eq. 26)
enum class Parametrisation { kReference, kBiasFree };

class KappaResiduals final : public ceres::CostFunction {
 public:
  // Points [begin, begin + count) of the arrays; weights may be null (all 1). The
  // arrays must outlive the cost function.
  KappaResiduals(const double* slip, const double* y, const double* weights, std::size_t begin,
                 std::size_t count, Parametrisation p)
      : slip_(slip + begin), y_(y + begin), w_(weights ? weights + begin : nullptr), count_(count), p_(p) {
    set_num_residuals(static_cast<int>(count));
    for (int i = 0; i < 6; ++i) mutable_parameter_block_sizes()->push_back(1);
  }

  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const double first = params[0][0];
    const double c0 = params[1][0], b0 = params[2][0], c1 = params[3][0], b1 = params[4][0];
    const double d = params[5][0];
    const bool bias_free = p_ == Parametrisation::kBiasFree;
    for (std::size_t j = 0; j < count_; ++j) {
      const double s = slip_[j];
      const double e0 = std::exp(-b0 * s);
      const double e1 = std::exp(-b1 * s);
      const double sw = w_ ? std::sqrt(w_[j]) : 1.0;
      const double model = bias_free ? c0 * (1.0 - e0) + c1 * (1.0 - e1) - d * s - first
                                     : first - c0 * e0 - c1 * e1 - d * s;
      residuals[j] = sw * (y_[j] - model);
      if (jacobians == nullptr) continue;
      // d residual / d parameter = -sw * d model / d parameter
      if (jacobians[0]) jacobians[0][j] = bias_free ? sw : -sw;
      if (jacobians[1]) jacobians[1][j] = bias_free ? -sw * (1.0 - e0) : sw * e0;
      if (jacobians[2]) jacobians[2][j] = -sw * c0 * s * e0;
      if (jacobians[3]) jacobians[3][j] = bias_free ? -sw * (1.0 - e1) : sw * e1;
      if (jacobians[4]) jacobians[4][j] = -sw * c1 * s * e1;
      if (jacobians[5]) jacobians[5][j] = sw * s;
    }
    return true;
  }

 private:
  const double* slip_;
  const double* y_;
  const double* w_;
  std::size_t count_;
  Parametrisation p_;
};

// Points per residual block for the squared loss.
inline constexpr std::size_t kPointsPerBlock = 64;

}  // namespace traction::fit::detail
