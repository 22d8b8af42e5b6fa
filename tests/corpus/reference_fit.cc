#include "reference_fit.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace traction::corpus {

namespace {

constexpr int kMaxVars = 4;  // a0, c0, c1, d
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxVars, kMaxVars>;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxVars, 1>;

enum State : int { kFree = 0, kLower = 1, kUpper = 2 };

// x = A^-1 b for a symmetric positive definite K x K block (fixed size: unrolled by
// Eigen); false when A is singular relative to `scale`.
template <int K>
bool cholesky_solve(const Mat& a, const Vec& b, double scale, Vec& x) {
  const Eigen::Matrix<double, K, K> m = a.topLeftCorner<K, K>();
  const Eigen::LLT<Eigen::Matrix<double, K, K>> llt(m);
  if (llt.info() != Eigen::Success) return false;
  const auto d = llt.matrixLLT().diagonal();
  if (!(d.minCoeff() * d.minCoeff() > 1e-13 * scale)) return false;
  x = llt.solve(b.head<K>());
  return true;
}

// Faces of the box, fewest fixed variables first.
struct Faces {
  std::vector<std::array<int, kMaxVars>> states;
  explicit Faces(int vars, const std::array<bool, kMaxVars>& bounded_above) {
    std::array<int, kMaxVars> st{};
    const auto recurse = [&](auto&& self, int i) -> void {
      if (i == vars) {
        states.push_back(st);
        return;
      }
      for (int v = kFree; v <= (bounded_above[i] ? kUpper : kLower); ++v) {
        st[i] = v;
        self(self, i + 1);
      }
    };
    recurse(recurse, 0);
    std::stable_sort(states.begin(), states.end(), [vars](const auto& a, const auto& b) {
      const auto fixed = [vars](const auto& s) { return vars - static_cast<int>(std::count(s.begin(), s.begin() + vars, kFree)); };
      return fixed(a) < fixed(b);
    });
  }
};

class Problem {
 public:
  Problem(const std::vector<double>& s, const std::vector<double>& y, const ReferenceOptions& o)
      : s_(s), y_(y), o_(o), vars_(o.model == runtime::CurveModel::kTwoExponentialLinear ? 4 : 3),
        faces_(vars_, {false, true, true, false}) {
    for (double v : y) yy_ += v * v;
  }

  int vars() const { return vars_; }

  // Columns of the linear part for rates (b0, b1): kappa' = X x, x = (a0, c0, c1, d).
  void columns(double b0, double b1, std::vector<std::array<double, kMaxVars>>& x) const {
    x.resize(s_.size());
    for (std::size_t j = 0; j < s_.size(); ++j) x[j] = {1.0, -std::exp(-b0 * s_[j]), -std::exp(-b1 * s_[j]), -s_[j]};
  }

  // The exact box-constrained least-squares solution for given columns; returns the
  // cost from the normal equations and the solution.
  double solve(const std::vector<std::array<double, kMaxVars>>& x, Vec& best) const {
    Mat g = Mat::Zero(vars_, vars_);
    Vec h = Vec::Zero(vars_);
    for (std::size_t j = 0; j < x.size(); ++j)
      for (int a = 0; a < vars_; ++a) {
        h[a] += x[j][a] * y_[j];
        for (int b = a; b < vars_; ++b) g(a, b) += x[j][a] * x[j][b];
      }
    for (int a = 0; a < vars_; ++a)
      for (int b = 0; b < a; ++b) g(a, b) = g(b, a);
    return solve_normal(g, h, best);
  }

