// The set-point's standard error by the delta method (calib/delta_method.hpp) against a
// Monte-Carlo estimate: draws B ~ N(B^, C) (std::mt19937_64, std::normal_distribution,
// Cholesky by Eigen), the runtime's look-up and set-point search at each, the sample
// standard deviation. On the committed report and on the calibration of a noisy set of
// Brixius curves built here; and, at a condition that binds, against refits.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "traction_source_paths.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/calibration_file.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/delta_method.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/fit/family_fit.hpp"
#include "traction/fit/constrained_family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "../test_size.hpp"

namespace {

namespace calib = traction::calib;
namespace rt = traction::runtime;

struct Point {
  double k, slip, rho_e, rho_i, sigma;
};

constexpr int kRefits = 200;  // of the test at a binding condition

// A true curve kappa'(s) and how it is sampled: `points` distinct slips drawn from the
// grid of the file's decimals over [s_lo, s_hi].
struct TrueCurve {
  std::string label;
  std::function<double(double)> kappa_prime;
  int points;
  double s_lo, s_hi;
};

// The curves file of `truth` as a user might bring it: irregular slips, Gaussian noise
// of sd `noise` on kappa', slips read with an error of sd `slip_error` (the point is the
// true curve's at the true slip), both written with `decimals` decimals.
calib::CurveSet curves_file(const std::vector<TrueCurve>& truth, int decimals, double noise, double slip_error,
                            std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  const double step = std::pow(10.0, -decimals);
  std::string csv = "curve,slip,kappa_prime\n";
  for (const TrueCurve& t : truth) {
    std::vector<double> grid;
    for (long g = std::lround(t.s_lo / step); g <= std::lround(t.s_hi / step); ++g) grid.push_back(static_cast<double>(g) * step);
    std::shuffle(grid.begin(), grid.end(), rng);
    grid.resize(static_cast<std::size_t>(t.points));
    std::sort(grid.begin(), grid.end());
    std::set<std::string> written;
    for (double s : grid) {
      const std::string slip = fmt::format("{:.{}f}", std::max(0.0, s + slip_error * normal(rng)), decimals);
      const double kp = t.kappa_prime(s) + noise * normal(rng);
      if (written.insert(slip).second) csv += fmt::format("{},{},{:.{}f}\n", t.label, slip, kp, decimals);
    }
  }
  return calib::parse_curves_csv(csv, "built-in test curves");
}

// Eight Brixius soils, B_n 13-37 (kappa' = NT + 1/B_n, calib/brixius.hpp), 12-30
// slips each, noise sd 0.0043, 2 decimals: a noisy set whose joint family ends at no
// binding condition.
calib::CurveSet noisy_brixius_set() {
  const struct {
    double bn;
    int points;
    double s_lo, s_hi;
  } soils[] = {{13.07, 27, 0.02, 0.50}, {14.22, 30, 0.0, 0.50}, {15.92, 25, 0.0, 0.46}, {17.36, 18, 0.0, 0.52},
               {20.25, 12, 0.0, 0.50},  {24.24, 17, 0.0, 0.50}, {28.29, 20, 0.03, 0.45}, {36.78, 23, 0.0, 0.50}};
  std::vector<TrueCurve> truth;
  for (const auto& c : soils)
    truth.push_back({fmt::format("Bn={:.1f}", c.bn), [bn = c.bn](double s) { return calib::brixius_kappa_prime(bn, s); },
                     c.points, c.s_lo, c.s_hi});
  return curves_file(truth, 2, 0.0043, 0.0, 20261216);
}

// Eleven curves of the paper's model through the origin, c0 (1 - e^(-b0 s)) + c1 (1 -
// e^(-b1 s)), with slow second terms (b1 0.3-2.3), 12-39 slips each, noise sd 0.0046,
// slips read with an error of sd 0.002, 3 decimals: a set whose joint family ends with a
// condition binding, held less than kSignificantHold standard errors (other noise seeds
// hold theirs 1.7-7.5 SE).
calib::CurveSet binding_set() {
  const struct {
    double c0, b0, c1, b1;
    int points;
    double s_lo, s_hi;
  } curves[] = {{0.2061, 8.626, 0.05537, 0.2948, 26, 0.0, 0.501},   {0.2407, 9.507, 0.06865, 0.3569, 12, 0.0, 0.499},
                {0.2681, 10.27, 0.07913, 0.4151, 38, 0.026, 0.500}, {0.3107, 11.57, 0.09550, 0.5255, 33, 0.0, 0.501},
                {0.3429, 12.67, 0.1078, 0.6277, 26, 0.0, 0.547},    {0.3962, 14.71, 0.1283, 0.8426, 24, 0.0, 0.449},
                {0.4498, 17.11, 0.1489, 1.133, 30, 0.0, 0.443},     {0.4878, 19.03, 0.1634, 1.398, 23, 0.0, 0.421},
                {0.5388, 21.97, 0.1830, 1.853, 13, 0.0, 0.501},     {0.5564, 23.08, 0.1898, 2.042, 39, 0.0, 0.436},
                {0.5795, 24.62, 0.1986, 2.320, 38, 0.0, 0.499}};
  std::vector<TrueCurve> truth;
  int j = 0;
  for (const auto& c : curves)
    truth.push_back({fmt::format("c{}", ++j),
                     [c](double s) { return c.c0 * (1.0 - std::exp(-c.b0 * s)) + c.c1 * (1.0 - std::exp(-c.b1 * s)); },
                     c.points, c.s_lo, c.s_hi});
  return curves_file(truth, 3, 0.0046, 0.002, 20261228);
}

// The set-point and looked-up index of the operating point that lies on the family's
// curve k at `slip`, as the runtime computes them (nothing when it cannot).
std::optional<std::vector<double>> setpoint_of(const rt::Calibration<double>& cal, const Point& p,
                                               const rt::OperatingPoint<double>& op, std::string* why = nullptr) {
  const rt::Family<double> f = rt::Family<double>::make(cal);
  if (why) *why = std::string("family: ") + rt::status_name(f.status());
  if (!f.ok()) return std::nullopt;
  const rt::LookupResult<double> l = rt::lookup_curve(f, op);
  if (why) *why = std::string("look-up: ") + rt::status_name(l.status);
  if (!l.upd_con()) return std::nullopt;
  rt::SetpointOptions<double> so;
  so.tolerance = rt::min_setpoint_tolerance<double>();
  const rt::SetpointResult<double> s =
      rt::optimal_setpoint(rt::SetpointInput<double>{l.params, p.rho_e, p.rho_i, p.sigma, f.slip_max()}, so);
  if (why) *why = std::string("set-point: ") + rt::status_name(s.status);
  if (s.status != rt::Status::kOk) return std::nullopt;
  return std::vector<double>{s.setpoint, l.index};
}

// Monte-Carlo standard deviations of the set-point and index, and the share of draws
// the runtime refused.
struct MonteCarlo {
  double sd[2] = {};
  double refused = 0.0;
  std::map<std::string, int> why;  // refused draws by the runtime's status
};
MonteCarlo monte_carlo(const calib::CalibrationFile& file, const Point& p, const rt::OperatingPoint<double>& op,
                       int draws) {
  std::vector<int> vars;
  for (int b = 0; b < calib::kSubparameterCount; ++b)
    if (file.covariance->defined[static_cast<std::size_t>(b)]) vars.push_back(b);
  const auto m = static_cast<Eigen::Index>(vars.size());
  Eigen::MatrixXd c(m, m);
  for (Eigen::Index a = 0; a < m; ++a)
    for (Eigen::Index b = 0; b < m; ++b)
      c(a, b) = file.covariance->matrix[static_cast<std::size_t>(vars[a])][static_cast<std::size_t>(vars[b])];
  // L L^T = c for a semi-definite c too (a direction the data do not move has variance 0).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c);
  EXPECT_EQ(eig.info(), Eigen::Success);
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-12 * eig.eigenvalues().maxCoeff());
  const Eigen::MatrixXd L = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  std::mt19937_64 rng(20261216);
  std::normal_distribution<double> normal;
  MonteCarlo out;
  double sum[2] = {}, sum2[2] = {};
  int ok = 0, refused = 0;
  for (int d = 0; d < draws; ++d) {
    Eigen::VectorXd z(m);
    for (Eigen::Index a = 0; a < m; ++a) z(a) = normal(rng);
    const Eigen::VectorXd delta = L * z;
    rt::Calibration<double> cal = file.calibration;
    for (Eigen::Index a = 0; a < m; ++a) cal.sub[vars[a] / 3][vars[a] % 3] += delta(a);
    std::string why;
    const auto y = setpoint_of(cal, p, op, &why);
    if (!y) {
      ++refused;
      ++out.why[why];
      continue;
    }
    for (int o = 0; o < 2; ++o) sum[o] += (*y)[o], sum2[o] += (*y)[o] * (*y)[o];
    ++ok;
  }
  for (int o = 0; o < 2; ++o) out.sd[o] = std::sqrt((sum2[o] - sum[o] * sum[o] / ok) / (ok - 1));
  out.refused = static_cast<double>(refused) / draws;
  return out;
}

