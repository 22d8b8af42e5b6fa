#pragma once
// Bounded maximisation of a function of one variable with NLopt: a global DIRECT-L
// pass over [lo, hi] followed by a bounded local polish. It evaluates the function far
// more often than the runtime's golden-section search and assumes nothing about its
// shape, which is why tests and tools use it as the independent reference for the
// optimal set-point.
//
// Example:
//   auto m = traction::fit::maximize_bounded([](double s) { return -(s - 0.2) * (s - 0.2); },
//                                            0.0, 0.5, 1e-9);
//   // m.x == 0.2 (to 1e-9)

#include <functional>
#include <string>

namespace traction::fit {

struct ScalarMaximum {
  double x = 0.0;
  double value = 0.0;
  int evaluations = 0;
  std::string message;  // NLopt's result code as text
};

// Returns the best point of all evaluations (always inside [lo, hi]; NaN values of f
// are never taken as a maximum). Throws std::invalid_argument when lo > hi, either is
// not finite, or x_tolerance is not a finite positive number.
ScalarMaximum maximize_bounded(const std::function<double(double)>& f, double lo, double hi,
                               double x_tolerance);

}  // namespace traction::fit
