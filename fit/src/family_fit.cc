#include "traction/fit/family_fit.hpp"

#include <ceres/ceres.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>

#include "normal_equations.hpp"
#include "parameter_covariance.hpp"
#include "solver.hpp"
#include "traction/fit/thread_pool.hpp"

namespace traction::fit {

namespace {

constexpr int kP = runtime::kParamCount;
constexpr int kS = runtime::kSubparamsPerParam;
constexpr std::size_t kDenseCurves = 20;
constexpr int kSecantBracket = 40;     // halvings or doublings of an axis's step
constexpr int kSecantBisections = 12;  // then the step to 2^-12 of its bracket

// The points of one curve; parameter blocks are the six rows B_i and the curve's index.
class FamilyResiduals final : public ceres::SizedCostFunction<ceres::DYNAMIC, kS, kS, kS, kS, kS, kS, 1> {
 public:
  explicit FamilyResiduals(const IndexedCurve& c) : c_(c) { set_num_residuals(static_cast<int>(c.slip.size())); }

  bool Evaluate(double const* const* B, double* residuals, double** jacobians) const override {
    const double k = B[kP][0];
    const double pw[kS] = {1.0, k, k * k};
    // q(k) and dq/dk of eq. (24). q is summed in the power basis pw of the Jacobian
    // (d q_i / d B_ij = pw_j) rather than by Horner's rule as in Calibration::params_at:
    // the paper's family, and from it the shipped joint header, depend on this rounding.
    runtime::CurveParams<double> q{}, dq_dk{};
    for (int i = 0; i < kP; ++i) {
      q[i] = B[i][0] + B[i][1] * k + B[i][2] * k * k;
      dq_dk[i] = B[i][1] + 2.0 * B[i][2] * k;
    }
    for (std::size_t l = 0; l < c_.slip.size(); ++l) {
      const auto m = runtime::curve_jet<runtime::kJetGradient>(q, c_.slip[l]);
      const double sw = c_.weight.empty() ? 1.0 : std::sqrt(c_.weight[l]);
      residuals[l] = sw * (c_.kappa_prime[l] - m.value);
      if (jacobians == nullptr) continue;
      // d residual / d q_i
      double dq[kP];
      for (int i = 0; i < kP; ++i) dq[i] = -sw * m.dq[i];
      for (int i = 0; i < kP; ++i) {
        if (jacobians[i] == nullptr) continue;
        for (int j = 0; j < kS; ++j) jacobians[i][l * kS + static_cast<std::size_t>(j)] = dq[i] * pw[j];
      }
      if (jacobians[kP] != nullptr) {
        double dk = 0.0;
        for (int i = 0; i < kP; ++i) dk += dq[i] * dq_dk[i];
        jacobians[kP][l] = dk;
      }
    }
    // A step that sends a rate far below zero overflows exp(-b s); refusing the
    // evaluation makes Levenberg-Marquardt take a shorter step.
    for (std::size_t l = 0; l < c_.slip.size(); ++l)
      if (!std::isfinite(residuals[l])) return false;
    return true;
  }

 private:
  const IndexedCurve& c_;
};

// One curve's points in kP residuals with the same gradient and Gauss-Newton matrix at
// the estimate as its points' residuals in fit_family's cost, in the form
// parameter_covariance reads (every subparameter and the index a block of size 1:
// B_ir at i * kS + r, then k). The points' Jacobian factors through d kappa'/dq
// (G, one row per point) and dq/d(B, k) (L): J^T J = L^T (G^T G) L and
// J^T r = L^T G^T r, so G^T G = R^T R and R^T t = G^T r (gram_root) give the rows R L
// with residuals t.
// Evaluated only at the estimate, so O(points) once instead of a dense N x p Jacobian.
class NormalEquationResiduals final : public ceres::CostFunction {
 public:
  NormalEquationResiduals(const IndexedCurve& c, const runtime::Calibration<double>& cal, double* sse) {
    set_num_residuals(kP);
    mutable_parameter_block_sizes()->assign(kP * kS + 1, 1);
    const CurveSums sums = curve_sums(c, cal.params_at(c.index));
    *sse = sums.sse;
    detail::GramRoot root;
    valid_ = detail::gram_root(sums.gram, -sums.gradient, root);
    const Eigen::Matrix<double, kP, kP> R = root.rows;
    residuals_ = root.residuals;
    const double k = c.index;
    const double pw[kS] = {1.0, k, k * k};
    jacobian_.setZero();
    for (int i = 0; i < kP; ++i) {
      const double dq_dk = cal.sub[i][1] + 2.0 * cal.sub[i][2] * k;
      for (int r = 0; r < kS; ++r) jacobian_.block<kP, 1>(0, i * kS + r) = R.col(i) * pw[r];
      jacobian_.block<kP, 1>(0, kP * kS) += R.col(i) * dq_dk;
    }
  }

