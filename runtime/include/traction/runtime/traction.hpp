#pragma once
// Everything a controller needs from the runtime, in one include: the curve model,
// the calibrated family compiled into this build, the curve look-up, the optimal
// set-point and the supervisor. Each header explains its part; in reading order:
//
//   model.hpp                 kappa'(s; q), kappa, eta_t           (eqs. 17, 26, 27)
//   family.hpp                q(k) from 18 subparameters, Family   (eq. 24)
//   generated_calibration.hpp the family of generated/traction_params.hpp
//   lookup.hpp                operating point -> curve index k     (Fig. 7)
//   setpoint.hpp              curve -> optimal slip                 (eq. 28, Theorem 1)
//   supervisor.hpp            the periodic decision logic           (Fig. 8)
//   window_fit.hpp            curve and rho_e from many points      (beyond the paper)
//
// Example: see supervisor.hpp, and examples/firmware/ for a complete program.

#include "traction/runtime/family.hpp"
#include "traction/runtime/generated_calibration.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/model.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/status.hpp"
#include "traction/runtime/supervisor.hpp"
#include "traction/runtime/window_fit.hpp"
