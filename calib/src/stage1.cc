#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <optional>

#include "traction/fit/thread_pool.hpp"

namespace traction::calib::detail {

namespace {

// kappa'50 values closer than this fraction of their size are one value to the
// regressions on kappa'50.
constexpr double kSameKappaAtS1Fraction = 1e-6;

// kappa' at the largest measured slip: orders the curves before they are fitted.
double last_value(const ReferenceCurve& c) { return c.kappa_prime.back(); }

// AICc of one curve's fit with k free parameters (the sum of squares floored at the
// data's rounding, as in score_model); infinite when the points cannot pay for k.
double curve_aicc(const ReferenceCurve& d, const fit::Params& q, int k) {
  double rss = 0.0, sum_w = 0.0;
  const auto [lo, hi] = std::minmax_element(d.kappa_prime.begin(), d.kappa_prime.end());
  for (std::size_t l = 0; l < d.slip.size(); ++l) {
    const double w = point_weight(d, l), e = d.kappa_prime[l] - runtime::kappa_prime(q, d.slip[l]);
    rss += w * e * e;
    sum_w += w;
  }
  const double floor = kRoundingFraction * (*hi - *lo);
  rss = std::max(rss, sum_w * floor * floor);
  const double n = static_cast<double>(d.slip.size());
  if (!(rss > 0.0) || n - k - 1.0 <= 0.0) return std::numeric_limits<double>::infinity();
  return n * std::log(rss / n) + 2.0 * k + 2.0 * k * (k + 1.0) / (n - k - 1.0);
}

// The parameters a fit of `model` estimates: those the user did not fix.
int free_parameters(const CalibrationOptions& o, runtime::CurveModel model) {
  int k = 0;
  for (int i = 0; i < runtime::kParamCount; ++i) k += runtime::model_fits(model, i) && !o.fit.fixed[i];
  return k;
}

// The fit order: by kappa' at the largest measured slip, so that each fit starts from
// its nearest neighbour's parameters.
std::vector<std::size_t> fit_order(const CurveSet& set) {
  std::vector<std::size_t> order(set.curves.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return last_value(set.curves[a]) < last_value(set.curves[b]);
  });
  return order;
}

// The options of the curve at position `pos` of the fit order, but the continuity start.
fit::CurveFitOptions options_at(const CurveSet& set, const CalibrationOptions& o, const std::vector<std::size_t>& order,
                                std::size_t pos) {
  const ReferenceCurve& c = set.curves[order[pos]];
  fit::CurveFitOptions fo = o.fit;
  fo.model = o.model;
  fo.seed = o.fit.seed + static_cast<std::uint64_t>(pos);  // its own draws per curve, in fit order
  if (const auto own = o.curve_start.find(c.label); own != o.curve_start.end())
    for (int i = 0; i < fit::CurveFitOptions::kP; ++i) fo.user_start[i] = own->second[i] ? own->second[i] : fo.user_start[i];
  return fo;
}

// The fits that need no neighbour's, by fit position.
struct IndependentFits {
  std::vector<fit::CurveFitSummary> one_exponential;
  std::vector<fit::CurveFitSummary> linear;  // empty fits unless the model is the paper's
  std::vector<fit::CurveFitSummary> linear_one_exponential;  // its second opinion, likewise
};

// All at once: one exponential, and with the paper's model the linear model's fit, the
// crossing check's shape where the curve falls again (a fit that cannot follow it has
// residuals that are no noise level, and ends that are no evidence).
IndependentFits independent_fits(const CurveSet& set, const CalibrationOptions& o,
                                 const std::vector<std::size_t>& order, bool linear_shape) {
  IndependentFits f{std::vector<fit::CurveFitSummary>(order.size()), std::vector<fit::CurveFitSummary>(order.size()),
                    std::vector<fit::CurveFitSummary>(order.size())};
  fit::run_indexed(o.fit.pool, order.size(), [&](std::size_t pos) {
    const ReferenceCurve& c = set.curves[order[pos]];
    fit::CurveFitOptions one = options_at(set, o, order, pos);
    one.fixed[runtime::kC1] = 0.0;
    one.fixed[runtime::kB1] = 0.0;
    f.one_exponential[pos] = fit::fit_curve(c.slip, c.kappa_prime, c.weight, one);
    if (linear_shape) {
      fit::CurveFitOptions lin = options_at(set, o, order, pos);
      lin.model = runtime::CurveModel::kTwoExponentialLinear;
      f.linear[pos] = fit::fit_curve(c.slip, c.kappa_prime, c.weight, lin);
      lin.fixed[runtime::kC1] = 0.0;
      lin.fixed[runtime::kB1] = 0.0;
      f.linear_one_exponential[pos] = fit::fit_curve(c.slip, c.kappa_prime, c.weight, lin);
    }
  });
  return f;
}

// The warnings about one curve's own fit: stopped at the iteration limit, poor, or
// extrapolated to s1.
void warn_about_fit(const ReferenceCurve& c, const CurveResult& cr, const CalibrationOptions& o, CalibrationResult& r) {
  // Still improving at the iteration limit, after every start of the search: the
  // parameters creep along a flat valley (a vanishing or straight-line term) where the
  // curve no longer changes. The fit is kept; the family is fitted to the points.
  if (cr.fit.termination == fit::Termination::kNoConvergence) {
    r.warnings.push_back(fmt::format("curve '{}' (line {}): the fit stopped at the iteration limit ({}), "
                                     "at NRMSE {:.4f} %; its parameters along a flat direction are uncertain",
                                     c.label, c.first_line, cr.fit.message, 100.0 * cr.fit.nrmse));
  }
  if (cr.poor_fit) {
    r.warnings.push_back(fmt::format(
        "curve '{}' (line {}): the two-exponential model follows it only to NRMSE {:.2f} % "
        "(a curve that falls again at high slip needs --model two_exponential_linear)",
        c.label, c.first_line, 100.0 * cr.fit.nrmse));
  }
  if (c.slip.back() < o.s1) {
    r.warnings.push_back(fmt::format("curve '{}' (line {}) ends at slip {}: its kappa'({}) is "
                                     "extrapolated by the fitted model",
                                     c.label, c.first_line, c.slip.back(), o.s1));
  }
}

// What stage 2 and the crossing check take from the curve's fits: the second exponential
// only where the data support it (otherwise its split from the first is arbitrary and
// jumps from curve to curve), and the linear model's shape where it is clearly better.
void choose_stage1_and_shape(const ReferenceCurve& c, const CalibrationOptions& o, fit::CurveFitSummary& linear,
                             fit::CurveFitSummary& linear_one_exponential, bool linear_shape, CurveResult& cr) {
  cr.stage1 = cr.fit.params;
  const bool user_fixed_second = o.fit.fixed[runtime::kC1] || o.fit.fixed[runtime::kB1];
  const int k = free_parameters(o, o.model);
  if (!user_fixed_second && cr.one_exponential.usable() && cr.fit.params.c1 > 0.0 && cr.fit.params.b1 > 0.0) {
    if (curve_aicc(c, cr.one_exponential.params, k - 2) <= curve_aicc(c, cr.fit.params, k) + kNoPreferenceAicc) {
      cr.stage1 = cr.one_exponential.params;
      cr.second_term_dropped = true;
    }
  }
  cr.shape = cr.fit;
  if (linear_shape && linear.usable() &&
      curve_aicc(c, linear.params, free_parameters(o, runtime::CurveModel::kTwoExponentialLinear)) + kNoPreferenceAicc <
          curve_aicc(c, cr.fit.params, k)) {
    cr.shape = std::move(linear);
    cr.shape_one_exponential = std::move(linear_one_exponential);
  }
}

// The level of each curve: its fit's mean over the slips where every curve has data
// (the whole [0, s1] when they share none).
void set_levels(const CurveSet& set, const CalibrationOptions& o, CalibrationResult& r) {
  double s_lo = 0.0, s_hi = o.s1;
  for (const ReferenceCurve& c : set.curves) s_lo = std::max(s_lo, c.slip.front()), s_hi = std::min(s_hi, c.slip.back());
  if (!(s_hi > s_lo)) s_lo = 0.0, s_hi = o.s1;
  for (CurveResult& c : r.curves) {
    double sum = 0.0;
    for (int g = 0; g <= kGrid; ++g) sum += runtime::kappa_prime(c.fit.params, s_lo + (s_hi - s_lo) * g / kGrid);
    c.level = sum / (kGrid + 1);
  }
}

}  // namespace

