// family_covariance accumulates J^T J and J^T r per curve from d kappa'/dq and hands
// them on in a few rows per curve: its linearised covariance must be the dense form,
// s^2 (J^T J)^-1 from the N x p Jacobian of every point, to rounding.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "curve_corpus.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/fit/family_fit.hpp"

namespace {

namespace fit = traction::fit;
namespace rt = traction::runtime;

// s^2 (J^T J)^-1 over the free B_ir (in order) and the free indices, J written out
// point by point with the model's derivatives in q by hand.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> dense_covariance(const std::vector<fit::IndexedCurve>& curves, const rt::Calibration<double>& cal,
                                 const fit::SubparameterCovariance& c, std::vector<std::size_t>& rows) {
  std::vector<int> b_free;
  for (int b = 0; b < fit::SubparameterCovariance::kB; ++b)
    if (!c.held[static_cast<std::size_t>(b)]) b_free.push_back(b), rows.push_back(static_cast<std::size_t>(b));
  for (std::size_t e = 0; e < c.free_curves.size(); ++e) rows.push_back(fit::SubparameterCovariance::kB + e);
  const auto p = static_cast<Eigen::Index>(rows.size());
  std::size_t n = 0;
  for (const auto& cu : curves) n += cu.slip.size();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), p);
  double sse = 0.0;
  Eigen::Index row = 0;
  for (std::size_t j = 0; j < curves.size(); ++j) {
    const double k = curves[j].index;
    const rt::CurveParams<double> q = cal.params_at(k);
    const double pw[3] = {1.0, k, k * k};
    double dq_dk[rt::kParamCount];
    for (int i = 0; i < rt::kParamCount; ++i) dq_dk[i] = cal.sub[i][1] + 2.0 * cal.sub[i][2] * k;
    const auto free_at = std::find(c.free_curves.begin(), c.free_curves.end(), static_cast<int>(j));
    for (std::size_t l = 0; l < curves[j].slip.size(); ++l, ++row) {
      const double s = curves[j].slip[l];
      const double e0 = std::exp(-q.b0 * s), e1 = std::exp(-q.b1 * s);
      const double dq[rt::kParamCount] = {1.0, -e0, q.c0 * s * e0, -e1, q.c1 * s * e1, -s};
      const double e = curves[j].kappa_prime[l] - (q.a0 - q.c0 * e0 - q.c1 * e1 - q.d * s);
      sse += e * e;
      for (std::size_t v = 0; v < b_free.size(); ++v)
        J(row, static_cast<Eigen::Index>(v)) = dq[b_free[v] / 3] * pw[b_free[v] % 3];
      if (free_at != c.free_curves.end()) {
        double dk = 0.0;
        for (int i = 0; i < rt::kParamCount; ++i) dk += dq[i] * dq_dk[i];
        J(row, static_cast<Eigen::Index>(b_free.size() + (free_at - c.free_curves.begin()))) = dk;
      }
    }
  }
  // Scaled to unit columns before the inverse, as the rank test scales them; twice: by
  // the normal equations and by Householder QR, whose difference is the dense form's own
  // rounding (it grows with the condition number of J).
  const Eigen::VectorXd d = J.colwise().norm().cwiseInverse().transpose();
  const Eigen::MatrixXd Js = J * d.asDiagonal();
  const Eigen::MatrixXd normal = (Js.transpose() * Js).ldlt().solve(Eigen::MatrixXd::Identity(p, p));
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Js);
  const Eigen::MatrixXd R = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd Ri = R.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(p, p));
  const double s2 = sse / (static_cast<double>(n) - static_cast<double>(p));
  return {d.asDiagonal() * normal * d.asDiagonal() * s2, d.asDiagonal() * (Ri * Ri.transpose()) * d.asDiagonal() * s2};
}

// The largest |C_ab - D_ab| / sqrt(D_aa D_bb) over the rows of `rows`.
double largest_difference(const std::vector<std::vector<double>>& c, const Eigen::MatrixXd& ref,
                          const std::vector<std::size_t>& rows) {
  double worst = 0.0;
  for (Eigen::Index a = 0; a < ref.rows(); ++a)
    for (Eigen::Index b = 0; b < ref.cols(); ++b)
      worst = std::max(worst, std::fabs(c[rows[static_cast<std::size_t>(a)]][rows[static_cast<std::size_t>(b)]] - ref(a, b)) /
                                  std::sqrt(ref(a, a) * ref(b, b)));
  return worst;
}

