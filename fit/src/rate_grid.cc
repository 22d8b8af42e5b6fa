// Stage 1 of fit_curve: the start search over the two rates (curve_fit_detail.hpp).

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Dense>

#include "curve_fit_detail.hpp"

namespace traction::fit::detail {

namespace {

// Rates of the grid: 0 (no second term) and kGridRates values from kMinGridRate to the
// largest rate bound, evenly spaced in log b (a factor of about 1.26 between neighbours
// for the default bound), and the rates' bounds themselves (a fixed rate is its bound).
constexpr int kGridRates = 64;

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

using Matrix = std::array<std::array<double, kLinear>, kLinear>;
using Vector = std::array<double, kLinear>;

// The free unknowns `idx` (k of them) of G x = r, by Eigen's LDL^T (G is positive
// semi-definite): false where it fails. At most 4 x 4: fixed storage, no allocation in
// the search's inner loop.
bool solve_free(const Matrix& G, const Vector& r, const int* idx, int k, double* x) {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kLinear, kLinear> Gs(k, k);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kLinear, 1> hs(k);
  for (int i = 0; i < k; ++i) {
    hs(i) = r[idx[i]];
    for (int j = 0; j < k; ++j) Gs(i, j) = G[idx[i]][idx[j]];
  }
  const Eigen::LDLT<decltype(Gs)> ldlt(Gs);
  if (ldlt.info() != Eigen::Success) return false;
  const decltype(hs) xs = ldlt.solve(hs);
  for (int i = 0; i < k; ++i) x[i] = xs(i);
  return true;
}

// min ||sqrt(W)(y - A x)||^2 over the box, from the normal equations G x = h and
// yy = y^T W y. The problem is convex, so a face of the box whose minimiser is feasible
// and meets the KKT conditions (the gradient G x - h >= 0 at a lower bound, <= 0 at an
// upper one) holds the optimum. The face that held it for the previous rate pair,
// `*face`, is tried first (neighbouring pairs mostly share it), then the others in
// their order (fewest active bounds first); `*face` becomes the one that held it.
LinearPart bounded_least_squares(const Matrix& G, const Vector& h, double yy, const LinearBox& box, int* face) {
  const auto& lo = box.lo;
  const auto& hi = box.hi;
  double h_max = h[0], h_min = h[0];
  for (double v : h) h_max = std::max(h_max, v), h_min = std::min(h_min, v);
  const double tol = 1e-12 * (std::fabs(h_max) + std::fabs(h_min) + 1e-300);
  LinearPart best;
  auto solve_face = [&](const std::array<signed char, kLinear>& state) {
    Vector x{};
    int idx[kLinear];
    int k = 0;
    for (int i = 0; i < kLinear; ++i) {
      if (state[i] == 0) idx[k++] = i;
      if (state[i] == 1) x[i] = lo[i];
      if (state[i] == 2) x[i] = hi[i];
    }
    Vector gx{};  // G x
    auto times_g = [&] {
      for (int i = 0; i < kLinear; ++i) {
        gx[i] = 0.0;
        for (int j = 0; j < kLinear; ++j) gx[i] += G[i][j] * x[j];
      }
    };
    if (k > 0) {
      times_g();
      Vector rhs;  // the fixed unknowns moved to the right
      for (int i = 0; i < kLinear; ++i) rhs[i] = h[i] - gx[i];
      double xs[kLinear];
      if (!solve_free(G, rhs, idx, k, xs)) return false;
      for (int r = 0; r < k; ++r)
        if (!std::isfinite(xs[r]) || xs[r] < lo[idx[r]] || xs[r] > hi[idx[r]]) return false;
      for (int r = 0; r < k; ++r) x[idx[r]] = xs[r];
    }
    times_g();
    double xh = 0.0, xgx = 0.0;
    for (int i = 0; i < kLinear; ++i) xh += x[i] * h[i], xgx += x[i] * gx[i];
    const double sse = std::max(0.0, yy - 2.0 * xh + xgx);
    if (sse < best.sse) {
      for (int i = 0; i < kLinear; ++i) best.x[i] = x[i];
      best.sse = sse;
    }
    // KKT: no bound that the cost would rather leave.
    for (int i = 0; i < kLinear; ++i) {
      if (lo[i] == hi[i]) continue;  // held: no condition
      const double grad = gx[i] - h[i];
      if (state[i] == 1 && grad < -tol) return false;
      if (state[i] == 2 && grad > tol) return false;
    }
    return true;
  };
  if (*face < box.faces && solve_face(box.face[*face])) return best;
  for (int f = 0; f < box.faces; ++f) {
    if (f == *face) continue;
    if (solve_face(box.face[f])) {
      *face = f;
      return best;
    }
  }
  return best;
}

// The linear part for rates with sums r0, r1 and cross sum e01 = sum w E0 E1, in the
// box of its regime, its search started at `*face` (bounded_least_squares).
LinearPart solve_linear_part(const Sums& t, const RateSums& r0, const RateSums& r1, double e01, const LinearBox& box,
                             int* face) {
  const Matrix G{{{t.w, -r0.e, -r1.e, -t.s},
                  {-r0.e, r0.ee, e01, r0.es},
                  {-r1.e, e01, r1.ee, r1.es},
                  {-t.s, r0.es, r1.es, t.ss}}};
  const Vector h{t.y, -r0.ey, -r1.ey, -t.sy};
  return bounded_least_squares(G, h, t.yy, box, face);
}

}  // namespace

Box box_of(const CurveFitOptions& o) {
  Box b{o.lower, o.upper};
  for (int i = 0; i < kParamCount; ++i) {
    if (o.fixed[i]) b.lo[i] = b.hi[i] = *o.fixed[i];
    if (!runtime::model_fits(o.model, i)) b.lo[i] = b.hi[i] = 0.0;
  }
  b.hi[runtime::kB1] = std::min(b.hi[runtime::kB1], b.hi[runtime::kB0]);
  b.lo[runtime::kB0] = std::max(b.lo[runtime::kB0], b.lo[runtime::kB1]);
  return b;
}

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

LinearBox linear_box(const Box& box, bool single) {
  using runtime::kA0, runtime::kC0, runtime::kC1, runtime::kD;
  LinearBox b;
  b.lo = {box.lo[kA0], box.lo[kC0], box.lo[kC1], box.lo[kD]};
  b.hi = {box.hi[kA0], box.hi[kC0], single ? box.lo[kC1] : box.hi[kC1], box.hi[kD]};
  b.single = single;
  // One pass over the states, each kept under its number of active bounds, then the
  // groups in that order (each in the order of its states' codes).
  std::array<int, kLinear + 1> in_group{};
  std::array<std::array<std::array<signed char, kLinear>, 81>, kLinear + 1> group{};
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
    if (!skip) group[count][in_group[count]++] = state;
  }
  for (int active = 0; active <= kLinear; ++active)
    for (int k = 0; k < in_group[active]; ++k) b.face[b.faces++] = group[active][k];
  return b;
}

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

