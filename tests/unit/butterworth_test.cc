// The low-pass and the differentiator against closed forms of the design: the exact
// magnitude of a bilinear-transformed Butterworth filter, the phase of the analog
// prototype at the prewarped frequency, the analog step response by partial
// fractions, and the DC group delay.

#include "traction/runtime/butterworth.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>

namespace {

using traction::runtime::BackwardDifference;
using traction::runtime::design_butterworth4;
using traction::runtime::LowPassBank;
using traction::runtime::Status;

constexpr double kPi = 3.14159265358979323846;
// 1 / Q_k of the 4th-order Butterworth polynomial, from its pole angles.
const double kInvQ[2] = {2.0 * std::sin(kPi / 8.0), 2.0 * std::sin(3.0 * kPi / 8.0)};

TEST(Butterworth, RejectsUnusableDesigns) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(design_butterworth4(0.001, 5.0).status, Status::kOk);
  EXPECT_EQ(design_butterworth4(0.0, 5.0).status, Status::kOutOfRange);
  EXPECT_EQ(design_butterworth4(-0.001, 5.0).status, Status::kOutOfRange);
  EXPECT_EQ(design_butterworth4(0.001, 0.0).status, Status::kOutOfRange);
  EXPECT_EQ(design_butterworth4(0.001, -5.0).status, Status::kOutOfRange);
  EXPECT_EQ(design_butterworth4(nan, 5.0).status, Status::kNotFinite);
  EXPECT_EQ(design_butterworth4(0.001, inf).status, Status::kNotFinite);
  EXPECT_EQ(design_butterworth4(0.001, 500.0).status, Status::kOutOfRange);  // at Nyquist
  EXPECT_EQ(design_butterworth4(0.001, 700.0).status, Status::kOutOfRange);
  EXPECT_EQ(design_butterworth4(0.001, 499.0).status, Status::kOk);
  EXPECT_FALSE((LowPassBank<double, 1>().ok()));
}

// Amplitude and phase of the steady-state response to sin(w t), measured by least
// squares on whole periods after the transient has died out.
struct Response {
  double gain;
  double phase;
};

Response measure(double ts, double fc, double f) {
  LowPassBank<double, 1> lp(design_butterworth4(ts, fc));
  const double w = 2.0 * kPi * f;
  const int period = static_cast<int>(std::lround(1.0 / (f * ts)));
  const int settle = static_cast<int>(6.0 / (fc * ts)) / period * period + period;
  double x[1] = {0.0}, y[1];
  lp.reset(x);
  double sum_sin = 0.0, sum_cos = 0.0;
  const int measured = 20 * period;
  for (int n = 0; n < settle + measured; ++n) {
    x[0] = std::sin(w * n * ts);
    lp.step(x, y);
    if (n >= settle) {
      sum_sin += y[0] * std::sin(w * n * ts);
      sum_cos += y[0] * std::cos(w * n * ts);
    }
  }
  // y = g sin(w t + phi) = g cos(phi) sin + g sin(phi) cos.
  const double in_phase = 2.0 * sum_sin / measured, quadrature = 2.0 * sum_cos / measured;
  return {std::hypot(in_phase, quadrature), std::atan2(quadrature, in_phase)};
}

TEST(Butterworth, FrequencyResponseMatchesTheDesign) {
  const double ts = 0.001, fc = 5.0;
  const double k = std::tan(kPi * fc * ts);
  // Frequencies with a whole number of samples per period.
  for (double f : {0.5, 1.0, 2.0, 4.0, 5.0, 8.0, 10.0, 20.0, 50.0}) {
    SCOPED_TRACE(f);
    const Response r = measure(ts, fc, f);
    const double warped = std::tan(kPi * f * ts) / k;  // Omega / Omega_c
    const double gain = 1.0 / std::sqrt(1.0 + std::pow(warped, 8));
    std::complex<double> h{1.0, 0.0};
    for (double inv_q : kInvQ) h /= std::complex<double>(1.0 - warped * warped, warped * inv_q);
    EXPECT_NEAR(r.gain, gain, 1e-9 + 1e-6 * gain);
    EXPECT_NEAR(std::abs(h), gain, 1e-12);  // the two closed forms agree
    if (gain > 1e-4) {
      EXPECT_NEAR(std::remainder(r.phase - std::arg(h), 2.0 * kPi), 0.0, 1e-6);
    }
  }
  EXPECT_NEAR(measure(ts, fc, fc).gain, std::sqrt(0.5), 1e-6);  // -3 dB at the cut-off
}

