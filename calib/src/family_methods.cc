#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>

#include "traction/fit/thread_pool.hpp"

namespace traction::calib::detail {

namespace {

// Points per curve above which the joint fits run on slip bins.
constexpr std::size_t kJointPoints = 512;
// The joint method under the conditions handles up to this many curves.
constexpr std::size_t kMaxConstrainedJointCurves = 60;

// The index in [1, n] at which the family's curve is closest to a curve's points: a
// scan of 8 (n - 1) + 1 indices, the start of the joint fit's indices.
double closest_index(const runtime::Calibration<double>& cal, const ReferenceCurve& d) {
  const int steps = 8 * (cal.n - 1);
  double best = std::numeric_limits<double>::infinity(), at = 1.0;
  for (int a = 0; a <= steps; ++a) {
    const double k = 1.0 + (cal.n - 1.0) * a / steps;
    const fit::Params q = cal.params_at(k);
    double sse = 0.0;
    for (std::size_t l = 0; l < d.slip.size(); ++l) {
      const double e = d.kappa_prime[l] - runtime::kappa_prime(q, d.slip[l]);
      sse += point_weight(d, l) * e * e;
    }
    if (sse < best) best = sse, at = k;
  }
  return at;
}

}  // namespace

CandidateFamily paper_family(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o,
                             const fit::FamilyConditions& conditions) {
  CandidateFamily f;
  f.cal = r.calibration;
  for (const CurveResult& c : r.curves) f.index.push_back(c.family_index);
  f.method = "paper, unconstrained regressions";
  if (attempt(set, r, o, f, "")) return f;
  std::vector<double> ks;
  for (int k = 1; k <= o.n_curves; ++k) ks.push_back(k);
  const fit::ConstrainedFitSummary c = fit::fit_parameters_in_k(ks, r.family_params, conditions, r.calibration);
  CandidateFamily g;
  g.cal = c.calibration;
  g.index = f.index;
  g.method = "paper, constrained regressions on k";
  attempt(set, r, o, g,
          fmt::format("{} in {} rounds, {} condition points, cost {:.6g} -> {:.6g}", c.message, c.rounds,
                      c.constraint_points, c.initial_cost, c.final_cost));
  return g;
}

namespace {

// Above kJointPoints points a curve enters the joint fits as that many slip bins
// (fit::bin_by_slip): the cost stays linear in the points, and the bins' curvature
// error is far below the fits' residuals. The family's figures use every point.
// The first and last curve stay at k = 1 and n, so that the index range keeps its
// meaning (the softest and the firmest reference soil); the others find their index.
std::vector<fit::IndexedCurve> joint_data(const CurveSet& set, const CalibrationResult& r) {
  const std::size_t m = r.curves.size();
  std::vector<fit::IndexedCurve> data;
  for (std::size_t j = 0; j < m; ++j) {
    const ReferenceCurve& d = set.curve(r.curves[j].label);
    fit::IndexedCurve c{d.slip, d.kappa_prime, 1.0, j > 0 && j + 1 < m, d.weight};
    if (d.slip.size() > kJointPoints) {
      fit::BinnedPoints b = fit::bin_by_slip(d.slip, d.kappa_prime, d.weight, static_cast<int>(kJointPoints));
      c.slip = std::move(b.slip);
      c.kappa_prime = std::move(b.kappa_prime);
      c.weight = std::move(b.weight);
    }
    data.push_back(std::move(c));
  }
  return data;
}

// True when every curve's two-exponential fit has no second term (c1 = b1 = 0). Its
// one-exponential fits are then fits of the same three-parameter model to the same
// points, equal to the two-exponential ones up to the polishes' rounding, so their
// spread start is the two-exponential one again and ends in the same minimum
// (JointStarts.SkippedOneExponentialStartCannotWin; docs/performance.md): it is not run.
bool second_terms_vanish(const CalibrationResult& r) {
  return std::all_of(r.curves.begin(), r.curves.end(), [](const CurveResult& c) {
    return c.fit.params[runtime::kC1] == 0.0 && c.fit.params[runtime::kB1] == 0.0;
  });
}

struct JointStart {
  std::string name;
  runtime::Calibration<double> cal;
  std::vector<double> index;
};

std::vector<JointStart> joint_starts(const CurveSet& set, const CalibrationResult& r, const CalibrationOptions& o,
                                     const fit::FamilyConditions& conditions, const CandidateFamily& paper) {
  const std::size_t m = r.curves.size();
  std::vector<JointStart> starts;
  std::vector<double> paper_index;
  for (const CurveResult& c : r.curves) paper_index.push_back(c.family_index);
  starts.push_back({"the paper's unconstrained family", r.paper_calibration, paper_index});
  if (paper.valid && paper.method != "paper, unconstrained regressions") {
    std::vector<double> index = paper_index;
    for (std::size_t j = 1; j + 1 < m; ++j) index[j] = closest_index(paper.cal, set.curve(r.curves[j].label));
    starts.push_back({"the constrained paper family", paper.cal, index});
  }
  // The per-curve fits spread over k by kappa'50, each parameter a quadratic of k: the
  // two-exponential fits, and the one-exponential fits, whose three parameters are
  // identifiable on every curve and so vary smoothly over the soils where the
  // two-exponential ones can jump between branches.
  const double k50a = r.curves.front().stage2_x, k50b = r.curves.back().stage2_x;
  std::vector<double> spread_index;
  for (const CurveResult& c : r.curves)
    spread_index.push_back(std::clamp(1.0 + (o.n_curves - 1.0) * (c.stage2_x - k50a) / (k50b - k50a), 1.0,
                                      static_cast<double>(o.n_curves)));
  auto spread_start = [&](const std::string& name, const std::vector<fit::Params>& fits) {
    JointStart s{name, r.paper_calibration, spread_index};
    for (int i = 0; i < runtime::kParamCount; ++i) {
      if (conditions.fixed_row[i]) continue;  // (v, 0, 0) as in the paper's family
      std::vector<double> qi;
      for (const fit::Params& q : fits) qi.push_back(q[i]);
      const fit::QuadraticFit qf = fit::fit_quadratic(spread_index, qi);
      for (int j = 0; j < runtime::kSubparamsPerParam; ++j) s.cal.sub[i][j] = qf.coeffs[static_cast<std::size_t>(j)];
    }
    starts.push_back(s);
  };
  std::vector<fit::Params> two, one;
  for (const CurveResult& c : r.curves) {
    two.push_back(c.fit.params);
    one.push_back(c.one_exponential.usable() ? c.one_exponential.params : c.fit.params);
  }
  spread_start("the curve fits spread over k by kappa'50", two);
  if (!second_terms_vanish(r)) spread_start("one-exponential curve fits spread over k by kappa'50", one);
  return starts;
}

}  // namespace

CandidateFamily joint_family(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o,
                             const fit::FamilyConditions& conditions, const CandidateFamily& paper) {
  const std::size_t m = r.curves.size();
  const std::vector<fit::IndexedCurve> data = joint_data(set, r);
  auto curves_at = [&](const std::vector<double>& index) {
    std::vector<fit::IndexedCurve> curves = data;
    for (std::size_t j = 0; j < m; ++j) curves[j].index = index[j];
    return curves;
  };
  const std::vector<JointStart> starts = joint_starts(set, r, o, conditions, paper);
  // The starts' Levenberg-Marquardt fits are independent; they are judged in their order.
  std::vector<fit::FamilyFitSummary> joint(starts.size());
  fit::run_indexed(o.fit.pool, starts.size(), [&](std::size_t i) {
    joint[i] = fit::fit_family(curves_at(starts[i].index), starts[i].cal, {o.fit.solver, conditions.fixed_row});
  });
  CandidateFamily best;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    const JointStart& s = starts[i];
    CandidateFamily f;
    f.joint = std::move(joint[i]);
    f.cal = f.joint.calibration;
    f.index = f.joint.index.empty() ? s.index : f.joint.index;
    f.method = "joint from " + s.name;
    bool ordered = true;
    for (std::size_t j = 1; j < f.index.size(); ++j) ordered = ordered && f.index[j] > f.index[j - 1];
    const std::string lm = fmt::format("Levenberg-Marquardt: {} ({}), cost {:.6g} -> {:.6g} in {} iterations",
                                       fit::to_string(f.joint.termination), f.joint.message, f.joint.initial_cost,
                                       f.joint.final_cost, f.joint.iterations);
    if (f.joint.usable() && ordered && attempt(set, r, o, f, lm)) {
      if (f.cost < best.cost) best = f;
      continue;
    }
    if (!f.joint.usable() || !ordered) {
      r.attempts.push_back({f.method, false, family_cost(set, r, f.cal, f.index),
                            lm + (ordered ? "" : "; the curve indices left the order of the curves")});
    }
    // Under the conditions, from the unconstrained result when it is usable. SLSQP's
    // dense steps grow with the cube of the variables, one per curve index: above
    // kMaxConstrainedJointCurves curves the constrained paper family stands in.
    if (m > kMaxConstrainedJointCurves) continue;
    const bool from_lm = f.joint.usable() && ordered;
    const fit::ConstrainedFitSummary c =
        fit::fit_family_constrained(curves_at(from_lm ? f.index : s.index), conditions, from_lm ? f.cal : s.cal);
    CandidateFamily g;
    g.joint = f.joint;
    g.cal = c.calibration;
    g.index = c.index;
    g.method = "joint under the conditions, from " + s.name;
    g.constrained = true;
    if (attempt(set, r, o, g,
                fmt::format("{} in {} rounds, {} condition points, cost {:.6g} -> {:.6g}", c.message, c.rounds,
                            c.constraint_points, c.initial_cost, c.final_cost)) &&
        g.cost < best.cost) {
      best = g;
    }
  }
  return best;
}

