#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "traction/runtime/family.hpp"
#include "traction/runtime/status.hpp"

namespace traction::calib::detail {

namespace {

// q_i(k) >= this fraction of the parameter's largest value on the curves: far above the
// float rounding of b_i0 + b_i1 k + b_i2 k^2 (Family<float>::make checks q >= 0 too).
constexpr double kParamMargin = 1e-4;

// Margins of the conditions as a fraction of their typical size (conditions_for).
constexpr double kConditionMargin = 0.01;
// The monotonicity margin's floor in units of float's rounding of d kappa'/dk.
constexpr double kFloatResolution = 32.0;

}  // namespace

fit::FamilyConditions conditions_for(const CalibrationResult& r, const CalibrationOptions& o) {
  fit::FamilyConditions c;
  c.n = o.n_curves;
  c.s1 = o.s1;
  const fit::Params lo = r.curves.front().fit.params, hi = r.curves.back().fit.params;
  auto spread = [lo, hi](double s) { return runtime::kappa_prime(hi, s) - runtime::kappa_prime(lo, s); };
  // Curves that share a plateau have (almost) no spread at s1: the floor of the margin
  // is then taken from the spread where they are apart.
  double peak = 0.0;
  for (int g = 0; g <= kGrid; ++g) peak = std::max(peak, spread(o.s1 * g / kGrid));
  const double full = std::max(spread(o.s1), 1e-3 * peak);
  // From s = 0: the acceptance check starts where the family's own spread reaches the
  // look-up's threshold, which a family can move down to zero slip.
  c.slip_from = 0.0;
  const double n = o.n_curves;
  // Where the look-up answers (the curves' spread at or above its threshold; with a
  // common plateau, everywhere), never below what float resolves: Family<float>::make
  // computes d kappa'/dk with an error of about FLT_EPSILON times the curves' level
  // (7e-8 at kappa' ~ 0.8), and a margin scaled by a vanishing spread lets the family
  // fold there between the grid points of the checks.
  double level = 0.0;
  for (const CurveResult& cr : r.curves)
    for (int g = 0; g <= kGrid; ++g) level = std::max(level, runtime::kappa_prime(cr.fit.params, o.s1 * g / kGrid));
  const double float_floor = kFloatResolution * std::numeric_limits<float>::epsilon() * level;
  const double threshold = runtime::kDefaultMinSpreadFraction * spread(o.s1);
  c.min_dkappa_dk = [spread, full, n, float_floor, threshold](double s) {
    const double m = kConditionMargin * std::max(spread(s), 1e-3 * full) / (n - 1.0);
    return spread(s) >= threshold ? std::max(m, float_floor) : m;
  };
  c.min_slope_term = std::numeric_limits<double>::infinity();
  c.min_kappa_at_s1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < runtime::kParamCount; ++i) {
    double scale = 0.0, v = 0.0;
    for (const CurveResult& cr : r.curves) scale = std::max(scale, std::fabs(cr.fit.params[i]));
    c.fixed_row[i] = constant_row(r, i, v);
    c.min_param[i] = o.fit.lower[i] + kParamMargin * scale;
    c.max_param[i] = std::isfinite(o.fit.upper[i]) ? o.fit.upper[i] : 2.0 * scale + 1.0;
  }
  for (const CurveResult& cr : r.curves) {
    const fit::Params& q = cr.fit.params;
    c.min_slope_term = std::min(c.min_slope_term, kConditionMargin * runtime::slope_term(q));
    c.min_kappa_at_s1 = std::min(c.min_kappa_at_s1, kConditionMargin * cr.kappa_at_s1);
  }
  return c;
}

double family_cost(const CurveSet& set, const CalibrationResult& r, const runtime::Calibration<double>& cal,
                   const std::vector<double>& index) {
  double cost = 0.0;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const ReferenceCurve& d = set.curve(r.curves[j].label);
    const fit::Params q = cal.params_at(index[j]);
    for (std::size_t l = 0; l < d.slip.size(); ++l) {
      const double e = d.kappa_prime[l] - runtime::kappa_prime(q, d.slip[l]);
      cost += 0.5 * point_weight(d, l) * e * e;
    }
  }
  return cost;
}