std::vector<std::vector<double>> as_rows(const Eigen::MatrixXd& m, std::size_t size, const std::vector<std::size_t>& rows) {
  std::vector<std::vector<double>> out(size, std::vector<double>(size, 0.0));
  for (Eigen::Index a = 0; a < m.rows(); ++a)
    for (Eigen::Index b = 0; b < m.cols(); ++b) out[rows[static_cast<std::size_t>(a)]][rows[static_cast<std::size_t>(b)]] = m(a, b);
  return out;
}

// The joint family of a calibrated corpus set, and its curves at their indices, with
// `repeat` copies of each point (rows of a larger file: the same optimum).
std::vector<fit::IndexedCurve> calibrated_curves(const traction::corpus::GeneratedSet& g, int repeat,
                                                 rt::Calibration<double>& cal) {
  traction::calib::CalibrationOptions o;
  o.model = rt::CurveModel::kTwoExponential;
  const traction::calib::CalibrationResult r = traction::calib::calibrate(g.set, o);
  cal = r.calibration;
  std::vector<fit::IndexedCurve> curves;
  if (!r.ok) return curves;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const auto& d = g.set.curve(r.curves[j].label);
    fit::IndexedCurve c{{}, {}, r.curves[j].family_index, j > 0 && j + 1 < r.curves.size(), {}};
    for (int t = 0; t < repeat; ++t) {
      c.slip.insert(c.slip.end(), d.slip.begin(), d.slip.end());
      c.kappa_prime.insert(c.kappa_prime.end(), d.kappa_prime.begin(), d.kappa_prime.end());
    }
    curves.push_back(std::move(c));
  }
  return curves;
}

// Within the dense form's own rounding: measured 0.4 to 1.9 times the difference of its
// two computations (1e-10 to 1.2e-9 relative) on five of these sets, and 11.1 times
// (5.2e-6 against 4.7e-7 and 5.7e-6 from the QR form) on the close Wismer-Luth set at full
// precision, where the per-curve 6 x 6 sums are near singular (one exponential, the
// second term's columns collinear with a0's): the sums' rounding grows with the
// condition number of G^T G, the QR form's with its square root.
TEST(FamilyCovarianceSums, LinearisedCovarianceIsTheDenseJacobiansOnCorpusSets) {
  int compared = 0;
  for (int index = 0; index < 40 && compared < 6; ++index) {
    const traction::corpus::GeneratedSet g = traction::corpus::generate_set(2024, index);
    if (g.expect != traction::corpus::Expect::kCalibrate) continue;
    rt::Calibration<double> cal{};
    const std::vector<fit::IndexedCurve> curves = calibrated_curves(g, index % 2 == 0 ? 1 : 50, cal);
    if (curves.empty()) continue;
    const fit::SubparameterCovariance c = fit::family_covariance(curves, cal);
    // Close neighbours can leave a curve's index unidentifiable; that is said, not compared.
    if (!c.available) {
      EXPECT_NE(c.message.find("rank-deficient"), std::string::npos) << g.describe() << ": " << c.message;
      continue;
    }
    std::vector<std::size_t> rows;
    const auto [normal, qr] = dense_covariance(curves, cal, c, rows);
    const double own = largest_difference(as_rows(qr, c.linearised.size(), rows), normal, rows);
    EXPECT_LE(largest_difference(c.linearised, normal, rows), 12.0 * own + 1e-12) << g.describe();
    EXPECT_LT(largest_difference(c.linearised, normal, rows), 1e-4) << g.describe();
    ++compared;
  }
  EXPECT_EQ(compared, 6);
}

}  // namespace

