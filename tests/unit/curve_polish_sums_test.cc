// On a curve of many points fit_curve's polish and covariance see the points through
// their normal equations (fit/src/normal_equations.hpp): its optimum must be the
// all-points least-squares optimum and its covariance the dense Jacobian's. Both are
// computed here on their own: Levenberg-Marquardt on the N x p Jacobian by Householder
// QR, the model's derivatives written by hand.

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "curve_corpus.hpp"
#include "traction/fit/curve_fit.hpp"
#include "../test_size.hpp"

namespace {

namespace fit = traction::fit;
namespace rt = traction::runtime;
using traction::corpus::Random;

struct Points {
  std::vector<double> s, y;
};

// 20 000 points of a corpus curve's true function over its own slip range: irregular
// slips rounded to 5 decimals, every tenth slip twice (ties), kappa' with noise 0.004
// rounded to 4 decimals, in random order.
Points large_points(const traction::corpus::GeneratedCurve& g, Random& random) {
  const auto [lo, hi] = std::minmax_element(g.slip.begin(), g.slip.end());
  constexpr int kCells = 18000;
  struct Row {
    double order, s, y;
  };
  std::vector<Row> rows;
  for (int l = 0; l < kCells; ++l) {
    const double s = std::round((*lo + (*hi - *lo) * (l + random.uniform(0.05, 0.95)) / kCells) * 1e5) / 1e5;
    for (int k = 0; k < (l % 9 == 0 ? 2 : 1); ++k)
      rows.push_back({random.uniform(), s, std::round((g.truth(s) + 0.004 * random.normal()) * 1e4) / 1e4});
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.order < b.order; });
  Points p;
  for (const Row& r : rows) p.s.push_back(r.s), p.y.push_back(r.y);
  return p;
}

// Residuals r = y - kappa'(s; q) and their Jacobian in the parameters `free`.
double residuals(const rt::CurveParams<double>& q, const Points& p, const std::vector<int>& free, Eigen::VectorXd& r,
                 Eigen::MatrixXd& J) {
  const auto n = static_cast<Eigen::Index>(p.s.size());
  r.resize(n);
  J.resize(n, static_cast<Eigen::Index>(free.size()));
  for (Eigen::Index j = 0; j < n; ++j) {
    const double s = p.s[static_cast<std::size_t>(j)];
    const double e0 = std::exp(-q.b0 * s), e1 = std::exp(-q.b1 * s);
    const double df[rt::kParamCount] = {1.0, -e0, q.c0 * s * e0, -e1, q.c1 * s * e1, -s};
    r(j) = p.y[static_cast<std::size_t>(j)] - (q.a0 - q.c0 * e0 - q.c1 * e1 - q.d * s);
    for (std::size_t v = 0; v < free.size(); ++v) J(j, static_cast<Eigen::Index>(v)) = -df[free[v]];
  }
  return 0.5 * r.squaredNorm();
}

// s^2 (J^T J)^-1 at q over the parameters `free`, twice: by Householder QR and by the
// normal equations, whose difference is the dense form's own rounding.
struct DenseCovariance {
  Eigen::MatrixXd qr, normal;
};
DenseCovariance dense_covariance(const rt::CurveParams<double>& q, const Points& p, const std::vector<int>& free) {
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  const double cost = residuals(q, p, free, r, J);
  const auto m = static_cast<Eigen::Index>(free.size());
  const double s2 = 2.0 * cost / static_cast<double>(J.rows() - m);
  const Eigen::VectorXd d = J.colwise().norm().cwiseInverse().transpose();
  const Eigen::MatrixXd Js = J * d.asDiagonal();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(m, m);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Js);
  const Eigen::MatrixXd R = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd Ri = R.triangularView<Eigen::Upper>().solve(I);
  return {s2 * d.asDiagonal() * (Ri * Ri.transpose()) * d.asDiagonal(),
          s2 * d.asDiagonal() * (Js.transpose() * Js).ldlt().solve(I) * d.asDiagonal()};
}

struct Optimum {
  rt::CurveParams<double> q{};
  double cost = 0.0;  // 1/2 sum r^2
};

