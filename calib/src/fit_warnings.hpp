#pragma once
// Internal to calib/: the warnings a calibration owes its user about fits it keeps,
// added to CalibrationResult::warnings (pipeline.cc calls it once the family is chosen).
//
// Per curve (stage 1): a free parameter whose standard error exceeds
// kDegenerateRelativeError times its value (the fit does not determine it), with the
// parameters it is correlated with beyond kHighCorrelation (why, and what to fix); a term the
// data do not support (an exponential's amplitude c0 or c1, or d of the linear model,
// whose 95 % interval contains 0); a0 above fit::kMaxTractionRatio (no traction ratio); no
// standard errors at all, with the reason. The joint fit: stopped at the iteration limit.

#include "traction/calib/pipeline.hpp"

namespace traction::calib::detail {

inline constexpr double kDegenerateRelativeError = 1.0;  // SE above 100 % of the value
inline constexpr double kHighCorrelation = 0.99;         // |r| named with an undetermined parameter

void add_fit_warnings(CalibrationResult& r);

// What the subparameter covariance's standard errors need said (delta_method.hpp's weak_hold_caveat),
// once r.subparameter_covariance is set.
void add_covariance_warnings(CalibrationResult& r);

}  // namespace traction::calib::detail
