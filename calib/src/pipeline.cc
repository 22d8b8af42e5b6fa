#include "traction/calib/pipeline.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <optional>

#include "traction/calib/errors.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/status.hpp"

namespace traction::calib {

namespace {

constexpr int kP = runtime::kParamCount;

const ReferenceCurve& data_of(const CurveSet& set, const std::string& label) {
  return *std::find_if(set.curves.begin(), set.curves.end(),
                       [&](const ReferenceCurve& c) { return c.label == label; });
}

// kappa' at the largest measured slip: orders the curves before they are fitted.
double last_value(const ReferenceCurve& c) { return c.kappa_prime.back(); }

// Minimum of p0 + p1 k + p2 k^2 over [lo, hi]: at an end or at the vertex.
double quadratic_min(const std::array<double, 3>& p, double lo, double hi) {
  auto f = [&](double k) { return p[0] + (p[1] + p[2] * k) * k; };
  double m = std::min(f(lo), f(hi));
  if (p[2] > 0.0) {
    const double v = -p[1] / (2.0 * p[2]);
    if (v > lo && v < hi) m = std::min(m, f(v));
  }
  return m;
}

// d kappa'(s; q(k)) / dk = sum_i (d kappa'/d q_i)(d q_i/dk).
double dkappa_dk(const runtime::Calibration<double>& cal, double s, double k) {
  const fit::Params q = cal.params_at(k);
  double dq[kP];
  for (int i = 0; i < kP; ++i) dq[i] = cal.sub[i][1] + 2.0 * cal.sub[i][2] * k;
  const double e0 = std::exp(-q.b0 * s), e1 = std::exp(-q.b1 * s);
  return dq[runtime::kA0] - dq[runtime::kC0] * e0 + q.c0 * s * e0 * dq[runtime::kB0] -
         dq[runtime::kC1] * e1 + q.c1 * s * e1 * dq[runtime::kB1] - s * dq[runtime::kD];
}

void fit_stage1(const CurveSet& set, const CalibrationOptions& o, CalibrationResult& r) {
  std::vector<std::size_t> order(set.curves.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return last_value(set.curves[a]) < last_value(set.curves[b]);
  });
  std::optional<fit::Params> previous;
  int done = 0;
  for (std::size_t idx : order) {
    const ReferenceCurve& c = set.curves[idx];
    fit::CurveFitOptions fo = o.fit;
    fo.model = o.model;
    fo.start = previous;
    CurveResult cr;
    cr.label = c.label;
    cr.first_line = c.first_line;
    cr.fit = fit::fit_curve(c.slip, c.kappa_prime, {}, fo);
    if (cr.fit.termination != fit::Termination::kConverged) {
      throw InputError(set.file, c.first_line,
                       fmt::format("the fit of curve '{}' did not converge ({}: {})", c.label,
                                   fit::to_string(cr.fit.termination), cr.fit.message));
    }
    cr.kappa50 = runtime::kappa_prime(cr.fit.params, o.s1);
    cr.poor_fit = cr.fit.nrmse > o.poor_fit_nrmse;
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
    previous = cr.fit.params;
    ++done;
    if (o.progress) {
      o.progress(fmt::format("stage 1 [{}/{}] {:<12} NRMSE {:.3f} %  kappa'50 {:.4f}  ({} LM iterations)",
                             done, set.curves.size(), c.label, 100.0 * cr.fit.nrmse, cr.kappa50,
                             cr.fit.iterations));
    }
    r.curves.push_back(std::move(cr));
  }
  std::stable_sort(r.curves.begin(), r.curves.end(),
                   [](const CurveResult& a, const CurveResult& b) { return a.kappa50 < b.kappa50; });
  for (std::size_t j = 1; j < r.curves.size(); ++j) {
    const CurveResult& a = r.curves[j - 1];
    const CurveResult& b = r.curves[j];
    const double scale = std::max(std::fabs(a.kappa50), std::fabs(b.kappa50));
    if (b.kappa50 - a.kappa50 <= 1e-6 * scale) {
      throw InputError(set.file, std::max(a.first_line, b.first_line),
                       fmt::format("curves '{}' (line {}) and '{}' (line {}) have the same "
                                   "kappa'({}) = {:.6f}: the regressions on kappa'50 need distinct "
                                   "values",
                                   a.label, a.first_line, b.label, b.first_line, o.s1, a.kappa50));
    }
  }
}

void regress(CalibrationResult& r, const CalibrationOptions& o) {
  std::vector<double> k50;
  for (const CurveResult& c : r.curves) k50.push_back(c.kappa50);
  for (int i = 0; i < kP; ++i) {
    std::vector<double> qi;
    for (const CurveResult& c : r.curves) qi.push_back(c.fit.params[i]);
    r.stage2[i] = fit::fit_quadratic(k50, qi);
  }
  // The n curves are built "between the original ones": reference curve j sits at
  // k_j = 1 + (n - 1) j / (m - 1), and kappa'50 runs linearly between neighbouring
  // reference curves (for 7 curves and n = 25: the originals at k = 1, 5, ..., 25 and
  // three curves in each gap). kappa'50(k) is then piecewise linear, not linear, in k,
  // which is why the stage-3 quadratics in k are not exact.
  const int n = o.n_curves;
  const int m = static_cast<int>(k50.size());
  auto position = [&](int j) { return 1.0 + (n - 1) * static_cast<double>(j) / (m - 1); };
  std::vector<double> ks;
  for (int k = 1; k <= n; ++k) {
    int j = 0;
    while (j + 2 < m && position(j + 1) <= k) ++j;
    const double t = (k - position(j)) / (position(j + 1) - position(j));
    const double kk50 = k50[static_cast<std::size_t>(j)] + t * (k50[static_cast<std::size_t>(j + 1)] - k50[static_cast<std::size_t>(j)]);
    fit::Params q{};
    for (int i = 0; i < kP; ++i) q[i] = r.stage2[i].eval(kk50);
    r.family_kappa50.push_back(kk50);
    r.family_params.push_back(q);
    ks.push_back(static_cast<double>(k));
  }
  for (int i = 0; i < kP; ++i) {
    std::vector<double> qi;
    for (const fit::Params& q : r.family_params) qi.push_back(q[i]);
    r.stage3[i] = fit::fit_quadratic(ks, qi);
    for (int j = 0; j < runtime::kSubparamsPerParam; ++j) {
      r.calibration.sub[i][j] = r.stage3[i].coeffs[static_cast<std::size_t>(j)];
    }
  }
  r.calibration.n = n;
  r.calibration.s1 = o.s1;
  for (int j = 0; j < m; ++j) r.curves[static_cast<std::size_t>(j)].family_index = position(j);
  if (o.progress) {
    o.progress(fmt::format("stage 2 regressions on kappa'50 and stage 3 ({} curves, regressions on k) done", n));
  }
}

// A parameter that is zero on every curve gives coefficients of the order of rounding;
// they are made exactly zero so that the family keeps the parameter at its bound.
void clean_inert_parameters(CalibrationResult& r) {
  for (int i = 0; i < kP; ++i) {
    const bool all_zero = std::all_of(r.curves.begin(), r.curves.end(),
                                      [&](const CurveResult& c) { return c.fit.params[i] == 0.0; });
    if (!all_zero) continue;
    for (int j = 0; j < runtime::kSubparamsPerParam; ++j) r.calibration.sub[i][j] = 0.0;
    r.stage3[i].coeffs = {0.0, 0.0, 0.0};
    r.stage2[i].coeffs = {0.0, 0.0, 0.0};
  }
}

void check_family(CalibrationResult& r, const CalibrationOptions& o) {
  const auto& cal = r.calibration;
  const double n = static_cast<double>(cal.n);
  FamilyCheck& ch = r.check;
  for (int i = 0; i < kP; ++i) {
    const std::array<double, 3> p{cal.sub[i][0], cal.sub[i][1], cal.sub[i][2]};
    ch.min_param[i] = quadratic_min(p, 1.0, n);
    if (ch.min_param[i] < 0.0) {
      throw CalibrationError(fmt::format(
          "the family breaks Theorem 1, condition 1 (q >= 0): {}(k) reaches {:.6g} on k in [1, {}]",
          runtime::kParamNames[i], ch.min_param[i], cal.n));
    }
  }
  constexpr int kGridK = 481;
  constexpr int kGridS = 101;
  ch.min_slope_term = std::numeric_limits<double>::infinity();
  ch.min_kappa50 = std::numeric_limits<double>::infinity();
  ch.min_dkappa_dk = std::numeric_limits<double>::infinity();
  // Near s = 0 every curve passes through kappa' ~ 0 and the curves cannot be told
  // apart; the run-time look-up refuses slips where the family's spread
  // kappa'(s; q(n)) - kappa'(s; q(1)) is below kDefaultMinSpreadFraction of its spread
  // at s1 (runtime/family.hpp), so the check starts where the runtime's look-ups do.
  auto spread = [&](double s) {
    return runtime::kappa_prime(cal.params_at(n), s) - runtime::kappa_prime(cal.params_at(1.0), s);
  };
  ch.monotone_from_slip = o.s1;
  for (int b = 0; b <= 1000; ++b) {
    const double s = o.s1 * b / 1000.0;
    if (spread(s) >= runtime::kDefaultMinSpreadFraction * spread(o.s1)) {
      ch.monotone_from_slip = s;
      break;
    }
  }
  for (int a = 0; a < kGridK; ++a) {
    const double k = 1.0 + (n - 1.0) * a / (kGridK - 1);
    const fit::Params q = cal.params_at(k);
    const double slope = q.c0 * q.b0 + q.c1 * q.b1;
    ch.min_slope_term = std::min(ch.min_slope_term, slope);
    if (!(slope > 0.0)) {
      throw CalibrationError(fmt::format(
          "the family breaks Theorem 1, condition 2: both exponential terms vanish at k = {:.3f} "
          "(kappa' would not be strictly concave, and the optimum not unique)", k));
    }
    const double k50 = runtime::kappa_prime(q, o.s1);
    ch.min_kappa50 = std::min(ch.min_kappa50, k50);
    if (!(k50 > 0.0)) {
      throw CalibrationError(fmt::format(
          "the family breaks Theorem 1, condition 3: kappa'(s1) = {:.6g} <= 0 at k = {:.3f}", k50, k));
    }
    for (int b = 0; b < kGridS; ++b) {
      const double s = ch.monotone_from_slip + (o.s1 - ch.monotone_from_slip) * b / (kGridS - 1);
      const double d = dkappa_dk(cal, s, k);
      ch.min_dkappa_dk = std::min(ch.min_dkappa_dk, d);
      if (!(d > 0.0)) {
        throw CalibrationError(fmt::format(
            "kappa'(s; q(k)) does not increase with k at s = {:.4f}, k = {:.3f} (d kappa'/dk = {:.3g}): "
            "the look-up from one operating point would be ambiguous",
            s, k, d));
      }
    }
  }
  // The runtime checks the family again when it is made, on its own grid and in its
  // own arithmetic; a header it would refuse is never written.
  const auto family = runtime::Family<double>::make(cal);
  if (!family.ok()) {
    throw CalibrationError(fmt::format("the runtime refuses this family: {} ({})",
                                       runtime::status_message(family.status()), runtime::status_name(family.status())));
  }
  const auto family_f = runtime::Family<float>::make(cal.cast<float>());
  if (!family_f.ok()) {
    throw CalibrationError(fmt::format("the runtime refuses this family in float: {} ({})",
                                       runtime::status_message(family_f.status()), runtime::status_name(family_f.status())));
  }
}

void fit_jointly(const CurveSet& set, CalibrationResult& r, const CalibrationOptions& o) {
  // The first and last curve stay at k = 1 and n, so that the index range keeps its
  // meaning (the softest and the firmest reference soil); the others find their index.
  std::vector<fit::IndexedCurve> curves;
  for (std::size_t j = 0; j < r.curves.size(); ++j) {
    const ReferenceCurve& d = data_of(set, r.curves[j].label);
    curves.push_back({d.slip, d.kappa_prime, r.curves[j].family_index, j > 0 && j + 1 < r.curves.size()});
  }
  r.joint = fit::fit_family(curves, r.paper_calibration);
  if (r.joint.termination != fit::Termination::kConverged) {
    throw CalibrationError(fmt::format("the joint fit of the 15 subparameters did not converge ({}: {})",
                                       fit::to_string(r.joint.termination), r.joint.message));
  }
  for (std::size_t j = 1; j < r.joint.index.size(); ++j) {
    if (!(r.joint.index[j] > r.joint.index[j - 1])) {
      throw CalibrationError(fmt::format(
          "the joint fit put curve '{}' at k = {:.3f}, not above '{}' at k = {:.3f}: the family "
          "would not keep the soils in order; use --method paper",
          r.curves[j].label, r.joint.index[j], r.curves[j - 1].label, r.joint.index[j - 1]));
    }
  }
  r.calibration = r.joint.calibration;
  for (std::size_t j = 0; j < r.curves.size(); ++j) r.curves[j].family_index = r.joint.index[j];
  if (o.progress) {
    o.progress(fmt::format("joint fit of the 15 subparameters: cost {:.6g} -> {:.6g} in {} iterations",
                           r.joint.initial_cost, r.joint.final_cost, r.joint.iterations));
  }
}

// The figures of the final family: its kappa'50 range and each curve's family NRMSE.
void finish_family(const CurveSet& set, CalibrationResult& r) {
  const double n = static_cast<double>(r.calibration.n);
  r.kappa50_first = runtime::kappa_prime(r.calibration.params_at(1.0), r.options.s1);
  r.kappa50_last = runtime::kappa_prime(r.calibration.params_at(n), r.options.s1);
  for (CurveResult& c : r.curves) {
    const ReferenceCurve& d = data_of(set, c.label);
    c.family_nrmse = fit::curve_nrmse(r.calibration.params_at(c.family_index), d.slip, d.kappa_prime);
  }
}

}  // namespace

