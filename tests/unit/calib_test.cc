// The calibration pipeline, the reader's errors and the code generator.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <array>
#include <random>
#include <sstream>

#include "traction_source_paths.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/calibration_request.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/io/provenance.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/runtime/generated_calibration.hpp"

namespace {

using namespace traction::calib;
using namespace traction::io;
using ::testing::HasSubstr;

const std::string kSoils = std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv";
const std::string kHeader = std::string(TRACTION_SOURCE_DIR) + "/generated/traction_params.hpp";

// The README's main job, `calibrate --curves data/soils.csv`: the tool's default options.
CalibrationResult main_job() { return run_calibration(read_curves_csv(kSoils), CalibrationRequest{}); }

std::string fmt_row(const std::string& label, double s, double v) {
  std::ostringstream row;
  row.precision(17);
  row << label << ',' << s << ',' << v << '\n';
  return row.str();
}

// A curves file from kappa'(s) functions, 20 points each over [0, 0.5].
template <typename F>
std::string curves_text(const std::vector<std::pair<std::string, F>>& curves) {
  std::string t = "curve,slip,kappa_prime\n";
  for (const auto& [label, f] : curves)
    for (int j = 0; j < 20; ++j) {
      const double s = 0.5 * j / 19.0;
      std::ostringstream row;
      row.precision(17);
      row << label << ',' << s << ',' << f(s) << '\n';
      t += row.str();
    }
  return t;
}

TEST(ReferenceData, ShippedFileIsWhatTheToolPrints) {
  EXPECT_EQ(traction::io::read_input_file(kSoils), brixius_reference_csv({7, 10, 15, 20, 30, 45, 80}, 50))
      << "regenerate with: calibrate reference --bn 7,10,15,20,30,45,80 > data/soils.csv";
}

TEST(ReferenceData, BrixiusClosedForms) {
  // kappa'(0) = 0 exactly, NT(0) = -1/B_n, and NT/GT*(1-s) peaks between ~8 and ~16 % slip.
  for (double bn : {10.0, 80.0}) {
    EXPECT_DOUBLE_EQ(brixius_kappa_prime(bn, 0.0), 0.0);
    EXPECT_DOUBLE_EQ(brixius_net_traction(bn, 0.0), -1.0 / bn);
  }
  auto best_te_slip = [](double bn) {
    double best = 0, arg = 0;
    for (int i = 1; i <= 5000; ++i) {
      const double s = 0.5 * i / 5000;
      const double te = brixius_net_traction(bn, s) / brixius_gross_traction(bn, s) * (1 - s);
      if (te > best) best = te, arg = s;
    }
    return arg;
  };
  EXPECT_NEAR(best_te_slip(10.0), 0.16, 0.02);
  EXPECT_NEAR(best_te_slip(80.0), 0.08, 0.02);
}

TEST(Pipeline, ShippedCurvesGiveTheExpectedFitQualityAndAValidFamily) {
  const CalibrationResult r = calibrate(read_curves_csv(kSoils));
  ASSERT_EQ(r.curves.size(), 7u);
  EXPECT_EQ(r.curves.front().label, "Bn=7");
  EXPECT_EQ(r.curves.back().label, "Bn=80");
  EXPECT_NEAR(r.curves.front().fit.nrmse, 0.014, 0.001);
  EXPECT_NEAR(r.curves.back().fit.nrmse, 0.0014, 0.0002);
  for (const auto& c : r.curves) {
    EXPECT_TRUE(c.fit.at_bound[traction::runtime::kB1]) << c.label;
    // The family is three regressions away from the data: worst at the soft end, where
    // the reference curves crowd least evenly in kappa'50.
    EXPECT_LT(c.family_nrmse, 0.04) << c.label;
    EXPECT_GE(c.family_nrmse, c.fit.nrmse * 0.999) << c.label;
  }
  EXPECT_DOUBLE_EQ(r.curves.front().family_index, 1.0);
  EXPECT_DOUBLE_EQ(r.curves.back().family_index, 25.0);
  EXPECT_EQ(r.calibration.n, 25);
  EXPECT_GT(r.check.min_dkappa_dk, 0.0);
  // c1, b1 sit at their bound on every curve: NRMSE undefined, coefficients exactly 0.
  EXPECT_FALSE(r.stage2[traction::runtime::kC1].nrmse_defined);
  for (int j = 0; j < 3; ++j) EXPECT_EQ(r.calibration.sub[traction::runtime::kC1][j], 0.0);
}

// Closed-form least squares of the Vandermonde system (1, x, x^2) by the normal
// equations and Cramer's rule: an independent reference for the QR solve.
std::array<double, 3> cramer_quadratic(const std::vector<double>& x, const std::vector<double>& y) {
  double S[5] = {}, T[3] = {};
  for (std::size_t j = 0; j < x.size(); ++j) {
    double p = 1;
    for (int m = 0; m < 5; ++m, p *= x[j]) S[m] += p;
    T[0] += y[j], T[1] += x[j] * y[j], T[2] += x[j] * x[j] * y[j];
  }
  const double M[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
  auto det3 = [](const double A[3][3]) {
    return A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
           A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
  };
  std::array<double, 3> out{};
  for (int col = 0; col < 3; ++col) {
    double Mc[3][3];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) Mc[a][b] = b == col ? T[a] : M[a][b];
    out[col] = det3(Mc) / det3(M);
  }
  return out;
}

CalibrationOptions paper_method() {
  CalibrationOptions o;
  o.method = Method::kPaper;
  return o;
}

TEST(Pipeline, BothRegressionStagesAgreeWithDirectLeastSquares) {
  const CalibrationResult r = calibrate(read_curves_csv(kSoils), paper_method());
  std::vector<double> k50, ks;
  for (const auto& c : r.curves) k50.push_back(c.kappa_at_s1);
  for (int k = 1; k <= r.calibration.n; ++k) ks.push_back(k);
  for (int i : {traction::runtime::kA0, traction::runtime::kC0, traction::runtime::kB0}) {
    std::vector<double> q1, q2;
    for (const auto& c : r.curves) q1.push_back(c.fit.params[i]);
    for (const auto& q : r.family_params) q2.push_back(q[i]);
    const auto ref2 = cramer_quadratic(k50, q1);
    const auto ref3 = cramer_quadratic(ks, q2);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(r.stage2[i].coeffs[j], ref2[j], 1e-6 * (1 + std::fabs(ref2[j]))) << i << j;
      EXPECT_NEAR(r.calibration.sub[i][j], ref3[j], 1e-9 * (1 + std::fabs(ref3[j]))) << i << j;
    }
  }
}

