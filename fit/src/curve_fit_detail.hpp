#pragma once
// Internal to fit/: the pieces of fit_curve (curve_fit.hpp) shared by its files:
//   rate_grid.cc        stage 1, the start search over the two rates (grid, box QP of the
//                       linear part, random starts)
//   rate_refinement.cc  a start refined over its rates alone (variable projection)
//   curve_polish.cc     stage 2, the Levenberg-Marquardt polish, and the covariance
//   curve_fit.cc        fit_curve itself, the canonical form, options and reports
//
// For fixed rates (b0, b1) the model is linear in (a0, c0, c1, d), so the search runs
// over the rates alone and solves the linear part exactly under its bounds (a fixed
// one held at its value): a convex quadratic programme in at most four unknowns whose
// optimum is the unconstrained optimum on one face of the box, so the faces are tried
// until one meets the KKT conditions. The rates run over a fixed grid, dense in log b,
// that holds the degenerate regimes explicitly: one exponential (b1 = 0: the second term
// is a constant and drops out), a slow second term (b1 down to kMinGridRate, where
// c1 e^(-b1 s) acts as a straight line) and two close rates (neighbouring cells). The
// local minima of the grid start the Levenberg-Marquardt polish.

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "points.hpp"
#include "traction/fit/curve_fit.hpp"

namespace traction::fit::detail {

using runtime::kParamCount;

// The bounds a fit works in: the options' bounds with fixed parameters (and d outside
// the model) as lower == upper, and the order of the terms (b1 <= b0) applied to the
// rates' bounds. A parameter with lower == upper is held.
struct Box {
  std::array<double, kParamCount> lo{}, hi{};
  bool held(int i) const { return lo[i] == hi[i]; }
  bool contains(const Params& q) const {
    for (int i = 0; i < kParamCount; ++i)
      if (!(q[i] >= lo[i] && q[i] <= hi[i])) return false;
    return true;
  }
  Params clamp(Params q) const {
    for (int i = 0; i < kParamCount; ++i) q[i] = std::clamp(q[i], lo[i], hi[i]);
    return q;
  }
};

Box box_of(const CurveFitOptions& o);
inline bool in_range(const Box& box, int i, double v) { return v >= box.lo[i] && v <= box.hi[i]; }

// Points the search runs on: the data or, above kSearchPoints points, that many equal
// slip bins (bin_by_slip). Binning changes the least-squares cost by
// a constant and by the model's curvature within a bin, which moves the rates by far
// less than a grid cell; the polish that decides the result runs on all points.
inline constexpr std::size_t kSearchPoints = 256;

struct Points {
  std::vector<double> s, y, w;
};
Points search_points(const Data& d);

// Lowest rate of the grid and of the random starts' draws.
inline constexpr double kMinGridRate = 1e-4;

// Unknowns of the linear part, in this order: a0, c0, c1, d (columns 1, -E0, -E1, -s).
inline constexpr int kLinear = 4;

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
LinearBox linear_box(const Box& box, bool single);

// Weighted sums that the normal equations of the linear part are made of: over the
// points, of w, w y, w s, w y^2, w s^2, w s y, and per exponential E = exp(-b s) of
// w E, w E y, w E s; `ee` is sum w E0 E1 etc. for the pair.
struct Sums {
  double w = 0, y = 0, s = 0, yy = 0, ss = 0, sy = 0;
};
struct RateSums {
  double e = 0, ey = 0, es = 0, ee = 0;  // ee: sum w E^2
};
Sums point_sums(const Points& p);

// The linear part at rates (b0, b1) from the points themselves, in the box of its regime.
LinearPart project(const Points& p, const Sums& t, double b0, double b1, const LinearBox& box);
Params params_of(const LinearPart& lin, double b0, double b1, bool single);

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

// The grid search, with at most `max_starts` local minima among the starts.
SearchResult search_rates(const Points& p, const Box& box, int max_starts);

// Starts drawn log-uniform in the rates' boxes (CurveFitOptions::random_starts), each
// with its linear part solved exactly.
std::vector<Candidate> random_candidates(const Points& p, const Box& box, int count, std::uint64_t seed);

// A candidate refined over its rates alone; the candidate itself unless that lowers the cost.
Candidate refine_rates(const Points& p, const Candidate& c, const Box& box);

struct Polished {
  Params q{};
  bool single = false;
  ceres::Solver::Summary summary;
};

// The Levenberg-Marquardt polish of `start` on the points d; `single` holds the second
// term at b1 = 0 (c1 at its lower bound). `settle`: `start` is the optimum on the search
// bins, and the polish on all points ends once its cost has settled (kSettledVariance).
Polished polish(const Data& d, Params start, bool single, const CurveFitOptions& o, bool settle = false);

// Iterations over which a polish at its iteration limit must have stopped moving.
inline constexpr int kStationaryWindow = 10;
// Residual variances by which a settled polish lowered its cost over kStationaryWindow
// iterations at most: a creep of less than sqrt(2e-4) = 0.014 standard errors.
inline constexpr double kSettledVariance = 1e-4;
bool stationary(const ceres::Solver::Summary& s);

// Standard errors, correlations, covariance and intervals of out.params on the points.
void fill_covariance(const Data& d, const CurveFitOptions& o, CurveFitSummary& out);

// Weighted residual sum of squares of q on the points.
double sse_of(const Data& d, const Params& q);

}  // namespace traction::fit::detail
