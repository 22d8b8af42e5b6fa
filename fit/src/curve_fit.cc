#include "traction/fit/curve_fit.hpp"

#include "traction/fit/thread_pool.hpp"

#include <ceres/ceres.h>

#include <nlopt.hpp>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "kappa_cost.hpp"
#include "parameter_covariance.hpp"
#include "points.hpp"
#include "solver.hpp"

namespace traction::fit {

namespace {

constexpr int kP = runtime::kParamCount;

// ---- Stage 1: start search over the two rates --------------------------------------
//
// For fixed rates (b0, b1) the model is linear in (a0, c0, c1, d), so the search runs
// over the rates alone and solves the linear part exactly under its bounds (a fixed
// one held at its value): a convex quadratic programme in at most four unknowns whose
// optimum is the unconstrained optimum on one face of the box, so every face is tried
// and the best feasible one kept. The rates run over a fixed grid, dense in log b, that
// holds the degenerate regimes explicitly: one exponential (b1 = 0: the second term is
// a constant and drops out), a slow second term (b1 down to kMinGridRate, where
// c1 e^(-b1 s) acts as a straight line) and two close rates (neighbouring cells). The
// local minima of the grid start the Levenberg-Marquardt polish.

using detail::Data;

// The bounds a fit works in: the options' bounds with fixed parameters (and d outside
// the model) as lower == upper, and the order of the terms (b1 <= b0) applied to the
// rates' bounds. A parameter with lower == upper is held.
struct Box {
  std::array<double, kP> lo{}, hi{};
  bool held(int i) const { return lo[i] == hi[i]; }
  bool contains(const Params& q) const {
    for (int i = 0; i < kP; ++i)
      if (!(q[i] >= lo[i] && q[i] <= hi[i])) return false;
    return true;
  }
  Params clamp(Params q) const {
    for (int i = 0; i < kP; ++i) q[i] = std::clamp(q[i], lo[i], hi[i]);
    return q;
  }
};

Box box_of(const CurveFitOptions& o) {
  Box b{o.lower, o.upper};
  for (int i = 0; i < kP; ++i) {
    if (o.fixed[i]) b.lo[i] = b.hi[i] = *o.fixed[i];
    if (!runtime::model_fits(o.model, i)) b.lo[i] = b.hi[i] = 0.0;
  }
  b.hi[runtime::kB1] = std::min(b.hi[runtime::kB1], b.hi[runtime::kB0]);
  b.lo[runtime::kB0] = std::max(b.lo[runtime::kB0], b.lo[runtime::kB1]);
  return b;
}

// Points the search runs on: the data or, above kSearchPoints points, that many equal
// slip bins (bin_by_slip). Binning changes the least-squares cost by
// a constant and by the model's curvature within a bin, which moves the rates by far
// less than a grid cell; the polish that decides the result runs on all points.
constexpr std::size_t kSearchPoints = 256;

// Relative cost within which two fits are equally good (see the starts in fit_curve).
constexpr double kTieTolerance = 1e-7;

// Start of the polish without a global search or a caller's start: one exponential
// through kappa'(0) = 0 that saturates at 0.5 by s ~ 0.3, the middle of the shipped soils.
constexpr Params kPolishOnlyStart{0.5, 0.5, 10.0, 0.0, 0.0, 0.0};

// Local minima of the grid that start a polish, and the budget of each refinement.
constexpr int kMaxGridStarts = 6;
constexpr int kRefineEvaluations = 400;

struct Points {
  std::vector<double> s, y, w;
};

Points search_points(const Data& d) {
  Points p;
  if (d.s.size() <= kSearchPoints) {
    p.s = d.s;
    p.y = d.y;
    for (std::size_t j = 0; j < d.s.size(); ++j) p.w.push_back(d.weight(j));
    return p;
  }
  BinnedPoints b = bin_by_slip(d.s, d.y, d.w, static_cast<int>(kSearchPoints));
  p.s = std::move(b.slip);
  p.y = std::move(b.kappa_prime);
  p.w = std::move(b.weight);
  return p;
}

// Rates of the grid: 0 (no second term) and kGridRates values from kMinGridRate to the
// largest rate bound, evenly spaced in log b (a factor of about 1.26 between neighbours
// for the default bound), and the rates' bounds themselves (a fixed rate is its bound).
constexpr int kGridRates = 64;
constexpr double kMinGridRate = 1e-4;

std::vector<double> grid_rates(const Box& box) {
  const double top = std::max(box.hi[runtime::kB0], 2.0 * kMinGridRate);
  std::vector<double> b{0.0};
  const double lo = std::log(kMinGridRate), hi = std::log(top);
  for (int i = 0; i < kGridRates; ++i) b.push_back(std::exp(lo + (hi - lo) * i / (kGridRates - 1)));
  b.back() = top;
  for (int i : {runtime::kB0, runtime::kB1}) b.insert(b.end(), {box.lo[i], box.hi[i]});
  std::sort(b.begin(), b.end());
  b.erase(std::unique(b.begin(), b.end()), b.end());
  return b;
}

// Unknowns of the linear part, in this order: a0, c0, c1, d (columns 1, -E0, -E1, -s).
constexpr int kLinear = 4;

struct LinearPart {
  double x[kLinear] = {};
  double sse = std::numeric_limits<double>::infinity();
};

// The box of the linear part for one regime (`single`: b1 = 0, the second term a
// constant, not identifiable beside a0, so c1 is held at its lower bound) and its faces
// in the order they are tried: fewest active bounds first, each as its state per unknown
// (0 free, 1 at lo, 2 at hi); a held unknown is always at lo, an infinite upper bound
// never active. Made once per fit and regime, not per rate pair.
struct LinearBox {
  std::array<double, kLinear> lo{}, hi{};
  bool single = false;
  int faces = 0;
  std::array<std::array<signed char, kLinear>, 81> face{};  // 3^kLinear states at most
};

LinearBox linear_box(const Box& box, bool single) {
  using runtime::kA0, runtime::kC0, runtime::kC1, runtime::kD;
  LinearBox b;
  b.lo = {box.lo[kA0], box.lo[kC0], box.lo[kC1], box.lo[kD]};
  b.hi = {box.hi[kA0], box.hi[kC0], single ? box.lo[kC1] : box.hi[kC1], box.hi[kD]};
  b.single = single;
  for (int active = 0; active <= kLinear; ++active) {
    for (int code = 0; code < static_cast<int>(b.face.size()); ++code) {
      std::array<signed char, kLinear> state{};
      int count = 0;
      bool skip = false;
      for (int i = 0, c = code; i < kLinear; ++i, c /= 3) {
        state[i] = static_cast<signed char>(c % 3);
        const bool held = b.lo[i] == b.hi[i];
        if (held && state[i] != 1) skip = true;
        if (state[i] == 2 && !std::isfinite(b.hi[i])) skip = true;
        count += (state[i] != 0 && !held) ? 1 : 0;
      }
      if (!skip && count == active) b.face[b.faces++] = state;
    }
  }
  return b;
}

// min ||sqrt(W)(y - A x)||^2 over the box, from the normal equations G x = h and
// yy = y^T W y. The problem is convex, so the first face of the box (fewest active
// bounds first) whose minimiser is feasible and meets the KKT conditions (the gradient
// G x - h >= 0 at a lower bound, <= 0 at an upper one) is the optimum.
LinearPart bounded_least_squares(const Eigen::Matrix4d& G, const Eigen::Vector4d& h, double yy, const LinearBox& box) {
  const auto& lo = box.lo;
  const auto& hi = box.hi;
  LinearPart best;
  auto solve_face = [&](const std::array<signed char, kLinear>& state) {
    Eigen::Vector4d x = Eigen::Vector4d::Zero();
    int idx[kLinear];
    int k = 0;
    for (int i = 0; i < kLinear; ++i) {
      if (state[i] == 0) idx[k++] = i;
      if (state[i] == 1) x(i) = lo[i];
      if (state[i] == 2) x(i) = hi[i];
    }
    if (k > 0) {
      const Eigen::Vector4d rhs = h - G * x;  // the fixed unknowns moved to the right
      // At most 4 x 4: fixed storage, no allocation in the search's inner loop.
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kLinear, kLinear> Gs(k, k);
      Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kLinear, 1> hs(k);
      for (int r = 0; r < k; ++r) {
        hs(r) = rhs(idx[r]);
        for (int c = 0; c < k; ++c) Gs(r, c) = G(idx[r], idx[c]);
      }
      const Eigen::LDLT<decltype(Gs)> ldlt(Gs);
      if (ldlt.info() != Eigen::Success) return false;
      const decltype(hs) xs = ldlt.solve(hs);
      for (int r = 0; r < k; ++r)
        if (!std::isfinite(xs(r)) || xs(r) < lo[idx[r]] || xs(r) > hi[idx[r]]) return false;
      for (int r = 0; r < k; ++r) x(idx[r]) = xs(r);
    }
    const double sse = std::max(0.0, yy - 2.0 * x.dot(h) + x.dot(G * x));
    if (sse < best.sse) {
      for (int i = 0; i < kLinear; ++i) best.x[i] = x(i);
      best.sse = sse;
    }
    // KKT: no bound that the cost would rather leave.
    const Eigen::Vector4d grad = G * x - h;
    const double tol = 1e-12 * (std::fabs(h.maxCoeff()) + std::fabs(h.minCoeff()) + 1e-300);
    for (int i = 0; i < kLinear; ++i) {
      if (lo[i] == hi[i]) continue;  // held: no condition
      if (state[i] == 1 && grad(i) < -tol) return false;
      if (state[i] == 2 && grad(i) > tol) return false;
    }
    return true;
  };
  for (int f = 0; f < box.faces; ++f)
    if (solve_face(box.face[f])) return best;
  return best;
}

// Weighted sums that the normal equations of the linear part are made of: over the
// points, of w, w y, w s, w y^2, w s^2, w s y, and per exponential E = exp(-b s) of
// w E, w E y, w E s; `ee` is sum w E0 E1 etc. for the pair.
struct Sums {
  double w = 0, y = 0, s = 0, yy = 0, ss = 0, sy = 0;
};
struct RateSums {
  double e = 0, ey = 0, es = 0, ee = 0;  // ee: sum w E^2
};

Sums point_sums(const Points& p) {
  Sums t;
  for (std::size_t j = 0; j < p.s.size(); ++j) {
    t.w += p.w[j];
    t.y += p.w[j] * p.y[j];
    t.s += p.w[j] * p.s[j];
    t.yy += p.w[j] * p.y[j] * p.y[j];
    t.ss += p.w[j] * p.s[j] * p.s[j];
    t.sy += p.w[j] * p.s[j] * p.y[j];
  }
  return t;
}

// The linear part for rates with sums r0, r1 and cross sum e01 = sum w E0 E1, in the
// box of its regime.
LinearPart solve_linear_part(const Sums& t, const RateSums& r0, const RateSums& r1, double e01, const LinearBox& box) {
  Eigen::Matrix4d G;
  G << t.w, -r0.e, -r1.e, -t.s,
       -r0.e, r0.ee, e01, r0.es,
       -r1.e, e01, r1.ee, r1.es,
       -t.s, r0.es, r1.es, t.ss;
  const Eigen::Vector4d h(t.y, -r0.ey, -r1.ey, -t.sy);
  return bounded_least_squares(G, h, t.yy, box);
}

Params params_of(const LinearPart& lin, double b0, double b1, bool single) {
  return {lin.x[0], lin.x[1], b0, lin.x[2], single ? 0.0 : b1, lin.x[3]};
}

bool in_range(const Box& box, int i, double v) { return v >= box.lo[i] && v <= box.hi[i]; }

struct Candidate {
  Params q{};
  bool single = false;  // one exponential: (c1, b1) = (0, 0)
  double sse = std::numeric_limits<double>::infinity();
};

struct SearchResult {
  std::vector<Candidate> starts;  // the grid's best local minima, best first, then the degenerate regimes' best cells
  Candidate single;               // the best one-exponential cell
  int evaluations = 0;            // rate pairs solved
};

// The grid search. Cell (i, j), i > j, holds b0 = rate[i] > b1 = rate[j]; j = 0 is the
// one-exponential model.
SearchResult search_rates(const Points& p, const Box& box, int max_starts) {
  const std::vector<double> rate = grid_rates(box);
  const int g = static_cast<int>(rate.size());
  const std::size_t n = p.s.size();
  const Sums t = point_sums(p);
  std::vector<std::vector<double>> e(g, std::vector<double>(n));
  std::vector<RateSums> rs(g);
  for (int i = 0; i < g; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double ej = std::exp(-rate[i] * p.s[j]);
      e[i][j] = ej;
      rs[i].e += p.w[j] * ej;
      rs[i].ey += p.w[j] * ej * p.y[j];
      rs[i].es += p.w[j] * ej * p.s[j];
      rs[i].ee += p.w[j] * ej * ej;
    }
  }
  const LinearBox one = linear_box(box, true), two = linear_box(box, false);
  SearchResult out;
  std::vector<std::vector<Candidate>> cell(g, std::vector<Candidate>(g));
  for (int i = 1; i < g; ++i) {
    for (int j = 0; j < i; ++j) {
      if (!in_range(box, runtime::kB0, rate[i]) || !in_range(box, runtime::kB1, rate[j])) continue;
      double e01 = 0.0;
      for (std::size_t l = 0; l < n; ++l) e01 += p.w[l] * e[i][l] * e[j][l];
      const bool single = j == 0;
      const LinearPart lin = solve_linear_part(t, rs[i], rs[j], e01, single ? one : two);
      ++out.evaluations;
      cell[i][j] = {params_of(lin, rate[i], rate[j], single), single, lin.sse};
      if (single && lin.sse < out.single.sse) out.single = cell[i][j];
    }
  }
  // Local minima over the triangle (8-neighbourhood), best first, one per value (a flat
  // valley, such as a vanishing second term, makes many equal cells), and the best cell
  // of each degenerate regime: the fast rate at its bound (a step at s = 0 that takes up
  // the first points), two neighbouring rates, and the slow term at its amplitude bound
  // (c1 e^(-b1 s) as a straight line of slope c1 b1).
  std::vector<Candidate> minima;
  Candidate at_bound, close_rates, line;
  for (int i = 1; i < g; ++i) {
    for (int j = 0; j < i; ++j) {
      const Candidate& here = cell[i][j];
      if (rate[i] == box.hi[runtime::kB0] && j > 0 && here.sse < at_bound.sse) at_bound = here;
      if (j > 0 && here.q.c1 >= box.hi[runtime::kC1] && here.sse < line.sse) line = here;
      if (j == i - 1 && j > 0 && here.sse < close_rates.sse) close_rates = here;
      bool minimum = std::isfinite(here.sse);
      for (int di = -1; di <= 1 && minimum; ++di)
        for (int dj = -1; dj <= 1 && minimum; ++dj) {
          const int a = i + di, b = j + dj;
          if ((di == 0 && dj == 0) || a < 1 || a >= g || b < 0 || b >= a) continue;
          minimum = here.sse <= cell[a][b].sse;
        }
      if (minimum) minima.push_back(here);
    }
  }
  std::stable_sort(minima.begin(), minima.end(), [](const Candidate& x, const Candidate& y) { return x.sse < y.sse; });
  for (const Candidate& c : minima) {
    if (static_cast<int>(out.starts.size()) == max_starts) break;
    const bool repeat = std::any_of(out.starts.begin(), out.starts.end(), [&](const Candidate& taken) {
      return std::fabs(taken.sse - c.sse) <= 1e-12 * std::max(taken.sse, c.sse);
    });
    if (!repeat) out.starts.push_back(c);
  }
  for (const Candidate& c : {at_bound, close_rates, line})
    if (std::isfinite(c.sse)) out.starts.push_back(c);
  return out;
}

// Refines a candidate over its rates alone (variable projection: the linear part solved
// exactly under its bounds at every step), in log b with NLopt's BOBYQA. This walks the
// valleys a vanishing or straight-line second term makes, where Levenberg-Marquardt
// on all parameters creeps: along c1 b1 = const the cost is nearly flat in the full
// parameters but a smooth function of b1 alone.
constexpr double kMinRefinedRate = 1e-7;

// The linear part at rates (b0, b1) from the points themselves.
LinearPart project(const Points& p, const Sums& t, double b0, double b1, const LinearBox& box) {
  const bool single = box.single;
  RateSums r0, r1;
  double e01 = 0.0;
  for (std::size_t j = 0; j < p.s.size(); ++j) {
    const double w = p.w[j];
    const double e0 = std::exp(-b0 * p.s[j]), e1 = single ? 1.0 : std::exp(-b1 * p.s[j]);
    r0.e += w * e0, r0.ey += w * e0 * p.y[j], r0.es += w * e0 * p.s[j], r0.ee += w * e0 * e0;
    r1.e += w * e1, r1.ey += w * e1 * p.y[j], r1.es += w * e1 * p.s[j], r1.ee += w * e1 * e1;
    e01 += w * e0 * e1;
  }
  return solve_linear_part(t, r0, r1, e01, box);
}

// The rates a refinement varies (in log b): those not held, b1 only with a second term.
struct Projection {
  const Points& p;
  const Sums& t;
  LinearBox box;
  std::vector<int> free;  // runtime::kB0 and/or runtime::kB1
  double rate[2];         // b0, b1 at the start; the free ones replaced by x
  double rates(const double* x, int which) const {
    for (std::size_t f = 0; f < free.size(); ++f)
      if (free[f] == which) return std::exp(x[f]);
    return rate[which == runtime::kB0 ? 0 : 1];
  }
};

double projected_objective(unsigned /*n*/, const double* x, double* /*grad*/, void* data) {
  const auto* pr = static_cast<const Projection*>(data);
  return project(pr->p, pr->t, pr->rates(x, runtime::kB0), pr->rates(x, runtime::kB1), pr->box).sse;
}

Candidate refine_rates(const Points& p, const Candidate& c, const Box& box) {
  const Sums t = point_sums(p);
  Projection pr{p, t, linear_box(box, c.single), {}, {c.q.b0, c.single ? 0.0 : c.q.b1}};
  std::vector<double> x, lower, upper, step;
  for (int i : {runtime::kB0, runtime::kB1}) {
    if (box.held(i) || (i == runtime::kB1 && c.single)) continue;
    const double lo = std::log(std::max(box.lo[i], kMinRefinedRate)), hi = std::max(std::log(box.hi[i]), lo);
    if (!(hi > lo)) continue;  // a box of one rate: nothing to refine
    pr.free.push_back(i);
    x.push_back(std::clamp(std::log(std::max(c.q[i], kMinRefinedRate)), lo, hi));
    lower.push_back(lo);
    upper.push_back(hi);
    // BOBYQA needs the bounds at least two initial steps apart (narrow --bounds).
    step.push_back(std::min(0.1, (hi - lo) / 4.0));
  }
  if (x.empty()) return c;
  const auto n = static_cast<unsigned>(x.size());
  nlopt::opt opt(n > 1 ? nlopt::LN_BOBYQA : nlopt::LN_SBPLX, n);
  opt.set_lower_bounds(lower);
  opt.set_upper_bounds(upper);
  opt.set_min_objective(projected_objective, &pr);
  opt.set_xtol_abs(1e-10);
  opt.set_ftol_rel(1e-15);
  opt.set_maxeval(kRefineEvaluations);
  opt.set_initial_step(step);
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const std::runtime_error&) {
    // NLopt's run-time stops (roundoff-limited, generic failure) leave x at the best
    // point found so far, which is all a refinement needs; a bad argument or a failed
    // allocation (std::invalid_argument, std::bad_alloc) is a fault and propagates.
  }
  const double b0 = pr.rates(x.data(), runtime::kB0), b1 = pr.rates(x.data(), runtime::kB1);
  const LinearPart lin = project(p, t, b0, b1, pr.box);
  if (!(lin.sse < c.sse)) return c;
  return {params_of(lin, b0, b1, c.single), c.single, lin.sse};
}