  // The same from the normal equations G = X^T X, h = X^T y.
  double solve_normal(const Mat& g, const Vec& h, Vec& best) const {
    const double upper[kMaxVars] = {0.0, o_.max_amplitude, o_.max_amplitude, 0.0};
    const double scale = g.diagonal().maxCoeff();
    double best_cost = std::numeric_limits<double>::infinity();
    for (const auto& st : faces_.states) {
      Vec v = Vec::Zero(vars_);
      int free_idx[kMaxVars];
      int nf = 0;
      for (int i = 0; i < vars_; ++i) {
        if (st[i] == kFree) free_idx[nf++] = i;
        else v[i] = st[i] == kUpper ? upper[i] : 0.0;
      }
      if (nf > 0) {
        Mat gf(nf, nf);
        Vec rhs(nf);
        for (int a = 0; a < nf; ++a) {
          rhs[a] = h[free_idx[a]];
          for (int i = 0; i < vars_; ++i)
            if (st[i] != kFree) rhs[a] -= g(free_idx[a], i) * v[i];
          for (int b = 0; b < nf; ++b) gf(a, b) = g(free_idx[a], free_idx[b]);
        }
        Vec xf(nf);
        // A singular face: its optimum is also attained on a face with one more
        // variable at a bound (move along the null space until a bound is hit).
        const bool regular = nf == 1   ? cholesky_solve<1>(gf, rhs, scale, xf)
                             : nf == 2 ? cholesky_solve<2>(gf, rhs, scale, xf)
                             : nf == 3 ? cholesky_solve<3>(gf, rhs, scale, xf)
                                       : cholesky_solve<4>(gf, rhs, scale, xf);
        if (!regular) continue;
        bool feasible = true;
        for (int a = 0; a < nf && feasible; ++a) {
          const int i = free_idx[a];
          feasible = xf[a] >= 0.0 && (upper[i] == 0.0 || xf[a] <= upper[i]);
          v[i] = xf[a];
        }
        if (!feasible) continue;
      }
      const Vec grad = g * v - h;  // of 1/2 |y - X x|^2
      const double cost = 0.5 * (yy_ - 2.0 * v.dot(h) + v.dot(g * v));
      if (cost < best_cost) best_cost = cost, best = v;
      // KKT: a variable at 0 must not want to decrease, one at its upper bound not to
      // increase. Then this face holds the global optimum of the convex problem.
      const double tol = 1e-12 * (1.0 + std::sqrt(yy_ * scale));
      bool kkt = true;
      for (int i = 0; i < vars_ && kkt; ++i) {
        if (st[i] == kLower) kkt = grad[i] >= -tol;
        if (st[i] == kUpper) kkt = grad[i] <= tol;
      }
      if (kkt) return cost;
    }
    return best_cost;
  }

  // Cost from the residuals, for rates and the linear solution.
  double residual_cost(const std::vector<std::array<double, kMaxVars>>& x, const Vec& v) const {
    double sse = 0.0;
    for (std::size_t j = 0; j < x.size(); ++j) {
      double m = 0.0;
      for (int i = 0; i < vars_; ++i) m += x[j][i] * v[i];
      sse += (y_[j] - m) * (y_[j] - m);
    }
    return 0.5 * sse;
  }

  // Profile cost at rates given as log b (b = 0 for -inf).
  double profile(double u0, double u1, Vec* sol = nullptr) {
    ++evaluations;
    columns(rate(u0), rate(u1), cols_);
    Vec v;
    if (!std::isfinite(solve(cols_, v))) return std::numeric_limits<double>::infinity();
    if (sol) *sol = v;
    return residual_cost(cols_, v);
  }

  static double rate(double u) { return std::isinf(u) ? 0.0 : std::exp(u); }

  int evaluations = 0;

 private:
  const std::vector<double>& s_;
  const std::vector<double>& y_;
  ReferenceOptions o_;
  int vars_;
  Faces faces_;
  double yy_ = 0.0;
  std::vector<std::array<double, kMaxVars>> cols_;
};

struct Start {
  double u0, u1, cost;
};

}  // namespace

std::string ReferenceOptions::problem() const {
  if (!(min_rate > 0.0 && min_rate < max_rate)) return "need 0 < min_rate < max_rate";
  if (!(max_amplitude > 0.0)) return "need max_amplitude > 0";
  if (grid_per_decade < 1 || refine_starts < 1) return "need grid_per_decade >= 1 and refine_starts >= 1";
  return {};
}

ReferenceOptions ReferenceOptions::of(const fit::CurveFitOptions& f) {
  ReferenceOptions o;
  o.model = f.model;
  // The reference holds one bound for both rates and one for both amplitudes: b0's
  // and c0's (the defaults give both terms the same).
  o.max_rate = f.upper[runtime::kB0];
  o.max_amplitude = f.upper[runtime::kC0];
  return o;
}

