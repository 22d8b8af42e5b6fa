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
// Version 2: six rows (a0, c0, b0, c1, b1, d) and kModel.
inline constexpr int kGeneratedSchemaVersion = 3;

static_assert(traction::generated::kSchemaVersion == kGeneratedSchemaVersion,
              "traction_params.hpp was written for another schema version than this "
              "runtime reads: regenerate it with `calibrate --curves data/soils.csv`");
static_assert(traction::generated::kCurveCount >= 2, "a family needs at least two curves");

namespace detail {
constexpr bool same_text(const char* a, const char* b) noexcept {
  while (*a != '\0' && *a == *b) ++a, ++b;
  return *a == *b;
}
}  // namespace detail

// The curve model the compiled-in family was calibrated with.
constexpr CurveModel generated_model() noexcept {
  return detail::same_text(traction::generated::kModel, model_name(CurveModel::kTwoExponentialLinear))
             ? CurveModel::kTwoExponentialLinear
             : CurveModel::kTwoExponential;
}
static_assert(detail::same_text(traction::generated::kModel, model_name(CurveModel::kTwoExponential)) ||
                  detail::same_text(traction::generated::kModel, model_name(CurveModel::kTwoExponentialLinear)),
              "traction_params.hpp names a curve model this runtime does not know");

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

// The curve terms the compiled-in family has (model.hpp): a term whose rows are all 0 in
// the header is held, so that Family<T, generated_terms()> evaluates without it, at
// compile time (the shipped family: c1 = b1 = d = 0, one exponential).
constexpr unsigned generated_terms() noexcept {
  const auto row_zero = [](int i) {
    const auto& b = traction::generated::kSubparameters[i];
    return b[0] == 0.0 && b[1] == 0.0 && b[2] == 0.0;
  };
  return (row_zero(kC1) && row_zero(kB1) ? 0u : unsigned{kTermSecondExp}) | (row_zero(kD) ? 0u : unsigned{kTermLinear});
}

// The Family type for the compiled-in calibration.
template <typename T>
using GeneratedFamily = Family<T, generated_terms()>;

}  // namespace traction::runtime
