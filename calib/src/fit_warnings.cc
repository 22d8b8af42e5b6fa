#include "fit_warnings.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <vector>

#include "traction/calib/delta_method.hpp"
#include "traction/fit/field_fit.hpp"

namespace traction::calib::detail {

namespace {

// The parameters whose correlation with q_i exceeds kHighCorrelation, as a clause that
// says why q_i is undetermined and what to do (empty: none). A high correlation alone
// is not said: where both standard errors are small the curve still determines both.
std::string correlated_with(const fit::CurveFitSummary& f, int i) {
  std::string pairs;
  for (int j = 0; j < runtime::kParamCount; ++j) {
    const double rho = f.correlation[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
    if (j == i || !f.std_error[static_cast<std::size_t>(j)] || !(std::fabs(rho) > kHighCorrelation)) continue;
    pairs += fmt::format("{}{} (r = {:.4f})", pairs.empty() ? "" : ", ", runtime::kParamNames[j], rho);
  }
  if (pairs.empty()) return pairs;
  return fmt::format(": it is correlated with {} beyond |r| = {}, the points hardly tell them apart, so fix one "
                     "(--fix) or add points where they differ",
                     pairs, kHighCorrelation);
}

// What is wrong with one stage-1 fit, as clauses of one warning (empty: nothing).
std::vector<std::string> curve_problems(const fit::CurveFitSummary& f) {
  std::vector<std::string> out;
  if (!f.covariance_available) {
    out.push_back(fmt::format("it has no standard errors ({})", f.covariance_message));
  } else {
    for (int i = 0; i < runtime::kParamCount; ++i) {
      const auto& se = f.std_error[static_cast<std::size_t>(i)];
      const auto& ci = f.ci95[static_cast<std::size_t>(i)];
      if (!se) continue;
      const double v = f.params[i];
      const std::string figure = fmt::format("{} = {:.4g} +- {:.3g} ({:.0f} %)", runtime::kParamNames[i], v, *se,
                                             std::fabs(v) > 0.0 ? 100.0 * *se / std::fabs(v) : INFINITY);
      const bool term = i == runtime::kC0 || i == runtime::kC1 || i == runtime::kD;
      if (term && ci && (*ci)[0] <= 0.0 && (*ci)[1] >= 0.0) {
        out.push_back(fmt::format("its term {} is not significant (95 % interval [{:.3g}, {:.3g}] contains 0): the "
                                  "points do not support it{}",
                                  figure, (*ci)[0], (*ci)[1], correlated_with(f, i)));
      } else if (*se > kDegenerateRelativeError * std::fabs(v)) {
        out.push_back(figure + " is not determined by the points" + correlated_with(f, i));
      }
    }
  }
  if (!(f.params.a0 <= fit::kMaxTractionRatio)) {
    out.push_back(fmt::format("a0 = {:.4g} is no traction ratio (above {}): the curve's limit is an extrapolation "
                              "the points do not hold",
                              f.params.a0, fit::kMaxTractionRatio));
  }
  return out;
}

}  // namespace

void add_fit_warnings(CalibrationResult& r) {
  for (const CurveResult& c : r.curves) {
    const std::vector<std::string> problems = curve_problems(c.fit);
    if (problems.empty()) continue;
    std::string text = fmt::format("curve '{}' (line {}): the fit is degenerate: ", c.label, c.first_line);
    for (std::size_t i = 0; i < problems.size(); ++i) text += (i ? "; " : "") + problems[i];
    r.warnings.push_back(text);
  }
  if (r.method_used == Method::kJoint && r.joint.termination == fit::Termination::kNoConvergence) {
    r.warnings.push_back(fmt::format("the joint fit stopped at the iteration limit ({} iterations, cost {:.6g}): "
                                     "the family is the last iterate, not an optimum (raise --max-iterations)",
                                     r.joint.iterations, r.joint.final_cost));
  }
}

void add_covariance_warnings(CalibrationResult& r) {
  const fit::SubparameterCovariance& c = r.subparameter_covariance;
  if (!c.available) return;
  if (std::string why = weak_hold_caveat(c.constrained, c.held_se); !why.empty())
    r.warnings.push_back("set-point standard errors (setpoint --calibration) may understate: " + why);
}

}  // namespace traction::calib::detail
