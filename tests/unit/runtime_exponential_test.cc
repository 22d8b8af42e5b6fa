// detail::exponential_float and detail::logarithm_float (the float path's exp and ln)
// against double std::exp and std::log, the independent references: every 997th float
// of [-104, 89] (2.2 million points) for exp; every float of [0.5, 2) and every 97th
// positive normal float for ln; the bounds stated in exponential.hpp, and the special
// values.

#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "traction/runtime/exponential.hpp"

namespace traction::runtime::detail {
namespace {

float from_bits(std::uint32_t b) {
  float x = 0.0f;
  std::memcpy(&x, &b, sizeof x);
  return x;
}

TEST(RuntimeExponential, WithinOneUlpOfDoubleExpOnAStridedSampleOfAllFloats) {
  double worst_ulp = 0.0, worst_denormal = 0.0;
  long checked = 0;
  for (std::uint64_t b = 0; b <= 0xffffffffu; b += 997) {
    const float x = from_bits(static_cast<std::uint32_t>(b));
    if (!(x >= -104.0f && x <= 89.0f)) continue;
    const double ref = std::exp(static_cast<double>(x));
    const float got = exponential_float(x);
    ++checked;
    if (ref > static_cast<double>(FLT_MAX)) {
      EXPECT_TRUE(std::isinf(got)) << x;
    } else if (ref >= static_cast<double>(FLT_MIN)) {
      const double ulp = std::ldexp(1.0, std::ilogb(static_cast<float>(ref)) - 23);
      worst_ulp = std::fmax(worst_ulp, std::fabs(static_cast<double>(got) - ref) / ulp);
    } else {
      worst_denormal = std::fmax(worst_denormal, std::fabs(static_cast<double>(got) - ref) / std::ldexp(1.0, -149));
    }
  }
  EXPECT_GT(checked, 2000000);
  EXPECT_LE(worst_ulp, 0.99);
  EXPECT_LE(worst_denormal, 0.75);
}

TEST(RuntimeExponential, EdgesAndSpecialValues) {
  EXPECT_EQ(exponential_float(0.0f), 1.0f);
  EXPECT_EQ(exponential_float(-0.0f), 1.0f);
  EXPECT_TRUE(std::isnan(exponential_float(std::numeric_limits<float>::quiet_NaN())));
  EXPECT_EQ(exponential_float(std::numeric_limits<float>::infinity()), std::numeric_limits<float>::infinity());
  EXPECT_EQ(exponential_float(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_EQ(exponential_float(-200.0f), 0.0f);
  // The largest float whose exp is finite, and the next one.
  const float top = std::nextafter(std::log(FLT_MAX), 0.0f);
  EXPECT_TRUE(std::isfinite(exponential_float(top)));
  EXPECT_NEAR(exponential_float(top) / static_cast<float>(std::exp(static_cast<double>(top))), 1.0f, 2e-7f);
  EXPECT_TRUE(std::isinf(exponential_float(89.0f)));
  // Denormal results: e^-100 = 3.72e-44, 26.6 units of 2^-149.
  EXPECT_NEAR(static_cast<double>(exponential_float(-100.0f)), std::exp(-100.0), std::ldexp(1.0, -149));
  // The double path is std::exp itself.
  EXPECT_EQ(exponential(-1.25), std::exp(-1.25));
}

TEST(RuntimeLogarithm, WithinItsStatedBoundsOfDoubleLog) {
  // Absolute error where ln(x) is near 0 (every float of [0.5, 2)), relative elsewhere.
  double worst_abs = 0.0, worst_rel = 0.0;
  for (std::uint32_t b = 0x3f000000u; b < 0x40000000u; ++b) {
    const float x = from_bits(b);
    worst_abs = std::fmax(worst_abs, std::fabs(static_cast<double>(logarithm_float(x)) - std::log(static_cast<double>(x))));
  }
  long checked = 0;
  for (std::uint32_t b = 0x00800000u; b < 0x7f800000u; b += 97) {
    const float x = from_bits(b);
    if (x >= 0.5f && x < 2.0f) continue;
    const double ref = std::log(static_cast<double>(x));
    worst_rel = std::fmax(worst_rel, std::fabs(static_cast<double>(logarithm_float(x)) - ref) / std::fabs(ref));
    ++checked;
  }
  EXPECT_GT(checked, 20000000);
  EXPECT_LE(worst_abs, 9.6e-8);
  EXPECT_LE(worst_rel, 1.4e-7);
}

TEST(RuntimeLogarithm, OutsideThePositiveNormalFloatsIsNaN) {
  EXPECT_EQ(logarithm_float(1.0f), 0.0f);
  for (const float x : {0.0f, -0.0f, -1.0f, std::numeric_limits<float>::denorm_min(), std::numeric_limits<float>::infinity(),
                        -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()})
    EXPECT_TRUE(std::isnan(logarithm_float(x))) << x;
  EXPECT_NEAR(logarithm_float(FLT_MIN), std::log(static_cast<double>(FLT_MIN)), 1e-5);
  EXPECT_NEAR(logarithm_float(FLT_MAX), std::log(static_cast<double>(FLT_MAX)), 1e-5);
  // The double path is std::log itself.
  EXPECT_EQ(logarithm(0.3), std::log(0.3));
}

}  // namespace
}  // namespace traction::runtime::detail
