// calibrate setpoint-plots: the set-point against the strategy sigma for a few soils of
// a family (the paper's Fig. 10) and a map of the set-point over (slip, kappa), as PNG
// (gnuplot) with the data as CSV beside them. It runs exactly the runtime's code in
// double (setpoint_answer.hpp); nothing here re-implements it.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "calibration_source.hpp"
#include "commands.hpp"
#include "traction/calib/setpoint_answer.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/io/plot.hpp"
#include "traction/io/provenance.hpp"

namespace traction::cli {

namespace {

namespace rt = traction::runtime;

void write_csv(const std::filesystem::path& path, const std::string& header, const std::vector<std::string>& rows,
               const io::Provenance& made_by, const io::Staging& to) {
  std::string text = io::provenance_comment(made_by) + "# slips, set-points, s0 and eta_t as fractions (0.12 = 12 %)\n" +
                     header + "\n";
  for (const std::string& r : rows) text += r + "\n";
  to.write(path, text);
}

// The two figures; each is written as NAME.csv, its images (--plot-format) and NAME.gp,
// checked before the work.
constexpr const char kSigmaFigure[] = "setpoint_vs_sigma";
constexpr const char kMapFigure[] = "setpoint_map";

// Maps stacked in one setpoint_map image; more would be too small to read.
constexpr std::size_t kMaxMaps = 8;

std::string cell(double x) { return std::isfinite(x) ? fmt::format("{}", x) : std::string(); }

// 1. Set-point and efficiency against sigma for five soils of the family.
void sigma_figure(const rt::Family<double>& family, const SetpointPlotsArgs& args, const std::filesystem::path& dir,
                  const io::Staging& to, const io::ImageFormats& formats) {
  const double n = family.size(), s1 = family.slip_max();
  const rt::SetpointOptions<double> so;
  io::Figure sp{fmt::format("Optimal set-point against σ (ρ_e = {}, ρ_i = {}; σ = 0: efficiency … 1: pull)",
                               args.rho_e, args.rho_i),
                   io::axis::kSigma, io::axis::kSetpoint};
  io::Figure eff{"Traction efficiency at the set-point", io::axis::kSigma, io::axis::kEtaT};
  sp.legend_outside = eff.legend_outside = true;
  // Soils coloured by k on the palette of family.png.
  sp.cb_lo = eff.cb_lo = 1.0;
  sp.cb_hi = eff.cb_hi = n;
  std::vector<std::string> rows;
  for (double frac : {0.0, 0.25, 0.5, 0.75, 1.0}) {
    const double k = 1.0 + frac * (n - 1.0);
    const rt::CurveParams<double> q = family.params_at(k);
    io::Series line;
    line.title = fmt::format("k = {:g}, κ′(s_1) = {:.3f}", k, rt::kappa_prime(q, s1));
    line.palette = k;
    io::Series line_eff;
    line_eff.title = line.title;
    line_eff.palette = k;
    for (int i = 0; i <= 100; ++i) {
      const double sigma = i / 100.0;
      const auto r = rt::optimal_setpoint(
          rt::SetpointInput<double>{q, args.rho_e, args.rho_i, sigma, s1}, so);
      rows.push_back(fmt::format("{},{},{},{},{},{},{},{},{}", k, args.rho_e, args.rho_i, sigma,
                                 rt::status_name(r.status), cell(r.setpoint), cell(r.s0),
                                 cell(r.kappa), cell(r.efficiency)));
      if (r.status != rt::Status::kOk) continue;
      line.x.push_back(sigma);
      line.y.push_back(100.0 * r.setpoint);
      line_eff.x.push_back(sigma);
      line_eff.y.push_back(100.0 * r.efficiency);
    }
    sp.series.push_back(line);
    eff.series.push_back(line_eff);
  }
  // The search ends at s1: where the curves run flat at its height, the set-point is clipped.
  sp.extra = fmt::format("set yrange [0:{0}]\n"
                         "set arrow from graph 0,first {1} to graph 1,first {1} nohead dt 3 lc rgb 'gray40'\n"
                         "set label 's_1 = {1:g} %: set-points at this line are clipped' at graph 0.02,first {1} "
                         "offset 0,-0.9 left front\n",
                         100.0 * s1 * 1.05, 100.0 * s1);
  write_csv(dir / (std::string(kSigmaFigure) + ".csv"), "k,rho_e,rho_i,sigma,status,setpoint,s0,kappa,eta_t", rows, args.provenance,
            to);
  io::render_stack({sp, eff}, dir / kSigmaFigure, to, formats);
}

// 2. The set-point over estimated operating points (slip, kappa) for one rho_e and each
//    sigma, on a continuous colour scale with a colour bar; blank where the runtime
//    answers UPD_CON = 0.
void map_figure(const rt::Family<double>& family, const SetpointPlotsArgs& args, const std::filesystem::path& dir,
                const io::Staging& to, const io::ImageFormats& formats) {
  const double n = family.size(), s1 = family.slip_max();
  const rt::SetpointOptions<double> so;
  const int ns = 201, nk = 161;
  const double kappa_lo = rt::kappa_prime(family.params_at(1.0), 0.0) - args.rho_e - 0.05;
  const double kappa_hi = rt::kappa_prime(family.params_at(n), s1) - args.rho_e + 0.05;
  std::vector<io::Figure> maps;
  std::vector<std::string> rows;
  for (double sigma : args.map_sigma) {
    io::Series image{"", {}, {}, io::Style::kImage};
    // Cells whose set-point is the search's upper end s1 (within kClipped): the optimum
    // lies at or beyond s1 and the runtime answers s1. Marked on every 8th cell each way.
    io::Series clipped{fmt::format("set-point clipped at s_1 = {:g} %", 100.0 * s1), {}, {}, io::Style::kPoints, {}, 7};
    constexpr double kClipped = 1e-4;
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < ns; ++i) {
      for (int j = 0; j < nk; ++j) {
        const double s = s1 * i / (ns - 1);
        const double kappa = kappa_lo + (kappa_hi - kappa_lo) * j / (nk - 1);
        const calib::Answer a = calib::answer(family, s, kappa, args.rho_e, args.rho_i, sigma,
                                rt::LookupMethod::kHalley, so);
        const bool ok = a.status == rt::Status::kOk;
        rows.push_back(fmt::format("{},{},{},{},{},{},{}", sigma, s, kappa, ok ? 1 : 0,
                                   rt::status_name(a.status),
                                   a.lookup.upd_con() ? cell(a.lookup.index) : "",
                                   ok ? cell(a.setpoint.setpoint) : ""));
        image.x.push_back(100.0 * s);
        image.y.push_back(kappa);
        image.z.push_back(ok ? 100.0 * a.setpoint.setpoint : NAN);  // NaN: a blank cell
        if (ok) lo = std::min(lo, 100.0 * a.setpoint.setpoint), hi = std::max(hi, 100.0 * a.setpoint.setpoint);
        if (ok && a.setpoint.setpoint >= s1 - kClipped && i % 8 == 0 && j % 8 == 0) {
          clipped.x.push_back(100.0 * s);
          clipped.y.push_back(kappa);
        }
      }
    }
    io::Figure map{fmt::format("Set-point over the estimated (s, κ), σ = {}; blank: {} = 0", sigma, io::plain("UPD_CON")),
                      io::axis::kSlip, io::axis::kKappa};
    // The legend in the blank corner below curve k = 1 (no answer there), the colour bar
    // at the right.
    map.extra = "set key right bottom opaque box samplen 2 spacing 0.9\n";
    map.cb_label = io::axis::kSetpoint;
    if (lo <= hi) {
      // A colour bar needs a range; a constant set-point (all clipped) gets one point.
      map.cb_lo = hi - lo > 0.01 ? lo : lo - 0.5;
      map.cb_hi = hi - lo > 0.01 ? hi : hi + 0.5;
      map.series.push_back(image);
    }
    for (double k : {1.0, n}) {
      io::Series edge;
      edge.title = fmt::format("curve k = {:g}", k);
      for (int i = 0; i <= 100; ++i) {
        const double s = s1 * i / 100;
        edge.x.push_back(100.0 * s);
        edge.y.push_back(family.kappa_prime(k, s) - args.rho_e);
      }
      map.series.push_back(edge);
    }
    io::Series threshold;
    threshold.title = fmt::format("min. slip {:.2f} %", 100 * family.min_slip());
    threshold.color = 8;
    threshold.x = {100 * family.min_slip(), 100 * family.min_slip()};
    threshold.y = {kappa_lo, kappa_hi};
    threshold.style = io::Style::kDashed;
    map.series.push_back(threshold);
    map.extra += fmt::format("set xrange [0:{}]\nset yrange [{}:{}]\n", 100 * s1, kappa_lo, kappa_hi);
    if (clipped.x.empty()) {
      map.title += fmt::format("; none clipped at s_1 = {:g} %", 100.0 * s1);
    } else {
      map.series.push_back(clipped);
    }
    maps.push_back(map);
  }
  write_csv(dir / (std::string(kMapFigure) + ".csv"), "sigma,slip,kappa,upd_con,status,index,setpoint", rows, args.provenance,
            to);
  io::render_stack(maps, dir / kMapFigure, to, formats);
}

}  // namespace

