#pragma once
// A Kalman filter over the wheel and vehicle dynamics, as the alternative to the
// paper's Butterworth low-pass + W(z) differentiator chain (estimator.hpp): the paper's
// outlook asks for a better estimate of the dynamic terms J_w dw/dt and m dv/dt than
// low-pass filters and differentiators give.
//
// Model. State x = (w_0..w_3, v, mu_0..mu_3, rho_e), N = 10. The measured drive
// torques M_j, draft F_d, wheel loads F_z,j (front measured, rear by eq. 10) and radii
// r_d,j (eqs. 11, 12) enter as known inputs of eqs. (7, 8):
//
//   dw_j/dt = (M_j - r_d,j F_z,j (mu_j + rho_i,j)) / J_w,j
//   dv/dt   = (sum_k mu_k F_z,k - F_d - m g sin(theta)) / m - g cos(theta) rho_e
//   dmu_j/dt = w_mu,j,   drho_e/dt = w_rho        (random walks)
//
// and the measurements are the wheel speeds w_j and the travel velocity v. The model is
// linear in x (the loads and radii are measured, not estimated), and its matrix A is
// nilpotent (the random walks have no dynamics, A^2 = 0), so the zero-order-hold
// discretisation is exact at first order: F = I + T_s A, x[n+1] = F x[n] + T_s b[n].
// The "extended" filter's Jacobians are therefore the model itself and no linearisation
// error enters; the filter is the optimal linear one for this model with Gaussian
// noises. The outputs are the estimator's (Estimate<T>): slip of eq. (5) from the
// filtered speeds, mu_j, rho_e and kappa = sum mu_k F_z,k / (m g cos(theta)) - rho_e
// (eq. 15) from the state, dv/dt from the model.
//
// Why this helps. kappa = (F_d + m dv/dt) / (m g) needs dv/dt, which the paper's chain
// differentiates from a noisy speed behind a 5 Hz low-pass (83 ms of delay, all signals
// alike). Here the fast part of kappa comes through the wheels: mu_j follows the torque
// almost at once (the wheel equation has a gain r_d F_z / J_w ~ 1000 s^-2, so a few
// samples of w_j pin it), and only the slow rho_e has to be learnt from v, whose gain is
// g ~ 10 s^-2. A small random walk for rho_e (it changes with the soil, not with the
// operating point) lets the filter average v over a long time without delaying kappa.
//
// Noises and tuning (KalmanTuning, all standard deviations):
//   - R, measurement noise: wheel_speed_noise (rad/s) and speed_noise (m/s) per sample,
//     the sensors' white noise (data sheet, or the spread of a standstill log);
//   - Q on w_j and v, from the noise of the inputs taken as known:
//       Q_w,j = (T_s / J_w,j)^2 (torque_noise^2 + (r_d,j (|mu_j| + rho_i,j) load_noise)^2),
//       Q_v   = (T_s / m)^2 draft_noise^2,
//     (the load noise largely cancels in sum mu_k F_z,k: the rear loads are the rest of
//     the same balance, so it is left out of Q_v);
//   - Q on the random walks, T_s mu_rate^2 and T_s rho_e_rate^2 (units 1/sqrt(s)): how
//     fast the filter lets them move. mu_j moves with the operating point (the slip
//     controller moves the torque, the wheel follows within about a millisecond):
//     mu_rate = 0.1 /sqrt(s) gives the mu mode a time constant of about 1.3 ms. rho_e
//     only changes with the soil: rho_e_rate = 0.002 /sqrt(s) gives about 0.1 s and, in
//     the simulated closed loop, an rho_e error sd of 3e-4 (docs/online.md);
//   - adaptation: a new soil is a jump of rho_e, which so slow a random walk would
//     follow only slowly. The speed innovations then run to one sign: their normalised
//     exponential mean over change_window beyond change_threshold standard deviations
//     re-opens rho_e's variance and withholds estimates for settle_time.
//   Q is diagonal (the input noises are independent per channel); the filter's own
//   correlations build up through F.
//
// Numerics. Each measurement is a scalar update (R is diagonal), so no matrix is
// inverted: for h = e_i the gain is K = P h / (h' P h + r), and P is updated in the
// Joseph form P = (I - K h') P (I - K h')' + r K K', which stays symmetric and positive
// semi-definite under rounding (the short form P - K h' P can lose definiteness in
// float). P is symmetrised after each step. A step whose result is not finite leaves
// the state as it was and reports kNotFinite; the traction estimator then restarts.
//
// Everything is header-only, noexcept, heap-free, bounded (fixed sizes) and works in
// float and double; KalmanFilter<T, N> is the generic part, checked on its own. Cost
// (docs/online.md): about 13 times the Butterworth chain per sample, and 1808 B of stack
// for one float update on a Cortex-M4F at -Os (the 10 x 10 temporaries), more than the
// control task's 1 KB: it runs as an estimator task of its own, checked by
// scripts/check-firmware (examples/firmware/estimator_task.cc, within 2 KB of stack).
//
// Example (1 kHz, float):
//   traction::runtime::EstimatorConfig<float> cfg = ...;  // as for TractionEstimator
//   traction::runtime::KalmanTuning<float> tuning;         // the sensors' noises
//   traction::runtime::KalmanTractionEstimator<float> est(cfg, tuning);  // est.configured()
//   traction::runtime::Estimate<float> e = est.update(in);  // same Estimate as estimator.hpp

