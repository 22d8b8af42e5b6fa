#include "traction/fit/field_fit.hpp"

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>

#include "kappa_cost.hpp"
#include "normal_equations.hpp"
#include "parameter_covariance.hpp"
#include "points.hpp"
#include "solver.hpp"

namespace traction::fit {

namespace {

using runtime::Calibration;

// Slip bins for the start of a large fit: far more than the curve has features, so
// that the binned optimum is within a fraction of a standard error of the full one.
constexpr int kStartBins = 1024;

using detail::Data;

constexpr int kP = runtime::kParamCount;

// ---- Family mode cost: kappa(s) = kappa'(s; q(k)) - rho_e ---------------------------
//
// The two-exponential residual and its exact derivatives are the library's
// (KappaResiduals, reference parametrisation with a0 - rho_e in the first slot); the
// derivative in k follows by the chain rule through q_i(k) = b_i0 + b_i1 k + b_i2 k^2.
class FamilyResiduals final : public ceres::CostFunction {
 public:
  FamilyResiduals(const Calibration<double>& family, const double* slip, const double* y,
                  const double* weights, std::size_t begin, std::size_t count)
      : family_(family),
        inner_(slip, y, weights, begin, count, detail::Parametrisation::kReference),
        count_(count) {
    set_num_residuals(static_cast<int>(count));
    mutable_parameter_block_sizes()->push_back(1);  // k
    mutable_parameter_block_sizes()->push_back(1);  // rho_e
  }

  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const double k = params[0][0], rho_e = params[1][0];
    const Params q = family_.params_at(k);
    const double p[kP] = {q.a0 - rho_e, q.c0, q.b0, q.c1, q.b1, q.d};
    const double* pp[kP] = {&p[0], &p[1], &p[2], &p[3], &p[4], &p[5]};
    if (jacobians == nullptr || (jacobians[0] == nullptr && jacobians[1] == nullptr)) {
      return inner_.Evaluate(pp, residuals, nullptr);
    }
    double jq[kP][detail::kPointsPerBlock];
    double* jp[kP] = {jq[0], jq[1], jq[2], jq[3], jq[4], jq[5]};
    if (!inner_.Evaluate(pp, residuals, jp)) return false;
    double dq[kP];
    for (int i = 0; i < kP; ++i) dq[i] = family_.sub[i][1] + 2.0 * family_.sub[i][2] * k;
    for (std::size_t j = 0; j < count_; ++j) {
      if (jacobians[0]) {
        double d = 0.0;
        for (int i = 0; i < kP; ++i) d += jq[i][j] * dq[i];
        jacobians[0][j] = d;
      }
      if (jacobians[1]) jacobians[1][j] = -jq[0][j];
    }
    return true;
  }

 private:
  Calibration<double> family_;
  detail::KappaResiduals inner_;
  std::size_t count_;
};

// ---- Free mode within the limits: (a0, f, b0, b1, rho_e) ------------------------------
//
// The bias-free curve with c0 = f a0 and c1 = (1 - f) a0, so that a0 <= kMaxTractionRatio
// and |rho_e| <= kMaxAbsRhoE are bounds of single parameters, which Ceres enforces; the
// residual and its derivatives are KappaResiduals' by the chain rule.
constexpr int kLimA0 = 0, kLimF = 1, kLimB0 = 2, kLimB1 = 3, kLimRho = 4;

class LimitedResiduals final : public ceres::CostFunction {
 public:
  LimitedResiduals(const double* slip, const double* y, const double* weights, std::size_t begin, std::size_t count)
      : inner_(slip, y, weights, begin, count, detail::Parametrisation::kBiasFree), count_(count) {
    set_num_residuals(static_cast<int>(count));
    for (int i = 0; i < 5; ++i) mutable_parameter_block_sizes()->push_back(1);
  }

  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const double a0 = params[kLimA0][0], f = params[kLimF][0];
    const double c0 = f * a0, c1 = (1.0 - f) * a0, d = 0.0;
    const double* pp[kP] = {params[kLimRho], &c0, params[kLimB0], &c1, params[kLimB1], &d};
    bool any = false;
    for (int i = 0; jacobians != nullptr && i < 5; ++i) any = any || jacobians[i] != nullptr;
    if (!any) return inner_.Evaluate(pp, residuals, nullptr);
    double jq[kP][detail::kPointsPerBlock];
    double* jp[kP] = {jq[0], jq[1], jq[2], jq[3], jq[4], nullptr};
    if (!inner_.Evaluate(pp, residuals, jp)) return false;
    for (std::size_t j = 0; j < count_; ++j) {
      const double jc0 = jq[1][j], jc1 = jq[3][j];
      if (jacobians[kLimA0]) jacobians[kLimA0][j] = f * jc0 + (1.0 - f) * jc1;
      if (jacobians[kLimF]) jacobians[kLimF][j] = a0 * (jc0 - jc1);
      if (jacobians[kLimB0]) jacobians[kLimB0][j] = jq[2][j];
      if (jacobians[kLimB1]) jacobians[kLimB1][j] = jq[4][j];
      if (jacobians[kLimRho]) jacobians[kLimRho][j] = jq[0][j];
    }
    return true;
  }

 private:
  detail::KappaResiduals inner_;
  std::size_t count_;
};

// ---- Shared plumbing ----------------------------------------------------------------

std::unique_ptr<ceres::LossFunction> make_loss(const FieldFitOptions& o) {
  if (o.loss == Loss::kHuber) return std::make_unique<ceres::HuberLoss>(o.loss_scale);
  if (o.loss == Loss::kCauchy) return std::make_unique<ceres::CauchyLoss>(o.loss_scale);
  return nullptr;
}

// Free mode keeps its parameters as (c0, b0, c1, b1, rho_e); KappaResiduals in the
// bias-free parametrisation takes (rho_e, c0, b0, c1, b1, d). Free mode fits the
// paper's model, so d is a block held at 0.
constexpr int kFreeC0 = 0, kFreeB0 = 1, kFreeC1 = 2, kFreeB1 = 3, kFreeRho = 4;

