#include "traction/fit/constrained_family.hpp"

#include <fmt/format.h>
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace traction::fit {

namespace {

constexpr int kP = runtime::kParamCount;
constexpr int kS = runtime::kSubparamsPerParam;
using Grad = std::array<double, kP * kS>;  // d/dB_ir at [i * kS + r]
using Cal = runtime::Calibration<double>;

// Fine grid of the check, and the coarse grid the exchange starts from.
constexpr int kCheckIndexPerUnit = 8;
constexpr int kCheckSlips = 96;
constexpr int kStartIndices = 13;
constexpr int kStartSlips = 8;
constexpr int kMaxRounds = 10;
constexpr int kMaxEvaluations = 4000;
// Scaled constraints: a condition's margin is about 1 % of its scale (see the margins
// the calibration sets), so a violation of a margin is of order 0.01 in SLSQP's units.
constexpr double kScalePerMargin = 100.0;
constexpr double kIndexGap = 1e-3;  // joint method: k_j+1 >= k_j + kIndexGap

double slip_at(const FamilyConditions& c, int b, int count) {
  return c.slip_from + (c.s1 - c.slip_from) * b / (count - 1);
}

// The value of the condition at p minus margin_scale times its margin, and its
// gradient in B.
double condition(const Cal& cal, const FamilyConditions& c, const ConditionPoint& p, double margin_scale,
                 Grad* g) {
  const double k = p.k;
  const double pw[kS] = {1.0, k, k * k};
  const double dpw[kS] = {0.0, 1.0, 2.0 * k};
  if (g) g->fill(0.0);
  const Params q = cal.params_at(k);
  switch (p.kind) {
    case ConditionPoint::kParam: {
      if (g)
        for (int r = 0; r < kS; ++r) (*g)[p.param * kS + r] = pw[r];
      return q[p.param] - margin_scale * c.min_param[p.param];
    }
    case ConditionPoint::kSlopeTerm: {
      double dq[kP];
      const double v = runtime::slope_term(q, &dq);
      if (g)
        for (int i = 0; i < kP; ++i)
          for (int r = 0; r < kS; ++r) (*g)[i * kS + r] = dq[i] * pw[r];
      return v - margin_scale * c.min_slope_term;
    }
    case ConditionPoint::kKappaAtS1: {
      const auto d = runtime::curve_jet<runtime::kJetGradient>(q, c.s1);
      if (g)
        for (int i = 0; i < kP; ++i)
          for (int r = 0; r < kS; ++r) (*g)[i * kS + r] = d.dq[i] * pw[r];
      return d.value - margin_scale * c.min_kappa_at_s1;
    }
    case ConditionPoint::kMonotone: {
      // D = sum_i (d kappa'/d q_i) q_i'(k), q_i'(k) = B_i1 + 2 B_i2 k.
      const auto d = runtime::curve_jet<runtime::kJetGradient | runtime::kJetHessian>(q, p.s);
      const Params t = cal.params_slope_at(k);
      double D = 0.0;
      for (int i = 0; i < kP; ++i) D += d.dq[i] * t[i];
      if (g) {
        for (int i = 0; i < kP; ++i) {
          double h = 0.0;
          for (int j = 0; j < kP; ++j) h += d.d2q[i][j] * t[j];
          for (int r = 0; r < kS; ++r) (*g)[i * kS + r] = pw[r] * h + d.dq[i] * dpw[r];
        }
      }
      return D - margin_scale * c.min_dkappa_dk(p.s);
    }
  }
  return 0.0;
}

double condition_scale(const FamilyConditions& c, const ConditionPoint& p, const std::array<double, kP>& sigma) {
  switch (p.kind) {
    case ConditionPoint::kParam: return sigma[p.param];
    case ConditionPoint::kSlopeTerm: return kScalePerMargin * c.min_slope_term;
    case ConditionPoint::kKappaAtS1: return kScalePerMargin * c.min_kappa_at_s1;
    case ConditionPoint::kMonotone: return kScalePerMargin * c.min_dkappa_dk(p.s);
  }
  return 1.0;
}

std::vector<ConditionPoint> start_points(const FamilyConditions& c) {
  std::vector<ConditionPoint> pts;
  for (int a = 0; a < kStartIndices; ++a) {
    const double k = 1.0 + (c.n - 1.0) * a / (kStartIndices - 1);
    for (int i = 0; i < kP; ++i)
      if (!c.fixed_row[i]) pts.push_back({ConditionPoint::kParam, i, k, 0.0, 0.0});
    pts.push_back({ConditionPoint::kSlopeTerm, 0, k, 0.0, 0.0});
    pts.push_back({ConditionPoint::kKappaAtS1, 0, k, 0.0, 0.0});
    for (int b = 0; b < kStartSlips; ++b) pts.push_back({ConditionPoint::kMonotone, 0, k, slip_at(c, b, kStartSlips), 0.0});
  }
  return pts;
}

// x holds, per free row i, q_i at the nodes k = 1, (1 + n)/2, n over sigma_i, then the
// free curve indices. B_i = sigma_i * M x_i, M the inverse of the nodes' Vandermonde matrix.
struct Layout {
  std::vector<int> rows;            // free rows
  std::array<double, kP> sigma{};   // scale of each parameter
  double M[kS][kS] = {};            // monomial coefficients from node values
  Cal base{};                       // fixed rows, n, s1
  std::vector<int> free_curves;     // joint: curves whose index is a variable
  std::vector<double> index;        // joint: all curve indices (fixed ones as given)

  int row_vars() const { return static_cast<int>(rows.size()) * kS; }
  int size() const { return row_vars() + static_cast<int>(free_curves.size()); }

  Layout(const Cal& start, const FamilyConditions& c, const std::array<double, kP>& scale) : base(start) {
    for (int i = 0; i < kP; ++i) {
      if (!c.fixed_row[i]) rows.push_back(i);  // a fixed row stays as in the start (base)
      sigma[i] = scale[i];
    }
    const double nodes[kS] = {1.0, 0.5 * (1.0 + c.n), static_cast<double>(c.n)};
    // Lagrange basis L_r(k) = prod_{m != r} (k - t_m)/(t_r - t_m), in monomials.
    for (int r = 0; r < kS; ++r) {
      const double a = nodes[(r + 1) % kS], b = nodes[(r + 2) % kS];
      const double den = (nodes[r] - a) * (nodes[r] - b);
      M[0][r] = a * b / den;
      M[1][r] = -(a + b) / den;
      M[2][r] = 1.0 / den;
    }
  }

  void to_x(const Cal& cal, std::vector<double>& x) const {
    x.assign(static_cast<std::size_t>(size()), 0.0);
    const double nodes[kS] = {1.0, 0.5 * (1.0 + base.n), static_cast<double>(base.n)};
    for (std::size_t a = 0; a < rows.size(); ++a) {
      const int i = rows[a];
      for (int r = 0; r < kS; ++r) {
        const double k = nodes[r];
        x[a * kS + r] = (cal.sub[i][0] + (cal.sub[i][1] + cal.sub[i][2] * k) * k) / sigma[i];
      }
    }
    for (std::size_t e = 0; e < free_curves.size(); ++e) x[static_cast<std::size_t>(row_vars()) + e] = index[free_curves[e]];
  }

  Cal calibration(const double* x) const {
    Cal cal = base;
    for (std::size_t a = 0; a < rows.size(); ++a) {
      const int i = rows[a];
      for (int r = 0; r < kS; ++r) {
        double v = 0.0;
        for (int m = 0; m < kS; ++m) v += M[r][m] * x[a * kS + m];
        cal.sub[i][r] = sigma[i] * v;
      }
    }
    return cal;
  }

  std::vector<double> indices(const double* x) const {
    std::vector<double> k = index;
    for (std::size_t e = 0; e < free_curves.size(); ++e) k[free_curves[e]] = x[static_cast<std::size_t>(row_vars()) + e];
    return k;
  }

  // d/dx from d/dB.
  void chain(const Grad& gb, double* gx) const {
    for (std::size_t a = 0; a < rows.size(); ++a) {
      const int i = rows[a];
      for (int m = 0; m < kS; ++m) {
        double v = 0.0;
        for (int r = 0; r < kS; ++r) v += gb[i * kS + r] * M[r][m];
        gx[a * kS + m] = sigma[i] * v;
      }
    }
  }
};

// The objective over x: value, its gradient into grad and the diagonal of its
// Gauss-Newton matrix J^T J into gn (each of size x) when they are not null.
using Objective = std::function<double(const double* x, double* grad, double* gn)>;

// SLSQP starts from an identity Hessian, so it runs on y = D x with D_j the square root
// of the Gauss-Newton diagonal at the start: the objective's curvature is then about 1
// in every variable, whatever the units and the size of the residuals.
struct Solve {
  const Layout* layout;
  const FamilyConditions* c;
  const Objective* objective;
  const std::vector<ConditionPoint>* points;
  std::vector<double> D;
  std::vector<double> x;  // scratch: the x of the y NLopt asks about
  int evaluations = 0;

  const double* x_of(const double* y) {
    for (std::size_t j = 0; j < D.size(); ++j) x[j] = y[j] / D[j];
    return x.data();
  }
};

double nlopt_objective(unsigned n, const double* y, double* grad, void* data) {
  auto* s = static_cast<Solve*>(data);
  ++s->evaluations;
  const double f = (*s->objective)(s->x_of(y), grad, nullptr);
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] /= s->D[j];
  return std::isfinite(f) ? f : std::numeric_limits<double>::max();
}

// Conditions as SLSQP's constraints c(x) <= 0, then the order of the curve indices.
void nlopt_constraints(unsigned m, double* result, unsigned n, const double* y, double* grad, void* data) {
  auto* s = static_cast<Solve*>(data);
  const double* x = s->x_of(y);
  const Layout& L = *s->layout;
  const Cal cal = L.calibration(x);
  const auto& pts = *s->points;
  Grad gb;
  std::vector<double> gx(n);
  for (std::size_t a = 0; a < pts.size(); ++a) {
    const double scale = condition_scale(*s->c, pts[a], L.sigma);
    const double v = condition(cal, *s->c, pts[a], 1.0, grad ? &gb : nullptr);
    result[a] = -v / scale;
    if (grad) {
      std::fill(gx.begin(), gx.end(), 0.0);
      L.chain(gb, gx.data());
      for (unsigned j = 0; j < n; ++j) grad[a * n + j] = -gx[j] / scale / s->D[j];
    }
  }
  // k_j + gap - k_j+1 <= 0 for consecutive curves with a free index among them.
  std::size_t row = pts.size();
  const std::vector<double> k = L.indices(x);
  auto var_of = [&](std::size_t curve) -> int {
    for (std::size_t e = 0; e < L.free_curves.size(); ++e)
      if (static_cast<std::size_t>(L.free_curves[e]) == curve) return L.row_vars() + static_cast<int>(e);
    return -1;
  };
  for (std::size_t j = 0; j + 1 < k.size(); ++j) {
    const int va = var_of(j), vb = var_of(j + 1);
    if (va < 0 && vb < 0) continue;
    result[row] = k[j] + kIndexGap - k[j + 1];
    if (grad) {
      for (unsigned t = 0; t < n; ++t) grad[row * n + t] = 0.0;
      if (va >= 0) grad[row * n + static_cast<unsigned>(va)] = 1.0 / s->D[static_cast<std::size_t>(va)];
      if (vb >= 0) grad[row * n + static_cast<unsigned>(vb)] = -1.0 / s->D[static_cast<std::size_t>(vb)];
    }
    ++row;
  }
  (void)m;
}

std::size_t order_constraints(const Layout& L) {
  std::size_t count = 0;
  for (std::size_t j = 0; j + 1 < L.index.size(); ++j) {
    const bool a = std::find(L.free_curves.begin(), L.free_curves.end(), static_cast<int>(j)) != L.free_curves.end();
    const bool b = std::find(L.free_curves.begin(), L.free_curves.end(), static_cast<int>(j + 1)) != L.free_curves.end();
    count += (a || b) ? 1 : 0;
  }
  return count;
}

bool same_point(const ConditionPoint& a, const ConditionPoint& b) {
  return a.kind == b.kind && a.param == b.param && std::fabs(a.k - b.k) < 1e-9 && std::fabs(a.s - b.s) < 1e-12;
}

// D of Solve from the Gauss-Newton diagonal gn at the start, floored at 1e-12 of its
// largest entry so that a variable the objective hardly sees is not scaled to nothing.
std::vector<double> scaling_of(const std::vector<double>& gn) {
  std::vector<double> D(gn.size());
  const double gn_max = *std::max_element(gn.begin(), gn.end());
  for (std::size_t j = 0; j < gn.size(); ++j) {
    const double d = std::sqrt(std::max(gn[j], 1e-12 * gn_max));
    D[j] = std::isfinite(d) && d > 0.0 ? d : 1.0;
  }
  return D;
}

// SLSQP's box in x: each row's node values between its margin and its upper bound (in
// units of its scale), each free index in [1, n].
void variable_bounds(const Layout& L, const FamilyConditions& c, std::vector<double>& lo, std::vector<double>& hi) {
  const auto n = static_cast<std::size_t>(L.size());
  lo.assign(n, 0.0);
  hi.assign(n, 0.0);
  for (std::size_t a = 0; a < L.rows.size(); ++a) {
    const int i = L.rows[a];
    for (int r = 0; r < kS; ++r) {
      lo[a * kS + r] = c.min_param[i] / L.sigma[i];
      hi[a * kS + r] = c.max_param[i] / L.sigma[i];
    }
  }
  for (std::size_t e = 0; e < L.free_curves.size(); ++e) {
    lo[static_cast<std::size_t>(L.row_vars()) + e] = 1.0;
    hi[static_cast<std::size_t>(L.row_vars()) + e] = static_cast<double>(c.n);
  }
}

// One SLSQP run from y under the points' conditions and the order constraints; y is left
// at the last iterate. Returns how it stopped.
std::string run_slsqp(Solve& s, const std::vector<double>& lo, const std::vector<double>& hi, std::size_t orders,
                      std::vector<double>& y) {
  nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(y.size()));
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_min_objective(nlopt_objective, &s);
  opt.add_inequality_mconstraint(nlopt_constraints, &s, std::vector<double>(s.points->size() + orders, 1e-9));
  opt.set_ftol_rel(1e-12);
  opt.set_xtol_rel(1e-10);
  opt.set_maxeval(kMaxEvaluations);
  double f = 0.0;
  try {
    const nlopt::result r = opt.optimize(y, f);
    return fmt::format("SLSQP stopped with NLopt code {} after {} evaluations", static_cast<int>(r),
                       opt.get_numevals());
  } catch (const std::runtime_error& e) {
    // NLopt's run-time stops (roundoff-limited, generic SLSQP failure) leave x at the
    // last iterate, which the conditions below judge; a bad argument or a failed
    // allocation is a fault and propagates.
    return fmt::format("SLSQP stopped: {} after {} evaluations", e.what(), opt.get_numevals());
  }
}

