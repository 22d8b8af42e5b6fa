#include "parameter_covariance.hpp"

#include "traction/fit/curve_fit.hpp"

#include <Eigen/Dense>
#include <boost/math/distributions/students_t.hpp>

#include <cmath>
#include <limits>
#include <utility>

namespace traction::fit::detail {

namespace {

// J^T J of the free blocks, accumulated over the residual blocks.
Eigen::MatrixXd normal_matrix(ceres::Problem& problem, const std::vector<double*>& blocks,
                              const std::vector<int>& free_idx) {
  const int m = static_cast<int>(free_idx.size());
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(m, m);
  std::vector<ceres::ResidualBlockId> ids;
  problem.GetResidualBlocks(&ids);
  std::vector<double> residuals, jac_storage;
  for (ceres::ResidualBlockId id : ids) {
    std::vector<double*> params;
    problem.GetParameterBlocksForResidualBlock(id, &params);
    const int n = problem.GetCostFunctionForResidualBlock(id)->num_residuals();
    residuals.resize(static_cast<std::size_t>(n));
    jac_storage.assign(static_cast<std::size_t>(n) * params.size(), 0.0);
    std::vector<double*> jacobians(params.size());
    // Ceres computes no Jacobian for constant blocks (and must not be asked to).
    for (std::size_t b = 0; b < params.size(); ++b)
      jacobians[b] = problem.IsParameterBlockConstant(params[b]) ? nullptr : jac_storage.data() + b * n;
    // With the loss, as ceres::Covariance sees the problem; a robust loss scales rows
    // but zeroes none, so the rank is the model's.
    problem.EvaluateResidualBlock(id, /*apply_loss_function=*/true, nullptr, residuals.data(),
                                  jacobians.data());
    // Column of each free parameter in this block's Jacobian (-1: not in the block).
    std::vector<int> col(static_cast<std::size_t>(m), -1);
    for (int f = 0; f < m; ++f)
      for (std::size_t b = 0; b < params.size(); ++b)
        if (params[b] == blocks[static_cast<std::size_t>(free_idx[static_cast<std::size_t>(f)])])
          col[static_cast<std::size_t>(f)] = static_cast<int>(b);
    for (int r = 0; r < m; ++r) {
      if (col[r] < 0) continue;
      const double* jr = jacobians[static_cast<std::size_t>(col[r])];
      for (int c = r; c < m; ++c) {
        if (col[c] < 0) continue;
        const double* jc = jacobians[static_cast<std::size_t>(col[c])];
        double sum = 0.0;
        for (int i = 0; i < n; ++i) sum += jr[i] * jc[i];
        jtj(r, c) += sum;
      }
    }
  }
  return jtj.selfadjointView<Eigen::Upper>();
}

}  // namespace

ParameterCovariance parameter_covariance(ceres::Problem& problem, const std::vector<double*>& blocks,
                                         const std::vector<bool>& fixed, double residual_variance,
                                         int max_ceres_residuals) {
  const std::size_t nb = blocks.size();
  ParameterCovariance out;
  out.std_error.assign(nb, std::nullopt);
  out.covariance.assign(nb, std::vector<double>(nb, 0.0));
  out.correlation.assign(nb, std::vector<double>(nb, 0.0));
  for (std::size_t i = 0; i < nb; ++i) out.correlation[i][i] = 1.0;

  std::vector<int> free_idx;
  for (std::size_t i = 0; i < nb; ++i) {
    if (fixed[i]) problem.SetParameterBlockConstant(blocks[i]);
    else free_idx.push_back(static_cast<int>(i));
  }
  const int m = static_cast<int>(free_idx.size());
  if (m == 0) {
    out.message = "every parameter is at a bound";
    return out;
  }
  if (!(residual_variance >= 0.0) || !std::isfinite(residual_variance)) {
    out.message = "no degrees of freedom left for the residual variance";
    return out;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normal_matrix(problem, blocks, free_idx));
  const Eigen::VectorXd& lambda = eig.eigenvalues();  // ascending
  if (eig.info() != Eigen::Success || !(lambda(0) > 0.0) || lambda(0) / lambda(m - 1) < 1e-14) {
    out.message =
        "the Jacobian is rank-deficient in the free parameters: they are not identifiable "
        "from these points";
    return out;
  }

  Eigen::MatrixXd unit(m, m);  // covariance for unit-variance residuals
  if (problem.NumResiduals() <= max_ceres_residuals) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<const double*> free_blocks;
    for (int i : free_idx) free_blocks.push_back(blocks[static_cast<std::size_t>(i)]);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (std::size_t a = 0; a < free_blocks.size(); ++a)
      for (std::size_t b = a; b < free_blocks.size(); ++b) pairs.emplace_back(free_blocks[a], free_blocks[b]);
    if (!cov.Compute(pairs, &problem)) {
      out.message = "ceres::Covariance failed: the free parameters are not identifiable";
      return out;
    }
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(m, m);
    cov.GetCovarianceMatrix(free_blocks, c.data());
    unit = c;
  } else {
    unit = eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  }
  const Eigen::MatrixXd c = unit * residual_variance;
  for (int r = 0; r < m; ++r) {
    const std::size_t ir = static_cast<std::size_t>(free_idx[static_cast<std::size_t>(r)]);
    out.std_error[ir] = std::sqrt(std::max(c(r, r), 0.0));
    for (int k = 0; k < m; ++k) {
      const std::size_t ik = static_cast<std::size_t>(free_idx[static_cast<std::size_t>(k)]);
      out.covariance[ir][ik] = c(r, k);
      const double d = c(r, r) * c(k, k);
      out.correlation[ir][ik] = r == k ? 1.0 : (d > 0.0 ? c(r, k) / std::sqrt(d) : 0.0);
    }
  }
  out.available = true;
  return out;
}

}  // namespace traction::fit::detail

namespace traction::fit {

double student_t_quantile(double p, int dof) {
  if (!(p > 0.0 && p < 1.0) || dof < 1) return std::numeric_limits<double>::quiet_NaN();
  return boost::math::quantile(boost::math::students_t_distribution<double>(dof), p);
}

}  // namespace traction::fit