  bool Evaluate(double const* const* /*x*/, double* residuals, double** jacobians) const override {
    if (!valid_) return false;
    for (int a = 0; a < kP; ++a) residuals[a] = residuals_(a);
    if (jacobians == nullptr) return true;
    for (int b = 0; b <= kP * kS; ++b)
      if (double* out = jacobians[b])
        for (int a = 0; a < kP; ++a) out[a] = jacobian_(a, b);
    return true;
  }

 private:
  struct CurveSums {
    Eigen::Matrix<double, kP, kP> gram = Eigen::Matrix<double, kP, kP>::Zero();  // G^T G
    Eigen::Matrix<double, kP, 1> gradient = Eigen::Matrix<double, kP, 1>::Zero();  // sum w e d kappa'/dq = -G^T r
    double sse = 0.0;
  };

  static CurveSums curve_sums(const IndexedCurve& c, const runtime::CurveParams<double>& q) {
    CurveSums s;
    for (std::size_t l = 0; l < c.slip.size(); ++l) {
      const auto m = runtime::curve_jet<runtime::kJetGradient>(q, c.slip[l]);
      const double w = c.weight.empty() ? 1.0 : c.weight[l];
      const double e = c.kappa_prime[l] - m.value;
      const Eigen::Map<const Eigen::Matrix<double, kP, 1>> dq(m.dq);
      s.gram.selfadjointView<Eigen::Lower>().rankUpdate(dq, w);
      s.gradient += (w * e) * dq;
      s.sse += w * e * e;
    }
    s.gram = s.gram.selfadjointView<Eigen::Lower>();
    return s;
  }