// All points in one residual block that hands Ceres the normal equations
// (normal_equations.hpp): memory does not grow with the points beyond the data.
template <class Make>
ceres::CostFunction* streamed(const Data& d, const FieldFitOptions& o, Make make_chunk) {
  std::vector<std::unique_ptr<ceres::CostFunction>> chunks;
  const std::size_t n = d.s.size(), block = detail::kPointsPerBlock;
  for (std::size_t begin = 0; begin < n; begin += block) chunks.emplace_back(make_chunk(begin, std::min(block, n - begin)));
  return new detail::NormalEquationCost(std::move(chunks), make_loss(o));
}

void add_free_residuals(ceres::Problem& problem, const Data& d, double* v, double* d_zero,
                        const FieldFitOptions& o) {
  const double* w = d.w.empty() ? nullptr : d.w.data();
  problem.AddResidualBlock(streamed(d, o,
                                    [&](std::size_t begin, std::size_t count) {
                                      return std::make_unique<detail::KappaResiduals>(
                                          d.s.data(), d.y.data(), w, begin, count,
                                          detail::Parametrisation::kBiasFree);
                                    }),
                           nullptr, &v[kFreeRho], &v[kFreeC0], &v[kFreeB0], &v[kFreeC1], &v[kFreeB1], d_zero);
  *d_zero = 0.0;
  problem.SetParameterBlockConstant(d_zero);
  for (int i : {kFreeC0, kFreeB0, kFreeC1, kFreeB1}) problem.SetParameterLowerBound(&v[i], 0, 0.0);
  problem.SetParameterUpperBound(&v[kFreeB0], 0, o.max_rate);
  problem.SetParameterUpperBound(&v[kFreeB1], 0, o.max_rate);
  problem.SetParameterUpperBound(&v[kFreeC0], 0, o.max_amplitude);
  problem.SetParameterUpperBound(&v[kFreeC1], 0, o.max_amplitude);
}

void add_family_residuals(ceres::Problem& problem, const Data& d, double* v, const FieldFitOptions& o) {
  const double* w = d.w.empty() ? nullptr : d.w.data();
  problem.AddResidualBlock(streamed(d, o,
                                    [&](std::size_t begin, std::size_t count) {
                                      return std::make_unique<FamilyResiduals>(o.family, d.s.data(), d.y.data(),
                                                                               w, begin, count);
                                    }),
                           nullptr, &v[0], &v[1]);
  problem.SetParameterLowerBound(&v[0], 0, 1.0);
  problem.SetParameterUpperBound(&v[0], 0, static_cast<double>(o.family.n));
}

void add_limited_residuals(ceres::Problem& problem, const Data& d, double* u, const FieldFitOptions& o) {
  const double* w = d.w.empty() ? nullptr : d.w.data();
  problem.AddResidualBlock(streamed(d, o,
                                    [&](std::size_t begin, std::size_t count) {
                                      return std::make_unique<LimitedResiduals>(d.s.data(), d.y.data(), w, begin,
                                                                                count);
                                    }),
                           nullptr, &u[kLimA0], &u[kLimF], &u[kLimB0], &u[kLimB1], &u[kLimRho]);
  const double upper[5] = {std::min(kMaxTractionRatio, 2.0 * o.max_amplitude), 1.0, o.max_rate, o.max_rate,
                           kMaxAbsRhoE};
  const double lower[5] = {0.0, 0.0, 0.0, 0.0, -kMaxAbsRhoE};
  for (int i = 0; i < 5; ++i) {
    problem.SetParameterLowerBound(&u[i], 0, lower[i]);
    problem.SetParameterUpperBound(&u[i], 0, upper[i]);
  }
}

ceres::Solver::Summary solve(ceres::Problem& problem, const FieldFitOptions& o) {
  const ceres::Solver::Options so = detail::levenberg_marquardt(o.solver);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return summary;
}

// Weighted means of the points in kStartBins equal slip bins (empty bins dropped).
struct Binned {
  std::vector<double> s, y, w;
};
Binned bin_by_slip(const Data& d) {
  BinnedPoints b = fit::bin_by_slip(d.s, d.y, d.w, kStartBins);
  return {std::move(b.slip), std::move(b.kappa_prime), std::move(b.weight)};
}

// Whether the slips take at least `need` values more than kSlipResolution apart (one
// pass, no sort).
bool has_distinct_slips(const std::vector<double>& s, int need) {
  std::vector<double> seen;
  for (double x : s) {
    const bool known = std::any_of(seen.begin(), seen.end(),
                                   [x](double y) { return std::fabs(x - y) <= kSlipResolution; });
    if (!known) seen.push_back(x);
    if (static_cast<int>(seen.size()) >= need) return true;
  }
  return false;
}

// Why the fitted curve is no traction curve (empty: it is one).
std::string implausibility(const FieldFitSummary& f, const std::vector<double>& slip) {
  if (!(std::fabs(f.rho_e) <= kMaxAbsRhoE)) {
    return fmt::format("rho_e = {:.6g} is not a rolling resistance ratio (|rho_e| <= {})", f.rho_e, kMaxAbsRhoE);
  }
  const double top = *std::max_element(slip.begin(), slip.end());
  for (int i = 0; i <= 100; ++i) {
    const double s = top * i / 100.0;
    const double kp = runtime::kappa_prime(f.params, s);
    if (!(kp <= kMaxTractionRatio)) {
      return fmt::format("kappa'({:.4g}) = {:.6g} is not a traction ratio (<= {})", s, kp, kMaxTractionRatio);
    }
  }
  if (f.mode == FieldMode::kFree && !(f.params.a0 <= kMaxTractionRatio)) {
    return fmt::format("the curve's limit a0 = {:.6g} is not a traction ratio (<= {})", f.params.a0, kMaxTractionRatio);
  }
  for (std::size_t i = 0; i < f.std_error.size(); ++i) {
    if (f.std_error[i] && !std::isfinite(*f.std_error[i])) {
      return fmt::format("the standard error of {} is not finite", f.names[i]);
    }
  }
  return {};
}

