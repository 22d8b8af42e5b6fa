#include "traction/calib/report.hpp"

#include "traction/io/provenance.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "traction/io/atomic_file.hpp"
#include "traction/calib/calibration_file.hpp"
#include "traction/io/plot.hpp"

namespace traction::calib {

namespace {

constexpr int kP = runtime::kParamCount;
// docs/method.md section 4: the paper's regression NRMSE, percent, a0 c0 b0 c1 b1.
// The paper's model has no d, hence no published figure for it.
constexpr double kPublishedKappaAtS1[5] = {0.04, 0.12, 0.94, 1.5, 0.07};
constexpr double kPublishedIndex[5] = {0.07, 0.15, 1.14, 0.05, 0.18};

nlohmann::json params_json(const fit::Params& q) {
  nlohmann::json j;
  for (int i = 0; i < kP; ++i) j[runtime::kParamNames[i]] = q[i];
  return j;
}

nlohmann::json nrmse_json(const std::array<fit::QuadraticFit, runtime::kParamCount>& fits) {
  nlohmann::json j;
  for (int i = 0; i < kP; ++i) {
    j[runtime::kParamNames[i]] = fits[i].nrmse_defined ? nlohmann::json(fits[i].nrmse) : nlohmann::json();
  }
  return j;
}

// {name: {name: C_ik}} over the free parameters (null for the others).
nlohmann::json covariance_json(const fit::CurveFitSummary& f) {
  nlohmann::json j;
  for (int i = 0; i < kP; ++i)
    for (int k = 0; k < kP; ++k)
      j[runtime::kParamNames[i]][runtime::kParamNames[k]] =
          f.std_error[i] && f.std_error[k] ? nlohmann::json(f.covariance[i][k]) : nlohmann::json();
  return j;
}

nlohmann::json ci95_json(const fit::CurveFitSummary& f) {
  nlohmann::json j;
  for (int i = 0; i < kP; ++i)
    j[runtime::kParamNames[i]] = f.ci95[i] ? nlohmann::json({(*f.ci95[i])[0], (*f.ci95[i])[1]}) : nlohmann::json();
  return j;
}

// The family's subparameter covariance: variables B_ir named "<q_i>_<r>", then the
// fitted curve indices "k:<label>"; entries of held variables null.
nlohmann::json subparameter_covariance_json(const CalibrationResult& r) {
  const fit::SubparameterCovariance& c = r.subparameter_covariance;
  nlohmann::json j;
  j["available"] = c.available;
  j["message"] = c.message;
  if (!c.available) return j;
  nlohmann::json names = nlohmann::json::array(), held = nlohmann::json::array();
  std::vector<bool> defined;
  for (int i = 0; i < kP; ++i)
    for (int q = 0; q < runtime::kSubparamsPerParam; ++q) {
      const std::string name = subparameter_name(i, q);
      names.push_back(name);
      defined.push_back(!c.held[static_cast<std::size_t>(i * runtime::kSubparamsPerParam + q)]);
      if (!defined.back()) held.push_back(name);
    }
  for (int jc : c.free_curves) {
    names.push_back("k:" + r.curves[static_cast<std::size_t>(jc)].label);
    defined.push_back(true);
  }
  nlohmann::json m = nlohmann::json::array();
  for (std::size_t a = 0; a < defined.size(); ++a) {
    nlohmann::json row = nlohmann::json::array();
    for (std::size_t b = 0; b < defined.size(); ++b)
      row.push_back(defined[a] && defined[b] ? nlohmann::json(c.matrix[a][b]) : nlohmann::json());
    m.push_back(row);
  }
  j["variables"] = names;
  j["held"] = held;
  // The subparameters whose standard error is no figure to quote (fit/family_fit.hpp).
  nlohmann::json alone = nlohmann::json::array();
  for (int b = 0; b < fit::SubparameterCovariance::kB; ++b)
    if (!c.held[static_cast<std::size_t>(b)] && !c.first_order[static_cast<std::size_t>(b)])
      alone.push_back(subparameter_name(b / runtime::kSubparamsPerParam, b % runtime::kSubparamsPerParam));
  j["not_identifiable_alone"] = alone;
  j["matrix"] = m;
  j["residual_variance"] = c.residual_variance;
  j["dof"] = c.dof;
  // The conditions the covariance is restricted by (fit::family_covariance), each with
  // where it binds and its Lagrange multiplier.
  j["constrained"] = c.constrained;
  j["binding_held_se"] = c.held_se;
  j["binding_rank"] = c.binding_rank;
  nlohmann::json binding = nlohmann::json::array();
  for (const fit::BindingCondition& b : c.binding) {
    const fit::LinearCondition& l = b.condition;
    binding.push_back({{"condition", l.name}, {"k", l.k}, {"s", l.s}, {"slack", l.slack}, {"multiplier", b.multiplier}});
  }
  j["binding_conditions"] = binding;
  return j;
}

std::string pct(const fit::QuadraticFit& f) {
  return f.nrmse_defined ? fmt::format("{:7.3f}", 100.0 * f.nrmse) : std::string("  undef");
}

std::vector<double> grid(double lo, double hi, int n) {
  std::vector<double> g;
  for (int i = 0; i < n; ++i) g.push_back(lo + (hi - lo) * i / (n - 1));
  return g;
}

nlohmann::json finite_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(); }

nlohmann::json model_selection_json(const ModelSelection& sel) {
  nlohmann::json c = nlohmann::json::array();
  for (const ModelScore& m : sel.candidates) {
    nlohmann::json e{{"model", runtime::model_name(m.model)}, {"valid", m.ok}};
    if (!m.ok) e["refusal"] = m.refusal;
    if (m.points > 0) {
      e.update({{"points", m.points},
                {"parameters", m.parameters},
                {"rss", m.rss},
                {"nrmse", finite_or_null(m.nrmse)},
                {"aic", m.aic},
                {"aicc", finite_or_null(m.aicc)},
                {"bic", m.bic},
                {"max_abs_residual", m.max_abs_residual},
                {"mean_residual", m.mean_residual},
                {"durbin_watson", m.durbin_watson},
                {"runs", m.runs},
                {"expected_runs", m.expected_runs}});
    }
    c.push_back(e);
  }
  return {{"candidates", c},
          {"chosen", runtime::model_name(sel.chosen)},
          {"delta_aicc", sel.delta_aicc},
          {"reason", sel.reason},
          {"rule", "least AICc of the final family on all reference points; a difference below 2 goes to the "
                   "simpler model (no preference), above 10 is decisive; parameters: 3 per row of q(k) not held "
                   "at 0, plus the joint method's fitted curve indices"}};
}

std::string model_selection_text(const ModelSelection& sel) {
  std::string s = "model selection (--model auto; the final family on all reference points):\n";
  s += "  model                    k      RSS         NRMSE %   AICc        BIC         max|r|    mean r      DW     runs (expected)\n";
  for (const ModelScore& m : sel.candidates) {
    if (m.points == 0) {
      s += fmt::format("  {:<22} no family: {}\n", runtime::model_name(m.model), m.refusal);
      continue;
    }
    s += fmt::format("  {:<22} {:3d}  {:10.4g}  {:9.4f}  {:10.2f}  {:10.2f}  {:8.5f}  {:10.3g}  {:5.2f}  {} ({:.1f}){}\n",
                     runtime::model_name(m.model), m.parameters, m.rss, 100.0 * m.nrmse, m.aicc, m.bic,
                     m.max_abs_residual, m.mean_residual, m.durbin_watson, m.runs, m.expected_runs,
                     m.ok ? "" : "  (refused)");
  }
  s += fmt::format("  chosen: {}: {}\n", runtime::model_name(sel.chosen), sel.reason);
  return s;
}

}  // namespace

