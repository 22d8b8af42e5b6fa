#pragma once
// The signal conditioning of the estimator (docs/method.md section 7): a 4th-order
// Butterworth low-pass, and the discrete derivative W(z) = (z - 1) / (T_s z).
//
// Low-pass. The analog prototype with cut-off w_c is a cascade of two sections
//
//   H(s) = prod_k w_c^2 / (s^2 + (w_c / Q_k) s + w_c^2),
//   Q_k = 1 / (2 sin((2k - 1) pi / 8)),  k = 1, 2   (Q = 1.3066, 0.5412),
//
// discretised by the bilinear transform s = (2 / T_s) (z - 1) / (z + 1) with the
// cut-off prewarped, w_c -> (2 / T_s) tan(w_c T_s / 2), so that the digital filter
// has exactly -3 dB at the requested cut-off. With K = tan(pi f_c T_s) each section is
//
//   H_k(z) = b0 (1 + z^-1)^2 / (1 + a1 z^-1 + a2 z^-2),
//   a1 = 2 (K^2 - 1) / D,  a2 = (1 - K / Q_k + K^2) / D,  D = 1 + K / Q_k + K^2,
//   b0 = K^2 / D,
//
// and the magnitude response of the cascade is, exactly,
//
//   |H(e^{j w T_s})|^2 = 1 / (1 + (tan(w T_s / 2) / K)^8).
//
// Realisation. With the cut-off far below the sample rate the poles sit next to
// z = 1: a1 is close to -2, a2 close to 1, and the textbook direct forms lose the
// difference. In float at 5 Hz and 1 kHz the transposed direct form II drifts by 1e-5
// of a constant signal, its DC gain error and rounding noise growing like
// eps / (f_c T_s)^2. Each section is therefore computed from the two small numbers
// that describe it,
//
//   g = 1 + a1 + a2 = 4 K^2 / D,   c = 1 - a2 = 2 K / (Q_k D),
//
// taken directly from K without cancellation, as an increment form:
//
//   m[n] = (x[n] + 2 x[n-1] + x[n-2]) / 4
//   d[n] = (1 - c) d[n-1] + g (m[n] - y[n-1])
//   y[n] = y[n-1] + d[n]
//
// which is the same H_k(z) (eliminate d: the denominator is
// 1 + (g + c - 2) z^-1 + (1 - c) z^-2 and the numerator g (1 + z^-1)^2 / 4), has a DC
// gain of one by construction, passes a constant signal bit for bit (m is formed as
// ((x[n] + x[n-2]) / 2 + x[n-1]) / 2, exact for equal inputs, so that d stays 0), and
// amplifies rounding by about c / g = 1 / (2 K Q_k), the section's group delay in
// samples, instead of 1 / g.
//
// A bank filters N channels with the same design, one sample of every channel per
// step; the loops run over channels innermost so that a compiler can vectorise them.
// reset(x) puts every section in the steady state of a constant input x, so that a
// filter started on a running signal has no start-up step from zero.
//
// Derivative. W(z) = (z - 1) / (T_s z) = (1 - z^-1) / T_s is the backward difference
// y[n] = (x[n] - x[n-1]) / T_s. On a ramp x = a t it returns a exactly; behind the
// low-pass, a ramp comes out delayed by the DC group delay
//
//   tau = (1 / Q_1 + 1 / Q_2) / (2 K)  samples  (about 2.613 / (2 pi f_c) seconds)
//
// but with the same slope, so that constant accelerations are measured exactly once
// the start-up transient has decayed.
//
// Example (five channels at 1 kHz, 5 Hz cut-off):
//   auto design = traction::runtime::design_butterworth4(0.001f, 5.0f);
//   traction::runtime::LowPassBank<float, 5> bank(design);  // bank.valid()
//   float x[5] = {...}, y[5];
//   bank.reset(x);
//   bank.step(x, y);

#include <cmath>

