#pragma once
// An independent reference for the per-curve least-squares optimum (test and benchmark
// code only; it uses neither fit_curve nor Ceres nor NLopt):
//
//   minimise 1/2 sum_j (y_j - kappa'(s_j; q))^2,
//   kappa'(s; q) = a0 - c0 e^(-b0 s) - c1 e^(-b1 s) - d s,
//   q >= 0, b0, b1 <= max_rate, c0, c1 <= max_amplitude, d = 0 for the paper's model
//
// (the bounds are fit_curve's, read from fit::CurveFitOptions). For fixed rates
// (b0, b1) the problem is a convex box-constrained least squares in (a0, c0, c1, d),
// solved exactly: the faces of the box (each variable free, at 0, or at its upper
// bound) are tried from the fewest fixed variables on, and the first face solution
// that is feasible and satisfies the KKT sign conditions is the global optimum of that
// quadratic program. Over the rates, a dense grid: b = 0 and grid_per_decade rates per
// decade from min_rate to max_rate, all pairs b0 >= b1 (the model is symmetric in the
// two terms). Starts: the refine_starts best grid minima of distinct cost and the best
// cell of each degenerate regime (b1 = 0: one exponential; b0 = max_rate: a step at
// s = 0; b0 = b1). From each, Newton steps on the profile cost in (log b0, log b1)
// (central differences, trust radius), then a pattern search with step halving down to
// 1e-9 in log b for what the quadratic model misses (a change of active set, a bound);
// the cost there is evaluated from the residuals, not from the normal equations.
//
// Cost (measured on 200 corpus fits): about 7 800 rate pairs per fit, 3 900 of them
// the grid, 6 ms of CPU per curve of 27 points and model. A search with a 3 times finer
// grid and 4 times more starts finds costs lower by at most 2e-8 relative.
//
// Example:
//   traction::corpus::ReferenceFit ref = traction::corpus::reference_fit(s, y, options);
//   double worst = ref.nrmse;

#include <string>
#include <vector>

#include "traction/fit/curve_fit.hpp"

namespace traction::corpus {

struct ReferenceOptions {
  runtime::CurveModel model = runtime::CurveModel::kTwoExponential;  // d = 0 or d >= 0 free
  double max_rate = fit::kDefaultMaxRate;            // upper bound of b0, b1
  double max_amplitude = fit::kDefaultMaxAmplitude;  // upper bound of c0, c1
  double min_rate = 1e-3;   // smallest non-zero rate of the grid (b = 0 is always in it)
  int grid_per_decade = 16; // rates per decade of the grid
  int refine_starts = 4;    // grid minima refined, besides the degenerate regimes

  // Empty when usable, else what is wrong: 0 < min_rate < max_rate, max_amplitude > 0,
  // grid_per_decade >= 1, refine_starts >= 1.
  std::string problem() const;

  // The bounds and model of a fit_curve call.
  static ReferenceOptions of(const fit::CurveFitOptions& fit_options);
};

struct ReferenceFit {
  fit::Params params{};
  double cost = 0.0;   // 1/2 sum of squared residuals, from the residuals
  double rmse = 0.0;
  double nrmse = 0.0;  // eq. (20): rmse / (max - min of the data)
  int evaluations = 0; // (b0, b1) pairs solved
};

// Throws std::invalid_argument for fewer than 3 points, mismatched sizes or options
// with a problem().
ReferenceFit reference_fit(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                           const ReferenceOptions& options = {});

}  // namespace traction::corpus
