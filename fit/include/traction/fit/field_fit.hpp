#pragma once
// Fitting measured traction data: points (s_j, kappa_j) of the biased net traction
// ratio, from a drawbar test or from a logged field run through the estimator
// (runtime/estimator.hpp). The model is eq. (26) with the two-exponential curve (17):
//
//   kappa(s) = kappa'(s; q) - rho_e,   kappa'(s; q) = a0 - c0 e^{-b0 s} - c1 e^{-b1 s}
//
// Identifiability. kappa' is bias-free by definition, kappa'(0) = 0, so a0 = c0 + c1
// and kappa(0) = -rho_e. Without that constraint only a0 - rho_e enters the model and
// a0 and rho_e cannot be told apart. Two modes:
//
//   kFree:   kappa(s) = c0 (1 - e^{-b0 s}) + c1 (1 - e^{-b1 s}) - rho_e, fitted over
//            (c0, b0, c1, b1, rho_e) with c, b >= 0 (rho_e is free in sign: a slope or
//            a soft headland can make it look negative, and a bound would bias it) and
//            c <= max_amplitude, b <= max_rate against the drift to degenerate terms;
//            a0 = c0 + c1 is reported with the propagated standard error.
//   kFamily: kappa(s) = kappa'(s; q(k)) - rho_e inside a calibrated family (family.hpp,
//            eq. 24), fitted over the real curve index k in [1, n] and rho_e: what the
//            runtime would believe about this soil. Here kappa'(0; q(k)) is whatever the
//            family says, and rho_e takes up any offset, as the runtime's look-up does.
//
// Minimised: sum_j w_j loss((kappa_j - kappa(s_j))^2), loss the identity or Huber /
// Cauchy with scale loss_scale. Free mode starts from the library's two-stage fit of
// eq. (17) (curve_fit.hpp: grid start search, then Levenberg-Marquardt) on the data
// or, above kBinThreshold points, on slip-binned means; family mode from a scan of k
// with rho_e solved in closed form. Both then polish with Levenberg-Marquardt (Ceres,
// exact derivatives) on all points, handed to Ceres as their normal equations: each
// evaluation is one pass over the points, and no Jacobian is held, so memory is the
// data's (16 bytes a point) for any N. A robust loss weights each point's Gauss-Newton
// term by rho'(r^2) (IRLS). Deterministic: the same data give the same bits.
//
// Uncertainty. The covariance of the fitted parameters is H^{-1} at the optimum, H the
// Gauss-Newton matrix sum w J^T J of the free parameters (those at a bound held fixed),
// scaled by the residual variance sum w r^2 / (N - m). It exists only where H has full
// rank (otherwise covariance_message says why). For a robust loss it is the sandwich
// covariance of the M-estimate, K^2 N / (N - m) A^-1 B A^-1 with A = sum psi'(r) J J^T,
// B = sum psi(r)^2 J J^T and Huber's small-sample factor K (the robustified cost in
// place of sum r^2 put the error bars at 1.3-1.5x the spread of refits; test
// FieldFit.StandardErrorsMatchTheSpreadOfRefits, docs/accuracy.md). The band of the fitted curve is the
// delta method, kappa_std_error(s) = sqrt(g(s)^T C g(s)), g = d kappa(s) / d params.
//
// Example:
//   traction::fit::FieldFitOptions opt;
//   opt.mode = traction::fit::FieldMode::kFree;
//   traction::fit::FieldFitSummary fit = traction::fit::fit_field(slip, kappa, {}, opt);
//   if (!fit.usable()) { std::cerr << fit.full_report(); return; }
//   double rho_e = fit.rho_e;
//   double band = 1.96 * fit.kappa_std_error(0.2).value_or(0.0);

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "traction/fit/curve_fit.hpp"
#include "traction/runtime/family.hpp"

