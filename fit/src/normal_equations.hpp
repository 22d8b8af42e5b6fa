#pragma once
// Internal to fit/: a least-squares problem over many points handed to Ceres through its
// normal equations, so that a fit of 10^7 points holds no Jacobian.
//
// Levenberg-Marquardt needs of the problem min C(x) = 1/2 sum_j rho(r_j(x)^2) only the
// cost C, the gradient g = sum_j rho'_j r_j J_j and the Gauss-Newton matrix
// H = sum_j rho'_j J_j^T J_j (J_j the row of point j; rho' = 1 for the squared loss, the
// IRLS weight for a robust loss). One pass over the points accumulates them; Ceres then
// sees m + 1 residuals
//
//   r~ = (Lambda^{-1/2} V^T g, e),   J~ = (Lambda^{1/2} V^T; 0),   H = V Lambda V^T,
//
// with J~^T J~ = H, J~^T r~ = g and e^2 = 2 C - |Lambda^{-1/2} V^T g|^2 >= 0 (for a
// concave rho, rho(s) >= s rho'(s), so the projected part never exceeds 2 C), so that
// 1/2 |r~|^2 = C. Every step, model decrease and stopping test of the solver is then
// that of the full problem, and ceres::Covariance of the m + 1 residuals is H^{-1}.
// The rows come from gram_root.

#include <ceres/ceres.h>

#include <Eigen/Dense>

#include <memory>
#include <vector>

namespace traction::fit::detail {

// Rows R (m x m) with R^T R = M for a symmetric positive semi-definite M, and residuals
// t with R^T t = g in the row space of R: a least-squares problem with Gauss-Newton
// matrix M and gradient g in m rows. From the eigen-decomposition of M scaled to a unit
// diagonal, S^-1 M S^-1 = V Lambda V^T, so that small columns keep their digits:
// R = Lambda^{1/2} V^T S and t = Lambda^{-1/2} V^T S^-1 g. Directions whose eigenvalue is
// at most kGramRankTolerance times the largest carry no information: their rows are zero,
// as the full Jacobian's rank deficiency would be. False when M or g is not finite.
inline constexpr double kGramRankTolerance = 1e-14;
struct GramRoot {
  Eigen::MatrixXd rows;
  Eigen::VectorXd residuals;
};
bool gram_root(const Eigen::MatrixXd& M, const Eigen::VectorXd& g, GramRoot& out);

class NormalEquationCost final : public ceres::CostFunction {
 public:
  // `chunks`: cost functions over consecutive runs of points, all with the same
  // parameter blocks, each of size 1; `loss` is applied to every point's squared
  // residual (null: the squared loss).
  NormalEquationCost(std::vector<std::unique_ptr<ceres::CostFunction>> chunks,
                     std::unique_ptr<ceres::LossFunction> loss);

  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override;

 private:
  std::vector<std::unique_ptr<ceres::CostFunction>> chunks_;
  std::unique_ptr<ceres::LossFunction> loss_;
  int m_;
  int max_rows_ = 0;
};

}  // namespace traction::fit::detail
