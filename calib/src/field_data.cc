#include "traction/calib/field_data.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "csv_support.hpp"
#include "traction/calib/atomic_file.hpp"
#include "traction/runtime/constants.hpp"

namespace traction::calib {

namespace {

namespace rt = traction::runtime;

constexpr double kMaxAbsKappa = rt::kMaxAbsKappaInput;  // a reader's limit: constants.hpp
constexpr double kSampleJitter = 0.1;     // relative deviation of an interval from T_s
constexpr double kMaxUnevenShare = 0.01;  // share of such intervals a log may have
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kPointsHeader = "slip,kappa[,weight]";

const char* next_line(io::LineReader& lines, const std::string& path) {
  try {
    return lines.next_line();
  } catch (const io::error::base& e) {
    csv::rethrow(e, path, lines.get_file_line(), kPointsHeader);
  }
}

// Column names of the first line that is neither blank nor a '#' comment.
std::vector<std::string> header_names(const std::string& path, std::uint64_t limit) {
  io::LineReader lines(path, csv::stream(path, limit));
  while (const char* raw = next_line(lines, path)) {
    const std::string line = raw;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> names;
    std::istringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      const auto b = cell.find_first_not_of(" \t\r\"");
      const auto e = cell.find_last_not_of(" \t\r\"");
      names.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
    }
    return names;
  }
  return {};
}

// Lines of the file, an upper bound of its data rows (to reserve the point arrays once
// rather than hold up to twice their size while they grow).
std::size_t count_lines(const std::string& path, std::uint64_t limit) {
  io::LineReader lines(path, csv::stream(path, limit));
  std::size_t n = 0;
  while (next_line(lines, path)) ++n;
  return n;
}

// A log cell: a finite number, or a sensor drop-out (empty, nan, NA) reported as NaN.
double log_cell(const std::string& cell, const char* column, const std::string& file,
                unsigned line, bool& dropout) {
  std::string lower = cell;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.empty() || lower == "nan" || lower == "na") {
    dropout = true;
    return kNaN;
  }
  return csv::parse_finite(cell, column, file, line);
}

// ---- Points file ----------------------------------------------------------------------

void report(const FieldDataOptions& o, long rows, const char* what) {
  if (o.progress && rows > 0 && rows % FieldDataOptions::kProgressRows == 0) {
    o.progress(fmt::format("{}: {} rows", what, rows));
  }
}

FieldData read_points(const std::string& name, const FieldDataOptions& opt) {
  const std::uint64_t limit = opt.max_bytes;
  FieldData d;
  d.file = name;
  d.format = "points";
  const std::size_t lines = count_lines(name, limit);
  d.slip.reserve(lines);
  d.kappa.reserve(lines);
  csv::Reader<3> reader(name, csv::stream(name, limit));
  try {
    reader.read_header(io::ignore_missing_column, "slip", "kappa", "weight");
  } catch (const io::error::base& e) {
    csv::rethrow(e, name, reader.get_file_line(), kPointsHeader);
  }
  for (const char* required : {"slip", "kappa"}) {
    if (!reader.has_column(required)) {
      throw InputError(name, reader.get_file_line(),
                       fmt::format("header has no column '{}': expected '{}'", required, kPointsHeader));
    }
  }
  const bool weighted = reader.has_column("weight");
  std::string s_cell, k_cell, w_cell;
  while (true) {
    try {
      if (!reader.read_row(s_cell, k_cell, w_cell)) break;
    } catch (const io::error::base& e) {
      csv::rethrow(e, name, reader.get_file_line(), kPointsHeader);
    }
    const unsigned line = reader.get_file_line();
    report(opt, ++d.rows, "reading points");
    const double s = csv::parse_finite(s_cell, "slip", name, line);
    const double k = csv::parse_finite(k_cell, "kappa", name, line);
    if (s < -1.0 || s > 1.0) {
      throw InputError(name, line,
                       fmt::format("slip {} is outside [-1, 1]{}", s,
                                   s > 1.0 && s <= 100.0 ? ": it looks like percent; give slip as a fraction"
                                                         : ""));
    }
    if (std::fabs(k) > kMaxAbsKappa) {
      throw InputError(name, line,
                       fmt::format("kappa {} is not a traction ratio (|kappa| <= {}){}", k, kMaxAbsKappa,
                                   std::fabs(k) <= 150.0 ? "; is it in percent?" : ""));
    }
    double w = 1.0;
    if (weighted) {
      w = csv::parse_weight(w_cell, name, line);
    }
    if (s < 0.0) {
      ++d.skipped["negative_slip"];
      continue;
    }
    d.slip.push_back(s);
    d.kappa.push_back(k);
    if (weighted) {
      if (d.weight.empty()) d.weight.reserve(lines);
      d.weight.push_back(w);
    }
  }
  if (d.rows == 0) throw InputError(name, 0, "no data rows after the header");
  csv::normalise_weights(d.weight, name);
  return d;
}