TEST(Pipeline, StageThreeCurvesSitBetweenTheOriginals) {
  // 7 reference curves, n = 25: the originals at k = 1, 5, ..., 25, three in each gap.
  const CalibrationResult r = calibrate(read_curves_csv(kSoils), paper_method());
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    EXPECT_DOUBLE_EQ(r.curves[j].family_index, 1.0 + 4.0 * static_cast<double>(j));
    EXPECT_DOUBLE_EQ(r.family_kappa_at_s1[4 * j], r.curves[j].kappa_at_s1);
  }
  for (int k = 1; k < 25; ++k) EXPECT_LT(r.family_kappa_at_s1[k - 1], r.family_kappa_at_s1[k]);
}

// ---- the joint method -------------------------------------------------------------

// Points of the family B at the given indices, 30 points per curve.
CurveSet family_points(const traction::runtime::Calibration<double>& B, const std::vector<double>& ks) {
  std::string t = "curve,slip,kappa_prime\n";
  for (double k : ks)
    for (int j = 0; j < 30; ++j) {
      const double s = 0.5 * j / 29.0;
      t += fmt_row("k" + std::to_string(static_cast<int>(k)), s, traction::runtime::kappa_prime(B.params_at(k), s));
    }
  return parse_curves_csv(t, "family.csv");
}

