#pragma once
// A four-wheel tractor with known traction parameters, written forwards from the
// dynamics (docs/method.md eqs. 1, 7, 8, 10-12) so that the estimator, which inverts them,
// can be checked against the truth: given mu_j, rho_e, the wheel slips and a constant
// acceleration, it produces the sensor signals at any time.
//
// Each wheel's rim speed follows from its slip by eq. (5) (driving: r w = v / (1 - s);
// braking: r w = v (1 + s)), its torque from eq. (1), the draft force from eq. (8),
// and the loads from eqs. (10-12) with constant body attitude.

#include <cmath>

#include "traction/runtime/estimator.hpp"

namespace traction::test {

struct SimVehicle {
  double mass = 6500.0;
  double gravity = 9.80665;
  runtime::TyreParams<double> tyre[4] = {
      {0.80, 0.467, 1.2}, {0.80, 0.467, 1.2}, {0.70, 0.40, 1.4}, {0.70, 0.40, 1.4}};
  double inertia[4] = {14.0, 14.0, 9.0, 9.0};
  double rho_i[4] = {0.04, 0.04, 0.05, 0.05};
  double front_load[2] = {14500.0, 15500.0};
  double draft_vertical = 3000.0;
  double pitch = 0.0;
  double accel_z = 0.0;

  // The truth.
  double mu[4] = {0.42, 0.40, 0.37, 0.39};
  double rho_e = 0.08;
  double slip[4] = {0.12, 0.13, 0.11, 0.12};
  double v0 = 2.0;      // m/s at t = 0
  double accel = 0.0;   // m/s^2

  double load(int j) const {
    if (j >= 2) return front_load[j - 2];
    const double total = mass * (gravity * std::cos(pitch) + accel_z) + draft_vertical;
    return (total - front_load[0] - front_load[1]) / 2.0;
  }
  double radius(int j) const {
    const double stiffness =
        2.0 * 3.14159265358979323846 * 1e5 * tyre[j].pressure * std::sqrt(tyre[j].r0 * tyre[j].width / 2.0);
    return tyre[j].r0 - load(j) / stiffness;
  }
  // r_d w / v for wheel j, by eq. (5).
  double rim_ratio(int j) const { return slip[j] >= 0.0 ? 1.0 / (1.0 - slip[j]) : 1.0 + slip[j]; }
  double speed(double t) const { return v0 + accel * t; }

  double traction() const {  // sum mu_k F_z,k
    double sum = 0.0;
    for (int j = 0; j < 4; ++j) sum += mu[j] * load(j);
    return sum;
  }
  double kappa() const { return traction() / (mass * gravity * std::cos(pitch)) - rho_e; }
  double vehicle_slip() const {
    double num = 0.0, den = 0.0;
    for (int j = 0; j < 4; ++j) {
      num += load(j) * slip[j];
      den += load(j);
    }
    return num / den;
  }

  runtime::EstimatorConfig<double> config(double sample_time) const {
    runtime::EstimatorConfig<double> c;
    c.sample_time = sample_time;
    c.mass = mass;
    c.gravity = gravity;
    for (int j = 0; j < 4; ++j) c.wheel[j] = {tyre[j], inertia[j], rho_i[j]};
    return c;
  }

  runtime::EstimatorInput<double> input(double t) const {
    runtime::EstimatorInput<double> in{};
    const double v = speed(t);
    in.speed = v;
    for (int j = 0; j < 4; ++j) {
      const double r = radius(j);
      in.omega[j] = v * rim_ratio(j) / r;
      const double omega_dot = accel * rim_ratio(j) / r;
      in.torque[j] = inertia[j] * omega_dot + r * load(j) * (mu[j] + rho_i[j]);
    }
    in.front_load[0] = front_load[0];
    in.front_load[1] = front_load[1];
    const double weight = mass * gravity;
    in.draft = traction() - rho_e * weight * std::cos(pitch) - weight * std::sin(pitch) - mass * accel;
    in.draft_vertical = draft_vertical;
    in.accel_z = accel_z;
    in.pitch = pitch;
    return in;
  }
};

}  // namespace traction::test