void finish_family(const CurveSet& set, CalibrationResult& r, const CandidateFamily& f) {
  r.calibration = f.cal;
  r.check = f.check;
  r.has_family = true;
  const double n = static_cast<double>(r.calibration.n);
  r.kappa_at_s1_first = runtime::kappa_prime(r.calibration.params_at(1.0), r.options.s1);
  r.kappa_at_s1_last = runtime::kappa_prime(r.calibration.params_at(n), r.options.s1);
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    CurveResult& c = r.curves[j];
    c.family_index = f.index[j];
    const ReferenceCurve& d = set.curve(c.label);
    c.family_nrmse = fit::curve_nrmse(r.calibration.params_at(c.family_index), d.slip, d.kappa_prime, d.weight);
  }
}

fit::SubparameterCovariance subparameter_covariance(const CurveSet& set, const CalibrationResult& r,
                                                    const fit::FamilyConditions& conditions, const CandidateFamily& f) {
  fit::SubparameterCovariance none;
  if (r.method_used != Method::kJoint) {
    none.message = "the paper's three stages have none: their subparameters are a regression on the stage-2 "
                   "regressions' values, not an estimate from the points with a residual variance of their own "
                   "(use --method joint)";
    return none;
  }
  std::vector<fit::IndexedCurve> curves;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const ReferenceCurve& d = set.curve(r.curves[j].label);
    curves.push_back({d.slip, d.kappa_prime, f.index[j], j > 0 && j + 1 < r.curves.size(), d.weight});
  }
  return fit::family_covariance(curves, f.cal,
                                f.constrained ? fit::conditions_near_margin(f.cal, conditions)
                                              : std::vector<fit::LinearCondition>{},
                                conditions.fixed_row, r.options.fit.pool);
}

}  // namespace traction::calib::detail