std::string worst_followed(const CurveSet& set, const CalibrationResult& r, const CalibrationOptions& o,
                           const CandidateFamily& f, double margin) {
  double worst_excess = 0.0;
  std::string out;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const CurveResult& c = r.curves[j];
    const ReferenceCurve& d = set.curve(c.label);
    const double family = fit::curve_nrmse(f.cal.params_at(f.index[j]), d.slip, d.kappa_prime, d.weight);
    const double allowed = kFollowFactor * c.fit.nrmse + margin;
    const double excess = std::isfinite(family) ? family - allowed : std::numeric_limits<double>::infinity();
    if (!(excess > worst_excess)) continue;
    worst_excess = excess;
    const bool paper = f.method.rfind("paper", 0) == 0;
    const std::string remedy =
        paper ? o.method == Method::kPaper
                    ? "the paper's regressions do not follow these curves; --method joint fits the family to the points"
                    : "the paper's regressions do not follow these curves"
        : o.model == runtime::CurveModel::kTwoExponential
            ? "try --model two_exponential_linear (or --model auto), or check this curve against its neighbours"
            : "check this curve against its neighbours, or calibrate the soils it does not fit separately";
    out = fmt::format("curve '{}' (line {}): the family's curve at k = {:.3f} has NRMSE {:.2f} % on its points "
                      "against {:.2f} % of the curve's own fit ({} x that + {} pp = {:.2f} %); {}",
                      c.label, c.first_line, f.index[j], 100.0 * family, 100.0 * c.fit.nrmse, kFollowFactor,
                      100.0 * margin, 100.0 * allowed, remedy);
  }
  return out;
}

bool attempt(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o, CandidateFamily& f, std::string detail) {
  std::string failure = f.index.size() == r.curves.size() ? check_family(f.cal, o, f.check)
                                                           : std::string("no curve indices (the solver did not start)");
  if (failure.empty()) {
    const std::string far = worst_followed(set, r, o, f, kFollowMargin);
    if (!far.empty()) failure = "the family does not follow " + far;
  }
  f.valid = failure.empty();
  f.failure = f.valid ? "" : detail.empty() ? failure : detail + "; " + failure;
  if (!f.valid && f.index.size() != r.curves.size()) {
    r.attempts.push_back({f.method, false, std::numeric_limits<double>::infinity(), f.failure});
    return false;
  }
  f.cost = family_cost(set, r, f.cal, f.index);
  r.attempts.push_back({f.method, f.valid, f.cost, f.valid ? detail : f.failure});
  if (o.progress) {
    o.progress(fmt::format("{}: {} (cost {:.6g})", f.method, f.valid ? "valid" : "refused: " + failure, f.cost));
  }
  return f.valid;
}

}  // namespace traction::calib::detail