#include <cmath>

#include "traction/runtime/estimator.hpp"
#include "traction/runtime/status.hpp"

namespace traction::runtime {

// x[n+1] = F x[n] + u[n] + w,  w ~ N(0, diag(q));  z = h' x + e,  e ~ N(0, r).
template <typename T, int N>
class KalmanFilter {
  static_assert(N >= 1 && N <= 32, "a small fixed-size filter");

 public:
  using Vector = T[N];
  using Matrix = T[N][N];

  // x0 and a diagonal covariance p0 (every entry finite, p0 >= 0).
  Status reset(const Vector& x0, const Vector& p0) noexcept {
    for (int i = 0; i < N; ++i)
      if (!detail::finite(x0[i]) || !detail::finite(p0[i])) return Status::kNotFinite;
    for (int i = 0; i < N; ++i)
      if (!(p0[i] >= T(0))) return Status::kOutOfRange;
    for (int i = 0; i < N; ++i) {
      x_[i] = x0[i];
      for (int j = 0; j < N; ++j) p_[i][j] = i == j ? p0[i] : T(0);
    }
    return Status::kOk;
  }

  // Time update: x := F x + u, P := F P F' + diag(q). Nothing changes unless kOk.
  Status predict(const Matrix& f, const Vector& u, const Vector& q) noexcept {
    for (int i = 0; i < N; ++i) {
      if (!detail::finite(u[i]) || !detail::finite(q[i])) return Status::kNotFinite;
      if (!(q[i] >= T(0))) return Status::kOutOfRange;
      for (int j = 0; j < N; ++j)
        if (!detail::finite(f[i][j])) return Status::kNotFinite;
    }
    T x[N];
    T fp[N][N];  // F P
    for (int i = 0; i < N; ++i) {
      T xi = u[i];
      for (int k = 0; k < N; ++k) xi += f[i][k] * x_[k];
      x[i] = xi;
      for (int j = 0; j < N; ++j) {
        T s = T(0);
        for (int k = 0; k < N; ++k) s += f[i][k] * p_[k][j];
        fp[i][j] = s;
      }
    }
    T p[N][N];
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j <= i; ++j) {
        T s = T(0);
        for (int k = 0; k < N; ++k) s += fp[i][k] * f[j][k];
        p[i][j] = s;
      }
      p[i][i] += q[i];
    }
    return commit(x, p);
  }

  // Measurement update with z = h' x + e, var(e) = r > 0, in the Joseph form.
  // Nothing changes unless kOk.
  Status update(const Vector& h, T z, T r) noexcept {
    if (!detail::finite(z) || !detail::finite(r)) return Status::kNotFinite;
    if (!(r > T(0))) return Status::kOutOfRange;
    for (int i = 0; i < N; ++i)
      if (!detail::finite(h[i])) return Status::kNotFinite;
    T ph[N];  // P h
    T innovation = z;
    for (int i = 0; i < N; ++i) {
      T s = T(0);
      for (int k = 0; k < N; ++k) s += p_[i][k] * h[k];
      ph[i] = s;
      innovation -= h[i] * x_[i];
    }
    T hph = T(0);
    for (int i = 0; i < N; ++i) hph += h[i] * ph[i];
    const T variance = hph + r;
    if (!detail::finite(variance)) return Status::kNotFinite;
    if (!(variance > T(0))) return Status::kOutOfRange;
    T k[N];
    T x[N];
    for (int i = 0; i < N; ++i) {
      k[i] = ph[i] / variance;
      x[i] = x_[i] + k[i] * innovation;
    }
    // A = (I - k h') P, then A (I - k h')' + r k k' = A - (A h) k' + r k k'.
    T a[N][N];
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) a[i][j] = p_[i][j] - k[i] * ph[j];
    T p[N][N];
    for (int i = 0; i < N; ++i) {
      T ah = T(0);
      for (int m = 0; m < N; ++m) ah += a[i][m] * h[m];
      for (int j = 0; j <= i; ++j) p[i][j] = a[i][j] - ah * k[j] + r * k[i] * k[j];
    }
    last_innovation_ = innovation;
    last_variance_ = variance;
    return commit(x, p);
  }

  // P_ii += v (v finite, >= 0, i in [0, N)): forget what is known about state i, e.g.
  // after a detected jump of a parameter modelled as a slow random walk.
  Status add_variance(int i, T v) noexcept {
    if (!(i >= 0 && i < N)) return Status::kOutOfRange;
    if (!detail::finite(v)) return Status::kNotFinite;
    if (!(v >= T(0))) return Status::kOutOfRange;
    const T p = p_[i][i] + v;
    if (!detail::finite(p)) return Status::kNotFinite;
    p_[i][i] = p;
    return Status::kOk;
  }

  const Vector& state() const noexcept { return x_; }
  const Matrix& covariance() const noexcept { return p_; }
  T state(int i) const noexcept { return x_[i]; }
  T covariance(int i, int j) const noexcept { return p_[i][j]; }
  // Innovation z - h' x and its variance h' P h + r of the last update.
  T last_innovation() const noexcept { return last_innovation_; }
  T last_innovation_variance() const noexcept { return last_variance_; }

 private:
  // Takes x and the lower triangle of p (symmetrised), if all of it is finite and the
  // diagonal non-negative.
  Status commit(const Vector& x, Matrix& p) noexcept {
    for (int i = 0; i < N; ++i) {
      if (!detail::finite(x[i])) return Status::kNotFinite;
      for (int j = 0; j <= i; ++j)
        if (!detail::finite(p[i][j])) return Status::kNotFinite;
      if (!(p[i][i] >= T(0))) return Status::kNotFinite;  // only rounding of a broken model gets here
    }
    for (int i = 0; i < N; ++i) {
      x_[i] = x[i];
      for (int j = 0; j <= i; ++j) p_[i][j] = p_[j][i] = p[i][j];
    }
    return Status::kOk;
  }

  T x_[N]{};
  T p_[N][N]{};
  T last_innovation_ = T(0);
  T last_variance_ = T(0);
};

