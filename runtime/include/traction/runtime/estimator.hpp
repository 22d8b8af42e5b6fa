#pragma once
// Online estimation of the traction parameters from drive-torque feedback (docs/method.md
// section 3, Osinenko et al. 2015, eqs. 7-15), one sample at a time.
//
// Wheels j = 0..3 are rear left, rear right, front left, front right (the paper's
// 1..4). Per wheel, the dynamics (1)/(7) J_w dw/dt = M_d - r_d F_z (mu + rho_i) give
//
//   mu_j  = (M_d,j - J_w,j dw_j/dt) / (r_d,j F_z,j) - rho_i,j                      (13)
//
// and the vehicle's longitudinal balance (8) m dv/dt = sum mu_k F_z,k - F_d - rho_e m g
//
//   rho_e = (sum_k mu_k F_z,k - F_d) / (m g) - (dv/dt) / g                         (14)
//   kappa = sum_k mu_k F_z,k / (m g) - rho_e                                        (15)
//
// The auxiliary quantities come from tyre.hpp: r_d,j by eqs. (11, 12) from the wheel's
// load, the front loads as measured, the rear loads from the normal-force balance (10).
// Slip per wheel is eq. (5) (slip.hpp); the vehicle's slip, the abscissa of its
// kappa, is the load-weighted mean sum_k F_z,k s_k / sum_k F_z,k, which is the common
// slip whenever the slip controller holds all wheels at one set-point.
//
// Optional signals. With a pitch angle theta (slope) the balance along the ground
// gains the grade force and the normal one its cosine:
//   rho_e = (sum mu F_z - F_d - m dv/dt - m g sin(theta)) / (m g cos(theta)),
//   kappa = sum mu F_z / (m g cos(theta)) - rho_e,
// which is (14, 15) at theta = 0. a_z and the vertical hitch force enter the rear
// loads only (tyre.hpp). Leave them 0 when there is no sensor.
//
// Signal path. Every input channel goes through the same 4th-order Butterworth
// low-pass (butterworth.hpp, 5 Hz by default), and dv/dt, dw_j/dt are the backward
// differences W(z) = (z - 1) / (T_s z) of the filtered speeds. The paper filters the
// speeds; filtering torques, loads and draft force with the same filter as well keeps
// all signals delayed alike (by about 2.613 / (2 pi f_c) = 83 ms at 5 Hz), so that eq.
// (13) does not combine a current torque with a delayed acceleration. The estimate
// therefore describes the vehicle one group delay ago.
//
// Validity. update() returns a status of flags; the numbers are 0 unless it is valid:
//   kEstimateBadConfig     the configuration failed its checks (nothing will be valid);
//   kEstimateInvalidInput  a signal NaN/inf or beyond SignalLimits. The sample is not
//                          fed to the filters, and the next good sample restarts them
//                          (a drop-out can end anywhere; an old filter state would
//                          produce a step);
//   kEstimateWarmingUp     within settle_time after a (re)start: filters not settled;
//   kEstimateStandstill    a wheel whose rim and the vehicle both move slower than
//                          standstill_speed: slip 0/0;
//   kEstimateDirection     travelling backwards, or a wheel turning against the travel:
//                          eqs. (5, 13-15) are written for forward traction;
//   kEstimateBadLoad       a wheel load (measured, or left to the rear by eq. 10) at
//                          or below min_load, i.e. a lifted wheel or a load sensor
//                          fault: mu = F_h / F_z would divide by noise; or a tyre
//                          crushed beyond the range of eq. (12). A measured load that
//                          low restarts the filters like an invalid signal.
// Call reset() after a gap in the time stamps: the filters assume a uniform T_s.
//
// Everything is header-only, noexcept, heap-free and bounded (fixed channel counts).
//
// Example (1 kHz, float, on the controller):
//   traction::runtime::EstimatorConfig<float> cfg;
//   cfg.sample_time = 0.001f;
//   cfg.mass = 6500.0f;
//   for (auto& w : cfg.wheel) w = {{0.8f, 0.467f, 1.2f}, 12.0f, 0.04f};  // tyre, J_w, rho_i
//   traction::runtime::TractionEstimator<float> est(cfg);  // est.configured()
//   traction::runtime::EstimatorInput<float> in{};  // fill from the sensors, per sample
//   auto e = est.update(in);
//   // The supervisor (supervisor.hpp) takes the vehicle values and the verdict:
//   traction::runtime::Measurement<float> m{e.slip, e.kappa, e.rho_e, e.valid()};

