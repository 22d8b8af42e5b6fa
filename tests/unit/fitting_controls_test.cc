// The fitting controls of the main job: point weights and the
// iteration limit, each checked against an independent reference (the point given
// twice, the solver's own iteration count) and so that the test fails when the control
// is ignored.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "traction_source_paths.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/calibration_request.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/curve_fit.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "true_setpoint.hpp"

namespace {

using namespace traction;
using ::testing::HasSubstr;

// Brixius curve bn with noise of this sd, n points over [0, 0.5].
void noisy_brixius(double bn, int n, unsigned seed, std::vector<double>& s, std::vector<double>& y,
                   double sd = 0.004) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sd);
  s.clear();
  y.clear();
  for (int j = 0; j < n; ++j) {
    s.push_back(calib::reference_slip(j, n));
    y.push_back(calib::brixius_kappa_prime(bn, s.back()) + (sd > 0.0 ? noise(rng) : 0.0));
  }
}

TEST(Weights, PointOfWeightTwoIsThePointTwice) {
  std::vector<double> s, y;
  noisy_brixius(15.0, 30, 7, s, y);
  y[3] += 0.03;  // a point that pulls: its weight must show
  std::vector<double> w(s.size(), 1.0);
  w[3] = 2.0;
  std::vector<double> s2 = s, y2 = y;
  s2.insert(s2.begin() + 3, s[3]);
  y2.insert(y2.begin() + 3, y[3]);
  const fit::CurveFitSummary weighted = fit::fit_curve(s, y, w);
  const fit::CurveFitSummary twice = fit::fit_curve(s2, y2);
  const fit::CurveFitSummary plain = fit::fit_curve(s, y);
  ASSERT_TRUE(weighted.usable() && twice.usable() && plain.usable());
  // The cost is flat to 1e-15 of itself along b0 (50.6) at this optimum, where both fits
  // stop: their parameters agree to 4e-7 of their size, their costs to 2e-15.
  for (int i = 0; i < runtime::kParamCount; ++i)
    EXPECT_NEAR(weighted.params[i], twice.params[i], 1e-6 * (1.0 + std::fabs(twice.params[i])))
        << runtime::kParamNames[i];
  EXPECT_NEAR(weighted.nrmse, twice.nrmse, 1e-9);
  EXPECT_NEAR(weighted.final_cost, twice.final_cost, 1e-9 * twice.final_cost);
  // The weight moved the fit: a test that the weight reached it.
  const double at3 = runtime::kappa_prime(weighted.params, s[3]) - runtime::kappa_prime(plain.params, s[3]);
  EXPECT_GT(at3, 1e-4);
}

std::string weighted_text(const std::vector<std::string>& labels, const std::vector<double>& bn, int n,
                          const std::function<double(std::size_t, int)>& weight) {
  std::ostringstream t;
  t.precision(17);
  t << "curve,slip,kappa_prime,weight\n";
  for (std::size_t c = 0; c < bn.size(); ++c)
    for (int j = 0; j < n; ++j) {
      const double s = calib::reference_slip(j, n);
      t << labels[c] << ',' << s << ',' << calib::brixius_kappa_prime(bn[c], s) << ',' << weight(c, j) << '\n';
    }
  return t.str();
}

TEST(Weights, ReaderScalesThemToMeanOneOverTheFile) {
  const std::string t =
      weighted_text({"a", "b", "c"}, {10, 20, 40}, 10, [](std::size_t c, int) { return c == 0 ? 30.0 : 15.0; });
  const calib::CurveSet set = calib::parse_curves_csv(t, "w.csv");
  double sum = 0.0;
  std::size_t count = 0;
  for (const calib::ReferenceCurve& c : set.curves) {
    ASSERT_EQ(c.weight.size(), c.slip.size());
    for (double w : c.weight) sum += w, ++count;
  }
  EXPECT_NEAR(sum / static_cast<double>(count), 1.0, 1e-15);
  // Relative weights between curves are kept: the joint fit weighs the curves.
  EXPECT_NEAR(set.curve("a").weight[0] / set.curve("b").weight[0], 2.0, 1e-15);
  // Without the column, no weights.
  EXPECT_TRUE(calib::parse_curves_csv(calib::brixius_reference_csv({10, 20, 40}, 10), "u.csv").curves[0].weight.empty());
}