// Noise levels and random-walk rates of KalmanTractionEstimator; see the header comment
// for what each one does and why the defaults. The sensor noises default to the
// simulation's sensors (sim/sensors.hpp).
template <typename T>
struct KalmanTuning {
  T wheel_speed_noise = T(0.005);  // rad/s per sample (R)
  T speed_noise = T(0.005);        // m/s per sample (R)
  T torque_noise = T(10);          // N m per sample (Q on w_j)
  T load_noise = T(100);           // N per sample (Q on w_j)
  T draft_noise = T(100);          // N per sample (Q on v)
  T mu_rate = T(0.1);              // 1/sqrt(s): random walk of each mu_j
  T rho_e_rate = T(0.002);         // 1/sqrt(s): random walk of rho_e
  T initial_mu_sd = T(0.1);        // prior sd of the quasi-static start values
  T initial_rho_e_sd = T(0.1);
  T settle_time = T(0.2);          // s without estimates after a (re)start or a change
  // Change detection (0: off): a jump of rho_e (a new soil) shows as a run of speed
  // innovations of one sign. Their normalised mean over change_window (an exponential
  // average) beyond change_threshold of its standard deviation re-opens rho_e's
  // variance by initial_rho_e_sd^2 and withholds estimates for settle_time.
  T change_threshold = T(5);
  T change_window = T(0.02);  // s
};