void fit_stage1(const CurveSet& set, const CalibrationOptions& o, CalibrationResult& r) {
  const std::vector<std::size_t> order = fit_order(set);
  const bool linear_shape = o.model == runtime::CurveModel::kTwoExponential;
  IndependentFits independent = independent_fits(set, o, order, linear_shape);
  std::optional<fit::Params> previous;
  for (std::size_t pos = 0; pos < order.size(); ++pos) {
    const ReferenceCurve& c = set.curves[order[pos]];
    fit::CurveFitOptions fo = options_at(set, o, order, pos);
    fo.start = previous;
    CurveResult cr;
    cr.label = c.label;
    cr.first_line = c.first_line;
    cr.fit = fit::fit_curve(c.slip, c.kappa_prime, c.weight, fo);
    if (!cr.fit.usable()) {
      throw Refusal(fmt::format("{}:{}: the fit of curve '{}' failed ({}: {})", set.file, c.first_line, c.label,
                                fit::to_string(cr.fit.termination), cr.fit.message));
    }
    cr.kappa_at_s1 = runtime::kappa_prime(cr.fit.params, o.s1);
    cr.poor_fit = cr.fit.nrmse > o.poor_fit_nrmse;
    warn_about_fit(c, cr, o, r);
    cr.one_exponential = std::move(independent.one_exponential[pos]);
    choose_stage1_and_shape(c, o, independent.linear[pos], independent.linear_one_exponential[pos], linear_shape, cr);
    previous = cr.fit.params;
    if (o.progress) {
      o.progress(fmt::format("stage 1 [{}/{}] {:<12} NRMSE {:.3f} %  kappa'50 {:.4f}  ({} LM iterations{})",
                             pos + 1, set.curves.size(), c.label, 100.0 * cr.fit.nrmse, cr.kappa_at_s1,
                             cr.fit.iterations, cr.second_term_dropped ? "; one exponential for stage 2" : ""));
    }
    r.curves.push_back(std::move(cr));
  }
  set_levels(set, o, r);
  std::stable_sort(r.curves.begin(), r.curves.end(),
                   [](const CurveResult& a, const CurveResult& b) { return a.level < b.level; });
}