  bool valid_ = false;
  Eigen::Matrix<double, kP, 1> residuals_;
  Eigen::Matrix<double, kP, kP * kS + 1> jacobian_;
};

// The step t in the bracket (lo, hi] where f changes sign (f_lo = f(lo) < 0 <= f(hi) =
// f_hi), to a bracket no wider than `width`, whose midpoint is returned: the tolerance of
// bisecting until then, in fewer evaluations. The cost along an axis is nearly quadratic
// in t, so each probe is the regula falsi in t^2 (the root itself for a quadratic cost),
// with the Illinois rule (an end kept twice has its f halved), kept width/2 inside either
// end (a probe beside the root closes the bracket from the other side with the next),
// and a bisection after two probes that together did not halve the bracket.
template <typename F>
double secant_root(const F& f, double lo, double f_lo, double hi, double f_hi, double width) {
  double mark = hi - lo;  // the width when it last halved
  int since_mark = 0, kept = 0;  // probes since; +1 / -1 the end kept by the last probes
  for (int it = 0; it < 3 * kSecantBisections && hi - lo > width; ++it) {
    double t = 0.5 * (lo + hi);
    if (since_mark < 2 && std::isfinite(f_lo) && std::isfinite(f_hi) && f_hi > f_lo) {
      const double u = lo * lo + (hi * hi - lo * lo) * (-f_lo / (f_hi - f_lo));
      t = std::clamp(std::sqrt(u), lo + 0.5 * width, hi - 0.5 * width);
    }
    const double ft = f(t);
    if (ft >= 0.0) {
      hi = t, f_hi = ft;
      if (kept < 0) f_lo *= 0.5;
      kept = -1;
    } else {
      lo = t, f_lo = ft;
      if (kept > 0) f_hi *= 0.5;
      kept = 1;
    }
    if (hi - lo <= 0.5 * mark) mark = hi - lo, since_mark = 0;
    else ++since_mark;
  }
  return 0.5 * (lo + hi);
}

// c with each principal axis (in units of the standard errors) rescaled to the step at
// which the cost, averaged over both sides, has risen by one residual variance s2
// (family_fit.hpp says why). An axis whose cost does not rise by s2 within
// 2^kSecantBracket linearised steps keeps its linearised variance.
// sse_at is called from the pool's threads at once.
Eigen::MatrixXd secant_covariance(const Eigen::MatrixXd& c, const std::function<double(const Eigen::VectorXd&)>& sse_at,
                                  double sse0, double s2, ThreadPool* pool) {
  const Eigen::Index n = c.rows();
  Eigen::VectorXd se(n);
  for (Eigen::Index a = 0; a < n; ++a) se(a) = std::sqrt(std::max(c(a, a), 0.0));
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b)
      if (se(a) > 0.0 && se(b) > 0.0) r(a, b) = c(a, b) / (se(a) * se(b));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(r);
  if (eig.info() != Eigen::Success || !(s2 > 0.0)) return c;
  const auto rise = [&](Eigen::Index e, double t) {
    const Eigen::VectorXd d = t * se.cwiseProduct(eig.eigenvectors().col(e));
    return 0.5 * (sse_at(d) + sse_at(-d)) - sse0;
  };
  // The axes are independent: each writes its own t2(e), so the matrix is the same bits
  // on any number of threads.
  Eigen::VectorXd t2 = Eigen::VectorXd::Zero(n);
  run_indexed(pool, static_cast<std::size_t>(n), [&](std::size_t axis) {
    const auto e = static_cast<Eigen::Index>(axis);
    const double lambda = eig.eigenvalues()(e);
    if (!(lambda > detail::kMinEigenRatio * eig.eigenvalues()(n - 1))) return;  // along a binding condition
    // Bracket the step by halving or doubling the linearised one (f = rise - s2 at each
    // end), then close in on it.
    double lo = std::sqrt(lambda), hi = lo, f_lo = 0.0, f_hi = 0.0;
    int steps = 0;
    const double f0 = rise(e, hi) - s2;
    if (f0 >= 0.0) {
      f_hi = f0;
      for (lo = hi / 2.0; (f_lo = rise(e, lo) - s2) >= 0.0 && steps < kSecantBracket; ++steps) hi = lo, f_hi = f_lo, lo /= 2.0;
    } else {
      f_lo = f0;
      for (hi = lo * 2.0; !((f_hi = rise(e, hi) - s2) >= 0.0) && steps < kSecantBracket; ++steps) lo = hi, f_lo = f_hi, hi *= 2.0;
    }
    if (steps == kSecantBracket) {
      t2(e) = lambda;
      return;
    }
    const double t = secant_root([&](double x) { return rise(e, x) - s2; }, lo, f_lo, hi, f_hi, std::ldexp(hi - lo, -kSecantBisections));
    t2(e) = t * t;
  });
  const Eigen::MatrixXd rs = eig.eigenvectors() * t2.asDiagonal() * eig.eigenvectors().transpose();
  const Eigen::MatrixXd scaled = se.asDiagonal() * rs * se.asDiagonal();
  return 0.5 * (scaled + scaled.transpose());  // V T V^T is symmetric only to rounding
}

// The covariance problem of family_covariance: one NormalEquationResiduals per curve
// over the blocks B_ir (i * kS + r), then the curves' indices.
struct CovarianceProblem {
  std::vector<double> x = std::vector<double>(SubparameterCovariance::kB);
  std::vector<double> index;
  std::unique_ptr<ceres::Problem> problem;
  std::vector<double*> blocks;
  std::vector<bool> fixed;
  double sse = 0.0;
  int points = 0;
};

// The problem for `curves` at `cal`, out's held subparameters and free curves; false
// (with out.message) for a curve that does not fit the family's ranges.
bool covariance_problem(const std::vector<IndexedCurve>& curves, const runtime::Calibration<double>& cal,
                        const std::array<bool, kP>& fixed_rows, CovarianceProblem& p, SubparameterCovariance& out) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  p.problem = std::make_unique<ceres::Problem>(po);
  for (int i = 0; i < kP; ++i) {
    const bool zero_row = cal.sub[i][0] == 0.0 && cal.sub[i][1] == 0.0 && cal.sub[i][2] == 0.0;
    for (int r = 0; r < kS; ++r) {
      const auto b = static_cast<std::size_t>(i * kS + r);
      p.x[b] = cal.sub[i][r];
      out.held[b] = zero_row || fixed_rows[static_cast<std::size_t>(i)];
      p.blocks.push_back(&p.x[b]);
      p.fixed.push_back(out.held[b]);
    }
  }
  p.index.resize(curves.size());
  std::vector<double*> args(p.blocks);
  args.push_back(nullptr);
  for (std::size_t j = 0; j < curves.size(); ++j) {
    const IndexedCurve& c = curves[j];
    if (c.slip.size() != c.kappa_prime.size() || (!c.weight.empty() && c.weight.size() != c.slip.size()) ||
        !(c.index >= 1.0 && c.index <= cal.n)) {
      out.message = "a curve has mismatched points or an index outside [1, n]";
      return false;
    }
    p.index[j] = c.index;
    args.back() = &p.index[j];
    double sse = 0.0;
    p.problem->AddResidualBlock(new NormalEquationResiduals(c, cal, &sse), nullptr, args);
    p.sse += sse;
    p.points += static_cast<int>(c.slip.size());
    // An index at an end of [1, n] is at a bound; a fixed one is no variable.
    if (c.free_index && c.index > 1.0 && c.index < cal.n) out.free_curves.push_back(static_cast<int>(j));
  }
  for (std::size_t j = 0; j < curves.size(); ++j) {
    p.blocks.push_back(&p.index[j]);
    p.fixed.push_back(std::find(out.free_curves.begin(), out.free_curves.end(), static_cast<int>(j)) == out.free_curves.end());
  }
  return true;
}

