#pragma once
// Internal to fit/: the Levenberg-Marquardt set-up every fit of the library shares, and
// the translation of Ceres's termination into the library's own.

#include <ceres/ceres.h>

#include "traction/fit/curve_fit.hpp"

namespace traction::fit::detail {

// Single-threaded (the result must not depend on the machine) and silent; the stopping
// rules (solver_options.hpp) and the linear solver are the caller's. Silent includes glog, through which Ceres
// warns about every failed residual evaluation (thousands of lines on a bad start):
// what a solver says reaches the user through its summary, not the terminal.
inline ceres::Solver::Options levenberg_marquardt(const LeastSquaresOptions& rules,
                                                  ceres::LinearSolverType linear_solver = ceres::DENSE_QR) {
  FLAGS_minloglevel = google::GLOG_FATAL;
  FLAGS_stderrthreshold = google::GLOG_FATAL;
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = linear_solver;
  so.max_num_iterations = rules.max_iterations;
  so.function_tolerance = rules.function_tolerance;
  so.parameter_tolerance = rules.parameter_tolerance;
  so.gradient_tolerance = rules.gradient_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  return so;
}

inline Termination termination_of(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS: return Termination::kConverged;
    case ceres::NO_CONVERGENCE: return Termination::kNoConvergence;
    default: return Termination::kFailure;
  }
}

}  // namespace traction::fit::detail