namespace traction::fit {

enum class FieldMode { kFree, kFamily };
const char* to_string(FieldMode m) noexcept;

// Free mode fits its start on slip-binned means above this many points.
inline constexpr int kBinThreshold = 4096;
inline constexpr int kMinFreePoints = 8;    // 5 parameters and a residual variance
inline constexpr int kMinFamilyPoints = 3;  // 2 parameters and a residual variance
// Slips closer than this are one abscissa for the identifiability check: no slip is
// measured finer, and two points 1e-15 apart identify nothing more than one.
inline constexpr double kSlipResolution = 1e-6;
// A fit is refused (Termination::kImplausible) rather than reported when its optimum
// is no traction curve: |rho_e| above kMaxAbsRhoE (rolling resistance is a few
// percent of the load, tens of percent in deep mud), or kappa'(s) on [0, max slip of the
// data] or its limit a0 above kMaxTractionRatio (no tyre on soil pulls 1.5 times its
// load), or a standard error that is not finite.
inline constexpr double kMaxAbsRhoE = 0.5;
inline constexpr double kMaxTractionRatio = 1.5;
// In free mode these limits bound the fit rather than judge it: when the unconstrained
// optimum breaks one, the best curve with a0 <= kMaxTractionRatio and |rho_e| <=
// kMaxAbsRhoE is fitted (c0 = f a0, c1 = (1 - f) a0), and reported with a warning unless
// its cost exceeds the unconstrained one by more than kLimitEvidence residual variances
// (the chi-square(1) quantile at p = 0.001): then the data ask for an implausible curve,
// and the fit is refused with both figures.
inline constexpr double kLimitEvidence = 10.83;
// Free mode: a0 = kappa'(s -> inf) and the slower term's amplitude c1 get no standard
// error (params_std_error, std_error of c1; a warning says why) when what remains of
// that term past the data's last slip is unknown: it has not reached its plateau,
// e^(-b1 s_max) > kUnreachedPlateau, and that remainder moves by more than a factor
// e^kExtrapolationSpread within one standard error of b1 (s_max SE(b1) above it) or a0
// sits on its limit (then c1 = a0 - c0 follows the limit, not the data). a0 and
// c1 then extrapolate past the data: the cost along them is far from quadratic, the
// limit a0 <= kMaxTractionRatio cuts their spread, and the linearised errors do not
// measure the spread of refits (FieldRefits tests, docs/accuracy.md). The warning gives
// what the data do fix, kappa at the last slip; the covariance matrix stays whole, for
// what is computed from it on the data's slips (kappa_std_error).
inline constexpr double kUnreachedPlateau = 0.05;
inline constexpr double kExtrapolationSpread = 0.25;
// Family mode warns that the soil lies outside the family when the fit's rmse exceeds
// the noise level of the data (from successive differences of the residuals in slip
// order, which a smooth misfit does not enter) by more than kOutsideZ sampling sds of
// the ratio and at least kOutsideNoiseRatio times, or when the residuals' signs form too
// few runs in slip order (Wald-Wolfowitz z below -kOutsideZ, p ~ 0.001): systematic
// residuals. The warning names the nearest member (the fitted k).
inline constexpr double kOutsideNoiseRatio = 1.1;
inline constexpr double kOutsideZ = 3.0;

struct FieldFitOptions {
  FieldMode mode = FieldMode::kFree;
  Loss loss = Loss::kSquared;
  double loss_scale = 0.01;  // residual size at which a robust loss bends
  LeastSquaresOptions solver = kFieldFitRules;  // Levenberg-Marquardt (solver_options.hpp)
  double max_rate = 200.0;   // upper bound on b0, b1 (free mode)
  // Upper bound on c0, c1 (free mode). As b -> 0 with c b fixed, c (1 - e^{-b s})
  // becomes the straight line c b s, which noisy data often prefer; without a bound
  // c runs off to infinity. A term that reaches it is flagged at_bound.
  double max_amplitude = 5.0;
  // Family mode: the family to fit in (a calibration read with calib::read_calibration_file,
  // or runtime::generated_calibration for the compiled-in one). None by default: the fit
  // library does not depend on the table the tools generate.
  runtime::Calibration<double> family{};

  // True when the solver's rules are valid, loss_scale, max_rate and max_amplitude are
  // finite and positive and, in family mode, the family is finite with at least 2
  // curves; else false with the reason in *error.
  bool IsValid(std::string* error) const;
};

struct FieldFitSummary {
  FieldMode mode = FieldMode::kFree;
  runtime::Calibration<double> family{};  // family mode: the family fitted in

  // The fitted curve: q (free: a0 = c0 + c1; family: q(k)) and rho_e.
  Params params{};
  double rho_e = 0.0;
  double curve_index = 0.0;  // family mode: k; free mode: 0

  // The fitted parameters, in order: free (c0, b0, c1, b1, rho_e), family (k, rho_e).
  std::vector<std::string> names;
  std::vector<double> values;
  std::vector<bool> at_bound;  // at a bound after the fit (held fixed for the covariance)
  std::vector<std::optional<double>> std_error;
  std::vector<std::vector<double>> covariance;   // scaled; rows of fixed parameters 0
  std::vector<std::vector<double>> correlation;  // 1 on the diagonal
  bool covariance_available = false;
  std::string covariance_message;  // why there is none, when there is none
  // Standard errors of a0..b1 by the delta method (free: a0 = c0 + c1; family: q(k)).
  std::array<std::optional<double>, runtime::kParamCount> params_std_error{};

  // Free mode: the fit is bounded by the plausibility limits (kLimitEvidence); then
  // a0_at_limit says whether a0 sits on kMaxTractionRatio (held fixed, no standard error).
  bool limited = false;
  bool a0_at_limit = false;
  // What the user must know about a usable fit: limits that bind, a soil outside the
  // family, the iteration limit.
  std::vector<std::string> warnings;

  Termination termination = Termination::kInvalidInput;
  std::string message;  // the solver's own words on why it stopped, or the input problem
  int iterations = 0;
  int num_points = 0;
  double initial_cost = 0.0;  // Ceres's cost (1/2 sum of robustified squares)
  double final_cost = 0.0;
  double rmse = 0.0;   // sqrt(sum w r^2 / sum w)
  double nrmse = 0.0;  // eq. (20): rmse / (max kappa - min kappa)

  bool usable() const noexcept {
    return termination == Termination::kConverged || termination == Termination::kNoConvergence;
  }
  double kappa(double s) const noexcept { return runtime::net_traction_ratio(params, s, rho_e); }
  // Standard error of kappa(s) from the parameter covariance; none without one.
  std::optional<double> kappa_std_error(double s) const;
  std::string full_report() const;
};

// Never throws on bad data: the summary says kInvalidInput and why (sizes, NaN/inf,
// non-positive weights, too few points or distinct slips for the mode, an invalid
// family), or kImplausible and why for an optimum outside the physical ranges above.
FieldFitSummary fit_field(const std::vector<double>& slip, const std::vector<double>& kappa,
                          const std::vector<double>& weights = {},
                          const FieldFitOptions& options = {});

}  // namespace traction::fit
