#pragma once
// Fitting the two-exponential kappa'-curve (docs/method.md section 4, eqs. 17-20) to points.
//
// The problem (18, 19):
//
//   minimise_q  sum_j w_j rho( (kappa'_j - kappa'(s_j; q))^2 ),   q = (a0, c0, b0, c1, b1, d) >= 0
//
// with rho the identity (least squares) or a robust loss, and d (the falling linear
// term, see runtime/model.hpp) held at 0 for the paper's model. The bounds are
//
//   a0 >= 0,  d >= 0,  0 <= c0, c1 <= 5,  0 <= b0, b1 <= 200   (the defaults; settable):
//
// q >= 0 is the paper's (Theorem 1, condition 1); the upper bounds keep the fit off two
// valleys that say nothing about the curve: b beyond 200 per unit slip is a step at
// s = 0, and c (1 - exp(-b s)) ~ c b s for b -> 0 with c -> infinity imitates a line.
// It is non-convex, so fit_curve() runs in two stages:
//
//   1. a deterministic start search over the two rates (b0, b1) on a grid dense in
//      log b, with the parameters the model is linear in (a0, c0, c1 and d) solved
//      exactly under their bounds for each pair. The grid holds the degenerate regimes:
//      one exponential (b1 = 0), a slow second term acting as a straight line (b1 down
//      to 1e-4), a fast rate at its bound (a step at s = 0) and two close rates. Above 256 points it runs on 256 slip bins.
//   2. a Levenberg-Marquardt polish (Ceres) with exact analytic derivatives and the
//      bounds above, from the grid's best local minima and the best cell of each
//      degenerate regime, each first refined over the rates alone (variable projection,
//      BOBYQA), from its best one-exponential cell (as one exponential) and from the caller's start point (the previous curve
//      of a family, for continuity), keeping the best. An iteration limit reached
//      while the cost no longer moves (a term vanishing along a flat valley) is a
//      converged fit, with a message that says so.
//
// The result is put in a canonical form: the faster exponential first (b0 >= b1), and
// an exponential that contributes only a constant (b = 0, or c = 0) folded into a0 as
// (c1, b1) = (0, 0), since kappa' is the same function and the split is not
// identifiable. The covariance C = s^2 (J^T J)^-1 (ceres::Covariance, s^2 = sum w r^2 /
// (N - p) the residual variance, p the free parameters) is of the free parameters only:
// those not at a bound (CurveFitSummary::is_free), and only when the Jacobian has full
// rank in them. Standard errors are sqrt(C_ii), 95 % confidence intervals
// q_i +- t_{0.975, N-p} SE_i (the linearised model's, as lmfit and scipy report them).
//
// Example:
//   std::vector<double> s = ..., kp = ...;
//   traction::fit::CurveFitSummary sum = traction::fit::fit_curve(s, kp);
//   if (!sum.usable()) { std::cerr << sum.full_report(); return; }
//   double b0 = sum.params.b0;

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "traction/runtime/model.hpp"
#include "traction/fit/solver_options.hpp"

