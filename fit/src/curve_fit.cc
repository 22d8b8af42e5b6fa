#include "traction/fit/curve_fit.hpp"

#include <ceres/ceres.h>
#include <nlopt.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>

#include "kappa_cost.hpp"
#include "parameter_covariance.hpp"
#include "solver.hpp"

namespace traction::fit {

namespace {

constexpr int kP = runtime::kParamCount;

// ---- Stage 1: global search over the two rates -------------------------------------
//
// For fixed rates (b0, b1) the model is linear in (a0, c0, c1), so the global search
// runs over the rates alone and solves the linear part exactly: a non-negative least
// squares problem in three unknowns, whose optimum is the unconstrained solution on
// the best feasible support among the 2^3 supports (the problem is convex in them).

struct Data {
  const std::vector<double>& s;
  const std::vector<double>& y;
  const std::vector<double>& w;  // empty: all 1
  double weight(std::size_t j) const { return w.empty() ? 1.0 : w[j]; }
};

// The linear part: a0, c0, c1 and (for the linear model) d, the coefficients of the
// columns 1, -exp(-b0 s), -exp(-b1 s), -s.
constexpr int kMaxLinear = 4;

struct LinearSolution {
  double x[kMaxLinear] = {};  // a0, c0, c1, d
  double sse = std::numeric_limits<double>::infinity();
};

LinearSolution solve_linear_part(const Data& d, double b0, double b1, int m) {
  Eigen::Matrix4d G = Eigen::Matrix4d::Zero();
  Eigen::Vector4d h = Eigen::Vector4d::Zero();
  double yy = 0.0;
  for (std::size_t j = 0; j < d.s.size(); ++j) {
    const Eigen::Vector4d a(1.0, -std::exp(-b0 * d.s[j]), -std::exp(-b1 * d.s[j]), m > 3 ? -d.s[j] : 0.0);
    const double w = d.weight(j);
    G.noalias() += w * a * a.transpose();
    h.noalias() += w * d.y[j] * a;
    yy += w * d.y[j] * d.y[j];
  }
  LinearSolution best;
  for (int support = 0; support < (1 << m); ++support) {
    int idx[kMaxLinear];
    int k = 0;
    for (int i = 0; i < m; ++i)
      if (support & (1 << i)) idx[k++] = i;
    Eigen::Vector4d x = Eigen::Vector4d::Zero();
    if (k > 0) {
      Eigen::MatrixXd Gs(k, k);
      Eigen::VectorXd hs(k);
      for (int r = 0; r < k; ++r) {
        hs(r) = h(idx[r]);
        for (int c = 0; c < k; ++c) Gs(r, c) = G(idx[r], idx[c]);
      }
      const Eigen::VectorXd xs = Gs.ldlt().solve(hs);
      if (!xs.allFinite() || (xs.array() < 0.0).any()) continue;
      for (int r = 0; r < k; ++r) x(idx[r]) = xs(r);
    }
    const double sse = yy - 2.0 * x.dot(h) + x.dot(G * x);
    if (sse < best.sse) {
      for (int i = 0; i < kMaxLinear; ++i) best.x[i] = x(i);
      best.sse = sse;
    }
  }
  return best;
}

struct GlobalResult {
  Params q{};
  double sse = std::numeric_limits<double>::infinity();
  int evaluations = 0;
};

struct GlobalObjective {
  const Data* d;
  int linear_unknowns;
  int evaluations = 0;
};

// Rates are searched as x = log(1 + b), which spreads the effort evenly over slow and
// fast exponentials and still includes b = 0.
double global_objective(unsigned /*n*/, const double* x, double* /*grad*/, void* data) {
  auto* obj = static_cast<GlobalObjective*>(data);
  ++obj->evaluations;
  return solve_linear_part(*obj->d, std::expm1(x[0]), std::expm1(x[1]), obj->linear_unknowns).sse;
}

GlobalResult global_search(const Data& d, const CurveFitOptions& o) {
  nlopt::srand(o.seed);
  const int m = o.model == runtime::CurveModel::kTwoExponentialLinear ? 4 : 3;
  GlobalObjective obj{&d, m};
  nlopt::opt opt(nlopt::GN_CRS2_LM, 2);
  const double xmax = std::log1p(o.max_rate);
  opt.set_lower_bounds({0.0, 0.0});
  opt.set_upper_bounds({xmax, xmax});
  opt.set_min_objective(global_objective, &obj);
  opt.set_maxeval(std::max(o.global_evaluations, 50));
  opt.set_xtol_abs(1e-7);
  std::vector<double> x{std::log1p(10.0), std::log1p(1.0)};
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // NLopt throws on roundoff-limited stops; x holds the best point found so far.
  }
  const double b0 = std::expm1(x[0]), b1 = std::expm1(x[1]);
  const LinearSolution lin = solve_linear_part(d, b0, b1, m);
  GlobalResult r;
  r.q = {lin.x[0], lin.x[1], b0, lin.x[2], b1, lin.x[3]};
  r.sse = lin.sse;
  r.evaluations = obj.evaluations;
  return r;
}

// ---- Stage 2: Levenberg-Marquardt polish -------------------------------------------

struct Polished {
  Params q{};
  ceres::Solver::Summary summary;
};

void add_residuals(ceres::Problem& problem, const Data& d, double* p, const CurveFitOptions& o) {
  const std::size_t n = d.s.size();
  const bool robust = o.loss != Loss::kSquared;
  const std::size_t block = robust ? 1 : detail::kPointsPerBlock;
  for (std::size_t begin = 0; begin < n; begin += block) {
    const std::size_t count = std::min(block, n - begin);
    auto* cost = new detail::KappaResiduals(d.s.data(), d.y.data(), d.w.empty() ? nullptr : d.w.data(),
                                            begin, count, detail::Parametrisation::kReference);
    ceres::LossFunction* loss = nullptr;
    if (o.loss == Loss::kHuber) loss = new ceres::HuberLoss(o.loss_scale);
    if (o.loss == Loss::kCauchy) loss = new ceres::CauchyLoss(o.loss_scale);
    problem.AddResidualBlock(cost, loss, &p[0], &p[1], &p[2], &p[3], &p[4], &p[5]);
  }
  for (int i = 0; i < kP; ++i) problem.SetParameterLowerBound(&p[i], 0, 0.0);
  if (o.model == runtime::CurveModel::kTwoExponential) problem.SetParameterBlockConstant(&p[runtime::kD]);
  problem.SetParameterUpperBound(&p[runtime::kB0], 0, o.max_rate);
  problem.SetParameterUpperBound(&p[runtime::kB1], 0, o.max_rate);
  problem.SetParameterUpperBound(&p[runtime::kC0], 0, o.max_amplitude);
  problem.SetParameterUpperBound(&p[runtime::kC1], 0, o.max_amplitude);
}

Polished polish(const Data& d, Params start, const CurveFitOptions& o) {
  double p[kP];
  for (int i = 0; i < kP; ++i) {
    const bool rate = i == runtime::kB0 || i == runtime::kB1;
    const bool amplitude = i == runtime::kC0 || i == runtime::kC1;
    p[i] = std::clamp(start[i], 0.0,
                      rate ? o.max_rate : amplitude ? o.max_amplitude : std::numeric_limits<double>::max());
  }
  if (o.model == runtime::CurveModel::kTwoExponential) p[runtime::kD] = 0.0;
  ceres::Problem problem;
  add_residuals(problem, d, p, o);
  const ceres::Solver::Options so = detail::levenberg_marquardt(
      o.max_iterations, o.function_tolerance, o.parameter_tolerance, o.gradient_tolerance);
  Polished out;
  ceres::Solve(so, &problem, &out.summary);
  for (int i = 0; i < kP; ++i) out.q[i] = p[i];
  return out;
}

// ---- Canonical form ----------------------------------------------------------------

// A parameter this close to its bound is at it: the projection of the bounded solver
// leaves exact zeros, this only catches values that moved by rounding afterwards.
constexpr double kBoundTolerance = 1e-12;

// `s_max` and `scale` (the largest slip and the range of the data) decide when a term is
// negligible: it changes kappa' over the data by less than 1e-9 of the range.
Params canonical(Params q, double s_max, double scale) {
  for (int i = 0; i < kP; ++i)
    if (q[i] < kBoundTolerance) q[i] = 0.0;
  if (q.b1 > q.b0) {
    std::swap(q.c0, q.c1);
    std::swap(q.b0, q.b1);
  }
  // Two terms with (nearly) the same rate are one term at their weighted mean rate; the
  // merged curve differs by about c0 c1 / (c0 + c1) (delta_b s)^2 / 2.
  if (q.c0 > 0.0 && q.c1 > 0.0) {
    const double db = (q.b0 - q.b1) * s_max;
    if (q.c0 * q.c1 / (q.c0 + q.c1) * 0.5 * db * db <= 1e-9 * scale) {
      q.b0 = (q.c0 * q.b0 + q.c1 * q.b1) / (q.c0 + q.c1);
      q.c0 += q.c1;
      q.c1 = 0.0;
      q.b1 = 0.0;
    }
  }
  // A term with b = 0 is the constant c; with c = 0 it is nothing; a negligible one is
  // a constant to rounding. Each is folded into a0 (when that keeps a0 >= 0) and written
  // as (0, 0) in the second slot, since the split between a0 and c is not identifiable.
  auto inert = [&](double c, double b) {
    return c == 0.0 || b == 0.0 || c * -std::expm1(-b * s_max) <= 1e-9 * scale;
  };
  if (inert(q.c0, q.b0) && !inert(q.c1, q.b1)) {
    std::swap(q.c0, q.c1);
    std::swap(q.b0, q.b1);
  }
  if (inert(q.c1, q.b1) && q.a0 - q.c1 >= 0.0) {
    q.a0 -= q.c1;
    q.c1 = 0.0;
    q.b1 = 0.0;
  }
  return q;
}

double sse_of(const Data& d, const Params& q) {
  double sse = 0.0;
  for (std::size_t j = 0; j < d.s.size(); ++j) {
    const double r = d.y[j] - runtime::kappa_prime(q, d.s[j]);
    sse += d.weight(j) * r * r;
  }
  return sse;
}

// ---- Covariance --------------------------------------------------------------------

void fill_covariance(const Data& d, const CurveFitOptions& o, CurveFitSummary& out) {
  double p[kP];
  for (int i = 0; i < kP; ++i) p[i] = out.params[i];
  ceres::Problem problem;
  add_residuals(problem, d, p, o);
  std::vector<double*> blocks;
  std::vector<bool> fixed;
  int free_count = 0;
  for (int i = 0; i < kP; ++i) {
    blocks.push_back(&p[i]);
    fixed.push_back(out.at_bound[i]);
    free_count += out.at_bound[i] ? 0 : 1;
  }
  const int dof = out.num_points - free_count;
  const double variance = dof > 0 ? 2.0 * out.final_cost / dof : std::numeric_limits<double>::quiet_NaN();
  const detail::ParameterCovariance cov = detail::parameter_covariance(problem, blocks, fixed, variance);
  out.covariance_available = cov.available;
  out.covariance_message = cov.message;
  for (int i = 0; i < kP; ++i) {
    out.std_error[i] = cov.std_error[static_cast<std::size_t>(i)];
    for (int k = 0; k < kP; ++k) out.correlation[i][k] = cov.correlation[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)];
  }
}