namespace {

// sum (kappa' - kappa'(s; q(k_j + dk_j; B + dB)))^2 over every point, by hand.
double direct_sse(const std::vector<fit::IndexedCurve>& curves, const rt::Calibration<double>& cal,
                  const std::vector<int>& free_curves, const Eigen::VectorXd& delta) {
  rt::Calibration<double> moved = cal;
  for (int v = 0; v < fit::SubparameterCovariance::kB; ++v) moved.sub[v / 3][v % 3] += delta(v);
  double sse = 0.0;
  for (std::size_t j = 0; j < curves.size(); ++j) {
    double k = curves[j].index;
    const auto at = std::find(free_curves.begin(), free_curves.end(), static_cast<int>(j));
    if (at != free_curves.end()) k += delta(fit::SubparameterCovariance::kB + (at - free_curves.begin()));
    const rt::CurveParams<double> q = moved.params_at(k);
    for (std::size_t l = 0; l < curves[j].slip.size(); ++l) {
      const double s = curves[j].slip[l];
      const double e = curves[j].kappa_prime[l] - (q.a0 - q.c0 * std::exp(-q.b0 * s) - q.c1 * std::exp(-q.b1 * s) - q.d * s);
      sse += e * e;
    }
  }
  return sse;
}

// The secant covariance of curves with many points (summed over slip bins) scales each
// principal axis of the linearised one to the step at which the cost, summed over
// every point, rises by one residual variance: measured within 4.5e-4 of it (the
// bisection stops at 2^-12 of its bracket).
TEST(FamilyCovarianceSums, SecantStepsRaiseTheCostOfEveryPointByOneResidualVariance) {
  const traction::corpus::GeneratedSet g = traction::corpus::generate_set(2024, 1);
  ASSERT_EQ(g.expect, traction::corpus::Expect::kCalibrate);
  rt::Calibration<double> cal{};
  std::vector<fit::IndexedCurve> curves = calibrated_curves(g, 1, cal);
  ASSERT_FALSE(curves.empty());
  // 16 000 irregular, rounded, noisy points per curve around the corpus curve's family curve.
  traction::corpus::Random random(7);
  for (auto& c : curves) {
    const rt::CurveParams<double> q = cal.params_at(c.index);
    const double lo = c.slip.front(), hi = c.slip.back();
    c.slip.clear();
    c.kappa_prime.clear();
    for (int l = 0; l < 16000; ++l) {
      const double s = std::round(random.uniform(lo, hi) * 1e5) / 1e5;
      c.slip.push_back(s);
      c.kappa_prime.push_back(std::round((rt::kappa_prime(q, s) + 0.003 * random.normal()) * 1e5) / 1e5);
    }
  }
  const fit::SubparameterCovariance c = fit::family_covariance(curves, cal);
  ASSERT_TRUE(c.available) << c.message;
  const auto n = static_cast<Eigen::Index>(c.linearised.size());
  Eigen::MatrixXd lin(n, n), sec(n, n);
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b) {
      lin(a, b) = c.linearised[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
      sec(a, b) = c.matrix[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)];
    }
  Eigen::VectorXd se = lin.diagonal().cwiseMax(0.0).cwiseSqrt(), inv = se;
  for (Eigen::Index a = 0; a < n; ++a) inv(a) = se(a) > 0.0 ? 1.0 / se(a) : 0.0;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(inv.asDiagonal() * lin * inv.asDiagonal());
  const double sse0 = direct_sse(curves, cal, c.free_curves, Eigen::VectorXd::Zero(n));
  int axes = 0;
  double worst = 0.0;
  for (Eigen::Index e = 0; e < n; ++e) {
    if (!(eig.eigenvalues()(e) > 1e-14 * eig.eigenvalues()(n - 1))) continue;
    const Eigen::VectorXd v = eig.eigenvectors().col(e);
    const double t2 = v.dot(inv.asDiagonal() * sec * inv.asDiagonal() * v);
    const Eigen::VectorXd d = std::sqrt(t2) * se.cwiseProduct(v);
    const double rise = 0.5 * (direct_sse(curves, cal, c.free_curves, d) + direct_sse(curves, cal, c.free_curves, -d)) - sse0;
    worst = std::max(worst, std::fabs(rise / c.residual_variance - 1.0));
    ++axes;
  }
  EXPECT_GE(axes, 15);
  EXPECT_LT(worst, 1e-3);
}

}  // namespace