namespace traction::runtime {

// Default cut-off of the paper's simulation study, Hz.
template <typename T>
inline constexpr T kDefaultCutoffHz = T(5);

template <typename T>
struct BiquadCoefficients {
  T gain;     // g = 1 + a1 + a2
  T damping;  // c = 1 - a2
};

inline constexpr int kButterworthSections = 2;

template <typename T>
struct ButterworthDesign {
  BiquadCoefficients<T> section[kButterworthSections];
  T prewarped;  // K = tan(pi f_c T_s)
  bool valid;   // false: T_s or f_c not finite and positive, or f_c T_s >= 1/2 (Nyquist)
};

template <typename T>
inline ButterworthDesign<T> design_butterworth4(T sample_time, T cutoff_hz) noexcept {
  using std::isfinite;
  using std::tan;
  constexpr T kPi = T(3.14159265358979323846);
  // 1 / Q_k = 2 sin((2k - 1) pi / 8).
  constexpr T kInvQ[kButterworthSections] = {T(0.76536686473017954346), T(1.84775906502257351225)};
  ButterworthDesign<T> d{};
  const T normalised = cutoff_hz * sample_time;  // f_c / f_s
  if (!isfinite(sample_time) || !isfinite(cutoff_hz) || !(sample_time > T(0)) ||
      !(cutoff_hz > T(0)) || !(normalised < T(0.5))) {
    return d;
  }
  const T k = tan(kPi * normalised);
  if (!isfinite(k) || !(k > T(0))) return d;
  for (int i = 0; i < kButterworthSections; ++i) {
    const T inv_d = T(1) / (T(1) + k * kInvQ[i] + k * k);
    d.section[i].gain = T(4) * k * k * inv_d;
    d.section[i].damping = T(2) * k * kInvQ[i] * inv_d;
  }
  d.prewarped = k;
  d.valid = true;
  return d;
}

template <typename T, int N>
class LowPassBank {
  static_assert(N >= 1, "a bank has at least one channel");

 public:
  LowPassBank() noexcept = default;
  explicit LowPassBank(const ButterworthDesign<T>& design) noexcept : design_(design) {}

  bool valid() const noexcept { return design_.valid; }

  // Steady state of the constant input x on every channel: step(x) then returns x.
  void reset(const T (&x)[N]) noexcept {
    for (int s = 0; s < kButterworthSections; ++s) {
      for (int ch = 0; ch < N; ++ch) {
        x1_[s][ch] = x[ch];
        x2_[s][ch] = x[ch];
        y1_[s][ch] = x[ch];
        d1_[s][ch] = T(0);
      }
    }
  }

  // One sample of every channel; x and y may be the same array.
  void step(const T (&x)[N], T (&y)[N]) noexcept {
    T u[N];
    for (int ch = 0; ch < N; ++ch) u[ch] = x[ch];
    for (int s = 0; s < kButterworthSections; ++s) {
      const T g = design_.section[s].gain;
      const T keep = T(1) - design_.section[s].damping;
      T* x1 = x1_[s];
      T* x2 = x2_[s];
      T* y1 = y1_[s];
      T* d1 = d1_[s];
      for (int ch = 0; ch < N; ++ch) {
        const T m = ((u[ch] + x2[ch]) * T(0.5) + x1[ch]) * T(0.5);
        const T d = keep * d1[ch] + g * (m - y1[ch]);
        x2[ch] = x1[ch];
        x1[ch] = u[ch];
        d1[ch] = d;
        y1[ch] += d;
        u[ch] = y1[ch];
      }
    }
    for (int ch = 0; ch < N; ++ch) y[ch] = u[ch];
  }

 private:
  ButterworthDesign<T> design_{};
  // Per section and channel: the last two inputs, the last output and increment.
  T x1_[kButterworthSections][N]{};
  T x2_[kButterworthSections][N]{};
  T y1_[kButterworthSections][N]{};
  T d1_[kButterworthSections][N]{};
};

// W(z) = (z - 1) / (T_s z) on N channels.
template <typename T, int N>
class BackwardDifference {
 public:
  BackwardDifference() noexcept = default;
  explicit BackwardDifference(T sample_time) noexcept : inv_ts_(T(1) / sample_time) {}

  // The next step returns 0 for an input that stays at x.
  void reset(const T (&x)[N]) noexcept {
    for (int ch = 0; ch < N; ++ch) prev_[ch] = x[ch];
  }

  void step(const T (&x)[N], T (&dx)[N]) noexcept {
    for (int ch = 0; ch < N; ++ch) {
      const T now = x[ch];  // x and dx may be the same array
      dx[ch] = (now - prev_[ch]) * inv_ts_;
      prev_[ch] = now;
    }
  }

 private:
  T inv_ts_ = T(0);
  T prev_[N]{};
};

}  // namespace traction::runtime
