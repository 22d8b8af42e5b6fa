#pragma once
// The offline calibration of docs/method.md section 4, the paper's "cheap" algorithm:
//
//   stage 1  fit q = (a0, c0, b0, c1, b1) >= 0 to every reference curve (eqs. 18-20),
//            in order of kappa'(s1), each fit started also from its neighbour's result
//            so that the parameters move smoothly across the family;
//   stage 2  regress each parameter on the curve's kappa'(s1) with a quadratic
//            (Vandermonde least squares, eqs. 21-23);
//   stage 3  build n curves between the original ones from the stage-2 quadratics (the
//            m reference curves at k = 1 + (n - 1) j / (m - 1), kappa'(s1) linear in k
//            between neighbours: 7 curves and n = 25 give the originals at k = 1, 5, ...,
//            25 and three curves in each gap), and regress each parameter on the curve
//            index k = 1..n (eq. 24). The 3 x 5 coefficients of stage 3 are the 15
//            subparameters the controller carries.
//
// The family q(k), k in [1, n] (continuous), must meet the conditions of Theorem 1
// (q >= 0, the exponential terms not both zero, kappa'(s1) > 0) and what the run-time
// look-up needs (kappa'(s; q(k)) increasing in k). They are constraints of the
// estimation, not a check after it (fit/constrained_family.hpp): when the paper's
// unconstrained regressions already meet them the result is the paper's, bit for bit;
// otherwise stage 3 is solved again as constrained least squares. The joint method
// fits the subparameters to all points from several starts (the paper's family, the
// per-curve fits spread over k by kappa'50, the constrained family), each by
// Levenberg-Marquardt and, where that breaks a condition, by constrained least squares;
// the best family that passes every check, the runtime's Family::make in double and
// float included, is kept, and the paper's family when none does.
//
// A run is refused only when no valid family can follow the data, with the reason in
// the user's terms: a curve that cannot be fitted, two labels holding the same curve,
// two curves whose data cross each other inside the look-up's slip range, or a curve
// with kappa'(s1) <= 0. A refused run still returns its per-curve fits and every
// method it tried, for the report and the figures.
//
// With the linear term (CurveModel::kTwoExponentialLinear) a curve may fall after a
// peak, and Theorem 1's proof (kappa increasing) no longer covers it. The optimum is
// still unique under the same three conditions plus d >= 0: kappa' stays strictly
// concave, so on [s0, s_peak] J is strictly concave as in the paper's proof, and past
// the peak, wherever kappa >= 0, J' = sigma kappa' + (1 - sigma)(h'(1 - s) - h) < 0
// because kappa' < 0, h' = rho kappa' / (kappa + rho)^2 < 0 and h = kappa/(kappa + rho) >= 0.
// Where kappa falls below 0 past the peak, at s_e, J(s_e) = 0 and J < 0 beyond (kappa < 0
// and h < 0 while kappa + rho > 0), so the maximum is in [s0, s_e]. The runtime searches
// [s0, min(s1, s_e)], on which J is unimodal (runtime/setpoint.hpp).
//
// Example:
//   auto set = traction::calib::read_curves_csv("data/soils.csv");
//   traction::calib::CalibrationResult r = traction::calib::calibrate(set);
//   r.calibration.params_at(13.0);   // q of the middle curve

#include <array>
#include <functional>
#include <stdexcept>
#include <map>
#include <string>
#include <vector>

#include "traction/calib/curves_csv.hpp"
#include "traction/fit/constrained_family.hpp"
#include "traction/fit/curve_fit.hpp"
#include "traction/fit/family_fit.hpp"
#include "traction/fit/regression.hpp"
#include "traction/io/provenance.hpp"
#include "traction/runtime/family.hpp"