nlohmann::json goodness_json(const fit::GoodnessOfFit& g) {
  return {{"r2", finite_or_null(g.r2)},
          {"adjusted_r2", finite_or_null(g.adjusted_r2)},
          {"reduced_chi2", finite_or_null(g.reduced_chi2)}};
}

nlohmann::json band_json(const fit::CurveFitSummary& f, double s1) {
  nlohmann::json slip = nlohmann::json::array(), fit = nlohmann::json::array(), se = nlohmann::json::array(),
                 ci = nlohmann::json::array(), pi = nlohmann::json::array();
  for (int j = 0; j <= kBandPoints; ++j) {
    const double s = s1 * j / kBandPoints;
    const std::optional<fit::CurveBand> b = fit::curve_band(f, s);
    if (!b) return nullptr;
    slip.push_back(s), fit.push_back(b->fit), se.push_back(b->std_error);
    ci.push_back({b->confidence[0], b->confidence[1]});
    pi.push_back({b->prediction[0], b->prediction[1]});
  }
  return {{"slip", slip}, {"fit", fit}, {"std_error", se}, {"confidence", ci}, {"prediction", pi}};
}

std::string goodness_text(const fit::GoodnessOfFit& g) {
  return fmt::format("R^2 {:.6f}, adjusted R^2 {:.6f}, reduced chi^2 {:.3g}", g.r2, g.adjusted_r2, g.reduced_chi2);
}