std::string check_input(const Data& d, const FieldFitOptions& o) {
  if (std::string problem = detail::check_points(d, "kappa"); !problem.empty()) return problem;
  const bool free = o.mode == FieldMode::kFree;
  const int need = free ? kMinFreePoints : kMinFamilyPoints;
  if (static_cast<int>(d.s.size()) < need) {
    std::ostringstream os;
    os << d.s.size() << " points; " << to_string(o.mode) << " mode needs at least " << need;
    return os.str();
  }
  // Five parameters need five abscissae; k and rho_e two (at one slip they trade off).
  const int need_slips = free ? 5 : 2;
  if (!has_distinct_slips(d.s, need_slips)) {
    std::ostringstream os;
    os << "the points lie at fewer than " << need_slips << " distinct slips: " << to_string(o.mode)
       << " mode cannot identify its parameters";
    return os.str();
  }
  if (std::string why; !o.IsValid(&why)) return why;
  return {};
}

// The two terms of the bias-free curve are interchangeable, and a term with c = 0 or
// b = 0 is zero: order them fast first and write an inert term as (0, 0).
void canonical_free(double* v) {
  for (int i : {kFreeC0, kFreeB0, kFreeC1, kFreeB1})
    if (v[i] < 1e-12) v[i] = 0.0;
  for (int t : {kFreeC0, kFreeC1}) {
    if (v[t] == 0.0 || v[t + 1] == 0.0) v[t] = v[t + 1] = 0.0;
  }
  if (v[kFreeB1] > v[kFreeB0]) {  // an inert term has b = 0 and ends up second
    std::swap(v[kFreeC0], v[kFreeC1]);
    std::swap(v[kFreeB0], v[kFreeB1]);
  }
}

// Start of the free fit: the library's fit of eq. (17) (global search + LM), on the
// data shifted so that its level a0 - rho_e is positive (the reference fit bounds a0
// at 0; here the level is kappa(inf), which may be negative), then rho_e = a0 - level.
void free_start(const Data& d, const FieldFitOptions& o, double* v) {
  Binned b;
  const bool bin = static_cast<int>(d.s.size()) > kBinThreshold;
  if (bin) b = bin_by_slip(d);
  const std::vector<double>& s = bin ? b.s : d.s;
  const std::vector<double>& w = bin ? b.w : d.w;
  std::vector<double> y = bin ? b.y : d.y;
  const double shift = std::max(0.0, -*std::min_element(y.begin(), y.end())) + 1.0;
  for (double& yj : y) yj += shift;
  CurveFitOptions co;
  co.loss = o.loss;
  co.loss_scale = o.loss_scale;
  co.upper[runtime::kB0] = co.upper[runtime::kB1] = o.max_rate;
  const CurveFitSummary start = fit_curve(s, y, w, co);
  const Params q = start.usable() ? start.params : Params{shift, 0.1, 10.0, 0.0, 0.0, 0.0};
  v[kFreeC0] = q.c0;
  v[kFreeB0] = q.b0;
  v[kFreeC1] = q.c1;
  v[kFreeB1] = q.b1;
  v[kFreeRho] = q.c0 + q.c1 - (q.a0 - shift);
  for (int i : {kFreeC0, kFreeC1}) v[i] = std::min(v[i], o.max_amplitude);
}

// Start of the family fit: the best of a scan over k, with rho_e in closed form (the
// weighted mean of kappa'(s; q(k)) - kappa) for the squared loss.
void family_start(const Data& d, const FieldFitOptions& o, double* v) {
  Binned b;
  const bool bin = static_cast<int>(d.s.size()) > kBinThreshold;
  if (bin) b = bin_by_slip(d);
  const Data use = bin ? Data{b.s, b.y, b.w} : d;
  const int steps = 8 * (o.family.n - 1);
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= steps; ++i) {
    const double k = 1.0 + (o.family.n - 1) * static_cast<double>(i) / steps;
    const Params q = o.family.params_at(k);
    double sw = 0.0, swd = 0.0;
    for (std::size_t j = 0; j < use.s.size(); ++j) {
      sw += use.weight(j);
      swd += use.weight(j) * (runtime::kappa_prime(q, use.s[j]) - use.y[j]);
    }
    const double rho = swd / sw;
    double sse = 0.0;
    for (std::size_t j = 0; j < use.s.size(); ++j) {
      const double r = use.y[j] - (runtime::kappa_prime(q, use.s[j]) - rho);
      sse += use.weight(j) * r * r;
    }
    if (sse < best) {
      best = sse;
      v[0] = k;
      v[1] = rho;
    }
  }
}

// The fitted parameters in canonical form, which of them sit at a bound, and the curve.
void set_parameters(std::vector<double>& v, const FieldFitOptions& options, FieldFitSummary& out) {
  const std::size_t m = v.size();
  out.at_bound.assign(m, false);
  if (options.mode == FieldMode::kFree) {
    canonical_free(v.data());
    for (int i : {kFreeC0, kFreeB0, kFreeC1, kFreeB1}) out.at_bound[i] = v[i] == 0.0;
    for (int i : {kFreeB0, kFreeB1}) out.at_bound[i] = out.at_bound[i] || v[i] >= options.max_rate;
    for (int i : {kFreeC0, kFreeC1}) out.at_bound[i] = out.at_bound[i] || v[i] >= options.max_amplitude;
    out.params = {v[kFreeC0] + v[kFreeC1], v[kFreeC0], v[kFreeB0], v[kFreeC1], v[kFreeB1], 0.0};
    out.rho_e = v[kFreeRho];
  } else {
    out.at_bound[0] = v[0] <= 1.0 || v[0] >= options.family.n;
    out.curve_index = v[0];
    out.params = options.family.params_at(v[0]);
    out.rho_e = v[1];
  }
  out.values = v;
}