// ---- Sensor log -----------------------------------------------------------------------

constexpr int kLogColumns = 16;
constexpr const char* kLogNames[kLogColumns] = {
    "time",     "torque_rl", "torque_rr", "torque_fl", "torque_fr",      "omega_rl",
    "omega_rr", "omega_fl",  "omega_fr",  "speed",     "load_fl",        "load_fr",
    "draft",    "draft_vertical", "accel_z", "pitch"};
constexpr int kRequiredLogColumns = 13;
constexpr int kOptionalLogColumns = 3;
constexpr const char* kLogHeader =
    "time,torque_rl,torque_rr,torque_fl,torque_fr,omega_rl,omega_rr,omega_fl,omega_fr,speed,"
    "load_fl,load_fr,draft[,draft_vertical,accel_z,pitch]";

struct Sample {
  double t;
  unsigned line;
  bool dropout;
  rt::EstimatorInput<double> in;
};

// One pass over a log: the header checked, then one Sample per data row.
class LogReader {
 public:
  LogReader(const std::string& name, std::uint64_t limit) : name_(name), reader_(name, csv::stream(name, limit)) {
    try {
      reader_.read_header(io::ignore_missing_column, kLogNames[0], kLogNames[1], kLogNames[2], kLogNames[3],
                          kLogNames[4], kLogNames[5], kLogNames[6], kLogNames[7], kLogNames[8], kLogNames[9],
                          kLogNames[10], kLogNames[11], kLogNames[12], kLogNames[13], kLogNames[14],
                          kLogNames[15]);
    } catch (const io::error::base& e) {
      csv::rethrow(e, name, reader_.get_file_line(), kLogHeader);
    }
    for (int c = 0; c < kRequiredLogColumns; ++c) {
      if (!reader_.has_column(kLogNames[c])) {
        throw InputError(name, reader_.get_file_line(),
                         fmt::format("header has no column '{}': expected '{}'", kLogNames[c], kLogHeader));
      }
    }
    for (int c = 0; c < kOptionalLogColumns; ++c)
      has_optional_[c] = reader_.has_column(kLogNames[kRequiredLogColumns + c]);
  }

  // The next row with only its time parsed (`full` false) or every cell; false at the
  // end. Rows must have increasing times.
  bool next(Sample& s, bool full) {
    try {
      if (!reader_.read_row(cell_[0], cell_[1], cell_[2], cell_[3], cell_[4], cell_[5], cell_[6], cell_[7],
                            cell_[8], cell_[9], cell_[10], cell_[11], cell_[12], cell_[13], cell_[14],
                            cell_[15]))
        return false;
    } catch (const io::error::base& e) {
      csv::rethrow(e, name_, reader_.get_file_line(), kLogHeader);
    }
    s = Sample{};
    s.line = reader_.get_file_line();
    s.t = csv::parse_finite(cell_[0], "time", name_, s.line);
    if (rows_ > 0 && !(s.t > last_t_)) {
      throw InputError(name_, s.line,
                       fmt::format("time {} is not after {} (line {}): the log must be sorted, "
                                   "without repeated time stamps",
                                   s.t, last_t_, last_line_));
    }
    ++rows_;
    last_t_ = s.t;
    last_line_ = s.line;
    if (!full) return true;
    double v[kLogColumns] = {};
    for (int c = 1; c < kRequiredLogColumns; ++c) v[c] = log_cell(cell_[c], kLogNames[c], name_, s.line, s.dropout);
    for (int c = 0; c < kOptionalLogColumns; ++c) {
      const int col = kRequiredLogColumns + c;
      v[col] = has_optional_[c] ? log_cell(cell_[col], kLogNames[col], name_, s.line, s.dropout) : 0.0;
    }
    for (int w = 0; w < rt::kWheelCount; ++w) {
      s.in.torque[w] = v[1 + w];
      s.in.omega[w] = v[5 + w];
    }
    s.in.speed = v[9];
    s.in.front_load[0] = v[10];
    s.in.front_load[1] = v[11];
    s.in.draft = v[12];
    s.in.draft_vertical = v[13];
    s.in.accel_z = v[14];
    s.in.pitch = v[15];
    return true;
  }

 private:
  std::string name_;
  csv::Reader<kLogColumns> reader_;
  std::string cell_[kLogColumns];
  bool has_optional_[kOptionalLogColumns] = {};
  long rows_ = 0;
  double last_t_ = 0.0;
  unsigned last_line_ = 0;
};

