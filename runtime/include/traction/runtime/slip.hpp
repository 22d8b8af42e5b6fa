#pragma once
// Wheel slip, eq. (5) of Osinenko et al. (2015), for driving and braking:
//
//   driving  (|v| <= r_d |w|):  s = 1 - |v| / (r_d |w|)
//   braking  (|v| >  r_d |w|):  s = -1 + r_d |w| / |v|
//
// with v the travel velocity, w the wheel angular speed and r_d the dynamic rolling
// radius. Both branches are the single expression
//
//   s = (r_d |w| - |v|) / max(|v|, r_d |w|),
//
// which is continuous at v = r_d w (s = 0 from either side) and always lies in
// [-1, 1]: -1 is a locked wheel on a moving vehicle, +1 a wheel spinning on the spot.
// Its only singular point is 0/0, when neither the vehicle nor the wheel rim moves.
// Below a speed floor v_min the slip is therefore reported as kStandstill (value 0)
// instead of amplifying sensor noise: at 0.01 m/s a 1 mm/s error is already 10 % slip.
//
// The magnitudes make eq. (5) blind to direction. A wheel turning against the travel
// direction (both speeds above v_min, opposite signs) has no slip in the sense of
// eq. (5) and is reported as kOppositeDirection.
//
// Example:
//   auto r = traction::runtime::wheel_slip(2.0f, 3.0f, 0.75f);  // v, w, r_d
//   if (r.status == traction::runtime::Status::kOk) use(r.slip);  // 0.111...

#include <cmath>

#include "traction/runtime/status.hpp"

namespace traction::runtime {

// status: kOk; kStandstill when max(|v|, r_d |w|) < v_min (slip is 0/0);
// kOppositeDirection when wheel rim and vehicle move in opposite directions;
// kNotFinite for a NaN/inf input; kOutOfRange for r_d <= 0 or v_min < 0.
template <typename T>
struct SlipResult {
  T slip;  // in [-1, 1]; 0 unless status is kOk
  Status status;
};

// Default speed floor for the standstill test, m/s.
template <typename T>
inline constexpr T kDefaultStandstillSpeed = T(0.05);

template <typename T>
inline SlipResult<T> wheel_slip(T v, T omega, T r_d, T v_min = kDefaultStandstillSpeed<T>) noexcept {
  using std::fabs;
  using std::isfinite;
  if (!isfinite(v) || !isfinite(omega) || !isfinite(r_d) || !isfinite(v_min)) return {T(0), Status::kNotFinite};
  if (!(r_d > T(0)) || !(v_min >= T(0))) return {T(0), Status::kOutOfRange};
  const T rim = r_d * omega;  // circumferential speed of the tyre
  const T abs_v = fabs(v);
  const T abs_rim = fabs(rim);
  const T larger = abs_v > abs_rim ? abs_v : abs_rim;
  // Also catches v_min == 0 with both speeds exactly 0.
  if (!(larger >= v_min) || !(larger > T(0))) return {T(0), Status::kStandstill};
  if ((v > v_min && rim < -v_min) || (v < -v_min && rim > v_min)) {
    return {T(0), Status::kOppositeDirection};
  }
  return {(abs_rim - abs_v) / larger, Status::kOk};
}

}  // namespace traction::runtime