// Adds the failed points not already among points; returns how many were new.
std::size_t add_new_points(const std::vector<ConditionPoint>& failed, std::vector<ConditionPoint>& points) {
  std::size_t added = 0;
  for (const ConditionPoint& p : failed) {
    if (std::none_of(points.begin(), points.end(), [&](const ConditionPoint& q) { return same_point(p, q); })) {
      points.push_back(p);
      ++added;
    }
  }
  return added;
}

// SLSQP from x under the points' conditions, then the exchange: points that fail on
// the fine grid are added and the problem solved again from where it stopped.
ConstrainedFitSummary solve_with_conditions(const Layout& L, const FamilyConditions& c, const Objective& objective,
                                            const Cal& start) {
  ConstrainedFitSummary out;
  std::vector<double> x;
  L.to_x(start, x);
  const unsigned n = static_cast<unsigned>(L.size());
  std::vector<double> gn(n, 0.0);
  out.initial_cost = objective(x.data(), nullptr, gn.data());
  std::vector<ConditionPoint> points = start_points(c);
  Solve s{&L, &c, &objective, &points, scaling_of(gn), std::vector<double>(n), 0};
  std::vector<double> lo, hi;
  variable_bounds(L, c, lo, hi);
  for (unsigned j = 0; j < n; ++j) {
    x[j] = std::clamp(x[j], lo[j], hi[j]) * s.D[j];  // from here on, x holds y = D x
    lo[j] *= s.D[j];
    hi[j] *= s.D[j];
  }
  const std::size_t orders = order_constraints(L);
  std::string solver_message;
  for (int round = 1; round <= kMaxRounds; ++round) {
    out.rounds = round;
    solver_message = run_slsqp(s, lo, hi, orders, x);
    const Cal cal = L.calibration(s.x_of(x.data()));
    std::vector<ConditionPoint> failed = failed_conditions(cal, c, 0.5);
    out.constraint_points = static_cast<int>(points.size());
    if (failed.empty()) {
      out.feasible = true;
      break;
    }
    if (add_new_points(failed, points) == 0 || round == kMaxRounds) {
      const auto worst = std::min_element(failed.begin(), failed.end(),
                                          [](const ConditionPoint& a, const ConditionPoint& b) { return a.value < b.value; });
      solver_message += fmt::format("; {} condition point(s) still fail, worst {:.3g} at k = {:.3f}, s = {:.4f}",
                                    failed.size(), worst->value, worst->k, worst->s);
      break;
    }
  }
  const double* xs = s.x_of(x.data());
  out.calibration = L.calibration(xs);
  out.index = L.indices(xs);
  out.final_cost = objective(xs, nullptr, nullptr);
  out.evaluations = s.evaluations;
  out.message = solver_message;
  return out;
}

