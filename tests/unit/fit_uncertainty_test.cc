// The uncertainty of a curve fit as lmfit and scipy users read it: Student's t quantile
// against printed tables, the covariance against s^2 (J^T J)^-1 from a central-difference
// Jacobian on the shipped curves, and the coverage of the 95 % intervals over noisy
// replicates of a known Wismer-Luth curve.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "traction_source_paths.hpp"
#include "curve_corpus.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/family_fit.hpp"
#include "traction/fit/curve_fit.hpp"

namespace {

namespace fit = traction::fit;
namespace rt = traction::runtime;
constexpr int kP = rt::kParamCount;

TEST(StudentT, QuantilesMatchPrintedTables) {
  // Two-sided 95 % (p = 0.975) and one-sided 95 % (p = 0.95) critical values, as printed
  // to three decimals in every statistics table (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2).
  const struct {
    double p;
    int dof;
    double t;
  } table[] = {{0.975, 1, 12.706}, {0.975, 2, 4.303},  {0.975, 5, 2.571},  {0.975, 10, 2.228},
               {0.975, 30, 2.042}, {0.975, 100, 1.984}, {0.95, 10, 1.812},  {0.95, 1, 6.314}};
  for (const auto& row : table) EXPECT_NEAR(fit::student_t_quantile(row.p, row.dof), row.t, 5e-4) << row.dof;
  EXPECT_TRUE(std::isnan(fit::student_t_quantile(0.975, 0)));
  EXPECT_TRUE(std::isnan(fit::student_t_quantile(1.0, 10)));
}

// s^2 (J^T J)^-1 over the free parameters, J by central differences of kappa'(s; q).
Eigen::MatrixXd central_difference_covariance(const fit::CurveFitSummary& f, const std::vector<double>& s,
                                              const std::vector<double>& y, std::vector<int>& free) {
  free.clear();
  for (int i = 0; i < kP; ++i)
    if (f.is_free(i)) free.push_back(i);
  const int p = static_cast<int>(free.size());
  Eigen::MatrixXd J(static_cast<Eigen::Index>(s.size()), p);
  double sse = 0.0;
  for (std::size_t j = 0; j < s.size(); ++j) {
    const double r = y[j] - rt::kappa_prime(f.params, s[j]);
    sse += r * r;
    for (int c = 0; c < p; ++c) {
      const int i = free[static_cast<std::size_t>(c)];
      const double h = 1e-6 * std::max(1.0, std::fabs(f.params[i]));
      fit::Params up = f.params, down = f.params;
      up[i] += h;
      down[i] -= h;
      J(static_cast<Eigen::Index>(j), c) = (rt::kappa_prime(up, s[j]) - rt::kappa_prime(down, s[j])) / (2.0 * h);
    }
  }
  const double variance = sse / (static_cast<double>(s.size()) - p);
  return (J.transpose() * J).inverse() * variance;
}

TEST(CurveFitCovariance, EqualsCentralDifferenceJacobianOnTheShippedCurves) {
  const auto set = traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  int compared = 0;
  for (const auto& c : set.curves) {
    const fit::CurveFitSummary f = fit::fit_curve(c.slip, c.kappa_prime);
    ASSERT_TRUE(f.usable()) << c.label << f.full_report();
    if (!f.covariance_available) continue;
    std::vector<int> free;
    const Eigen::MatrixXd ref = central_difference_covariance(f, c.slip, c.kappa_prime, free);
    EXPECT_EQ(f.dof, static_cast<int>(c.slip.size() - free.size())) << c.label;
    const double t = fit::student_t_quantile(0.975, f.dof);
    for (int i = 0; i < kP; ++i) {
      const auto a = std::find(free.begin(), free.end(), i);
      ASSERT_EQ(f.std_error[i].has_value(), a != free.end()) << c.label << " " << i;
      ASSERT_EQ(f.ci95[i].has_value(), a != free.end()) << c.label << " " << i;
      if (a == free.end()) {
        for (int k = 0; k < kP; ++k) EXPECT_EQ(f.covariance[i][k], 0.0);
        continue;
      }
      const auto ra = static_cast<Eigen::Index>(a - free.begin());
      for (int k = 0; k < kP; ++k) {
        const auto b = std::find(free.begin(), free.end(), k);
        if (b == free.end()) continue;
        const auto rb = static_cast<Eigen::Index>(b - free.begin());
        const double scale = std::sqrt(ref(ra, ra) * ref(rb, rb));
        EXPECT_NEAR(f.covariance[i][k], ref(ra, rb), 1e-4 * scale) << c.label << " " << i << "," << k;
      }
      EXPECT_NEAR(*f.std_error[i], std::sqrt(ref(ra, ra)), 1e-4 * std::sqrt(ref(ra, ra)));
      EXPECT_NEAR((*f.ci95[i])[1] - (*f.ci95[i])[0], 2.0 * t * *f.std_error[i], 1e-12 * (1.0 + f.params[i]));
      EXPECT_NEAR(0.5 * ((*f.ci95[i])[0] + (*f.ci95[i])[1]), f.params[i], 1e-12 * (1.0 + f.params[i]));
    }
    ++compared;
  }
  EXPECT_GE(compared, 5);
}

TEST(CurveFitCovariance, NinetyFivePercentIntervalsCoverAWismerLuthCurve) {
  // kappa' = 0.75 (1 - e^(-0.3 C_n s)), C_n = 20: a0 = c0 = 0.75, b0 = 6, with noise of
  // sd 0.005 (the corpus's upper noise level) at 25 slips up to 0.6. The truth has one
  // exponential; a replicate whose fit lends the second term weight (c1 > 0) estimates
  // a0 as a different quantity (the asymptote of both terms), so the coverage of a0, c0
  // and b0 is counted over the replicates fitted with one exponential, (c1, b1) at their
  // bound, as the truth is (about a quarter of them).
  const std::array<double, 4> cn{20.0};
  const double truth[3] = {0.75, 0.75, 6.0};
  std::vector<double> s;
  for (int j = 0; j < 25; ++j) s.push_back(0.6 * (j + 1) / 25.0);
  traction::corpus::Random rng(20261216);
  constexpr int kReplicates = 500;
  int covered[3] = {}, counted[3] = {}, single = 0;
  for (int r = 0; r < kReplicates; ++r) {
    std::vector<double> y;
    for (double x : s) y.push_back(traction::corpus::true_kappa_prime(traction::corpus::SourceModel::kWismerLuth, cn, x) +
                                   0.005 * rng.normal());
    const fit::CurveFitSummary f = fit::fit_curve(s, y);
    ASSERT_TRUE(f.usable()) << f.full_report();
    single += f.at_bound[rt::kC1] && f.at_bound[rt::kB1];
    for (int i = 0; i < 3; ++i) {
      if (!(f.at_bound[rt::kC1] && f.at_bound[rt::kB1])) continue;
      ++counted[i];
      covered[i] += f.ci95[i] && (*f.ci95[i])[0] <= truth[i] && truth[i] <= (*f.ci95[i])[1];
    }
  }
  // The interval is the linearised model's, exact only as the noise goes to zero; the
  // tolerance is 3 binomial sd of a coverage of 0.95 over the counted replicates (0.05
  // for 120): it passes an honest interval and fails one of 1.645 SE (90 %) or of
  // 2.58 SE (99 %) at that count.
  std::printf("%d of %d replicates fitted with one exponential\n", single, kReplicates);
  ASSERT_GE(single, 100);
  for (int i = 0; i < 3; ++i) {
    const double coverage = static_cast<double>(covered[i]) / counted[i];
    std::printf("coverage of %s: %.3f over %d replicates\n", rt::kParamNames[i], coverage, counted[i]);
    EXPECT_NEAR(coverage, 0.95, 3.0 * std::sqrt(0.95 * 0.05 / counted[i])) << rt::kParamNames[i];
  }
}

// The joint fit's residuals over every point of the calibrated curves, as functions of
// variables u that `place` maps to a family and the curves' indices; J by central
// differences in u.
struct JointResiduals {
  const traction::calib::CurveSet& set;
  const traction::calib::CalibrationResult& r;
  std::function<void(const Eigen::VectorXd& u, rt::Calibration<double>& cal, std::vector<double>& index)> place;

