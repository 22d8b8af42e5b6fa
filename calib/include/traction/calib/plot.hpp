#pragma once
// Figures through gnuplot (Debian package gnuplot-nox). A figure is described as data
// (series of points, lines, bands) and rendered by writing one self-contained gnuplot
// script, with the data inlined as datablocks, and running gnuplot on it in a private
// temporary directory under fixed file names; every title reaches gnuplot as a string
// with octal escapes, so no label or path can end it. The image and its script (same
// name, extension .gp, so that a user can restyle a figure without rerunning the tool)
// are outputs of the run: staged into the current OutputSet (atomic_file.hpp).
//
// Example:
//   traction::calib::Figure fig{"Fitted curves", "slip s [-]", "kappa' [-]"};
//   fig.series.push_back({"B_n = 7", xs, ys, traction::calib::Style::kPoints});
//   traction::calib::render(fig, "plots/fits.png");

#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace traction::calib {

// kMarkers / kOpenMarkers: large filled / open circles for a few marked values (e.g.
// simulated beside published); kErrorBars: points with vertical bars
// of half-width z; kImage: a regular grid of (x, y) cells coloured by z on the figure's
// palette, NaN cells left blank.
enum class Style { kLines, kPoints, kLinesPoints, kBand, kDashed, kMarkers, kOpenMarkers, kErrorBars, kImage };

struct Series {
  Series() = default;
  Series(std::string t, std::vector<double> xs, std::vector<double> ys, Style st = Style::kLines,
         std::vector<double> high = {}, int c = 0)
      : title(std::move(t)), x(std::move(xs)), y(std::move(ys)), style(st), y_high(std::move(high)), color(c) {}

  std::string title;  // legend entry; empty for none
  std::vector<double> x;
  std::vector<double> y;  // for kBand: lower edge
  Style style = Style::kLines;
  std::vector<double> y_high;  // kBand only: upper edge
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
  bool legend_outside = false;
  std::string extra;  // raw gnuplot commands added before the plot (arrows, ranges, key)
  // The palette's range (for Series::palette and kImage); a colour bar titled cb_label
  // is drawn when cb_label is not empty.
  double cb_lo = 0.0, cb_hi = 1.0;
  std::string cb_label;
  std::vector<std::string> notes;  // text written across the middle of the panel
};

// Slip is shown in percent in every figure (axis "slip (%)") while files of data keep
// fractions: 100 x each value.
std::vector<double> percent(const std::vector<double>& fractions);

// Renders fig to `out` (.png via pngcairo, .svg via svg), written as by
// write_file_atomically. Throws std::runtime_error when gnuplot is missing or fails (the
// message says how to install it) or when an output check fails.
void render(const Figure& fig, const std::filesystem::path& out);

// Several figures stacked in one image (gnuplot multiplot), rows x 1, with the same
// left and right margins, so that panels over the same x range line up.
void render_stack(const std::vector<Figure>& figs, const std::filesystem::path& out);

// Figures in a grid of rows x cols panels (row by row), margins aligned as above.
void render_grid(const std::vector<Figure>& figs, int rows, int cols, const std::filesystem::path& out);

}  // namespace traction::calib