// rmse and nrmse of the fitted curve over the points.
void set_residuals(const Data& d, FieldFitSummary& out) {
  const std::vector<double>& slip = d.s;
  const std::vector<double>& kappa = d.y;
  double sse = 0.0, sum_w = 0.0;
  for (std::size_t j = 0; j < slip.size(); ++j) {
    const double r = kappa[j] - out.kappa(slip[j]);
    sse += d.weight(j) * r * r;
    sum_w += d.weight(j);
  }
  out.rmse = std::sqrt(sse / sum_w);
  const auto [lo, hi] = std::minmax_element(kappa.begin(), kappa.end());
  out.nrmse = *hi > *lo ? out.rmse / (*hi - *lo) : std::numeric_limits<double>::infinity();
}

// For a robust loss, the sandwich covariance of the M-estimate (Huber 1981) replaces
// the squared loss's s^2 H^-1: C = N / (N - m) A^-1 B A^-1 over the free parameters, A =
// sum psi'(r) J J^T, B = sum psi(r)^2 J J^T, psi(r) = rho'(r^2) r the derivative of the
// point's cost 1/2 rho(r^2), psi' = rho' + 2 r^2 rho'', times Huber's K^2 below. `make` builds the residuals of
// points [begin, begin + count) over `params`; block b is parameter to_v[b] (-1: held at
// 0 by the model, not a parameter). Where A is not positive definite (Cauchy's psi' < 0
// on many far points) there is none, and the message says so.
template <class Make>
void robust_sandwich(const Data& d, const FieldFitOptions& o, Make make, const std::vector<const double*>& params,
                     const std::vector<int>& to_v, const std::vector<bool>& fixed, detail::ParameterCovariance& cov) {
  const std::unique_ptr<ceres::LossFunction> loss = make_loss(o);
  if (!loss || !cov.available) return;
  std::vector<int> free_v;
  for (std::size_t i = 0; i < fixed.size(); ++i)
    if (!fixed[i]) free_v.push_back(static_cast<int>(i));
  const int m = static_cast<int>(free_v.size());
  std::vector<int> col(to_v.size(), -1);  // column in the free parameters of each block
  for (std::size_t b = 0; b < to_v.size(); ++b)
    for (int f = 0; f < m; ++f)
      if (to_v[b] == free_v[static_cast<std::size_t>(f)]) col[b] = f;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m), B = Eigen::MatrixXd::Zero(m, m);
  const std::size_t n = d.s.size(), block = detail::kPointsPerBlock;
  std::vector<double> res(block), jac(block * to_v.size());
  std::vector<double*> jp(to_v.size());
  Eigen::VectorXd g(m);
  double sum_dpsi = 0.0, sum_dpsi2 = 0.0;
  for (std::size_t begin = 0; begin < n; begin += block) {
    const std::size_t count = std::min(block, n - begin);
    const std::unique_ptr<ceres::CostFunction> cost = make(begin, count);
    for (std::size_t b = 0; b < to_v.size(); ++b) jp[b] = col[b] >= 0 ? jac.data() + b * block : nullptr;
    if (!cost->Evaluate(params.data(), res.data(), jp.data())) {
      cov = detail::ParameterCovariance{};
      cov.message = "the residuals cannot be evaluated at the optimum";
      return;
    }
    for (std::size_t j = 0; j < count; ++j) {
      double rho[3];
      const double r = res[j];
      loss->Evaluate(r * r, rho);
      const double psi = rho[1] * r, dpsi = rho[1] + 2.0 * r * r * rho[2];
      g.setZero();
      for (std::size_t b = 0; b < to_v.size(); ++b)
        if (col[b] >= 0) g(col[b]) = jp[b][j];
      A.noalias() += dpsi * g * g.transpose();
      sum_dpsi += dpsi;
      sum_dpsi2 += dpsi * dpsi;
      B.noalias() += psi * psi * g * g.transpose();
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues()(0) > detail::kMinEigenRatio * eig.eigenvalues()(m - 1))) {
    const std::size_t nb = fixed.size();
    cov.available = false;
    cov.message = "the robust loss's curvature sum psi'(r) J J^T is not positive definite at the optimum (too many "
                  "points beyond its scale): no sandwich covariance";
    cov.std_error.assign(nb, std::nullopt);
    return;
  }
  const Eigen::MatrixXd Ai = eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
                             eig.eigenvectors().transpose();
  // Huber's small-sample factor K = 1 + (m / N) var(psi') / mean(psi')^2 (Huber 1981, sec. 7.6).
  const double nn = static_cast<double>(n), mean_dpsi = sum_dpsi / nn;
  const double K = 1.0 + m / nn * std::max(0.0, sum_dpsi2 / nn - mean_dpsi * mean_dpsi) / (mean_dpsi * mean_dpsi);
  const Eigen::MatrixXd C = K * K * nn / std::max(nn - m, 1.0) * Ai * B * Ai;
  for (int r = 0; r < m; ++r) {
    const std::size_t ir = static_cast<std::size_t>(free_v[static_cast<std::size_t>(r)]);
    cov.std_error[ir] = std::sqrt(std::max(C(r, r), 0.0));
    for (int c = 0; c < m; ++c) {
      const std::size_t ic = static_cast<std::size_t>(free_v[static_cast<std::size_t>(c)]);
      cov.covariance[ir][ic] = C(r, c);
      const double den = C(r, r) * C(c, c);
      cov.correlation[ir][ic] = r == c ? 1.0 : (den > 0.0 ? C(r, c) / std::sqrt(den) : 0.0);
    }
  }
}

