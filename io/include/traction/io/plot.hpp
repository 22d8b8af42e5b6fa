#pragma once
// Figures through gnuplot (Debian package gnuplot-nox). A figure is described as data
// (series of points, lines, bands) and rendered by writing one self-contained gnuplot
// script, with the data inlined as datablocks, and running gnuplot on it in a private
// temporary directory under fixed file names; every title reaches gnuplot as a string
// with octal escapes, so no label or path can end it. The image and its script (same
// name, extension .gp, so that a user can restyle a figure without rerunning the tool)
// are outputs of the run: staged into the current OutputSet (atomic_file.hpp).
//
// Texts (titles, axis labels, legend entries, notes) are gnuplot enhanced text in UTF-8:
// "η_t" sets t as a subscript, "P_{tr}" a longer one. Text from the user (curve labels,
// soil names, file names) goes through plain(), so that its _ ^ { } @ & ~ stay literal.
// Axis labels are the constants of `axis` below: one symbol and one unit style, SI,
// slip and η_t in percent, in every figure.
//
// Example:
//   traction::io::Figure fig{"Fitted curves", traction::io::axis::kSlip, traction::io::axis::kKappaPrime};
//   fig.series.push_back({traction::io::plain(label), xs, ys, traction::io::Style::kPoints});
//   traction::io::OutputSet out;
//   traction::io::render(fig, "plots/fits", traction::io::Staging(out),
//                        {traction::io::ImageFormat::kPng, traction::io::ImageFormat::kPdf});
//   out.commit();

#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "traction/io/atomic_file.hpp"

namespace traction::io {

// The axis labels of every figure: symbol [unit]. Slip and η_t are shown in percent
// (data files keep fractions), the ratios κ, κ′, ρ_e and σ as fractions ([-]).
namespace axis {
inline constexpr const char* kSlip = "slip s [%]";
inline constexpr const char* kKappaPrime = "κ′ [-]";
inline constexpr const char* kKappa = "κ [-]";
inline constexpr const char* kKappaAtS1 = "κ′(50 %) [-]";
inline constexpr const char* kEtaT = "η_t [%]";
inline constexpr const char* kRhoE = "ρ_e [-]";
inline constexpr const char* kSigma = "σ [-]";
inline constexpr const char* kTime = "t [s]";
inline constexpr const char* kSpeed = "v [m/s]";
inline constexpr const char* kTorque = "M_d [N m]";
inline constexpr const char* kSetpoint = "set-point s* [%]";
}  // namespace axis

// Text shown as it is in enhanced text: \ before each of _ ^ { } @ & ~ and \.
std::string plain(std::string_view text);

// The image formats of --plot-format, through gnuplot's cairo terminals (pngcairo,
// pdfcairo) and its svg terminal; every image is checked complete before it is
// committed: PNG to its IEND chunk, SVG to </svg>, PDF to %%EOF.
enum class ImageFormat { kPng, kSvg, kPdf };
using ImageFormats = std::vector<ImageFormat>;
const char* extension(ImageFormat f) noexcept;  // ".png", ".svg", ".pdf"
// "png,svg,pdf" (any order and case, no repeats); std::invalid_argument naming the bad
// entry and the choices.
ImageFormats parse_image_formats(std::string_view list);
// The files render() writes for the image `stem` (its extension replaced): one per
// format, then the gnuplot script (stem.gp), as file names without directories.
std::vector<std::string> figure_files(const std::string& stem, const ImageFormats& formats);

// kMarkers / kOpenMarkers: large filled / open circles for a few marked values (e.g.
// simulated beside published); kErrorBars: points with vertical bars
// of half-width z; kImage: a regular grid of (x, y) cells coloured by z on the figure's
// palette, NaN cells left blank.
// kBand / kLightBand: a filled band between y and y_high, the light one for a wider band
// drawn behind a narrower one.
enum class Style { kLines, kPoints, kLinesPoints, kBand, kLightBand, kDashed, kMarkers, kOpenMarkers, kErrorBars, kImage };

struct Series {
  Series() = default;
  Series(std::string t, std::vector<double> xs, std::vector<double> ys, Style st = Style::kLines,
         std::vector<double> high = {}, int c = 0)
      : title(std::move(t)), x(std::move(xs)), y(std::move(ys)), style(st), y_high(std::move(high)), color(c) {}

  std::string title;  // legend entry; empty for none
  std::vector<double> x;
  std::vector<double> y;  // for kBand, kLightBand: lower edge
  Style style = Style::kLines;
  std::vector<double> y_high;  // kBand, kLightBand only: upper edge
  int color = 0;               // gnuplot line type colour 1, 2, ...; 0: next in turn
  std::vector<double> z;       // kErrorBars: bar half-width; kImage: the value coloured
  // Colour from the figure's continuous palette at this value (Figure::cb_range), in
  // place of `color`: curves of a family coloured by their index, or many curves whose
  // colours must not repeat. NaN: `color`.
  double palette = std::numeric_limits<double>::quiet_NaN();
};

struct Figure {
  Figure() = default;
  Figure(std::string t, std::string x, std::string y)
      : title(std::move(t)), xlabel(std::move(x)), ylabel(std::move(y)) {}

  std::string title;
  std::string xlabel;
  std::string ylabel;
  std::vector<Series> series;
  bool legend_outside = false;  // legend right of the plot area, off the data
  std::string extra;  // raw gnuplot commands added before the plot (arrows, ranges, key)
  // The palette's range (for Series::palette and kImage); a colour bar titled cb_label
  // is drawn when cb_label is not empty.
  double cb_lo = 0.0, cb_hi = 1.0;
  std::string cb_label;
  std::vector<std::string> notes;  // text written across the middle of the panel
};

// Slip and η_t are shown in percent in every figure (axis::kSlip, axis::kEtaT) while
// files of data keep fractions: 100 x each value.
std::vector<double> percent(const std::vector<double>& fractions);

// gnuplot commands for at most max_ticks round tick marks over [lo, hi] on `axis` ("x"
// or "y"), with as many decimals as the step needs: readable on a narrow range.
std::string ticks(const char* axis, double lo, double hi, int max_ticks);

// Renders fig to `out` with its extension replaced by each format's (figure_files), and
// the script of the first format as `out`.gp, all staged through `to`.
// Returns the paths written. Throws std::runtime_error when gnuplot is missing or fails
// (the message says how to install it) or when an output check fails.
std::vector<std::filesystem::path> render(const Figure& fig, const std::filesystem::path& out, const Staging& to,
                                          const ImageFormats& formats = {ImageFormat::kPng});

// Several figures stacked in one image (gnuplot multiplot), rows x 1, with the same
// left and right margins, so that panels over the same x range line up.
std::vector<std::filesystem::path> render_stack(const std::vector<Figure>& figs, const std::filesystem::path& out,
                                                const Staging& to, const ImageFormats& formats = {ImageFormat::kPng});

// Figures in a grid of rows x cols panels (row by row), margins aligned as above.
std::vector<std::filesystem::path> render_grid(const std::vector<Figure>& figs, int rows, int cols,
                                               const std::filesystem::path& out, const Staging& to,
                                               const ImageFormats& formats = {ImageFormat::kPng});

}  // namespace traction::io