std::array<double, kP> scales_of(const Cal& cal, const FamilyConditions& c) {
  std::array<double, kP> sigma{};
  for (int i = 0; i < kP; ++i) {
    double m = 0.0;
    for (int a = 0; a < kStartIndices; ++a) {
      const double k = 1.0 + (c.n - 1.0) * a / (kStartIndices - 1);
      m = std::max(m, std::fabs(cal.params_at(k)[i]));
    }
    sigma[i] = std::max(m, 1e-9);
  }
  return sigma;
}

// The conditions of conditions_near_margin, collected into out.
struct NearMargin {
  const Cal& cal;
  const FamilyConditions& c;
  std::array<double, kP> sigma;
  std::vector<LinearCondition> out;

  void add(const ConditionPoint& p, double value, const Grad& g, const std::string& name) {
    LinearCondition l;
    std::copy(g.begin(), g.end(), l.d_sub.begin());
    l.slack = value;
    l.name = name;
    l.k = p.k;
    l.s = p.s;
    out.push_back(std::move(l));
  }

  // Near: within one tolerance of the margin, the tolerance being the margin itself for
  // (2)-(4) and 1 % of the parameter's scale for (1) (condition_scale / kScalePerMargin).
  bool near(const ConditionPoint& p, double value) const {
    return value <= condition_scale(c, p, sigma) / kScalePerMargin;
  }

