#include "pipeline_internal.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace traction::calib::detail {

void regress(CalibrationResult& r, const CalibrationOptions& o) {
  // k50: kappa'50, or the levels where kappa'50 does not order the curves.
  std::vector<double> k50;
  for (const CurveResult& c : r.curves) k50.push_back(c.stage2_x);
  for (int i = 0; i < runtime::kParamCount; ++i) {
    std::vector<double> qi;
    for (const CurveResult& c : r.curves) qi.push_back(c.stage1[i]);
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
    for (int i = 0; i < runtime::kParamCount; ++i) q[i] = r.stage2[i].eval(kk50);
    r.family_kappa_at_s1.push_back(kk50);
    r.family_params.push_back(q);
    ks.push_back(static_cast<double>(k));
  }
  for (int i = 0; i < runtime::kParamCount; ++i) {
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

bool fixed_by_user(const CalibrationResult& r, int i) {
  return r.options.fit.fixed[i] && runtime::model_fits(r.options.model, i);
}

bool constant_row(const CalibrationResult& r, int i, double& v) {
  if (fixed_by_user(r, i)) {
    v = *r.options.fit.fixed[i];
    return true;
  }
  v = 0.0;
  return std::all_of(r.curves.begin(), r.curves.end(), [&](const CurveResult& c) { return c.fit.params[i] == 0.0; });
}

// Such a parameter gives regression coefficients of (v, 0, 0) plus rounding; they are
// made exact so that every family keeps the parameter at its value.
void clean_constant_parameters(CalibrationResult& r) {
  for (int i = 0; i < runtime::kParamCount; ++i) {
    double v = 0.0;
    if (!constant_row(r, i, v)) continue;
    r.calibration.sub[i][0] = v;
    for (int j = 1; j < runtime::kSubparamsPerParam; ++j) r.calibration.sub[i][j] = 0.0;
    r.stage3[i].coeffs = {v, 0.0, 0.0};
    r.stage2[i].coeffs = {v, 0.0, 0.0};
  }
}

}  // namespace traction::calib::detail
