#pragma once
// The two-exponential net-traction-ratio curve of Osinenko et al. (2015), eq. (17),
// with an optional falling linear term:
//
//   kappa'(s) = a0 - c0 exp(-b0 s) - c1 exp(-b1 s) - d s,   q = (a0, c0, b0, c1, b1, d) >= 0
//
// d = 0 is the paper's model (CurveModel::kTwoExponential). d > 0
// (CurveModel::kTwoExponentialLinear, after Schreiber & Kutzbach's a + d s - b exp(-c s)
// with the sign of the slope free to fall) lets a curve rise and then fall again at
// high slip, as the Brixius (1987) curves and many measured ones do: their motion
// resistance grows with slip (0.5 s / sqrt(B_n)), which no sum of rising exponentials
// can follow.
//
// kappa'(s) is the bias-free curve: kappa(s) = kappa'(s) - rho_e (26), so that the
// curve of a soil passes through kappa(0) = -rho_e. With q >= 0 it is concave in s, and
// increasing when d = 0. Traction efficiency (27):
//
//   eta_t(s) = kappa(s) / (kappa(s) + rho_e + rho_i) * (1 - s)
//
// This header is the single definition of the model: the fitting library, the
// calibration pipeline and the embedded runtime all evaluate the curve through it.
// It is header-only, noexcept, heap-free and templated on float or double.
//
// Example:
//   traction::runtime::CurveParams<double> q{0.6, 0.55, 9.0, 0.05, 0.8, 0.0};
//   double k50 = traction::runtime::kappa_prime(q, 0.5);
//   double eta = traction::runtime::traction_efficiency(q, 0.15, 0.07, 0.04);

#include <cmath>
#include <cstdint>

namespace traction::runtime {

// Number of curve parameters in q, and their order in every table of the project.
inline constexpr int kParamCount = 6;
enum ParamIndex : int { kA0 = 0, kC0 = 1, kB0 = 2, kC1 = 3, kB1 = 4, kD = 5 };
inline constexpr const char* kParamNames[kParamCount] = {"a0", "c0", "b0", "c1", "b1", "d"};

// Which curves a calibration holds: the paper's (d = 0 throughout) or the one with the
// falling linear term.
enum class CurveModel : std::uint8_t { kTwoExponential, kTwoExponentialLinear };
constexpr const char* model_name(CurveModel m) noexcept {
  return m == CurveModel::kTwoExponential ? "two_exponential" : "two_exponential_linear";
}

// q of eq. (17). Plain aggregate so that it can live in ROM and be copied freely.
template <typename T>
struct CurveParams {
  T a0;
  T c0;
  T b0;
  T c1;
  T b1;
  T d;  // slope of the falling linear term; 0 in the paper's model

  constexpr T operator[](int i) const noexcept {
    return i == kA0 ? a0 : i == kC0 ? c0 : i == kB0 ? b0 : i == kC1 ? c1 : i == kB1 ? b1 : d;
  }
  constexpr T& operator[](int i) noexcept {
    return i == kA0 ? a0 : i == kC0 ? c0 : i == kB0 ? b0 : i == kC1 ? c1 : i == kB1 ? b1 : d;
  }
};

// kappa'(s; q), eq. (17) with the linear term.
template <typename T>
inline T kappa_prime(const CurveParams<T>& q, T s) noexcept {
  using std::exp;
  return q.a0 - q.c0 * exp(-q.b0 * s) - q.c1 * exp(-q.b1 * s) - q.d * s;
}

// d kappa'/ds = c0 b0 exp(-b0 s) + c1 b1 exp(-b1 s) - d, decreasing in s for q >= 0.
template <typename T>
inline T kappa_prime_slope(const CurveParams<T>& q, T s) noexcept {
  using std::exp;
  return q.c0 * q.b0 * exp(-q.b0 * s) + q.c1 * q.b1 * exp(-q.b1 * s) - q.d;
}

// kappa'(s; q) with its first and second derivatives in the parameters q, for the
// fits and the calibration's conditions (one definition of the model's derivatives):
//
//   d kappa'/d(a0, c0, b0, c1, b1, d) = (1, -E0, c0 s E0, -E1, c1 s E1, -s),  E_j = exp(-b_j s),
//
// and the Hessian, non-zero only in d2/dc_j db_j = s E_j and d2/db_j^2 = -c_j s^2 E_j.
template <typename T>
struct CurveDerivatives {
  T value;
  T dq[kParamCount];
  T d2q[kParamCount][kParamCount];
};

template <typename T>
inline CurveDerivatives<T> kappa_prime_derivatives(const CurveParams<T>& q, T s) noexcept {
  using std::exp;
  const T e0 = exp(-q.b0 * s);
  const T e1 = exp(-q.b1 * s);
  CurveDerivatives<T> r{};
  r.value = q.a0 - q.c0 * e0 - q.c1 * e1 - q.d * s;
  r.dq[kA0] = T(1);
  r.dq[kC0] = -e0;
  r.dq[kB0] = q.c0 * s * e0;
  r.dq[kC1] = -e1;
  r.dq[kB1] = q.c1 * s * e1;
  r.dq[kD] = -s;
  r.d2q[kC0][kB0] = r.d2q[kB0][kC0] = s * e0;
  r.d2q[kB0][kB0] = -q.c0 * s * s * e0;
  r.d2q[kC1][kB1] = r.d2q[kB1][kC1] = s * e1;
  r.d2q[kB1][kB1] = -q.c1 * s * s * e1;
  return r;
}

// kappa(s; q, rho_e) = kappa'(s; q) - rho_e, eq. (26).
template <typename T>
inline T net_traction_ratio(const CurveParams<T>& q, T s, T rho_e) noexcept {
  return kappa_prime(q, s) - rho_e;
}

// eta_t(s) = kappa / (kappa + rho_e + rho_i) * (1 - s), eq. (27). The caller keeps
// kappa + rho_e + rho_i > 0 (the right of s~ in Theorem 1); at or below zero the
// efficiency is not defined and 0 is returned so that no search is drawn there.
template <typename T>
inline T traction_efficiency(const CurveParams<T>& q, T s, T rho_e, T rho_i) noexcept {
  const T kp = kappa_prime(q, s);
  const T denom = kp + rho_i;  // = kappa + rho_e + rho_i
  if (!(denom > T(0))) return T(0);
  return (kp - rho_e) / denom * (T(1) - s);
}

}  // namespace traction::runtime