  Eigen::VectorXd at(const Eigen::VectorXd& u) const {
    rt::Calibration<double> cal = r.calibration;
    std::vector<double> index;
    for (const auto& cr : r.curves) index.push_back(cr.family_index);
    place(u, cal, index);
    std::vector<double> out;
    for (std::size_t j = 0; j < r.curves.size(); ++j) {
      const auto& d = set.curve(r.curves[j].label);
      const fit::Params q = cal.params_at(index[j]);
      for (std::size_t l = 0; l < d.slip.size(); ++l) out.push_back(d.kappa_prime[l] - rt::kappa_prime(q, d.slip[l]));
    }
    return Eigen::Map<Eigen::VectorXd>(out.data(), static_cast<Eigen::Index>(out.size()));
  }
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& u) const {
    const Eigen::Index n = at(u).size();
    Eigen::MatrixXd J(n, u.size());
    for (Eigen::Index v = 0; v < u.size(); ++v) {
      const double h = 1e-6 * std::max(1.0, std::fabs(u(v)));
      Eigen::VectorXd up = u, down = u;
      up(v) += h;
      down(v) -= h;
      J.col(v) = (at(up) - at(down)) / (2.0 * h);
    }
    return J;
  }
};

// The variables of a joint fit's covariance: the B_ir not held, then the free indices.
struct JointVariables {
  std::vector<int> b_free;
  std::vector<int> curves;
  explicit JointVariables(const fit::SubparameterCovariance& c) : curves(c.free_curves) {
    for (int b = 0; b < fit::SubparameterCovariance::kB; ++b)
      if (!c.held[static_cast<std::size_t>(b)]) b_free.push_back(b);
  }
  int size() const { return static_cast<int>(b_free.size() + curves.size()); }
  // Row of variable v in SubparameterCovariance::matrix: B_ir at its own place, the
  // indices after the 18.
  std::size_t row(int v) const {
    return v < static_cast<int>(b_free.size()) ? static_cast<std::size_t>(b_free[static_cast<std::size_t>(v)])
                                               : static_cast<std::size_t>(fit::SubparameterCovariance::kB) +
                                                     (static_cast<std::size_t>(v) - b_free.size());
  }
  Eigen::VectorXd of(const rt::Calibration<double>& cal, const std::vector<double>& index) const {
    Eigen::VectorXd u(size());
    for (std::size_t v = 0; v < b_free.size(); ++v) u(static_cast<Eigen::Index>(v)) = cal.sub[b_free[v] / 3][b_free[v] % 3];
    for (std::size_t e = 0; e < curves.size(); ++e)
      u(static_cast<Eigen::Index>(b_free.size() + e)) = index[static_cast<std::size_t>(curves[e])];
    return u;
  }
  void place(const Eigen::VectorXd& u, rt::Calibration<double>& cal, std::vector<double>& index) const {
    for (std::size_t v = 0; v < b_free.size(); ++v) cal.sub[b_free[v] / 3][b_free[v] % 3] = u(static_cast<Eigen::Index>(v));
    for (std::size_t e = 0; e < curves.size(); ++e)
      index[static_cast<std::size_t>(curves[e])] = u(static_cast<Eigen::Index>(b_free.size() + e));
  }
};

