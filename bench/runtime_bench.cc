// The embedded runtime on this machine: time per curve look-up and per set-point, the
// paper's methods (O(n) scan, golden-section) against the fast ones (Newton on k and on
// J'), in float and double, and a full supervisor update. Inputs cycle through 1024
// random operating points on the compiled-in family, so that no result is constant.
// Also the multi-point fit of a 16-point window.
//
//   ./build/bench/traction_bench --benchmark_filter=Runtime

#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <vector>

#include "traction/runtime/traction.hpp"

namespace {

namespace rt = traction::runtime;

constexpr int kPoints = 1024;

template <typename T>
struct Inputs {
  rt::Family<T> family = rt::Family<T>::make(rt::generated_calibration<T>());
  std::vector<rt::OperatingPoint<T>> points;
  std::vector<rt::SetpointInput<T>> problems;

  Inputs() {
    std::mt19937 rng(2015);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double s_lo = static_cast<double>(family.min_slip()) * 1.01, s_hi = static_cast<double>(family.slip_max());
    for (int i = 0; i < kPoints; ++i) {
      const T k = static_cast<T>(1.0 + (family.size() - 1) * u(rng));
      const T s = static_cast<T>(s_lo + (s_hi - s_lo) * u(rng));
      const T rho_e = static_cast<T>(0.02 + 0.1 * u(rng));
      points.push_back({s, family.kappa_prime(k, s) - rho_e, rho_e});
      problems.push_back({family.params_at(k), rho_e, T(0.04), static_cast<T>(0.1 + 0.6 * u(rng)),
                          family.slip_max()});
    }
  }
};

template <typename T>
const Inputs<T>& inputs() {
  static const Inputs<T> in;
  return in;
}

template <typename T, rt::LookupMethod M>
void BM_RuntimeLookup(benchmark::State& state) {
  const Inputs<T>& in = inputs<T>();
  int i = 0, evaluations = 0;
  for (auto _ : state) {
    const auto r = rt::lookup_curve(in.family, in.points[i], M);
    benchmark::DoNotOptimize(r);
    evaluations += r.evaluations;
    i = (i + 1) % kPoints;
  }
  state.counters["evaluations"] = benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
}

template <typename T, rt::SearchMethod M>
void BM_RuntimeSetpoint(benchmark::State& state) {
  const Inputs<T>& in = inputs<T>();
  rt::SetpointOptions<T> opt;
  opt.method = M;
  int i = 0, evaluations = 0;
  for (auto _ : state) {
    const auto r = rt::optimal_setpoint(in.problems[i], opt);
    benchmark::DoNotOptimize(r);
    evaluations += r.evaluations;
    i = (i + 1) % kPoints;
  }
  state.counters["evaluations"] = benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
}

// What the supervisor does on a soil change: look-up, then set-point (sigma = 0.25).
template <typename T, rt::LookupMethod L, rt::SearchMethod S>
void BM_RuntimeLookupAndSetpoint(benchmark::State& state) {
  const Inputs<T>& in = inputs<T>();
  rt::SetpointOptions<T> opt;
  opt.method = S;
  int i = 0;
  for (auto _ : state) {
    const rt::OperatingPoint<T>& p = in.points[i];
    const auto found = rt::lookup_curve(in.family, p, L);
    const auto sp = rt::optimal_setpoint(
        rt::SetpointInput<T>{found.params, p.rho_e, T(0.04), T(0.25), in.family.slip_max()}, opt);
    benchmark::DoNotOptimize(sp);
    i = (i + 1) % kPoints;
  }
}

// The same as the firmware runs it: the compiled-in family with its held terms compiled
// out (GeneratedFamily; for the shipped table the one-exponential search), Newton + Newton.
template <typename T>
void BM_RuntimeCompiledLookupAndSetpoint(benchmark::State& state) {
  const Inputs<T>& in = inputs<T>();
  static const auto family = rt::GeneratedFamily<T>::make(rt::generated_calibration<T>());
  int i = 0, evaluations = 0;
  for (auto _ : state) {
    const rt::OperatingPoint<T>& p = in.points[i];
    const auto found = rt::lookup_curve(family, p);
    const auto sp = rt::optimal_setpoint<T, rt::generated_terms()>(
        rt::SetpointInput<T>{found.params, p.rho_e, T(0.04), T(0.25), family.slip_max()});
    benchmark::DoNotOptimize(sp);
    evaluations += found.evaluations + sp.evaluations;
    i = (i + 1) % kPoints;
  }
  state.counters["evaluations"] = benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
}

// One control period of the supervisor: `update` forces a look-up every period (every
// point differs from the last by more than delta_kappa = 0); otherwise the usual case,
// nothing to do.
template <typename T>
void BM_RuntimeSupervisorStep(benchmark::State& state) {
  const Inputs<T>& in = inputs<T>();
  rt::SupervisorConfig<T> cfg;
  cfg.collection_time = T(0);
  cfg.delta_kappa = state.range(0) ? T(0) : T(10);
  rt::SupervisorState<T> st = rt::supervisor_start(cfg);
  int i = 0;
  for (auto _ : state) {
    const rt::OperatingPoint<T>& p = in.points[i];
    const auto out = rt::supervisor_step(in.family, cfg, st, T(0.01), {p.slip, p.kappa, p.rho_e, rt::Status::kOk});
    benchmark::DoNotOptimize(out);
    i = (i + 1) % kPoints;
  }
}

// fit_window on 16 noisy points around one curve (slips and curves from the inputs),
// the cost of one multi-point identification (window_fit.hpp).
template <typename T>
void BM_RuntimeWindowFit(benchmark::State& state) {
  const Inputs<T>& in = inputs<T>();
  constexpr int kWindow = 16;
  std::vector<rt::PointWindow<T, kWindow>> windows(64);
  std::mt19937 rng(15);
  std::normal_distribution<double> noise(0.0, 0.004);
  for (std::size_t w = 0; w < windows.size(); ++w) {
    const rt::OperatingPoint<T>& p = in.points[w];
    const T k = rt::lookup_curve(in.family, p).index;
    for (int j = 0; j < kWindow; ++j) {
      const T s = p.slip;
      const T y = in.family.kappa_prime(k > T(0) ? k : T(10), s) + static_cast<T>(noise(rng));
      windows[w].push({s, y, std::max(T(0), p.rho_e + static_cast<T>(noise(rng)))});
    }
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const auto fit = rt::fit_window(in.family, windows[i]);
    benchmark::DoNotOptimize(fit);
    i = (i + 1) % windows.size();
  }
}

// Family::make at boot: the checks, with the monotonicity grid (64 slips x 4 per index).
template <typename T>
void BM_RuntimeFamilyMake(benchmark::State& state) {
  const rt::Calibration<T> cal = rt::generated_calibration<T>();
  for (auto _ : state) {
    const auto f = rt::Family<T>::make(cal);
    benchmark::DoNotOptimize(f);
  }
}

using rt::LookupMethod;
using rt::SearchMethod;
BENCHMARK(BM_RuntimeLookup<double, LookupMethod::kScan>);
BENCHMARK(BM_RuntimeLookup<double, LookupMethod::kHalley>);
BENCHMARK(BM_RuntimeLookup<float, LookupMethod::kScan>);
BENCHMARK(BM_RuntimeLookup<float, LookupMethod::kHalley>);
BENCHMARK(BM_RuntimeSetpoint<double, SearchMethod::kGoldenSection>);
BENCHMARK(BM_RuntimeSetpoint<double, SearchMethod::kHalley>);
BENCHMARK(BM_RuntimeSetpoint<float, SearchMethod::kGoldenSection>);
BENCHMARK(BM_RuntimeSetpoint<float, SearchMethod::kHalley>);
BENCHMARK(BM_RuntimeLookupAndSetpoint<double, LookupMethod::kScan, SearchMethod::kGoldenSection>);
BENCHMARK(BM_RuntimeLookupAndSetpoint<double, LookupMethod::kHalley, SearchMethod::kHalley>);
BENCHMARK(BM_RuntimeLookupAndSetpoint<float, LookupMethod::kScan, SearchMethod::kGoldenSection>);
BENCHMARK(BM_RuntimeLookupAndSetpoint<float, LookupMethod::kHalley, SearchMethod::kHalley>);
BENCHMARK(BM_RuntimeCompiledLookupAndSetpoint<double>);
BENCHMARK(BM_RuntimeCompiledLookupAndSetpoint<float>);
BENCHMARK(BM_RuntimeSupervisorStep<double>)->ArgName("update")->Arg(0)->Arg(1);
BENCHMARK(BM_RuntimeSupervisorStep<float>)->ArgName("update")->Arg(0)->Arg(1);
BENCHMARK(BM_RuntimeWindowFit<double>);
BENCHMARK(BM_RuntimeWindowFit<float>);
BENCHMARK(BM_RuntimeFamilyMake<double>);
BENCHMARK(BM_RuntimeFamilyMake<float>);

}  // namespace