// kappa'50 is the paper's index wherever it orders the curves (in level order); where
// two of them tie or are reversed, stage 2 regresses on the levels, and the result says
// why. (An order inside the noise still orders: the family's kappa'(s1) then rises with k
// as the paper builds it.)
void choose_stage2_x(const CalibrationOptions& o, CalibrationResult& r) {
  r.stage2_on_level = false;
  r.stage2_reason.clear();
  for (std::size_t j = 1; j < r.curves.size() && !r.stage2_on_level; ++j) {
    const CurveResult& a = r.curves[j - 1];
    const CurveResult& b = r.curves[j];
    if (b.kappa_at_s1 - a.kappa_at_s1 <= kSameKappaAtS1Fraction * std::max(std::fabs(a.kappa_at_s1), std::fabs(b.kappa_at_s1))) {
      r.stage2_on_level = true;
      r.stage2_reason = fmt::format(
          "kappa'({}) does not order curves '{}' and '{}' ({:.6f} and {:.6f}; their noise there is {:.2g}), which "
          "their levels do (mean kappa' {:.4f} and {:.4f}): stage 2 regresses on the levels instead of kappa'50",
          o.s1, a.label, b.label, a.kappa_at_s1, b.kappa_at_s1, noise_between(a.fit, b.fit, o.s1), a.level, b.level);
    }
  }
  for (CurveResult& c : r.curves) c.stage2_x = r.stage2_on_level ? c.level : c.kappa_at_s1;
  if (r.stage2_on_level) r.warnings.push_back(r.stage2_reason);
}

}  // namespace traction::calib::detail
