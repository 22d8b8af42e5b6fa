// detail::exponential_float (the float path's exp) against double std::exp, the
// independent reference: every 997th float of [-104, 89] (2.2 million points), the
// bounds stated in exponential.hpp, and the special values.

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

}  // namespace
}  // namespace traction::runtime::detail