namespace {

// The fitting controls of the run (--fix, --bounds, --max-iterations, --starts, --seed),
// defaults included, so that a report says how its fits were made.
nlohmann::json fit_controls_json(const fit::CurveFitOptions& f) {
  nlohmann::json fixed = nlohmann::json::object(), bounds = nlohmann::json::object();
  for (int i = 0; i < kP; ++i) {
    if (f.fixed[i]) fixed[runtime::kParamNames[i]] = *f.fixed[i];
    bounds[runtime::kParamNames[i]] = {
        {"lower", f.lower[i]},
        {"upper", std::isfinite(f.upper[i]) ? nlohmann::json(f.upper[i]) : nlohmann::json("inf")}};
  }
  return {{"fixed", fixed},
          {"bounds", bounds},
          {"max_iterations", f.solver.max_iterations},
          {"random_starts", f.random_starts},
          {"seed", f.seed}};
}

// One entry of the report's "curves".
nlohmann::json curve_json(const CurveResult& c, double s1) {
  nlohmann::json e;
  e["label"] = c.label;
  e["kappa_at_s1"] = c.kappa_at_s1;
  e["level"] = c.level;
  e["params"] = params_json(c.fit.params);
  e["nrmse"] = c.fit.nrmse;
  e["family_index"] = c.family_index;
  e["family_nrmse"] = c.family_nrmse;
  nlohmann::json se, ab, au;
  for (int i = 0; i < kP; ++i) {
    se[runtime::kParamNames[i]] = c.fit.std_error[i] ? nlohmann::json(*c.fit.std_error[i]) : nlohmann::json();
    ab[runtime::kParamNames[i]] = c.fit.at_bound[i];
    au[runtime::kParamNames[i]] = c.fit.at_upper_bound[i];
  }
  e["std_error"] = se;
  e["covariance"] = c.fit.covariance_available ? covariance_json(c.fit) : nlohmann::json();
  e["ci95"] = ci95_json(c.fit);
  e["dof"] = c.fit.dof;
  e["goodness"] = goodness_json(c.fit.goodness);
  e["band95"] = band_json(c.fit, s1);
  e["at_bound"] = ab;
  e["at_upper_bound"] = au;
  e["poor_fit"] = c.poor_fit;
  e["fit"] = {{"termination", fit::to_string(c.fit.termination)},
              {"message", c.fit.message},
              {"iterations", c.fit.iterations},
              {"global_evaluations", c.fit.global_evaluations},
              {"final_cost", c.fit.final_cost},
              {"covariance", c.fit.covariance_available ? std::string("available") : c.fit.covariance_message}};
  return e;
}

// The keys of a run that has a family, added to `j`: the regressions' NRMSE, the
// subparameters and their covariance, the family check, the joint fit, the paper's figures.
void add_family_json(const CalibrationResult& r, nlohmann::json& j) {
  j["regression_on_kappa_at_s1_nrmse"] = nrmse_json(r.stage2);
  j["stage2_abscissa"] = r.stage2_on_level ? "level" : "kappa_at_s1";
  j["regression_on_k_nrmse"] = nrmse_json(r.stage3);
  j["nrmse_notes"] =
      "regression_on_kappa_at_s1_nrmse: stage 2, each parameter's quadratic in kappa'50 (paper eq. 21); "
      "regression_on_k_nrmse: stage 3, its quadratic in the curve index k (eq. 24). null: the parameter is constant over the family (at its bound on "
      "every curve), so a range-normalised NRMSE is undefined.";
  j["n_curves"] = r.calibration.n;
  nlohmann::json sub;
  for (int i = 0; i < kP; ++i) {
    sub[runtime::kParamNames[i]] = {r.calibration.sub[i][0], r.calibration.sub[i][1], r.calibration.sub[i][2]};
  }
  j["subparameters"] = sub;
  j["subparameter_covariance"] = subparameter_covariance_json(r);
  j["kappa_at_s1_range"] = {r.kappa_at_s1_first, r.kappa_at_s1_last};
  nlohmann::json fc;
  for (int i = 0; i < kP; ++i) fc["min_param"][runtime::kParamNames[i]] = r.check.min_param[i];
  fc["min_exponential_slope_term"] = r.check.min_slope_term;
  fc["min_kappa_at_s1"] = r.check.min_kappa_at_s1;
  fc["min_dkappa_dk"] = r.check.min_dkappa_dk;
  fc["monotone_from_slip"] = r.check.monotone_from_slip;
  j["family_check"] = fc;
  if (r.method_used == Method::kJoint) {
    j["joint"] = {{"termination", fit::to_string(r.joint.termination)},
                  {"message", r.joint.message},
                  {"iterations", r.joint.iterations},
                  {"initial_cost", r.joint.initial_cost},
                  {"final_cost", r.joint.final_cost}};
  }
  nlohmann::json pub;
  for (int i = 0; i < 5; ++i) {
    pub["regression_on_kappa_at_s1_nrmse"][runtime::kParamNames[i]] = kPublishedKappaAtS1[i] / 100.0;
    pub["regression_on_k_nrmse"][runtime::kParamNames[i]] = kPublishedIndex[i] / 100.0;
  }
  pub["curve_nrmse_below"] = 0.001;
  pub["source"] = "Osinenko et al. 2015, Soehne (1964) curves; see docs/method.md section 4";
  j["published"] = pub;
}

}  // namespace