#include <cmath>

#include "traction/runtime/butterworth.hpp"
#include "traction/runtime/slip.hpp"
#include "traction/runtime/tyre.hpp"

namespace traction::runtime {

inline constexpr int kWheelCount = 4;
enum WheelIndex : int { kRearLeft = 0, kRearRight = 1, kFrontLeft = 2, kFrontRight = 3 };

enum EstimateFlag : unsigned {
  kEstimateBadConfig = 1u << 0,
  kEstimateInvalidInput = 1u << 1,
  kEstimateWarmingUp = 1u << 2,
  kEstimateStandstill = 1u << 3,
  kEstimateDirection = 1u << 4,
  kEstimateBadLoad = 1u << 5,
};
inline constexpr int kEstimateFlagCount = 6;

// Short name of one flag, for logs and reports ("" for anything else).
inline const char* estimate_flag_name(unsigned flag) noexcept {
  switch (flag) {
    case kEstimateBadConfig: return "bad_config";
    case kEstimateInvalidInput: return "invalid_input";
    case kEstimateWarmingUp: return "warming_up";
    case kEstimateStandstill: return "standstill";
    case kEstimateDirection: return "direction";
    case kEstimateBadLoad: return "bad_load";
    default: return "";
  }
}

template <typename T>
struct WheelParams {
  TyreParams<T> tyre{};
  T inertia = T(0);  // J_w about the axle, kg m^2, drive train reduced to the wheel
  T rho_i = T(0);    // internal rolling resistance of the tyre
};

// Plausibility bounds on the raw signals (magnitudes). A value beyond them is a sensor
// fault, not a measurement.
template <typename T>
struct SignalLimits {
  T speed = T(40);         // travel velocity, m/s
  T wheel_speed = T(400);  // rad/s
  T torque = T(1e6);       // drive torque, N m
  T force = T(1e7);        // wheel loads and hitch forces, N
  T accel = T(50);         // vertical acceleration, m/s^2
  T pitch = T(0.6);        // rad (34 degrees)
};

template <typename T>
struct EstimatorConfig {
  T sample_time = T(0);  // T_s, s
  T mass = T(0);         // vehicle with ballast, kg
  WheelParams<T> wheel[kWheelCount]{};
  T cutoff_hz = kDefaultCutoffHz<T>;
  T standstill_speed = kDefaultStandstillSpeed<T>;  // m/s
  T settle_time = T(0);  // s after a (re)start without estimates; <= 0: 2 / cutoff_hz
  T min_load = T(100);   // N; a wheel carrying less is treated as lifted
  T gravity = kStandardGravity<T>;
  SignalLimits<T> limits{};
};

// One sample of the sensors, in SI units. Hitch forces are those the implement exerts
// on the tractor: draft positive pulling backwards, draft_vertical positive downwards.
template <typename T>
struct EstimatorInput {
  T torque[kWheelCount];  // drive torque M_d,j, N m (braking negative)
  T omega[kWheelCount];   // wheel angular speed w_j, rad/s
  T speed;                // travel velocity v (radar/GNSS), m/s
  T front_load[2];        // measured F_z of front left, front right, N
  T draft;                // F_d, N
  T draft_vertical;       // F_d,z, N (0 without a sensor)
  T accel_z;              // vertical body acceleration, m/s^2 (0 without a sensor)
  T pitch;                // rad, nose up positive (0 without a sensor)
};

template <typename T>
struct Estimate {
  T slip;   // vehicle slip, load-weighted mean of the wheel slips
  T kappa;  // vehicle net traction ratio, eq. (15)
  T rho_e;  // external rolling resistance, eq. (14)
  T wheel_slip[kWheelCount];
  T mu[kWheelCount];      // eq. (13)
  T load[kWheelCount];    // F_z,j used, N
  T radius[kWheelCount];  // r_d,j used, m
  T accel;                // dv/dt, m/s^2
  unsigned status;        // EstimateFlag bits; 0 = valid

  bool valid() const noexcept { return status == 0; }
};

template <typename T>
class TractionEstimator {
 public:
  // Checks the configuration; configured() says whether it passed.
  explicit TractionEstimator(const EstimatorConfig<T>& config) noexcept : config_(config) {
    configured_ = configure();
  }

  bool configured() const noexcept { return configured_; }
  const EstimatorConfig<T>& config() const noexcept { return config_; }
  // Samples without estimates after a (re)start.
  long settle_samples() const noexcept { return settle_samples_; }