TEST(JointMethod, RecoversTheSubparametersOfAFamilyItWasGivenPointsOf) {
  traction::runtime::Calibration<double> truth{};
  const double sub[5][3] = {{0.33, 0.021, -1e-4}, {0.34, 0.020, -9e-5}, {10.0, -0.15, 0.0025}, {0, 0, 0}, {0, 0, 0}};
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 3; ++j) truth.sub[i][j] = sub[i][j];
  truth.n = 25;
  truth.s1 = 0.5;
  const auto r = calibrate(family_points(truth, {1, 5, 9, 13, 17, 21, 25}));
  ASSERT_EQ(r.method_used, Method::kJoint);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(r.calibration.sub[i][j], sub[i][j], 1e-6 * (1 + std::fabs(sub[i][j]))) << i << j;
  for (std::size_t j = 0; j < r.curves.size(); ++j) EXPECT_NEAR(r.curves[j].family_index, 1.0 + 4.0 * static_cast<double>(j), 1e-5);
  for (const auto& c : r.curves) EXPECT_LT(c.family_nrmse, 1e-6) << c.label;
}

// Shear-displacement (Janosi-Hanamoto) traction curves: kappa'(s) = mu (1 - K/(s L) (1 - e^{-s L/K})),
// rising and concave like the paper's curves, with K/L and mu from soft to firm soil.
TEST(JointMethod, CutsTheFamilyErrorOnAShearDisplacementFamily) {
  std::string t = "curve,slip,kappa_prime\n";
  const double mu[7] = {0.35, 0.45, 0.55, 0.62, 0.70, 0.78, 0.85};
  const double kl[7] = {0.10, 0.085, 0.07, 0.06, 0.05, 0.04, 0.03};
  for (int c = 0; c < 7; ++c)
    for (int j = 0; j < 50; ++j) {
      const double s = 0.5 * j / 49.0;
      const double v = s == 0.0 ? 0.0 : mu[c] * (1.0 - kl[c] / s * (1.0 - std::exp(-s / kl[c])));
      t += fmt_row("shear" + std::to_string(c), s, v);
    }
  const auto set = parse_curves_csv(t, "shear.csv");
  const auto paper = calibrate(set, paper_method());
  const auto joint = calibrate(set);
  double worst_paper = 0, worst_joint = 0, worst_fit = 0;
  for (std::size_t j = 0; j < joint.curves.size(); ++j) {
    worst_paper = std::max(worst_paper, paper.curves[j].family_nrmse);
    worst_joint = std::max(worst_joint, joint.curves[j].family_nrmse);
    worst_fit = std::max(worst_fit, joint.curves[j].fit.nrmse);
  }
  RecordProperty("worst_family_nrmse_paper", std::to_string(worst_paper));
  RecordProperty("worst_family_nrmse_joint", std::to_string(worst_joint));
  EXPECT_LT(worst_joint, 0.5 * worst_paper) << "paper " << worst_paper << " joint " << worst_joint;
  EXPECT_LT(worst_joint, 2.0 * worst_fit + 1e-4);
}

TEST(JointMethod, BeatsThePaperMethodOnTheShippedCurves) {
  const auto set = read_curves_csv(kSoils);
  const auto paper = calibrate(set, paper_method());
  const auto joint = calibrate(set);
  for (std::size_t j = 0; j < joint.curves.size(); ++j) {
    EXPECT_LE(joint.curves[j].family_nrmse, paper.curves[j].family_nrmse * 1.0001) << joint.curves[j].label;
    EXPECT_LT(joint.curves[j].family_nrmse, joint.curves[j].fit.nrmse * 1.2) << joint.curves[j].label;
  }
}

TEST(Generator, CommittedHeaderIsUpToDate) {
  // The committed header is the README's main job's.
  const std::string fresh = generate_header(main_job());
  EXPECT_TRUE(fresh == traction::io::read_input_file(kHeader))
      << "generated/traction_params.hpp is out of date with data/soils.csv or the generator.\n"
         "Regenerate it from the source tree with:\n"
         "  ./build/cli/calibrate --curves data/soils.csv --report generated/traction_params.report.json -q";
}

