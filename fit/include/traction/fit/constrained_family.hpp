#pragma once
// Estimation of a curve family under the conditions that make it usable on the tractor.
//
// A family q(k; B), q_i(k) = B_i0 + B_i1 k + B_i2 k^2 for real k in [1, n] (eq. 24),
// is usable when, for every k in [1, n],
//
//   (1) q_i(k) >= 0 for every parameter                         (Theorem 1, condition 1)
//   (2) c0(k) b0(k) + c1(k) b1(k) > 0: an exponential term acts (condition 2)
//   (3) kappa'(s1; q(k)) > 0                                     (condition 3, rho_i >= 0)
//   (4) d kappa'(s; q(k))/dk > 0 for slip_from <= s <= s1        (the look-up's uniqueness)
//
// and, with the falling linear term, d(k) >= 0, which (1) holds. Checking them after an
// unconstrained estimate and refusing is no calibration tool: here they are constraints
// of the estimate. Each condition is required with a margin (so that the same family
// passes in float on a controller), at a finite set of points (k, s); the solver is
// NLopt's SLSQP (sequential quadratic programming, exact gradients), and an exchange
// loop adds, after every solve, the points of a fine grid (and the exact minimum of each
// quadratic q_i(k)) where a condition fails, until none does. Two objectives:
//
//   fit_parameters_in_k  the paper's stage 3: min sum_i sum_k (q_i(k; B) - q^_ik)^2 / sigma_i^2,
//                        q^ the parameters of the stage-3 curves, sigma_i their scale;
//   fit_family_constrained  the joint method: min 1/2 sum_j sum_l (kappa'_jl - kappa'(s_jl;
//                        q(k_j; B)))^2 over B and the interior curve indices k_j, with the
//                        indices kept in the order of the curves (k_j+1 >= k_j + 1e-3).
//
// Rows of B marked fixed (a parameter at its bound on every reference curve) stay 0.
// Variables are scaled: each free row is carried as its values at k = 1, (1 + n)/2 and n
// over the parameter's scale, which makes the problem independent of the units of q.
//
// Example:
//   traction::fit::FamilyConditions c = ...;     // n, s1, slip range, margins
//   auto r = traction::fit::fit_parameters_in_k(ks, targets, c, unconstrained);
//   if (r.feasible) use(r.calibration);

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "traction/fit/curve_fit.hpp"
#include "traction/fit/family_fit.hpp"
#include "traction/runtime/family.hpp"

namespace traction::fit {

struct FamilyConditions {
  int n = 25;
  double s1 = runtime::kSlipMax;
  double slip_from = 0.0;  // (4) is required on [slip_from, s1]
  // Required d kappa'/dk at slip s: the margin of condition (4), > 0.
  std::function<double(double)> min_dkappa_dk;
  std::array<double, runtime::kParamCount> min_param{};  // margin of (1) per parameter, >= 0
  // Upper bounds of each parameter at the nodes k = 1, (1 + n)/2, n (the curve fit's
  // bounds for amplitudes and rates): with the nodes in [min_param, max_param] every
  // iterate's quadratic stays within a quarter of that range of it, so no exponential
  // overflows during the solve.
  std::array<double, runtime::kParamCount> max_param{};
  // Rows held at the start's values: a fixed parameter (v, 0, 0), or one that is 0 on
  // every curve.
  std::array<bool, runtime::kParamCount> fixed_row{};
  double min_slope_term = 0.0;                           // margin of (2), > 0
  double min_kappa_at_s1 = 0.0;                              // margin of (3), > 0
  // True when the conditions are usable; else false with the reason in *error (when
  // error is not null). The constrained fits answer an invalid set with that reason.
  bool IsValid(std::string* error) const;
};

// One point where a condition is required or failed.
struct ConditionPoint {
  enum Kind { kParam, kSlopeTerm, kKappaAtS1, kMonotone } kind = kParam;
  int param = 0;     // for kParam
  double k = 1.0;
  double s = 0.0;    // for kMonotone
  double value = 0.0;  // the condition's value minus its margin (< 0: violated)
};

// The grid on which a family is accepted (calib::check_family): 20 indices per unit of
// k and 101 slips from where the family's own spread reaches the look-up's threshold
// (below it the look-up refuses, so no order is needed there; that slip into
// *threshold_slip when not null) to s1, gated at that threshold; from 0 when the spread
// never reaches it.
runtime::ConditionGrid<double> acceptance_grid(const runtime::Calibration<double>& cal,
                                               double* threshold_slip = nullptr);

// The conditions of `c` that `cal` fails: runtime::visit_family_conditions on a fine
// grid (8 (n - 1) + 1 indices, 96 slips over [slip_from, s1], and the vertex of each
// quadratic) and (4) on the acceptance grid and on the runtime's own grid
// (runtime_condition_grid) too (a fold between the fine grid's slips would refuse the
// family after the fit), with the margins scaled by `margin_scale`
// (1: as required; the exchange loop accepts half the margin between its points); (4)
// at the worst slip of each index of each grid. std::invalid_argument when `c` is not
// valid (FamilyConditions::IsValid).
std::vector<ConditionPoint> failed_conditions(const runtime::Calibration<double>& cal, const FamilyConditions& c,
                                              double margin_scale = 1.0);

// The conditions of `c` at `cal` within one tolerance of their margin (the margin itself
// for (2)-(4), 1 % of the parameter's scale for (1)), linearised for family_covariance:
// (1) at k = 1, n and the vertex of each quadratic, the upper bounds of the node values,
// and (2)-(4) at each local minimum over the fine grid of failed_conditions, which is
// where a condition over a continuum of points (k, s) touches its margin. Each with its
// value minus its margin (the slack) and its gradient in B.
std::vector<LinearCondition> conditions_near_margin(const runtime::Calibration<double>& cal,
                                                    const FamilyConditions& c);

struct ConstrainedFitSummary {
  runtime::Calibration<double> calibration{};
  std::vector<double> index;     // joint method: k_j at the optimum
  bool feasible = false;         // every condition holds (with half its margin) on the fine grid
  std::string message;           // the solver's last word, and what still fails when infeasible
  int evaluations = 0;           // objective evaluations over all exchange rounds
  int rounds = 0;                // exchange rounds
  int constraint_points = 0;     // points the last round required the conditions at
  double initial_cost = 0.0;
  double final_cost = 0.0;       // the objective (as documented above) at the result
};

// Paper method, stage 3 under the conditions: ks are the stage-3 curve indices,
// targets[j] their parameters from the stage-2 regressions; `start` a family to start
// from (the unconstrained regression).
ConstrainedFitSummary fit_parameters_in_k(const std::vector<double>& ks, const std::vector<Params>& targets,
                                          const FamilyConditions& conditions,
                                          const runtime::Calibration<double>& start);

// Joint method under the conditions, from `start` with the curves at their `index`
// (IndexedCurve::free_index marks the interior curves whose index is fitted).
ConstrainedFitSummary fit_family_constrained(const std::vector<IndexedCurve>& curves,
                                             const FamilyConditions& conditions,
                                             const runtime::Calibration<double>& start);

}  // namespace traction::fit