  // Forget the signal history: the next sample restarts the filters.
  void reset() noexcept { primed_ = false; }

  Estimate<T> update(const EstimatorInput<T>& in) noexcept {
    Estimate<T> out{};
    if (!configured_) {
      out.status = kEstimateBadConfig;
      return out;
    }
    if (!plausible(in)) {
      primed_ = false;
      out.status = kEstimateInvalidInput;
      return out;
    }
    // A measured load at or below min_load is a sensor fault or a lifted wheel; either
    // way the samples do not fit the model, and a filter fed with them would give wrong
    // loads for a settling time after the fault ends.
    if (!(in.front_load[0] > config_.min_load) || !(in.front_load[1] > config_.min_load)) {
      primed_ = false;
      out.status = kEstimateBadLoad;
      return out;
    }
    T x[kChannels];
    pack(in, x);
    T speeds[kRates];
    if (!primed_) {
      lowpass_.reset(x);
      rates_of(x, speeds);
      derivative_.reset(speeds);
      warmup_left_ = settle_samples_;
      primed_ = true;
    }
    T y[kChannels];
    lowpass_.step(x, y);
    rates_of(y, speeds);
    T rates[kRates];
    derivative_.step(speeds, rates);
    if (warmup_left_ > 0) {
      --warmup_left_;
      out.status = kEstimateWarmingUp;
      return out;
    }
    return estimate(y, rates);
  }

 private:
  // Filtered channels: v, w_0..3, M_0..3, F_z front left/right, F_d, F_d,z, a_z, theta.
  enum Channel : int {
    kSpeed = 0,
    kOmega0 = 1,
    kTorque0 = kOmega0 + kWheelCount,
    kFrontLoad0 = kTorque0 + kWheelCount,
    kDraft = kFrontLoad0 + 2,
    kDraftVertical,
    kAccelZ,
    kPitch,
    kChannels
  };
  static constexpr int kRates = 1 + kWheelCount;  // v and w_j are differentiated

  bool configure() noexcept {
    using std::isfinite;
    const EstimatorConfig<T>& c = config_;
    const ButterworthDesign<T> design = design_butterworth4(c.sample_time, c.cutoff_hz);
    if (!design.valid || !isfinite(c.mass) || !(c.mass > T(0)) || !isfinite(c.gravity) ||
        !(c.gravity > T(0)) || !isfinite(c.standstill_speed) || !(c.standstill_speed > T(0)) ||
        !isfinite(c.min_load) || !(c.min_load >= T(0)) || !isfinite(c.settle_time)) {
      return false;
    }
    const SignalLimits<T>& l = c.limits;
    const T limits[] = {l.speed, l.wheel_speed, l.torque, l.force, l.accel, l.pitch};
    for (T limit : limits) {
      if (!isfinite(limit) || !(limit > T(0))) return false;
    }
    if (!(l.pitch < T(1.5))) return false;  // cos(theta) must stay well away from 0
    for (int j = 0; j < kWheelCount; ++j) {
      tyre_[j] = TyreModel<T>::from(c.wheel[j].tyre);
      if (!tyre_[j].valid || !isfinite(c.wheel[j].inertia) || !(c.wheel[j].inertia >= T(0)) ||
          !isfinite(c.wheel[j].rho_i) || !(c.wheel[j].rho_i >= T(0))) {
        return false;
      }
    }
    const T settle = c.settle_time > T(0) ? c.settle_time : T(2) / c.cutoff_hz;
    const T samples = std::ceil(settle / c.sample_time);
    if (!(samples <= T(1e9))) return false;  // also rejects NaN
    settle_samples_ = samples < T(1) ? 1L : static_cast<long>(samples);
    lowpass_ = LowPassBank<T, kChannels>(design);
    derivative_ = BackwardDifference<T, kRates>(c.sample_time);
    return true;
  }

  bool plausible(const EstimatorInput<T>& in) const noexcept {
    using std::fabs;
    const SignalLimits<T>& l = config_.limits;
    // !(|x| <= limit) is also true for NaN.
    bool ok = fabs(in.speed) <= l.speed && fabs(in.front_load[0]) <= l.force &&
              fabs(in.front_load[1]) <= l.force && fabs(in.draft) <= l.force &&
              fabs(in.draft_vertical) <= l.force && fabs(in.accel_z) <= l.accel &&
              fabs(in.pitch) <= l.pitch;
    for (int j = 0; j < kWheelCount; ++j) {
      ok = ok && fabs(in.omega[j]) <= l.wheel_speed && fabs(in.torque[j]) <= l.torque;
    }
    return ok;
  }

