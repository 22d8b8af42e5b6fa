#pragma once
// The slip controller under the supervisor: per wheel, a traction-control (TCS-like) PI
// loop that holds the wheel at the supervisor's slip set-point s*, from measured
// signals only.
//
// Eq. (5) for driving, s = 1 - v / (r_d w), turns the slip set-point into a wheel-speed
// reference, w* = v_meas / (r_d (1 - s*)), and the PI acts on the wheel-speed error
// e = w* - w_meas:
//
//   M_cmd = kp e + I,   dI/dt = ki e + (M_applied - M_cmd) / T_t.
//
// Why on wheel speed and not on slip: the plant from torque to w is J_w s + k with
// k = r_d^2 F_z dmu/ds (1 - s)^2 / v, a first-order lag whose damping k the soil sets,
// while the gain from torque to slip varies with v as well. Regulated on w, the loop is
// J_w s^2 + (k + kp) s + ki for any soil; with the defaults kp = 1200 N m s/rad and
// ki = 3e4 N m/rad it crosses over at about kp / J_w = 100 rad/s, well below the 200
// rad/s of the 5 ms drive lag, and its slow (integral) mode has the time constant
// (k + kp) / ki, 0.04 s on a flat curve to about 0.5 s on the steep start of a firm
// soil's curve. The integral action makes the steady-state slip equal the set-point
// exactly (up to the r_d the controller assumes: the tyre model with the measured load).
//
// Anti-windup by back-calculation: when the drive limits the command (a wheel's torque
// limit, or the shared 80 kW power limit), the integrator is pulled toward the applied
// torque with time constant T_t (default kp / ki, the integral time), so that it does
// not wind up while the drive train runs at full power, and leaves the limit as soon as
// the error reverses.
//
// r_d per wheel: eq. (11, 12) with the measured front loads and the rear loads of the
// force balance (10) -- runtime/tyre.hpp, the same path as in the estimator, but on the
// raw measurements: the controller cannot wait for the estimator's filters.
//
// Example:
//   traction::sim::SlipController tcs(cfg, plant_params);
//   traction::sim::WheelArray cmd = tcs.command(setpoint, measurement, 0.001);
//   traction::sim::DriveCommand applied = plant.limit_commands(cmd);
//   tcs.applied(applied.torque, 0.001);

#include "traction/runtime/estimator.hpp"
#include "traction/sim/plant.hpp"

namespace traction::sim {

struct SlipControllerConfig {
  double kp = 1200.0;         // N m per rad/s
  double ki = 30000.0;        // N m per rad
  double tracking_time = 0.0; // T_t, s; <= 0: kp / ki
};

class SlipController {
 public:
  // `start` are the integrator states (the torques of the starting steady state).
  SlipController(const SlipControllerConfig& config, const PlantParams& plant, const WheelArray& start);

  // Torque commands for this step; also stores the wheel-speed references for applied().
  WheelArray command(double setpoint, const runtime::EstimatorInput<double>& y);
  // Integrates with the commands the drive actually accepted.
  void applied(const WheelArray& torque, double dt);

 private:
  SlipControllerConfig config_;
  double tracking_;
  PlantParams plant_;
  runtime::TyreModel<double> tyre_;
  WheelArray integral_{};
  WheelArray error_{};
  WheelArray command_{};
};

}  // namespace traction::sim