// Starts drawn log-uniform in the rates' boxes (CurveFitOptions::random_starts), each
// with its linear part solved exactly. The uniform transform is written here (53 bits of
// the generator's output), so the draws are the same with every standard library.
std::vector<Candidate> random_candidates(const Points& p, const Box& box, int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  auto draw = [&](int i) {
    if (box.held(i)) return box.lo[i];
    const double lo = std::log(std::max(box.lo[i], kMinGridRate)), hi = std::log(std::max(box.hi[i], kMinGridRate));
    return std::exp(lo + (hi - lo) * uniform());
  };
  const Sums t = point_sums(p);
  const LinearBox two = linear_box(box, false);
  std::vector<Candidate> out;
  for (int c = 0; c < count; ++c) {
    double b0 = draw(runtime::kB0), b1 = draw(runtime::kB1);
    if (b1 > b0 && in_range(box, runtime::kB0, b1) && in_range(box, runtime::kB1, b0)) std::swap(b0, b1);
    b1 = std::min(b1, b0);
    const LinearPart lin = project(p, t, b0, b1, two);
    out.push_back({params_of(lin, b0, b1, false), false, lin.sse});
  }
  return out;
}

// ---- Stage 2: Levenberg-Marquardt polish -------------------------------------------

struct Polished {
  Params q{};
  bool single = false;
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
  const Box box = box_of(o);
  for (int i = 0; i < kP; ++i) {
    if (box.held(i)) {
      problem.SetParameterBlockConstant(&p[i]);
      continue;
    }
    problem.SetParameterLowerBound(&p[i], 0, box.lo[i]);
    if (std::isfinite(box.hi[i])) problem.SetParameterUpperBound(&p[i], 0, box.hi[i]);
  }
}