TEST(Weights, BadWeightsNameFileLineAndProblem) {
  auto refused = [](const std::string& text) {
    try {
      calib::parse_curves_csv(text, "w.csv");
    } catch (const io::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  auto with = [](std::size_t bad_c, int bad_j, const std::string& cell) {
    std::string t = weighted_text({"a", "b", "c"}, {10, 20, 40}, 10, [](std::size_t, int) { return 1.0; });
    // Row (bad_c, bad_j) is line 2 + 10 bad_c + bad_j; its weight is the last cell.
    std::istringstream in(t);
    std::string line, out;
    for (int l = 1; std::getline(in, line); ++l) {
      if (l == 2 + 10 * static_cast<int>(bad_c) + bad_j) line = line.substr(0, line.rfind(',') + 1) + cell;
      out += line + '\n';
    }
    return out;
  };
  EXPECT_THAT(refused(with(1, 2, "0")), HasSubstr("w.csv:14: weight 0 is not positive"));
  EXPECT_THAT(refused(with(0, 0, "-1")), HasSubstr("w.csv:2: weight -1 is not positive"));
  EXPECT_THAT(refused(with(2, 9, "nan")), HasSubstr("w.csv:31: 'nan' in column 'weight' is not a finite number"));
  EXPECT_THAT(refused(with(0, 4, "")), HasSubstr("w.csv:6: empty cell in column 'weight'"));
  EXPECT_THAT(refused(with(0, 1, "1e7")), HasSubstr("w.csv: weights range from 1 to 10000000"));
  EXPECT_THAT(refused("curve,slip,weight\na,0,1\n"), HasSubstr("w.csv:1: header has no column 'kappa_prime'"));
}

TEST(Weights, AppendingAFittedCurveToAWeightedFileIsRefused) {
  const std::string path = ::testing::TempDir() + "/weighted_append.csv";
  std::remove(path.c_str());
  {
    std::ofstream f(path);
    f << weighted_text({"a", "b", "c"}, {10, 20, 40}, 10, [](std::size_t, int) { return 1.0; });
  }
  const std::vector<double> s{0.0, 0.1, 0.2}, y{0.0, 0.2, 0.3};
  try {
    io::OutputSet out;
    calib::append_reference_curve(path, "d", s, y, io::Staging(out));
    FAIL() << "appended";
  } catch (const io::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("has a weight column"));
  }
  std::remove(path.c_str());
}

// The whole method: a weight of 2 on one point of one curve is the same family as the
// point given twice, in the paper method and the joint method.
TEST(Weights, WholeCalibrationSeesAPointOfWeightTwoAsThePointTwice) {
  const std::vector<double> bn{8, 14, 25, 45, 80};
  calib::CurveSet weighted, twice;
  weighted.file = twice.file = "w.csv";
  for (std::size_t c = 0; c < bn.size(); ++c) {
    calib::ReferenceCurve r;
    r.label = "Bn=" + std::to_string(static_cast<int>(bn[c]));
    noisy_brixius(bn[c], 25, 0, r.slip, r.kappa_prime, 0.0);
    calib::ReferenceCurve d = r;
    r.weight.assign(r.slip.size(), 1.0);
    if (c == 2) {
      r.kappa_prime[6] += 0.02;
      d.kappa_prime[6] += 0.02;
      r.weight[6] = 2.0;
      d.slip.insert(d.slip.begin() + 6, d.slip[6]);
      d.kappa_prime.insert(d.kappa_prime.begin() + 6, d.kappa_prime[6]);
    }
    weighted.curves.push_back(r);
    twice.curves.push_back(d);
  }
  for (calib::Method m : {calib::Method::kPaper, calib::Method::kJoint}) {
    calib::CalibrationOptions o;
    o.method = m;
    const calib::CalibrationResult a = calib::calibrate(weighted, o);
    const calib::CalibrationResult b = calib::calibrate(twice, o);
    ASSERT_TRUE(a.ok && b.ok) << a.refusal << b.refusal;
    EXPECT_EQ(a.options.method, b.options.method);
    for (int i = 0; i < runtime::kParamCount; ++i)
      for (int j = 0; j < runtime::kSubparamsPerParam; ++j)
        EXPECT_NEAR(a.calibration.sub[i][j], b.calibration.sub[i][j], 1e-6 * (1.0 + std::fabs(b.calibration.sub[i][j])))
            << calib::to_string(m) << " " << runtime::kParamNames[i] << j;
    for (std::size_t c = 0; c < a.curves.size(); ++c)
      EXPECT_NEAR(a.curves[c].family_nrmse, b.curves[c].family_nrmse, 1e-7) << a.curves[c].label;
  }
}

// --max-iterations reaches every Levenberg-Marquardt solve: the polish alone (no start
// search) from the default start needs more than 2 steps, and stops at 2 when told.
TEST(IterationLimit, ReachesTheCurveFits) {
  std::vector<double> s, y;
  noisy_brixius(20.0, 40, 3, s, y);
  fit::CurveFitOptions o;
  o.global_search = false;
  const fit::CurveFitSummary free = fit::fit_curve(s, y, {}, o);
  o.solver.max_iterations = 2;
  const fit::CurveFitSummary limited = fit::fit_curve(s, y, {}, o);
  EXPECT_GT(free.iterations, 2);
  EXPECT_EQ(limited.iterations, 2);
  EXPECT_EQ(limited.termination, fit::Termination::kNoConvergence) << limited.message;
}

TEST(IterationLimit, ReachesTheJointFit) {
  const calib::CurveSet set = calib::parse_curves_csv(calib::brixius_reference_csv({8, 15, 30, 60}, 20), "b.csv");
  calib::CalibrationOptions o;
  o.fit.solver.max_iterations = 1;
  const calib::CalibrationResult r = calib::calibrate(set, o);
  ASSERT_FALSE(r.attempts.empty());
  bool saw_joint = false;
  for (const calib::MethodAttempt& a : r.attempts) {
    if (a.method.rfind("joint from", 0) != 0) continue;
    saw_joint = true;
    EXPECT_THAT(a.detail, HasSubstr("in 1 iterations")) << a.method;
  }
  EXPECT_TRUE(saw_joint);
}

}  // namespace

