// fit_curve (curve_fit.hpp): its steps, the canonical form of its result, its options'
// checks and its reports. The stages it runs are in rate_grid.cc, rate_refinement.cc and
// curve_polish.cc (curve_fit_detail.hpp).

#include "traction/fit/curve_fit.hpp"

#include "traction/fit/thread_pool.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "curve_fit_detail.hpp"
#include "solver.hpp"

namespace traction::fit {

namespace {

using detail::Box, detail::Candidate, detail::Data, detail::Points, detail::Polished, detail::kParamCount;
using detail::fill_covariance, detail::sse_of, detail::stationary;

// Relative cost within which two fits are equally good (see the starts in fit_curve).
constexpr double kTieTolerance = 1e-7;

// Start of the polish without a global search or a caller's start: one exponential
// through kappa'(0) = 0 that saturates at 0.5 by s ~ 0.3, the middle of the shipped soils.
constexpr Params kPolishOnlyStart{0.5, 0.5, 10.0, 0.0, 0.0, 0.0};

// Local minima of the grid that start a polish.
constexpr int kMaxGridStarts = 6;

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
  for (int i = 0; i < kParamCount; ++i)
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

std::string check_input(const std::vector<double>& s, const std::vector<double>& y,
                        const std::vector<double>& w) {
  if (std::string problem = detail::check_points(Data{s, y, w}, "kappa'"); !problem.empty()) return problem;
  if (s.size() < 6) return "at least 6 points are needed to fit a curve";
  return {};
}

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
  for (int i = 0; i < kParamCount; ++i) {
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
  const Box box = detail::box_of(*this);
  for (int i : {runtime::kB0, runtime::kB1})
    if (!(box.lo[i] <= box.hi[i]))
      return refuse(error, "the bounds of b0 and b1 leave no rates with b1 <= b0 (b0 is the faster term)");
  if (start) {
    for (int i = 0; i < kParamCount; ++i)
      if (!(std::isfinite((*start)[i]) && (*start)[i] >= 0.0))
        return refuse(error, "the start parameters must be finite and >= 0");
  }
  for (int i = 0; i < kParamCount; ++i) {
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
  for (int i = 0; i < kParamCount; ++i)
    if (o.user_start[i]) base[i] = *o.user_start[i];
  return box.clamp(base);
}

// A start at q, with the cost of its linear part at its rates.
Candidate projected_start(const Points& pts, const Box& box, const Params& q) {
  const bool single = q.b1 == 0.0 || (q.c1 == 0.0 && box.lo[runtime::kB1] == 0.0);
  return {q, single, detail::project(pts, detail::point_sums(pts), q.b0, q.b1, detail::linear_box(box, single)).sse};
}

// For each candidate, the index of the first one equal to it (the same parameters,
// regime and cost), itself for a first one. The refinement and the polish are
// deterministic, so a repeated start (a degenerate regime's best cell that is also a
// local minimum) is refined and polished once and its result considered again in its
// own place.
std::vector<std::size_t> first_equal(const std::vector<Candidate>& c) {
  auto same = [](const Candidate& a, const Candidate& b) {
    if (a.single != b.single || a.sse != b.sse) return false;
    for (int i = 0; i < kParamCount; ++i)
      if (a.q[i] != b.q[i]) return false;
    return true;
  };
  std::vector<std::size_t> first(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    first[i] = i;
    for (std::size_t j = 0; j < i && first[i] == i; ++j)
      if (first[j] == j && same(c[j], c[i])) first[i] = j;
  }
  return first;
}

// The starts of the polish: the grid's best local minima, the random starts, its best
// one-exponential cell (polished as one exponential), and the caller's start, in that
// order: ties (within kTieTolerance of the cost) go to the later start, so an equally
// good simpler fit, and then the continuity start (the neighbouring curve of a family),
// win; that keeps the parameters of a family's curves on one branch where the data
// cannot tell. With the global search each start is refined over its rates before its
// polish (refine_and_polish). Without it: the caller's start (or kPolishOnlyStart) and
// the user's start values.
std::vector<Candidate> polish_starts(const Points& pts, const Box& box, const CurveFitOptions& options,
                                     CurveFitSummary& out) {
  std::vector<Candidate> starts;
  if (!options.global_search) {
    const Params q = box.clamp(options.start.value_or(kPolishOnlyStart));
    starts.push_back({q, q.b1 == 0.0});
    if (const auto u = user_start(options, q, box)) starts.push_back({*u, u->b1 == 0.0});
    return starts;
  }
  const detail::SearchResult g = detail::search_rates(pts, box, kMaxGridStarts);
  out.global_evaluations = g.evaluations;
  starts = g.starts;
  // Random starts before the simpler and the continuity start, which win ties.
  for (const Candidate& c : detail::random_candidates(pts, box, options.random_starts, options.seed))
    starts.push_back(c);
  if (std::isfinite(g.single.sse)) starts.push_back(g.single);
  if (const auto q = user_start(options, g.starts.empty() ? kPolishOnlyStart : g.starts.front().q, box))
    starts.push_back(projected_start(pts, box, *q));
  if (options.start) starts.push_back(projected_start(pts, box, box.clamp(*options.start)));
  return starts;
}

// The best of the polished fits considered so far, by their cost on the search points in
// canonical form; a later fit wins a tie.
struct BestFit {
  BestFit(const Data& points, double largest_slip, double range, const Box& bounds)
      : search(points), s_max(largest_slip), scale(range), box(bounds),
        exact(static_cast<double>(points.s.size()) * (1e-9 * range) * (1e-9 * range)) {}
  const Data& search;
  double s_max, scale;
  const Box& box;
  // Fits whose rms residuals differ by less than 1e-9 of the data's range are equally
  // exact: the rounding of the data, not the model, sets their cost.
  double exact;
  bool have = false;
  Polished fit;
  double sse = 0.0;
  int considered = 0;

  double cost_of(const Polished& p) const { return sse_of(search, canonical(p.q, s_max, scale, box)); }
  // A fit at most `exact` replaces every fit before it: cost <= sse (1 + tol) + exact
  // for any finite sse >= 0.
  bool replaces_all_before(const Polished& p) const { return cost_of(p) <= exact; }

  void consider(Polished p) {
    ++considered;
    const double cost = cost_of(p);
    if (!have || cost <= sse * (1.0 + kTieTolerance) + exact) {
      fit = std::move(p);
      sse = cost;
      have = true;
    }
  }
};

// A slow second term that the polish drives towards a straight line, c1 e^(-b1 s) ~
// c1 - c1 b1 s, creeps along c1 b1 = const to the amplitude bound; started there, it
// converges in a few steps.
void polish_at_amplitude_bound(BestFit& best, const Box& box, const CurveFitOptions& options) {
  if (best.fit.summary.termination_type != ceres::NO_CONVERGENCE || !(best.fit.q.c1 > 0.0) ||
      box.held(runtime::kC1) || box.held(runtime::kB1))
    return;
  Params q = best.fit.q;
  const double top = box.hi[runtime::kC1];
  q.b1 = q.c1 * q.b1 / top;
  q.a0 += top - q.c1;  // the same constant a0 - c1
  q.c1 = top;
  best.consider(detail::polish(best.search, q, false, options));
}

// Once more from the best, over the rates and then all parameters: in the flat valleys
// of the linear model (d s against a straight-line term) the polish can stop short of
// the optimum its own start search would reach from there.
void polish_again_from_best(BestFit& best, const Points& pts, const Box& box, const CurveFitOptions& options) {
  const Params& q = best.fit.q;
  const bool single = best.fit.single || q.b1 == 0.0 || (q.c1 == 0.0 && box.lo[runtime::kB1] == 0.0);
  const Candidate again = detail::refine_rates(pts, {q, single, best.sse}, box);
  if (again.sse < best.sse) best.consider(detail::polish(best.search, again.q, again.single, options));
}

// The starts polished and considered in their order. A fit that replaces every fit
// before it (BestFit::replaces_all_before, an exact fit) makes the polishes of the
// starts before it moot, so the starts are taken from the last one backwards, a batch of
// the pool's threads at a time, until a batch holds such a fit; the starts before it
// are counted as considered, not polished. The kept fit is the one of polishing every
// start, for any number of threads.
void refine_and_polish(const std::vector<Candidate>& starts, const Points& pts, const Data& search, const Box& box,
                       const CurveFitOptions& options, BestFit& best) {
  const std::vector<std::size_t> first = first_equal(starts);
  std::vector<Polished> polished(starts.size());
  std::vector<bool> done(starts.size(), false);
  const std::size_t batch = options.pool ? static_cast<std::size_t>(options.pool->threads()) : 1;
  std::size_t from = 0, end = starts.size();
  while (end > from) {
    std::vector<std::size_t> todo;
    std::size_t begin = end;
    while (begin > from && todo.size() < batch) {
      const std::size_t k = first[--begin];
      if (!done[k] && std::find(todo.begin(), todo.end(), k) == todo.end()) todo.push_back(k);
    }
    run_indexed(options.pool, todo.size(), [&](std::size_t t) {
      const std::size_t k = todo[t];
      const Candidate c = options.global_search ? detail::refine_rates(pts, starts[k], box) : starts[k];
      polished[k] = detail::polish(search, c.q, c.single, options);
    });
    for (std::size_t k : todo) done[k] = true;
    for (std::size_t i = end; i-- > begin;)
      if (best.replaces_all_before(polished[first[i]])) {
        from = i;
        break;
      }
    end = begin;
  }
  best.considered += static_cast<int>(from);
  for (std::size_t i = from; i < starts.size(); ++i) best.consider(polished[first[i]]);
}

// The summary of the kept fit `best` (its cost `sse` on all points d): canonical
// parameters, bounds, termination, costs, and for a usable fit its covariance and
// goodness of fit.
void summarise(const Polished& best, double sse, const Data& d, const CurveFitOptions& options, const Box& box,
               double s_max, double scale, CurveFitSummary& out) {
  out.params = canonical(best.q, s_max, scale, box);
  for (int i = 0; i < kParamCount; ++i) {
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
  out.final_cost = 0.5 * sse;
  double total_weight = 0.0;
  for (std::size_t j = 0; j < d.s.size(); ++j) total_weight += d.weight(j);
  out.rmse = std::sqrt(sse / total_weight);
  out.nrmse = curve_nrmse(out.params, d.s, d.y, d.w);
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
                  "over the last " + std::to_string(detail::kStationaryWindow) + " iterations): " + out.message;
  }
  if (out.usable()) {
    fill_covariance(d, options, out);
    out.goodness = goodness_of_fit(sse, d.y, d.w, out.num_points - out.dof);
  }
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
  const Box box = detail::box_of(options);
  const double s_max = *std::max_element(slip.begin(), slip.end());
  const auto [y_lo, y_hi] = std::minmax_element(kappa_prime.begin(), kappa_prime.end());
  const double scale = std::max(*y_hi - *y_lo, std::numeric_limits<double>::min());

  // The search and the polishes run on the search points; the kept fit is polished once
  // more on all points when those are fewer.
  const Points pts = detail::search_points(d);
  const Data search{pts.s, pts.y, pts.w};
  const std::vector<Candidate> starts = polish_starts(pts, box, options, out);
  BestFit best{search, s_max, scale, box};
  refine_and_polish(starts, pts, search, box, options, best);
  if (options.global_search) {
    polish_at_amplitude_bound(best, box, options);
    polish_again_from_best(best, pts, box, options);
  }
  out.starts = best.considered;
  if (pts.s.size() < slip.size()) {
    best.fit = detail::polish(d, best.fit.q, best.fit.single, options, /*settle=*/true);
    best.sse = sse_of(d, canonical(best.fit.q, s_max, scale, box));
  }
  summarise(best.fit, best.sse, d, options, box, s_max, scale, out);
  return out;
}


std::optional<CurveBand> curve_band(const CurveFitSummary& f, double s, double weight) {
  if (!f.covariance_available || f.dof < 1 || !(weight > 0.0) || !std::isfinite(f.goodness.reduced_chi2)) return {};
  double g[kParamCount] = {};
  for (int i = 0; i < kParamCount; ++i) {
    if (!f.is_free(i)) continue;
    const double h = 1e-6 * std::max(1.0, std::fabs(f.params[i]));
    Params up = f.params, down = f.params;
    up[i] += h, down[i] -= h;
    g[i] = (runtime::kappa_prime(up, s) - runtime::kappa_prime(down, s)) / (2.0 * h);
  }
  double var = 0.0;
  for (int i = 0; i < kParamCount; ++i)
    for (int j = 0; j < kParamCount; ++j) var += g[i] * f.covariance[i][j] * g[j];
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
  for (int i = 0; i < kParamCount; ++i) {
    os << "  " << parameter_report(i);
    if (ci95[i]) os << "  95 % CI [" << (*ci95[i])[0] << ", " << (*ci95[i])[1] << "]";
    os << "\n";
  }
  if (!covariance_available && !covariance_message.empty()) os << "  covariance: " << covariance_message << "\n";
  return os.str();
}

}  // namespace traction::fit
