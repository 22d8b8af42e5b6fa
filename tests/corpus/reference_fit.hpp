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
// two terms). Around the best local minima of the grid (refine_starts of them, plus
// the best with b1 = 0, i.e. one exponential) a pattern search in (log b0, log b1)
// with step halving refines to a step of 1e-9 in log b; the cost there is evaluated
// from the residuals, not from the normal equations.
//
// Cost (measured, see README "Realistic-curves corpus"): about 12 ms per curve of 40
// points and model on one core with the defaults (7 300 grid pairs + ~5 000 refinement
// evaluations).
//
// Example:
//   traction::corpus::ReferenceFit ref = traction::corpus::reference_fit(s, y, options);
//   double worst = ref.nrmse;

#include <vector>

#include "traction/fit/curve_fit.hpp"

namespace traction::corpus {

struct ReferenceOptions {
  runtime::CurveModel model = runtime::CurveModel::kTwoExponential;
  double max_rate = fit::CurveFitOptions{}.max_rate;
  double max_amplitude = fit::CurveFitOptions{}.max_amplitude;
  double min_rate = 1e-3;     // smallest non-zero rate of the grid
  int grid_per_decade = 16;
  int refine_starts = 4;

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

// Throws std::invalid_argument for fewer than 3 points or mismatched sizes.
ReferenceFit reference_fit(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                           const ReferenceOptions& options = {});

}  // namespace traction::corpus
