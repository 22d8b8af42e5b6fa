#include "parameter_covariance.hpp"

#include "traction/fit/curve_fit.hpp"

#include <Eigen/Dense>
#include <boost/math/distributions/students_t.hpp>

#include <algorithm>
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

// `out` sized for every block, fixed ones without a covariance; c over the free ones.
ParameterCovariance empty_covariance(std::size_t nb) {
  ParameterCovariance out;
  out.std_error.assign(nb, std::nullopt);
  out.covariance.assign(nb, std::vector<double>(nb, 0.0));
  out.correlation.assign(nb, std::vector<double>(nb, 0.0));
  for (std::size_t i = 0; i < nb; ++i) out.correlation[i][i] = 1.0;
  return out;
}

void fill(const Eigen::MatrixXd& c, const std::vector<int>& free_idx, ParameterCovariance& out) {
  const int m = static_cast<int>(free_idx.size());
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
}

// lambda >= 0 minimising 1/2 lambda^T Q lambda + b^T lambda (Q positive semi-definite):
// the dual of the Gauss-Newton model's step under the linearised conditions. Projected
// Gauss-Seidel, which converges for such Q; the conditions near their margin are few.
Eigen::VectorXd nonnegative_qp(const Eigen::MatrixXd& Q, const Eigen::VectorXd& b) {
  constexpr int kMaxSweeps = 20000;
  const Eigen::Index n = b.size();
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(n);
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    double change = 0.0, size = 0.0;
    for (Eigen::Index c = 0; c < n; ++c) {
      if (!(Q(c, c) > 0.0)) continue;
      const double next = std::max(0.0, lambda(c) - (Q.row(c).dot(lambda) + b(c)) / Q(c, c));
      change = std::max(change, std::fabs(next - lambda(c)) * std::sqrt(Q(c, c)));
      size = std::max(size, next * std::sqrt(Q(c, c)));
      lambda(c) = next;
    }
    if (change <= 1e-13 * size || size == 0.0) break;
  }
  return lambda;
}

}  // namespace