std::vector<double> family_indices(const traction::calib::CalibrationResult& r) {
  std::vector<double> index;
  for (const auto& cr : r.curves) index.push_back(cr.family_index);
  return index;
}

TEST(FamilyCovariance, EqualsCentralDifferenceJacobianOfTheJointFitOnTheShippedCurves) {
  const auto set = traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  traction::calib::CalibrationOptions o;
  o.model = rt::CurveModel::kTwoExponential;
  const traction::calib::CalibrationResult r = traction::calib::calibrate(set, o);
  const fit::SubparameterCovariance& c = r.subparameter_covariance;
  ASSERT_TRUE(c.available) << c.message;
  EXPECT_FALSE(c.constrained);
  const JointVariables vars(c);
  const JointResiduals res{set, r, [&](const Eigen::VectorXd& u, rt::Calibration<double>& cal, std::vector<double>& k) {
                             vars.place(u, cal, k);
                           }};
  const Eigen::VectorXd u0 = vars.of(r.calibration, family_indices(r));
  const Eigen::VectorXd r0 = res.at(u0);
  const Eigen::MatrixXd J = res.jacobian(u0);
  const int p = vars.size();
  EXPECT_EQ(c.dof, static_cast<int>(r0.size()) - p);
  const Eigen::MatrixXd ref = (J.transpose() * J).inverse() * (r0.squaredNorm() / (static_cast<double>(r0.size()) - p));
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < p; ++b)
      EXPECT_NEAR(c.linearised[vars.row(a)][vars.row(b)], ref(a, b), 1e-4 * std::sqrt(ref(a, a) * ref(b, b))) << a << "," << b;
}

