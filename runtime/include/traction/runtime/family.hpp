#pragma once
// The calibrated curve family: 15 subparameters b_ij that give every curve parameter
// as a quadratic of a real curve index k (method.md section 4, step 4, eq. 24):
//
//   q_i(k) = b_i0 + b_i1 k + b_i2 k^2,   i in {a0, c0, b0, c1, b1},  1 <= k <= n
//
// k = 1 is the worst soil of the reference set (lowest kappa'(50 %)) and k = n the
// best; the calibration checks that kappa'(s; q(k)) rises with k at every slip, which
// is what makes a look-up from one operating point well defined.
//
// Example (the compiled-in family, see generated_calibration.hpp):
//   constexpr auto cal = traction::runtime::generated_calibration<float>();
//   traction::runtime::CurveParams<float> q = cal.params_at(12.5f);

#include "traction/runtime/model.hpp"

namespace traction::runtime {

// Number of polynomial coefficients per parameter (quadratic in k).
inline constexpr int kSubparamsPerParam = 3;

template <typename T>
struct Calibration {
  T sub[kParamCount][kSubparamsPerParam];  // b_ij, row i in ParamIndex order
  int n;                                   // number of curves; k ranges over [1, n]
  T s1;                                    // upper slip bound of the family (0.5)

  // q(k) by eq. (24). k is not clamped: callers pass 1 <= k <= n.
  constexpr CurveParams<T> params_at(T k) const noexcept {
    CurveParams<T> q{};
    for (int i = 0; i < kParamCount; ++i) {
      q[i] = sub[i][0] + (sub[i][1] + sub[i][2] * k) * k;
    }
    return q;
  }

  template <typename U>
  constexpr Calibration<U> cast() const noexcept {
    Calibration<U> out{};
    for (int i = 0; i < kParamCount; ++i)
      for (int j = 0; j < kSubparamsPerParam; ++j) out.sub[i][j] = static_cast<U>(sub[i][j]);
    out.n = n;
    out.s1 = static_cast<U>(s1);
    return out;
  }
};

}  // namespace traction::runtime