Params params_of(const LinearPart& lin, double b0, double b1, bool single) {
  return {lin.x[0], lin.x[1], b0, lin.x[2], single ? 0.0 : b1, lin.x[3]};
}

// E_i = e^(-rate[i] s) at every point, et[l][i], and its sums over the points with w,
// w y, w s and w E_i, rs[i].
void exponential_table(const Points& p, const std::vector<double>& rate, std::vector<std::vector<double>>& et,
                       std::vector<RateSums>& rs) {
  for (std::size_t i = 0; i < rate.size(); ++i) {
    for (std::size_t j = 0; j < p.s.size(); ++j) {
      const double ej = std::exp(-rate[i] * p.s[j]);
      et[j][i] = ej;
      rs[i].e += p.w[j] * ej;
      rs[i].ey += p.w[j] * ej * p.y[j];
      rs[i].es += p.w[j] * ej * p.s[j];
      rs[i].ee += p.w[j] * ej * ej;
    }
  }
}

// The grid search. Cell (i, j), i > j, holds b0 = rate[i] > b1 = rate[j]; j = 0 is the
// one-exponential model.
SearchResult search_rates(const Points& p, const Box& box, int max_starts) {
  const std::vector<double> rate = grid_rates(box);
  const int g = static_cast<int>(rate.size());
  const std::size_t n = p.s.size();
  const Sums t = point_sums(p);
  // et[l][i] = E_i at point l: the cross sums of row i run over the points once, for
  // every j at a time, each in the order of the points.
  std::vector<std::vector<double>> et(n, std::vector<double>(g));
  std::vector<RateSums> rs(g);
  exponential_table(p, rate, et, rs);
  const LinearBox one = linear_box(box, true), two = linear_box(box, false);
  int face_one = 0, face_two = 0;
  SearchResult out;
  std::vector<std::vector<Candidate>> cell(g, std::vector<Candidate>(g));
  // The slow rates within their bounds: rate[j_begin] .. rate[j_end - 1] (rate ascends).
  int j_begin = 0;
  while (j_begin < g && rate[j_begin] < box.lo[runtime::kB1]) ++j_begin;
  int j_end = j_begin;
  while (j_end < g && rate[j_end] <= box.hi[runtime::kB1]) ++j_end;
  std::vector<double> e01(g);
  for (int i = 1; i < g; ++i) {
    if (!in_range(box, runtime::kB0, rate[i])) continue;
    const int j_last = std::min(i, j_end);
    std::fill(e01.begin(), e01.end(), 0.0);
    for (std::size_t l = 0; l < n; ++l) {
      const double we = p.w[l] * et[l][i];
      const double* el = et[l].data();
      for (int j = j_begin; j < j_last; ++j) e01[j] += we * el[j];
    }
    for (int j = j_begin; j < j_last; ++j) {
      const bool single = j == 0;
      const LinearPart lin =
          solve_linear_part(t, rs[i], rs[j], e01[j], single ? one : two, single ? &face_one : &face_two);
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
  int face = 0;
  return solve_linear_part(t, r0, r1, e01, box, &face);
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

}  // namespace traction::fit::detail
