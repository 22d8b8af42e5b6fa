// Throughput of the streaming estimators (the Butterworth chain, estimator.hpp, and the
// Kalman filter, kalman.hpp): samples per second through update(), in float (the
// controller's type) and double. Inputs are a precomputed second of a
// 1 kHz drive with noise on every channel, replayed cyclically, so that the figure is
// the estimator's own cost and not that of making inputs.
//
// Run: ./build/bench/traction_bench --benchmark_filter=Estimator

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "traction/runtime/estimator.hpp"
#include "traction/runtime/kalman.hpp"

namespace {

using namespace traction::runtime;

template <typename T>
EstimatorConfig<T> bench_config() {
  EstimatorConfig<T> c;
  c.sample_time = T(0.001);
  c.mass = T(6500);
  for (int j = 0; j < kWheelCount; ++j) c.wheel[j] = {{T(0.8), T(0.467), T(1.2)}, T(12), T(0.04)};
  return c;
}

template <typename T>
std::vector<EstimatorInput<T>> bench_inputs() {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<EstimatorInput<T>> out(1000);
  for (std::size_t i = 0; i < out.size(); ++i) {
    EstimatorInput<T>& in = out[i];
    const double v = 2.5 + 0.01 * noise(rng);
    in.speed = T(v);
    for (int j = 0; j < kWheelCount; ++j) {
      in.omega[j] = T(v / (0.74 * 0.88) + 0.02 * noise(rng));
      in.torque[j] = T(6000.0 + 50.0 * noise(rng));
    }
    in.front_load[0] = T(14000.0 + 100.0 * noise(rng));
    in.front_load[1] = T(14500.0 + 100.0 * noise(rng));
    in.draft = T(20000.0 + 300.0 * noise(rng));
    in.draft_vertical = T(3000.0 + 50.0 * noise(rng));
    in.accel_z = T(0.0);
    in.pitch = T(0.0);
  }
  return out;
}

template <typename T>
struct Butterworth : TractionEstimator<T> {
  Butterworth() : TractionEstimator<T>(bench_config<T>()) {}
};

// Tuned to the inputs' noise, so that the change detection stays quiet.
template <typename T>
struct Kalman : KalmanTractionEstimator<T> {
  static KalmanTuning<T> tuning() {
    KalmanTuning<T> t;
    t.wheel_speed_noise = T(0.02);
    t.speed_noise = T(0.01);
    t.torque_noise = T(50);
    t.draft_noise = T(300);
    return t;
  }
  Kalman() : KalmanTractionEstimator<T>(bench_config<T>(), tuning()) {}
};

template <typename T, typename E>
void BM_EstimatorUpdate(benchmark::State& state) {
  E est;
  const std::vector<EstimatorInput<T>> inputs = bench_inputs<T>();
  std::size_t i = 0;
  unsigned valid = 0;
  for (auto _ : state) {
    const Estimate<T> e = est.update(inputs[i]);
    valid += e.ok() ? 1u : 0u;
    benchmark::DoNotOptimize(e.kappa);
    if (++i == inputs.size()) i = 0;
  }
  state.SetItemsProcessed(static_cast<long>(state.iterations()));
  state.counters["valid_fraction"] =
      static_cast<double>(valid) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_EstimatorUpdate<float, Butterworth<float>>)->Name("Estimator/update/float");
BENCHMARK(BM_EstimatorUpdate<double, Butterworth<double>>)->Name("Estimator/update/double");
BENCHMARK(BM_EstimatorUpdate<float, Kalman<float>>)->Name("Estimator/kalman/float");
BENCHMARK(BM_EstimatorUpdate<double, Kalman<double>>)->Name("Estimator/kalman/double");

}  // namespace