// `single` holds the second term at b1 = 0 (c1 at its lower bound): the one-exponential
// model, whose polish cannot creep along the flat directions a vanishing second term
// leaves.
Polished polish(const Data& d, Params start, bool single, const CurveFitOptions& o) {
  const Box box = box_of(o);
  start = box.clamp(start);
  if (single) start.c1 = box.lo[runtime::kC1], start.b1 = 0.0;
  double p[kP];
  for (int i = 0; i < kP; ++i) p[i] = start[i];
  ceres::Problem problem;
  add_residuals(problem, d, p, o);
  if (single) {
    problem.SetParameterBlockConstant(&p[runtime::kC1]);
    problem.SetParameterBlockConstant(&p[runtime::kB1]);
  }
  const ceres::Solver::Options so = detail::levenberg_marquardt(o.solver);
  Polished out;
  out.single = single;
  ceres::Solve(so, &problem, &out.summary);
  for (int i = 0; i < kP; ++i) out.q[i] = p[i];
  return out;
}

// Levenberg-Marquardt at its iteration limit while the cost no longer moves: the
// polish creeps along a valley of a (nearly) flat direction, at a stationary point for
// every purpose of the fit. True when the cost fell by less than 1e-10 of itself over
// the last kStationaryWindow iterations.
constexpr int kStationaryWindow = 10;
bool stationary(const ceres::Solver::Summary& s) {
  const auto& it = s.iterations;
  if (static_cast<int>(it.size()) <= kStationaryWindow) return false;
  const double last = it.back().cost;
  const double before = it[it.size() - 1 - kStationaryWindow].cost;
  return before - last <= 1e-10 * last + std::numeric_limits<double>::min();
}

