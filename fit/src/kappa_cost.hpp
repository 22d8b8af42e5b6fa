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

#include "traction/runtime/model.hpp"

namespace traction::fit::detail {

// Parametrisations of the six parameter blocks (each of size 1):
//  kReference: (a0, c0, b0, c1, b1, d), model y = kappa'(s; q) (runtime::curve_jet,
//              eq. 17 with the linear term; the paper's model holds d at 0)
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
    const bool bias_free = p_ == Parametrisation::kBiasFree;
    const double c0 = params[1][0], c1 = params[3][0];
    // kBiasFree: q = (c0 + c1, c0, b0, c1, b1, d) and y = kappa'(s; q) - rho_e, so that
    // d y/d rho_e = -1 and d y/d c_j = d kappa'/d a0 + d kappa'/d c_j = 1 - E_j.
    const runtime::CurveParams<double> q{bias_free ? c0 + c1 : params[0][0], c0, params[2][0], c1, params[4][0],
                                         params[5][0]};
    const double shift = bias_free ? params[0][0] : 0.0;
    for (std::size_t j = 0; j < count_; ++j) {
      const auto m = runtime::curve_jet<runtime::kJetGradient>(q, slip_[j]);
      const double sw = w_ ? std::sqrt(w_[j]) : 1.0;
      residuals[j] = sw * (y_[j] - (m.value - shift));
      if (jacobians == nullptr) continue;
      // d residual / d parameter = -sw * d model / d parameter
      double dm[runtime::kParamCount];
      for (int i = 0; i < runtime::kParamCount; ++i) dm[i] = m.dq[i];
      if (bias_free) {
        dm[runtime::kA0] = -1.0;
        dm[runtime::kC0] += m.dq[runtime::kA0];
        dm[runtime::kC1] += m.dq[runtime::kA0];
      }
      for (int i = 0; i < runtime::kParamCount; ++i)
        if (jacobians[i]) jacobians[i][j] = -sw * dm[i];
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
