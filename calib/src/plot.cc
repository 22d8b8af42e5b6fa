#include "traction/calib/plot.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "traction/calib/atomic_file.hpp"

namespace traction::calib {

namespace {

// gnuplot double-quoted strings with every byte outside a small safe set written as an
// octal escape: no label or file name can end the string, start a command substitution
// (`) or a macro (@), whatever it holds. (gnuplot 5.4 misreads a doubled quote '' next to
// another one in single-quoted strings, so those are not used.)
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (std::isalnum(c) || (c != 0 && std::strchr(" .,_-:;()[]=+/%*<>!?", c) != nullptr)) {
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      out += ' ';  // a line break or control character in a title
    } else {
      out += fmt::format("\\{:03o}", c);
    }
  }
  return out + "\"";
}

std::string terminal_for(const std::filesystem::path& out, int rows) {
  const std::string ext = out.extension().string();
  const int height = rows == 1 ? 650 : 380 * rows + 60;
  if (ext == ".svg") return fmt::format("set terminal svg size 1000,{} dynamic noenhanced font \"Sans,12\"", height);
  if (ext == ".png") return fmt::format("set terminal pngcairo size 1000,{} noenhanced font \"Sans,11\"", height);
  throw std::runtime_error(out.string() + ": plots are written as .png or .svg");
}

std::string style_clause(Style st) {
  switch (st) {
    case Style::kLines: return "with lines lw 2";
    case Style::kPoints: return "with points pt 7 ps 0.6";
    case Style::kLinesPoints: return "with linespoints lw 1.5 pt 7 ps 0.6";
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

// gnuplot runs in a private directory (mkdtemp, mode 0700) on a script with fixed file
// names, so no user path reaches it; the image and the script are then staged as outputs
// (write_file_atomically), part of the run's transaction.
void run(const std::string& script, const std::filesystem::path& out) {
  namespace fs = std::filesystem;
  std::string tmpl = (fs::temp_directory_path() / "traction-plot.XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr) {
    throw std::runtime_error(std::string("cannot create a private directory for gnuplot: ") + std::strerror(errno));
  }
  const fs::path dir(tmpl);
  struct Remover {
    fs::path dir;
    ~Remover() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } remover{dir};
  const std::string image = "figure" + out.extension().string();
  {
    OutputSet private_script;  // its own transaction, not the run's
    private_script.stage(dir / "figure.gp", "set output " + quoted(image) + "\n" + script);
    private_script.commit();
  }
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("cannot start gnuplot: ") + std::strerror(errno));
  if (pid == 0) {
    // gnuplot's chatter goes to a log, not to our stdout (which may carry JSON); the log
    // is shown only when gnuplot fails.
    const int log = ::open((dir / "gnuplot.log").c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (log < 0 || null < 0 || ::chdir(dir.c_str()) != 0 || ::dup2(null, 0) < 0 || ::dup2(log, 1) < 0 ||
        ::dup2(log, 2) < 0) {
      ::_exit(126);
    }
    ::execlp("gnuplot", "gnuplot", "figure.gp", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error(std::string("waiting for gnuplot: ") + std::strerror(errno));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
      throw std::runtime_error("plots need gnuplot: apt-get install gnuplot-nox");
    }
    std::string messages;
    try {
      messages = read_input_file((dir / "gnuplot.log").string(), std::size_t{1} << 20).substr(0, 4000);
    } catch (const std::exception&) {
    }
    throw std::runtime_error("gnuplot failed on the figure " + out.string() + ":\n" + messages);
  }
  const std::string bytes = read_input_file((dir / image).string());
  fs::path gp_path = out;
  gp_path.replace_extension(".gp");
  // The kept script, beside the image, writes the image's own name.
  write_file_atomically(out, bytes);
  write_file_atomically(gp_path, "set output " + quoted(out.filename().string()) + "\n" + script);
}

}  // namespace

std::vector<double> percent(const std::vector<double>& fractions) {
  std::vector<double> out;
  out.reserve(fractions.size());
  for (double f : fractions) out.push_back(100.0 * f);
  return out;
}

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
