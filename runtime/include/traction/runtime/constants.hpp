#pragma once
// The physical and method constants of the project, one definition each, for the
// embedded runtime and the offline tools alike (header-only, constexpr, no includes).
//
// Example:
//   traction::calib::CalibrationOptions o;  // o.s1 == traction::runtime::kSlipMax

namespace traction::runtime {

// s1, the upper slip bound of the reference curves and of the calibrated family
// (method.md: the curves are given on [0, 50 %] and kappa'50 = kappa'(s1) orders the
// soils). A calibration or a curve may use another s1; this is the default everywhere.
inline constexpr double kSlipMax = 0.5;

// Limits of a plausible operating point at run time (look-up, set-point, window fit):
// a tyre on soil has a net traction ratio |kappa| < 1 and a rolling resistance
// coefficient below 1; anything beyond is a failed estimate, not a soil.
inline constexpr double kMaxAbsKappa = 1.0;
inline constexpr double kMaxRho = 1.0;

// Limit of the readers of reference curves (kappa') and field data (kappa): a value
// beyond it is no traction ratio at all (percent, or a force in kN) and the file is
// refused with its line. It is wider than kMaxAbsKappa on purpose: a reader must not
// drop measured points that a robust fit down-weights and the run-time limit would only
// refuse at a look-up (rubber on a firm track can pass 1 near full slip).
inline constexpr double kMaxAbsKappaInput = 1.5;

// The look-up refuses slips where the family's spread is below this fraction of its
// spread at s1 (family.hpp explains the choice).
inline constexpr double kDefaultMinSpreadFraction = 0.2;

}  // namespace traction::runtime
