#pragma once
// exp(x) for the curve model, and ln(x) for the set-point search: std::exp and std::log
// in double, and in float a branch-light exp for the Cortex-M4F, whose newlib expf (fdlibm's, behind an errno wrapper) costs about
// 57 instructions a call; a look-up + set-point needs about 25 of them.
//
// Float method (Cody & Waite reduction, Cephes' expf polynomial, S. Moshier):
//   n = round(x log2 e),  r = x - n ln2 (ln2 split in two parts, the first with 9
//   significant bits, so that n ln2_hi is exact for |n| <= 255), |r| <= ln2 / 2 + 2^-9,
//   exp(r) ~ 1 + r + r^2 P(r) with P of degree 5 (minimax, Cephes),
//   exp(x) = 2^n exp(r), the power of two added to the exponent bits.
// Error, measured against double exp on every one of the 2.24e9 floats in [-104, 89]
// (tests/unit/runtime_exponential_test.cc checks a strided sample of them): at most
// 0.99 ulp (relative 8.2e-8) where the result is a normal float (x >= -87.34), at most
// 0.75 of the smallest denormal 2^-149 below; +inf above ln(FLT_MAX) = 88.72 (overflow,
// as expf), 0 below -103.97, NaN for NaN, exactly 1 at 0. The curve model's terms
// c exp(-b s) thus carry at most 8.2e-8 relative error, below float's half ulp 6e-8
// times two, the rounding of the sums around them.
// x = 0 returns 1 at once: a family whose second exponential vanishes (b1 = 0, as the
// shipped one) and the set-point's s0 = 0 evaluate exp(0) in about half the calls.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

namespace traction::runtime::detail {

inline float exponential_float(float x) noexcept {
  if (x == 0.0f) return 1.0f;
  if (!(x < 88.7228394f)) return x != x ? x : HUGE_VALF;  // NaN stays NaN; > ln(FLT_MAX) -> inf
  if (!(x > -103.972f)) return 0.0f;                    // below half the smallest denormal
  const float magic = 12582912.0f;                      // 1.5 * 2^23: adding it rounds to an integer
  const float n = (x * 1.44269504088896341f + magic) - magic;
  float r = x - n * 0.693359375f;  // ln2_hi = 355/512, exact times any |n| <= 255
  r = r - n * -2.12194440e-4f;     // ln2_lo = ln2 - ln2_hi
  const float r2 = r * r;
  const float p = ((((1.9875691500e-4f * r + 1.3981999507e-3f) * r + 8.3334519073e-3f) * r +
                    4.1665795894e-2f) * r + 1.6666665459e-1f) * r + 5.0000001201e-1f;
  const float e = p * r2 + r + 1.0f;  // exp(r), in [0.70, 1.42]
  std::int32_t bits = 0;
  std::memcpy(&bits, &e, sizeof bits);
  const std::int32_t k = static_cast<std::int32_t>(n);
  // 2^k as an exponent-field add where the result is a normal float; beyond (k <= -126,
  // k = 128) add k -+ 64 and multiply by 2^+-64, which rounds into the denormals or
  // to FLT_MAX / inf correctly.
  const std::int32_t shift = k < -125 ? 64 : k > 127 ? -64 : 0;
  bits += (k + shift) * (std::int32_t(1) << 23);
  float out = 0.0f;
  std::memcpy(&out, &bits, sizeof out);
  if (shift == 0) return out;
  return out * (shift > 0 ? 5.42101086e-20f : 1.84467441e19f);  // 2^-64, 2^64
}

// ln(x) in float, for the set-point search's start (setpoint.hpp: one call a search);
// newlib's logf would link its errno wrapper and 1 KB of code. For the positive normal
// floats, which is what that start passes; NaN for anything else (0, denormals,
// negatives, inf, NaN), which makes the search start elsewhere.
// Method: x = 2^e m with m in [sqrt(1/2), sqrt(2)), t = (m - 1) / (m + 1) in
// [-0.172, 0.172], ln(m) = 2 atanh(t) = 2 (t + t^3/3 + t^5/5 + t^7/7) + O(t^9),
// ln(x) = e ln2 + ln(m). Error, measured against double log (every float in [0.5, 2),
// a strided sample of the rest; tests/unit/runtime_exponential_test.cc): absolute
// at most 9.6e-8 on [0.5, 2), relative at most 1.4e-7 elsewhere.
inline float logarithm_float(float x) noexcept {
  std::int32_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  if (!(bits >= 0x00800000 && bits < 0x7f800000)) return std::numeric_limits<float>::quiet_NaN();
  // The exponent of x sqrt(2), and x's mantissa bits rescaled into [sqrt(1/2), sqrt(2)).
  const std::int32_t shifted = bits + (0x3f800000 - 0x3f3504f3);
  const float e = static_cast<float>((shifted >> 23) - 127);
  bits = (shifted & 0x007fffff) + 0x3f3504f3;
  float m = 0.0f;
  std::memcpy(&m, &bits, sizeof m);
  const float t = (m - 1.0f) / (m + 1.0f);
  const float t2 = t * t;
  const float ln_m = t * (2.0f + t2 * (0.666666667f + t2 * (0.4f + t2 * 0.285714286f)));
  return (ln_m + e * -2.12194440e-4f) + e * 0.693359375f;  // ln2 split as for exp
}

// exp(x) and ln(x): the float versions above in float, the standard library's otherwise.
template <typename T>
inline T exponential(T x) noexcept {
  using std::exp;
  if constexpr (std::is_same_v<T, float>) return exponential_float(x); else return exp(x);
}
template <typename T>
inline T logarithm(T x) noexcept {
  using std::log;
  if constexpr (std::is_same_v<T, float>) return logarithm_float(x); else return log(x);
}

}  // namespace traction::runtime::detail