namespace {

// --model auto against what made the data. Brixius's curves (data/soils.csv) are one
// exponential minus a straight line, kappa' = 0.88 (1 - e^(-0.1 B_n))(1 - e^(-7.5 s))
// - 0.5 s / sqrt(B_n): the linear model is the truth there and must win decisively.
TEST(ModelAuto, PicksTheLinearModelOnBrixiusCurves) {
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  calib::CalibrationOptions o;
  o.method = calib::Method::kPaper;
  const calib::CalibrationResult r = calib::calibrate_auto_model(set, o);
  ASSERT_TRUE(r.ok) << r.refusal;
  ASSERT_TRUE(r.has_model_selection);
  EXPECT_EQ(r.model_selection.chosen, runtime::CurveModel::kTwoExponentialLinear) << r.model_selection.reason;
  EXPECT_EQ(r.options.model, runtime::CurveModel::kTwoExponentialLinear);
  EXPECT_GT(r.model_selection.delta_aicc, calib::kDecisiveAicc) << r.model_selection.reason;
  EXPECT_THAT(r.model_selection.reason, HasSubstr("decisive"));
  const calib::ModelScore& paper = r.model_selection.candidates[0];
  const calib::ModelScore& linear = r.model_selection.candidates[1];
  // k: the paper's model holds d at 0 (one row fewer), 3 per row, no fitted indices.
  EXPECT_EQ(linear.parameters - paper.parameters, runtime::kSubparamsPerParam);
  EXPECT_EQ(paper.points, 7 * 50);
  // The criteria recomputed from their definitions.
  const double n = paper.points, k = paper.parameters;
  EXPECT_NEAR(paper.aicc, n * std::log(paper.rss / n) + 2 * k + 2 * k * (k + 1) / (n - k - 1), 1e-9);
  EXPECT_NEAR(paper.bic, n * std::log(paper.rss / n) + k * std::log(n), 1e-9);
  // The missed shape shows in the residuals: far fewer runs of one sign than chance.
  EXPECT_LT(paper.runs, 0.5 * paper.expected_runs);
  EXPECT_LT(linear.rss, paper.rss);
}

// The worst |set-point - true optimum| in slip points of `cal` on Brixius soils it never
// saw inside its range (7 < B_n < 80), looked up from one true operating point at slips
// 5..40 %, sigma 0..0.75, against the dense-grid optimum of the true curve.
double worst_held_out_setpoint_error(const runtime::Calibration<double>& cal) {
  const runtime::Family<double> family = runtime::Family<double>::make(cal);
  double worst = 0.0;
  for (double bn : {8.0, 12.0, 17.0, 25.0, 35.0, 55.0, 70.0}) {
    const double rho_e = calib::brixius_rho_e(bn);
    for (double sigma : {0.0, 0.25, 0.5, 0.75}) {
      const double truth = corpus::dense_grid_setpoint([bn](double s) { return calib::brixius_kappa_prime(bn, s); },
                                                       rho_e, calib::kBrixiusRhoI, sigma, runtime::kSlipMax);
      for (int p = 0; p <= 14; ++p) {
        const double s = 0.05 + 0.025 * p;
        const auto look = runtime::lookup_curve(family, runtime::OperatingPoint<double>{s, calib::brixius_net_traction(bn, s), rho_e});
        EXPECT_TRUE(look.upd_con()) << "B_n " << bn << " at slip " << s;
        if (!look.upd_con()) continue;
        const auto r = runtime::optimal_setpoint<double>({look.params, rho_e, calib::kBrixiusRhoI, sigma, runtime::kSlipMax});
        EXPECT_EQ(r.status, runtime::Status::kOk);
        worst = std::max(worst, 100.0 * std::fabs(r.setpoint - truth));
      }
    }
  }
  return worst;
}

// The tool's default (`calibrate --curves data/soils.csv`, CalibrationRequest{}) is
// --model auto; on Brixius's curves it keeps the linear model, whose set-points on
// held-out soils are within 0.117 points of the truth (bench/setpoint_accuracy), where
// the paper's model, asked for by name, misses by 1.89.
TEST(ModelAuto, IsTheDefaultAndGivesHeldOutSetpointsWithinPoint13) {
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  const calib::CalibrationRequest defaults;
  EXPECT_EQ(defaults.model, "auto");
  const calib::CalibrationResult r = calib::run_calibration(set, defaults);
  ASSERT_TRUE(r.ok) << r.refusal;
  ASSERT_TRUE(r.has_model_selection);
  EXPECT_EQ(r.options.model, runtime::CurveModel::kTwoExponentialLinear) << r.model_selection.reason;
  EXPECT_NEAR(r.model_selection.delta_aicc, 1960.87, 0.01) << r.model_selection.reason;
  const double worst = worst_held_out_setpoint_error(r.calibration);
  EXPECT_LT(worst, 0.13);
  EXPECT_GT(worst, 0.10);  // the figure docs/accuracy.md quotes (0.117)

  calib::CalibrationRequest paper = defaults;
  paper.model = "two_exponential";
  const calib::CalibrationResult p = calib::run_calibration(set, paper);
  ASSERT_TRUE(p.ok) << p.refusal;
  EXPECT_FALSE(p.has_model_selection);
  EXPECT_EQ(p.options.model, runtime::CurveModel::kTwoExponential);
  EXPECT_NEAR(worst_held_out_setpoint_error(p.calibration), 1.89, 0.01);
}

// Wismer-Luth curves, kappa' = 0.75 (1 - e^(-0.3 C_n s)), with measurement noise: one
// exponential, which the paper's model holds; the linear term only fits the noise.
TEST(ModelAuto, PicksThePapersModelOnWismerLuthCurves) {
  std::mt19937_64 rng(20261216);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::ostringstream t;
  t.precision(17);
  t << "curve,slip,kappa_prime\n";
  for (double cn : {6.0, 10.0, 16.0, 25.0, 40.0, 60.0})
    for (int j = 0; j < 30; ++j) {
      const double s = calib::reference_slip(j, 30);
      t << "Cn=" << cn << ',' << s << ',' << 0.75 * (1.0 - std::exp(-0.3 * cn * s)) + (j ? noise(rng) : 0.0) << '\n';
    }
  const calib::CurveSet set = calib::parse_curves_csv(t.str(), "wismer_luth.csv");
  const calib::CalibrationResult r = calib::calibrate_auto_model(set, {});
  ASSERT_TRUE(r.ok) << r.refusal;
  EXPECT_EQ(r.model_selection.chosen, runtime::CurveModel::kTwoExponential) << r.model_selection.reason;
  EXPECT_EQ(r.options.model, runtime::CurveModel::kTwoExponential);
}

}  // namespace

