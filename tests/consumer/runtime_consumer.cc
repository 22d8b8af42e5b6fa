// Uses the compiled-in family through the installed or added runtime target.
#include <traction/runtime/generated_calibration.hpp>

#include <cstdio>

int main() {
  constexpr auto cal = traction::runtime::generated_calibration<float>();
  static_assert(cal.n >= 2, "family from the generated header");
  const auto q = cal.params_at(1.0f);
  const float k50 = traction::runtime::kappa_prime(q, cal.s1);
  std::printf("kappa'50 of curve 1: %.4f\n", static_cast<double>(k50));
  return k50 > 0.0f ? 0 : 1;
}