std::string check_input(const std::vector<double>& s, const std::vector<double>& y,
                        const std::vector<double>& w) {
  if (s.size() != y.size()) return "slip and kappa' have different lengths";
  if (!w.empty() && w.size() != s.size()) return "weights and points have different lengths";
  if (s.size() < 6) return "at least 6 points are needed to fit 5 parameters";
  for (std::size_t j = 0; j < s.size(); ++j) {
    if (!std::isfinite(s[j]) || !std::isfinite(y[j])) return "a point is NaN or infinite";
    if (!w.empty() && !(std::isfinite(w[j]) && w[j] > 0.0)) return "a weight is not positive and finite";
  }
  return {};
}

}  // namespace

const char* to_string(Termination t) noexcept {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kNoConvergence: return "no convergence (iteration limit)";
    case Termination::kFailure: return "solver failure";
    case Termination::kInvalidInput: return "invalid input";
  }
  return "unknown";
}

double curve_nrmse(const Params& q, const std::vector<double>& slip,
                   const std::vector<double>& kappa_prime) {
  if (slip.empty()) return std::numeric_limits<double>::infinity();
  double sse = 0.0;
  for (std::size_t j = 0; j < slip.size(); ++j) {
    const double r = kappa_prime[j] - runtime::kappa_prime(q, slip[j]);
    sse += r * r;
  }
  const auto [lo, hi] = std::minmax_element(kappa_prime.begin(), kappa_prime.end());
  const double range = *hi - *lo;
  const double rmse = std::sqrt(sse / static_cast<double>(slip.size()));
  return range > 0.0 ? rmse / range : std::numeric_limits<double>::infinity();
}

