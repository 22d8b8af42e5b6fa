// The offline calibration, whole and by stage, on the shipped data/soils.csv, and the
// phases of a 10^6-row input (CalibScale*: reading, binning, one curve's fit) and the
// crossing check of 1000 curves.
// Run: ./build/bench/traction_bench --benchmark_filter=Calib

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "traction_source_paths.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "pipeline_internal.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/curve_fit.hpp"
#include "traction/fit/regression.hpp"

namespace {

const std::string kSoils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";

// What `calibrate --curves data/soils.csv --report R` does, without process start-up.
void CalibWhole(benchmark::State& state) {
  const auto out = std::filesystem::temp_directory_path() / "traction_bench_header.hpp";
  for (auto _ : state) {
    const auto set = traction::calib::read_curves_csv(kSoils);
    const auto r = traction::calib::calibrate(set);
    const std::string report = traction::calib::calibration_report(r).dump(2);
    traction::io::OutputSet outputs;
    outputs.stage(out, traction::calib::generate_header(r));
    outputs.commit();
    benchmark::DoNotOptimize(report.data());
  }
  std::filesystem::remove(out);
}
BENCHMARK(CalibWhole)->Unit(benchmark::kMillisecond);

void CalibReadCurves(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(traction::calib::read_curves_csv(kSoils));
}
BENCHMARK(CalibReadCurves)->Unit(benchmark::kMicrosecond);

// Stage 1 for one curve: global search and Levenberg-Marquardt polish.
void CalibStage1FitOneCurve(benchmark::State& state) {
  const auto set = traction::calib::read_curves_csv(kSoils);
  const auto& c = set.curves[static_cast<std::size_t>(state.range(0))];
  for (auto _ : state) benchmark::DoNotOptimize(traction::fit::fit_curve(c.slip, c.kappa_prime));
  state.SetLabel(c.label);
}
BENCHMARK(CalibStage1FitOneCurve)->DenseRange(0, 6)->Unit(benchmark::kMicrosecond);

// Stages 2 and 3: ten quadratic regressions and the 25-curve family.
void CalibStages2And3(benchmark::State& state) {
  const auto r = traction::calib::calibrate(traction::calib::read_curves_csv(kSoils));
  std::vector<double> k50, ks;
  for (const auto& c : r.curves) k50.push_back(c.kappa_at_s1);
  for (int k = 1; k <= 25; ++k) ks.push_back(k);
  for (auto _ : state) {
    for (int i = 0; i < 5; ++i) {
      std::vector<double> qi, fam;
      for (const auto& c : r.curves) qi.push_back(c.fit.params[i]);
      const auto q2 = traction::fit::fit_quadratic(k50, qi);
      for (int k = 1; k <= 25; ++k) fam.push_back(q2.eval(k50.front() + (k50.back() - k50.front()) * (k - 1) / 24.0));
      benchmark::DoNotOptimize(traction::fit::fit_quadratic(ks, fam));
    }
  }
}
BENCHMARK(CalibStages2And3)->Unit(benchmark::kMicrosecond);

void CalibGenerateHeader(benchmark::State& state) {
  const auto r = traction::calib::calibrate(traction::calib::read_curves_csv(kSoils));
  for (auto _ : state) benchmark::DoNotOptimize(traction::calib::generate_header(r));
}
BENCHMARK(CalibGenerateHeader)->Unit(benchmark::kMicrosecond);

// 10 curves x 10^5 noisy points of the paper's model, as scripts/make-scale-inputs
// writes DIR/curves1e6.csv (the same model, spread and noise; another generator).
const std::string& scale_text() {
  static const std::string text = [] {
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0.0, 0.01);
    std::string t = "curve,slip,kappa_prime\n";
    char line[64];
    constexpr int kCurves = 10, kPoints = 100000;
    for (int c = 0; c < kCurves; ++c) {
      const double level = 0.35 + 0.45 * c / (kCurves - 1), b0 = 10.0 + 5.0 * c / (kCurves - 1);
      for (int j = 0; j < kPoints; ++j) {
        const double s = 0.5 * (j + 1) / kPoints;
        const double y = level - 0.7 * level * std::exp(-b0 * s) - 0.3 * level * std::exp(-1.5 * s) + noise(rng);
        std::snprintf(line, sizeof line, "S%d,%.6f,%.6f\n", c + 1, s, std::max(0.0, y));
        t += line;
      }
    }
    return t;
  }();
  return text;
}

