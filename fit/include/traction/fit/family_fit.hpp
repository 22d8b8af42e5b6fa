#pragma once
// Direct ("joint") calibration of the curve family: the subparameters B (15, or 18 with
// the linear term's row) fitted to all
// reference points at once,
//
//   minimise_B  sum_j sum_l ( kappa'_jl - kappa'(s_jl; q(k_j; B)) )^2,
//   q_i(k; B) = B_i0 + B_i1 k + B_i2 k^2,
//
// each reference curve j at its own index k_j (fixed, or fitted as well: the curves
// need not be evenly spaced in index; the ends stay at 1 and n). The paper's three stages each add
// an error (fit, regression on kappa'50, regression on k); what the controller uses is
// q(k; B), so this fits that directly. It is non-linear least squares in 15 unknowns
// with exact derivatives (d kappa'/d B_ij = d kappa'/d q_i * k^j), solved by Ceres's
// Levenberg-Marquardt from a start family (the paper method's result). Rows that are
// zero in the start (a parameter at its bound on every curve) stay fixed at zero: the
// q >= 0 condition over k in [1, n] is not a box on B, so the caller checks it on the
// result (Theorem 1) and refuses a family that breaks it.
//
// Example:
//   std::vector<traction::fit::IndexedCurve> curves = ...;   // slip, kappa', index
//   auto sum = traction::fit::fit_family(curves, paper_result.calibration);
//   if (sum.usable()) use(sum.calibration);

#include <array>
#include <string>
#include <vector>

#include "traction/fit/curve_fit.hpp"
#include "traction/runtime/family.hpp"

namespace traction::fit {

struct IndexedCurve {
  std::vector<double> slip;
  std::vector<double> kappa_prime;
  double index = 1.0;       // k_j in [1, n]: the start, or the fixed value
  bool free_index = false;  // fit k_j too (within [1, n])
  std::vector<double> weight;  // per point (empty: all 1), e.g. the counts of binned points
};

// Options of fit_family: the Levenberg-Marquardt stopping rules (solver_options.hpp)
// and the rows held at the start's values (a fixed parameter, B_i = (v, 0, 0)), besides
// the rows that are zero in the start. fit_family answers Termination::kInvalidInput
// when they are not valid.
struct FamilyFitOptions {
  LeastSquaresOptions solver;
  std::array<bool, runtime::kParamCount> fixed_rows{};

  bool IsValid(std::string* error) const { return solver.IsValid(error); }
};

struct FamilyFitSummary {
  runtime::Calibration<double> calibration{};
  std::vector<double> index;  // k_j at the optimum, one per curve
  Termination termination = Termination::kInvalidInput;
  std::string message;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool usable() const noexcept {
    return termination == Termination::kConverged || termination == Termination::kNoConvergence;
  }
};

FamilyFitSummary fit_family(const std::vector<IndexedCurve>& curves,
                            const runtime::Calibration<double>& start,
                            const FamilyFitOptions& options = {});

// Covariance of a joint fit's estimate at its optimum (the linearised least-squares one):
//
//   C = s^2 (J^T J)^-1,   s^2 = sum_jl w_jl r_jl^2 / (N - p),
//
// J the Jacobian of the residuals of fit_family's cost in the free variables: the
// subparameters B_ir that are not held, and the indices k_j of the curves with
// free_index that are not at 1 or n; p their number, N the points. A held subparameter
// (a row that is zero, or one the caller holds because a condition of the family is
// active on it) has none: its row and column are 0.
struct SubparameterCovariance {
  static constexpr int kB = runtime::kParamCount * runtime::kSubparamsPerParam;
  bool available = false;
  std::string message;  // why there is none, when there is none
  // Variables in this order: B_ir at i * kSubparamsPerParam + r, then the k_j of
  // `free_curves`. Rows and columns of held ones are 0.
  std::vector<std::vector<double>> matrix;
  std::array<bool, kB> held{};   // B_ir without a covariance
  std::vector<int> free_curves;  // j of each fitted index, in the order of the matrix
  double residual_variance = 0.0;
  int dof = 0;  // N - p
};

// `curves` at the optimum (index = k_j), `cal` the fitted family, `held_rows[i]`: row i
// held (in addition to the rows that are zero).
SubparameterCovariance family_covariance(const std::vector<IndexedCurve>& curves,
                                         const runtime::Calibration<double>& cal,
                                         const std::array<bool, runtime::kParamCount>& held_rows = {});

}  // namespace traction::fit