// ---- Canonical form ----------------------------------------------------------------

// A parameter this close to its bound is at it: the projection of the bounded solver
// leaves exact zeros, this only catches values that moved by rounding afterwards.
constexpr double kBoundTolerance = 1e-12;

// `s_max` and `scale` (the largest slip and the range of the data) decide when a term is
// negligible: it changes kappa' over the data by less than 1e-9 of the range. Each step
// is taken only when its result stays within the fit's bounds (a fixed parameter, or
// terms whose bounds differ, keep their slots).
Params canonical(Params q, double s_max, double scale, const Box& box) {
  auto within = [&](const Params& next) {
    if (!box.contains(next)) return false;
    q = next;
    return true;
  };
  for (int i = 0; i < kP; ++i)
    if (q[i] < kBoundTolerance && box.lo[i] == 0.0) q[i] = 0.0;
  auto swapped = [](Params x) {
    std::swap(x.c0, x.c1);
    std::swap(x.b0, x.b1);
    return x;
  };
  if (q.b1 > q.b0) within(swapped(q));
  // Two terms with (nearly) the same rate are one term at their weighted mean rate; the
  // merged curve differs by about c0 c1 / (c0 + c1) (delta_b s)^2 / 2.
  if (q.c0 > 0.0 && q.c1 > 0.0) {
    const double db = (q.b0 - q.b1) * s_max;
    if (q.c0 * q.c1 / (q.c0 + q.c1) * 0.5 * db * db <= 1e-9 * scale) {
      Params m = q;
      m.b0 = (q.c0 * q.b0 + q.c1 * q.b1) / (q.c0 + q.c1);
      m.c0 += q.c1;
      m.c1 = 0.0;
      m.b1 = 0.0;
      within(m);
    }
  }
  // A term with b = 0 is the constant c; with c = 0 it is nothing; a negligible one is
  // a constant to rounding. Each is folded into a0 (when that keeps a0 >= 0) and written
  // as (0, 0) in the second slot, since the split between a0 and c is not identifiable.
  auto inert = [&](double c, double b) {
    return c == 0.0 || b == 0.0 || c * -std::expm1(-b * s_max) <= 1e-9 * scale;
  };
  if (inert(q.c0, q.b0) && !inert(q.c1, q.b1)) within(swapped(q));
  if (inert(q.c1, q.b1) && q.a0 - q.c1 >= 0.0) {
    Params f = q;
    f.a0 -= q.c1;
    f.c1 = 0.0;
    f.b1 = 0.0;
    within(f);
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
    fixed.push_back(!out.is_free(i));
    free_count += out.is_free(i) ? 1 : 0;
  }
  out.dof = out.num_points - free_count;
  const double variance = out.dof > 0 ? 2.0 * out.final_cost / out.dof : std::numeric_limits<double>::quiet_NaN();
  const detail::ParameterCovariance cov = detail::parameter_covariance(problem, blocks, fixed, variance);
  out.covariance_available = cov.available;
  out.covariance_message = cov.message;
  const double t = out.dof > 0 ? student_t_quantile(0.975, out.dof) : 0.0;
  for (int i = 0; i < kP; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    out.std_error[i] = cov.std_error[ii];
    for (int k = 0; k < kP; ++k) {
      out.correlation[i][k] = cov.correlation[ii][static_cast<std::size_t>(k)];
      out.covariance[i][k] = cov.covariance[ii][static_cast<std::size_t>(k)];
    }
    if (out.std_error[i]) out.ci95[i] = std::array<double, 2>{out.params[i] - t * *out.std_error[i], out.params[i] + t * *out.std_error[i]};
  }
}