// The covariance at the canonical optimum (parameters at a bound held fixed) and the
// standard errors of q it implies.
// The curve parameters' standard errors of a free-mode fit from its covariance over
// (c0, b0, c1, b1, rho_e): a0 = c0 + c1 by the delta method (none when a0 sits on its
// limit), the others their own.
void set_free_params_std_error(FieldFitSummary& out, bool a0_free) {
  const auto& c = out.covariance;
  if (a0_free)
    out.params_std_error[runtime::kA0] =
        std::sqrt(std::max(0.0, c[kFreeC0][kFreeC0] + c[kFreeC1][kFreeC1] + 2.0 * c[kFreeC0][kFreeC1]));
  out.params_std_error[runtime::kC0] = out.std_error[kFreeC0];
  out.params_std_error[runtime::kB0] = out.std_error[kFreeB0];
  out.params_std_error[runtime::kC1] = out.std_error[kFreeC1];
  out.params_std_error[runtime::kB1] = out.std_error[kFreeB1];
}

void set_covariance(const Data& d, std::vector<double> v, const FieldFitOptions& options, FieldFitSummary& out) {
  ceres::Problem problem;
  const bool free = options.mode == FieldMode::kFree;
  double d_zero = 0.0;
  if (free) add_free_residuals(problem, d, v.data(), &d_zero, options);
  else add_family_residuals(problem, d, v.data(), options);
  std::vector<double*> blocks;
  for (double& x : v) blocks.push_back(&x);
  const int free_count = static_cast<int>(std::count(out.at_bound.begin(), out.at_bound.end(), false));
  const int dof = out.num_points - free_count;
  // 2 x Ceres's cost is sum w r^2 for the squared loss; a robust loss replaces this
  // covariance by the sandwich (robust_sandwich), which needs only its rank check.
  const double variance = dof > 0 ? 2.0 * out.final_cost / dof : std::numeric_limits<double>::quiet_NaN();
  detail::ParameterCovariance cov = detail::parameter_covariance(problem, blocks, out.at_bound, variance);
  const double* w = d.w.empty() ? nullptr : d.w.data();
  if (free) {
    const std::vector<const double*> p{&v[kFreeRho], &v[kFreeC0], &v[kFreeB0], &v[kFreeC1], &v[kFreeB1], &d_zero};
    robust_sandwich(
        d, options,
        [&](std::size_t begin, std::size_t count) {
          return std::make_unique<detail::KappaResiduals>(d.s.data(), d.y.data(), w, begin, count,
                                                          detail::Parametrisation::kBiasFree);
        },
        p, {kFreeRho, kFreeC0, kFreeB0, kFreeC1, kFreeB1, -1}, out.at_bound, cov);
  } else {
    robust_sandwich(
        d, options,
        [&](std::size_t begin, std::size_t count) {
          return std::make_unique<FamilyResiduals>(options.family, d.s.data(), d.y.data(), w, begin, count);
        },
        std::vector<const double*>{&v[0], &v[1]}, {0, 1}, out.at_bound, cov);
  }
  out.covariance_available = cov.available;
  out.covariance_message = cov.message;
  out.std_error = std::move(cov.std_error);
  out.covariance = std::move(cov.covariance);
  out.correlation = std::move(cov.correlation);
  if (out.covariance_available) {
    if (free) {
      set_free_params_std_error(out, true);
    } else if (out.std_error[0]) {
      for (int i = 0; i < runtime::kParamCount; ++i) {
        const double dq = options.family.sub[i][1] + 2.0 * options.family.sub[i][2] * v[0];
        out.params_std_error[i] = std::fabs(dq) * *out.std_error[0];
      }
    }
  }
}

// The best free-mode curve within the limits (add_limited_residuals), from the
// unconstrained optimum v projected onto them and from its fast term alone; u in
// canonical order (fast term first). Returns the best start's summary.
ceres::Solver::Summary fit_within_limits(const Data& d, const FieldFitOptions& o, const std::vector<double>& v,
                                         std::vector<double>& u) {
  const double a0 = v[kFreeC0] + v[kFreeC1];
  const double rho = std::clamp(v[kFreeRho], -kMaxAbsRhoE, kMaxAbsRhoE);
  const double b1 = v[kFreeB1] > 0.0 ? v[kFreeB1] : 1.0;
  const std::vector<std::vector<double>> starts{
      {std::min(a0, kMaxTractionRatio), a0 > 0.0 ? v[kFreeC0] / a0 : 1.0, v[kFreeB0], b1, rho},
      {std::min(v[kFreeC0], kMaxTractionRatio), 1.0, v[kFreeB0], b1, rho}};
  ceres::Solver::Summary best;
  best.final_cost = std::numeric_limits<double>::infinity();
  for (std::vector<double> x : starts) {
    ceres::Problem problem;
    add_limited_residuals(problem, d, x.data(), o);
    const ceres::Solver::Summary s = solve(problem, o);
    if (std::isfinite(s.final_cost) && s.final_cost < best.final_cost) {
      best = s;
      u = x;
    }
  }
  if (!u.empty() && u[kLimB1] > u[kLimB0]) {
    std::swap(u[kLimB0], u[kLimB1]);
    u[kLimF] = 1.0 - u[kLimF];
  }
  return best;
}

// Which of u = (a0, f, b0, b1, rho_e) are at a bound (held fixed for the covariance);
// a term with no amplitude takes its rate with it.
std::vector<bool> limited_at_bound(const std::vector<double>& u, const FieldFitOptions& o) {
  std::vector<bool> at(5, false);
  at[kLimA0] = u[kLimA0] <= 0.0 || u[kLimA0] >= kMaxTractionRatio;
  at[kLimF] = u[kLimF] <= 0.0 || u[kLimF] >= 1.0;
  at[kLimB0] = u[kLimB0] <= 0.0 || u[kLimB0] >= o.max_rate || u[kLimF] <= 0.0;
  at[kLimB1] = u[kLimB1] <= 0.0 || u[kLimB1] >= o.max_rate || u[kLimF] >= 1.0;
  at[kLimRho] = std::fabs(u[kLimRho]) >= kMaxAbsRhoE;
  return at;
}

