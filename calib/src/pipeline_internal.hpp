#pragma once
// Internal to calib/: what the pipeline's files share. The pipeline runs, in order,
// stage 1 (stage1.cc), the data checks (data_checks.cc), the paper's stages 2 and 3
// (regressions.cc), the candidate families of each method (family_methods.cc), each
// checked by the acceptance rule (family_check.cc), and picks one (pipeline.cc); with
// --model auto, model_selection.cc runs it once per model.

#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "traction/calib/pipeline.hpp"

namespace traction::calib::detail {

// The acceptance rule of every family: at each reference curve's index its NRMSE on the
// curve's points is at most kFollowFactor times the curve's own fit's plus kFollowMargin
// (docs/calibration.md, "Acceptance"): loose enough for the paper's regressions on the
// kind of curves the paper used (the shipped Brixius curves, the simulation's soils),
// far below the hundreds of percent of regressions across parameters that jump between
// curves; between kFollowWarnMargin and kFollowMargin the family is kept with a warning.
inline constexpr double kFollowFactor = 3.0;
inline constexpr double kFollowMargin = 0.10;
// Above kFollowFactor times the curve's fit plus this, an accepted family is flagged.
inline constexpr double kFollowWarnMargin = 0.01;

// Slip grid points on which the fitted curves are compared.
inline constexpr int kGrid = 200;

// Residuals this far below the range of the data are its rounding (the same level at
// which fit_curve calls two fits equally exact).
inline constexpr double kRoundingFraction = 1e-9;

// Why no valid family can follow the data; calibrate() turns it into the refusal.
class Refusal : public std::runtime_error {
 public:
  Refusal(const std::string& what, std::vector<std::string> named = {}, std::vector<double> at = {})
      : std::runtime_error(what), curves(std::move(named)), slips(std::move(at)) {}
  std::vector<std::string> curves;  // CalibrationResult::refused_curves
  std::vector<double> slips;        // CalibrationResult::refused_at_slips
};

// The weight of point l of a curve (curves_csv.hpp): 1 without a weight column.
inline double point_weight(const ReferenceCurve& d, std::size_t l) { return d.weight.empty() ? 1.0 : d.weight[l]; }

// A family made by one method (paper or joint), with its acceptance check.
struct CandidateFamily {
  runtime::Calibration<double> cal{};
  std::vector<double> index;  // per curve
  std::string method;
  bool valid = false;
  double cost = std::numeric_limits<double>::infinity();
  FamilyCheck check;
  std::string failure;          // why it is not valid, as its attempt records it
  fit::FamilyFitSummary joint;  // the Levenberg-Marquardt run, for joint families
  bool constrained = false;     // solved under the conditions (SLSQP)
};

// stage1.cc
void fit_stage1(const CurveSet& set, const CalibrationOptions& o, CalibrationResult& r);
void choose_stage2_x(const CalibrationOptions& o, CalibrationResult& r);

// data_checks.cc
// What two fitted curves cannot tell apart at slip s: kCrossingResiduals times the
// larger of their fit rmse and of the standard error of their difference (delta method,
// where the covariances exist).
double noise_between(const fit::CurveFitSummary& a, const fit::CurveFitSummary& b, double s);
// What the data must hold for any valid family to follow it, checked on the fitted
// curves over a slip grid: distinct curves, kappa'(s1) > 0, and curves that do not
// cross inside the look-up's slip range (beyond what their fit residuals explain).
void check_data(const CurveSet& set, const CalibrationOptions& o, CalibrationResult& r);
// A pair of curves that cross: each lies above the other somewhere by more than their
// noise explains.
struct CrossingPair {
  const CurveResult* a = nullptr;  // lower level
  const CurveResult* b = nullptr;
  double below = 0.0, below_s = 0.0, below_noise = 0.0;  // b below a by this much, at this slip
  double above = 0.0, above_s = 0.0, above_noise = 0.0;  // b above a
};
// Every pair of r's curves that crosses (check_data's rule), in the order of the pairs
// (r.curves[i] before r.curves[j] for i < j). Pairs whose difference is bounded below
// the noise on one side are skipped; with all_pairs every pair's profile is examined,
// the reference the tests hold the bound to.
std::vector<CrossingPair> find_crossings(const CurveSet& set, const CalibrationOptions& o, const CalibrationResult& r,
                                         bool all_pairs = false);

// regressions.cc
// Stages 2 and 3 of the paper: each parameter a quadratic of kappa'50 (or of the levels,
// choose_stage2_x), then of the curve index k over the n curves built between them.
void regress(CalibrationResult& r, const CalibrationOptions& o);
// Whether the user fixed parameter i (--fix): its row is (v, 0, 0), not estimated.
bool fixed_by_user(const CalibrationResult& r, int i);
// Whether parameter i is one constant row (v, 0, 0) of every family: fixed by the
// options (v its value), or zero on every curve (v = 0, the parameter at its bound).
bool constant_row(const CalibrationResult& r, int i, double& v);
void clean_constant_parameters(CalibrationResult& r);

// family_check.cc
// The conditions the estimation imposes, with margins taken from the fitted curves:
// d kappa'/dk at least 1 % of the mean slope spread(s)/(n - 1) of the fitted curves
// (floored at 1e-3 of the spread at s1) on [0, s1]; q_i(k) >= kParamMargin of the
// parameter's scale; c0 b0 + c1 b1 and kappa'(s1)
// at least 1 % of their smallest value over the curves.
fit::FamilyConditions conditions_for(const CalibrationResult& r, const CalibrationOptions& o);
// 1/2 sum of weighted squared residuals of the family over every reference point, each
// curve at its index: what the joint method minimises, and how the methods are compared.
double family_cost(const CurveSet& set, const CalibrationResult& r, const runtime::Calibration<double>& cal,
                   const std::vector<double>& index);
// The reference curve the family follows worst beyond kFollowFactor times the curve's
// own fit plus `margin` (NRMSE, eq. 20, each curve at its index): its figures and what
// to try instead; empty when every curve is within.
std::string worst_followed(const CurveSet& set, const CalibrationResult& r, const CalibrationOptions& o,
                           const CandidateFamily& f, double margin);
// Checks a family, records the attempt and returns whether it is valid.
bool attempt(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o, CandidateFamily& f, std::string detail);

// family_methods.cc
// The paper's family: the unconstrained regressions when they meet every condition,
// else stage 3 again as constrained least squares.
CandidateFamily paper_family(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o,
                             const fit::FamilyConditions& conditions);
// The joint method from several starts, each by Levenberg-Marquardt and, where that
// breaks a condition, under the conditions; the valid family of least cost.
CandidateFamily joint_family(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o,
                             const fit::FamilyConditions& conditions, const CandidateFamily& paper);
// The figures of the final family: its kappa'50 range and each curve's family NRMSE.
void finish_family(const CurveSet& set, CalibrationResult& r, const CandidateFamily& f);
// The covariance of the chosen family's subparameters: the joint fit's at its optimum,
// over every point (not the bins: the residual variance is that of the data). A family
// solved under the conditions has it on the tangent space of the conditions that bind
// there (fit::family_covariance says which do).
fit::SubparameterCovariance subparameter_covariance(const CurveSet& set, const CalibrationResult& r,
                                                    const fit::FamilyConditions& conditions, const CandidateFamily& f);

}  // namespace traction::calib::detail
