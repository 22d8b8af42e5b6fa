#include "traction/calib/pipeline.hpp"
#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

namespace traction::calib {

using namespace detail;

ModelScore score_model(const CurveSet& set, const CalibrationResult& r) {
  ModelScore m;
  m.model = r.options.model;
  m.ok = r.ok;
  m.refusal = r.refusal;
  if (!r.has_family) return m;
  double rss = 0.0, sum_w = 0.0, sum_wr = 0.0, dw_num = 0.0;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const CurveResult& c : r.curves) {
    const ReferenceCurve& d = set.curve(c.label);
    const fit::Params q = r.calibration.params_at(c.family_index);
    int plus = 0, minus = 0, runs = 0, last_sign = 0;
    double previous = 0.0;
    for (std::size_t l = 0; l < d.slip.size(); ++l) {
      const double w = point_weight(d, l);
      const double e = d.kappa_prime[l] - runtime::kappa_prime(q, d.slip[l]);
      const double we = std::sqrt(w) * e;
      rss += w * e * e;
      sum_w += w;
      sum_wr += w * e;
      if (l > 0) dw_num += (we - previous) * (we - previous);
      previous = we;
      m.max_abs_residual = std::max(m.max_abs_residual, std::fabs(e));
      lo = std::min(lo, d.kappa_prime[l]), hi = std::max(hi, d.kappa_prime[l]);
      const int sign = e > 0.0 ? 1 : e < 0.0 ? -1 : 0;
      if (sign == 0) continue;  // an exact point belongs to no run
      (sign > 0 ? plus : minus) += 1;
      if (sign != last_sign) ++runs;
      last_sign = sign;
    }
    m.runs += runs;
    if (plus + minus > 0) m.expected_runs += 1.0 + 2.0 * plus * minus / static_cast<double>(plus + minus);
    m.points += static_cast<int>(d.slip.size());
  }
  const double range = hi - lo;
  m.nrmse = range > 0.0 ? std::sqrt(rss / sum_w) / range : std::numeric_limits<double>::infinity();
  m.durbin_watson = rss > 0.0 ? dw_num / rss : 0.0;
  m.mean_residual = sum_wr / sum_w;
  m.rss = std::max(rss, sum_w * (kRoundingFraction * range) * (kRoundingFraction * range));
  for (int i = 0; i < runtime::kParamCount; ++i) {
    const bool held = fixed_by_user(r, i) || std::all_of(std::begin(r.calibration.sub[i]),
                                                         std::end(r.calibration.sub[i]),
                                                         [](double b) { return b == 0.0; });
    m.parameters += held ? 0 : runtime::kSubparamsPerParam;
  }
  if (r.method_used == Method::kJoint) m.parameters += static_cast<int>(r.curves.size()) - 2;
  const double n = m.points, k = m.parameters;
  m.aic = n * std::log(m.rss / n) + 2.0 * k;
  m.aicc = n - k - 1.0 > 0.0 ? m.aic + 2.0 * k * (k + 1.0) / (n - k - 1.0) : std::numeric_limits<double>::infinity();
  m.bic = n * std::log(m.rss / n) + k * std::log(n);
  std::vector<double> y, w;
  for (const CurveResult& c : r.curves)
    for (std::size_t l = 0; l < set.curve(c.label).slip.size(); ++l)
      y.push_back(set.curve(c.label).kappa_prime[l]), w.push_back(point_weight(set.curve(c.label), l));
  m.goodness = fit::goodness_of_fit(rss, y, w, m.parameters);
  return m;
}

CalibrationResult calibrate_auto_model(const CurveSet& set, const CalibrationOptions& options) {
  std::vector<CalibrationResult> results;
  ModelSelection sel;
  // Simpler first: the paper's model has fewer parameters.
  for (runtime::CurveModel model : {runtime::CurveModel::kTwoExponential, runtime::CurveModel::kTwoExponentialLinear}) {
    CalibrationOptions o = options;
    o.model = model;
    if (options.progress) {
      const std::string name = runtime::model_name(model);
      o.progress = [name, &options](const std::string& line) { options.progress(name + ": " + line); };
    }
    if (options.phase_done) {
      const std::string name = runtime::model_name(model);
      o.phase_done = [name, &options](const std::string& phase) { options.phase_done(name + ": " + phase); };
    }
    results.push_back(calibrate(set, o));
    sel.candidates.push_back(score_model(set, results.back()));
    if (o.phase_done) o.phase_done("model score");
  }
  const ModelScore& simple = sel.candidates[0];
  const ModelScore& rich = sel.candidates[1];
  std::size_t pick = 0;
  if (simple.ok && rich.ok) {
    const double delta = simple.aicc - rich.aicc;  // > 0: the richer model is better
    const double size = std::fabs(delta);
    const char* strength = size > kDecisiveAicc ? "decisive (> 10)" : size < kNoPreferenceAicc ? "no preference (< 2)"
                                                                                               : "substantial (2 to 10)";
    if (delta >= kNoPreferenceAicc) {
      pick = 1;
      sel.reason = fmt::format("AICc {:.2f} against {:.2f}: {} is lower by {:.2f}, {} evidence for it", rich.aicc,
                               simple.aicc, runtime::model_name(rich.model), delta, strength);
    } else {
      sel.reason = delta > 0.0
                       ? fmt::format("AICc {:.2f} against {:.2f}: {} is lower by only {:.2f}, {}, so the simpler model",
                                     rich.aicc, simple.aicc, runtime::model_name(rich.model), delta, strength)
                       : fmt::format("AICc {:.2f} against {:.2f}: {} is lower by {:.2f}, {} evidence for it",
                                     simple.aicc, rich.aicc, runtime::model_name(simple.model), size, strength);
    }
    sel.delta_aicc = pick == 0 ? rich.aicc - simple.aicc : delta;
  } else if (rich.ok) {
    pick = 1;
    sel.reason = fmt::format("only {} gives a valid family ({}: {})", runtime::model_name(rich.model),
                             runtime::model_name(simple.model), simple.refusal);
  } else {
    sel.reason = simple.ok ? fmt::format("only {} gives a valid family ({}: {})", runtime::model_name(simple.model),
                                         runtime::model_name(rich.model), rich.refusal)
                           : std::string("neither model gives a valid family");
  }
  CalibrationResult chosen = std::move(results[pick]);
  sel.chosen = chosen.options.model;
  if (options.progress) {
    options.progress(fmt::format("model: {} ({})", runtime::model_name(sel.chosen), sel.reason));
  }
  chosen.has_model_selection = true;
  chosen.model_selection = std::move(sel);
  return chosen;
}

}  // namespace traction::calib