// The acceptance test of a family on families built to break one condition each, from
// a valid one-exponential family: c0 b0 + c1 b1 = 0 at k = 1 (c0(1) = 0: that curve is
// the constant a0), and q < 0 inside [1, n]; the valid family passes.
TEST(Acceptance, EachConditionRefusesAFamilyThatBreaksIt) {
  namespace rt = traction::runtime;
  rt::Calibration<double> cal{};
  cal.n = 25;
  cal.s1 = 0.5;
  const double a[3] = {0.30, 0.02, 0.0}, b0[3] = {8.0, 0.1, 0.0};
  for (int j = 0; j < 3; ++j) cal.sub[rt::kA0][j] = a[j], cal.sub[rt::kC0][j] = a[j], cal.sub[rt::kB0][j] = b0[j];
  CalibrationOptions o;
  FamilyCheck check;
  ASSERT_EQ(check_family(cal, o, check), "");
  EXPECT_GT(check.min_slope_term, 0.0);

  auto flat = cal;  // c0(k) = 3e-4 (k - 1)^2: c0 b0 = 0 at k = 1, positive beyond
  flat.sub[rt::kC0][0] = 3e-4, flat.sub[rt::kC0][1] = -6e-4, flat.sub[rt::kC0][2] = 3e-4;
  EXPECT_EQ(rt::Family<double>::make(flat).status(), rt::Status::kFlatCurve);
  EXPECT_THAT(check_family(flat, o, check), HasSubstr("breaks Theorem 1, condition 2"));
  EXPECT_EQ(check.min_slope_term, 0.0);

  auto negative = cal;  // b0(k) dips to -1e-3 at k = 13
  negative.sub[rt::kB0][0] = -1e-3 + 1e-4 * 169.0, negative.sub[rt::kB0][1] = -2e-4 * 13.0, negative.sub[rt::kB0][2] = 1e-4;
  EXPECT_THAT(check_family(negative, o, check), HasSubstr("condition 1 (q >= 0): b0(k) reaches -0.001"));
}

TEST(Generator, CompiledInFamilyIsTheOneThePipelineComputes) {
  const CalibrationResult r = main_job();
  constexpr auto cal = traction::runtime::generated_calibration<double>();
  for (int i = 0; i < traction::runtime::kParamCount; ++i)
    for (int j = 0; j < traction::runtime::kSubparamsPerParam; ++j)
      EXPECT_EQ(cal.sub[i][j], r.calibration.sub[i][j]) << traction::runtime::kParamNames[i] << j;
  EXPECT_EQ(cal.s1, r.calibration.s1);
  EXPECT_EQ(cal.n, r.calibration.n);
  EXPECT_EQ(std::string(traction::generated::kInputSha256), read_curves_csv(kSoils).sha256);
}

TEST(Generator, DeterministicAndSchemaMatchesRuntime) {
  const auto set = read_curves_csv(kSoils);
  EXPECT_EQ(generate_header(calibrate(set)), generate_header(calibrate(set)));
  EXPECT_EQ(kHeaderSchemaVersion, traction::runtime::kGeneratedSchemaVersion);
}

// Every line of a header that is not a '//' comment, and whether a comment line ends in
// a backslash (which would continue it onto the next line).
std::string code_of(const std::string& header, bool& comment_continues) {
  std::string code;
  std::istringstream in(header);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("//", 0) == 0) comment_continues |= !line.empty() && line.back() == '\\';
    else code += line + "\n";
  }
  return code;
}