ParameterCovariance parameter_covariance(ceres::Problem& problem, const std::vector<double*>& blocks,
                                         const std::vector<bool>& fixed, double residual_variance,
                                         int max_ceres_residuals) {
  const std::size_t nb = blocks.size();
  ParameterCovariance out = empty_covariance(nb);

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
  if (eig.info() != Eigen::Success || !(lambda(0) > 0.0) || lambda(0) / lambda(m - 1) < kMinEigenRatio) {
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
  fill(unit * residual_variance, free_idx, out);
  return out;
}

namespace {

// The free blocks' Jacobian in the variables y = D^-1 x, D = diag(J^T J)^-1/2, so that
// the rank tests judge the problem and not the units of the parameters (B_i2 multiplies
// k^2): H = J^T J and g = J^T r there, d = diag(D), and H's eigen-decomposition.
struct ScaledProblem {
  Eigen::MatrixXd H;
  Eigen::VectorXd g, d;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig;
  std::string failure;  // why there is none
};
ScaledProblem scaled_problem(ceres::Problem& problem, const std::vector<double*>& blocks,
                             const std::vector<int>& free_idx) {
  ScaledProblem out;
  ceres::Problem::EvaluateOptions eo;
  for (int i : free_idx) eo.parameter_blocks.push_back(blocks[static_cast<std::size_t>(i)]);
  std::vector<double> gradient;
  ceres::CRSMatrix crs;
  if (!problem.Evaluate(eo, nullptr, nullptr, &gradient, &crs)) {
    out.failure = "the residuals cannot be evaluated at the optimum";
    return out;
  }
  // J^T J from each row's nonzeros: a family's row holds its curve's index and the
  // subparameters only, so this costs N (18 + 1)^2, not the dense N m^2 (m = 1016 at
  // 1000 curves). Summed in long double: the dense product's blocked sums round less
  // than one running sum of N terms.
  const Eigen::Index m = crs.num_cols;
  const auto nonzeros = [&](std::size_t r) { return std::pair{crs.rows[r], crs.rows[r + 1]}; };
  std::vector<long double> norm(static_cast<std::size_t>(m), 0.0L);
  for (std::size_t r = 0; r < static_cast<std::size_t>(crs.num_rows); ++r)
    for (auto [e, end] = nonzeros(r); e < end; ++e) {
      const long double v = crs.values[static_cast<std::size_t>(e)];
      norm[static_cast<std::size_t>(crs.cols[static_cast<std::size_t>(e)])] += v * v;
    }
  out.d.resize(m);
  for (Eigen::Index f = 0; f < m; ++f) out.d(f) = static_cast<double>(norm[static_cast<std::size_t>(f)]);
  if (!(out.d.minCoeff() > 0.0)) {
    out.failure = "a free parameter does not enter the residuals: it is not identifiable from these points";
    return out;
  }
  out.d = out.d.cwiseSqrt().cwiseInverse();
  Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic> h = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>::Zero(m, m);
  for (std::size_t r = 0; r < static_cast<std::size_t>(crs.num_rows); ++r) {
    const auto [begin, end] = nonzeros(r);
    for (int e = begin; e < end; ++e) {
      const int ce = crs.cols[static_cast<std::size_t>(e)];
      const long double ve = static_cast<long double>(crs.values[static_cast<std::size_t>(e)] * out.d(ce));
      for (int f = begin; f < end; ++f) {
        const int cf = crs.cols[static_cast<std::size_t>(f)];
        h(ce, cf) += ve * static_cast<long double>(crs.values[static_cast<std::size_t>(f)] * out.d(cf));
      }
    }
  }
  out.H = h.cast<double>();
  out.g = out.d.cwiseProduct(Eigen::Map<const Eigen::VectorXd>(gradient.data(), static_cast<Eigen::Index>(gradient.size())));
  out.eig.compute(out.H);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>& eig = out.eig;
  if (eig.info() != Eigen::Success || !(eig.eigenvalues()(0) > 0.0) ||
      eig.eigenvalues()(0) / eig.eigenvalues()(m - 1) < kMinEigenRatio)
    out.failure = "the Jacobian is rank-deficient in the free parameters: they are not identifiable from these points";
  return out;
}

// The conditions that bind, from the dual of the Gauss-Newton model's step under their
// linearisation (A: their gradients in the scaled variables): out.binding, multiplier
// and held.
void find_binding(const ScaledProblem& p, const Eigen::MatrixXd& A, const Eigen::VectorXd& slack, double sse,
                  int points, double binding_displacement, ConstrainedCovariance& out) {
  const Eigen::Index nc = A.rows(), m = p.H.rows();
  // (Without conditions there is nothing to solve for: Eigen's triangular solve would
  // touch the first coefficient of an empty right-hand side.)
  if (nc == 0) return;
  const Eigen::LDLT<Eigen::MatrixXd> Hf(p.H);
  const Eigen::MatrixXd HiAt = Hf.solve(A.transpose());
  const Eigen::MatrixXd Q = A * HiAt;
  const Eigen::VectorXd lambda = nonnegative_qp(Q, slack - HiAt.transpose() * p.g);
  // The conditions with a multiplier bind if together they hold the estimate at least
  // binding_displacement standard errors from the model's unconstrained step,
  // |A^T lambda|_{H^-1} / s: at a free optimum g is 0 up to the solver's tolerance, and
  // the grid points of a condition that binds along a curve of (k, s) share the force.
  const double s_free = std::sqrt(sse / std::max(points - static_cast<int>(m), 1));
  out.held = std::sqrt(std::max(lambda.dot(Q * lambda), 0.0)) / s_free;
  if (out.held > binding_displacement)
    for (Eigen::Index c = 0; c < nc; ++c)
      if (lambda(c) * std::sqrt(std::max(Q(c, c), 0.0)) > 1e-9 * out.held * s_free)
        out.binding.push_back(static_cast<int>(c));
  std::sort(out.binding.begin(), out.binding.end(), [&](int x, int y) { return lambda(x) > lambda(y); });
  for (int c : out.binding) out.multiplier.push_back(lambda(c));
}

// Z: the null space of the binding gradients (rows of A), from the SVD of their unit
// rows; out.rank their rank.
Eigen::MatrixXd tangent_space(const Eigen::MatrixXd& A, ConstrainedCovariance& out) {
  const Eigen::Index m = A.cols();
  out.rank = 0;
  if (out.binding.empty()) return Eigen::MatrixXd::Identity(m, m);
  Eigen::MatrixXd Ab(static_cast<Eigen::Index>(out.binding.size()), m);
  for (std::size_t a = 0; a < out.binding.size(); ++a)
    Ab.row(static_cast<Eigen::Index>(a)) = A.row(out.binding[a]).normalized();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Ab, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  for (Eigen::Index i = 0; i < sv.size(); ++i) out.rank += sv(i) > kConstraintRankTolerance * sv(0) ? 1 : 0;
  return svd.matrixV().rightCols(m - out.rank);
}

}  // namespace

ConstrainedCovariance constrained_parameter_covariance(ceres::Problem& problem, const std::vector<double*>& blocks,
                                                       const std::vector<bool>& fixed,
                                                       const std::vector<LinearInequality>& conditions, double sse,
                                                       int points, double binding_displacement) {
  ConstrainedCovariance out;
  out.covariance = empty_covariance(blocks.size());
  std::vector<int> free_idx;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    if (fixed[i]) problem.SetParameterBlockConstant(blocks[i]);
    else free_idx.push_back(static_cast<int>(i));
  }
  const int m = static_cast<int>(free_idx.size());
  if (m == 0) {
    out.covariance.message = "every parameter is at a bound";
    return out;
  }
  const ScaledProblem p = scaled_problem(problem, blocks, free_idx);
  if (!p.failure.empty()) {
    out.covariance.message = p.failure;
    return out;
  }
  // The conditions' gradients in the scaled free variables.
  const auto nc = static_cast<Eigen::Index>(conditions.size());
  Eigen::MatrixXd A(nc, m);
  Eigen::VectorXd slack(nc);
  for (Eigen::Index c = 0; c < nc; ++c) {
    const LinearInequality& l = conditions[static_cast<std::size_t>(c)];
    for (int f = 0; f < m; ++f) A(c, f) = l.gradient[static_cast<std::size_t>(free_idx[static_cast<std::size_t>(f)])] * p.d(f);
    slack(c) = l.slack;
  }
  find_binding(p, A, slack, sse, points, binding_displacement, out);
  const Eigen::MatrixXd Z = tangent_space(A, out);
  out.dof = points - m + out.rank;
  out.residual_variance = out.dof > 0 ? sse / out.dof : std::numeric_limits<double>::quiet_NaN();
  if (!(out.residual_variance >= 0.0) || !std::isfinite(out.residual_variance)) {
    out.covariance.message = "no degrees of freedom left for the residual variance";
    return out;
  }
  if (Z.cols() == 0) {
    out.covariance.message = "the binding conditions fix every free parameter";
    return out;
  }
  // No condition binds: Z = I, and Z^T H Z is H to the bit, already decomposed.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> on_tangent;
  if (!out.binding.empty()) on_tangent.compute(Z.transpose() * p.H * Z);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>& reduced = out.binding.empty() ? p.eig : on_tangent;
  const Eigen::VectorXd& rl = reduced.eigenvalues();
  if (reduced.info() != Eigen::Success || !(rl(0) > 0.0) || rl(0) / rl(rl.size() - 1) < kMinEigenRatio) {
    out.covariance.message = "the Jacobian is rank-deficient on the binding conditions' tangent space";
    return out;
  }
  const Eigen::MatrixXd W = out.binding.empty() ? reduced.eigenvectors() : Eigen::MatrixXd(Z * reduced.eigenvectors());
  const Eigen::MatrixXd unit = p.d.asDiagonal() * (W * rl.cwiseInverse().asDiagonal() * W.transpose()) * p.d.asDiagonal();
  fill(unit * out.residual_variance, free_idx, out.covariance);
  return out;
}

}  // namespace traction::fit::detail

namespace traction::fit {

double student_t_quantile(double p, int dof) {
  if (!(p > 0.0 && p < 1.0) || dof < 1) return std::numeric_limits<double>::quiet_NaN();
  return boost::math::quantile(boost::math::students_t_distribution<double>(dof), p);
}

}  // namespace traction::fit