// A known linear condition on the shipped curves' joint fit, b0(k = 10) >= the
// unconstrained estimate + 3 SE, which must bind: the estimate under it is that of the
// problem with B_b0,0 = target - 10 B_b0,1 - 100 B_b0,2 eliminated, solved here by
// Gauss-Newton with a central-difference Jacobian, and its covariance T C_u T^T (T the
// map from the remaining variables u to all of them, C_u = s^2 (J_u^T J_u)^-1 on
// N - p + 1 degrees of freedom) is what family_covariance must give.
TEST(FamilyCovariance, UnderABindingLinearConditionEqualsTheEliminatedProblemsCovariance) {
  const auto set = traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  traction::calib::CalibrationOptions o;
  o.model = rt::CurveModel::kTwoExponential;
  const traction::calib::CalibrationResult r = traction::calib::calibrate(set, o);
  const fit::SubparameterCovariance& c = r.subparameter_covariance;
  ASSERT_TRUE(c.available) << c.message;
  const JointVariables vars(c);
  constexpr double kAt = 10.0;
  const int b00 = rt::kB0 * 3;
  ASSERT_FALSE(c.held[b00]);
  const double pw[3] = {1.0, kAt, kAt * kAt};
  double var = 0.0;
  for (int x = 0; x < 3; ++x)
    for (int y = 0; y < 3; ++y) var += pw[x] * pw[y] * c.linearised[static_cast<std::size_t>(b00 + x)][static_cast<std::size_t>(b00 + y)];
  const double target = r.calibration.params_at(kAt)[rt::kB0] + 3.0 * std::sqrt(var);
  // u: every variable of vars but the first (B_b0,0, eliminated); vars' order puts it
  // first among the b0 row, so u's v-th is vars' v-th for v < position, v+1 after.
  const int position = static_cast<int>(std::find(vars.b_free.begin(), vars.b_free.end(), b00) - vars.b_free.begin());
  const int p = vars.size();
  auto full = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd x(p);
    for (int v = 0, w = 0; v < p; ++v)
      if (v != position) x(v) = u(w++);
    x(position) = target - kAt * x(position + 1) - kAt * kAt * x(position + 2);
    return x;
  };
  const JointResiduals res{set, r, [&](const Eigen::VectorXd& u, rt::Calibration<double>& cal, std::vector<double>& k) {
                             vars.place(full(u), cal, k);
                           }};
  const Eigen::VectorXd x0 = vars.of(r.calibration, family_indices(r));
  Eigen::VectorXd u(p - 1);
  for (int v = 0, w = 0; v < p; ++v)
    if (v != position) u(w++) = x0(v);
  for (int iteration = 0; iteration < 6; ++iteration) {
    const Eigen::MatrixXd J = res.jacobian(u);
    u -= (J.transpose() * J).ldlt().solve(J.transpose() * res.at(u));
  }
  const Eigen::VectorXd r0 = res.at(u);
  const Eigen::MatrixXd Ju = res.jacobian(u);
  const int dof = static_cast<int>(r0.size()) - (p - 1);
  const Eigen::MatrixXd Cu = (Ju.transpose() * Ju).inverse() * (r0.squaredNorm() / dof);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(p, p - 1);  // dx/du
  for (int v = 0, w = 0; v < p; ++v)
    if (v != position) T(v, w++) = 1.0;
  T.row(position) = -kAt * T.row(position + 1) - kAt * kAt * T.row(position + 2);
  const Eigen::MatrixXd ref = T * Cu * T.transpose();

  // The family and indices at the constrained estimate, and the condition at it.
  rt::Calibration<double> cal = r.calibration;
  std::vector<double> index = family_indices(r);
  vars.place(full(u), cal, index);
  std::vector<fit::IndexedCurve> curves;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const auto& d = set.curve(r.curves[j].label);
    curves.push_back({d.slip, d.kappa_prime, index[j], j > 0 && j + 1 < r.curves.size(), {}});
  }
  fit::LinearCondition condition;
  for (int x = 0; x < 3; ++x) condition.d_sub[static_cast<std::size_t>(b00 + x)] = pw[x];
  condition.slack = cal.params_at(kAt)[rt::kB0] - target;
  condition.name = "b0(10) >= target";
  EXPECT_NEAR(condition.slack, 0.0, 1e-9 * target);
  const fit::SubparameterCovariance cc = fit::family_covariance(curves, cal, {condition});
  ASSERT_TRUE(cc.available) << cc.message;
  ASSERT_TRUE(cc.constrained);
  ASSERT_EQ(cc.binding.size(), 1u);
  EXPECT_GT(cc.binding[0].multiplier, 0.0);
  EXPECT_EQ(cc.dof, dof);
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < p; ++b)
      EXPECT_NEAR(cc.linearised[vars.row(a)][vars.row(b)], ref(a, b), 1e-4 * std::sqrt(c.linearised[vars.row(a)][vars.row(a)] * c.linearised[vars.row(b)][vars.row(b)]))
          << a << "," << b;
  // Along the condition's gradient the estimate cannot move: a^T C_c a = 0.
  double along = 0.0;
  for (int x = 0; x < 3; ++x)
    for (int y = 0; y < 3; ++y) along += pw[x] * pw[y] * cc.matrix[static_cast<std::size_t>(b00 + x)][static_cast<std::size_t>(b00 + y)];
  EXPECT_LT(along, 1e-12 * var);

  // The same condition at the unconstrained estimate (slack 0, but the estimate is a
  // free optimum: the gradient is 0) does not bind, and one pointing the other way at the
  // constrained estimate (b0(10) <= target: the fit pulls b0 down, away from it) does not.
  fit::LinearCondition loose = condition;
  loose.slack = 0.0;
  std::vector<fit::IndexedCurve> at_free = curves;
  for (std::size_t j = 0; j < at_free.size(); ++j) at_free[j].index = r.curves[j].family_index;
  EXPECT_FALSE(fit::family_covariance(at_free, r.calibration, {loose}).constrained);
  fit::LinearCondition reverse = condition;
  for (double& d : reverse.d_sub) d = -d;
  const fit::SubparameterCovariance rc = fit::family_covariance(curves, cal, {reverse});
  EXPECT_FALSE(rc.constrained);
  EXPECT_EQ(rc.dof, dof - 1);
}

}  // namespace