CurveFitSummary fit_curve(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                          const std::vector<double>& weights, const CurveFitOptions& options) {
  CurveFitSummary out;
  out.num_points = static_cast<int>(slip.size());
  if (std::string problem = check_input(slip, kappa_prime, weights); !problem.empty()) {
    out.termination = Termination::kInvalidInput;
    out.message = problem;
    return out;
  }
  const Data d{slip, kappa_prime, weights};
  const double s_max = *std::max_element(slip.begin(), slip.end());
  const auto [y_lo, y_hi] = std::minmax_element(kappa_prime.begin(), kappa_prime.end());
  const double scale = std::max(*y_hi - *y_lo, std::numeric_limits<double>::min());

  std::vector<Params> starts;
  if (options.global_search) {
    const GlobalResult g = global_search(d, options);
    out.global_evaluations = g.evaluations;
    starts.push_back(g.q);
  }
  if (options.start) starts.push_back(*options.start);
  if (starts.empty()) starts.push_back({0.5, 0.5, 10.0, 0.0, 0.0, 0.0});

  bool have = false;
  Polished best;
  double best_sse = 0.0;
  for (const Params& st : starts) {
    Polished p = polish(d, st, options);
    const double sse = sse_of(d, canonical(p.q, s_max, scale));
    // Ties go to the later start (the caller's continuity start): among equally good
    // fits the one closest to the neighbouring curve keeps the family smooth.
    if (!have || sse <= best_sse * (1.0 + 1e-9) + 1e-300) {
      best = std::move(p);
      best_sse = sse;
      have = true;
    }
  }

  out.params = canonical(best.q, s_max, scale);
  for (int i = 0; i < kP; ++i) out.at_bound[i] = out.params[i] == 0.0;
  out.termination = detail::termination_of(best.summary.termination_type);
  out.message = best.summary.message;
  out.iterations = static_cast<int>(best.summary.iterations.size()) - 1;
  out.initial_cost = best.summary.initial_cost;
  out.final_cost = 0.5 * best_sse;
  out.rmse = std::sqrt(best_sse / static_cast<double>(slip.size()));
  out.nrmse = curve_nrmse(out.params, slip, kappa_prime);
  if (!std::isfinite(out.final_cost)) {
    out.termination = Termination::kFailure;
    out.message = "the fit ended at a non-finite cost";
  }
  // An exact fit leaves Levenberg-Marquardt creeping along directions that no longer
  // change the curve (relative tolerances mean little at a cost of 1e-17): residuals at
  // the rounding level of the data are convergence.
  if (out.termination == Termination::kNoConvergence && out.rmse <= 1e-8 * scale) {
    out.termination = Termination::kConverged;
    out.message = "residuals at the rounding level of the data (rmse " + std::to_string(out.rmse) +
                  ") after the iteration limit: " + out.message;
  }
  if (out.usable()) fill_covariance(d, options, out);
  return out;
}