std::string check_input(const std::vector<double>& s, const std::vector<double>& y,
                        const std::vector<double>& w) {
  if (std::string problem = detail::check_points(Data{s, y, w}, "kappa'"); !problem.empty()) return problem;
  if (s.size() < 6) return "at least 6 points are needed to fit a curve";
  return {};
}

}  // namespace

namespace {
bool refuse(std::string* error, const char* why) {
  if (error) *error = why;
  return false;
}
bool positive(double x) { return std::isfinite(x) && x > 0.0; }
}  // namespace

bool LeastSquaresOptions::IsValid(std::string* error) const {
  if (max_iterations < 1) return refuse(error, "max_iterations must be at least 1");
  for (double t : {function_tolerance, parameter_tolerance, gradient_tolerance})
    if (!(positive(t) && t < 1.0)) return refuse(error, "a solver tolerance is outside (0, 1)");
  return true;
}

bool CurveFitOptions::IsValid(std::string* error) const {
  if (!solver.IsValid(error)) return false;
  if (!positive(loss_scale)) return refuse(error, "loss_scale must be finite and positive");
  for (int i = 0; i < kP; ++i) {
    const char* name = runtime::kParamNames[i];
    const bool must_be_finite = i == runtime::kC0 || i == runtime::kB0 || i == runtime::kC1 || i == runtime::kB1;
    if (!(std::isfinite(lower[i]) && lower[i] >= 0.0))
      return refuse(error, (std::string("the lower bound of ") + name + " must be finite and >= 0").c_str());
    if (std::isnan(upper[i]) || upper[i] < lower[i] || (must_be_finite && !std::isfinite(upper[i])))
      return refuse(error, (std::string("the upper bound of ") + name + " must be " +
                            (must_be_finite ? "finite and " : "") + "at least its lower bound").c_str());
    if (fixed[i]) {
      if (!(std::isfinite(*fixed[i]) && *fixed[i] >= lower[i] && *fixed[i] <= upper[i]))
        return refuse(error, (std::string("the fixed value of ") + name + " must be finite and within its bounds").c_str());
    }
  }
  if (random_starts < 0 || random_starts > 10000) return refuse(error, "random_starts must be in [0, 10000]");
  const Box box = box_of(*this);
  for (int i : {runtime::kB0, runtime::kB1})
    if (!(box.lo[i] <= box.hi[i]))
      return refuse(error, "the bounds of b0 and b1 leave no rates with b1 <= b0 (b0 is the faster term)");
  if (start) {
    for (int i = 0; i < kP; ++i)
      if (!(std::isfinite((*start)[i]) && (*start)[i] >= 0.0))
        return refuse(error, "the start parameters must be finite and >= 0");
  }
  for (int i = 0; i < kP; ++i) {
    if (user_start[i] && !(std::isfinite(*user_start[i]) && *user_start[i] >= 0.0))
      return refuse(error, (std::string("the start value of ") + runtime::kParamNames[i] + " must be finite and >= 0").c_str());
  }
  return true;
}

