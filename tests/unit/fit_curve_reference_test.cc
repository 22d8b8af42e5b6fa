// Stage 1 on realistic curves: fit_curve's
// final cost against the dense multi-start reference of tests/corpus/reference_fit.hpp,
// which shares no code with fit_curve. 200 single curves from the corpus (all five
// source models, every degradation), both curve models. Run alone with
//   ./build/tests/traction_tests --gtest_filter='FitCurveReference.*'

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "traction_source_paths.hpp"
#include "curve_corpus.hpp"
#include "reference_fit.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/fit/curve_fit.hpp"
#include "traction/fit/thread_pool.hpp"
#include "../test_size.hpp"

namespace {

using namespace traction;

constexpr std::uint64_t kCorpusSeed = 20261216;
// The first kSmallCurves with TRACTION_TEST_SIZE=small (the sanitizer run), every check kept.
constexpr int kCurves = 200;
constexpr int kSmallCurves = 25;
constexpr double kRelative = 1e-6;
// Exact fits end at a cost set by rounding, not by the optimum: a cost of 1e-12 on 12..40
// points is an RMS residual below 4e-7, a hundred times below the coarsest degradation
// (4 decimals: 3e-5 RMS) and below what the reference's pattern search resolves at such a
// cost. Only there does the floor decide.
constexpr double kAbsolute = 1e-12;

// `tolerated`: curves that may end above kRelative, but never above kHardRelative. The
// linear model has flat valleys (a falling d s against a slow exponential acting as a
// rising line) where the polish stops up to 1.5e-4 above the optimum on 2 of the 200.
constexpr double kHardRelative = 1e-3;

void compare_with_reference(runtime::CurveModel model, int tolerated) {
  fit::CurveFitOptions options;
  options.model = model;
  const corpus::ReferenceOptions ref_options = corpus::ReferenceOptions::of(options);
  int worse = 0, beaten = 0, far = 0;
  std::string report;
  const int curves = test::test_size(kCurves, kSmallCurves);
  for (int i = 0; i < curves; ++i) {
    const corpus::GeneratedCurve c = corpus::generate_curve(kCorpusSeed, i);
    const fit::CurveFitSummary fit = fit::fit_curve(c.slip, c.kappa_prime, {}, options);
    const corpus::ReferenceFit ref = corpus::reference_fit(c.slip, c.kappa_prime, ref_options);
    const double allowed = ref.cost * (1.0 + kRelative) + kAbsolute;
    const bool too_high = !(fit.final_cost <= allowed);
    // The other way round: the reference itself is not at the optimum.
    const bool ref_high = ref.cost > fit.final_cost * (1.0 + kRelative) + kAbsolute;
    worse += too_high;
    far += !(fit.final_cost <= ref.cost * (1.0 + kHardRelative) + kAbsolute);
    beaten += ref_high;
    if (too_high || ref_high) {
      char line[512];
      std::snprintf(line, sizeof line, "  %s #%d %-56s fit %.9e (%s, nrmse %.3f%%) ref %.9e (nrmse %.3f%%) rel %+.2e\n",
                    too_high ? "FIT-WORSE" : "REF-WORSE", i, c.truth.describe().c_str(), fit.final_cost,
                    fit::to_string(fit.termination), 100 * fit.nrmse, ref.cost, 100 * ref.nrmse,
                    (fit.final_cost - ref.cost) / ref.cost);
      report += line;
      report += "      " + c.describe() + "\n";
    }
  }
  std::printf("%s: fit_curve above the reference on %d of %d curves, reference above fit_curve on %d\n%s",
              runtime::model_name(model), worse, curves, beaten, report.c_str());
  testing::Test::RecordProperty("fit_worse", worse);
  testing::Test::RecordProperty("reference_worse", beaten);
  EXPECT_LE(worse, tolerated) << "fit_curve's final cost exceeds the dense multi-start optimum by more than "
                               << kRelative << " relative (+" << kAbsolute << ") on " << worse << " curves";
  EXPECT_EQ(far, 0) << "fit_curve's final cost exceeds the dense multi-start optimum by more than " << kHardRelative
                    << " relative on " << far << " curves";
  EXPECT_EQ(beaten, 0) << "the reference is not at the optimum on " << beaten << " curves";
}

TEST(FitCurveReference, TwoExponentialFinalCostWithinOneMillionthOfDenseMultiStart) {
  compare_with_reference(runtime::CurveModel::kTwoExponential, 0);
}

TEST(FitCurveReference, LinearModelFinalCostWithinOneMillionthOfDenseMultiStart) {
  compare_with_reference(runtime::CurveModel::kTwoExponentialLinear, 2);
}

// The shipped curves are exact (data/soils.csv: the Brixius curves, no noise; the linear
// model holds them, the paper's model does not), so with the linear model a start's
// polish ends at the rounding level of the data, and such a fit replaces every fit
// before it among the starts: those are then not polished, in batches of the pool's
// threads from the last start backwards. The fit must still end at the rounding level
// and agree with the dense reference, and be the same bits whatever the batches.
TEST(FitCurveReference, ExactCurvesEndAtTheRoundingLevelTheSameOnAnyNumberOfThreads) {
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  ASSERT_EQ(set.curves.size(), 7u);
  fit::ThreadPool two(2), three(3);
  for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
    for (const calib::ReferenceCurve& c : set.curves) {
      fit::CurveFitOptions options;
      options.model = model;
      const fit::CurveFitSummary one = fit::fit_curve(c.slip, c.kappa_prime, c.weight, options);
      const corpus::ReferenceFit ref =
          corpus::reference_fit(c.slip, c.kappa_prime, corpus::ReferenceOptions::of(options));
      EXPECT_TRUE(one.usable()) << c.label << ": " << one.message;
      // An rms residual of 1e-10 of kappa' on these 50 points: rounding, not a fit.
      if (model == runtime::CurveModel::kTwoExponentialLinear) {
        EXPECT_LE(one.final_cost, 1e-19) << c.label;
      }
      EXPECT_LE(one.final_cost, ref.cost * (1.0 + kRelative) + kAbsolute) << c.label << " " << runtime::model_name(model);
      for (fit::ThreadPool* pool : {&two, &three}) {
        options.pool = pool;
        const fit::CurveFitSummary other = fit::fit_curve(c.slip, c.kappa_prime, c.weight, options);
        for (int i = 0; i < runtime::kParamCount; ++i)
          EXPECT_EQ(one.params[i], other.params[i]) << c.label << " " << runtime::kParamNames[i] << ", "
                                                    << pool->threads() << " threads";
        EXPECT_EQ(one.final_cost, other.final_cost) << c.label << ", " << pool->threads() << " threads";
        EXPECT_EQ(one.iterations, other.iterations) << c.label << ", " << pool->threads() << " threads";
        EXPECT_EQ(one.starts, other.starts) << c.label << ", " << pool->threads() << " threads";
      }
    }
  }
}

}  // namespace