nlohmann::json calibration_report(const CalibrationResult& r) {
  nlohmann::json j;
  j["ok"] = r.ok;
  if (!r.ok) j["refusal"] = r.refusal;
  nlohmann::json attempts = nlohmann::json::array();
  for (const MethodAttempt& a : r.attempts)
    attempts.push_back({{"method", a.method}, {"valid", a.valid}, {"cost", a.cost}, {"detail", a.detail}});
  j["attempts"] = attempts;
  j["input"] = {{"file", r.input_file}, {"sha256", r.input_sha256}};
  j["provenance"] = io::provenance_json(r.options.provenance, {});
  j["method"] = to_string(r.method_used);
  // A fallback (no joint family valid or better) says what was asked.
  if (r.options.method != r.method_used) j["method_asked"] = to_string(r.options.method);
  j["model"] = runtime::model_name(r.options.model);
  j["s1"] = r.options.s1;
  j["fit_controls"] = fit_controls_json(r.options.fit);
  nlohmann::json curves = nlohmann::json::array();
  for (const CurveResult& c : r.curves) curves.push_back(curve_json(c, r.options.s1));
  j["curves"] = curves;
  j["warnings"] = r.warnings;
  if (r.has_model_selection) j["model_selection"] = model_selection_json(r.model_selection);
  if (r.has_family) add_family_json(r, j);
  return j;
}

