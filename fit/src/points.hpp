#pragma once
// Internal to fit/: the points every fit of the library takes, and the checks every fit
// makes of them before anything is fitted.

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace traction::fit::detail {

// The caller's points (s_j, y_j) and optional weights w_j (empty: all 1), not copied.
struct Data {
  const std::vector<double>& s;
  const std::vector<double>& y;
  const std::vector<double>& w;
  double weight(std::size_t j) const { return w.empty() ? 1.0 : w[j]; }
};

// Why the points cannot be fitted at all (sizes differ, a point is not finite, a weight
// is not positive and finite), or empty. `value` names y in the message ("kappa'").
inline std::string check_points(const Data& d, const char* value) {
  if (d.s.size() != d.y.size()) return std::string("slip and ") + value + " have different lengths";
  if (!d.w.empty() && d.w.size() != d.s.size()) return "weights and points have different lengths";
  for (std::size_t j = 0; j < d.s.size(); ++j) {
    if (!std::isfinite(d.s[j]) || !std::isfinite(d.y[j])) return "a point is NaN or infinite";
    if (!d.w.empty() && !(std::isfinite(d.w[j]) && d.w[j] > 0.0)) return "a weight is not positive and finite";
  }
  return {};
}

}  // namespace traction::fit::detail
