#include "traction/sim/slip_controller.hpp"

namespace traction::sim {

SlipController::SlipController(const SlipControllerConfig& config, const PlantParams& plant,
                               const WheelArray& start)
    : config_(config),
      tracking_(config.tracking_time > 0.0 ? config.tracking_time : config.kp / config.ki),
      plant_(plant),
      tyre_(runtime::TyreModel<double>::from(plant.tyre.tyre)),
      integral_(start) {}

WheelArray SlipController::command(double setpoint, const runtime::EstimatorInput<double>& y) {
  const runtime::RearLoads<double> rear = runtime::rear_wheel_loads(runtime::LoadBalance<double>{
      plant_.vehicle.mass, y.front_load[0], y.front_load[1], 0.0, 0.0, 0.0, plant_.vehicle.gravity});
  const double load[kWheels] = {rear.left, rear.right, y.front_load[0], y.front_load[1]};
  for (int j = 0; j < kWheels; ++j) {
    // A failed load measurement falls back to the static share of the weight, so that
    // the loop keeps a sensible reference instead of a zero radius.
    runtime::TyreResult<double> r = tyre_.dynamic_radius(load[j]);
    if (r.status != runtime::Status::kOk) {
      const double share = j < 2 ? 1.0 - plant_.vehicle.front_share : plant_.vehicle.front_share;
      r = tyre_.dynamic_radius(0.5 * share * plant_.vehicle.mass * plant_.vehicle.gravity);
    }
    const double reference = y.speed / (r.value * (1.0 - setpoint));
    error_[j] = reference - y.omega[j];
    command_[j] = config_.kp * error_[j] + integral_[j];
  }
  return command_;
}

void SlipController::applied(const WheelArray& torque, double dt) {
  for (int j = 0; j < kWheels; ++j)
    integral_[j] += dt * (config_.ki * error_[j] + (torque[j] - command_[j]) / tracking_);
}

}  // namespace traction::sim
