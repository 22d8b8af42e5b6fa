#include "traction/sim/field.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "traction/sim/sensors.hpp"

namespace traction::sim {

double ConeIndexField::mean_at(double x) const noexcept {
  if (profile.empty()) return 0.0;
  if (x <= profile.front().first) return profile.front().second;
  if (x >= profile.back().first) return profile.back().second;
  // The last point at or before x, so that a step (two points at one distance) takes the
  // later value from its distance on.
  const auto next = std::upper_bound(profile.begin(), profile.end(), x,
                                     [](double d, const std::pair<double, double>& p) { return d < p.first; });
  const auto& [x1, y1] = *next;
  const auto& [x0, y0] = *(next - 1);
  return x1 > x0 ? y0 + (y1 - y0) * (x - x0) / (x1 - x0) : y1;
}

double ConeIndexField::at(double x) const noexcept {
  double z = 0.0;
  if (!samples.empty()) {
    const double u = std::max(0.0, x) / step;
    const std::size_t k = static_cast<std::size_t>(u);
    if (k + 1 >= samples.size()) {
      z = samples.back();
    } else {
      const double w = u - static_cast<double>(k);
      z = (1.0 - w) * samples[k] + w * samples[k + 1];
    }
  }
  return std::max(kMinConeIndex, mean_at(x) + z);
}

ConeIndexField make_field(std::vector<std::pair<double, double>> profile, double sd, double correlation_length,
                          std::uint64_t seed, double length) {
  if (profile.empty()) throw std::invalid_argument("a field needs at least one (distance, cone index) point");
  for (std::size_t i = 0; i < profile.size(); ++i) {
    if (!(profile[i].second >= 0.0) || !std::isfinite(profile[i].first) || !std::isfinite(profile[i].second))
      throw std::invalid_argument("a field's cone index must be finite and >= 0");
    if (i > 0 && !(profile[i].first >= profile[i - 1].first))
      throw std::invalid_argument("a field's distances must be ascending");
  }
  if (!(sd >= 0.0)) throw std::invalid_argument("a field's sd must be >= 0");
  ConeIndexField f;
  f.profile = std::move(profile);
  f.sd = sd;
  f.correlation_length = correlation_length;
  f.seed = seed;
  if (sd == 0.0) return f;
  if (!(correlation_length > 0.0) || !std::isfinite(correlation_length))
    throw std::invalid_argument("a random field needs a correlation length > 0");
  f.step = correlation_length / kFieldSamplesPerLength;
  const double n = std::ceil(std::max(0.0, length) / f.step) + 2.0;
  if (!(n <= static_cast<double>(kMaxFieldSamples)))
    throw std::invalid_argument("the random field would need more than 1e6 samples: a longer correlation length");
  NormalStream normal(seed);
  const double a = std::exp(-f.step / correlation_length);
  const double b = std::sqrt(1.0 - a * a) * sd;
  f.samples.resize(static_cast<std::size_t>(n));
  f.samples[0] = sd * normal.next();
  for (std::size_t k = 1; k < f.samples.size(); ++k) f.samples[k] = a * f.samples[k - 1] + b * normal.next();
  return f;
}

}  // namespace traction::sim