const char* to_string(Method m) noexcept { return m == Method::kJoint ? "joint" : "paper"; }

CalibrationResult calibrate(const CurveSet& set, const CalibrationOptions& options) {
  if (options.n_curves < 3) throw std::invalid_argument("calibrate: n_curves must be at least 3");
  if (!(options.s1 > 0.0 && options.s1 <= 1.0)) throw std::invalid_argument("calibrate: s1 must be in (0, 1]");
  CalibrationResult r;
  r.input_file = set.file;
  r.input_sha256 = set.sha256;
  r.input_name = std::filesystem::path(set.file).filename().string();
  r.options = options;
  fit_stage1(set, options, r);
  regress(r, options);
  clean_inert_parameters(r);
  r.paper_calibration = r.calibration;
  const std::vector<CurveResult> paper_curves = r.curves;
  if (options.method == Method::kJoint) {
    // The joint fit has no constraint that keeps the family usable; a family it makes
    // that the checks refuse gives way to the three stages' family, with the reason.
    try {
      fit_jointly(set, r, options);
      finish_family(set, r);
      check_family(r, options);
      return r;
    } catch (const CalibrationError& e) {
      r.warnings.push_back(std::string("the joint family was refused (") + e.what() +
                           "); the three stages' family is used instead");
      r.options.method = Method::kPaper;
      r.calibration = r.paper_calibration;
      r.curves = paper_curves;
      if (options.progress) options.progress("joint family refused; falling back to the three stages' family");
    }
  }
  finish_family(set, r);
  check_family(r, options);
  return r;
}

}  // namespace traction::calib
