#include "traction/sim/sensors.hpp"

#include <cmath>

namespace traction::sim {

namespace {
std::uint64_t splitmix64(std::uint64_t& x) noexcept {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
}  // namespace

NormalStream::NormalStream(std::uint64_t seed) noexcept {
  for (std::uint64_t& s : s_) s = splitmix64(seed);
}

double NormalStream::uniform() noexcept {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  // 53 random bits, shifted by half a unit so that 0 never occurs (log(0) below).
  return (static_cast<double>(result >> 11) + 0.5) * 0x1.0p-53;
}

double NormalStream::next() noexcept {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double radius = std::sqrt(-2.0 * std::log(uniform()));
  const double angle = 6.283185307179586 * uniform();
  spare_ = radius * std::sin(angle);
  has_spare_ = true;
  return radius * std::cos(angle);
}

Sensors::Sensors(const SensorSpec& spec, double dt, std::uint64_t seed) : noise_(seed) {
  const auto setup = [&](int first, int count, const ChannelSpec& c) {
    const auto delay = static_cast<std::size_t>(std::lround(c.delay / dt));
    for (int i = first; i < first + count; ++i) {
      channels_[i].noise = c.noise;
      channels_[i].ring.assign(delay + 1, 0.0);
    }
  };
  setup(0, 1, spec.speed);
  setup(1, kWheels, spec.wheel_speed);
  setup(1 + kWheels, kWheels, spec.torque);
  setup(1 + 2 * kWheels, 2, spec.load);
  setup(3 + 2 * kWheels, 1, spec.draft);
}

double Sensors::measure(Channel& c, double truth) {
  // Before the first sample the line holds the starting value: the plant starts in a
  // steady state, so the past it would have measured is that state.
  if (!c.primed) {
    for (double& x : c.ring) x = truth;
    c.primed = true;
  }
  c.ring[c.head] = truth;
  c.head = (c.head + 1) % c.ring.size();
  const double delayed = c.ring[c.head];  // the oldest value: D steps ago
  return c.noise > 0.0 ? delayed + c.noise * noise_.next() : delayed;
}

runtime::EstimatorInput<double> Sensors::sample(const Plant& plant) {
  runtime::EstimatorInput<double> y{};
  y.speed = measure(channels_[0], plant.speed());
  for (int j = 0; j < kWheels; ++j) {
    y.omega[j] = measure(channels_[1 + j], plant.omega()[j]);
    y.torque[j] = measure(channels_[1 + kWheels + j], plant.torque()[j]);
  }
  y.front_load[0] = measure(channels_[1 + 2 * kWheels], plant.loads().load[runtime::kFrontLeft]);
  y.front_load[1] = measure(channels_[2 + 2 * kWheels], plant.loads().load[runtime::kFrontRight]);
  y.draft = measure(channels_[3 + 2 * kWheels], plant.draft());
  return y;
}

}  // namespace traction::sim