TEST(Generator, HostileLabelsReachOnlyComments) {
  // Labels the reader accepts (no quotes, backslashes or comment delimiters) but that
  // look like code; they may only ever appear inside // comments.
  const std::vector<std::string> hostile = {"x;}#define kSchemaVersion 9", "a{0.0};{1e9}}; int y", "x #include <cstdlib>",
                                            "?" "?/ trigraph", "soil \xe2\x80\xa8 utf8", "*/x", "x/ /y",
                                            "return 0; } int z", "soil \xc3\xa9 \xe2\x98\x83"};
  auto base = read_curves_csv(kSoils);
  int generated = 0;
  for (const std::string& label : hostile) {
    CurveSet set = base;
    try {
      set.curves[2].label = label;
      set = parse_curves_csv([&] {
        std::string t = "curve,slip,kappa_prime\n";
        for (const auto& c : set.curves)
          for (std::size_t j = 0; j < c.slip.size(); ++j) t += fmt_row("\"" + c.label + "\"", c.slip[j], c.kappa_prime[j]);
        return t;
      }(), "hostile.csv");
    } catch (const InputError&) {
      continue;  // refused at the door: nothing to generate
    }
    CalibrationResult r = calibrate(set);
    const std::string header = generate_header(r);
    for (auto& c : r.curves) c.label = "x";
    r.input_name = "x";
    bool continues = false;
    EXPECT_EQ(code_of(header, continues), code_of(generate_header(r), continues)) << label;
    EXPECT_FALSE(continues) << label;
    ++generated;
  }
  EXPECT_GE(generated, 5);  // most of them pass the reader and reach the generator
}

TEST(Generator, DoubleLiteralsRoundTripExactly) {
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<std::uint64_t> bits;
  int checked = 0;
  while (checked < 20000) {
    const std::uint64_t b = bits(rng);
    double v;
    std::memcpy(&v, &b, sizeof v);
    if (!std::isfinite(v)) continue;
    const std::string lit = cpp_double_literal(v);
    EXPECT_NE(lit.find_first_of(".e"), std::string::npos) << lit;
    EXPECT_EQ(std::strtod(lit.c_str(), nullptr), v) << lit;
    ++checked;
  }
  EXPECT_EQ(cpp_double_literal(0.0), "0.0");
  EXPECT_EQ(cpp_double_literal(25.0), "25.0");
  EXPECT_EQ(cpp_double_literal(-0.0), "-0.0");
  EXPECT_THROW(cpp_double_literal(std::nan("")), std::invalid_argument);
}

TEST(Report, UndefinedFiguresAreNullNotNaN) {
  const auto j = calibration_report(calibrate(read_curves_csv(kSoils)));
  EXPECT_TRUE(j["regression_on_kappa_at_s1_nrmse"]["c1"].is_null());
  EXPECT_TRUE(j["regression_on_kappa_at_s1_nrmse"]["a0"].is_number());
  EXPECT_EQ(j["n_curves"], 25);
  EXPECT_EQ(j["subparameters"]["b0"].size(), 3u);
  EXPECT_EQ(j["curves"].size(), 7u);
  // nlohmann writes a NaN or an infinity as null, so the dump cannot show one: walk the
  // document itself. Every number is finite, and a null stands only where the report
  // says a figure is undefined: a regression of a parameter constant over the family,
  // or the standard error of a parameter at its bound.
  std::vector<std::string> nulls;
  std::function<void(const nlohmann::json&, const std::string&)> walk = [&](const nlohmann::json& v,
                                                                            const std::string& path) {
    if (v.is_number_float()) {
      EXPECT_TRUE(std::isfinite(v.get<double>())) << path;
    }
    if (v.is_null()) nulls.push_back(path);
    if (v.is_object())
      for (const auto& [key, child] : v.items()) walk(child, path + "/" + key);
    if (v.is_array())
      for (std::size_t i = 0; i < v.size(); ++i) walk(v[i], path + "/" + std::to_string(i));
  };
  walk(j, "");
  for (const std::string& path : nulls) {
    const bool constant_row = path.find("_nrmse/c1") != std::string::npos ||
                              path.find("_nrmse/b1") != std::string::npos ||
                              path.find("_nrmse/d") != std::string::npos;
    bool at_bound = false;
    for (std::size_t c = 0; c < j["curves"].size(); ++c)
      for (const char* p : traction::runtime::kParamNames)
        for (const char* q : traction::runtime::kParamNames) {
          const std::string curve = "/curves/" + std::to_string(c);
          const bool bound = j["curves"][c]["at_bound"][p].get<bool>();
          if (path == curve + "/std_error/" + p || path == curve + "/ci95/" + p) at_bound = bound;
          // covariance/p/q is undefined when either parameter is at its bound
          if (path == curve + "/covariance/" + p + "/" + q)
            at_bound = bound || j["curves"][c]["at_bound"][q].get<bool>();
        }
    // The subparameter covariance of a held subparameter (a row zero on every curve).
    const nlohmann::json& sc = j["subparameter_covariance"];
    for (std::size_t a = 0; a < sc["variables"].size(); ++a)
      for (std::size_t b = 0; b < sc["variables"].size(); ++b) {
        auto held = [&](std::size_t v) {
          return std::find(sc["held"].begin(), sc["held"].end(), sc["variables"][v]) != sc["held"].end();
        };
        if (path == "/subparameter_covariance/matrix/" + std::to_string(a) + "/" + std::to_string(b))
          at_bound = held(a) || held(b);
      }
    EXPECT_TRUE(constant_row || at_bound) << "unexpected null at " << path;
  }
  EXPECT_FALSE(nulls.empty());
}