std::vector<detail::LinearInequality> linear_inequalities(const std::vector<LinearCondition>& conditions,
                                                          std::size_t blocks) {
  std::vector<detail::LinearInequality> linear;
  for (const LinearCondition& c : conditions) {
    detail::LinearInequality l;
    l.gradient.assign(c.d_sub.begin(), c.d_sub.end());
    l.gradient.resize(blocks, 0.0);  // the family's conditions do not involve the curve indices
    l.slack = c.slack;
    linear.push_back(std::move(l));
  }
  return linear;
}

// The cost at the estimate moved by delta over the variables `keep` (B_ir at
// i * kS + r, then kB + j for curve j's index), for secant_covariance's many
// evaluations. A curve of many points is summed over slip bins: in each, the change
// of the curve Delta(s) = kappa'(s; q moved) - kappa'(s; q) is interpolated at
// kNodes Chebyshev nodes, and with the points' moments in u = (s - centre) / half-width,
// W_p = sum w u^p and E_p = sum w e u^p (e the residual at the estimate),
//   sse(moved) - sse = sum w (Delta^2 - 2 e Delta) = sum_pr a_p a_r W_(p+r) - 2 sum_p a_p E_p.
// The interpolation's relative error is below (b h)^kNodes / (2^(kNodes-1) kNodes!) for
// a rate b and half-width h (4e-11 at b h = 0.2), far below the secant's tolerance, and
// the change is summed directly, not as a difference of two large costs.
class MovedCost {
 public:
  static constexpr int kNodes = 7;
  static constexpr int kBins = 256;
  static constexpr std::size_t kBinnedPoints = 8 * kNodes * kBins;  // fewer points: summed as they are