// Step response of the analog prototype: 1 + sum_k r_k / p_k exp(p_k t) over its
// four poles p_k = w_c exp(j (pi/2 + (2k - 1) pi / 8)).
double analog_step(double wc, double t) {
  std::complex<double> p[4];
  for (int k = 0; k < 4; ++k) p[k] = wc * std::exp(std::complex<double>(0.0, kPi / 2 + (2 * k + 1) * kPi / 8));
  std::complex<double> y{1.0, 0.0};
  for (int k = 0; k < 4; ++k) {
    std::complex<double> residue = std::pow(wc, 4);
    for (int j = 0; j < 4; ++j)
      if (j != k) residue /= p[k] - p[j];
    y += residue / p[k] * std::exp(p[k] * t);
  }
  return y.real();
}

TEST(Butterworth, StepResponseMatchesTheAnalogPrototype) {
  // Far above the cut-off the bilinear transform is the trapezoidal rule, which sees
  // a unit step at n = 0 as starting half a sample early.
  const double ts = 1e-4, fc = 5.0, wc = 2.0 * kPi * fc;
  LowPassBank<double, 1> lp(design_butterworth4(ts, fc));
  double x[1] = {0.0}, y[1];
  lp.reset(x);
  x[0] = 1.0;
  double peak = 0.0;
  for (int n = 0; n < 20000; ++n) {
    lp.step(x, y);
    peak = std::max(peak, y[0]);
    EXPECT_NEAR(y[0], analog_step(wc, (n + 0.5) * ts), 2e-5) << n;
  }
  EXPECT_NEAR(y[0], 1.0, 1e-9);
  // Overshoot of the 4th-order Butterworth step response: 10.8 %.
  EXPECT_NEAR(peak, 1.108, 0.001);
}

template <typename T>
void expect_bit_exact_steady_state() {
  LowPassBank<T, 3> lp(design_butterworth4(T(0.001), T(5)));
  T x[3] = {T(3.75), T(-12000.3), T(0.1)}, y[3];
  lp.reset(x);
  for (int n = 0; n < 5000; ++n) {
    lp.step(x, y);
    for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(y[ch], x[ch]) << n;
  }
}

TEST(Butterworth, ConstantInputPassesBitForBitAfterReset) {
  expect_bit_exact_steady_state<double>();
  expect_bit_exact_steady_state<float>();
}

// A float filter at 1 kHz stays close to the double one on a moving signal: the
// increment form keeps rounding noise near eps times the group delay.
TEST(Butterworth, FloatTracksDouble) {
  LowPassBank<double, 1> ld(design_butterworth4(0.001, 5.0));
  LowPassBank<float, 1> lf(design_butterworth4(0.001f, 5.0f));
  double xd[1] = {3.0}, yd[1];
  float xf[1] = {3.0f}, yf[1];
  ld.reset(xd);
  lf.reset(xf);
  double worst = 0.0;
  for (int n = 0; n < 20000; ++n) {
    const double t = n * 0.001;
    xf[0] = static_cast<float>(3.0 + 0.5 * std::sin(2.0 * kPi * 0.7 * t) + 0.1 * std::sin(2.0 * kPi * 31.0 * t));
    xd[0] = xf[0];
    ld.step(xd, yd);
    lf.step(xf, yf);
    worst = std::max(worst, std::fabs(yf[0] - yd[0]));
  }
  EXPECT_LT(worst, 1e-5);  // measured 1.6e-6 on a signal of 3
}

TEST(Butterworth, RampIsDelayedByTheGroupDelayAndDifferentiatedExactly) {
  const double ts = 0.001, fc = 5.0, slope = 0.8, offset = 2.0;
  const double k = std::tan(kPi * fc * ts);
  const double delay = (kInvQ[0] + kInvQ[1]) / (2.0 * k);  // samples
  LowPassBank<double, 1> lp(design_butterworth4(ts, fc));
  BackwardDifference<double, 1> diff(ts);
  double x[1] = {offset}, y[1], dy[1];
  lp.reset(x);
  diff.reset(x);
  for (int n = 0; n <= 4000; ++n) {
    x[0] = offset + slope * n * ts;
    lp.step(x, y);
    diff.step(y, dy);
  }
  EXPECT_NEAR(dy[0], slope, 1e-9);
  EXPECT_NEAR(y[0], offset + slope * (4000 - delay) * ts, 1e-9);
  EXPECT_NEAR(delay * ts, 2.6131259 / (2.0 * kPi * fc), 1e-4);  // the analog value
}

TEST(BackwardDifference, IsTheFirstDifferenceOverTheSampleTime) {
  BackwardDifference<float, 2> d(0.01f);
  float x[2] = {1.0f, -2.0f}, dx[2];
  d.reset(x);
  d.step(x, dx);
  EXPECT_EQ(dx[0], 0.0f);
  EXPECT_EQ(dx[1], 0.0f);
  x[0] = 1.5f;
  x[1] = -2.25f;
  d.step(x, x);  // in place
  EXPECT_NEAR(x[0], 50.0f, 1e-4f);
  EXPECT_NEAR(x[1], -25.0f, 1e-4f);
}

}  // namespace