namespace traction::fit {

using Params = runtime::CurveParams<double>;

// Why the optimisation stopped, after Ceres's TerminationType.
enum class Termination {
  kConverged,      // a convergence tolerance was met
  kNoConvergence,  // iteration limit reached; the parameters may still be usable
  kFailure,        // the solver failed (numerical problem)
  kInvalidInput,   // NaN/inf, too few points, mismatched sizes: nothing was fitted
  kImplausible,    // the optimum is outside physical ranges: not a traction curve
};
const char* to_string(Termination t) noexcept;

enum class Loss { kSquared, kHuber, kCauchy };

// The default bounds of fit_curve. b beyond kDefaultMaxRate per unit slip is a step at
// s = 0 and says nothing more about the curve. A slow exponential with a huge amplitude,
// c (1 - exp(-b s)) ~ c b s for b -> 0, imitates a straight line and lets the fit run
// off along that valley; kappa' is a ratio below 1.5, so amplitudes beyond
// kDefaultMaxAmplitude say nothing physical.
inline constexpr double kDefaultMaxRate = 200.0;
inline constexpr double kDefaultMaxAmplitude = 5.0;
// The seed of CurveFitOptions::random_starts unless one is given.
inline constexpr std::uint64_t kDefaultSeed = 20261216;

// Options of fit_curve. IsValid() says whether they can be used; fit_curve answers
// Termination::kInvalidInput with the reason when they cannot.
class ThreadPool;

struct CurveFitOptions {
  static constexpr int kP = runtime::kParamCount;
  // Start of the Levenberg-Marquardt polish besides the global search, e.g. the fit
  // of the neighbouring curve in a family (continuity).
  std::optional<Params> start;
  bool global_search = true;       // the start search of stage 1 (off: polish `start` only)
  LeastSquaresOptions solver;      // the Levenberg-Marquardt polish, per start
  runtime::CurveModel model = runtime::CurveModel::kTwoExponential;
  Loss loss = Loss::kSquared;
  double loss_scale = 0.01;        // residual size at which a robust loss bends
  // Bounds lower_i <= q_i <= upper_i of (a0, c0, b0, c1, b1, d), in the order of
  // runtime::kParamNames. lower >= 0 is the paper's q >= 0; the rates' and amplitudes'
  // upper bounds must be finite (the valleys above), a0's and d's may be +inf. The
  // exponential terms are ordered, b0 the faster (b0 >= b1), so the bounds act in that
  // order: b1 never exceeds b0's upper bound and b0 never falls below b1's lower one.
  std::array<double, kP> lower{};
  std::array<double, kP> upper{std::numeric_limits<double>::infinity(), kDefaultMaxAmplitude, kDefaultMaxRate,
                               kDefaultMaxAmplitude, kDefaultMaxRate, std::numeric_limits<double>::infinity()};
  // Parameters held at a value (within their bounds) in the start search, the polish
  // and the covariance (they get no standard error): c1 = b1 = 0 is the one-exponential
  // model kappa' = a0 - c0 e^(-b0 s) - d s. d is only in the linear model: the paper's
  // holds it at 0 whatever its bounds and fixed value say.
  std::array<std::optional<double>, kP> fixed{};
  // Extra starts of the polish besides the deterministic search: rate pairs drawn
  // log-uniform within the rates' bounds (from 1e-4, b1 <= b0) by std::mt19937_64
  // seeded with `seed` (the same seed, the same starts on every standard library), the
  // linear part solved exactly for each; like every start, refined over the rates and
  // polished, the best kept. 0: the search alone (deterministic without a seed).
  int random_starts = 0;
  std::uint64_t seed = kDefaultSeed;
  // The user's start values (scipy's p0, lmfit's initial values), any subset: one more
  // start of the polish, at these values and, for the others, at the start search's best
  // cell (without the search: at the polish-only start); refined and polished like every
  // start, and the best fit kept, so a start can only lower the cost. Finite and >= 0.
  std::array<std::optional<double>, kP> user_start{};
  // Threads for the starts' refinements and polishes (not owned; null: this thread).
  // The result is the same bits with any pool.
  ThreadPool* pool = nullptr;

  // True when the solver's rules are valid, loss_scale is finite and positive, every
  // bound is >= 0 and not NaN, lower <= upper (also in the order b1 <= b0), the upper
  // bounds of c0, b0, c1, b1 are finite, a fixed value is finite and within its bounds,
// random_starts is in [0, 10000]
  // and a start and the user's start values, if given, are finite and >= 0; else
  // false with the reason in *error (when error is not null).
  bool IsValid(std::string* error) const;
};

// The fit statistics users of curve_fit, lmfit and MATLAB's Curve Fitting Toolbox read,
// with weights w_j (relative, mean 1) and p free parameters over N points:
//   R^2 = 1 - sum w r^2 / sum w (y - ybar_w)^2           (ybar_w the weighted mean)
//   adjusted R^2 = 1 - (1 - R^2) (N - 1) / (N - p)
//   reduced chi^2 = sum w r^2 / (N - p)   (the residual variance: the weights are relative,
//                                          so it is not compared with 1 as with absolute sigma)
// NaN where undefined (N <= p, or y constant).
struct GoodnessOfFit {
  double r2 = std::numeric_limits<double>::quiet_NaN();
  double adjusted_r2 = std::numeric_limits<double>::quiet_NaN();
  double reduced_chi2 = std::numeric_limits<double>::quiet_NaN();
};
// From the weighted residual sum of squares `rss` of a fit with `parameters` free
// parameters to y (weights w, empty: all 1).
GoodnessOfFit goodness_of_fit(double rss, const std::vector<double>& y, const std::vector<double>& w, int parameters);

struct CurveFitSummary {
  static constexpr int kP = runtime::kParamCount;
  Params params{};                  // canonical: b0 >= b1, an inert term as (0, 0)
  std::array<bool, kP> at_bound{};  // q_i at its lower (0) or upper bound after the fit
                                    // (d of the paper's model is always at 0)
  std::array<bool, kP> at_upper_bound{};  // q_i at its upper bound
  std::array<bool, kP> fixed{};           // held at CurveFitOptions::fixed (not at_bound)
  // Standard error of each parameter; absent at a bound or where not identifiable.
  std::array<std::optional<double>, kP> std_error{};
  // Correlation matrix of the parameters that have a standard error (others: 0, with
  // 1 on the diagonal); valid when covariance_available.
  std::array<std::array<double, kP>, kP> correlation{};
  // Covariance s^2 (J^T J)^-1 of the free parameters (rows and columns of the others 0);
  // valid when covariance_available.
  std::array<std::array<double, kP>, kP> covariance{};
  int dof = 0;  // N - p, p the free parameters: the residual variance's degrees of freedom
  // 95 % confidence interval {lo, hi} = q_i -+ t_{0.975, dof} SE_i of each parameter with
  // a standard error (a linearised interval: it may reach past a bound).
  std::array<std::optional<std::array<double, 2>>, kP> ci95{};
  bool covariance_available = false;
  std::string covariance_message;  // why there is none, when there is none