// The limited fit in the free mode's parameters (c0, b0, c1, b1, rho_e).
void set_limited_parameters(const std::vector<double>& u, const FieldFitOptions& o, FieldFitSummary& out) {
  std::vector<double> v(5);
  v[kFreeC0] = u[kLimF] * u[kLimA0];
  v[kFreeB0] = u[kLimB0];
  v[kFreeC1] = (1.0 - u[kLimF]) * u[kLimA0];
  v[kFreeB1] = u[kLimB1];
  v[kFreeRho] = u[kLimRho];
  const std::vector<bool> at = limited_at_bound(u, o);
  out.a0_at_limit = at[kLimA0];
  // a0 itself, not c0 + c1, which may round past the limit it sits on.
  out.params = {u[kLimA0], v[kFreeC0], v[kFreeB0], v[kFreeC1], v[kFreeB1], 0.0};
  out.rho_e = v[kFreeRho];
  out.at_bound = {v[kFreeC0] == 0.0 || at[kLimB0], at[kLimB0], v[kFreeC1] == 0.0 || at[kLimB1], at[kLimB1],
                  at[kLimRho]};
  out.values = v;
}

// The covariance of the limited fit over u (parameters at a bound held fixed), carried
// to (c0, b0, c1, b1, rho_e) by the Jacobian of that map.
void set_limited_covariance(const Data& d, std::vector<double> u, const FieldFitOptions& o, FieldFitSummary& out) {
  ceres::Problem problem;
  add_limited_residuals(problem, d, u.data(), o);
  std::vector<double*> blocks;
  for (double& x : u) blocks.push_back(&x);
  const std::vector<bool> at = limited_at_bound(u, o);
  const int dof = out.num_points - static_cast<int>(std::count(at.begin(), at.end(), false));
  const double variance = dof > 0 ? 2.0 * out.final_cost / dof : std::numeric_limits<double>::quiet_NaN();
  detail::ParameterCovariance cu = detail::parameter_covariance(problem, blocks, at, variance);
  const double* w = d.w.empty() ? nullptr : d.w.data();
  robust_sandwich(
      d, o,
      [&](std::size_t begin, std::size_t count) {
        return std::make_unique<LimitedResiduals>(d.s.data(), d.y.data(), w, begin, count);
      },
      std::vector<const double*>{&u[0], &u[1], &u[2], &u[3], &u[4]}, {0, 1, 2, 3, 4}, at, cu);
  out.covariance_available = cu.available;
  out.covariance_message = cu.message;
  out.std_error.assign(5, std::nullopt);
  out.covariance.assign(5, std::vector<double>(5, 0.0));
  out.correlation.assign(5, std::vector<double>(5, 0.0));
  for (int i = 0; i < 5; ++i) out.correlation[i][i] = 1.0;
  if (!cu.available) return;
  // G = d(c0, b0, c1, b1, rho_e) / d(a0, f, b0, b1, rho_e)
  double g[5][5] = {};
  g[kFreeC0][kLimA0] = u[kLimF];
  g[kFreeC0][kLimF] = u[kLimA0];
  g[kFreeC1][kLimA0] = 1.0 - u[kLimF];
  g[kFreeC1][kLimF] = -u[kLimA0];
  g[kFreeB0][kLimB0] = g[kFreeB1][kLimB1] = g[kFreeRho][kLimRho] = 1.0;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) {
      double sum = 0.0;
      for (int a = 0; a < 5; ++a)
        for (int b = 0; b < 5; ++b) sum += g[r][a] * cu.covariance[a][b] * g[c][b];
      out.covariance[r][c] = sum;
    }
  for (int i = 0; i < 5; ++i)
    if (!out.at_bound[i]) out.std_error[i] = std::sqrt(std::max(out.covariance[i][i], 0.0));
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) {
      const double den = out.covariance[r][r] * out.covariance[c][c];
      if (r != c) out.correlation[r][c] = den > 0.0 ? out.covariance[r][c] / std::sqrt(den) : 0.0;
    }
  set_free_params_std_error(out, !out.a0_at_limit);
}

// Family mode: whether the soil lies outside the family, from the residuals in slip
// order. The noise level is the model-free one of successive differences of the
// residuals (a smooth misfit cancels in them): sigma^2 = sum (r_{j+1} - r_j)^2 / (2 (N - 1)).
// Outside: rmse above the noise level by more than kOutsideZ of its sampling spread
// (sd of log(rmse / noise) ~ sqrt(1.25 / N) for noise: 1/(2N) from the rmse, 3/(4N)
// from the differences) and by at least kOutsideNoiseRatio, or too few runs of residual
// signs (Wald-Wolfowitz, z below -kOutsideZ).
std::string outside_family(const Data& d, const FieldFitSummary& f) {
  const std::size_t n = d.s.size();
  std::vector<std::size_t> order(n);
  for (std::size_t j = 0; j < n; ++j) order[j] = j;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return d.s[a] < d.s[b]; });
  std::vector<double> r(n);
  for (std::size_t j = 0; j < n; ++j) r[j] = std::sqrt(d.weight(order[j])) * (d.y[order[j]] - f.kappa(d.s[order[j]]));
  double diff = 0.0, sse = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    sse += r[j] * r[j];
    if (j > 0) diff += (r[j] - r[j - 1]) * (r[j] - r[j - 1]);
  }
  const double noise = std::sqrt(diff / (2.0 * static_cast<double>(n - 1)));
  const double ratio = noise > 0.0 ? std::sqrt(sse / static_cast<double>(n)) / noise : 0.0;
  double pos = 0.0, neg = 0.0, runs = 0.0;
  for (std::size_t j = 0; j < n; ++j) {
    (r[j] > 0.0 ? pos : neg) += 1.0;
    if (j == 0 || (r[j] > 0.0) != (r[j - 1] > 0.0)) runs += 1.0;
  }
  const double total = pos + neg, mean = 2.0 * pos * neg / total + 1.0;
  const double var = (mean - 1.0) * (mean - 2.0) / (total - 1.0);
  const double z = var > 0.0 ? (runs - mean) / std::sqrt(var) : 0.0;
  const double limit = std::max(kOutsideNoiseRatio, std::exp(kOutsideZ * std::sqrt(1.25 / static_cast<double>(n))));
  if (!(ratio > limit) && !(z < -kOutsideZ)) return {};
  const double k = f.curve_index;
  const int below = std::clamp(static_cast<int>(std::floor(k)), 1, f.family.n);
  return fmt::format(
      "the soil lies outside the family: the nearest member, k = {:.3f} (between its curves {} and {}) with rho_e = "
      "{:.4g}, leaves an rmse of {:.3g}, {:.2f} times the noise level {:.3g} of the data (warned above {:.3g}), and the "
      "residuals change sign {:.0f} times in slip order where {:.0f} +- {:.0f} are expected for noise (z = {:.1f}, "
      "warned below -{}); fit it with --mode free",
      k, below, std::min(below + 1, f.family.n), f.rho_e, f.rmse, ratio, noise, limit, runs - 1.0,
      mean - 1.0, std::sqrt(std::max(var, 0.0)), z, kOutsideZ);
}

