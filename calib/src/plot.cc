#include "traction/calib/plot.hpp"

#include <fmt/format.h>

#include <sys/wait.h>

#include <cstdio>
#include <stdexcept>
#include <string>

#include "traction/calib/atomic_file.hpp"

namespace traction::calib {

namespace {

// gnuplot single-quoted strings take everything literally except the quote itself,
// which is doubled; newlines would end the command, so they become spaces.
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else if (c == '\n' || c == '\r') out += ' ';
    else out += c;
  }
  return out + "'";
}

// For the shell command line: POSIX single quotes, with ' written as '\''.
std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
}

std::string terminal_for(const std::filesystem::path& out, int rows) {
  const std::string ext = out.extension().string();
  const int height = rows == 1 ? 650 : 380 * rows + 60;
  if (ext == ".svg") return fmt::format("set terminal svg size 1000,{} dynamic noenhanced font 'Sans,12'", height);
  if (ext == ".png") return fmt::format("set terminal pngcairo size 1000,{} noenhanced font 'Sans,11'", height);
  throw std::runtime_error(out.string() + ": plots are written as .png or .svg");
}

std::string style_clause(Style st) {
  switch (st) {
    case Style::kLines: return "with lines lw 2";
    case Style::kPoints: return "with points pt 7 ps 0.6";
    case Style::kLinesPoints: return "with linespoints lw 1.5 pt 7 ps 0.6";
    case Style::kImpulses: return "with impulses lw 2";
    case Style::kBand: return "with filledcurves fs transparent solid 0.25 noborder";
    case Style::kDashed: return "with lines lw 1.5 dt 2";
  }
  return "with lines";
}

void append_figure(std::string& gp, const Figure& fig, int& block) {
  gp += "set title " + quoted(fig.title) + "\n";
  gp += "set xlabel " + quoted(fig.xlabel) + "\n";
  gp += "set ylabel " + quoted(fig.ylabel) + "\n";
  gp += "set grid\n";
  gp += fig.legend_outside ? "set key outside right top\n" : "set key left top\n";
  std::string plot = "plot ";
  bool any = false;
  for (const Series& s : fig.series) {
    if (s.x.empty()) continue;
    const int id = block++;
    gp += fmt::format("$d{} << EOD\n", id);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (s.style == Style::kBand) {
        gp += fmt::format("{} {} {}\n", s.x[i], s.y[i], s.y_high[i]);
      } else {
        gp += fmt::format("{} {}\n", s.x[i], s.y[i]);
      }
    }
    gp += "EOD\n";
    plot += any ? ", " : "";
    plot += fmt::format("$d{} using 1:2{} {}{} {}", id, s.style == Style::kBand ? ":3" : "",
                        style_clause(s.style), s.color > 0 ? fmt::format(" lc {}", s.color) : "",
                        s.title.empty() ? "notitle" : "title " + quoted(s.title));
    any = true;
  }
  gp += fig.extra;
  if (!fig.extra.empty() && fig.extra.back() != '\n') gp += "\n";
  gp += any ? plot + "\n" : "set key off\nplot NaN notitle\n";
  gp += "unset title\nunset label\nunset arrow\nset autoscale\n";
}

void run(const std::string& script, const std::filesystem::path& out) {
  std::filesystem::path gp_path = out;
  gp_path.replace_extension(".gp");
  // The kept script writes the final name; the run itself writes a temporary name that
  // is renamed on success, so a failed run leaves the previous image in place.
  write_file_atomically(gp_path, "set output " + quoted(out.filename().string()) + "\n" + script);
  const std::string tmp = out.string() + ".tmp";
  // gnuplot's chatter goes to a log, not to our stdout (which may carry JSON); the log
  // is shown only when gnuplot fails.
  const std::string log = out.string() + ".log";
  const std::string cmd = "gnuplot >" + shell_quoted(log) + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "w");
  if (pipe == nullptr) throw std::runtime_error("cannot start gnuplot: apt-get install gnuplot-nox");
  const std::string full = "set output " + quoted(tmp) + "\n" + script;
  std::fwrite(full.data(), 1, full.size(), pipe);
  const int status = ::pclose(pipe);
  std::string messages;
  if (std::FILE* f = std::fopen(log.c_str(), "r")) {
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && messages.size() < 4000) messages.append(buf, n);
    std::fclose(f);
  }
  std::remove(log.c_str());
  if (status != 0) {
    std::remove(tmp.c_str());
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
      throw std::runtime_error("plots need gnuplot: apt-get install gnuplot-nox (script kept at " +
                               gp_path.string() + ")");
    }
    throw std::runtime_error("gnuplot failed on " + gp_path.string() + ":\n" + messages);
  }
  std::filesystem::rename(tmp, out);
}

}  // namespace

void render(const Figure& fig, const std::filesystem::path& out) { render_stack({fig}, out); }

void render_stack(const std::vector<Figure>& figs, const std::filesystem::path& out) {
  const int rows = static_cast<int>(figs.size());
  std::string gp = terminal_for(out, rows) + "\n";
  if (rows > 1) gp += fmt::format("set multiplot layout {},1\n", rows);
  int block = 0;
  for (const Figure& f : figs) append_figure(gp, f, block);
  if (rows > 1) gp += "unset multiplot\n";
  run(gp, out);
}

}  // namespace traction::calib