TEST(Pipeline, CurveTheModelCannotFollowIsReported) {
  // Very low mobility numbers: the falling term 0.5 s / sqrt(B_n) dominates.
  const auto r = calibrate(parse_curves_csv(brixius_reference_csv({4, 5, 6}, 50), "soft.csv"));
  ASSERT_TRUE(r.curves.front().poor_fit) << r.curves.front().fit.nrmse;
  EXPECT_THAT(::testing::PrintToString(r.warnings), HasSubstr("Bn=4"));
}

TEST(Pipeline, CrossingCurvesAreRefusedWithTheReason) {
  using F = std::function<double(double)>;
  // "fast" rises early but ends lowest: kappa'(s; q(k)) cannot increase with k at low slip.
  const auto text = curves_text<F>({{"fast", [](double s) { return 0.5 * (1 - std::exp(-30 * s)); }},
                                    {"slow", [](double s) { return 0.949 * (1 - std::exp(-2 * s)); }},
                                    {"mid", [](double s) { return 0.75 * (1 - std::exp(-6 * s)); }}});
  const CalibrationResult r = calibrate(parse_curves_csv(text, "crossing.csv"));
  EXPECT_FALSE(r.ok) << "a crossing family was accepted";
  EXPECT_THAT(r.refusal, HasSubstr("cross"));
  EXPECT_THAT(r.refusal, HasSubstr("'fast'"));
  EXPECT_FALSE(r.curves.empty()) << "a refused run keeps its per-curve fits for the report";
}

TEST(Pipeline, FitStoppedAtTheIterationLimitIsAWarningNamingTheCurve) {
  CalibrationOptions o;
  o.fit.solver.max_iterations = 1;
  o.fit.global_search = false;
  const CalibrationResult r = calibrate(read_curves_csv(kSoils), o);
  EXPECT_THAT(::testing::PrintToString(r.warnings), HasSubstr("iteration limit"));
  EXPECT_THAT(::testing::PrintToString(r.warnings), HasSubstr("'Bn=7' (line "));
}

TEST(Pipeline, OneCurveUnderTwoLabelsIsRefusedNamingBoth) {
  using F = std::function<double(double)>;
  auto c = [](double s) { return 0.6 * (1 - std::exp(-8 * s)); };
  auto near = [](double s) { return 0.6 * (1 - std::exp(-8 * s)) + 1e-6; };
  for (const F& copy : {F(c), F(near)}) {
    const auto text = curves_text<F>({{"a", c}, {"b", copy}, {"z", [](double s) { return 0.8 * (1 - std::exp(-8 * s)); }}});
    const CalibrationResult r = calibrate(parse_curves_csv(text, "dup.csv"));
    EXPECT_FALSE(r.ok);
    EXPECT_THAT(r.refusal, HasSubstr("hold the same curve"));
    EXPECT_THAT(r.refusal, HasSubstr("'a'"));
    EXPECT_THAT(r.refusal, HasSubstr("'b'"));
  }
}

