#include "normal_equations.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace traction::fit::detail {

NormalEquationCost::NormalEquationCost(std::vector<std::unique_ptr<ceres::CostFunction>> chunks,
                                       std::unique_ptr<ceres::LossFunction> loss)
    : chunks_(std::move(chunks)), loss_(std::move(loss)) {
  m_ = static_cast<int>(chunks_.front()->parameter_block_sizes().size());
  for (const auto& c : chunks_) max_rows_ = std::max(max_rows_, c->num_residuals());
  set_num_residuals(m_ + 1);
  for (int i = 0; i < m_; ++i) mutable_parameter_block_sizes()->push_back(1);
}

bool NormalEquationCost::Evaluate(double const* const* params, double* residuals, double** jacobians) const {
  const bool want = jacobians != nullptr;
  const auto m = static_cast<std::size_t>(m_);
  const auto rows = static_cast<std::size_t>(max_rows_);
  std::vector<double> r(rows), jac(want ? rows * m : 0);
  std::vector<double*> jp(m, nullptr);
  if (want)
    for (std::size_t i = 0; i < m; ++i) jp[i] = jacobians[i] ? jac.data() + i * rows : nullptr;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(m_, m_);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m_);
  Eigen::VectorXd row(m_);
  double two_cost = 0.0;
  for (const auto& chunk : chunks_) {
    if (!chunk->Evaluate(params, r.data(), want ? jp.data() : nullptr)) return false;
    const auto n = static_cast<std::size_t>(chunk->num_residuals());
    for (std::size_t j = 0; j < n; ++j) {
      double rho[3] = {r[j] * r[j], 1.0, 0.0};
      if (loss_) loss_->Evaluate(r[j] * r[j], rho);
      two_cost += rho[0];
      if (!want) continue;
      for (std::size_t i = 0; i < m; ++i) row[static_cast<Eigen::Index>(i)] = jp[i] ? jp[i][j] : 0.0;
      g.noalias() += (rho[1] * r[j]) * row;
      h.selfadjointView<Eigen::Lower>().rankUpdate(row, rho[1]);
    }
  }
  if (!std::isfinite(two_cost)) return false;
  std::fill(residuals, residuals + m_ + 1, 0.0);
  if (!want) {
    residuals[m_] = std::sqrt(two_cost);
    return true;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(h.selfadjointView<Eigen::Lower>());
  if (eig.info() != Eigen::Success || !g.allFinite()) return false;
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const double top = std::max(lambda.maxCoeff(), 0.0);
  double projected = 0.0;
  for (std::size_t i = 0; i < m; ++i)
    if (jacobians[i]) std::fill(jacobians[i], jacobians[i] + m_ + 1, 0.0);
  for (int k = 0; k < m_; ++k) {
    if (!(lambda[k] > kRankTolerance * top)) continue;
    const double root = std::sqrt(lambda[k]);
    const double rk = eig.eigenvectors().col(k).dot(g) / root;
    residuals[k] = rk;
    projected += rk * rk;
    for (std::size_t i = 0; i < m; ++i)
      if (jacobians[i]) jacobians[i][k] = root * eig.eigenvectors()(static_cast<Eigen::Index>(i), k);
  }
  residuals[m_] = std::sqrt(std::max(0.0, two_cost - projected));
  return true;
}

}  // namespace traction::fit::detail
