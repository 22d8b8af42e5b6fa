// Fit time of `calibrate field` against the number of points, 10^2 ... 10^6, free mode
// with the squared loss (residual blocks of 64 points) and family mode, on noisy
// synthetic points of one soil. The figure to look at is time per point: growth should
// be linear above the fixed cost of the start search (binned above 4096 points).
//
// Run: ./build/bench/traction_bench --benchmark_filter=FieldFit

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "traction/fit/field_fit.hpp"
#include "traction/runtime/generated_calibration.hpp"

namespace {

using namespace traction;

struct Points {
  std::vector<double> s, y;
};

Points make_points(std::size_t n, const runtime::CurveParams<double>& q, double rho_e) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> slip(0.01, 0.5);
  std::normal_distribution<double> noise(0.0, 0.005);
  Points p;
  p.s.resize(n);
  p.y.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    p.s[j] = slip(rng);
    p.y[j] = runtime::net_traction_ratio(q, p.s[j], rho_e) + noise(rng);
  }
  return p;
}

void run(benchmark::State& state, fit::FieldMode mode) {
  fit::FieldFitOptions opt;
  opt.family = runtime::generated_calibration<double>();
  opt.mode = mode;
  const runtime::CurveParams<double> q = mode == fit::FieldMode::kFree
                                             ? runtime::CurveParams<double>{0.6, 0.4, 14.0, 0.2, 3.0, 0.0}
                                             : opt.family.params_at(9.5);
  const Points p = make_points(static_cast<std::size_t>(state.range(0)), q, 0.08);
  bool ok = true;
  for (auto _ : state) {
    const fit::FieldFitSummary f = fit::fit_field(p.s, p.y, {}, opt);
    ok = ok && f.covariance_available;
    benchmark::DoNotOptimize(f.rho_e);
  }
  state.SetItemsProcessed(static_cast<long>(state.iterations()) * state.range(0));
  state.counters["ns_per_point"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(state.range(0)),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  if (!ok) state.SkipWithError("fit without covariance");
}

void BM_FieldFitFree(benchmark::State& state) { run(state, fit::FieldMode::kFree); }
void BM_FieldFitFamily(benchmark::State& state) { run(state, fit::FieldMode::kFamily); }
BENCHMARK(BM_FieldFitFree)->Name("FieldFit/free")->RangeMultiplier(10)->Range(100, 1000000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FieldFitFamily)->Name("FieldFit/family")->RangeMultiplier(10)->Range(100, 1000000)->Unit(benchmark::kMillisecond);

}  // namespace