  Termination termination = Termination::kInvalidInput;
  std::string message;             // the solver's own words on why it stopped
  int iterations = 0;              // Levenberg-Marquardt iterations of the kept start
  int global_evaluations = 0;      // rate pairs solved in the start search
  int starts = 0;                  // Levenberg-Marquardt polishes run (the random starts included)
  int num_points = 0;
  double initial_cost = 0.0;       // 1/2 sum of squared residuals at the kept start
  double final_cost = 0.0;
  double rmse = 0.0;               // sqrt(sum w r^2 / sum w), sqrt(sum r^2 / N) unweighted
  double nrmse = 0.0;              // eq. (20): rmse / (max kappa' - min kappa')
  GoodnessOfFit goodness;          // R^2, adjusted R^2, reduced chi^2 with p = N - dof (usable fits)

  bool usable() const noexcept {
    return termination == Termination::kConverged || termination == Termination::kNoConvergence;
  }
  // Whether q_i was estimated freely: not at a bound (nor held by the caller). Only free
  // parameters count in p and have a standard error; the one predicate the covariance uses.
  bool is_free(int i) const noexcept {
    return !at_bound[static_cast<std::size_t>(i)] && !fixed[static_cast<std::size_t>(i)];
  }
  std::string brief_report() const;  // one line
  // q_i as lmfit's fit_report shows it: "b0 = 12.3 +/- 0.45 (3.66 %)", or with
  // "(fixed)" / "(at lower bound)" / "(at upper bound)" / "(no standard error)" instead.
  std::string parameter_report(int i) const;
  std::string full_report() const;   // parameters with errors, bounds, solver facts
};

// 95 % bands of a fitted curve at slip s, by the delta method on the covariance C of
// the free parameters (scipy/lmfit's linearised bands): with g = d kappa'(s; q)/dq by
// central differences of runtime::kappa_prime (the one model function),
//   confidence  kappa'(s) -+ t SE,                 SE = sqrt(g^T C g)  (where the curve is)
//   prediction  kappa'(s) -+ t sqrt(SE^2 + s^2/w)  (where a new point of weight w falls;
//                                                   s^2 = reduced chi^2, the residual variance)
// t = t_{0.975, dof}. None without a covariance.
struct CurveBand {
  double fit = 0.0, std_error = 0.0;
  std::array<double, 2> confidence{}, prediction{};
};
std::optional<CurveBand> curve_band(const CurveFitSummary& f, double s, double weight = 1.0);

// Fits eq. (17) to (slip[j], kappa_prime[j]), optional weights w_j > 0 (empty: all 1),
// the inverse variances of the points up to a common factor: a point of weight 2 is
// the same fit as the point given twice.
// Never throws on bad data: the summary says kInvalidInput and why.
CurveFitSummary fit_curve(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                          const std::vector<double>& weights = {},
                          const CurveFitOptions& options = {});

// Points reduced to at most `bins` equal slip bins: per bin the weighted mean slip and
// kappa' and the summed weight (empty bins dropped), in one pass. The least-squares cost
// of a smooth model on the bins differs from that on the points by a constant and by
// the model's curvature within a bin, which is what lets the start searches and the
// family fits run on 10^6 points at the cost of a few hundred.
struct BinnedPoints {
  std::vector<double> slip, kappa_prime, weight;
};
BinnedPoints bin_by_slip(const std::vector<double>& slip, const std::vector<double>& kappa_prime,
                         const std::vector<double>& weights, int bins);

// The quantile t_{p, dof} of Student's t distribution (Boost.Math), e.g. p = 0.975 for
// a two-sided 95 % interval; NaN for p outside (0, 1) or dof < 1.
double student_t_quantile(double p, int dof);

// NRMSE of eq. (20) of q against points, with weights w_j (empty: all 1) the weighted
// rms residual over the range: sqrt(sum w_j r_j^2 / sum w_j) / (max kappa' - min kappa'),
// so that a point of weight 2 counts as the point twice; 0 range gives +inf (undefined).
double curve_nrmse(const Params& q, const std::vector<double>& slip,
                   const std::vector<double>& kappa_prime, const std::vector<double>& weights = {});

}  // namespace traction::fit