// Free mode, the unconstrained optimum v breaking a limit (`why`): the best curve within
// the limits, with its covariance, unless it fits clearly worse (kLimitEvidence): then
// the summary is refused with both figures. False when refused.
bool bound_by_limits(const Data& d, const FieldFitOptions& options, const std::vector<double>& v,
                     const std::string& why, FieldFitSummary& out) {
  std::vector<double> u;
  const ceres::Solver::Summary limited = fit_within_limits(d, options, v, u);
  const int dof = out.num_points - static_cast<int>(std::count(out.at_bound.begin(), out.at_bound.end(), false));
  const double excess = (limited.final_cost - out.final_cost) / (out.final_cost / std::max(dof, 1));
  if (!std::isfinite(limited.final_cost) || !(excess <= kLimitEvidence)) {
    out.termination = Termination::kImplausible;
    out.message = std::isfinite(limited.final_cost)
                      ? fmt::format("{}; the best curve within the limits fits clearly worse (its cost is {:.3g} "
                                    "residual variances above, refused above {})",
                                    why, excess, kLimitEvidence)
                      : why;
    return false;
  }
  out.limited = true;
  out.warnings.push_back(fmt::format(
      "the unconstrained optimum is no traction curve ({}), but fits no better than the best curve within the "
      "limits ({:.3g} residual variances, {:.2g} % of the cost): the fit is bounded by the limits",
      why, std::max(excess, 0.0), 100.0 * std::max(limited.final_cost / out.final_cost - 1.0, 0.0)));
  out.termination = detail::termination_of(limited.termination_type);
  out.message = limited.message;
  out.iterations += static_cast<int>(limited.iterations.size()) - 1;
  out.final_cost = limited.final_cost;
  set_limited_parameters(u, options, out);
  set_residuals(d, out);
  set_limited_covariance(d, u, options, out);
  return true;
}

// Free mode: a0 and the slower term's amplitude c1 lose their standard errors where
// that term's remainder past the data is unknown (kUnreachedPlateau,
// kExtrapolationSpread); the warning says why and gives the figure the data do fix,
// kappa at the last slip.
void withhold_extrapolated_std_errors(const Data& d, FieldFitSummary& out) {
  if (out.mode != FieldMode::kFree || !out.covariance_available || out.at_bound[kFreeC1]) return;
  const double c1 = out.values[kFreeC1], b1 = out.values[kFreeB1];
  const std::optional<double>& se_b1 = out.std_error[kFreeB1];
  if (!(c1 > 0.0) || !se_b1) return;
  const double s_max = *std::max_element(d.s.begin(), d.s.end());
  const double left = std::exp(-b1 * s_max), spread = s_max * *se_b1;
  // On its limit a0 is no estimate, and c1 = a0 - c0 follows it.
  if (!(left > kUnreachedPlateau) || !(spread > kExtrapolationSpread || out.a0_at_limit)) return;
  out.params_std_error[runtime::kA0].reset();
  out.params_std_error[runtime::kC1].reset();
  out.std_error[kFreeC1].reset();
  const std::optional<double> at_end = out.kappa_std_error(s_max);
  out.warnings.push_back(fmt::format(
      "a0 and c1 have no standard error: the slower term c1 e^(-b1 s) (b1 = {:.3g} +- {:.2g}) has reached {:.0f} % "
      "of its plateau at the last slip {:.3g}, and {} (given from {:.0f} % or below e^{}), so a0 = kappa'(s -> inf) "
      "and c1 extrapolate past the data, where the linearised error does not measure their spread; the data fix "
      "kappa({:.3g}) = {:.4g} +- {:.2g}",
      b1, *se_b1, 100.0 * (1.0 - left), s_max,
      out.a0_at_limit ? std::string("a0 sits on its limit")
                      : fmt::format("what remains of it past the data changes by a factor e^{:.2f} within one standard "
                                    "error of b1",
                                    spread),
      100.0 * (1.0 - kUnreachedPlateau), kExtrapolationSpread, s_max, out.kappa(s_max),
      at_end.value_or(std::numeric_limits<double>::quiet_NaN())));
}

}  // namespace

const char* to_string(FieldMode m) noexcept { return m == FieldMode::kFree ? "free" : "family"; }

