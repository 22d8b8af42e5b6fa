// The calibration's warnings about fits it keeps (calib/src/fit_warnings.hpp): a
// degenerate stage-1 fit and a joint fit at its iteration limit are named; the shipped
// curves, which the model determines, get none.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "traction_source_paths.hpp"
#include "traction/calib/calibration_request.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/curve_fit.hpp"

namespace {

using namespace traction::calib;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kSoils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";

std::string all(const CalibrationResult& r) { return ::testing::PrintToString(r.warnings); }

// With the default options (--model auto, the linear model: a0 and d correlate at 0.9947
// on every curve, each determined) and with the paper's model.
TEST(FitWarnings, TheShippedCurvesGetNone) {
  const CalibrationResult r = run_calibration(read_curves_csv(kSoils), CalibrationRequest{});
  ASSERT_TRUE(r.ok) << r.refusal;
  EXPECT_EQ(r.options.model, traction::runtime::CurveModel::kTwoExponentialLinear);
  EXPECT_TRUE(r.warnings.empty()) << all(r);
  const CalibrationResult paper = calibrate(read_curves_csv(kSoils));
  ASSERT_TRUE(paper.ok) << paper.refusal;
  EXPECT_TRUE(paper.warnings.empty()) << all(paper);
}

TEST(FitWarnings, JointFitAtItsIterationLimitIsAWarning) {
  CalibrationOptions o;
  o.fit.solver.max_iterations = 5;
  const CalibrationResult r = calibrate(read_curves_csv(kSoils), o);
  ASSERT_TRUE(r.ok) << r.refusal;
  ASSERT_EQ(r.joint.termination, traction::fit::Termination::kNoConvergence);
  EXPECT_THAT(all(r), HasSubstr("the joint fit stopped at the iteration limit (5 iterations"));
}

// One-exponential Wismer-Luth soils, kappa' = 0.75 (1 - e^{-0.3 Cn s}), 26 slips, noise
// sd 0.003, 3 decimals: the two-exponential fits of some curves take a second term the
// points do not determine.
TEST(FitWarnings, DegenerateCurveFitsAreNamed) {
  std::mt19937 rng(7);
  std::normal_distribution<double> e(0.0, 0.003);
  std::string t = "curve,slip,kappa_prime\n";
  for (int cn : {10, 15, 20, 30, 45, 60}) {
    for (int j = 0; j < 26; ++j) {
      const double s = 0.5 * j / 25.0;
      const double v = j == 0 ? 0.0 : 0.75 * (1.0 - std::exp(-0.3 * cn * s)) + e(rng);
      char row[96];
      std::snprintf(row, sizeof row, "Cn=%d,%.3f,%.3f\n", cn, s, std::round(v * 1000.0) / 1000.0);
      t += row;
    }
  }
  const CalibrationResult r = calibrate(parse_curves_csv(t, "wismer.csv"));
  int degenerate = 0;
  for (const CurveResult& c : r.curves) {
    std::string warning;
    for (const std::string& w : r.warnings)
      if (w.find("curve '" + c.label + "' (line " + std::to_string(c.first_line) + "): the fit is degenerate") !=
          std::string::npos)
        warning = w;
    const bool named = !warning.empty();
    // The independent judgement: no covariance, an SE above 100 %, or an amplitude whose
    // interval q -+ t SE contains 0.
    bool undetermined = !c.fit.covariance_available;
    for (int i = 0; i < traction::runtime::kParamCount; ++i) {
      const auto& se = c.fit.std_error[static_cast<std::size_t>(i)];
      if (!se) continue;
      const double quantile = traction::fit::student_t_quantile(0.975, c.fit.dof);
      const bool amplitude = i == 1 || i == 3 || i == 5;
      const bool bad = *se > std::fabs(c.fit.params[i]) || (amplitude && quantile * *se >= std::fabs(c.fit.params[i]));
      if (bad) {
        EXPECT_THAT(warning, HasSubstr(std::string(traction::runtime::kParamNames[i]) + " = ")) << c.label;
      }
      undetermined = undetermined || bad;
    }
    EXPECT_EQ(named, undetermined) << c.label << ": " << c.fit.full_report();
    degenerate += undetermined ? 1 : 0;
  }
  EXPECT_GE(degenerate, 1) << "no curve is degenerate: the test tests nothing";
}

// A curve with a straight-line part: its two-exponential fit takes the line as a slow
// term whose amplitude runs to its bound, so that a0 is no traction ratio.
TEST(FitWarnings, ACurveLimitThatIsNoTractionRatioIsNamed) {
  std::string t = "curve,slip,kappa_prime\n";
  const auto add = [&](const std::string& label, double c, double b, double slope) {
    for (int j = 0; j < 26; ++j) {
      const double s = 0.5 * j / 25.0;
      char row[96];
      std::snprintf(row, sizeof row, "%s,%.4f,%.6f\n", label.c_str(), s, c * (1.0 - std::exp(-b * s)) + slope * s);
      t += row;
    }
  };
  add("soft", 0.45, 8.0, 0.0);
  add("mid", 0.6, 12.0, 0.0);
  add("firm", 0.7, 30.0, 0.4);
  const CalibrationResult r = calibrate(parse_curves_csv(t, "line.csv"));
  const CurveResult* firm = nullptr;
  for (const CurveResult& c : r.curves)
    if (c.label == "firm") firm = &c;
  ASSERT_NE(firm, nullptr) << r.refusal;
  ASSERT_GT(firm->fit.params.a0, 1.5) << firm->fit.full_report();
  EXPECT_THAT(all(r), HasSubstr("curve 'firm' (line 54): the fit is degenerate"));
  EXPECT_THAT(all(r), HasSubstr("is no traction ratio (above 1.5)"));
}

}  // namespace
