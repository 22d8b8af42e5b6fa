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

class ThreadPool;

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
// subparameters B_ir of the rows that are not zero, and the indices k_j of the curves
// with free_index that are not at 1 or n; p their number, N the points. A zero row is
// held: its rows and columns are 0.
//
// At an optimum under conditions g_c(x) >= 0 (fit_family_constrained), some of which
// bind, the estimate moves only in the tangent space of the binding ones: with A their
// gradients in the free variables, Z a basis of the null space of A (Eigen's SVD),
//
//   C_c = s^2 Z (Z^T J^T J Z)^-1 Z^T,   s^2 = sum w r^2 / (N - p + rank A),
//
// which equals C - C A^T (A C A^T)^+ A C when J^T J is regular. Which bind is decided
// in the Gauss-Newton model of the cost at the optimum (H = J^T J, g = J^T r its
// gradient): the multipliers lambda >= 0 of the model's step under the conditions,
//   min_d 1/2 d^T H d + g^T d   s.t.   a_c^T d + slack_c >= 0   (solved in its dual),
// are positive for the conditions that stop the step the unconstrained model would take
// from the optimum. They bind when together they hold the estimate at least
// kBindingDisplacement standard errors from that step, |A^T lambda|_{H^-1} / s >= 0.01
// (at a free optimum g is 0 up to the solver's tolerance). A condition at its margin with
// a zero multiplier touches the estimate without holding it and leaves C as it is.
// J is scaled to unit columns for the rank tests (lambda_min / lambda_max of J^T J
// >= 1e-14), so that they judge the problem and not the units of B.
//
// The linearisation holds only along axes where the cost is quadratic over a standard
// error. It is not along the trade between the curve indices and B (moving an index
// and refitting q(k) around it): there J^T J is near singular, and a step of one
// linearised standard error raises the cost by 10^2-10^4 residual variances instead of
// one. So each principal axis of C (in units of the standard errors) is rescaled to the
// step t_e at which the cost, averaged over both sides, has risen by one residual
// variance, sse(x + t v_e) + sse(x - t v_e) = 2 (sse(x) + s^2): on a quadratic axis
// t_e^2 is the linearised variance, on the others the spread the data allow along the
// straight axis. matrix holds this C; first_order says where the subparameter's
// standard error is within kFirstOrderFactor of the linearised one, i.e. where the
// cost is quadratic along the axes that carry it. Elsewhere the subparameter is not
// identifiable on its own (refits spread it along a curved valley with the indices;
// docs/accuracy.md measures both forms against them): its standard error is no figure
// to quote, while the matrix still carries the family's uncertainty to quantities of
// the family's curves such as the set-point.
struct LinearCondition {
  static constexpr int kB = runtime::kParamCount * runtime::kSubparamsPerParam;
  std::array<double, kB> d_sub{};  // d g / d B_ir at i * kSubparamsPerParam + r
  double slack = 0.0;              // g at the optimum (>= 0 when the condition holds)
  // What and where, for the report: e.g. "d kappa'/dk > 0" at (k, s).
  std::string name;
  double k = 0.0;
  double s = 0.0;
};

// A condition that binds, and its Lagrange multiplier.
struct BindingCondition {
  LinearCondition condition;
  double multiplier = 0.0;
};

struct SubparameterCovariance {
  static constexpr int kB = runtime::kParamCount * runtime::kSubparamsPerParam;
  static constexpr double kBindingDisplacement = 0.01;
  bool available = false;
  std::string message;  // why there is none, when there is none
  // Variables in this order: B_ir at i * kSubparamsPerParam + r, then the k_j of
  // `free_curves`. Rows and columns of held ones are 0.
  std::vector<std::vector<double>> matrix;
  std::vector<std::vector<double>> linearised;  // the same variables: s^2 (J^T J)^-1, or C_c
  std::array<bool, kB> held{};   // B_ir without a covariance
  static constexpr double kFirstOrderFactor = 1.5;
  std::array<bool, kB> first_order{};  // B_ir whose standard error is the linearised one within kFirstOrderFactor
  std::vector<int> free_curves;  // j of each fitted index, in the order of the matrix
  double residual_variance = 0.0;
  int dof = 0;  // N - p + rank A
  // C_c on the binding conditions' tangent space (singular along their gradients) when
  // any binds; those of the conditions passed that bind, largest multiplier first.
  bool constrained = false;
  std::vector<BindingCondition> binding;
  double held_se = 0.0;  // |A^T lambda|_{H^-1} / s of the conditions passed
  int binding_rank = 0;  // rank A
};

// `curves` at the optimum (index = k_j), `cal` the fitted family, `conditions` the
// conditions of the fit near their margin at `cal` (empty: an unconstrained fit),
// `fixed_rows` the rows the fit held (FamilyFitOptions::fixed_rows): like rows that are
// zero, they are no variables and have no covariance. `pool` (optional) runs the
// principal axes' secant steps; the result is the same bits on any number of threads.
SubparameterCovariance family_covariance(const std::vector<IndexedCurve>& curves,
                                         const runtime::Calibration<double>& cal,
                                         const std::vector<LinearCondition>& conditions = {},
                                         const std::array<bool, runtime::kParamCount>& fixed_rows = {},
                                         ThreadPool* pool = nullptr);

}  // namespace traction::fit