const char* to_string(Termination t) noexcept {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kNoConvergence: return "no convergence (iteration limit)";
    case Termination::kFailure: return "solver failure";
    case Termination::kInvalidInput: return "invalid input";
    case Termination::kImplausible: return "outside physical ranges";
  }
  return "unknown";
}

BinnedPoints bin_by_slip(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                         const std::vector<double>& weights, int bins) {
  BinnedPoints out;
  if (slip.empty() || bins < 1) return out;
  const auto [lo, hi] = std::minmax_element(slip.begin(), slip.end());
  const double width = (*hi - *lo) / bins;
  std::vector<double> sw(static_cast<std::size_t>(bins), 0.0), sy(sw), ww(sw);
  for (std::size_t j = 0; j < slip.size(); ++j) {
    const int b = width > 0.0 ? std::min(bins - 1, static_cast<int>((slip[j] - *lo) / width)) : 0;
    const double w = weights.empty() ? 1.0 : weights[j];
    sw[b] += w * slip[j];
    sy[b] += w * kappa_prime[j];
    ww[b] += w;
  }
  for (int b = 0; b < bins; ++b) {
    if (!(ww[b] > 0.0)) continue;
    out.slip.push_back(sw[b] / ww[b]);
    out.kappa_prime.push_back(sy[b] / ww[b]);
    out.weight.push_back(ww[b]);
  }
  return out;
}

double curve_nrmse(const Params& q, const std::vector<double>& slip,
                   const std::vector<double>& kappa_prime, const std::vector<double>& weights) {
  if (slip.empty()) return std::numeric_limits<double>::infinity();
  const Data d{slip, kappa_prime, weights};
  double total = 0.0;
  for (std::size_t j = 0; j < slip.size(); ++j) total += d.weight(j);
  const auto [lo, hi] = std::minmax_element(kappa_prime.begin(), kappa_prime.end());
  const double range = *hi - *lo;
  const double rmse = std::sqrt(sse_of(d, q) / total);
  return range > 0.0 ? rmse / range : std::numeric_limits<double>::infinity();
}

namespace {

// The user's start values over `base` (the others), within the bounds; none without any.
std::optional<Params> user_start(const CurveFitOptions& o, Params base, const Box& box) {
  if (std::none_of(o.user_start.begin(), o.user_start.end(), [](const auto& v) { return v.has_value(); })) return {};
  for (int i = 0; i < kP; ++i)
    if (o.user_start[i]) base[i] = *o.user_start[i];
  return box.clamp(base);
}

}  // namespace