std::string calibration_summary(const CalibrationResult& r) {
  std::string s;
  if (r.has_model_selection) s += model_selection_text(r.model_selection);
  s += fmt::format("input {} (sha256 {})\n", r.input_file, r.input_sha256.substr(0, 16));
  s += "stage 1: per-curve fits (paper: NRMSE below 0.1 % on its Soehne curves)\n";
  s += "  curve            kappa'50   NRMSE %   family NRMSE %   a0        c0        b0        c1        b1        d\n";
  for (const CurveResult& c : r.curves) {
    const auto& q = c.fit.params;
    s += fmt::format("  {:<16} {:8.5f}  {:8.4f}  {:14.4f}   {:8.5f}  {:8.5f}  {:8.4f}  {:8.5f}  {:8.4f}  {:8.5f}{}\n",
                     c.label, c.kappa_at_s1, 100.0 * c.fit.nrmse, 100.0 * c.family_nrmse, q.a0, q.c0, q.b0,
                     q.c1, q.b1, q.d, c.poor_fit ? "  (poor fit)" : "");
  }
  // lmfit's fit_report in brief: value +/- standard error (relative), bounds marked.
  // The paper's model has no d (always 0), so it is left out there.
  const int shown = r.options.model == runtime::CurveModel::kTwoExponential ? runtime::kD : kP;
  s += "stage 1 parameters: value +/- standard error (relative); 95 % intervals and covariances in --report\n";
  for (const CurveResult& c : r.curves) {
    s += fmt::format("  {:<16}", c.label);
    for (int i = 0; i < shown; ++i) s += (i ? ", " : " ") + c.fit.parameter_report(i);
    if (!c.fit.covariance_available && !c.fit.covariance_message.empty()) s += "; covariance: " + c.fit.covariance_message;
    s += "\n";
  }
  s += "stage 1 goodness of fit (weighted; reduced chi^2 is the residual variance, the weights being relative)\n";
  for (const CurveResult& c : r.curves) s += fmt::format("  {:<16} {}\n", c.label, goodness_text(c.fit.goodness));
  s += "regression NRMSE %         on kappa'50 (paper)     on k (paper)   (stages 2 and 3)\n";
  for (int i = 0; i < kP; ++i) {
    const bool published = i < 5;
    s += fmt::format("  {:<3}                      {} ({})       {} ({})\n", runtime::kParamNames[i], pct(r.stage2[i]),
                     published ? fmt::format("{:5.2f}", kPublishedKappaAtS1[i]) : std::string("    -"),
                     pct(r.stage3[i]), published ? fmt::format("{:5.2f}", kPublishedIndex[i]) : std::string("    -"));
  }
  if (r.method_used == Method::kJoint) {
    s += fmt::format("joint fit of the subparameters (started from the three stages): cost {:.6g} -> {:.6g}, {} iterations\n",
                     r.joint.initial_cost, r.joint.final_cost, r.joint.iterations);
    s += "  curve indices:";
    for (const CurveResult& c : r.curves) s += fmt::format(" {}@{:.3f}", c.label, c.family_index);
    s += "\n";
  }
  if (r.subparameter_covariance.available) {
    s += fmt::format("subparameter covariance: from the joint fit's Jacobian, each axis scaled to where the cost rises by one residual variance, {:.3g}, on {} degrees of freedom{}\n",
                     r.subparameter_covariance.residual_variance, r.subparameter_covariance.dof,
                     r.subparameter_covariance.message.empty() ? "" : " (" + r.subparameter_covariance.message + ")");
    std::string alone;
    for (int b = 0; b < fit::SubparameterCovariance::kB; ++b)
      if (!r.subparameter_covariance.held[static_cast<std::size_t>(b)] && !r.subparameter_covariance.first_order[static_cast<std::size_t>(b)])
        alone += (alone.empty() ? "" : ", ") + subparameter_name(b / runtime::kSubparamsPerParam, b % runtime::kSubparamsPerParam);
    if (!alone.empty())
      s += "  not identifiable alone (the cost is not quadratic along their axes; their SE is no figure to quote, the "
           "matrix still carries the family's uncertainty to the set-point): " + alone + "\n";
    // The binding points, largest multiplier first; the report lists them all.
    const auto& binding = r.subparameter_covariance.binding;
    if (!binding.empty())
      s += fmt::format("  restricted to {} binding condition point(s) (rank {}, holding the estimate {:.2g} SE from the "
                       "unconstrained step), e.g. {} at k = {:.3f}, s = {:.4f}\n",
                       binding.size(), r.subparameter_covariance.binding_rank, r.subparameter_covariance.held_se,
                       binding[0].condition.name, binding[0].condition.k, binding[0].condition.s);
  } else {
    s += "subparameter covariance: none: " + r.subparameter_covariance.message + "\n";
  }
  s += "families tried (1/2 sum of squared residuals over all points):\n";
  for (const MethodAttempt& a : r.attempts)
    s += fmt::format("  {:<8} {:<58} {:.6g}\n", a.valid ? "valid" : "refused", a.method, a.cost);
  s += fmt::format("model {}, method {}; family: {} curves, kappa'50 from {:.5f} (k = 1) to {:.5f} (k = {})\n", runtime::model_name(r.options.model), to_string(r.method_used), r.calibration.n,
                   r.kappa_at_s1_first, r.kappa_at_s1_last, r.calibration.n);
  s += fmt::format("Theorem 1 holds on k in [1, {}]; kappa' rises with k for s >= {:.3f} (min d kappa'/dk {:.3g})\n",
                   r.calibration.n, r.check.monotone_from_slip, r.check.min_dkappa_dk);
  for (const std::string& w : r.warnings) s += "warning: " + w + "\n";
  return s;
}

std::vector<std::string> calibration_plot_files(const io::ImageFormats& formats) {
  std::vector<std::string> files = {"fits.csv", "family.csv"};
  for (const char* stem : {"fits", "family", "parameters"})
    for (std::string& f : io::figure_files(stem, formats)) files.push_back(std::move(f));
  return files;
}