// ---- reader errors: file, line and problem ----------------------------------------

struct BadCase {
  const char* name;
  std::string text;
  const char* expected;  // substring of the message, which starts with "bad.csv:LINE: "
};

// Test listings show the case's name, not its bytes.
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadCurvesInput : public ::testing::TestWithParam<BadCase> {};

std::string good_rows(const std::string& label, int n, int first = 0) {
  std::string t;
  for (int j = first; j < first + n; ++j) t += label + "," + std::to_string(0.05 * j) + "," + std::to_string(0.5 * (1 - std::exp(-0.4 * j))) + "\n";
  return t;
}

TEST_P(BadCurvesInput, NamesFileLineAndProblem) {
  const BadCase& c = GetParam();
  try {
    parse_curves_csv(c.text, "bad.csv");
    FAIL() << "accepted: " << c.name;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(c.expected)) << c.name;
    EXPECT_THAT(e.what(), ::testing::StartsWith("bad.csv:"));
  }
}

const std::string kHead = "curve,slip,kappa_prime\n";
INSTANTIATE_TEST_SUITE_P(
    Reader, BadCurvesInput,
    ::testing::Values(
        BadCase{"empty", "", "bad.csv: the file is empty"},
        BadCase{"comments only", "# nothing\n", "expected the header row"},
        BadCase{"no header", "a,0.1,0.2\n" + good_rows("a", 9), "bad.csv:1: header has an unknown column 'a'"},
        BadCase{"unknown column", "curve,slip,kappa\n", "bad.csv:1: header has an unknown column 'kappa'"},
        BadCase{"non-numeric", kHead + good_rows("a", 3) + "a,abc,0.1\n", "bad.csv:5: 'abc' in column 'slip' is not a number"},
        BadCase{"nan", kHead + "a,0.1,nan\n", "bad.csv:2: 'nan' in column 'kappa_prime' is not a finite number"},
        BadCase{"inf", kHead + "a,inf,0.1\n", "not a finite number"},
        BadCase{"empty cell", kHead + "a,,0.1\n", "bad.csv:2: empty cell in column 'slip'"},
        BadCase{"percent slip", kHead + "a,15,0.3\n", "bad.csv:2: slip 15 is outside [0, 1]: it looks like percent"},
        BadCase{"negative slip", kHead + "a,-0.1,0.3\n", "outside [0, 1]"},
        BadCase{"kappa percent", kHead + "a,0.1,35\n", "it looks like percent; write the header 'kappa_prime [%]'"},
        BadCase{"too few cells", kHead + "a,0.1\n", "bad.csv:2: too few cells"},
        BadCase{"too many cells", kHead + "a,0.1,0.2,0.3\n", "bad.csv:2: too many cells"},
        BadCase{"quote in label", kHead + "\"a\"\"b\",0.1,0.2\n", "quote or backslash"},
        BadCase{"comment delimiter", kHead + "a*/b,0.1,0.2\n", "comment delimiter"},
        BadCase{"newline in label", kHead + "\"a\nb\",0.1,0.2\n", "bad.csv:2: a quote opens a cell that is not closed"},
        BadCase{"backslash", kHead + "a\\b,0.1,0.2\n", "quote or backslash"},
        BadCase{"empty label", kHead + ",0.1,0.2\n", "empty curve label"},
        BadCase{"repeated slip", kHead + good_rows("a", 9) + "a,0.1,0.3\n", "bad.csv:11: curve 'a' repeats slip 0.1 (first at line 4)"},
        BadCase{"too few points", kHead + good_rows("a", 9) + good_rows("b", 9) + good_rows("c", 5), "bad.csv:20: curve 'c' has 5 points"},
        BadCase{"too few curves", kHead + good_rows("a", 9) + good_rows("b", 9), "bad.csv: 2 curve(s) found"},
        BadCase{"header only", kHead, "no data rows"}),
    [](const auto& param_info) {
      std::string n = param_info.param.name;
      for (char& ch : n) if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

// The slip range's ends are data, not percent: 1.0 (100 % slip) and, in percent, 100.
TEST(Reader, SlipsAtTheEndOfTheRangeAreAccepted) {
  const std::string t = kHead + good_rows("a", 9) + "a,1,0.45\n" + good_rows("b", 9) + good_rows("c", 9);
  const auto set = parse_curves_csv(t, "ends.csv");
  ASSERT_EQ(set.curves[0].slip.size(), 10u);
  EXPECT_EQ(set.curves[0].slip.back(), 1.0);
  std::string percent = "curve,slip [%],kappa_prime\n";
  for (const char* label : {"a", "b", "c"})
    for (int j = 0; j <= 10; ++j) percent += std::string(label) + "," + std::to_string(10 * j) + "," + std::to_string(0.5 * (1 - std::exp(-0.4 * j))) + "\n";
  const auto in_percent = parse_curves_csv(percent, "ends.csv");
  EXPECT_EQ(in_percent.curves[2].slip.back(), 1.0);
}

TEST(Reader, MissingFileIsNamed) {
  try {
    read_curves_csv("/nonexistent/curves.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/curves.csv: cannot open"));
  }
}

TEST(Reader, CommentsBlankLinesQuotedLabelsAndInterleavedRowsAreAccepted) {
  std::string t = "# c\n\ncurve,slip,kappa_prime\n\"soil wet\",0,0\n";
  t += good_rows("\"soil wet\"", 8, 1) + good_rows("b", 9) + good_rows("c", 9);
  t += "# trailing comment\n";
  const auto set = parse_curves_csv(t, "ok.csv");
  ASSERT_EQ(set.curves.size(), 3u);
  EXPECT_EQ(set.curves[0].label, "soil wet");
  EXPECT_EQ(set.curves[0].slip.size(), 9u);
  EXPECT_EQ(set.curves[0].first_line, 4u);
  EXPECT_EQ(set.sha256.size(), 64u);
}

TEST(Reader, LabelsThatAnotherReaderWouldMisreadAreRefused) {
  // Each would be a different cell, a comment line, a formula, another label after
  // trimming, or text shown in another order than stored.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"\"soil, wet\"", "has a comma"},
      {"\"#x\"", "starts with '#'"},
      {"\" Bn=7\"", "starts or ends with a space"},
      {"=cmd", "spreadsheets read as a formula"},
      {"+1", "spreadsheets read as a formula"},
      {"-x", "spreadsheets read as a formula"},
      {"@x", "spreadsheets read as a formula"},
      {"a\xe2\x80\xae" "b", "U+202E"},
      {"a\xe2\x81\xa6" "b", "U+2066"},
      {"a\xe2\x80\x8b" "b", "U+200B"},
      {"a\xc2\x85" "b", "U+0085"},
      {"a\xff" "b", "not valid UTF-8"},
      {"a\xc0\xaf" "b", "not valid UTF-8"},      // overlong '/'
      {"a\xed\xa0\x80" "b", "not valid UTF-8"},  // a surrogate
      {"a\xe2\x82", "not valid UTF-8"},        // truncated
  };
  for (const auto& [label, problem] : cases) {
    const std::string t = "curve,slip,kappa_prime\n" + good_rows(label, 9) + good_rows("b", 9) + good_rows("c", 9);
    try {
      parse_curves_csv(t, "labels.csv");
      ADD_FAILURE() << label << " was accepted";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("labels.csv:2: curve label")) << label;
      EXPECT_THAT(e.what(), HasSubstr(problem)) << label;
    }
  }
}

}  // namespace
