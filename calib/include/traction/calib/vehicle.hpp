#pragma once
// The vehicle file (JSON) that `calibrate field` needs to estimate traction from a
// sensor log (field_data.hpp):
//
//   {
//     "mass": 6500,                      kg, with ballast
//     "rear":  {"r0": 0.80, "width": 0.467, "pressure": 1.2, "inertia": 14.0, "rho_i": 0.04},
//     "front": {"r0": 0.70, "width": 0.40,  "pressure": 1.4, "inertia": 9.0},
//     "estimator": {"cutoff_hz": 5, "standstill_speed": 0.05, "min_load": 100,
//                   "settle_time": 0}      optional, the estimator's defaults
//   }
//
//   r0 unloaded radius m, width section width m, pressure inflation bar, inertia J_w of
//   wheel and drive train kg m^2, rho_i internal rolling resistance (optional: the
//   command's --rho-i). "gravity" (m/s^2) is optional. Unknown keys are errors, and so
//   is any number out of its range (json_reader.hpp: file and key named).

#include <string>

#include "traction/runtime/estimator.hpp"

namespace traction::calib {

// The estimator configuration of a vehicle file; sample_time is left 0 for the log to
// set. rho_i of an axle defaults to default_rho_i. Throws InputError.
runtime::EstimatorConfig<double> read_vehicle_json(const std::string& path, double default_rho_i);

}  // namespace traction::calib