// A log is read twice, never held: the first pass takes the time steps (8 bytes a row)
// for the sample time and the check of even sampling, the second runs the estimator.
FieldData read_log(const std::string& name, const rt::EstimatorConfig<double>& vehicle,
                   const FieldDataOptions& opt) {
  const std::uint64_t limit = opt.max_bytes;
  FieldData d;
  d.file = name;
  d.format = "log";
  std::vector<double> steps;
  {
    LogReader reader(name, limit);
    Sample s{}, previous{};
    for (; reader.next(s, false); report(opt, ++d.rows, "log, pass 1 of 2 (time steps)")) {
      if (d.rows > 0) steps.push_back(s.t - previous.t);
      previous = s;
    }
  }
  if (steps.empty()) {
    throw InputError(name, 0, fmt::format("{} data row(s): a log needs at least two samples", d.rows));
  }

  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  d.sample_time = sorted[sorted.size() / 2];
  std::vector<double>().swap(sorted);
  // The estimator's filters assume one sample time: a log whose intervals (gaps aside)
  // stray from the median is refused rather than filtered at the wrong rate.
  std::size_t uneven = 0, first_uneven = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const bool gap = steps[i] > opt.gap_factor * d.sample_time;
    if (!gap && std::fabs(steps[i] - d.sample_time) > kSampleJitter * d.sample_time && uneven++ == 0) first_uneven = i;
  }
  if (static_cast<double>(uneven) > kMaxUnevenShare * static_cast<double>(steps.size())) {
    LogReader reader(name, limit);
    Sample s{};
    for (std::size_t row = 0; row <= first_uneven + 1 && reader.next(s, false); ++row) {
    }
    throw InputError(name, s.line,
                     fmt::format("the log is sampled unevenly: {} of {} intervals differ from the median {:.6g} s "
                                 "by more than {:g} % (here {:.6g} s); resample it to a fixed rate",
                                 uneven, steps.size(), d.sample_time, 100.0 * kSampleJitter, steps[first_uneven]));
  }

  rt::EstimatorConfig<double> cfg = vehicle;
  cfg.sample_time = d.sample_time;
  rt::TractionEstimator<double> est(cfg);
  if (!est.configured()) {
    throw InputError(name, 0,
                     fmt::format("the vehicle parameters with the log's sample time {} s give no "
                                 "valid estimator (the cut-off {} Hz must be below the Nyquist "
                                 "frequency, every parameter finite and positive)",
                                 d.sample_time, cfg.cutoff_hz));
  }
  double last_point = -std::numeric_limits<double>::infinity();
  double rho_sum = 0.0;
  LogReader reader(name, limit);
  Sample s{}, previous{};
  std::size_t row = 0;
  for (; reader.next(s, true); previous = s, report(opt, static_cast<long>(++row), "log, pass 2 of 2 (estimator)")) {
    // The second pass must see the rows of the first (a log still being written is not).
    if (row > steps.size() || (row > 0 && s.t - previous.t != steps[row - 1])) {
      throw InputError(name, s.line, "the file changed while it was read; read a finished log");
    }
    if (row > 0 && s.t - previous.t > opt.gap_factor * d.sample_time) {
      ++d.gaps;
      est.reset();
    }
    const rt::Estimate<double> e = est.update(s.in);
    if (s.dropout) {
      ++d.skipped["dropout"];
      continue;
    }
    if (!e.ok()) {
      ++d.skipped[rt::status_name(e.status.first())];
      continue;
    }
    // Points closer than point_interval carry no new information (tolerance: a
    // thousandth of a step, against rounding in the time stamps).
    if (s.t - last_point < opt.point_interval - 1e-3 * d.sample_time) continue;
    if (e.slip < 0.0) {
      ++d.skipped["negative_slip"];
      continue;
    }
    last_point = s.t;
    d.slip.push_back(e.slip);
    d.kappa.push_back(e.kappa);
    rho_sum += e.rho_e;
  }
  if (row != steps.size() + 1) throw InputError(name, 0, "the file changed while it was read; read a finished log");
  if (!d.slip.empty()) d.rho_e_mean = rho_sum / static_cast<double>(d.slip.size());
  return d;
}

}  // namespace

FieldData read_field_data(const std::string& path, FieldFormat format,
                          const rt::EstimatorConfig<double>* vehicle, const FieldDataOptions& options) {
  if (!(options.point_interval >= 0.0) || !(options.gap_factor > 1.0) || options.max_bytes == 0) {
    throw std::invalid_argument("read_field_data: point_interval >= 0, gap_factor > 1 and max_bytes > 0 needed");
  }
  if (format == FieldFormat::kAuto) {
    const std::vector<std::string> names = header_names(path, options.max_bytes);
    if (names.empty()) throw InputError(path, 0, fmt::format("the file is empty: expected a header row ('{}' or a log)", kPointsHeader));
    format = std::find(names.begin(), names.end(), "time") != names.end() ? FieldFormat::kLog
                                                                         : FieldFormat::kPoints;
  }
  if (format == FieldFormat::kPoints) return read_points(path, options);
  if (vehicle == nullptr) {
    throw InputError(path, 0, "a sensor log needs the vehicle parameters (--vehicle FILE)");
  }
  return read_log(path, *vehicle, options);
}

}  // namespace traction::calib