  MovedCost(const std::vector<IndexedCurve>& curves, const runtime::Calibration<double>& cal,
            const std::vector<double>& index, std::vector<std::size_t> keep)
      : curves_(curves), cal_(cal), index_(index), keep_(std::move(keep)), binned_(curves.size()) {
    for (int m = 0; m < kNodes; ++m) node_[m] = std::cos(std::acos(-1.0) * (2.0 * m + 1.0) / (2.0 * kNodes));
    Eigen::Matrix<double, kNodes, kNodes> vandermonde;
    for (int m = 0; m < kNodes; ++m)
      for (int p = 0; p < kNodes; ++p) vandermonde(m, p) = std::pow(node_[m], p);
    to_monomial_ = vandermonde.inverse();
    for (std::size_t j = 0; j < curves.size(); ++j) {
      const runtime::CurveParams<double> q = cal.params_at(index[j]);
      const IndexedCurve& c = curves[j];
      double curve_sse = 0.0;
      for (std::size_t l = 0; l < c.slip.size(); ++l) {
        const double e = c.kappa_prime[l] - runtime::kappa_prime(q, c.slip[l]);
        curve_sse += weight(c, l) * e * e;
      }
      sse_ += curve_sse;
      if (c.slip.size() >= kBinnedPoints) bin(j, q);
      if (!binned_[j].bins.empty()) binned_sse_ += curve_sse;
    }
  }

  double at_estimate() const { return sse_; }

  double operator()(const Eigen::VectorXd& delta) const {
    runtime::Calibration<double> moved = cal_;
    std::vector<double> k = index_;
    for (std::size_t a = 0; a < keep_.size(); ++a) {
      const std::size_t v = keep_[a];
      if (v < static_cast<std::size_t>(SubparameterCovariance::kB)) moved.sub[v / kS][v % kS] += delta(static_cast<Eigen::Index>(a));
      else k[v - SubparameterCovariance::kB] += delta(static_cast<Eigen::Index>(a));
    }
    double direct = 0.0, change = 0.0;
    for (std::size_t j = 0; j < curves_.size(); ++j) {
      const runtime::CurveParams<double> q = moved.params_at(k[j]);
      const IndexedCurve& c = curves_[j];
      if (binned_[j].bins.empty()) {
        for (std::size_t l = 0; l < c.slip.size(); ++l) {
          const double e = c.kappa_prime[l] - runtime::kappa_prime(q, c.slip[l]);
          direct += weight(c, l) * e * e;
        }
        continue;
      }
      for (const Bin& b : binned_[j].bins) change += bin_change(b, q);
    }
    return direct + binned_sse_ + change;
  }

 private:
  struct Bin {
    std::array<double, kNodes> slip{}, base{};  // the nodes' slips and kappa'(s; q) there
    std::array<double, 2 * kNodes - 1> w{};     // W_p
    std::array<double, kNodes> e{};             // E_p
  };
  struct BinnedCurve {
    std::vector<Bin> bins;
  };

  static double weight(const IndexedCurve& c, std::size_t l) { return c.weight.empty() ? 1.0 : c.weight[l]; }

  void bin(std::size_t j, const runtime::CurveParams<double>& q) {
    const IndexedCurve& c = curves_[j];
    const auto [lo, hi] = std::minmax_element(c.slip.begin(), c.slip.end());
    const double half = (*hi - *lo) / (2.0 * kBins);
    if (!(half > 0.0)) return;
    std::vector<Bin> bins(kBins);
    for (int b = 0; b < kBins; ++b)
      for (int m = 0; m < kNodes; ++m) {
        bins[b].slip[m] = *lo + half * (2.0 * b + 1.0 + node_[m]);
        bins[b].base[m] = runtime::kappa_prime(q, bins[b].slip[m]);
      }
    for (std::size_t l = 0; l < c.slip.size(); ++l) {
      const int b = std::min(kBins - 1, static_cast<int>((c.slip[l] - *lo) / (2.0 * half)));
      const double u = (c.slip[l] - *lo) / half - (2.0 * b + 1.0);
      const double w = weight(c, l), we = w * (c.kappa_prime[l] - runtime::kappa_prime(q, c.slip[l]));
      double up = 1.0;
      for (int p = 0; p < 2 * kNodes - 1; ++p, up *= u) {
        bins[b].w[p] += w * up;
        if (p < kNodes) bins[b].e[p] += we * up;
      }
    }
    for (const Bin& b : bins)
      if (b.w[0] > 0.0) binned_[j].bins.push_back(b);
  }

