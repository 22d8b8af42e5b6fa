#pragma once
// Sensors: what the estimator, the supervisor and the slip controller see of the plant.
// Nothing downstream of this reads the plant's state.
//
// Each channel group (travel speed from radar/GNSS, wheel speeds from the encoders,
// drive torques from the motor currents, front wheel loads from the suspension, draft
// from the hitch load pins) is sampled every step and reported
//
//   y[n] = x[n - D] + e[n],   D = round(delay / dt),   e[n] ~ N(0, noise^2) white,
//
// i.e. a pure transport delay and additive Gaussian noise, configurable per group. The
// noise is a seeded xoshiro256** stream through the Box-Muller transform, implemented
// here rather than with std::normal_distribution (whose output differs between standard
// libraries), so that a scenario gives the same trace on every platform. The pitch,
// vertical acceleration and vertical hitch force channels of the estimator are not
// simulated (level ground, no heave) and read 0.
//
// Example:
//   traction::sim::SensorSpec spec;                 // defaults: small noise, short delays
//   traction::sim::Sensors sensors(spec, 0.001, 7);  // dt, seed
//   traction::runtime::EstimatorInput<double> y = sensors.sample(plant);

#include <array>
#include <cstdint>
#include <vector>

#include "traction/runtime/estimator.hpp"
#include "traction/sim/plant.hpp"

namespace traction::sim {

struct ChannelSpec {
  double noise = 0.0;  // standard deviation, in the channel's unit
  double delay = 0.0;  // s
};

struct SensorSpec {
  ChannelSpec speed{0.005, 0.01};       // m/s
  ChannelSpec wheel_speed{0.005, 0.002};  // rad/s
  ChannelSpec torque{10.0, 0.002};      // N m
  ChannelSpec load{100.0, 0.005};       // N
  ChannelSpec draft{100.0, 0.005};      // N
};

// Deterministic standard normal numbers: xoshiro256** seeded by splitmix64, Box-Muller.
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed) noexcept;
  double next() noexcept;

 private:
  double uniform() noexcept;  // in (0, 1)
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

class Sensors {
 public:
  Sensors(const SensorSpec& spec, double dt, std::uint64_t seed);
  // The measurement of this step; call once per step, after the plant has moved.
  runtime::EstimatorInput<double> sample(const Plant& plant);

 private:
  // Channel order: v, w_0..3, M_0..3, front loads 2, draft.
  static constexpr int kChannels = 1 + 2 * kWheels + 2 + 1;
  struct Channel {
    double noise = 0.0;
    std::vector<double> ring;  // delay line of D + 1 true values
    std::size_t head = 0;
    bool primed = false;
  };
  double measure(Channel& c, double truth);

  std::array<Channel, kChannels> channels_;
  NormalStream noise_;
};

}  // namespace traction::sim
