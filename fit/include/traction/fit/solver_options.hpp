#pragma once
// The stopping rules of the library's Levenberg-Marquardt fits (Ceres's trust-region
// solver): the defaults below for the reference-curve and family fits, and
// kFieldFitRules for the field fit. In Ceres's meaning, a solve stops at the first of
//
//   |cost_old - cost_new| / cost_old < function_tolerance,
//   |dx| / (|x| + parameter_tolerance) < parameter_tolerance,
//   max_i |x_i - Pi(x_i - g_i)| < gradient_tolerance   (Pi: projection onto the bounds),
//   max_iterations iterations (Termination::kNoConvergence).
//
// Why these values. The curves are ratios of order 1 fitted to data with four to six
// significant digits, so the relative change of the parameters (1e-12) is what ends a
// healthy fit, long after the curve has stopped moving; the function and gradient
// tolerances sit at the rounding level of a cost of order 1e-4 (1e-15, 1e-16), so that
// they stop only a fit that can make no more progress in double, and the fits are
// decided by the data, not by where a loose tolerance happened to cut them off.
//
// Example:
//   traction::fit::CurveFitOptions o;
//   o.solver.max_iterations = 100;
//   std::string why;
//   if (!o.IsValid(&why)) fail(why);

#include <string>

namespace traction::fit {

struct LeastSquaresOptions {
  int max_iterations = 500;            // Levenberg-Marquardt iterations per solve, >= 1
  double function_tolerance = 1e-15;   // relative change of the cost, in (0, 1)
  double parameter_tolerance = 1e-12;  // relative change of the parameters, in (0, 1)
  double gradient_tolerance = 1e-16;   // projected gradient, in (0, 1)

  // True when every field is in its range; else false with the reason in *error (when
  // error is not null).
  bool IsValid(std::string* error) const;
};

// The field fit's rules (field_fit.hpp): up to 10^6 points, where every iteration is a
// pass over all of them, so the function and gradient tolerances are ten times looser
// and the iterations fewer. Measured with `traction_bench
// --benchmark_filter=FieldFit/free/1000000`: the reference rules above cost about 40 %
// more time there (1.5 s against 1.1 s CPU on a loaded two-core machine) for a result
// that moves by 2e-9 in rho_e, a millionth of its standard error.
inline constexpr LeastSquaresOptions kFieldFitRules{200, 1e-14, 1e-12, 1e-15};

}  // namespace traction::fit
