#pragma once
// The family compiled into this build, read from generated/traction_params.hpp (the
// header `calibrate --curves` writes). The schema check below turns a header written
// by an older or newer generator into a compile error instead of a wrong table.
//
// Example:
//   constexpr auto cal = traction::runtime::generated_calibration<double>();
//   static_assert(cal.n == 25);

#include <traction_params.hpp>

#include "traction/runtime/family.hpp"

namespace traction::runtime {

// The layout of traction_params.hpp this runtime understands.
inline constexpr int kGeneratedSchemaVersion = 1;

static_assert(traction::generated::kSchemaVersion == kGeneratedSchemaVersion,
              "traction_params.hpp was written for another schema version than this "
              "runtime reads: regenerate it with `calibrate --curves data/soils.csv`");
static_assert(traction::generated::kCurveCount >= 2, "a family needs at least two curves");

template <typename T>
constexpr Calibration<T> generated_calibration() noexcept {
  Calibration<T> cal{};
  for (int i = 0; i < kParamCount; ++i)
    for (int j = 0; j < kSubparamsPerParam; ++j)
      cal.sub[i][j] = static_cast<T>(traction::generated::kSubparameters[i][j]);
  cal.n = traction::generated::kCurveCount;
  cal.s1 = static_cast<T>(traction::generated::kSlipMax);
  return cal;
}

}  // namespace traction::runtime
