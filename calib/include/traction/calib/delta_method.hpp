#pragma once
// Standard errors of quantities computed from a family, propagated from the covariance
// C of its subparameters B by the delta method (first-order error propagation):
//
//   y = f(B),   Var y ~ g^T C g = sum_e lambda_e (g . v_e)^2,
//   g . v_e ~ (f(B + h_e v_e) - f(B - h_e v_e)) / (2 h_e),   h_e = kDeltaStep sqrt(lambda_e),
//
// with (lambda_e, v_e) the eigen-pairs of C over the subparameters that have a
// covariance. f is the whole computation (for the set-point: the runtime's look-up of
// the soil's curve index from the operating point, then its maximisation of J),
// differenced as a black box: implicit differentiation would restate the runtime's two
// solvers here, and its code stays the one definition. The differences run along the
// principal axes of C, not along each B_ir: the subparameters are strongly correlated
// (a0_0 and a0_1 trade against each other), and a step in one alone leaves the families
// the data allows, where the runtime may refuse the family. Central differences are
// exact for quadratics; a step of a tenth of a standard deviation keeps their O(h^2)
// error below 1 % for any f smooth on that scale, and far above the solvers' tolerances
// (the caller runs them at their finest). The Monte-Carlo comparison is in
// tests/unit/delta_method_test.cc and docs/accuracy.md.
//
// Example:
//   auto se = traction::calib::delta_method(file.calibration, *file.covariance, [&](const auto& cal) {
//     return std::optional<std::vector<double>>{{setpoint_of(cal)}};
//   });
//   if (se.available) print(se.std_error[0]);

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "traction/calib/calibration_file.hpp"
#include "traction/runtime/family.hpp"

namespace traction::calib {

inline constexpr double kDeltaStep = 0.1;  // h_e in standard deviations along axis e
// Where f fails on a side of an axis (the step leaves the families the runtime accepts:
// a family fitted at a condition's margin), the central difference is tried with a step
// kDeltaShrink times shorter, and then the one-sided difference from the side where f
// answers (counted in one_sided). Only an axis where f fails on both sides leaves the
// result unavailable.
inline constexpr double kDeltaShrink = 8.0;

// A covariance restricted to binding conditions is the binding regime's: it assumes that
// every refit on fresh noise ends on the same conditions. Whether the truth lies beyond
// them is decided by a one-sided test of the displacement held_se (the conditions hold
// the estimate that many standard errors from the unconstrained step): at or above
// kSignificantHold (z at 5 %) they bind; below it the data do not tell, refits can end
// on both sides, and what depends on the binding directions can spread more than the
// restricted covariance says (docs/accuracy.md measures both cases). Then delta_method
// still answers, with the caveat that says so.
inline constexpr double kSignificantHold = 1.645;

// The caveat on delta-method standard errors from a covariance (empty: none).
std::string weak_hold_caveat(bool constrained, double held_se);

struct DeltaMethodResult {
  bool available = false;
  std::string message;             // why not, when not
  std::vector<double> std_error;   // one per output of f
  int evaluations = 0;             // calls of f
  int one_sided = 0;               // principal axes differenced from one side only
  std::string caveat;              // weak_hold_caveat of the covariance, when it has one
};

// f answers the outputs at a family, or nothing where it cannot (a perturbed family the
// runtime refuses, a look-up that fails); where it cannot on both sides of an axis, the
// result is not available, with the axis and the steps in the message.
using FamilyFunction = std::function<std::optional<std::vector<double>>(const runtime::Calibration<double>&)>;

DeltaMethodResult delta_method(const runtime::Calibration<double>& cal, const SubparameterCovarianceMatrix& cov,
                               const FamilyFunction& f);

}  // namespace traction::calib
