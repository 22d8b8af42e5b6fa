// The thread pool of the independent fits (--jobs): every index runs exactly once, a
// body's exception reaches the caller, and a calibration on it is the same bits as on
// one thread, on realistic curve sets of the corpus (every source model, noisy,
// rounded, irregular, crowded neighbours) with and without random starts.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "curve_corpus.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/thread_pool.hpp"
#include "../test_size.hpp"

namespace {

using namespace traction;

TEST(ThreadPool, RunsEveryIndexExactlyOnceForAnyThreadCount) {
  for (int threads : {1, 2, 3, 8}) {
    fit::ThreadPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (std::size_t count : {0u, 1u, 2u, 7u, 1000u}) {
      std::vector<std::atomic<int>> runs(count);
      pool.run(count, [&](std::size_t i) { ++runs[i]; });
      for (std::size_t i = 0; i < count; ++i) ASSERT_EQ(runs[i].load(), 1) << threads << " threads, index " << i << " of " << count;
    }
  }
}

TEST(ThreadPool, NestedRunsRunSeriallyAndCompleteEveryIndex) {
  fit::ThreadPool pool(3);
  std::vector<std::atomic<int>> runs(10 * 10);
  pool.run(10, [&](std::size_t i) { pool.run(10, [&](std::size_t j) { ++runs[10 * i + j]; }); });
  for (std::size_t k = 0; k < runs.size(); ++k) ASSERT_EQ(runs[k].load(), 1) << k;
}

TEST(ThreadPool, RethrowsTheLowestIndexsException) {
  for (int threads : {1, 3}) {
    fit::ThreadPool pool(threads);
    try {
      pool.run(50, [](std::size_t i) {
        if (i == 17 || i == 41) throw std::runtime_error("index " + std::to_string(i));
      });
      ADD_FAILURE() << "no exception with " << threads << " threads";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "index 17") << threads << " threads";
    }
    std::atomic<int> after{0};
    pool.run(20, [&](std::size_t) { ++after; });  // usable after a throw
    EXPECT_EQ(after.load(), 20);
  }
}

// The header and the whole report (every fit's parameters, covariances, attempts) of a
// calibration, or its refusal.
std::string outcome(const calib::CurveSet& set, calib::CalibrationOptions o, fit::ThreadPool* pool) {
  o.fit.pool = pool;
  try {
    const calib::CalibrationResult r = calib::calibrate(set, o);
    return (r.ok ? calib::generate_header(r) : std::string("refused\n")) + calib::calibration_report(r).dump(1);
  } catch (const std::exception& e) {
    return std::string("error: ") + e.what();
  }
}

TEST(ThreadPool, CalibrationIsTheSameBitsOnAnyNumberOfThreads) {
  constexpr std::uint64_t kSeed = 20261222;
  fit::ThreadPool two(2), three(3);
  int calibrated = 0;
  const int sets = test::test_size(8, 3);
  for (int i = 0; i < sets; ++i) {
    const corpus::GeneratedSet g = corpus::generate_set(kSeed, i);
    for (int random_starts : {0, 3}) {
      calib::CalibrationOptions o;
      o.fit.random_starts = random_starts;
      const std::string one = outcome(g.set, o, nullptr);
      calibrated += one.find("kSubparameters") != std::string::npos;
      EXPECT_EQ(one, outcome(g.set, o, &two)) << g.describe() << ", " << random_starts << " random starts, 2 threads";
      EXPECT_EQ(one, outcome(g.set, o, &three)) << g.describe() << ", " << random_starts << " random starts, 3 threads";
    }
  }
  EXPECT_GE(calibrated, sets) << "too few of the sets calibrate to compare headers";
}

}  // namespace