  double bin_change(const Bin& b, const runtime::CurveParams<double>& q) const {
    Eigen::Matrix<double, kNodes, 1> d;
    for (int m = 0; m < kNodes; ++m) d(m) = runtime::kappa_prime(q, b.slip[m]) - b.base[m];
    const Eigen::Matrix<double, kNodes, 1> a = to_monomial_ * d;
    double change = 0.0;
    for (int p = 0; p < kNodes; ++p) {
      double square = 0.0;
      for (int r = 0; r < kNodes; ++r) square += a(r) * b.w[p + r];
      change += a(p) * (square - 2.0 * b.e[p]);
    }
    return change;
  }

  const std::vector<IndexedCurve>& curves_;
  const runtime::Calibration<double>& cal_;
  const std::vector<double>& index_;
  std::vector<std::size_t> keep_;
  std::vector<BinnedCurve> binned_;
  std::array<double, kNodes> node_{};
  Eigen::Matrix<double, kNodes, kNodes> to_monomial_;
  double sse_ = 0.0;         // at the estimate
  double binned_sse_ = 0.0;  // of it, the binned curves'
};

// out.matrix (the secant covariance), out.linearised and out.first_order from the
// linearised covariance `cov` over B and the free indices.
void rescale_covariance(const std::vector<IndexedCurve>& curves, const runtime::Calibration<double>& cal,
                        const std::vector<double>& index, const detail::ParameterCovariance& cov, ThreadPool* pool,
                        SubparameterCovariance& out) {
  constexpr int kB = SubparameterCovariance::kB;
  // The matrix over B and the free indices only (the fixed indices are no variables).
  std::vector<std::size_t> keep;
  for (std::size_t b = 0; b < static_cast<std::size_t>(kB); ++b) keep.push_back(b);
  for (int j : out.free_curves) keep.push_back(static_cast<std::size_t>(kB + j));
  const auto nk = static_cast<Eigen::Index>(keep.size());
  Eigen::MatrixXd linearised(nk, nk);
  for (Eigen::Index a = 0; a < nk; ++a)
    for (Eigen::Index b = 0; b < nk; ++b)
      linearised(a, b) = cov.covariance[keep[static_cast<std::size_t>(a)]][keep[static_cast<std::size_t>(b)]];
  const MovedCost cost(curves, cal, index, keep);
  const Eigen::MatrixXd c =
      secant_covariance(linearised, [&](const Eigen::VectorXd& d) { return cost(d); }, cost.at_estimate(), out.residual_variance, pool);
  out.matrix.assign(keep.size(), std::vector<double>(keep.size(), 0.0));
  out.linearised = out.matrix;
  for (Eigen::Index a = 0; a < nk; ++a)
    for (Eigen::Index b = 0; b < nk; ++b) {
      out.matrix[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = c(a, b);
      out.linearised[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = linearised(a, b);
    }
  for (std::size_t b = 0; b < static_cast<std::size_t>(kB); ++b) {
    const auto a = static_cast<Eigen::Index>(b);
    const double ratio = linearised(a, a) > 0.0 ? std::sqrt(c(a, a) / linearised(a, a)) : 1.0;
    out.first_order[b] = !out.held[b] && ratio >= 1.0 / SubparameterCovariance::kFirstOrderFactor &&
                         ratio <= SubparameterCovariance::kFirstOrderFactor;
  }
}

}  // namespace

SubparameterCovariance family_covariance(const std::vector<IndexedCurve>& curves,
                                         const runtime::Calibration<double>& cal,
                                         const std::vector<LinearCondition>& conditions,
                                         const std::array<bool, kP>& fixed_rows, ThreadPool* pool) {
  SubparameterCovariance out;
  CovarianceProblem p;
  if (!covariance_problem(curves, cal, fixed_rows, p, out)) return out;
  const detail::ConstrainedCovariance cc = detail::constrained_parameter_covariance(
      *p.problem, p.blocks, p.fixed, linear_inequalities(conditions, p.blocks.size()), p.sse, p.points,
      SubparameterCovariance::kBindingDisplacement);
  out.dof = cc.dof;
  out.residual_variance = cc.residual_variance;
  out.constrained = !cc.binding.empty();
  out.held_se = cc.held;
  out.binding_rank = cc.rank;
  for (std::size_t a = 0; a < cc.binding.size(); ++a)
    out.binding.push_back({conditions[static_cast<std::size_t>(cc.binding[a])], cc.multiplier[a]});
  out.available = cc.covariance.available;
  out.message = cc.covariance.message;
  if (out.available) rescale_covariance(curves, cal, p.index, cc.covariance, pool, out);
  return out;
}

FamilyFitSummary fit_family(const std::vector<IndexedCurve>& curves,
                            const runtime::Calibration<double>& start, const FamilyFitOptions& o) {
  FamilyFitSummary out;
  out.calibration = start;
  std::size_t points = 0;
  for (const IndexedCurve& c : curves) {
    if (c.slip.size() != c.kappa_prime.size() || (!c.weight.empty() && c.weight.size() != c.slip.size()) ||
        !std::isfinite(c.index) || c.index < 1.0 || c.index > start.n) {
      out.message = "a curve has mismatched points or an index outside [1, n]";
      return out;
    }
    points += c.slip.size();
  }
  if (std::string why; !o.IsValid(&why)) {
    out.message = "invalid options: " + why;
    return out;
  }
  if (curves.size() < 3 || points <= static_cast<std::size_t>(kP * kS)) {
    out.message = "too few curves or points for 18 subparameters";
    return out;
  }
  double B[kP][kS];
  for (int i = 0; i < kP; ++i)
    for (int j = 0; j < kS; ++j) B[i][j] = start.sub[i][j];

  std::vector<double> index(curves.size());
  ceres::Problem problem;
  for (std::size_t j = 0; j < curves.size(); ++j) {
    index[j] = curves[j].index;
    problem.AddResidualBlock(new FamilyResiduals(curves[j]), nullptr, B[0], B[1], B[2], B[3], B[4], B[5], &index[j]);
    if (curves[j].free_index) {
      problem.SetParameterLowerBound(&index[j], 0, 1.0);
      problem.SetParameterUpperBound(&index[j], 0, static_cast<double>(start.n));
    } else {
      problem.SetParameterBlockConstant(&index[j]);
    }
  }
  for (int i = 0; i < kP; ++i) {
    const bool zero_row = B[i][0] == 0.0 && B[i][1] == 0.0 && B[i][2] == 0.0;
    if (zero_row || o.fixed_rows[i]) problem.SetParameterBlockConstant(B[i]);
  }
  // Each curve's index enters only its own residuals: above a few curves the Schur
  // complement eliminates them, so the cost stays linear in the number of curves.
  const ceres::Solver::Options so =
      detail::levenberg_marquardt(o.solver, curves.size() > kDenseCurves ? ceres::DENSE_SCHUR : ceres::DENSE_QR);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  for (int i = 0; i < kP; ++i)
    for (int j = 0; j < kS; ++j) out.calibration.sub[i][j] = B[i][j];
  out.index = index;
  out.termination = detail::termination_of(summary.termination_type);
  out.message = summary.message;
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  return out;
}

}  // namespace traction::fit