// kOk when every tuning value is finite, the measurement noises and settle_time > 0
// and the rest >= 0.
template <typename T>
Status check_kalman_tuning(const KalmanTuning<T>& t) noexcept {
  const T all[] = {t.wheel_speed_noise, t.speed_noise,   t.torque_noise,     t.load_noise, t.draft_noise,
                   t.mu_rate,           t.rho_e_rate,    t.initial_mu_sd,    t.initial_rho_e_sd, t.settle_time,
                   t.change_threshold,  t.change_window};
  for (T x : all)
    if (!detail::finite(x)) return Status::kNotFinite;
  for (T x : all)
    if (!(x >= T(0))) return Status::kOutOfRange;
  if (!(t.wheel_speed_noise > T(0)) || !(t.speed_noise > T(0)) || !(t.settle_time > T(0)) ||
      !(t.change_window > T(0)))
    return Status::kOutOfRange;
  return Status::kOk;
}

// The Kalman estimator of the traction parameters. Same inputs, outputs and validity
// flags as TractionEstimator (estimator.hpp); cutoff_hz and settle_time of the
// EstimatorConfig are not used (the tuning has its own settle_time), and every wheel
// needs an inertia J_w > 0 (its dynamics are the model).
template <typename T>
class KalmanTractionEstimator {
 public:
  static constexpr int kStates = 2 * kWheelCount + 2;

  KalmanTractionEstimator(const EstimatorConfig<T>& config, const KalmanTuning<T>& tuning) noexcept
      : config_(config), tuning_(tuning) {
    configured_ = configure();
  }

  bool configured() const noexcept { return configured_; }
  const EstimatorConfig<T>& config() const noexcept { return config_; }
  const KalmanTuning<T>& tuning() const noexcept { return tuning_; }
  long settle_samples() const noexcept { return settle_samples_; }
  void reset() noexcept { primed_ = false; }

  // Posterior variances of kappa (eq. 15 as a linear function of the state, at the
  // last valid sample's loads) and of rho_e.
  T kappa_variance() const noexcept { return kappa_variance_; }
  T rho_e_variance() const noexcept { return filter_.covariance(kRhoE, kRhoE); }
  // Changes detected since construction.
  long changes() const noexcept { return changes_; }