bool FieldFitOptions::IsValid(std::string* error) const {
  const auto refuse = [error](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!solver.IsValid(error)) return false;
  if (!(loss_scale > 0.0) || !std::isfinite(loss_scale)) return refuse("loss_scale must be positive");
  if (!(max_rate > 0.0) || !(max_amplitude > 0.0)) return refuse("max_rate and max_amplitude must be positive");
  if (mode == FieldMode::kFamily) {
    bool finite = std::isfinite(family.s1);
    for (const auto& row : family.sub)
      for (double b : row) finite = finite && std::isfinite(b);
    if (!finite || family.n < 2) return refuse("the family is invalid (non-finite subparameters or fewer than 2 curves)");
  }
  return true;
}

FieldFitSummary fit_field(const std::vector<double>& slip, const std::vector<double>& kappa,
                          const std::vector<double>& weights, const FieldFitOptions& options) {
  FieldFitSummary out;
  out.mode = options.mode;
  out.family = options.family;
  out.num_points = static_cast<int>(slip.size());
  const Data d{slip, kappa, weights};
  if (std::string problem = check_input(d, options); !problem.empty()) {
    out.termination = Termination::kInvalidInput;
    out.message = problem;
    return out;
  }
  const bool free = options.mode == FieldMode::kFree;
  out.names = free ? std::vector<std::string>{"c0", "b0", "c1", "b1", "rho_e"}
                   : std::vector<std::string>{"k", "rho_e"};
  const std::size_t m = out.names.size();
  std::vector<double> v(m, 0.0);
  if (free) free_start(d, options, v.data());
  else family_start(d, options, v.data());

  ceres::Solver::Summary summary;
  {
    double d_zero = 0.0;
    ceres::Problem problem;
    if (free) add_free_residuals(problem, d, v.data(), &d_zero, options);
    else add_family_residuals(problem, d, v.data(), options);
    summary = solve(problem, options);
  }
  out.termination = detail::termination_of(summary.termination_type);
  out.message = summary.message;
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  if (!std::isfinite(summary.final_cost)) {
    out.termination = Termination::kFailure;
    out.message = "the fit ended at a non-finite cost";
  } else if (summary.final_cost == 0.0 && out.usable()) {
    out.message = "the model fits the data exactly";  // Ceres's relative tests divide by 0 here
  }

  set_parameters(v, options, out);
  set_residuals(d, out);
  if (!out.usable()) return out;
  if (std::string why = implausibility(out, slip); free && !why.empty()) {
    // The limits bound the fit: the best curve within them, refused only if the data
    // clearly ask for the implausible one.
    if (!bound_by_limits(d, options, v, why, out)) return out;
  } else {
    set_covariance(d, v, options, out);
  }
  withhold_extrapolated_std_errors(d, out);
  if (out.termination == Termination::kNoConvergence) {
    out.warnings.push_back(fmt::format("the fit stopped at the iteration limit ({} iterations) before converging: {}",
                                       out.iterations, out.message));
  }
  if (!free) {
    if (std::string why = outside_family(d, out); !why.empty()) out.warnings.push_back(why);
  }
  if (std::string why = implausibility(out, slip); !why.empty()) {
    out.termination = Termination::kImplausible;
    out.message = why;
  }
  return out;
}

std::optional<double> FieldFitSummary::kappa_std_error(double s) const {
  if (!covariance_available) return std::nullopt;
  // g = d kappa(s) / d params = -(d residual / d params) of a point with kappa = 0.
  const double zero = 0.0;
  const std::size_t m = values.size();
  std::vector<double> g(m, 0.0);
  double residual = 0.0;
  if (mode == FieldMode::kFree) {
    const detail::KappaResiduals cost(&s, &zero, nullptr, 0, 1, detail::Parametrisation::kBiasFree);
    const double d_zero = 0.0;
    const double* p[kP] = {&values[kFreeRho], &values[kFreeC0], &values[kFreeB0], &values[kFreeC1],
                           &values[kFreeB1], &d_zero};
    double* jac[kP] = {&g[kFreeRho], &g[kFreeC0], &g[kFreeB0], &g[kFreeC1], &g[kFreeB1], nullptr};
    cost.Evaluate(p, &residual, jac);
  } else {
    const FamilyResiduals cost(family, &s, &zero, nullptr, 0, 1);
    const double* p[2] = {&values[0], &values[1]};
    double* jac[2] = {&g[0], &g[1]};
    cost.Evaluate(p, &residual, jac);
  }
  double var = 0.0;
  for (std::size_t r = 0; r < m; ++r)
    for (std::size_t c = 0; c < m; ++c) var += g[r] * covariance[r][c] * g[c];
  return std::sqrt(std::max(var, 0.0));
}

std::string FieldFitSummary::full_report() const {
  std::ostringstream os;
  os << "Field fit, " << to_string(mode) << " mode (" << num_points << " points)\n";
  os << "  termination: " << to_string(termination) << " -- " << message << "\n";
  if (termination == Termination::kInvalidInput) return os.str();
  os << "  Levenberg-Marquardt iterations: " << iterations << "; cost: initial " << initial_cost
     << ", final " << final_cost << "\n";
  os << "  rmse " << rmse << ", nrmse " << nrmse * 100.0 << " %\n";
  for (std::size_t i = 0; i < names.size(); ++i) {
    char line[160];
    if (std_error[i]) {
      std::snprintf(line, sizeof line, "  %-5s = %-14.8g +- %.3g%s\n", names[i].c_str(), values[i],
                    *std_error[i], at_bound[i] ? "  (at bound)" : "");
    } else {
      std::snprintf(line, sizeof line, "  %-5s = %-14.8g %s\n", names[i].c_str(), values[i],
                    at_bound[i] ? "(at bound, held fixed)" : "(no standard error)");
    }
    os << line;
  }
  if (!covariance_available && !covariance_message.empty()) os << "  covariance: " << covariance_message << "\n";
  for (const std::string& w : warnings) os << "  warning: " << w << "\n";
  return os.str();
}

}  // namespace traction::fit