namespace {

// Two exponentials with noise: a one-exponential fit is a compromise with an interior
// optimum, the case an independent reference can check.
void two_exponential_points(std::vector<double>& s, std::vector<double>& y) {
  const fit::Params truth{0.85, 0.55, 18.0, 0.3, 2.5, 0.0};
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.002);
  s.clear();
  y.clear();
  for (int j = 0; j < 40; ++j) {
    s.push_back(calib::reference_slip(j, 40));
    y.push_back(runtime::kappa_prime(truth, s.back()) + noise(rng));
  }
}

// The one-exponential fit (c1 = b1 = 0 fixed) against a dense grid over b0 with a0, c0
// solved by linear least squares at each b0 (2x2 normal equations): the reference
// shares nothing with fit_curve but the model.
TEST(FixedParameters, OneExponentialFitMatchesADenseGridOverTheRate) {
  std::vector<double> s, y;
  two_exponential_points(s, y);
  double best = std::numeric_limits<double>::infinity(), best_b = 0.0, best_a = 0.0, best_c = 0.0;
  for (int g = 0; g <= 40000; ++g) {
    const double b = std::exp(std::log(0.5) + (std::log(200.0) - std::log(0.5)) * g / 40000.0);
    // kappa' = a0 - c0 e^(-b s): columns 1 and -e.
    double n = 0, se = 0, see = 0, sy = 0, sey = 0;
    for (std::size_t j = 0; j < s.size(); ++j) {
      const double e = std::exp(-b * s[j]);
      n += 1, se += e, see += e * e, sy += y[j], sey += e * y[j];
    }
    const double det = n * see - se * se;
    const double a0 = (see * sy - se * sey) / det, c0 = (se * sy - n * sey) / det;
    double sse = 0.0;
    for (std::size_t j = 0; j < s.size(); ++j) {
      const double r = y[j] - (a0 - c0 * std::exp(-b * s[j]));
      sse += r * r;
    }
    if (sse < best) best = sse, best_b = b, best_a = a0, best_c = c0;
  }
  fit::CurveFitOptions o;
  o.fixed[runtime::kC1] = 0.0;
  o.fixed[runtime::kB1] = 0.0;
  const fit::CurveFitSummary f = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(f.usable()) << f.message;
  EXPECT_EQ(f.params.c1, 0.0);
  EXPECT_EQ(f.params.b1, 0.0);
  EXPECT_NEAR(f.params.b0, best_b, 2e-4 * best_b);  // the grid's step is 1.5e-4 relative
  EXPECT_NEAR(f.params.a0, best_a, 1e-4);
  EXPECT_NEAR(f.params.c0, best_c, 1e-4);
  EXPECT_LE(2.0 * f.final_cost, best * (1.0 + 1e-9));
  // Fixed: marked, not at a bound, no standard error; the free ones have one.
  EXPECT_TRUE(f.fixed[runtime::kC1] && f.fixed[runtime::kB1]);
  EXPECT_FALSE(f.at_bound[runtime::kC1] || f.at_bound[runtime::kB1]);
  EXPECT_FALSE(f.std_error[runtime::kC1] || f.std_error[runtime::kB1]);
  EXPECT_TRUE(f.std_error[runtime::kB0].has_value());
  // Without the fix the fit is a better two-exponential one: the fix did something.
  EXPECT_LT(fit::fit_curve(s, y).final_cost, 0.5 * f.final_cost);
}

