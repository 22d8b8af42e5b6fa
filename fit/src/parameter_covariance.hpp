#pragma once
// Internal to fit/: the covariance of the parameters of a solved Ceres problem, scaled
// by the residual variance, for any model whose parameters are size-1 blocks. Written
// for field_fit.cc and meant to be shared: it does not know the model.
//
// Parameters at a bound are held constant (their rows and columns are 0). Before
// ceres::Covariance runs, the normal matrix J^T J of the free parameters is
// accumulated block by block (no N x m matrix is formed, so 10^6 points cost a few MB)
// and its eigenvalues checked: lambda_min / lambda_max < 1e-14, i.e. a reciprocal
// condition number of J below 1e-7, means "not identifiable" and is reported in the
// message instead of letting Ceres log a rank-deficiency error.

#include <ceres/ceres.h>

#include <optional>
#include <string>
#include <vector>

namespace traction::fit::detail {

struct ParameterCovariance {
  bool available = false;
  std::string message;                            // why not, when not
  std::vector<std::optional<double>> std_error;   // per block; none for fixed blocks
  std::vector<std::vector<double>> covariance;    // per pair of blocks
  std::vector<std::vector<double>> correlation;   // 1 on the diagonal
};

// `blocks`: the size-1 parameter blocks of `problem`, at the optimum; `fixed[i]` holds
// block i constant. `residual_variance` (sum w r^2 / (N - free)) scales Ceres's
// unit-variance result.
ParameterCovariance parameter_covariance(ceres::Problem& problem, const std::vector<double*>& blocks,
                                         const std::vector<bool>& fixed, double residual_variance);

}  // namespace traction::fit::detail