  Estimate<T> update(const EstimatorInput<T>& in) noexcept {
    using std::cos;
    using std::sin;
    const EstimatorConfig<T>& c = config_;
    const StatusSet input = detail::check_input(configured_, in, c);
    const detail::WheelGeometry<T> g =
        detail::wheel_geometry(c, tyre_, in.front_load[0], in.front_load[1], in.draft_vertical, in.accel_z, in.pitch);
    if (!input.ok() || !g.status.ok()) {  // nothing the model can use: restart on the next good sample
      primed_ = false;
      return detail::rejected<T>(!input.ok() ? input : g.status);
    }
    Estimate<T> out{};
    const T cos_theta = in.pitch == T(0) ? T(1) : cos(in.pitch);
    const T sin_theta = in.pitch == T(0) ? T(0) : sin(in.pitch);
    const T weight = c.mass * c.gravity;
    if (!primed_) {
      if (start(in, g, cos_theta, sin_theta) != Status::kOk) {
        out.status = StatusSet(Status::kBadSignal);
        return out;
      }
    } else if (step(in, g, cos_theta, sin_theta) != Status::kOk) {
      primed_ = false;
      out.status = StatusSet(Status::kBadSignal);
      return out;
    } else if (change_detected() && filter_.add_variance(kRhoE, tuning_.initial_rho_e_sd * tuning_.initial_rho_e_sd) ==
                                        Status::kOk) {
      ++changes_;
      warmup_left_ = settle_samples_;
    }
    if (warmup_left_ > 0) {
      --warmup_left_;
      out.status = StatusSet(Status::kWarmingUp);
      return out;
    }
    T omega[kWheelCount];
    for (int j = 0; j < kWheelCount; ++j) omega[j] = filter_.state(kOmega0 + j);
    const StatusSet status = detail::vehicle_slip(c, filter_.state(kSpeed), omega, g, out);
    if (!status.ok()) {
      out = Estimate<T>{};
      out.status = status;
      return out;
    }
    // kappa = c' x with c_mu,j = F_z,j / (m g cos), c_rho = -1.
    T traction = T(0);
    T grad[kStates]{};
    for (int j = 0; j < kWheelCount; ++j) {
      out.mu[j] = filter_.state(kMu0 + j);
      traction += out.mu[j] * g.load[j];
      grad[kMu0 + j] = g.load[j] / (weight * cos_theta);
    }
    grad[kRhoE] = T(-1);
    out.rho_e = filter_.state(kRhoE);
    out.kappa = traction / (weight * cos_theta) - out.rho_e;
    out.accel = (traction - in.draft - weight * sin_theta) / c.mass - c.gravity * cos_theta * out.rho_e;
    T var = T(0);
    for (int i = 0; i < kStates; ++i)
      for (int k = 0; k < kStates; ++k) var += grad[i] * filter_.covariance(i, k) * grad[k];
    kappa_variance_ = var;
    out.status = StatusSet();
    return out;
  }

 private:
  enum State : int { kOmega0 = 0, kSpeed = kWheelCount, kMu0 = kWheelCount + 1, kRhoE = 2 * kWheelCount + 1 };

  bool configure() noexcept {
    const EstimatorConfig<T>& c = config_;
    if (!detail::finite(c.sample_time) || !(c.sample_time > T(0)) || !detail::check_vehicle_config(c, tyre_) ||
        check_kalman_tuning(tuning_) != Status::kOk)
      return false;
    for (const WheelParams<T>& w : c.wheel)
      if (!(w.inertia > T(0))) return false;
    settle_samples_ = detail::settle_samples(tuning_.settle_time, c.sample_time);
    const T weight = c.sample_time / tuning_.change_window;
    change_weight_ = weight < T(1) ? weight : T(1);
    return settle_samples_ > 0;
  }

  // The exponential mean m of the normalised speed innovations z = nu / sqrt(S), with
  // weight a = T_s / change_window; white z of unit variance give var(m) = a / (2 - a).
  // Not during a warm-up, which follows every detection.
  bool change_detected() noexcept {
    using std::sqrt;
    if (!(tuning_.change_threshold > T(0))) return false;
    const T z = filter_.last_innovation() / sqrt(filter_.last_innovation_variance());
    const T a = change_weight_;
    innovation_mean_ += a * (z - innovation_mean_);
    if (warmup_left_ > 0) return false;
    using std::fabs;
    if (!(fabs(innovation_mean_) > tuning_.change_threshold * sqrt(a / (T(2) - a)))) return false;
    innovation_mean_ = T(0);
    return true;
  }

