#pragma once
// The auxiliary quantities that make the traction parameters observable (docs/method.md
// section 3): the dynamic rolling radius of each tyre and the normal load of the rear
// wheels. Osinenko et al. (2015) obtain them outside the estimator:
//
// Tyre deflection on a rigid surface, Guskov et al., eq. (12):
//
//   df = F_z / (2 pi 1e5 p_t sqrt(r_0 b_t / 2))      [m]
//
// with F_z the wheel load in N, p_t the inflation pressure in bar (1e5 converts it to
// Pa), r_0 the unloaded radius and b_t the section width in m. The formula is linear in
// the load: a tyre as a spring of stiffness 2 pi 1e5 p_t sqrt(r_0 b_t / 2) N/m.
// Example: r_0 = 0.8 m, b_t = 0.467 m, p_t = 1.2 bar, F_z = 20 kN give df = 61.4 mm.
//
// Dynamic rolling radius, eq. (11):  r_d = r_0 - df.
//
// Rear wheel loads, eq. (10). Front loads are measured in the suspension, so the
// rear axle follows from the balance of forces normal to the ground alone:
//
//   F_z,rear,left + F_z,rear,right = m (g cos(theta) + a_z) + F_d,z - F_z,front,left - F_z,front,right
//
// theta is the pitch angle (slope; 0 on level ground), a_z the vertical acceleration
// of the body (accelerometer; 0 quasi-statically) and F_d,z the vertical component of
// the hitch force (positive pulling the hitch down). The moment balance of the paper
// (D'Alembert about the rear contact point: draft at hitch height, inertial force
// m a_x at CG height, pitch) decides how the total splits between the axles; with the
// front loads measured, that split is already in the measurement and the moment
// terms cancel out of the rear total. They would only be needed to predict the front
// loads, which this project does not do. Without roll information the rear total is
// split equally between left and right.
//
// Every function checks its inputs and returns a status next to the value; the value
// is 0 when the status is not kValid.
//
// Example:
//   auto tyre = traction::runtime::TyreModel<float>::from({0.8f, 0.467f, 1.2f});
//   auto r = tyre.dynamic_radius(20000.0f);  // r.status == kValid, r.value == 0.7386f

#include <cmath>

// For its guard against -ffast-math, which would delete the NaN checks below.
#include "traction/runtime/status.hpp"

namespace traction::runtime {

// Standard gravity, m/s^2.
template <typename T>
inline constexpr T kStandardGravity = T(9.80665);

template <typename T>
struct TyreParams {
  T r0;        // unloaded radius, m
  T width;     // section width b_t, m
  T pressure;  // inflation pressure p_t, bar (gauge, as in eq. 12)
};

enum class TyreStatus : unsigned char {
  kValid,
  kBadParams,  // r0, width or pressure not finite and positive
  kBadLoad,    // load not finite or <= 0
  kCrushed,    // deflection >= r0 / 2: outside any sensible use of eq. (12)
};

template <typename T>
struct TyreResult {
  T value;
  TyreStatus status;
};

// eq. (12) and (11) for one tyre, with the square root of eq. (12) taken once: the
// estimator evaluates the radius on every sample.
template <typename T>
struct TyreModel {
  T r0 = T(0);
  T compliance = T(0);  // df / F_z, m/N: the inverse of the tyre's vertical stiffness
  bool valid = false;   // false: r0, width or pressure not finite and positive

  static TyreModel from(const TyreParams<T>& tyre) noexcept {
    using std::isfinite;
    using std::sqrt;
    constexpr T kTwoPiPascalPerBar = T(2.0 * 3.14159265358979323846 * 1e5);
    TyreModel m;
    if (!isfinite(tyre.r0) || !isfinite(tyre.width) || !isfinite(tyre.pressure) ||
        !(tyre.r0 > T(0)) || !(tyre.width > T(0)) || !(tyre.pressure > T(0))) {
      return m;
    }
    m.r0 = tyre.r0;
    m.compliance = T(1) / (kTwoPiPascalPerBar * tyre.pressure * sqrt(tyre.r0 * tyre.width / T(2)));
    m.valid = isfinite(m.compliance);
    return m;
  }

  // df of eq. (12), m.
  TyreResult<T> deflection(T load) const noexcept {
    using std::isfinite;
    if (!valid) return {T(0), TyreStatus::kBadParams};
    if (!isfinite(load) || !(load > T(0))) return {T(0), TyreStatus::kBadLoad};
    const T df = load * compliance;
    // The formula is empirical for moderate deflections; half the radius is far past
    // it (and keeps r_d >= r0 / 2 > 0 below).
    if (!(df < r0 / T(2))) return {T(0), TyreStatus::kCrushed};
    return {df, TyreStatus::kValid};
  }

  // r_d = r0 - df, eq. (11), m.
  TyreResult<T> dynamic_radius(T load) const noexcept {
    const TyreResult<T> df = deflection(load);
    if (df.status != TyreStatus::kValid) return df;
    return {r0 - df.value, TyreStatus::kValid};
  }
};

// Inputs of the normal-force balance; a_z, pitch and draft_vertical default to the
// quasi-static, level-ground reading.
template <typename T>
struct LoadBalance {
  T mass;                            // whole vehicle with ballast, kg
  T front_left;                      // measured wheel loads, N
  T front_right;
  T draft_vertical = T(0);           // F_d,z, N, positive downward on the hitch
  T accel_z = T(0);                  // vertical body acceleration, m/s^2
  T pitch = T(0);                    // rad, nose up positive
  T gravity = kStandardGravity<T>;
};

enum class LoadStatus : unsigned char {
  kValid,
  kInvalidInput,  // a non-finite input, mass <= 0, gravity <= 0 or |pitch| >= pi/2
  kFrontLoad,     // a measured front load <= 0 (sensor fault or a lifted wheel)
  kRearLoad,      // the balance leaves <= 0 for the rear axle
};

template <typename T>
struct RearLoads {
  T left;
  T right;
  LoadStatus status;
};

// Rear wheel loads from eq. (10) as read above.
template <typename T>
inline RearLoads<T> rear_wheel_loads(const LoadBalance<T>& in) noexcept {
  using std::cos;
  using std::fabs;
  using std::isfinite;
  constexpr T kHalfPi = T(1.57079632679489661923);
  if (!isfinite(in.mass) || !isfinite(in.front_left) || !isfinite(in.front_right) ||
      !isfinite(in.draft_vertical) || !isfinite(in.accel_z) || !isfinite(in.pitch) ||
      !isfinite(in.gravity) || !(in.mass > T(0)) || !(in.gravity > T(0)) ||
      !(fabs(in.pitch) < kHalfPi)) {
    return {T(0), T(0), LoadStatus::kInvalidInput};
  }
  if (!(in.front_left > T(0)) || !(in.front_right > T(0))) return {T(0), T(0), LoadStatus::kFrontLoad};
  const T total = in.mass * (in.gravity * cos(in.pitch) + in.accel_z) + in.draft_vertical;
  const T rear = total - in.front_left - in.front_right;
  if (!(rear > T(0))) return {T(0), T(0), LoadStatus::kRearLoad};
  return {rear / T(2), rear / T(2), LoadStatus::kValid};
}

}  // namespace traction::runtime