std::string CurveFitSummary::brief_report() const {
  std::ostringstream os;
  os << to_string(termination) << ": nrmse " << nrmse * 100.0 << " %, " << iterations
     << " LM iterations, cost " << final_cost;
  return os.str();
}

std::string CurveFitSummary::full_report() const {
  std::ostringstream os;
  os << "Two-exponential kappa'-curve fit (" << num_points << " points)\n";
  os << "  termination: " << to_string(termination) << " -- " << message << "\n";
  os << "  Levenberg-Marquardt iterations: " << iterations
     << ", global-stage evaluations: " << global_evaluations << "\n";
  os << "  cost: initial " << initial_cost << ", final " << final_cost << "\n";
  os << "  rmse " << rmse << ", nrmse " << nrmse * 100.0 << " %\n";
  for (int i = 0; i < kP; ++i) {
    char line[160];
    if (at_bound[i]) {
      std::snprintf(line, sizeof line, "  %-3s = %-14.8g  (at bound 0)\n", runtime::kParamNames[i], params[i]);
    } else if (std_error[i]) {
      std::snprintf(line, sizeof line, "  %-3s = %-14.8g  +- %.3g\n", runtime::kParamNames[i], params[i], *std_error[i]);
    } else {
      std::snprintf(line, sizeof line, "  %-3s = %-14.8g  (no standard error)\n", runtime::kParamNames[i], params[i]);
    }
    os << line;
  }
  if (!covariance_available && !covariance_message.empty()) os << "  covariance: " << covariance_message << "\n";
  return os.str();
}

}  // namespace traction::fit