namespace traction::calib {

namespace {

// Keeps the first condition a family breaks.
void keep_first(std::string& failure, std::string why) {
  if (failure.empty()) failure = std::move(why);
}

// Records one condition's value in `ch`; why it fails, empty when it holds (condition 1
// on q_i is judged on the minima, in check_parameters).
std::string record_condition(const runtime::ConditionValue<double>& c, FamilyCheck& ch) {
  using C = runtime::FamilyCondition;
  switch (c.condition) {
    case C::kParam: ch.min_param[c.param] = std::min(ch.min_param[c.param], c.value); return {};
    case C::kSpread:
      if (c.holds()) return {};
      return fmt::format("the family's best curve is not above its worst at s1 (spread {:.6g}): the family "
                         "is not ordered", c.value);
    case C::kSlopeTerm:
      ch.min_slope_term = std::min(ch.min_slope_term, c.value);
      if (c.holds()) return {};
      return fmt::format("the family breaks Theorem 1, condition 2: both exponential terms vanish at k = {:.3f} "
                         "(kappa' would not be strictly concave, and the optimum not unique)", c.k);
    case C::kKappaAtS1:
      ch.min_kappa_at_s1 = std::min(ch.min_kappa_at_s1, c.value);
      if (c.holds()) return {};
      return fmt::format("the family breaks Theorem 1, condition 3: kappa'(s1) = {:.6g} <= 0 at k = {:.3f}", c.value,
                         c.k);
    case C::kMonotone:
      ch.min_dkappa_dk = std::min(ch.min_dkappa_dk, c.value);
      if (c.holds()) return {};
      return fmt::format("kappa'(s; q(k)) does not increase with k at s = {:.4f}, k = {:.3f} (d kappa'/dk = "
                         "{:.3g}): the look-up from one operating point would be ambiguous", c.s, c.k, c.value);
  }
  return {};
}

// The conditions of a valid family (runtime::visit_family_conditions) on the grid the
// constrained fits hold them on too (fit::acceptance_grid: 481 indices for 25 curves,
// 101 slips from where the family's spread reaches the look-up's threshold), their
// minima in `ch`; the first that fails after condition 1, in the visit's order, in
// `first`. False when the family's n or s1 leave nothing to visit. It is run once per
// family, offline.
bool visit_conditions(const runtime::Calibration<double>& cal, FamilyCheck& ch, std::string& first) {
  const runtime::ConditionGrid<double> grid = fit::acceptance_grid(cal, &ch.monotone_from_slip);
  for (double& m : ch.min_param) m = std::numeric_limits<double>::infinity();
  ch.min_slope_term = std::numeric_limits<double>::infinity();
  ch.min_kappa_at_s1 = std::numeric_limits<double>::infinity();
  ch.min_dkappa_dk = std::numeric_limits<double>::infinity();
  bool visited = false;
  runtime::visit_family_conditions<runtime::kAllTerms>(
      cal, grid, runtime::NoMargins<double>{}, [&](const runtime::ConditionValue<double>& c) {
        visited = true;
        std::string why = record_condition(c, ch);
        if (first.empty()) first = std::move(why);
        return true;
      });
  return visited;
}

// Condition 1 (q >= 0) on each parameter's minimum, and the bounds a user set.
void check_parameters(const runtime::Calibration<double>& cal, const CalibrationOptions& o, const FamilyCheck& ch,
                      std::string& failure) {
  const double n = static_cast<double>(cal.n);
  for (int i = 0; i < runtime::kParamCount; ++i) {
    if (!(ch.min_param[i] >= 0.0)) {
      keep_first(failure, fmt::format("the family breaks Theorem 1, condition 1 (q >= 0): {}(k) reaches {:.6g} on k "
                                      "in [1, {}]", runtime::kParamNames[i], ch.min_param[i], cal.n));
    }
    // Bounds a user set (--bounds) hold for the family's parameters too. The default
    // upper bounds only keep the curve fits off their valleys (curve_fit.hpp); the
    // constrained fits keep the family's nodes within them, and a quadratic may pass
    // beyond between nodes without harm, so they are no condition of the family.
    const fit::CurveFitOptions defaults;
    const bool set_by_user = o.fit.lower[i] != defaults.lower[i] || o.fit.upper[i] != defaults.upper[i];
    if (!set_by_user || !runtime::model_fits(o.model, i)) continue;
    const double negated[runtime::kSubparamsPerParam] = {-cal.sub[i][0], -cal.sub[i][1], -cal.sub[i][2]};
    const double max_param = -runtime::quadratic_min(negated, 1.0, n);
    if (ch.min_param[i] < o.fit.lower[i] || max_param > o.fit.upper[i]) {
      keep_first(failure, fmt::format("{}(k) runs over [{:.6g}, {:.6g}] on k in [1, {}], beyond its bounds [{:.6g}, "
                                      "{:.6g}]", runtime::kParamNames[i], ch.min_param[i], max_param, cal.n,
                                      o.fit.lower[i], o.fit.upper[i]));
    }
  }
}

// The runtime checks the family again when it is made, on its own grid and in its own
// arithmetic, in double and in float; a header it would refuse is never written.
void check_runtime_accepts(const runtime::Calibration<double>& cal, const runtime::Family<double>& family,
                           std::string& failure) {
  if (!family.ok()) {
    keep_first(failure, fmt::format("the runtime refuses this family: {} ({})",
                                    runtime::status_message(family.status()), runtime::status_name(family.status())));
  }
  const auto family_f = runtime::Family<float>::make(cal.cast<float>());
  if (!family_f.ok()) {
    keep_first(failure,
               fmt::format("the runtime refuses this family in float: {} ({})",
                           runtime::status_message(family_f.status()), runtime::status_name(family_f.status())));
  }
}

}  // namespace

std::string check_family(const runtime::Calibration<double>& cal, const CalibrationOptions& o, FamilyCheck& ch) {
  ch = FamilyCheck{};
  std::string failure;
  std::string first;  // the first condition after condition 1 that fails, in the visit's order
  const auto family = runtime::Family<double>::make(cal);
  if (!visit_conditions(cal, ch, first)) {
    keep_first(failure, fmt::format("the family has n = {} curves and s1 = {}: outside [2, {}] and (0, 1)", cal.n,
                                    cal.s1, runtime::kMaxCurves));
  }
  check_parameters(cal, o, ch, failure);
  if (!first.empty()) keep_first(failure, first);
  check_runtime_accepts(cal, family, failure);
  return failure;
}

}  // namespace traction::calib