  void add_params() {
    const double n = static_cast<double>(c.n);
    Grad g;
    for (int i = 0; i < kP; ++i) {
      if (c.fixed_row[i]) continue;
      // (1) at the ends and the vertex, where a quadratic has its minimum over [1, n], and
      // SLSQP's upper bounds of the node values.
      std::vector<double> at = {1.0, n};
      if (cal.sub[i][2] > 0.0) {
        const double v = -cal.sub[i][1] / (2.0 * cal.sub[i][2]);
        if (v > 1.0 && v < n) at.push_back(v);
      }
      for (double k : at) {
        const ConditionPoint p{ConditionPoint::kParam, i, k, 0.0, 0.0};
        const double v = condition(cal, c, p, 1.0, &g);
        if (near(p, v)) add(p, v, g, fmt::format("{} >= margin", runtime::kParamNames[i]));
      }
      for (double k : {1.0, 0.5 * (1.0 + n), n}) {
        const ConditionPoint p{ConditionPoint::kParam, i, k, 0.0, 0.0};
        const double v = c.max_param[i] - cal.params_at(k)[i];
        if (near(p, v)) {
          g.fill(0.0);
          const double pw[kS] = {1.0, k, k * k};
          for (int r = 0; r < kS; ++r) g[i * kS + r] = -pw[r];
          add(p, v, g, fmt::format("{} <= upper bound", runtime::kParamNames[i]));
        }
      }
    }
  }