namespace traction::calib {

// A family that cannot be used by the controller, with the reason: for callers that need
// a valid family and have no report to write (the simulation); calibrate() itself
// reports a refusal in CalibrationResult::refusal.
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How the 18 subparameters are obtained.
//  kPaper: the three stages above.
//  kJoint: the 18 subparameters fitted directly to all reference points, each curve at
//          its stage-3 index, started from the paper method's result (fit/family_fit.hpp).
enum class Method { kPaper, kJoint };
const char* to_string(Method m) noexcept;

struct CalibrationOptions {
  Method method = Method::kJoint;  // measured better: see docs/accuracy.md "Paper vs joint"
  // The paper's two exponentials, or with the falling linear term d s (model.hpp).
  runtime::CurveModel model = runtime::CurveModel::kTwoExponential;
  int n_curves = 25;   // n of stage 3
  double s1 = runtime::kSlipMax;  // upper slip bound; kappa'50 is kappa'(s1)
  // Per-curve NRMSE above which a curve is reported as one the model cannot follow.
  double poor_fit_nrmse = 0.02;
  // The per-curve fits' options; fit.solver (the stopping rules, max_iterations) also
  // rules each Levenberg-Marquardt run of the joint method.
  fit::CurveFitOptions fit;
  // Start values of single curves by label, over fit.user_start (calibrate --start 'L:b0=8').
  std::map<std::string, std::array<std::optional<double>, runtime::kParamCount>> curve_start;
  std::function<void(const std::string&)> progress;  // one line per step; may be empty
  // Called as each phase of the method ends, with its name ("stage 1", "joint family",
  // ...; calibrate --timings times them); may be empty.
  std::function<void(const std::string&)> phase_done;
  io::Provenance provenance;  // the command line the report and the figures' CSVs name
};

struct CurveResult {
  std::string label;
  unsigned first_line = 0;
  fit::CurveFitSummary fit;
  // The same curve with one exponential (c1 = b1 = 0): three identifiable parameters
  // that vary smoothly over soils, for the joint fit's start and as a second opinion
  // on crossings (a two-exponential fit can bend at the ends of the data).
  fit::CurveFitSummary one_exponential;
  // What the crossing check compares: the fit, or with the paper's model the linear
  // model's fit where that lowers AICc by kNoPreferenceAicc (the curve falls again); a
  // misfit's residuals are no noise level, and its ends no evidence of a crossing.
  fit::CurveFitSummary shape;
  // With the paper's model where `shape` is the linear model's fit: that model with one
  // exponential, the crossing check's second opinion on such a curve (a five-parameter
  // fit can overshoot in a gap of the data, at a steep start).
  fit::CurveFitSummary shape_one_exponential;
  double kappa_at_s1 = 0.0;      // kappa'(s1; q) of the fitted curve
  // The mean of the fitted curve over the slips every curve has data at (up to s1): the
  // order of the curves, which it gives where their kappa'50 tie (a common plateau).
  double level = 0.0;
  // What stage 2 regresses on: kappa_at_s1 where it orders the curves by more than their
  // noise, else level (CalibrationResult::stage2_on_level).
  double stage2_x = 0.0;
  // The parameters stage 2 regresses: the fit, or the one-exponential fit where the
  // second exponential does not lower AICc by kNoPreferenceAicc (the data do not
  // support it), so that c0, b0 is the main term on every curve.
  fit::Params stage1{};
  bool second_term_dropped = false;
  double family_index = 0.0; // k at which the curve sits among the n stage-3 curves
  double family_nrmse = 0.0; // eq. (20) of the family's curve q(family_index) on the points
  bool poor_fit = false;     // NRMSE above CalibrationOptions::poor_fit_nrmse
};

// Result of the whole-family check (Theorem 1 and look-up monotonicity).
struct FamilyCheck {
  std::array<double, runtime::kParamCount> min_param{};  // min over k in [1, n] of each q_i(k)
  double min_slope_term = 0.0;        // min over k of c0 b0 + c1 b1 (> 0: terms not both zero)
  double min_kappa_at_s1 = 0.0;           // min over k of kappa'(s1; q(k))
  double min_dkappa_dk = 0.0;         // min of d kappa'/dk over the checked (s, k) grid
  double monotone_from_slip = 0.0;    // where the family's spread first reaches the look-up's threshold
};

// The acceptance test of a family, strict (no margins) and independent of how it was
// made: the conditions of a valid family (runtime::visit_family_conditions) with q_i
// exact, the others on 20 indices per unit of k (481 for 25 curves) and d kappa'/dk > 0
// at 101 slips from monotone_from_slip to s1 where the family's spread reaches the
// look-up's threshold; the user's --bounds; and the runtime's own Family::make in
// double and in float. Empty when it passes, else the first condition it breaks;
// `check` gets the figures.
std::string check_family(const runtime::Calibration<double>& cal, const CalibrationOptions& o, FamilyCheck& check);

// One family the run tried, and why it was kept or not.
struct MethodAttempt {
  std::string method;   // e.g. "paper, unconstrained regressions", "joint from the paper's family"
  bool valid = false;   // passed every check
  double cost = 0.0;    // 1/2 sum of squared residuals of the family over all reference points
  std::string detail;   // the solver's summary, or the condition the family breaks
};

// How well a final family follows every reference point (each curve at its index), as
// the information criteria read it; residuals r_j = kappa'_j - kappa'(s_j; q(k_curve)),
// weighted by the points' weights w_j (curves_csv.hpp; 1 without a weight column):
//
//   RSS  = sum w_j r_j^2 (floored at sum w_j (1e-9 range)^2: residuals below the
//          rounding of the data are no evidence for either model)
//   AIC  = n ln(RSS/n) + 2k,   AICc = AIC + 2k(k+1)/(n-k-1),   BIC = n ln(RSS/n) + k ln n
//
// with n the points and k the free subparameters: 3 per row of q(k) that is not held
// at 0 (the paper's d row, an all-zero parameter), plus the m - 2 fitted curve indices
// of the joint method. The Gaussian likelihood's constant is left out; it is the same
// for every model of one data set.
struct ModelScore {
  runtime::CurveModel model = runtime::CurveModel::kTwoExponential;
  bool ok = false;            // the model's calibration gave a valid family
  std::string refusal;        // why not, when !ok
  int points = 0;             // n
  int parameters = 0;         // k
  double rss = 0.0;
  double nrmse = 0.0;         // sqrt(RSS / sum w) / (max kappa' - min kappa' over all points)
  double aic = 0.0, aicc = 0.0, bic = 0.0;
  fit::GoodnessOfFit goodness;  // of the family on all points, with p = parameters
  double max_abs_residual = 0.0;
  double mean_residual = 0.0;  // weighted mean: a model that misses the level has it far from 0
  // Durbin-Watson statistic of the weighted residuals sqrt(w) r in slip order within
  // each curve: sum (e_l - e_(l-1))^2 / sum e^2; about 2 for independent residuals, well
  // below 2 when the model misses a shape (neighbouring residuals share a sign).
  double durbin_watson = 0.0;
  int runs = 0;               // runs of one sign of r along each curve, summed
  double expected_runs = 0.0; // their expectation for independent signs, 1 + 2 n+ n- / n per curve
};

// The choice of --model auto: every model through the whole method, the one of least
// AICc kept, except that a difference below kNoPreferenceAicc goes to the simpler
// model (fewer parameters), the usual reading (Burnham and Anderson): below 2 no
// preference, above 10 decisive.
inline constexpr double kNoPreferenceAicc = 2.0;
inline constexpr double kDecisiveAicc = 10.0;
struct ModelSelection {
  std::vector<ModelScore> candidates;  // in the order tried: simpler first
  runtime::CurveModel chosen = runtime::CurveModel::kTwoExponential;
  double delta_aicc = 0.0;             // AICc of the other valid model minus the chosen one's
  std::string reason;                  // in words
};

struct CalibrationResult {
  bool ok = false;          // a valid family was found (calibration holds it)
  std::string refusal;      // why not, in the user's terms, when !ok
  // The curves a refusal of the data names (a failed fit, a copy, a crossing pair) and
  // the slips where it found the fault, so that the figures mark them.
  std::vector<std::string> refused_curves;
  std::vector<double> refused_at_slips;
  std::vector<MethodAttempt> attempts;
  bool has_family = false;  // calibration holds a family (refused runs: the best one tried, if any)
  std::string input_file;
  std::string input_sha256;
  std::string input_name;  // file name without directories, as recorded in the header
  CalibrationOptions options;  // as asked
  // The method whose family is used: options.method, or kPaper when no joint family is
  // valid or better (a warning says which).
  Method method_used = Method::kJoint;
  std::vector<CurveResult> curves;                 // ascending level (= ascending kappa'50 where that orders them)
  // kappa'50 does not order the curves by more than their noise: stage 2 regresses on
  // each curve's level instead (stage2_reason says which neighbours tie).
  bool stage2_on_level = false;
  std::string stage2_reason;
  std::array<fit::QuadraticFit, runtime::kParamCount> stage2{};      // q_i as a quadratic of kappa'50
  std::vector<double> family_kappa_at_s1;              // stage-3 curves, k = 1..n
  std::vector<fit::Params> family_params;          // their q from the stage-2 quadratics
  std::array<fit::QuadraticFit, runtime::kParamCount> stage3{};      // q_i as a quadratic of k
  runtime::Calibration<double> calibration{};      // the 18 subparameters, n, s1
  runtime::Calibration<double> paper_calibration{};  // the three stages' result (= calibration for kPaper)
  fit::FamilyFitSummary joint;                     // the direct fit, for kJoint
  // Covariance of the final family's subparameters (and fitted curve indices, in the
  // order of `curves`), for kJoint: from the Jacobian at the optimum over every point,
  // on the tangent space of the family's conditions that bind there (constrained, and
  // which in binding). For kPaper none, with the reason.
  fit::SubparameterCovariance subparameter_covariance;
  // The conditions the family was required to meet, with the margins set from the
  // curves (a refit under the same conditions, e.g. on replicates, uses them).
  fit::FamilyConditions conditions;
  double kappa_at_s1_first = 0.0;                      // kappa'(s1; q(1)) of the final family
  double kappa_at_s1_last = 0.0;                       // kappa'(s1; q(n))
  FamilyCheck check;
  std::vector<std::string> warnings;
  bool has_model_selection = false;  // made by calibrate_auto_model
  ModelSelection model_selection;
};

// Runs the stages and the checks. A run that cannot give a valid family returns with
// ok == false and the reason in `refusal` (naming file, line and curves where the data
// is at fault); std::invalid_argument for options out of range.
CalibrationResult calibrate(const CurveSet& set, const CalibrationOptions& options = {});

// The scores of ModelScore for a result that has a family (r.has_family).
ModelScore score_model(const CurveSet& set, const CalibrationResult& r);

// --model auto: calibrate() with each curve model (options.model is ignored), scored by
// score_model, and the result of the chosen one with has_model_selection set; progress
// lines are prefixed with the model's name. When neither model gives a valid family the
// simpler model's (refused) result is returned.
CalibrationResult calibrate_auto_model(const CurveSet& set, const CalibrationOptions& options = {});

}  // namespace traction::calib
