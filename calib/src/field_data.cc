#include "traction/calib/field_data.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "csv_dialect.hpp"
#include "csv_support.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/runtime/constants.hpp"

namespace traction::calib {

namespace {

namespace rt = traction::runtime;

constexpr double kMaxAbsKappa = rt::kMaxAbsKappaInput;  // a reader's limit: constants.hpp
constexpr double kSampleJitter = 0.1;     // relative deviation of an interval from T_s
constexpr double kMaxUnevenShare = 0.01;  // share of such intervals a log may have
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr const char* kPointsHeader = "slip,kappa[,weight]";

const char* next_line(fccp::LineReader& lines, const std::string& path) {
  try {
    return lines.next_line();
  } catch (const fccp::error::base& e) {
    csv::rethrow(e, path, lines.get_file_line(), kPointsHeader);
  }
}

csv::Dialect dialect_of(const std::string& path, std::uint64_t limit) {
  fccp::LineReader lines(path, csv::stream(path, limit));
  return csv::read_dialect(lines, path);
}

// Lines of the file, an upper bound of its data rows (to reserve the point arrays once
// rather than hold up to twice their size while they grow).
std::size_t count_lines(const std::string& path, std::uint64_t limit) {
  fccp::LineReader lines(path, csv::stream(path, limit));
  std::size_t n = 0;
  while (next_line(lines, path)) ++n;
  return n;
}

// A log cell: a finite number, or a sensor drop-out (empty, nan, NA) reported as NaN.
double log_cell(const std::string& cell, const char* column, const std::string& file,
                unsigned line, const csv::Dialect& dialect, bool& dropout) {
  std::string lower = cell;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.empty() || lower == "nan" || lower == "na") {
    dropout = true;
    return kNaN;
  }
  return csv::parse_finite(csv::number_text(cell, dialect), column, file, line);
}

// ---- Points file ----------------------------------------------------------------------

void report(const FieldDataOptions& o, long rows, const char* what) {
  if (o.progress && rows > 0 && rows % FieldDataOptions::kProgressRows == 0) {
    o.progress(fmt::format("{}: {} rows", what, rows));
  }
}

const std::vector<csv::ColumnSpec>& point_columns() {
  static const std::vector<csv::ColumnSpec> specs = {
      {"slip", true, csv::slip_units()},
      {"kappa", true, csv::ratio_units()},
      {"weight", false, {}},
  };
  return specs;
}

template <char Sep>
FieldData read_points(const std::string& name, const csv::Dialect& dialect, const csv::Columns& columns,
                      const FieldDataOptions& opt) {
  const std::uint64_t limit = opt.max_bytes;
  FieldData d;
  d.file = name;
  d.format = "points";
  const std::size_t lines = count_lines(name, limit);
  d.slip.reserve(lines);
  d.kappa.reserve(lines);
  csv::Reader<3, Sep> reader(name, csv::stream(name, limit));
  const auto& n = columns.parser_names;
  try {
    reader.read_header(fccp::ignore_extra_column | fccp::ignore_missing_column, n[0], n[1], n[2]);
  } catch (const fccp::error::base& e) {
    csv::rethrow(e, name, reader.get_file_line(), kPointsHeader);
  }
  const bool weighted = columns.has(2);
  std::string cell[3];
  while (true) {
    for (std::string& c : cell) c.clear();
    try {
      if (!reader.read_row(cell[0], cell[1], cell[2])) break;
    } catch (const fccp::error::base& e) {
      csv::rethrow(e, name, reader.get_file_line(), kPointsHeader);
    }
    if (csv::all_empty(cell, 3)) continue;
    const unsigned line = reader.get_file_line();
    report(opt, ++d.rows, "reading points");
    const double s = columns.to_documented(0, csv::parse_finite(csv::number_text(cell[0], dialect), "slip", name, line));
    const double k = columns.to_documented(1, csv::parse_finite(csv::number_text(cell[1], dialect), "kappa", name, line));
    if (s < -1.0 || s > 1.0) {
      throw io::InputError(name, line,
                       fmt::format("slip {} is outside [-1, 1]{}{}", s,
                                   !columns.documented(0) ? " (read from percent)" : "",
                                   csv::looks_like_percent(s, 1.0) ? csv::percent_fix("slip") : ""));
    }
    if (std::fabs(k) > kMaxAbsKappa) {
      throw io::InputError(name, line,
                       fmt::format("kappa {} is not a traction ratio (|kappa| <= {}){}", k, kMaxAbsKappa,
                                   csv::looks_like_percent(k, kMaxAbsKappa) ? csv::percent_fix("kappa") : ""));
    }
    double w = 1.0;
    if (weighted) {
      w = csv::parse_weight(csv::number_text(cell[2], dialect), name, line);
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
  if (d.rows == 0) throw io::InputError(name, 0, "no data rows after the header");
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

// The columns of a log and the units each takes (the first is SI, the one stored).
const std::vector<csv::ColumnSpec>& log_columns() {
  static const std::vector<csv::ColumnSpec> specs = [] {
    const std::vector<csv::Unit> time = {{"s", 1.0}, {"ms", 1.0, 1e3}};
    const std::vector<csv::Unit> torque = {{"N m", 1.0}, {"kN m", 1e3}};
    const std::vector<csv::Unit> omega = {{"rad/s", 1.0}, {"rpm", kPi, 30.0}, {"1/min", kPi, 30.0},
                                          {"deg/s", kPi, 180.0}};
    const std::vector<csv::Unit> speed = {{"m/s", 1.0}, {"km/h", 1.0, 3.6}};
    const std::vector<csv::Unit> force = {{"N", 1.0}, {"kN", 1e3}};
    const std::vector<csv::Unit> accel = {{"m/s^2", 1.0}, {"m/s2", 1.0}, {"m/s\u00b2", 1.0}, {"g", rt::kStandardGravity<double>}};
    const std::vector<csv::Unit> angle = {{"rad", 1.0}, {"deg", kPi, 180.0}};
    std::vector<csv::ColumnSpec> v;
    for (int c = 0; c < kLogColumns; ++c) {
      const std::string n = kLogNames[c];
      const auto& units = c == 0 ? time : c <= 4 ? torque : c <= 8 ? omega : c == 9 ? speed : c <= 13 ? force
                        : c == 14 ? accel : angle;
      v.push_back({kLogNames[c], c < kRequiredLogColumns, units});
    }
    return v;
  }();
  return specs;
}

// One pass over a log: the header checked, then one Sample per data row, in SI units.
template <char Sep>
class LogReader {
 public:
  LogReader(const std::string& name, std::uint64_t limit, const csv::Dialect& dialect, const csv::Columns& columns)
      : name_(name), dialect_(dialect), columns_(columns), reader_(name, csv::stream(name, limit)) {
    const auto& n = columns.parser_names;
    try {
      reader_.read_header(fccp::ignore_extra_column | fccp::ignore_missing_column, n[0], n[1], n[2], n[3], n[4], n[5],
                          n[6], n[7], n[8], n[9], n[10], n[11], n[12], n[13], n[14], n[15]);
    } catch (const fccp::error::base& e) {
      csv::rethrow(e, name, reader_.get_file_line(), kLogHeader);
    }
    for (int c = 0; c < kOptionalLogColumns; ++c)
      has_optional_[c] = columns.has(static_cast<std::size_t>(kRequiredLogColumns + c));
  }

  // The next row with only its time parsed (`full` false) or every cell; false at the
  // end. Rows must have increasing times.
  bool next(Sample& s, bool full) {
    do {
      for (std::string& c : cell_) c.clear();
      try {
        if (!reader_.read_row(cell_[0], cell_[1], cell_[2], cell_[3], cell_[4], cell_[5], cell_[6], cell_[7],
                              cell_[8], cell_[9], cell_[10], cell_[11], cell_[12], cell_[13], cell_[14],
                              cell_[15]))
          return false;
      } catch (const fccp::error::base& e) {
        csv::rethrow(e, name_, reader_.get_file_line(), kLogHeader);
      }
    } while (csv::all_empty(cell_, kLogColumns));
    s = Sample{};
    s.line = reader_.get_file_line();
    s.t = columns_.to_documented(0, csv::parse_finite(csv::number_text(cell_[0], dialect_), "time", name_, s.line));
    if (rows_ > 0 && !(s.t > last_t_)) {
      throw io::InputError(name_, s.line,
                       fmt::format("time {} is not after {} (line {}): the log must be sorted, "
                                   "without repeated time stamps",
                                   s.t, last_t_, last_line_));
    }
    ++rows_;
    last_t_ = s.t;
    last_line_ = s.line;
    if (!full) return true;
    double v[kLogColumns] = {};
    for (int c = 1; c < kRequiredLogColumns; ++c)
      v[c] = columns_.to_documented(static_cast<std::size_t>(c),
                                    log_cell(cell_[c], kLogNames[c], name_, s.line, dialect_, s.dropout));
    for (int c = 0; c < kOptionalLogColumns; ++c) {
      const int col = kRequiredLogColumns + c;
      v[col] = has_optional_[c]
                   ? columns_.to_documented(static_cast<std::size_t>(col),
                                           log_cell(cell_[col], kLogNames[col], name_, s.line, dialect_, s.dropout))
                   : 0.0;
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
  const csv::Dialect& dialect_;
  const csv::Columns& columns_;
  csv::Reader<kLogColumns, Sep> reader_;
  std::string cell_[kLogColumns];
  bool has_optional_[kOptionalLogColumns] = {};
  long rows_ = 0;
  double last_t_ = 0.0;
  unsigned last_line_ = 0;
};

// Whether the wheel speeds and the travel speed are in the units the log says, from
// their ratio: a pulling tractor has v / (omega r0) near 1 - slip. Wheel speeds in rpm
// read as rad/s make it 2 pi / 60 times that (about 0.1: slip above 88 %), km/h read as
// m/s 3.6 times (slip below -44 %). Either in most moving samples is not a pull, and
// the error names the unit; other ratios (wheels that spin) are left to the fit.
class UnitCheck {
 public:
  explicit UnitCheck(const rt::EstimatorConfig<double>& vehicle) {
    for (int w = 0; w < rt::kWheelCount; ++w) r0_[w] = vehicle.wheel[w].tyre.r0;
  }

  void add(const rt::EstimatorInput<double>& in, double standstill) {
    if (!(in.speed > standstill)) return;
    double ratio = 0.0;
    for (int w = 0; w < rt::kWheelCount; ++w) {
      if (!(in.omega[w] > 0.0)) return;
      ratio += in.speed / (in.omega[w] * r0_[w]) / rt::kWheelCount;
    }
    ++moving_;
    for (int k = 0; k < kCases; ++k) {
      const double r = ratio / kFactor[k];
      if (r >= kLow && r <= kHigh) ++count_[k];
    }
  }

  void check(const std::string& file, unsigned line, const csv::Columns& columns) const {
    const bool documented[kCases] = {true, columns.documented(5), columns.documented(9)};
    for (int k = 1; k < kCases; ++k) {
      if (moving_ < kMinSamples || 2 * count_[k] <= moving_ || !documented[k]) continue;
      throw io::InputError(file, line,
                       fmt::format("in {} of {} moving samples v / (omega r0) is {:.3g} times what a pulling "
                                   "tractor gives (1 - slip): {}",
                                   count_[k], moving_, kFactor[k], kFix[k]));
    }
  }

 private:
  static constexpr int kCases = 3;
  static constexpr double kFactor[kCases] = {1.0, kPi / 30.0, 3.6};
  static constexpr const char* kFix[kCases] = {
      "", "the wheel speeds look like rpm; write the headers 'omega_rl [rpm]' (and the other wheels) or give rad/s",
      "the travel speed looks like km/h; write the header 'speed [km/h]' or give m/s"};
  static constexpr double kLow = 0.4, kHigh = 1.15;  // 1 - slip for slips in [-0.15, 0.6], r0 against the loaded radius
  static constexpr long kMinSamples = 10;
  double r0_[rt::kWheelCount] = {};
  long moving_ = 0;
  long count_[kCases] = {};
};

// Pass 1 of a log: the time steps between its rows (8 bytes a row), the rows counted in
// `d`.
template <char Sep>
std::vector<double> log_time_steps(const std::string& name, const csv::Dialect& dialect, const csv::Columns& columns,
                                   const FieldDataOptions& opt, FieldData& d) {
  std::vector<double> steps;
  LogReader<Sep> reader(name, opt.max_bytes, dialect, columns);
  Sample s{}, previous{};
  for (; reader.next(s, false); report(opt, ++d.rows, "log, pass 1 of 2 (time steps)")) {
    if (d.rows > 0) steps.push_back(s.t - previous.t);
    previous = s;
  }
  if (steps.empty()) {
    throw io::InputError(name, 0, fmt::format("{} data row(s): a log needs at least two samples", d.rows));
  }
  return steps;
}

// The sample time, the median step. The estimator's filters assume one sample time: a
// log whose intervals (gaps aside) stray from the median is refused rather than
// filtered at the wrong rate, naming the line of the first that strays.
template <char Sep>
void set_sample_time(const std::string& name, const csv::Dialect& dialect, const csv::Columns& columns,
                     const FieldDataOptions& opt, const std::vector<double>& steps, FieldData& d) {
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
  d.sample_time = sorted[sorted.size() / 2];
  std::vector<double>().swap(sorted);
  std::size_t uneven = 0, first_uneven = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const bool gap = steps[i] > opt.gap_factor * d.sample_time;
    if (!gap && std::fabs(steps[i] - d.sample_time) > kSampleJitter * d.sample_time && uneven++ == 0) first_uneven = i;
  }
  if (!(static_cast<double>(uneven) > kMaxUnevenShare * static_cast<double>(steps.size()))) return;
  LogReader<Sep> reader(name, opt.max_bytes, dialect, columns);
  Sample s{};
  for (std::size_t row = 0; row <= first_uneven + 1 && reader.next(s, false); ++row) {
  }
  throw io::InputError(name, s.line,
                       fmt::format("the log is sampled unevenly: {} of {} intervals differ from the median {:.6g} s "
                                   "by more than {:g} % (here {:.6g} s); resample it to a fixed rate",
                                   uneven, steps.size(), d.sample_time, 100.0 * kSampleJitter, steps[first_uneven]));
}

// The vehicle's estimator at the log's sample time, or an error that says why there is
// none (a time in milliseconds read as seconds named as such).
rt::EstimatorConfig<double> estimator_config(const std::string& name, const csv::Dialect& dialect,
                                             const csv::Columns& columns, const rt::EstimatorConfig<double>& vehicle,
                                             double sample_time) {
  rt::EstimatorConfig<double> cfg = vehicle;
  cfg.sample_time = sample_time;
  if (rt::TractionEstimator<double>(cfg).configured()) return cfg;
  // Milliseconds read as seconds: a step of 1-100 "s" is 1-100 ms, a usual logger rate.
  rt::EstimatorConfig<double> in_ms = cfg;
  in_ms.sample_time = cfg.sample_time * 1e-3;
  const bool ms = columns.documented(0) && sample_time >= 0.5 && rt::TractionEstimator<double>(in_ms).configured();
  throw io::InputError(name, ms ? dialect.header_line : 0,
                       ms ? fmt::format("the log's time step is {} s, too slow for the estimator's {} Hz filter: "
                                        "the time looks like milliseconds; write the header 'time [ms]' or give "
                                        "seconds",
                                        sample_time, cfg.cutoff_hz)
                          : fmt::format("the vehicle parameters with the log's sample time {} s give no "
                                        "valid estimator (the cut-off {} Hz must be below the Nyquist "
                                        "frequency, every parameter finite and positive)",
                                        sample_time, cfg.cutoff_hz));
}

// Pass 2 of a log: the estimator over its rows, which must be those of pass 1; the
// points, gaps, skipped samples and mean rho_e in `d`, then the check of the units.
template <char Sep>
void estimate_points(const std::string& name, const csv::Dialect& dialect, const csv::Columns& columns,
                     const rt::EstimatorConfig<double>& vehicle, const FieldDataOptions& opt,
                     const std::vector<double>& steps, FieldData& d) {
  rt::TractionEstimator<double> est(estimator_config(name, dialect, columns, vehicle, d.sample_time));
  UnitCheck units(vehicle);
  double last_point = -std::numeric_limits<double>::infinity();
  double rho_sum = 0.0;
  LogReader<Sep> reader(name, opt.max_bytes, dialect, columns);
  Sample s{}, previous{};
  std::size_t row = 0;
  for (; reader.next(s, true); previous = s, report(opt, static_cast<long>(++row), "log, pass 2 of 2 (estimator)")) {
    // The second pass must see the rows of the first (a log still being written is not).
    if (row > steps.size() || (row > 0 && s.t - previous.t != steps[row - 1])) {
      throw io::InputError(name, s.line, "the file changed while it was read; read a finished log");
    }
    if (row > 0 && s.t - previous.t > opt.gap_factor * d.sample_time) {
      ++d.gaps;
      est.reset();
    }
    const rt::Estimate<double> e = est.update(s.in);
    if (!s.dropout) units.add(s.in, vehicle.standstill_speed);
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
  if (row != steps.size() + 1) throw io::InputError(name, 0, "the file changed while it was read; read a finished log");
  units.check(name, dialect.header_line, columns);
  if (!d.slip.empty()) d.rho_e_mean = rho_sum / static_cast<double>(d.slip.size());
}

// A log is read twice, never held: the first pass takes the time steps for the sample
// time and the check of even sampling, the second runs the estimator.
template <char Sep>
FieldData read_log(const std::string& name, const csv::Dialect& dialect, const csv::Columns& columns,
                   const rt::EstimatorConfig<double>& vehicle, const FieldDataOptions& opt) {
  FieldData d;
  d.file = name;
  d.format = "log";
  d.ignored_columns = columns.ignored;
  const std::vector<double> steps = log_time_steps<Sep>(name, dialect, columns, opt, d);
  set_sample_time<Sep>(name, dialect, columns, opt, steps, d);
  estimate_points<Sep>(name, dialect, columns, vehicle, opt, steps, d);
  return d;
}

}  // namespace

FieldData read_field_data(const std::string& path, FieldFormat format,
                          const rt::EstimatorConfig<double>* vehicle, const FieldDataOptions& options) {
  if (!(options.point_interval >= 0.0) || !(options.gap_factor > 1.0) || options.max_bytes == 0) {
    throw std::invalid_argument("read_field_data: point_interval >= 0, gap_factor > 1 and max_bytes > 0 needed");
  }
  const csv::Dialect dialect = dialect_of(path, options.max_bytes);
  if (dialect.header_line == 0) {
    throw io::InputError(path, 0, fmt::format("the file is empty: expected a header row ('{}' or a log)", kPointsHeader));
  }
  if (format == FieldFormat::kAuto) {
    // A `time` column (or the column --columns names time) means a log.
    const auto renamed = options.table.columns.find("time");
    const std::string time = renamed == options.table.columns.end() ? "time" : renamed->second;
    format = std::any_of(dialect.cells.begin(), dialect.cells.end(),
                         [&](const csv::HeaderCell& h) {
                           std::string n = time;
                           std::transform(n.begin(), n.end(), n.begin(),
                                          [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
                           return h.name == n;
                         })
                 ? FieldFormat::kLog
                 : FieldFormat::kPoints;
  }
  if (format == FieldFormat::kPoints) {
    const csv::Columns columns =
        csv::resolve_columns(dialect, point_columns(), options.table, path, kPointsHeader, false);
    return csv::with_separator(dialect.separator, [&](auto sep) {
      return read_points<decltype(sep)::value>(path, dialect, columns, options);
    });
  }
  if (options.table.slip_unit != SlipUnit::kHeader) {
    throw io::InputError(path, dialect.header_line, "a sensor log has no slip column: --slip-unit is for points files");
  }
  if (vehicle == nullptr) {
    throw io::InputError(path, 0, "a sensor log needs the vehicle parameters (--vehicle FILE)");
  }
  const csv::Columns columns = csv::resolve_columns(dialect, log_columns(), options.table, path, kLogHeader, true);
  return csv::with_separator(dialect.separator, [&](auto sep) {
    return read_log<decltype(sep)::value>(path, dialect, columns, *vehicle, options);
  });
}

}  // namespace traction::calib