ReferenceFit reference_fit(const std::vector<double>& slip, const std::vector<double>& y, const ReferenceOptions& o) {
  if (slip.size() != y.size() || slip.size() < 3) throw std::invalid_argument("reference_fit: need >= 3 points of equal count");
  if (const std::string why = o.problem(); !why.empty()) throw std::invalid_argument("reference_fit: " + why);
  Problem p(slip, y, o);
  const double inf = std::numeric_limits<double>::infinity();

  // The grid: u = log b, with -inf standing for b = 0. The normal equations of a pair
  // come from per-rate sums and one cross product.
  const double umin = std::log(o.min_rate), umax = std::log(o.max_rate);
  const int steps = std::max(2, static_cast<int>(std::ceil((umax - umin) / std::log(10.0) * o.grid_per_decade)));
  const double du = (umax - umin) / steps;
  std::vector<double> u(static_cast<std::size_t>(steps) + 2);
  u[0] = -inf;
  for (int i = 0; i <= steps; ++i) u[static_cast<std::size_t>(i) + 1] = umin + du * i;
  const int n = static_cast<int>(u.size());
  const std::size_t pts = slip.size();
  std::vector<double> e(static_cast<std::size_t>(n) * pts);
  struct Sums {
    double e, ee, es, ey;
  };
  std::vector<Sums> sums(static_cast<std::size_t>(n));
  double ss = 0.0, sy = 0.0, s1 = 0.0, ysum = 0.0;
  for (std::size_t k = 0; k < pts; ++k) ss += slip[k] * slip[k], sy += slip[k] * y[k], s1 += slip[k], ysum += y[k];
  for (int i = 0; i < n; ++i) {
    Sums sm{0, 0, 0, 0};
    for (std::size_t k = 0; k < pts; ++k) {
      const double v = std::exp(-Problem::rate(u[i]) * slip[k]);
      e[static_cast<std::size_t>(i) * pts + k] = v;
      sm.e += v, sm.ee += v * v, sm.es += v * slip[k], sm.ey += v * y[k];
    }
    sums[static_cast<std::size_t>(i)] = sm;
  }
  const int vars = p.vars();
  std::vector<double> cost(static_cast<std::size_t>(n * n), inf);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) {
      const Sums& a = sums[static_cast<std::size_t>(i)];
      const Sums& b = sums[static_cast<std::size_t>(j)];
      double cross = 0.0;
      const double* ea = &e[static_cast<std::size_t>(i) * pts];
      const double* eb = &e[static_cast<std::size_t>(j) * pts];
      for (std::size_t k = 0; k < pts; ++k) cross += ea[k] * eb[k];
      Mat g(vars, vars);
      Vec h(vars);
      // Columns (1, -e_i, -e_j, -s).
      g(0, 0) = static_cast<double>(pts), g(0, 1) = -a.e, g(0, 2) = -b.e;
      g(1, 1) = a.ee, g(1, 2) = cross, g(2, 2) = b.ee;
      h[0] = ysum, h[1] = -a.ey, h[2] = -b.ey;
      if (vars == 4) g(0, 3) = -s1, g(1, 3) = a.es, g(2, 3) = b.es, g(3, 3) = ss, h[3] = -sy;
      for (int r = 0; r < vars; ++r)
        for (int c = 0; c < r; ++c) g(r, c) = g(c, r);
      Vec v;
      cost[static_cast<std::size_t>(i * n + j)] = p.solve_normal(g, h, v);
      ++p.evaluations;
    }

  // Starts: the best local minima of the grid (over the triangle i >= j) of distinct
  // cost (an inert term makes plateaus of equal cells), and the best cell of each
  // degenerate regime: one exponential (b1 = 0), a step at s = 0 (b0 = max_rate) and
  // two equal rates (b0 = b1), whose basins can be narrower than a grid cell.
  std::vector<Start> minima;
  Start edge[3] = {{0, -inf, inf}, {0, 0, inf}, {0, 0, inf}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) {
      const double c = cost[static_cast<std::size_t>(i * n + j)];
      const Start here{u[i], u[j], c};
      if (j == 0 && c < edge[0].cost) edge[0] = here;
      if (i == n - 1 && c < edge[1].cost) edge[1] = here;
      if (i == j && c < edge[2].cost) edge[2] = here;
      bool local = std::isfinite(c);
      for (int di = -1; di <= 1 && local; ++di)
        for (int dj = -1; dj <= 1 && local; ++dj) {
          int a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= n || b >= n) continue;
          if (b > a) std::swap(a, b);
          if ((a != i || b != j) && cost[static_cast<std::size_t>(a * n + b)] < c) local = false;
        }
      if (local) minima.push_back(here);
    }
  std::sort(minima.begin(), minima.end(), [](const Start& a, const Start& b) { return a.cost < b.cost; });
  std::vector<Start> starts;
  for (const Start& m : minima) {
    if (static_cast<int>(starts.size()) == o.refine_starts) break;
    if (starts.empty() || m.cost > starts.back().cost * (1.0 + 1e-9)) starts.push_back(m);
  }
  for (const Start& regime : edge)
    if (std::isfinite(regime.cost)) starts.push_back(regime);

  const double ulo = std::log(o.min_rate) - 6.0 * std::log(10.0);  // down to b = 1e-6 min_rate
  const auto clamp_u = [&](double v) { return std::isinf(v) ? v : std::clamp(v, ulo, umax); };
  const auto phi = [&](double a, double b) { return p.profile(clamp_u(a), clamp_u(b)); };
  Start best{0, 0, inf};
  for (Start st : starts) {
    const bool single = std::isinf(st.u1);
    st.cost = phi(st.u0, st.u1);
    // 1. Newton steps on the profile cost with a quadratic model from central
    //    differences, inside a trust radius (fast where the active set is fixed).
    double radius = du;
    for (int it = 0; it < 60 && radius > 1e-9; ++it) {
      const double hd = 1e-4;
      const double f = st.cost;
      const double fxp = phi(st.u0 + hd, st.u1), fxm = phi(st.u0 - hd, st.u1);
      double g0 = (fxp - fxm) / (2 * hd), h00 = (fxp - 2 * f + fxm) / (hd * hd);
      double g1 = 0.0, h11 = 1.0, h01 = 0.0;
      if (!single) {
        const double fyp = phi(st.u0, st.u1 + hd), fym = phi(st.u0, st.u1 - hd);
        const double fpp = phi(st.u0 + hd, st.u1 + hd);
        g1 = (fyp - fym) / (2 * hd), h11 = (fyp - 2 * f + fym) / (hd * hd);
        h01 = (fpp - fxp - fyp + f) / (hd * hd);
      }
      double p0, p1;
      const double det = h00 * h11 - h01 * h01;
      if (h00 > 0 && det > 0) {
        p0 = -(h11 * g0 - h01 * g1) / det;
        p1 = -(h00 * g1 - h01 * g0) / det;
      } else {
        const double gn = std::hypot(g0, g1);
        if (!(gn > 0)) break;
        p0 = -g0 / gn * radius, p1 = -g1 / gn * radius;
      }
      const double len = std::hypot(p0, p1);
      if (len > radius) p0 *= radius / len, p1 *= radius / len;
      const double na = clamp_u(st.u0 + p0), nb = single ? st.u1 : clamp_u(st.u1 + p1);
      const double c = phi(na, nb);
      if (c < st.cost) {
        st = {na, nb, c};
        radius = std::min(1.0, std::max(radius, 2.0 * std::hypot(p0, p1)));
        if (std::hypot(p0, p1) < 1e-9) break;
      } else {
        radius = 0.25 * std::min(radius, std::hypot(p0, p1));
      }
    }
    // 2. A pattern search for what the quadratic model cannot see (a change of the
    //    active set, a bound): 8 directions (one on the b1 = 0 line), a successful
    //    direction tried again at twice the step, the step halved otherwise.
    for (double h = 1e-3; h > 1e-9;) {
      bool moved = false;
      for (int dir = 0; dir < 8; ++dir) {
        const double d0 = dir == 0 || dir == 4 || dir == 5 ? 1 : dir == 1 || dir == 6 || dir == 7 ? -1 : 0;
        const double d1 = single ? 0.0 : dir == 2 || dir == 4 || dir == 6 ? 1 : dir == 3 || dir == 5 || dir == 7 ? -1 : 0;
        if (d0 == 0 && d1 == 0) continue;
        for (double step = h;; step *= 2.0) {
          const double a = clamp_u(st.u0 + d0 * step);
          const double b = single ? st.u1 : clamp_u(st.u1 + d1 * step);
          const double c = phi(a, b);
          if (!(c < st.cost)) break;
          st = {a, b, c};
          moved = true;
        }
      }
      if (!moved) h *= 0.5;
    }
    if (st.cost < best.cost) best = st;
  }

  ReferenceFit out;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxVars, 1> v;
  out.cost = p.profile(best.u0, best.u1, &v);
  out.params = {v[0], v[1], Problem::rate(best.u0), v[2], Problem::rate(best.u1), p.vars() == 4 ? v[3] : 0.0};
  out.evaluations = p.evaluations;
  out.rmse = std::sqrt(2.0 * out.cost / static_cast<double>(y.size()));
  const auto [lo, hi] = std::minmax_element(y.begin(), y.end());
  out.nrmse = *hi > *lo ? out.rmse / (*hi - *lo) : inf;
  return out;
}

}  // namespace traction::corpus

