#include "normal_equations.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace traction::fit::detail {

bool gram_root(const Eigen::MatrixXd& M, const Eigen::VectorXd& g, GramRoot& out) {
  const Eigen::Index m = M.rows();
  out.rows = Eigen::MatrixXd::Zero(m, m);
  out.residuals = Eigen::VectorXd::Zero(m);
  if (!M.allFinite() || !g.allFinite()) return false;
  Eigen::VectorXd scale(m);
  for (Eigen::Index i = 0; i < m; ++i) scale(i) = M(i, i) > 0.0 ? std::sqrt(M(i, i)) : 1.0;
  const Eigen::VectorXd inverse = scale.cwiseInverse();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(inverse.asDiagonal() * M * inverse.asDiagonal());
  if (eig.info() != Eigen::Success) return false;
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const double top = std::max(lambda.maxCoeff(), 0.0);
  const Eigen::VectorXd scaled_g = inverse.cwiseProduct(g);
  for (Eigen::Index k = 0; k < m; ++k) {
    if (!(lambda(k) > kGramRankTolerance * top)) continue;
    const double root = std::sqrt(lambda(k));
    out.rows.row(k) = root * eig.eigenvectors().col(k).transpose().cwiseProduct(scale.transpose());
    out.residuals(k) = eig.eigenvectors().col(k).dot(scaled_g) / root;
  }
  return true;
}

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
  // The lower triangle of H summed by hand: Eigen's rank update of a dynamic matrix costs
  // more per point than the 21 products of six parameters.
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(m_, m_);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m_);
  std::vector<double> row(m);
  double two_cost = 0.0;
  for (const auto& chunk : chunks_) {
    if (!chunk->Evaluate(params, r.data(), want ? jp.data() : nullptr)) return false;
    const auto n = static_cast<std::size_t>(chunk->num_residuals());
    for (std::size_t j = 0; j < n; ++j) {
      double rho[3] = {r[j] * r[j], 1.0, 0.0};
      if (loss_) loss_->Evaluate(r[j] * r[j], rho);
      two_cost += rho[0];
      if (!want) continue;
      for (std::size_t i = 0; i < m; ++i) row[i] = jp[i] ? jp[i][j] : 0.0;
      const double gr = rho[1] * r[j];
      for (std::size_t a = 0; a < m; ++a) {
        const auto ia = static_cast<Eigen::Index>(a);
        g(ia) += gr * row[a];
        const double wa = rho[1] * row[a];
        for (std::size_t b = 0; b <= a; ++b) h(ia, static_cast<Eigen::Index>(b)) += wa * row[b];
      }
    }
  }
  if (!std::isfinite(two_cost)) return false;
  std::fill(residuals, residuals + m_ + 1, 0.0);
  if (!want) {
    residuals[m_] = std::sqrt(two_cost);
    return true;
  }
  GramRoot root;
  if (!gram_root(h.selfadjointView<Eigen::Lower>(), g, root)) return false;
  for (int k = 0; k < m_; ++k) residuals[k] = root.residuals[k];
  for (std::size_t i = 0; i < m; ++i) {
    if (!jacobians[i]) continue;
    for (int k = 0; k < m_; ++k) jacobians[i][k] = root.rows(k, static_cast<Eigen::Index>(i));
    jacobians[i][m_] = 0.0;
  }
  const double projected = root.residuals.squaredNorm();
  residuals[m_] = std::sqrt(std::max(0.0, two_cost - projected));
  return true;
}

}  // namespace traction::fit::detail