void expect_delta_matches_monte_carlo(const calib::CalibrationFile& file, const std::string& name) {
  ASSERT_TRUE(file.covariance.has_value()) << name << ": " << file.covariance_message;
  const rt::Family<double> family = rt::Family<double>::make(file.calibration);
  ASSERT_TRUE(family.ok());
  for (const Point& p : {Point{5.0, 0.12, 0.08, 0.04, 0.25}, Point{13.0, 0.15, 0.06, 0.04, 0.25},
                         Point{20.0, 0.10, 0.05, 0.04, 0.75}}) {
    const double k = 1.0 + (file.calibration.n - 1.0) * (p.k - 1.0) / 24.0;
    const rt::OperatingPoint<double> op{p.slip, family.kappa_prime(k, p.slip) - p.rho_e, p.rho_e};
    const calib::DeltaMethodResult d =
        calib::delta_method(file.calibration, *file.covariance, [&](const rt::Calibration<double>& cal) {
          return setpoint_of(cal, p, op);
        });
    ASSERT_TRUE(d.available) << name << ": " << d.message;
    const MonteCarlo mc = monte_carlo(file, p, op, 2000);
    std::printf("%s: k %.2f slip %.2f rho_e %.2f sigma %.2f: setpoint SE delta %.4g, Monte-Carlo %.4g (ratio %.3f); "
                "index SE delta %.4g, Monte-Carlo %.4g (ratio %.3f); %.1f %% of draws refused\n",
                name.c_str(), k, p.slip, p.rho_e, p.sigma, d.std_error[0], mc.sd[0], d.std_error[0] / mc.sd[0],
                d.std_error[1], mc.sd[1], d.std_error[1] / mc.sd[1], 100.0 * mc.refused);
    EXPECT_GT(d.std_error[0], 0.0);
    // 2000 draws estimate an sd to 1.6 % (1 / sqrt(2 (N - 1))); the ratios measured are
    // 0.98 to 1.06 on both calibrations.
    EXPECT_NEAR(d.std_error[0] / mc.sd[0], 1.0, 0.07) << name << " k " << k;
    // The index (the label k of the operating point's curve) moves along the trade
    // between the curve indices and B, where the matrix holds what the cost allows
    // rather than the linearisation: its delta-method SE is 1.1-1.7 x the draws' sd,
    // an order of magnitude, not a figure to quote.
    EXPECT_GT(d.std_error[1] / mc.sd[1], 0.9) << name << " k " << k;
    EXPECT_LT(d.std_error[1] / mc.sd[1], 2.0) << name << " k " << k;
    for (const auto& [why, count] : mc.why) std::printf("  refused draws: %d with %s\n", count, why.c_str());
    // A draw the runtime refuses has no set-point; the Monte-Carlo sd is over the others.
    // The committed family is near its conditions' margins (d kappa'/dk >= 1.55e-4):
    // 38 % of the Gaussian draws fall outside (3 % on the Brixius set), where the
    // refits of the data never go; the set-point's sd over the others still matches.
    EXPECT_LT(mc.refused, 0.4);
  }
}