// Levenberg-Marquardt from `start` in the parameters `free`, each step the least-squares
// solution of [J; sqrt(mu) D] by Householder QR, until the cost stops falling.
Optimum dense_optimum(const rt::CurveParams<double>& start, const Points& p, const std::vector<int>& free) {
  Optimum out{start, 0.0};
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  out.cost = residuals(out.q, p, free, r, J);
  const auto m = static_cast<Eigen::Index>(free.size());
  double mu = 1e-6;
  for (int it = 0, rejected = 0; it < 500 && rejected < 30; ++it) {
    const Eigen::VectorXd d = J.colwise().norm().transpose();
    Eigen::MatrixXd A(J.rows() + m, m);
    A << J, std::sqrt(mu) * Eigen::MatrixXd(d.asDiagonal());
    Eigen::VectorXd b = Eigen::VectorXd::Zero(J.rows() + m);
    b.head(J.rows()) = -r;
    const Eigen::VectorXd step = A.householderQr().solve(b);
    rt::CurveParams<double> trial = out.q;
    for (Eigen::Index v = 0; v < m; ++v) trial[free[static_cast<std::size_t>(v)]] += step(v);
    Eigen::VectorXd r2;
    Eigen::MatrixXd J2;
    const double cost = residuals(trial, p, free, r2, J2);
    if (cost < out.cost) {
      out.q = trial, out.cost = cost, r = r2, J = J2, mu = std::max(mu / 10.0, 1e-12), rejected = 0;
    } else {
      mu *= 10.0, ++rejected;
    }
  }
  return out;
}

// The largest |C_ab - D_ab| / sqrt(D_aa D_bb).
double largest_difference(const fit::CurveFitSummary& f, const Eigen::MatrixXd& ref, const std::vector<int>& free) {
  double worst = 0.0;
  for (std::size_t a = 0; a < free.size(); ++a)
    for (std::size_t b = 0; b < free.size(); ++b) {
      const auto ia = static_cast<Eigen::Index>(a), ib = static_cast<Eigen::Index>(b);
      worst = std::max(worst, std::fabs(f.covariance[free[a]][free[b]] - ref(ia, ib)) / std::sqrt(ref(ia, ia) * ref(ib, ib)));
    }
  return worst;
}

// Corpus curves of all five source models, both curve models. Measured: with two
// exponentials fit_curve's parameters within 1.3e-8 standard errors of the optimum's and
// its cost never above it (the dense polish on the same points: 3e-6 and 7e-11 residual
// variances above); the linear model's polish stops in its flat valleys by its
// tolerances 4e-5 to 8.8e-3 residual variances above, as the dense polish does (the same
// figures to 1e-5). The covariance at the fit's parameters is within 3.7 times the
// dense form's own rounding (QR against the normal equations: both are sums of squares)
// plus 1e-12 of the standard errors.
TEST(CurvePolishSums, OptimumAndCovarianceAreTheDenseAllPointsOnesOnALargeNoisyInput) {
  Random random(24);
  int compared = 0;
  const int curves = traction::test::test_size(10, 2);  // the first two: one of each model
  for (int index = 0; index < curves; ++index) {
    const traction::corpus::GeneratedCurve g = traction::corpus::generate_curve(2412, index);
    const Points p = large_points(g, random);
    fit::CurveFitOptions o;
    const bool linear = index % 2 == 1;
    o.model = linear ? rt::CurveModel::kTwoExponentialLinear : rt::CurveModel::kTwoExponential;
    const fit::CurveFitSummary f = fit::fit_curve(p.s, p.y, {}, o);
    ASSERT_TRUE(f.usable()) << g.describe() << ": " << f.message;
    std::vector<int> free;
    for (int i = 0; i < rt::kParamCount; ++i)
      if (f.is_free(i)) free.push_back(i);
    const Optimum ref = dense_optimum(f.params, p, free);
    const DenseCovariance at_ref = dense_covariance(ref.q, p, free);
    const double s2 = 2.0 * ref.cost / static_cast<double>(p.s.size() - free.size());
    const double above = (f.final_cost - ref.cost) / s2;
    double moved = 0.0;
    for (std::size_t v = 0; v < free.size(); ++v) {
      const auto iv = static_cast<Eigen::Index>(v);
      moved = std::max(moved, std::fabs(f.params[free[v]] - ref.q[free[v]]) / std::sqrt(at_ref.qr(iv, iv)));
    }
    std::printf("%-22s %-56s %s, %d iterations: cost +%.2e s2, params %.2e SE", rt::model_name(o.model),
                g.truth.describe().c_str(), fit::to_string(f.termination), f.iterations, above, moved);
    EXPECT_LT(above, linear ? 1.2e-2 : 1e-10) << g.describe();
    if (!linear) {
      EXPECT_LT(moved, 1e-7) << g.describe();
    }
    if (f.covariance_available) {
      const DenseCovariance c = dense_covariance(f.params, p, free);
      double rounding = 0.0;
      for (Eigen::Index a = 0; a < c.qr.rows(); ++a)
        for (Eigen::Index b = 0; b < c.qr.cols(); ++b)
          rounding = std::max(rounding, std::fabs(c.qr(a, b) - c.normal(a, b)) / std::sqrt(c.qr(a, a) * c.qr(b, b)));
      const double diff = largest_difference(f, c.qr, free);
      std::printf(", covariance %.2e (dense rounding %.2e)", diff, rounding);
      EXPECT_LT(diff, 4.0 * rounding + 1e-12) << g.describe();
      ++compared;
    }
    std::printf("\n");
  }
  EXPECT_GE(compared, traction::test::test_size(5, 1));
}

}  // namespace