int run_setpoint_plots(const SetpointPlotsArgs& args) {
  try {
    if (args.map_sigma.size() > kMaxMaps) {
      throw std::invalid_argument(fmt::format("--map-sigma: at most {} maps fit in one figure, got {}", kMaxMaps,
                                              args.map_sigma.size()));
    }
    const std::filesystem::path dir = args.plots;
    // One transaction: the figures and tables are staged and renamed into place together.
    io::OutputSet outputs;
    if (!args.calibration.empty()) outputs.add_input(args.calibration);  // no figure may replace it
    // load_calibration refuses a family the runtime rejects, before any output is made.
    const rt::Family<double> family = rt::Family<double>::make(load_calibration(args.calibration).calibration);
    outputs.make_directory(dir);
    const io::ImageFormats formats = io::parse_image_formats(args.plot_format);
    for (const char* name : {kSigmaFigure, kMapFigure}) {
      outputs.check(dir / (std::string(name) + ".csv"));
      for (const std::string& file : io::figure_files(name, formats)) outputs.check(dir / file);
    }
    sigma_figure(family, args, dir, io::Staging(outputs), formats);
    map_figure(family, args, dir, io::Staging(outputs), formats);
    outputs.commit();

    if (!args.quiet) std::printf("calibrate setpoint-plots: wrote %s/{%s,%s}.{%s,csv,gp}\n", dir.string().c_str(),
                                 kSigmaFigure, kMapFigure, args.plot_format.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace traction::cli