CurveFitSummary fit_curve(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                          const std::vector<double>& weights, const CurveFitOptions& options) {
  CurveFitSummary out;
  out.num_points = static_cast<int>(slip.size());
  std::string problem = check_input(slip, kappa_prime, weights);
  if (problem.empty() && !options.IsValid(&problem)) problem = "invalid options: " + problem;
  if (!problem.empty()) {
    out.termination = Termination::kInvalidInput;
    out.message = problem;
    return out;
  }
  const Data d{slip, kappa_prime, weights};
  const Box box = box_of(options);
  const double s_max = *std::max_element(slip.begin(), slip.end());
  const auto [y_lo, y_hi] = std::minmax_element(kappa_prime.begin(), kappa_prime.end());
  const double scale = std::max(*y_hi - *y_lo, std::numeric_limits<double>::min());

  // Starts: the grid's best local minima, the random starts, its best one-exponential cell (polished as
  // one exponential), and the caller's start, in that order: ties (within 1e-7 of the
  // cost) go to the later start, so an equally good simpler fit, and then the
  // continuity start (the neighbouring curve of a family), win; that keeps the
  // parameters of a family's curves on one branch where the data cannot tell.
  const Points pts = search_points(d);
  const bool reduced = pts.s.size() < slip.size();
  const Data search{pts.s, pts.y, pts.w};
  std::vector<Candidate> starts;
  if (options.global_search) {
    const SearchResult g = search_rates(pts, box, kMaxGridStarts);
    out.global_evaluations = g.evaluations;
    starts = g.starts;
    // Random starts before the simpler and the continuity start, which win ties.
    for (const Candidate& c : random_candidates(pts, box, options.random_starts, options.seed)) starts.push_back(c);
    if (std::isfinite(g.single.sse)) starts.push_back(g.single);
    if (const auto q = user_start(options, g.starts.empty() ? kPolishOnlyStart : g.starts.front().q, box)) {
      const bool single = q->b1 == 0.0 || (q->c1 == 0.0 && box.lo[runtime::kB1] == 0.0);
      starts.push_back({*q, single, project(pts, point_sums(pts), q->b0, q->b1, linear_box(box, single)).sse});
    }
    if (options.start) {
      const Params q = box.clamp(*options.start);
      const bool single = q.b1 == 0.0 || (q.c1 == 0.0 && box.lo[runtime::kB1] == 0.0);
      starts.push_back({q, single, project(pts, point_sums(pts), q.b0, q.b1, linear_box(box, single)).sse});
    }
    run_indexed(options.pool, starts.size(), [&](std::size_t i) { starts[i] = refine_rates(pts, starts[i], box); });
  } else {
    const Params q = box.clamp(options.start.value_or(kPolishOnlyStart));
    starts.push_back({q, q.b1 == 0.0});
    if (const auto u = user_start(options, q, box)) starts.push_back({*u, u->b1 == 0.0});
  }

  bool have = false;
  Polished best;
  double best_sse = 0.0;
  // Fits whose rms residuals differ by less than 1e-9 of the data's range are equally
  // exact: the rounding of the data, not the model, sets their cost.
  const double exact = static_cast<double>(search.s.size()) * (1e-9 * scale) * (1e-9 * scale);
  auto consider = [&](Polished p) {
    ++out.starts;
    const double sse = sse_of(search, canonical(p.q, s_max, scale, box));
    if (!have || sse <= best_sse * (1.0 + kTieTolerance) + exact) {
      best = std::move(p);
      best_sse = sse;
      have = true;
    }
  };
  // The starts' polishes are independent; they are considered in their order.
  std::vector<Polished> polished(starts.size());
  run_indexed(options.pool, starts.size(),
              [&](std::size_t i) { polished[i] = polish(search, starts[i].q, starts[i].single, options); });
  for (Polished& p : polished) consider(std::move(p));
  // A slow second term that the polish drives towards a straight line, c1 e^(-b1 s) ~
  // c1 - c1 b1 s, creeps along c1 b1 = const to the amplitude bound; started there, it
  // converges in a few steps.
  if (options.global_search && best.summary.termination_type == ceres::NO_CONVERGENCE && best.q.c1 > 0.0 &&
      !box.held(runtime::kC1) && !box.held(runtime::kB1)) {
    Params q = best.q;
    const double top = box.hi[runtime::kC1];
    q.b1 = q.c1 * q.b1 / top;
    q.a0 += top - q.c1;  // the same constant a0 - c1
    q.c1 = top;
    consider(polish(search, q, false, options));
  }
  // Once more from the best, over the rates and then all parameters: in the flat
  // valleys of the linear model (d s against a straight-line term) the polish can stop
  // short of the optimum its own start search would reach from there.
  if (options.global_search) {
    const bool single = best.single || best.q.b1 == 0.0 || (best.q.c1 == 0.0 && box.lo[runtime::kB1] == 0.0);
    const Candidate again = refine_rates(pts, {best.q, single, best_sse}, box);
    if (again.sse < best_sse) consider(polish(search, again.q, again.single, options));
  }
  if (reduced) {
    best = polish(d, best.q, best.single, options);
    best_sse = sse_of(d, canonical(best.q, s_max, scale, box));
  }

  out.params = canonical(best.q, s_max, scale, box);
  for (int i = 0; i < kP; ++i) {
    // Fixed by the caller: neither free nor at a bound. d outside the model is at 0.
    out.fixed[i] = options.fixed[i].has_value() && runtime::model_fits(options.model, i);
    if (out.fixed[i]) continue;
    const double lo = box.lo[i], hi = box.hi[i];
    // d outside the model is held at 0, its lower bound (hi == lo): not at an upper one.
    out.at_upper_bound[i] = hi > lo && std::isfinite(hi) && out.params[i] >= hi - kBoundTolerance * std::max(1.0, hi);
    out.at_bound[i] = out.params[i] <= lo + kBoundTolerance * std::max(1.0, lo) || out.at_upper_bound[i];
  }
  out.termination = detail::termination_of(best.summary.termination_type);
  out.message = best.summary.message;
  out.iterations = static_cast<int>(best.summary.iterations.size()) - 1;
  out.initial_cost = best.summary.initial_cost;
  out.final_cost = 0.5 * best_sse;
  double total_weight = 0.0;
  for (std::size_t j = 0; j < slip.size(); ++j) total_weight += d.weight(j);
  out.rmse = std::sqrt(best_sse / total_weight);
  out.nrmse = curve_nrmse(out.params, slip, kappa_prime, weights);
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
  } else if (out.termination == Termination::kNoConvergence && stationary(best.summary)) {
    out.termination = Termination::kConverged;
    out.message = "stationary at the iteration limit (the cost changed by less than 1e-10 of itself "
                  "over the last " + std::to_string(kStationaryWindow) + " iterations): " + out.message;
  }
  if (out.usable()) {
    fill_covariance(d, options, out);
    out.goodness = goodness_of_fit(best_sse, kappa_prime, weights, out.num_points - out.dof);
  }
  return out;
}