  static void pack(const EstimatorInput<T>& in, T (&x)[kChannels]) noexcept {
    x[kSpeed] = in.speed;
    for (int j = 0; j < kWheelCount; ++j) {
      x[kOmega0 + j] = in.omega[j];
      x[kTorque0 + j] = in.torque[j];
    }
    x[kFrontLoad0] = in.front_load[0];
    x[kFrontLoad0 + 1] = in.front_load[1];
    x[kDraft] = in.draft;
    x[kDraftVertical] = in.draft_vertical;
    x[kAccelZ] = in.accel_z;
    x[kPitch] = in.pitch;
  }

  static void rates_of(const T (&x)[kChannels], T (&speeds)[kRates]) noexcept {
    for (int i = 0; i < kRates; ++i) speeds[i] = x[kSpeed + i];
  }

  Estimate<T> estimate(const T (&y)[kChannels],
                       const T (&rates)[kRates]) const noexcept {
    using std::cos;
    using std::sin;
    const EstimatorConfig<T>& c = config_;
    Estimate<T> out{};
    unsigned status = 0;

    const RearLoads<T> rear = rear_wheel_loads(LoadBalance<T>{
        c.mass, y[kFrontLoad0], y[kFrontLoad0 + 1], y[kDraftVertical], y[kAccelZ], y[kPitch],
        c.gravity});
    if (rear.status != LoadStatus::kValid) status |= kEstimateBadLoad;
    const T load[kWheelCount] = {rear.left, rear.right, y[kFrontLoad0], y[kFrontLoad0 + 1]};

    const T v = y[kSpeed];
    if (v < -c.standstill_speed) status |= kEstimateDirection;
    T radius[kWheelCount];
    T slip[kWheelCount];
    for (int j = 0; j < kWheelCount; ++j) {
      const TyreResult<T> r = tyre_[j].dynamic_radius(load[j]);
      radius[j] = r.value;
      slip[j] = T(0);
      if (r.status != TyreStatus::kValid || !(load[j] > c.min_load)) {
        status |= kEstimateBadLoad;
        continue;
      }
      const SlipResult<T> s = wheel_slip(v, y[kOmega0 + j], r.value, c.standstill_speed);
      slip[j] = s.slip;
      if (s.status == SlipStatus::kStandstill) status |= kEstimateStandstill;
      if (s.status == SlipStatus::kOppositeDirection) status |= kEstimateDirection;
      if (s.status == SlipStatus::kInvalidInput) status |= kEstimateInvalidInput;
    }
    if (status != 0) {
      out.status = status;
      return out;
    }

    T traction = T(0);  // sum_k mu_k F_z,k
    T total_load = T(0);
    T weighted_slip = T(0);
    for (int j = 0; j < kWheelCount; ++j) {
      const WheelParams<T>& w = c.wheel[j];
      const T mu = (y[kTorque0 + j] - w.inertia * rates[1 + j]) / (radius[j] * load[j]) - w.rho_i;
      out.mu[j] = mu;
      out.wheel_slip[j] = slip[j];
      out.load[j] = load[j];
      out.radius[j] = radius[j];
      traction += mu * load[j];
      total_load += load[j];
      weighted_slip += load[j] * slip[j];
    }
    // theta == 0 exactly is the common case without a pitch sensor; it keeps eqs.
    // (14, 15) bit for bit and skips the trigonometry.
    const T theta = y[kPitch];
    const T cos_theta = theta == T(0) ? T(1) : cos(theta);
    const T sin_theta = theta == T(0) ? T(0) : sin(theta);
    const T weight = c.mass * c.gravity;
    const T accel = rates[0];
    out.rho_e = (traction - y[kDraft] - c.mass * accel - weight * sin_theta) / (weight * cos_theta);
    out.kappa = traction / (weight * cos_theta) - out.rho_e;
    out.slip = weighted_slip / total_load;
    out.accel = accel;
    out.status = 0;
    return out;
  }

  EstimatorConfig<T> config_;
  bool configured_ = false;
  bool primed_ = false;
  long settle_samples_ = 0;
  long warmup_left_ = 0;
  TyreModel<T> tyre_[kWheelCount]{};
  LowPassBank<T, kChannels> lowpass_{};
  BackwardDifference<T, kRates> derivative_{};
};

}  // namespace traction::runtime