TEST(FixedParameters, ANonZeroValueIsHeldThroughSearchAndPolish) {
  std::vector<double> s, y;
  two_exponential_points(s, y);
  fit::CurveFitOptions o;
  o.fixed[runtime::kB0] = 12.0;
  const fit::CurveFitSummary f = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(f.usable()) << f.message;
  EXPECT_EQ(f.params.b0, 12.0);
  EXPECT_TRUE(f.fixed[runtime::kB0]);
  EXPECT_LE(f.params.b1, 12.0);  // b0 is the faster term
  // d outside the paper's model: at its lower bound 0, not at an upper one, not fixed.
  EXPECT_TRUE(f.at_bound[runtime::kD]);
  EXPECT_FALSE(f.at_upper_bound[runtime::kD] || f.fixed[runtime::kD]);
  fit::CurveFitOptions bad;
  bad.fixed[runtime::kC0] = 6.0;  // above its upper bound 5
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("fixed value of c0"));
}

// A user bound below the free optimum: the fit ends at it and says so.
TEST(Bounds, AnUpperBoundBelowTheFreeOptimumIsReachedAndMarked) {
  std::vector<double> s, y;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 0.002);
  for (int j = 0; j < 40; ++j) {
    s.push_back(calib::reference_slip(j, 40));
    y.push_back(0.7 * (1.0 - std::exp(-30.0 * s.back())) + noise(rng));
  }
  // One exponential, so that noise at the first points is not taken up by a step.
  fit::CurveFitOptions o;
  o.fixed[runtime::kC1] = 0.0;
  o.fixed[runtime::kB1] = 0.0;
  const fit::CurveFitSummary free = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(free.usable());
  EXPECT_NEAR(free.params.b0, 30.0, 3.0);
  EXPECT_FALSE(free.at_bound[runtime::kB0]);
  o.upper[runtime::kB0] = 10.0;
  const fit::CurveFitSummary f = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(f.usable()) << f.message;
  EXPECT_EQ(f.params.b0, 10.0);
  EXPECT_TRUE(f.at_bound[runtime::kB0] && f.at_upper_bound[runtime::kB0]);
  EXPECT_LE(f.params.b1, 10.0);
  EXPECT_FALSE(f.std_error[runtime::kB0]);
  // A lower bound above the free optimum of a0 (0.7): at its lower bound, not upper.
  fit::CurveFitOptions lo = o;
  lo.upper[runtime::kB0] = fit::kDefaultMaxRate;
  lo.lower[runtime::kA0] = 0.75;
  const fit::CurveFitSummary g = fit::fit_curve(s, y, {}, lo);
  ASSERT_TRUE(g.usable()) << g.message;
  EXPECT_NEAR(g.params.a0, 0.75, 1e-12);
  EXPECT_TRUE(g.at_bound[runtime::kA0]);
  EXPECT_FALSE(g.at_upper_bound[runtime::kA0]);
}