std::optional<CurveBand> curve_band(const CurveFitSummary& f, double s, double weight) {
  if (!f.covariance_available || f.dof < 1 || !(weight > 0.0) || !std::isfinite(f.goodness.reduced_chi2)) return {};
  double g[kP] = {};
  for (int i = 0; i < kP; ++i) {
    if (!f.is_free(i)) continue;
    const double h = 1e-6 * std::max(1.0, std::fabs(f.params[i]));
    Params up = f.params, down = f.params;
    up[i] += h, down[i] -= h;
    g[i] = (runtime::kappa_prime(up, s) - runtime::kappa_prime(down, s)) / (2.0 * h);
  }
  double var = 0.0;
  for (int i = 0; i < kP; ++i)
    for (int j = 0; j < kP; ++j) var += g[i] * f.covariance[i][j] * g[j];
  CurveBand b;
  b.fit = runtime::kappa_prime(f.params, s);
  b.std_error = std::sqrt(std::max(var, 0.0));
  const double t = student_t_quantile(0.975, f.dof);
  const double pred = std::sqrt(b.std_error * b.std_error + f.goodness.reduced_chi2 / weight);
  b.confidence = {b.fit - t * b.std_error, b.fit + t * b.std_error};
  b.prediction = {b.fit - t * pred, b.fit + t * pred};
  return b;
}

GoodnessOfFit goodness_of_fit(double rss, const std::vector<double>& y, const std::vector<double>& w, int parameters) {
  GoodnessOfFit g;
  const Data d{y, y, w};
  double sum_w = 0.0, sum_wy = 0.0;
  for (std::size_t j = 0; j < y.size(); ++j) sum_w += d.weight(j), sum_wy += d.weight(j) * y[j];
  double tss = 0.0;
  for (std::size_t j = 0; j < y.size(); ++j) tss += d.weight(j) * (y[j] - sum_wy / sum_w) * (y[j] - sum_wy / sum_w);
  const double n = static_cast<double>(y.size()), dof = n - parameters;
  if (tss > 0.0) g.r2 = 1.0 - rss / tss;
  if (tss > 0.0 && dof > 0.0) g.adjusted_r2 = 1.0 - (1.0 - g.r2) * (n - 1.0) / dof;
  if (dof > 0.0) g.reduced_chi2 = rss / dof;
  return g;
}

std::string CurveFitSummary::brief_report() const {
  std::ostringstream os;
  os << to_string(termination) << ": nrmse " << nrmse * 100.0 << " %, " << iterations
     << " LM iterations, cost " << final_cost;
  return os.str();
}

std::string CurveFitSummary::parameter_report(int i) const {
  char line[160];
  if (fixed[i]) {
    std::snprintf(line, sizeof line, "%s = %.6g (fixed)", runtime::kParamNames[i], params[i]);
  } else if (at_bound[i]) {
    std::snprintf(line, sizeof line, "%s = %.6g (at %s bound)", runtime::kParamNames[i], params[i],
                  at_upper_bound[i] ? "upper" : "lower");
  } else if (std_error[i] && params[i] != 0.0) {
    std::snprintf(line, sizeof line, "%s = %.6g +/- %.2g (%.2f %%)", runtime::kParamNames[i], params[i], *std_error[i],
                  100.0 * *std_error[i] / std::fabs(params[i]));
  } else if (std_error[i]) {
    std::snprintf(line, sizeof line, "%s = %.6g +/- %.2g", runtime::kParamNames[i], params[i], *std_error[i]);
  } else {
    std::snprintf(line, sizeof line, "%s = %.6g (no standard error)", runtime::kParamNames[i], params[i]);
  }
  return line;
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
    os << "  " << parameter_report(i);
    if (ci95[i]) os << "  95 % CI [" << (*ci95[i])[0] << ", " << (*ci95[i])[1] << "]";
    os << "\n";
  }
  if (!covariance_available && !covariance_message.empty()) os << "  covariance: " << covariance_message << "\n";
  return os.str();
}

}  // namespace traction::fit