// Parsing the 10^6 rows (the text already in memory: the file's read is I/O alone).
void CalibScaleReadRows(benchmark::State& state) {
  const std::string& text = scale_text();
  for (auto _ : state) benchmark::DoNotOptimize(traction::calib::parse_curves_csv(text, "scale.csv"));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * text.size()));
}
BENCHMARK(CalibScaleReadRows)->Unit(benchmark::kMillisecond);

// One curve's 10^5 points to the 256 slip bins the start search runs on.
void CalibScaleBinOneCurve(benchmark::State& state) {
  const auto set = traction::calib::parse_curves_csv(scale_text(), "scale.csv");
  const auto& c = set.curves.front();
  for (auto _ : state) benchmark::DoNotOptimize(traction::fit::bin_by_slip(c.slip, c.kappa_prime, c.weight, 256));
}
BENCHMARK(CalibScaleBinOneCurve)->Unit(benchmark::kMicrosecond);

// Stage 1 of one curve of 10^5 points: search on the bins, polish and covariance on all.
void CalibScaleStage1OneCurve(benchmark::State& state) {
  const auto set = traction::calib::parse_curves_csv(scale_text(), "scale.csv");
  const auto& c = set.curves.front();
  for (auto _ : state) benchmark::DoNotOptimize(traction::fit::fit_curve(c.slip, c.kappa_prime, c.weight));
}
BENCHMARK(CalibScaleStage1OneCurve)->Unit(benchmark::kMillisecond);

// The crossing check on 1000 curves of 30 points as scripts/make-scale-inputs writes
// DIR/curves1000.csv, given their true curves as fits (rmse 0.0002, standard errors of
// 10^-4 relative): the bound that skips pairs (arg 0) and every pair's profile (arg 1).
void CalibScaleCrossings(benchmark::State& state) {
  constexpr int kCurves = 1000, kPoints = 30;
  traction::calib::CurveSet set;
  traction::calib::CalibrationResult r;
  for (int c = 0; c < kCurves; ++c) {
    traction::calib::ReferenceCurve d;
    d.label = "S" + std::to_string(c + 1);
    for (int j = 0; j < kPoints; ++j) d.slip.push_back(0.5 * (j + 1) / kPoints);
    d.kappa_prime.assign(d.slip.size(), 0.0);
    set.curves.push_back(d);
    const double level = 0.35 + 0.45 * c / (kCurves - 1);
    traction::fit::CurveFitSummary f;
    f.termination = traction::fit::Termination::kConverged;
    f.params = {level, 0.7 * level, 10.0 + 5.0 * c / (kCurves - 1), 0.3 * level, 1.5, 0.0};
    f.rmse = 0.0002;
    f.covariance_available = true;
    for (int i = 0; i < 5; ++i) {
      f.std_error[static_cast<std::size_t>(i)] = 1e-4 * f.params[i];
      f.correlation[static_cast<std::size_t>(i)][static_cast<std::size_t>(i)] = 1.0;
    }
    traction::calib::CurveResult cr;
    cr.label = d.label;
    cr.fit = cr.shape = cr.one_exponential = cr.shape_one_exponential = f;
    r.curves.push_back(cr);
  }
  const traction::calib::CalibrationOptions o;
  for (auto _ : state) benchmark::DoNotOptimize(traction::calib::detail::find_crossings(set, o, r, state.range(0) != 0));
}
BENCHMARK(CalibScaleCrossings)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Stage 1 of one curve of N points (every 10^5/N-th of the first curve above): from
// curve_polish.cc's kNormalEquationPoints on, the polish and the covariance run on the
// normal equations, below it on the dense Jacobian.
void CalibScaleStage1Points(benchmark::State& state) {
  static const auto set = traction::calib::parse_curves_csv(scale_text(), "scale.csv");
  const auto& c = set.curves.front();
  const auto step = c.slip.size() / static_cast<std::size_t>(state.range(0));
  std::vector<double> s, y;
  for (std::size_t j = 0; j < c.slip.size(); j += step) s.push_back(c.slip[j]), y.push_back(c.kappa_prime[j]);
  int iterations = 0;
  for (auto _ : state) iterations = traction::fit::fit_curve(s, y).iterations;
  state.counters["polish_iterations"] = iterations;
}
BENCHMARK(CalibScaleStage1Points)->RangeMultiplier(2)->Range(512, 8192)->Unit(benchmark::kMillisecond);

}  // namespace