  // A grid point is a local minimum when no neighbour is lower (ties go to the first).
  static bool minimum(const std::vector<double>& v, int cols, int a, int b) {
    const int rows = static_cast<int>(v.size()) / cols;
    for (int da = -1; da <= 1; ++da)
      for (int db = -1; db <= 1; ++db) {
        const int x = a + da, y = b + db;
        if ((da == 0 && db == 0) || x < 0 || x >= rows || y < 0 || y >= cols) continue;
        const double w = v[static_cast<std::size_t>(x * cols + y)], u = v[static_cast<std::size_t>(a * cols + b)];
        if (w < u || (w == u && (da < 0 || (da == 0 && db < 0)))) return false;
      }
    return true;
  }

  // (2)-(4) at the local minima of each over the fine grid of failed_conditions: where a
  // condition over a continuum of points touches its margin.
  void add_grid_minima() {
    const double n = static_cast<double>(c.n);
    const int indices = kCheckIndexPerUnit * (c.n - 1) + 1;
    auto k_at = [&](int a) { return 1.0 + (n - 1.0) * a / (indices - 1); };
    const struct {
      ConditionPoint::Kind kind;
      int slips;
      const char* name;
    } grids[] = {{ConditionPoint::kSlopeTerm, 1, "c0 b0 + c1 b1 >= margin"},
                 {ConditionPoint::kKappaAtS1, 1, "kappa'(s1) >= margin"},
                 {ConditionPoint::kMonotone, kCheckSlips, "d kappa'/dk >= margin"}};
    Grad g;
    for (const auto& grid : grids) {
      auto point = [&](int a, int b) {
        return ConditionPoint{grid.kind, 0, k_at(a), grid.slips > 1 ? slip_at(c, b, grid.slips) : 0.0, 0.0};
      };
      std::vector<double> v;
      for (int a = 0; a < indices; ++a)
        for (int b = 0; b < grid.slips; ++b) v.push_back(condition(cal, c, point(a, b), 1.0, nullptr));
      for (int a = 0; a < indices; ++a)
        for (int b = 0; b < grid.slips; ++b) {
          const ConditionPoint p = point(a, b);
          const double value = v[static_cast<std::size_t>(a * grid.slips + b)];
          if (!near(p, value) || !minimum(v, grid.slips, a, b)) continue;
          add(p, condition(cal, c, p, 1.0, &g), g, grid.name);
        }
    }
  }
};

}  // namespace

