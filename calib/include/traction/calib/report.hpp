#pragma once
// What a calibration run tells a person: the JSON report (`--report`), the figures
// (`--plots`, the paper's Figs. 5 and 6 plus residuals) with their data as CSV, and the
// short summary printed on stdout.
//
// Example:
//   auto r = traction::calib::calibrate(set);
//   std::string json = traction::calib::calibration_report(r).dump(2);
//   traction::io::OutputSet out;
//   traction::calib::write_calibration_plots(r, set, "plots", traction::io::Staging(out));
//   out.commit();

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "traction/calib/pipeline.hpp"
#include "traction/io/plot.hpp"

namespace traction::calib {

// Keys: input, curves (label, kappa_at_s1, params, nrmse, family_index, family_nrmse,
// std_error, at_bound, fit), regression_on_kappa_at_s1_nrmse (stage 2, the regressions on
// kappa'50), regression_on_k_nrmse (stage 3, the regressions on k), each per parameter as a fraction or null when undefined,
// n_curves, subparameters, kappa_at_s1_range, family_check, warnings, published.
nlohmann::json calibration_report(const CalibrationResult& r);

// Human summary: per-curve fit quality (NRMSE, R^2, adjusted R^2, reduced chi^2) and
// the regression NRMSE beside the paper's, ending with the run's warnings.
std::string calibration_summary(const CalibrationResult& r);

// R^2, adjusted R^2 and reduced chi^2 as report keys {r2, adjusted_r2, reduced_chi2}
// (null where undefined) and as one line of text.
nlohmann::json goodness_json(const fit::GoodnessOfFit& g);
std::string goodness_text(const fit::GoodnessOfFit& g);

// A curve fit's 95 % confidence and prediction bands (fit::curve_band) at kBandPoints + 1
// slips over [0, s1], as the report's key band95 {slip, fit, std_error, confidence,
// prediction} (pairs [lo, hi]); null without a covariance.
inline constexpr int kBandPoints = 50;
nlohmann::json band_json(const fit::CurveFitSummary& f, double s1);

// fits (points, fitted curves with their 95 % confidence and prediction bands,
// residuals; a refused run's named curves circled and the slips of the fault marked),
// family (the n-curve family over the reference points), parameters (each parameter
// against kappa'50 with its quadratic), one image per format, and fits.csv /
// family.csv with the plotted numbers. Legends list the curves in the file's order.
// Creates `dir`; every file and directory is staged through `to`.
void write_calibration_plots(const CalibrationResult& r, const CurveSet& set, const std::filesystem::path& dir,
                             const io::Staging& to, const io::ImageFormats& formats = {io::ImageFormat::kPng});

// The names of every file write_calibration_plots may write in its folder for these
// formats, so that a command checks them all before the work.
std::vector<std::string> calibration_plot_files(const io::ImageFormats& formats = {io::ImageFormat::kPng});

}  // namespace traction::calib
