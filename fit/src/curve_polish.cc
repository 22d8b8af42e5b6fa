// Stage 2 of fit_curve: the Levenberg-Marquardt polish, and the covariance of the
// result (curve_fit_detail.hpp).

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "curve_fit_detail.hpp"
#include "kappa_cost.hpp"
#include "normal_equations.hpp"
#include "parameter_covariance.hpp"
#include "solver.hpp"

namespace traction::fit::detail {

namespace {

// From this many points on, the squared loss's residuals reach Ceres as their normal
// equations (normal_equations.hpp): one pass over the points per evaluation and a
// 7 x 6 Jacobian instead of the dense QR of the N x 6 one, with the same cost and, in
// exact arithmetic, the same steps. Below it the dense form is as fast and keeps the
// QR's digits. A robust loss keeps one block per point: Ceres's correction of its
// Gauss-Newton matrix is not the normal equations' reweighting.
constexpr std::size_t kNormalEquationPoints = 2048;

void add_residuals(ceres::Problem& problem, const Data& d, double* p, const CurveFitOptions& o) {
  const std::size_t n = d.s.size();
  const double* w = d.w.empty() ? nullptr : d.w.data();
  const bool robust = o.loss != Loss::kSquared;
  const bool normal_equations = !robust && n >= kNormalEquationPoints;
  const std::size_t block = robust ? 1 : kPointsPerBlock;
  std::vector<std::unique_ptr<ceres::CostFunction>> chunks;
  for (std::size_t begin = 0; begin < n; begin += block) {
    auto cost = std::make_unique<KappaResiduals>(d.s.data(), d.y.data(), w, begin, std::min(block, n - begin),
                                                 Parametrisation::kReference);
    if (normal_equations) {
      chunks.push_back(std::move(cost));
      continue;
    }
    ceres::LossFunction* loss = nullptr;
    if (o.loss == Loss::kHuber) loss = new ceres::HuberLoss(o.loss_scale);
    if (o.loss == Loss::kCauchy) loss = new ceres::CauchyLoss(o.loss_scale);
    problem.AddResidualBlock(cost.release(), loss, &p[0], &p[1], &p[2], &p[3], &p[4], &p[5]);
  }
  if (normal_equations)
    problem.AddResidualBlock(new NormalEquationCost(std::move(chunks), nullptr), nullptr, &p[0], &p[1], &p[2], &p[3],
                             &p[4], &p[5]);
  const Box box = box_of(o);
  for (int i = 0; i < kParamCount; ++i) {
    if (box.held(i)) {
      problem.SetParameterBlockConstant(&p[i]);
      continue;
    }
    problem.SetParameterLowerBound(&p[i], 0, box.lo[i]);
    if (std::isfinite(box.hi[i])) problem.SetParameterUpperBound(&p[i], 0, box.hi[i]);
  }
}

// Ends a polish that starts at the optimum on the search bins once the cost fell by
// less than kSettledVariance residual variances (2 cost / (N - 6)) over the last
// kStationaryWindow iterations: near the optimum a cost change of e residual variances
// is a move of sqrt(2 e) standard errors, and on many points Levenberg-Marquardt
// otherwise creeps on along a flat valley for hundreds of iterations, each a pass over
// every point, that together move the cost by a few 1e-4 residual variances.
class Settled final : public ceres::IterationCallback {
 public:
  explicit Settled(std::size_t points) : dof_(std::max(1.0, static_cast<double>(points) - kParamCount)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    costs_.push_back(s.cost);
    const std::size_t n = costs_.size(), window = kStationaryWindow;
    if (n > window && costs_[n - 1 - window] - s.cost < kSettledVariance * 2.0 * s.cost / dof_)
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  double dof_;
  std::vector<double> costs_;
};

}  // namespace

// `single` holds the second term at b1 = 0 (c1 at its lower bound): the one-exponential
// model, whose polish cannot creep along the flat directions a vanishing second term
// leaves.
Polished polish(const Data& d, Params start, bool single, const CurveFitOptions& o, bool settle) {
  const Box box = box_of(o);
  start = box.clamp(start);
  if (single) start.c1 = box.lo[runtime::kC1], start.b1 = 0.0;
  double p[kParamCount];
  for (int i = 0; i < kParamCount; ++i) p[i] = start[i];
  ceres::Problem problem;
  add_residuals(problem, d, p, o);
  if (single) {
    problem.SetParameterBlockConstant(&p[runtime::kC1]);
    problem.SetParameterBlockConstant(&p[runtime::kB1]);
  }
  ceres::Solver::Options so = levenberg_marquardt(o.solver);
  // Bounds make Ceres search along every projected step (Armijo with cubic
  // interpolation), which cost 5 times the rest of the polish; the trust region alone
  // keeps the step honest, and the polish ends as low (FitCurveReference).
  so.max_num_line_search_step_size_iterations = 0;
  Settled settled(d.s.size());
  if (settle) so.callbacks.push_back(&settled);
  Polished out;
  out.single = single;
  ceres::Solve(so, &problem, &out.summary);
  for (int i = 0; i < kParamCount; ++i) out.q[i] = p[i];
  return out;
}

// Levenberg-Marquardt at its iteration limit while the cost no longer moves: the
// polish creeps along a valley of a (nearly) flat direction, at a stationary point for
// every purpose of the fit. True when the cost fell by less than 1e-10 of itself over
// the last kStationaryWindow iterations.
bool stationary(const ceres::Solver::Summary& s) {
  const auto& it = s.iterations;
  if (static_cast<int>(it.size()) <= kStationaryWindow) return false;
  const double last = it.back().cost;
  const double before = it[it.size() - 1 - kStationaryWindow].cost;
  return before - last <= 1e-10 * last + std::numeric_limits<double>::min();
}

double sse_of(const Data& d, const Params& q) {
  double sse = 0.0;
  for (std::size_t j = 0; j < d.s.size(); ++j) {
    const double r = d.y[j] - runtime::kappa_prime(q, d.s[j]);
    sse += d.weight(j) * r * r;
  }
  return sse;
}

void fill_covariance(const Data& d, const CurveFitOptions& o, CurveFitSummary& out) {
  double p[kParamCount];
  for (int i = 0; i < kParamCount; ++i) p[i] = out.params[i];
  ceres::Problem problem;
  add_residuals(problem, d, p, o);
  std::vector<double*> blocks;
  std::vector<bool> fixed;
  int free_count = 0;
  for (int i = 0; i < kParamCount; ++i) {
    blocks.push_back(&p[i]);
    fixed.push_back(!out.is_free(i));
    free_count += out.is_free(i) ? 1 : 0;
  }
  out.dof = out.num_points - free_count;
  const double variance = out.dof > 0 ? 2.0 * out.final_cost / out.dof : std::numeric_limits<double>::quiet_NaN();
  const ParameterCovariance cov = parameter_covariance(problem, blocks, fixed, variance);
  out.covariance_available = cov.available;
  out.covariance_message = cov.message;
  const double t = out.dof > 0 ? student_t_quantile(0.975, out.dof) : 0.0;
  for (int i = 0; i < kParamCount; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    out.std_error[i] = cov.std_error[ii];
    for (int k = 0; k < kParamCount; ++k) {
      out.correlation[i][k] = cov.correlation[ii][static_cast<std::size_t>(k)];
      out.covariance[i][k] = cov.covariance[ii][static_cast<std::size_t>(k)];
    }
    if (out.std_error[i]) out.ci95[i] = std::array<double, 2>{out.params[i] - t * *out.std_error[i], out.params[i] + t * *out.std_error[i]};
  }
}

}  // namespace traction::fit::detail