TEST(DeltaMethod, SetpointStandardErrorMatchesMonteCarloOnTheCommittedReport) {
  const calib::CalibrationFile file =
      calib::read_calibration_file(std::string(TRACTION_SOURCE_DIR) + "/generated/traction_params.report.json");
  expect_delta_matches_monte_carlo(file, "committed report");
}

TEST(DeltaMethod, SetpointStandardErrorMatchesMonteCarloOnANoisyBrixiusSet) {
  // Calibrated by the joint method and read back through its report, as `setpoint
  // --calibration` reads it. (It ends at no binding condition; the next test takes one
  // that does.)
  const calib::CurveSet set = noisy_brixius_set();
  calib::CalibrationOptions o;
  o.model = rt::CurveModel::kTwoExponential;
  const calib::CalibrationResult r = calib::calibrate(set, o);
  ASSERT_TRUE(r.ok) << r.refusal;
  ASSERT_FALSE(r.subparameter_covariance.constrained);
  const calib::CalibrationFile file = calib::parse_calibration(calib::calibration_report(r).dump(), set.file);
  expect_delta_matches_monte_carlo(file, "noisy Brixius set");
}

// At a binding condition the covariance is the constrained one (fit/family_fit.hpp), and
// draws from it would only repeat its own assumption; here the estimator itself is run
// again. Replicates of a set whose joint family ends with conditions binding, held less
// than kSignificantHold standard errors: the family's own curve values at the curves'
// slips and fitted indices plus Gaussian noise of the fit's residual sd, each refitted
// by the joint method under the same conditions from the family. The refits end on both
// sides of the conditions, so the set-point's SE carries a caveat (and calibrate warns);
// the SE against the sample sd of the runtime's set-point over the refits shows why.
// (Whole recalibrations from truths outside the family, SetpointRefits, meet the rule
// with such covariances among their replicates.)
TEST(DeltaMethod, SetpointStandardErrorIsCaveatedAtConditionsTheDataDoNotClearlyHold) {
  const calib::CurveSet set = binding_set();
  calib::CalibrationOptions o;
  o.model = rt::CurveModel::kTwoExponential;
  const calib::CalibrationResult r = calib::calibrate(set, o);
  ASSERT_TRUE(r.ok) << r.refusal;
  const traction::fit::SubparameterCovariance& c = r.subparameter_covariance;
  ASSERT_TRUE(c.available && c.constrained) << c.message;
  std::printf("%zu grid points of conditions binding, the first %s at k = %.3f, s = %.4f (multiplier %.3g)\n",
              c.binding.size(), c.binding[0].condition.name.c_str(), c.binding[0].condition.k, c.binding[0].condition.s,
              c.binding[0].multiplier);
  std::printf("held %.2f SE from the unconstrained step, rank %d, residual sd %.4g on %d dof\n", c.held_se,
              c.binding_rank, std::sqrt(c.residual_variance), c.dof);
  ASSERT_LT(c.held_se, calib::kSignificantHold);
  EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
    return w.rfind("set-point standard errors (setpoint --calibration) may understate", 0) == 0;
  })) << "calibrate warns that the set-point's SE may understate";
  const calib::CalibrationFile file = calib::parse_calibration(calib::calibration_report(r).dump(), set.file);
  ASSERT_TRUE(file.covariance.has_value()) << file.covariance_message;
  EXPECT_TRUE(file.covariance->constrained);
  EXPECT_NEAR(file.covariance->held_se, c.held_se, 1e-9 * c.held_se);
  const rt::Family<double> family = rt::Family<double>::make(file.calibration);
  ASSERT_TRUE(family.ok());
  const Point points[] = {{5.0, 0.12, 0.08, 0.04, 0.25}, {13.0, 0.15, 0.06, 0.04, 0.25}};
  std::vector<rt::OperatingPoint<double>> ops;
  std::vector<double> delta;
  for (const Point& p : points) {
    const double k = 1.0 + (file.calibration.n - 1.0) * (p.k - 1.0) / 24.0;
    ops.push_back({p.slip, family.kappa_prime(k, p.slip) - p.rho_e, p.rho_e});
    const auto of = [&](const rt::Calibration<double>& cal) { return setpoint_of(cal, p, ops.back()); };
    // What `setpoint --calibration` computes from the report, with the caveat.
    const calib::DeltaMethodResult d = calib::delta_method(file.calibration, *file.covariance, of);
    ASSERT_TRUE(d.available) << d.message;
    EXPECT_NE(d.caveat.find("do not tell whether they bind"), std::string::npos) << d.caveat;
    delta.push_back(d.std_error[0]);
  }
  std::vector<traction::fit::IndexedCurve> curves;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const auto& d = set.curve(r.curves[j].label);
    curves.push_back({d.slip, d.kappa_prime, r.curves[j].family_index, j > 0 && j + 1 < r.curves.size(), {}});
  }
  std::mt19937_64 rng(20261217);
  std::normal_distribution<double> normal;
  const double sd = std::sqrt(c.residual_variance);
  double sum[2] = {}, sum2[2] = {};
  int ok = 0, still_binding = 0;
  const int refits = traction::test::test_size(kRefits, 8);
  for (int rep = 0; rep < refits; ++rep) {
    std::vector<traction::fit::IndexedCurve> noisy = curves;
    for (traction::fit::IndexedCurve& nc : noisy) {
      const auto q = r.calibration.params_at(nc.index);
      for (std::size_t l = 0; l < nc.slip.size(); ++l) nc.kappa_prime[l] = rt::kappa_prime(q, nc.slip[l]) + sd * normal(rng);
    }
    const traction::fit::ConstrainedFitSummary f =
        traction::fit::fit_family_constrained(noisy, r.conditions, r.calibration);
    if (!f.feasible) continue;
    std::vector<traction::fit::IndexedCurve> at = noisy;
    for (std::size_t j = 0; j < at.size(); ++j) at[j].index = f.index[j];
    still_binding += traction::fit::family_covariance(at, f.calibration,
                                                      traction::fit::conditions_near_margin(f.calibration, r.conditions))
                         .constrained;
    std::optional<std::vector<double>> y[2];
    for (int m = 0; m < 2; ++m) y[m] = setpoint_of(f.calibration, points[m], ops[static_cast<std::size_t>(m)]);
    if (!y[0] || !y[1]) continue;
    for (int m = 0; m < 2; ++m) sum[m] += (*y[m])[0], sum2[m] += (*y[m])[0] * (*y[m])[0];
    ++ok;
  }
  std::printf("%d of %d refits feasible with both set-points, %d with a condition binding\n", ok, refits, still_binding);
  if (traction::test::small_size()) {  // the refits run; the sd of their set-points needs the full count
    EXPECT_GE(ok, 1);
    return;
  }
  EXPECT_GE(still_binding, kRefits / 2);
  ASSERT_GE(ok, kRefits * 9 / 10);
  double worst = 0.0;
  for (int m = 0; m < 2; ++m) {
    const double mc = std::sqrt((sum2[m] - sum[m] * sum[m] / ok) / (ok - 1));
    const double ratio = delta[static_cast<std::size_t>(m)] / mc;
    std::printf("k %.0f: set-point SE delta %.4g, refits %.4g (ratio %.3f)\n", points[m].k,
                delta[static_cast<std::size_t>(m)], mc, ratio);
    worst = std::max(worst, std::fabs(ratio - 1.0));
  }
  // kRefits estimate an sd to 1 / sqrt(2 (N - 1)) (5 % at 200): with the truth on the
  // margin the SE is outside the +-15 % rule at a point, which is what the caveat says.
  // (Should a covariance that holds the two regimes bring it inside, this fails: drop
  // the caveat then.)
  EXPECT_GT(worst, 0.15);
}

}  // namespace