TEST(Bounds, InvalidBoundsAreRefusedWithTheReason) {
  std::string why;
  fit::CurveFitOptions o;
  o.lower[runtime::kB0] = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("lower bound of b0"));
  o = {};
  o.upper[runtime::kC1] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("upper bound of c1 must be finite"));
  o = {};
  o.upper[runtime::kA0] = std::numeric_limits<double>::infinity();  // allowed
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.lower[runtime::kB1] = 50.0;
  o.upper[runtime::kB0] = 20.0;  // b1 >= 50 > b0's bound: no ordered pair
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("b1 <= b0"));
}

// The family stages: a fixed parameter is the constant row (v, 0, 0) of the family in
// the paper and the joint method. Brixius's curves have b0 = 7.5 on every soil: fixed
// at 7, the row must be exactly (7, 0, 0) (ignored, the fits would give 7.5).
TEST(FixedParameters, AreConstantRowsOfTheFamily) {
  const calib::CurveSet set = calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  for (calib::Method m : {calib::Method::kPaper, calib::Method::kJoint}) {
    calib::CalibrationOptions o;
    o.method = m;
    o.model = runtime::CurveModel::kTwoExponentialLinear;
    o.fit.fixed[runtime::kB0] = 7.0;
    o.fit.fixed[runtime::kC1] = 0.0;
    o.fit.fixed[runtime::kB1] = 0.0;
    const calib::CalibrationResult r = calib::calibrate(set, o);
    ASSERT_TRUE(r.ok) << r.refusal;
    EXPECT_EQ(r.calibration.sub[runtime::kB0][0], 7.0) << calib::to_string(m);
    EXPECT_EQ(r.calibration.sub[runtime::kB0][1], 0.0);
    EXPECT_EQ(r.calibration.sub[runtime::kB0][2], 0.0);
    for (int i : {runtime::kC1, runtime::kB1})
      for (int j = 0; j < runtime::kSubparamsPerParam; ++j) EXPECT_EQ(r.calibration.sub[i][j], 0.0);
    for (const calib::CurveResult& c : r.curves) EXPECT_EQ(c.fit.params.b0, 7.0) << c.label;
  }
}

}  // namespace

namespace {

// --starts N --seed S: N more polishes from seeded draws; the same seed gives the same
// fit bit for bit, and the extra starts never make the fit worse.
TEST(RandomStarts, AreSeededExtraPolishesThatNeverMakeTheFitWorse) {
  std::vector<double> s, y;
  two_exponential_points(s, y);
  const fit::CurveFitSummary plain = fit::fit_curve(s, y);
  fit::CurveFitOptions o;
  o.random_starts = 8;
  o.seed = 42;
  const fit::CurveFitSummary a = fit::fit_curve(s, y, {}, o);
  const fit::CurveFitSummary b = fit::fit_curve(s, y, {}, o);
  ASSERT_TRUE(plain.usable() && a.usable());
  EXPECT_GE(a.starts, plain.starts + 8);
  for (int i = 0; i < runtime::kParamCount; ++i) EXPECT_EQ(a.params[i], b.params[i]);
  EXPECT_LE(a.final_cost, plain.final_cost * (1.0 + 1e-7));
  o.random_starts = 10001;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
