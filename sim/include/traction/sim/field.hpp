#pragma once
// Soil strength that changes along the field: the cone index as a function of the
// distance travelled, for the tyre-soil plant models (traction_model.hpp). Scenario key
// "field" (scenario.hpp); docs/online.md, "Soils that change along the field".
//
//   CI(x) = max(kMinConeIndex, P(x) + Z(x))
//
// P is a piecewise-linear profile through (distance, CI) points, constant before the first
// and after the last: two points at one distance make a step, points apart a ramp. Z is a
// stationary Gaussian random field with standard deviation sd and exponential correlation
// exp(-|dx| / correlation_length) (an Ornstein-Uhlenbeck process in distance), sampled
// exactly on a grid of correlation_length / kFieldSamplesPerLength,
//
//   Z_0 ~ N(0, sd^2),  Z_{k+1} = a Z_k + sqrt(1 - a^2) sd e_k,  a = exp(-h / correlation_length),
//
// from the seed (the sensors' NormalStream), linear between samples and held past the
// last one. Moisture is not a separate input: the tyre-soil models take soil strength
// as the cone index, which already carries the moisture's effect.
//
// Example:
//   traction::sim::ConeIndexField f = traction::sim::make_field({{0, 900e3}, {60, 900e3}, {70, 400e3}},
//                                                                80e3, 5.0, 7, 500.0);
//   double ci = f.at(65.0);

#include <cstdint>
#include <utility>
#include <vector>

namespace traction::sim {

inline constexpr double kMinConeIndex = 50e3;      // Pa: no soil is weaker in the models' range
inline constexpr int kFieldSamplesPerLength = 10;
inline constexpr std::size_t kMaxFieldSamples = 1000000;

struct ConeIndexField {
  std::vector<std::pair<double, double>> profile;  // (distance m, CI Pa), distances ascending
  double sd = 0.0;                  // Pa
  double correlation_length = 0.0;  // m
  std::uint64_t seed = 0;
  double step = 0.0;                // m between samples of the random part
  std::vector<double> samples;      // Z on the grid, Pa
  bool enabled() const noexcept { return !profile.empty(); }
  double mean_at(double distance) const noexcept;  // P(x)
  double at(double distance) const noexcept;       // CI(x)
};

// A field over [0, length] m. Throws std::invalid_argument for an empty or unordered
// profile, a negative cone index or sd, sd > 0 without a positive correlation length, or
// more than kMaxFieldSamples samples.
ConeIndexField make_field(std::vector<std::pair<double, double>> profile, double sd, double correlation_length,
                          std::uint64_t seed, double length);

}  // namespace traction::sim