  // First sample after a (re)start: speeds as measured, mu_j and rho_e from the
  // quasi-static balances (accelerations 0), with wide priors.
  Status start(const EstimatorInput<T>& in, const detail::WheelGeometry<T>& g, T cos_theta, T sin_theta) noexcept {
    const EstimatorConfig<T>& c = config_;
    const KalmanTuning<T>& t = tuning_;
    T x0[kStates];
    T p0[kStates];
    T traction = T(0);
    for (int j = 0; j < kWheelCount; ++j) {
      x0[kOmega0 + j] = in.omega[j];
      p0[kOmega0 + j] = t.wheel_speed_noise * t.wheel_speed_noise;
      x0[kMu0 + j] = in.torque[j] / (g.radius[j] * g.load[j]) - c.wheel[j].rho_i;
      p0[kMu0 + j] = t.initial_mu_sd * t.initial_mu_sd;
      traction += x0[kMu0 + j] * g.load[j];
    }
    x0[kSpeed] = in.speed;
    p0[kSpeed] = t.speed_noise * t.speed_noise;
    const T weight = c.mass * c.gravity;
    x0[kRhoE] = (traction - in.draft - weight * sin_theta) / (weight * cos_theta);
    p0[kRhoE] = t.initial_rho_e_sd * t.initial_rho_e_sd;
    const Status st = filter_.reset(x0, p0);
    if (st != Status::kOk) return st;
    warmup_left_ = settle_samples_;
    innovation_mean_ = T(0);
    primed_ = true;
    return Status::kOk;
  }

  // One prediction with this sample's inputs, then the five speed measurements.
  Status step(const EstimatorInput<T>& in, const detail::WheelGeometry<T>& g, T cos_theta, T sin_theta) noexcept {
    using std::fabs;
    const EstimatorConfig<T>& c = config_;
    const KalmanTuning<T>& t = tuning_;
    const T ts = c.sample_time;
    T f[kStates][kStates]{};
    T u[kStates]{};
    T q[kStates]{};
    for (int i = 0; i < kStates; ++i) f[i][i] = T(1);
    for (int j = 0; j < kWheelCount; ++j) {
      const WheelParams<T>& w = c.wheel[j];
      const T lever = g.radius[j] * g.load[j];
      f[kOmega0 + j][kMu0 + j] = -ts * lever / w.inertia;
      u[kOmega0 + j] = ts * (in.torque[j] - lever * w.rho_i) / w.inertia;
      const T load_torque = g.radius[j] * (fabs(filter_.state(kMu0 + j)) + w.rho_i) * t.load_noise;
      const T scale = ts / w.inertia;
      q[kOmega0 + j] = scale * scale * (t.torque_noise * t.torque_noise + load_torque * load_torque);
      f[kSpeed][kMu0 + j] = ts * g.load[j] / c.mass;
      q[kMu0 + j] = ts * t.mu_rate * t.mu_rate;
    }
    f[kSpeed][kRhoE] = -ts * c.gravity * cos_theta;
    u[kSpeed] = ts * (-in.draft / c.mass - c.gravity * sin_theta);
    q[kSpeed] = (ts * t.draft_noise / c.mass) * (ts * t.draft_noise / c.mass);
    q[kRhoE] = ts * t.rho_e_rate * t.rho_e_rate;
    Status st = filter_.predict(f, u, q);
    T h[kStates]{};
    const T r_omega = t.wheel_speed_noise * t.wheel_speed_noise;
    for (int j = 0; j < kWheelCount && st == Status::kOk; ++j) {
      h[kOmega0 + j] = T(1);
      st = filter_.update(h, in.omega[j], r_omega);
      h[kOmega0 + j] = T(0);
    }
    if (st != Status::kOk) return st;
    h[kSpeed] = T(1);
    return filter_.update(h, in.speed, t.speed_noise * t.speed_noise);
  }

  EstimatorConfig<T> config_;
  KalmanTuning<T> tuning_;
  bool configured_ = false;
  bool primed_ = false;
  long settle_samples_ = 0;
  long warmup_left_ = 0;
  T kappa_variance_ = T(0);
  T change_weight_ = T(1);
  T innovation_mean_ = T(0);
  long changes_ = 0;
  TyreModel<T> tyre_[kWheelCount]{};
  KalmanFilter<T, kStates> filter_{};
};

}  // namespace traction::runtime