namespace {

// A parameter's name as a symbol: a0 -> a_0.
std::string symbol(const char* name) { return name[1] ? fmt::format("{}_{}", name[0], name + 1) : name; }

// The refused curves' points circled and the slips of the fault marked, on a figure
// whose slip axis is in percent.
void mark_refusal(const CalibrationResult& r, const CurveSet& set, double slip_hi, io::Figure& fig) {
  if (r.refused_curves.empty()) return;
  io::Series marked{"", {}, {}, io::Style::kOpenMarkers, {}, 7};
  std::string names;
  for (const std::string& label : r.refused_curves) {
    const ReferenceCurve& d = set.curve(label);
    for (std::size_t j = 0; j < d.slip.size(); ++j) {
      marked.x.push_back(100.0 * d.slip[j]);
      marked.y.push_back(d.kappa_prime[j]);
    }
    names += (names.empty() ? "'" : " and '") + label + "'";
  }
  marked.title = io::plain("refusal names " + names);
  fig.series.push_back(marked);
  // Each label on the side of its line with more room, so that it stays in the plot.
  for (double s : r.refused_at_slips)
    fig.extra += fmt::format("set arrow from {0},graph 0 to {0},graph 1 nohead dt 2 lw 2 lc rgb 'red'\n"
                             "set label 'fault at s = {0:.1f} %' at {0},graph 0.04 {1} front tc rgb 'red'\n",
                             100.0 * s, s < 0.5 * slip_hi ? "left offset 0.5,0" : "right offset -0.5,0");
}

// What every figure of a calibration shares: one slip axis over s1 and every point, the
// grid the fits are drawn on, the subtitle, and the curves in the file's order (legends
// in the user's order) with their colours by level.
struct PlotFrame {
  double slip_hi = 0.0;
  std::vector<double> sg, sg_pct;
  std::string slip_axis, made_by;
  std::vector<std::pair<const CurveResult*, int>> in_file_order;
};

PlotFrame plot_frame(const CalibrationResult& r, const CurveSet& set) {
  PlotFrame pf;
  pf.slip_hi = r.options.s1;
  for (const CurveResult& c : r.curves) {
    const ReferenceCurve& d = set.curve(c.label);
    pf.slip_hi = std::max(pf.slip_hi, *std::max_element(d.slip.begin(), d.slip.end()));
  }
  pf.sg = grid(0.0, pf.slip_hi, 101);
  pf.sg_pct = io::percent(pf.sg);
  pf.slip_axis = fmt::format("set xrange [0:{}]\n", 100.0 * pf.slip_hi);
  pf.made_by = io::plain(fmt::format("model {}, method {}", runtime::model_name(r.options.model),
                                     to_string(r.method_used)));
  for (const ReferenceCurve& d : set.curves)
    for (std::size_t i = 0; i < r.curves.size(); ++i)
      if (r.curves[i].label == d.label) pf.in_file_order.emplace_back(&r.curves[i], static_cast<int>(i) + 1);
  return pf;
}

// fits.csv: every point with its fit, residual and 95 % bands (its own weight for the
// prediction; empty without a covariance).
std::string fits_csv(const CalibrationResult& r, const CurveSet& set) {
  std::string csv = io::provenance_comment(r.options.provenance) +
                    "# slip and kappa' as fractions\ncurve,slip,kappa_prime,fitted,residual,"
                    "ci95_lo,ci95_hi,pi95_lo,pi95_hi\n";
  for (const CurveResult& c : r.curves) {
    const ReferenceCurve& d = set.curve(c.label);
    for (std::size_t j = 0; j < d.slip.size(); ++j) {
      const double f = runtime::kappa_prime(c.fit.params, d.slip[j]);
      csv += fmt::format("{},{},{},{},{}", c.label, d.slip[j], d.kappa_prime[j], f, d.kappa_prime[j] - f);
      const std::optional<fit::CurveBand> b = fit::curve_band(c.fit, d.slip[j], d.weight.empty() ? 1.0 : d.weight[j]);
      csv += b ? fmt::format(",{},{},{},{}\n", b->confidence[0], b->confidence[1], b->prediction[0], b->prediction[1])
               : std::string(",,,,\n");
    }
  }
  return csv;
}

// One curve on the fits figure (points, fit, its bands; the bands' titles on the first
// curve that has them) and its residuals on the panel below, in the curve's colour.
void add_fit_series(const CurveResult& c, const ReferenceCurve& d, int colour, const PlotFrame& pf, bool& any_band,
                    io::Figure& fits, io::Figure& resid) {
  std::vector<double> fy, res;
  for (double s : pf.sg) fy.push_back(runtime::kappa_prime(c.fit.params, s));
  for (std::size_t j = 0; j < d.slip.size(); ++j) res.push_back(d.kappa_prime[j] - runtime::kappa_prime(c.fit.params, d.slip[j]));
  io::Series points{"", io::percent(d.slip), d.kappa_prime, io::Style::kPoints};
  io::Series line{io::plain(fmt::format("{} (NRMSE {:.2f} %)", c.label, 100.0 * c.fit.nrmse)), pf.sg_pct, fy, io::Style::kLines};
  io::Series residuals{"", io::percent(d.slip), res, io::Style::kPoints};
  io::Series confidence{"", {}, {}, io::Style::kBand}, prediction{"", {}, {}, io::Style::kLightBand};
  for (std::size_t g = 0; g < pf.sg.size(); ++g) {
    const std::optional<fit::CurveBand> b = fit::curve_band(c.fit, pf.sg[g]);
    if (!b) break;
    for (io::Series* x : {&confidence, &prediction}) x->x.push_back(pf.sg_pct[g]);
    confidence.y.push_back(b->confidence[0]);
    confidence.y_high.push_back(b->confidence[1]);
    prediction.y.push_back(b->prediction[0]);
    prediction.y_high.push_back(b->prediction[1]);
  }
  for (io::Series* x : {&points, &line, &residuals, &confidence, &prediction}) x->palette = colour;
  if (!confidence.x.empty()) {
    if (!any_band) {
      prediction.title = "95 % prediction band (light)";
      confidence.title = "95 % confidence band (dark)";
    }
    any_band = true;
    fits.series.push_back(prediction);
    fits.series.push_back(confidence);
  }
  fits.series.push_back(points);
  fits.series.push_back(line);
  resid.series.push_back(residuals);
}

// fits: each curve's own fit (stage 1) with its 95 % confidence band (shaded) and
// prediction band (dashed); residuals below as points. One palette colour per curve.
std::vector<io::Figure> fit_figures(const CalibrationResult& r, const CurveSet& set, const PlotFrame& pf) {
  io::Figure fits{"Reference points, fits and 95 % bands; " + pf.made_by + (r.ok ? "" : " (REFUSED)"), io::axis::kSlip,
                  io::axis::kKappaPrime};
  io::Figure resid{"Residuals of the fits", io::axis::kSlip, "κ′ data − fit [-]"};
  fits.legend_outside = true;
  for (io::Figure* f : {&fits, &resid}) {
    f->cb_lo = 1.0;
    f->cb_hi = std::max(2, static_cast<int>(r.curves.size()));
    f->extra = pf.slip_axis;
  }
  resid.extra += "set key off\nset arrow from graph 0,first 0 to graph 1,first 0 nohead lc rgb 'gray40'\n";
  bool any_band = false;
  for (const auto& [cp, colour] : pf.in_file_order) add_fit_series(*cp, set.curve(cp->label), colour, pf, any_band, fits, resid);
  mark_refusal(r, set, pf.slip_hi, fits);
  return {fits, resid};
}

// family: the n curves coloured by k (colour bar), the reference points on the same
// scale at the index k each curve sits at.
io::Figure family_figure(const CalibrationResult& r, const CurveSet& set, const PlotFrame& pf) {
  const int n = r.calibration.n;
  io::Figure fam{fmt::format("Family of {} curves q(k) over the reference points, {}{}", n, pf.made_by,
                             r.ok ? "" : " (REFUSED: breaks a condition)"),
                 io::axis::kSlip, io::axis::kKappaPrime};
  fam.cb_lo = 1.0;
  fam.cb_hi = n;
  fam.cb_label = "curve index k";
  fam.legend_outside = true;
  fam.extra = pf.slip_axis;
  for (int k = 1; k <= n; ++k) {
    const fit::Params q = r.calibration.params_at(static_cast<double>(k));
    io::Series line{k == 1 ? "family, k = 1 … n" : "", pf.sg_pct, {}, io::Style::kLines};
    for (double s : pf.sg) line.y.push_back(runtime::kappa_prime(q, s));
    line.palette = k;
    fam.series.push_back(line);
  }
  for (const auto& [cp, colour] : pf.in_file_order) {
    const CurveResult& c = *cp;
    const ReferenceCurve& d = set.curve(c.label);
    io::Series points{io::plain(fmt::format("{} (at k = {:.1f})", c.label, c.family_index)), io::percent(d.slip),
                      d.kappa_prime, io::Style::kPoints};
    points.palette = std::clamp(c.family_index, 1.0, static_cast<double>(n));
    fam.series.push_back(points);
  }
  return fam;
}

// family.csv: kappa'(s1) and the parameters of each family member k = 1 ... n.
std::string family_csv(const CalibrationResult& r) {
  std::string csv = io::provenance_comment(r.options.provenance) +
                    "# kappa_at_s1 = kappa'(s1); slips and kappa' as fractions\nk,kappa_at_s1";
  for (int i = 0; i < kP; ++i) csv += std::string(",") + runtime::kParamNames[i];
  csv += "\n";
  for (int k = 1; k <= r.calibration.n; ++k) {
    const fit::Params q = r.calibration.params_at(static_cast<double>(k));
    csv += fmt::format("{},{}", k, runtime::kappa_prime(q, r.options.s1));
    for (int i = 0; i < kP; ++i) csv += fmt::format(",{}", q[i]);
    csv += "\n";
  }
  return csv;
}

// The kappa'(50 %) axis the parameter panels share: round ticks, at most 5 on a panel a
// third of the image wide, readable however narrow the range is.
std::string kappa_at_s1_axis(const CalibrationResult& r, const std::vector<double>& k50) {
  const double lo = std::min(k50.front(), r.kappa_at_s1_first), hi = std::max(k50.back(), r.kappa_at_s1_last);
  const double pad = 0.04 * std::max(hi - lo, 1e-6);
  return fmt::format("set xrange [{}:{}]\n", lo - pad, hi + pad) + io::ticks("x", lo - pad, hi + pad, 5);
}

// Parameter i against kappa'(50 %): the fits with their standard errors, the stage-2
// quadratic and the family's q_i(k); a parameter constant on every curve said in words.
io::Figure parameter_panel(const CalibrationResult& r, int i, const std::vector<double>& k50, const std::string& k50_axis) {
  const std::string name = symbol(runtime::kParamNames[i]);
  io::Figure f{fmt::format("{} against κ′(50 %)", name), io::axis::kKappaAtS1, name};
  std::vector<double> qi;
  for (const CurveResult& c : r.curves) qi.push_back(c.fit.params[i]);
  f.extra = (i == 0 ? "set key at screen 0.5,0.995 center top\n" : "set key off\n") + k50_axis;
  if (std::all_of(qi.begin(), qi.end(), [&](double v) { return v == qi.front(); })) {
    // A flat line says less than words; gnuplot cannot scale an axis to a constant.
    f.notes.push_back(fmt::format("{} = {:g} on every curve{}", name, qi.front(),
                                  i == runtime::kParamCount - 1 && r.options.model == runtime::CurveModel::kTwoExponential
                                      ? " (not in this model)"
                                      : ""));
    f.extra += "set yrange [-1:1]\nset format y ''\n";
    f.series.push_back({"", {k50.front(), k50.back()}, {NAN, NAN}, io::Style::kPoints});
    return f;
  }
  io::Series with_se{"fits, ± 1 standard error", {}, {}, io::Style::kErrorBars, {}, 1};
  io::Series without_se{"fits without a standard error (at a bound)", {}, {}, io::Style::kPoints, {}, 4};
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const std::optional<double>& se = r.curves[j].fit.std_error[i];
    io::Series& to = se ? with_se : without_se;
    to.x.push_back(k50[j]);
    to.y.push_back(qi[j]);
    if (se) to.z.push_back(*se);
  }
  io::Series quad{"stage 2: quadratic in κ′(50 %)", grid(k50.front(), k50.back(), 101), {}, io::Style::kLines, {}, 2};
  for (double x : quad.x) quad.y.push_back(r.stage2[i].eval(x));
  io::Series fam_q{"family q(k)", {}, {}, io::Style::kDashed, {}, 3};
  for (int k = 1; k <= r.calibration.n; ++k) {
    const fit::Params q = r.calibration.params_at(static_cast<double>(k));
    fam_q.x.push_back(runtime::kappa_prime(q, r.options.s1));
    fam_q.y.push_back(q[i]);
  }
  f.series = {with_se, without_se, quad, fam_q};
  return f;
}

// parameters: a 2 x 3 grid, one panel per parameter; the legend once, above.
std::vector<io::Figure> parameter_panels(const CalibrationResult& r) {
  std::vector<double> k50;
  for (const CurveResult& c : r.curves) k50.push_back(c.kappa_at_s1);
  const std::string axis = kappa_at_s1_axis(r, k50);
  std::vector<io::Figure> panels;
  for (int i = 0; i < kP; ++i) panels.push_back(parameter_panel(r, i, k50, axis));
  return panels;
}

}  // namespace

void write_calibration_plots(const CalibrationResult& r, const CurveSet& set, const std::filesystem::path& dir,
                             const io::Staging& to, const io::ImageFormats& formats) {
  to.directory(dir);
  const PlotFrame pf = plot_frame(r, set);
  io::render_stack(fit_figures(r, set, pf), dir / "fits", to, formats);
  to.write(dir / "fits.csv", fits_csv(r, set));
  if (!r.has_family) return;
  io::render(family_figure(r, set, pf), dir / "family", to, formats);
  to.write(dir / "family.csv", family_csv(r));
  io::render_grid(parameter_panels(r), 2, 3, dir / "parameters", to, formats);
}

}  // namespace traction::calib