bool FamilyConditions::IsValid(std::string* error) const {
  const auto refuse = [error](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (n < 2 || n > runtime::kMaxCurves) return refuse("n is outside [2, kMaxCurves]");
  if (!(s1 > 0.0 && s1 < 1.0)) return refuse("s1 is outside (0, 1)");
  if (!(slip_from >= 0.0 && slip_from < s1)) return refuse("slip_from is outside [0, s1)");
  if (!min_dkappa_dk) return refuse("no margin for the monotonicity in k");
  for (int b = 0; b < kCheckSlips; ++b)
    if (!(min_dkappa_dk(slip_at(*this, b, kCheckSlips)) > 0.0)) return refuse("the monotonicity margin is not positive");
  for (int i = 0; i < kP; ++i) {
    if (!(min_param[i] >= 0.0) || !std::isfinite(min_param[i])) return refuse("a parameter margin is negative or not finite");
    if (!fixed_row[i] && !(max_param[i] > min_param[i])) return refuse("a parameter's upper bound is not above its margin");
  }
  if (!(min_slope_term > 0.0) || !std::isfinite(min_slope_term)) return refuse("the slope-term margin is not positive");
  if (!(min_kappa_at_s1 > 0.0) || !std::isfinite(min_kappa_at_s1)) return refuse("the kappa'(s1) margin is not positive");
  return true;
}

runtime::ConditionGrid<double> acceptance_grid(const Cal& cal, double* threshold_slip) {
  constexpr int kIndexPerUnit = 20;
  constexpr int kSlips = 101;
  constexpr int kThresholdSamples = 1000;
  const auto spread = [&](double s) { return runtime::kappa_prime(cal.params_at(cal.n), s) - runtime::kappa_prime(cal.params_at(1.0), s); };
  const double at = runtime::slip_where_spread_reaches(spread, cal.s1, runtime::kDefaultMinSpreadFraction * spread(cal.s1),
                                                       kThresholdSamples);
  if (threshold_slip) *threshold_slip = at;
  return {kIndexPerUnit, kSlips, at < cal.s1 ? at : 0.0, runtime::kDefaultMinSpreadFraction};
}

std::vector<ConditionPoint> failed_conditions(const Cal& cal, const FamilyConditions& c, double margin_scale) {
  if (std::string why; !c.IsValid(&why)) throw std::invalid_argument("failed_conditions: " + why);
  // The conditions of a valid family (runtime::visit_family_conditions) on the fit's
  // grid, from slip_from with the margins scaled, every slip (no gate: the family is
  // still moving, so where its spread reaches the threshold is not known yet).
  struct Margins {
    const FamilyConditions& c;
    double scale;
    double param(int i) const {
      return c.fixed_row[i] ? -std::numeric_limits<double>::infinity() : scale * c.min_param[i];
    }
    double slope_term() const { return scale * c.min_slope_term; }
    double kappa_at_s1() const { return scale * c.min_kappa_at_s1; }
    double dkappa_dk(double s) const { return scale * c.min_dkappa_dk(s); }
  };
  const auto kind = [](runtime::FamilyCondition f) {
    switch (f) {
      case runtime::FamilyCondition::kParam: return ConditionPoint::kParam;
      case runtime::FamilyCondition::kSlopeTerm: return ConditionPoint::kSlopeTerm;
      case runtime::FamilyCondition::kKappaAtS1: return ConditionPoint::kKappaAtS1;
      default: return ConditionPoint::kMonotone;
    }
  };
  const std::size_t indices = static_cast<std::size_t>(kCheckIndexPerUnit * (c.n - 1) + 1);
  const ConditionPoint none{ConditionPoint::kMonotone, 0, 0.0, 0.0, std::numeric_limits<double>::infinity()};
  std::vector<ConditionPoint> params;
  // Per index: conditions (2) and (3), and (4) at its worst slip.
  std::vector<ConditionPoint> slope(indices, none), kappa(indices, none), worst(indices, none);
  const runtime::ConditionGrid<double> grid{kCheckIndexPerUnit, kCheckSlips, c.slip_from, 0.0};
  runtime::visit_family_conditions<runtime::kAllTerms>(
      cal, grid, Margins{c, margin_scale}, [&](const runtime::ConditionValue<double>& v) {
        const bool at_slip = v.condition == runtime::FamilyCondition::kMonotone;
        const ConditionPoint p{kind(v.condition), v.param, v.k, at_slip ? v.s : 0.0, v.value - v.margin};
        const auto a = static_cast<std::size_t>(v.k_step);
        if (at_slip) {
          if (!(p.value >= worst[a].value)) worst[a] = p;
        } else if (!v.holds()) {
          (v.condition == runtime::FamilyCondition::kParam       ? params.emplace_back()
           : v.condition == runtime::FamilyCondition::kSlopeTerm ? slope[a]
                                                                  : kappa[a]) = p;
        }
        return true;
      });
  std::vector<ConditionPoint> failed = params;
  for (std::size_t a = 0; a < indices; ++a)
    for (const ConditionPoint* p : {&slope[a], &kappa[a], &worst[a]})
      if (!(p->value > 0.0)) failed.push_back(*p);
  // (4) on the acceptance grid and on the runtime's own (Family::make), where they start
  // at or above slip_from: their slips are not the fine grid's, and a fold between its
  // slips would refuse the family after the fit.
  for (const runtime::ConditionGrid<double>& g :
       {acceptance_grid(cal), runtime::runtime_condition_grid<double>(runtime::kDefaultMinSpreadFraction)}) {
    if (!(g.slip_from >= c.slip_from)) continue;
    std::vector<ConditionPoint> grid_worst(static_cast<std::size_t>(g.index_per_unit * (c.n - 1) + 1), none);
    runtime::visit_family_conditions<runtime::kAllTerms>(
        cal, g, Margins{c, margin_scale}, [&](const runtime::ConditionValue<double>& v) {
          if (v.condition != runtime::FamilyCondition::kMonotone) return true;
          ConditionPoint& w = grid_worst[static_cast<std::size_t>(v.k_step)];
          if (!(v.value - v.margin >= w.value)) w = {ConditionPoint::kMonotone, 0, v.k, v.s, v.value - v.margin};
          return true;
        });
    for (const ConditionPoint& p : grid_worst)
      if (!(p.value > 0.0)) failed.push_back(p);
  }
  return failed;
}

std::vector<LinearCondition> conditions_near_margin(const Cal& cal, const FamilyConditions& c) {
  if (std::string why; !c.IsValid(&why)) return {};
  NearMargin near{cal, c, scales_of(cal, c), {}};
  near.add_params();
  near.add_grid_minima();
  return std::move(near.out);
}

ConstrainedFitSummary fit_parameters_in_k(const std::vector<double>& ks, const std::vector<Params>& targets,
                                          const FamilyConditions& conditions, const Cal& start) {
  ConstrainedFitSummary out;
  out.calibration = start;
  if (std::string why; !conditions.IsValid(&why)) {
    out.message = "invalid conditions: " + why;
    return out;
  }
  if (ks.size() != targets.size() || ks.size() < 3) {
    out.message = "need at least three curves, one index per curve";
    return out;
  }
  std::array<double, kP> sigma{};
  for (int i = 0; i < kP; ++i) {
    double m = 0.0;
    for (const Params& q : targets) m = std::max(m, std::fabs(q[i]));
    sigma[i] = std::max(m, 1e-9);
  }
  const Layout L(start, conditions, sigma);
  // 1/2 sum_i sum_j (q_i(k_j) - t_ij)^2 / sigma_i^2.
  const Objective objective = [&](const double* x, double* grad, double* gn) {
    const Cal cal = L.calibration(x);
    Grad gb{};
    double f = 0.0;
    if (gn) std::fill(gn, gn + L.size(), 0.0);
    std::vector<double> gx(static_cast<std::size_t>(L.size()));
    for (std::size_t j = 0; j < ks.size(); ++j) {
      const double k = ks[j];
      const double pw[kS] = {1.0, k, k * k};
      const Params q = cal.params_at(k);
      for (int i : L.rows) {
        const double r = (q[i] - targets[j][i]) / sigma[i];
        f += 0.5 * r * r;
        for (int m = 0; m < kS; ++m) gb[i * kS + m] += r / sigma[i] * pw[m];
        if (gn) {
          Grad dr{};
          for (int m = 0; m < kS; ++m) dr[i * kS + m] = pw[m] / sigma[i];
          L.chain(dr, gx.data());
          for (std::size_t t = 0; t < gx.size(); ++t) gn[t] += gx[t] * gx[t];
        }
      }
    }
    if (grad) L.chain(gb, grad);
    return f;
  };
  return solve_with_conditions(L, conditions, objective, start);
}

ConstrainedFitSummary fit_family_constrained(const std::vector<IndexedCurve>& curves,
                                             const FamilyConditions& conditions, const Cal& start) {
  ConstrainedFitSummary out;
  out.calibration = start;
  for (const IndexedCurve& c : curves) out.index.push_back(c.index);
  if (std::string why; !conditions.IsValid(&why)) {
    out.message = "invalid conditions: " + why;
    return out;
  }
  for (const IndexedCurve& c : curves) {
    if (c.slip.size() != c.kappa_prime.size() || (!c.weight.empty() && c.weight.size() != c.slip.size()) ||
        !(c.index >= 1.0 && c.index <= conditions.n)) {
      out.message = "a curve has mismatched points or an index outside [1, n]";
      return out;
    }
  }
  Layout L(start, conditions, scales_of(start, conditions));
  for (std::size_t j = 0; j < curves.size(); ++j) {
    L.index.push_back(curves[j].index);
    if (curves[j].free_index) L.free_curves.push_back(static_cast<int>(j));
  }
  // 1/2 sum_j sum_l r_jl^2, r = kappa'_jl - kappa'(s_jl; q(k_j)).
  const Objective objective = [&](const double* x, double* grad, double* gn) {
    const Cal cal = L.calibration(x);
    const std::vector<double> k = L.indices(x);
    Grad gb{};
    std::vector<double> gk(curves.size(), 0.0);
    double f = 0.0;
    if (gn) std::fill(gn, gn + L.size(), 0.0);
    std::vector<double> gx(static_cast<std::size_t>(L.size()));
    for (std::size_t j = 0; j < curves.size(); ++j) {
      const double kj = k[j];
      const double pw[kS] = {1.0, kj, kj * kj};
      const Params q = cal.params_at(kj);
      const Params t = cal.params_slope_at(kj);
      const IndexedCurve& c = curves[j];
      for (std::size_t l = 0; l < c.slip.size(); ++l) {
        const auto d = runtime::curve_jet<runtime::kJetGradient>(q, c.slip[l]);
        const double w = c.weight.empty() ? 1.0 : c.weight[l];
        const double r = c.kappa_prime[l] - d.value;
        f += 0.5 * w * r * r;
        if (!grad && !gn) continue;
        double dk = 0.0;
        for (int i = 0; i < kP; ++i) {
          for (int m = 0; m < kS; ++m) gb[i * kS + m] -= w * r * d.dq[i] * pw[m];
          dk += d.dq[i] * t[i];
        }
        gk[j] -= w * r * dk;
        dk *= std::sqrt(w);
        if (gn) {
          Grad dr{};
          const double sw = std::sqrt(w);
          for (int i = 0; i < kP; ++i)
            for (int m = 0; m < kS; ++m) dr[i * kS + m] = sw * d.dq[i] * pw[m];
          L.chain(dr, gx.data());
          for (int a = 0; a < L.row_vars(); ++a) gn[a] += gx[static_cast<std::size_t>(a)] * gx[static_cast<std::size_t>(a)];
          for (std::size_t e = 0; e < L.free_curves.size(); ++e)
            if (static_cast<std::size_t>(L.free_curves[e]) == j) gn[static_cast<std::size_t>(L.row_vars()) + e] += dk * dk;
        }
      }
    }
    if (grad) {
      L.chain(gb, grad);
      for (std::size_t e = 0; e < L.free_curves.size(); ++e) grad[static_cast<std::size_t>(L.row_vars()) + e] = gk[L.free_curves[e]];
    }
    return f;
  };
  return solve_with_conditions(L, conditions, objective, start);
}

}  // namespace traction::fit
