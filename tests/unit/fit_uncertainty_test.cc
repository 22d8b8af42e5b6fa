// The uncertainty of a curve fit as lmfit and scipy users read it: Student's t quantile
// against printed tables, the covariance against s^2 (J^T J)^-1 from a central-difference
// Jacobian on the shipped curves, and the coverage of the 95 % intervals over noisy
// replicates of a known Wismer-Luth curve.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <string>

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

TEST(FamilyCovariance, EqualsCentralDifferenceJacobianOfTheJointFitOnTheShippedCurves) {
  const auto set = traction::calib::read_curves_csv(std::string(TRACTION_SOURCE_DIR) + "/data/soils.csv");
  const traction::calib::CalibrationResult r = traction::calib::calibrate(set);
  const fit::SubparameterCovariance& c = r.subparameter_covariance;
  ASSERT_TRUE(c.available) << c.message;
  // Variables: the B_ir not held, then the free indices; residuals over every point.
  std::vector<int> b_free;
  for (int b = 0; b < fit::SubparameterCovariance::kB; ++b)
    if (!c.held[static_cast<std::size_t>(b)]) b_free.push_back(b);
  const int p = static_cast<int>(b_free.size() + c.free_curves.size());
  auto residuals = [&](const rt::Calibration<double>& cal, const std::vector<double>& index) {
    std::vector<double> out;
    for (std::size_t j = 0; j < r.curves.size(); ++j) {
      const auto& d = set.curve(r.curves[j].label);
      const fit::Params q = cal.params_at(index[j]);
      for (std::size_t l = 0; l < d.slip.size(); ++l) out.push_back(d.kappa_prime[l] - rt::kappa_prime(q, d.slip[l]));
    }
    return out;
  };
  std::vector<double> index;
  for (const auto& cr : r.curves) index.push_back(cr.family_index);
  const std::vector<double> r0 = residuals(r.calibration, index);
  Eigen::MatrixXd J(static_cast<Eigen::Index>(r0.size()), p);
  for (int v = 0; v < p; ++v) {
    rt::Calibration<double> up = r.calibration, down = r.calibration;
    std::vector<double> iu = index, id = index;
    double h = 0.0;
    if (v < static_cast<int>(b_free.size())) {
      const int b = b_free[static_cast<std::size_t>(v)];
      h = 1e-6 * std::max(1.0, std::fabs(up.sub[b / 3][b % 3]));
      up.sub[b / 3][b % 3] += h;
      down.sub[b / 3][b % 3] -= h;
    } else {
      const auto j = static_cast<std::size_t>(c.free_curves[static_cast<std::size_t>(v) - b_free.size()]);
      h = 1e-6 * index[j];
      iu[j] += h;
      id[j] -= h;
    }
    const auto ru = residuals(up, iu), rd = residuals(down, id);
    for (std::size_t l = 0; l < r0.size(); ++l) J(static_cast<Eigen::Index>(l), v) = (ru[l] - rd[l]) / (2.0 * h);
  }
  double sse = 0.0;
  for (double e : r0) sse += e * e;
  EXPECT_EQ(c.dof, static_cast<int>(r0.size()) - p);
  const Eigen::MatrixXd ref = (J.transpose() * J).inverse() * (sse / (static_cast<double>(r0.size()) - p));
  // Row of variable v in c.matrix: B_ir at its own place, the indices after the 18.
  auto row = [&](int v) {
    return v < static_cast<int>(b_free.size()) ? static_cast<std::size_t>(b_free[static_cast<std::size_t>(v)])
                                               : static_cast<std::size_t>(fit::SubparameterCovariance::kB) +
                                                     (static_cast<std::size_t>(v) - b_free.size());
  };
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < p; ++b)
      EXPECT_NEAR(c.matrix[row(a)][row(b)], ref(a, b), 1e-4 * std::sqrt(ref(a, a) * ref(b, b))) << a << "," << b;
}

}  // namespace
