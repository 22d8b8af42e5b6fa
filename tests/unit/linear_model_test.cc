// The curve model with the falling linear term, through the whole chain: fitting,
// calibration, generated header, runtime look-up and set-point.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <regex>

#include "traction_source_paths.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/curve_fit.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"

namespace {

using namespace traction;
using runtime::CurveModel;

const std::string kSoils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";

TEST(LinearModel, FitsABrixiusCurveExactly) {
  // kappa'(s) = A (1 - e^{-7.5 s}) - s / (2 sqrt(B_n)) is the model with one term.
  const double bn = 12.0;
  std::vector<double> s, y;
  for (int j = 0; j < 50; ++j) {
    s.push_back(calib::reference_slip(j, 50));
    y.push_back(calib::brixius_kappa_prime(bn, s.back()));
  }
  fit::CurveFitOptions o;
  o.model = CurveModel::kTwoExponentialLinear;
  const auto sum = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(sum.usable()) << sum.full_report();
  const double A = 0.88 * (1 - std::exp(-0.1 * bn));
  EXPECT_NEAR(sum.params.b0, 7.5, 1e-6);
  EXPECT_NEAR(sum.params.c0, A, 1e-7);
  EXPECT_NEAR(sum.params.a0, A, 1e-7);
  EXPECT_NEAR(sum.params.d, 0.5 / std::sqrt(bn), 1e-7);
  EXPECT_LT(sum.nrmse, 1e-8);
  // The paper's model on the same data leaves d at 0 and is limited by it.
  const auto paper = fit::fit_curve(s, y);
  EXPECT_EQ(paper.params.d, 0.0);
  EXPECT_GT(paper.nrmse, 0.005);
}

// J of the true problem on a dense grid: the independent reference.
double grid_optimum(const runtime::CurveParams<double>& q, double rho_e, double rho_i, double sigma, double s1) {
  double best = -1e300, arg = 0;
  for (int i = 0; i <= 100000; ++i) {
    const double s = s1 * i / 100000;
    const double kp = runtime::kappa_prime(q, s);
    if (!(kp + rho_i > 0)) continue;
    const double kappa = kp - rho_e;
    const double j = sigma * kappa + (1 - sigma) * kappa / (kp + rho_i) * (1 - s);
    if (j > best) best = j, arg = s;
  }
  return arg;
}

TEST(LinearModel, SetpointOnFallingCurvesMatchesDenseGrid) {
  // Curves that peak inside [0, s1], one of which falls below kappa = 0 before s1.
  const runtime::CurveParams<double> curves[] = {
      {0.6, 0.6, 9.0, 0.0, 0.0, 0.4},    // peak near 0.23, kappa stays > 0
      {0.5, 0.5, 12.0, 0.0, 0.0, 0.9},   // steep fall: kappa < 0 before s1 for rho_e = 0.08
      {0.8, 0.5, 14.0, 0.3, 2.0, 0.2},   // two terms and a mild fall
  };
  for (const auto& q : curves)
    for (double rho_e : {0.02, 0.08})
      for (double sigma : {0.0, 0.25, 0.5, 0.75, 1.0}) {
        const auto r = runtime::optimal_setpoint<double>({q, rho_e, 0.04, sigma, 0.5});
        ASSERT_EQ(r.status, runtime::Status::kOk) << sigma;
        EXPECT_NEAR(r.setpoint, grid_optimum(q, rho_e, 0.04, sigma, 0.5), 1e-5)
            << "q.d " << q.d << " rho_e " << rho_e << " sigma " << sigma;
        EXPECT_GE(r.setpoint, r.s0);
        EXPECT_LE(r.setpoint, 0.5);
      }
}

TEST(LinearModel, SigmaOneGivesThePeakOfKappa) {
  const runtime::CurveParams<double> q{0.6, 0.6, 9.0, 0.0, 0.0, 0.4};
  const auto r = runtime::optimal_setpoint<double>({q, 0.05, 0.04, 1.0, 0.5});
  ASSERT_EQ(r.status, runtime::Status::kOk);
  // kappa'_s = c0 b0 e^{-b0 s} - d = 0  =>  s = ln(c0 b0 / d) / b0
  EXPECT_NEAR(r.setpoint, std::log(0.6 * 9.0 / 0.4) / 9.0, 1e-6);
}

// The numbers of a generated header, read back as the compiler would.
runtime::Calibration<double> parse_header(const std::string& h) {
  runtime::Calibration<double> cal{};
  const std::regex row(R"(\{([-0-9.e+]+), ([-0-9.e+]+), ([-0-9.e+]+)\},\s+// (\w+))");
  int i = 0;
  for (auto it = std::sregex_iterator(h.begin(), h.end(), row); it != std::sregex_iterator(); ++it, ++i)
    for (int j = 0; j < 3; ++j) cal.sub[i][j] = std::strtod((*it)[j + 1].str().c_str(), nullptr);
  EXPECT_EQ(i, runtime::kParamCount);
  std::smatch m;
  EXPECT_TRUE(std::regex_search(h, m, std::regex(R"(kCurveCount = (\d+);)")));
  cal.n = std::atoi(m[1].str().c_str());
  EXPECT_TRUE(std::regex_search(h, m, std::regex(R"(kSlipMax = ([0-9.e+-]+);)")));
  cal.s1 = std::strtod(m[1].str().c_str(), nullptr);
  return cal;
}

TEST(LinearModel, EveryMethodAndModelGivesAHeaderTheRuntimeAccepts) {
  const auto set = calib::read_curves_csv(kSoils);
  for (CurveModel model : {CurveModel::kTwoExponential, CurveModel::kTwoExponentialLinear})
    for (calib::Method method : {calib::Method::kPaper, calib::Method::kJoint}) {
      calib::CalibrationOptions o;
      o.model = model;
      o.method = method;
      const auto r = calib::calibrate(set, o);
      const std::string h = calib::generate_header(r);
      EXPECT_THAT(h, ::testing::HasSubstr(std::string("kModel[] = \"") + runtime::model_name(model) + "\""));
      EXPECT_THAT(h, ::testing::HasSubstr(std::string("kMethod[] = \"") + calib::to_string(r.method_used) + "\""));
      const auto cal = parse_header(h);
      for (int i = 0; i < runtime::kParamCount; ++i)
        for (int j = 0; j < 3; ++j) EXPECT_EQ(cal.sub[i][j], r.calibration.sub[i][j]);
      EXPECT_TRUE(runtime::Family<double>::make(cal).ok()) << runtime::model_name(model);
      EXPECT_TRUE(runtime::Family<float>::make(cal.cast<float>()).ok()) << runtime::model_name(model);
    }
}

TEST(LinearModel, FamilyAccuracyOnTheShippedCurves) {
  calib::CalibrationOptions o;
  o.model = CurveModel::kTwoExponentialLinear;
  const auto r = calib::calibrate(calib::read_curves_csv(kSoils), o);
  ASSERT_TRUE(r.ok) << r.refusal;
  // The unconstrained joint fit breaks the look-up's monotonicity here by -1.4e-5; under
  // the conditions it is valid, and the joint method is kept.
  EXPECT_EQ(r.method_used, calib::Method::kJoint);
  for (const auto& c : r.curves) {
    EXPECT_LT(c.fit.nrmse, 1e-6) << c.label;   // the model is exact for Brixius curves
    EXPECT_LT(c.family_nrmse, 0.005) << c.label;
    EXPECT_GT(c.fit.params.d, 0.0) << c.label;
  }
}

TEST(LinearModel, UniquenessCheckRefusesAFamilyBuiltToBreakIt) {
  // The middle curve is a straight falling line: no exponential term, so kappa' is not
  // strictly concave there and the optimum of J need not be unique.
  std::string t = "curve,slip,kappa_prime\n";
  auto add = [&t](const std::string& label, auto f) {
    for (int j = 0; j < 20; ++j) {
      const double s = 0.5 * j / 19.0;
      char row[128];
      std::snprintf(row, sizeof row, "%s,%.17g,%.17g\n", label.c_str(), s, f(s));
      t += row;
    }
  };
  add("low", [](double s) { return 0.3 * (1 - std::exp(-8 * s)) - 0.05 * s; });
  add("line", [](double s) { return 0.8 * s; });
  add("high", [](double s) { return 0.8 * (1 - std::exp(-8 * s)) - 0.05 * s; });
  calib::CalibrationOptions o;
  o.model = CurveModel::kTwoExponentialLinear;
  o.method = calib::Method::kPaper;
  const auto r = calib::calibrate(calib::parse_curves_csv(t, "broken.csv"), o);
  EXPECT_FALSE(r.ok) << "a family without curvature was accepted";
  // The straight line lies below "low" at small slip and above it at s1: no ordered
  // family can follow the three, and the refusal names the pair.
  EXPECT_THAT(r.refusal, ::testing::HasSubstr("cross"));
  EXPECT_THAT(r.refusal, ::testing::HasSubstr("'line'"));
}

}  // namespace
