#include "traction/calib/field_data.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "csv_support.hpp"
#include "traction/calib/atomic_file.hpp"
#include "traction/runtime/constants.hpp"

namespace traction::calib {

namespace {

namespace rt = traction::runtime;

constexpr double kMaxAbsKappa = rt::kMaxAbsKappaInput;  // a reader's limit: constants.hpp
constexpr double kMaxWeightRatio = 1e6;   // largest / smallest point weight
constexpr double kSampleJitter = 0.1;     // relative deviation of an interval from T_s
constexpr double kMaxUnevenShare = 0.01;  // share of such intervals a log may have
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Column names of the first line that is neither blank nor a '#' comment.
std::vector<std::string> header_names(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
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

constexpr const char* kPointsHeader = "slip,kappa[,weight]";

FieldData read_points(const std::string& text, const std::string& name) {
  FieldData d;
  d.file = name;
  d.format = "points";
  csv::Reader<3> reader(name, text.data(), text.data() + text.size());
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
    ++d.rows;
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
      w = csv::parse_finite(w_cell, "weight", name, line);
      if (!(w > 0.0)) throw InputError(name, line, fmt::format("weight {} is not positive", w));
    }
    if (s < 0.0) {
      ++d.skipped["negative_slip"];
      continue;
    }
    d.slip.push_back(s);
    d.kappa.push_back(k);
    if (weighted) d.weight.push_back(w);
  }
  if (d.rows == 0) throw InputError(name, 0, "no data rows after the header");
  if (!d.weight.empty()) {
    // Weights are relative: scaled to mean 1 (a constant 4e-320 is then the unweighted
    // fit, not a cost below the solver's tolerances), and at most kMaxWeightRatio apart
    // (else a few points decide the fit alone).
    const auto [lo, hi] = std::minmax_element(d.weight.begin(), d.weight.end());
    if (!(*hi / *lo <= kMaxWeightRatio)) {
      throw InputError(name, 0,
                       fmt::format("weights range from {} to {}, more than a factor {:g}: a few points would "
                                   "decide the fit alone",
                                   *lo, *hi, kMaxWeightRatio));
    }
    const double top = *hi;
    double mean = 0.0;
    for (double w : d.weight) mean += w / top;
    mean /= static_cast<double>(d.weight.size());
    for (double& w : d.weight) w = w / top / mean;
  }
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

FieldData read_log(const std::string& text, const std::string& name,
                   const rt::EstimatorConfig<double>& vehicle, const LogOptions& opt) {
  FieldData d;
  d.file = name;
  d.format = "log";
  csv::Reader<kLogColumns> reader(name, text.data(), text.data() + text.size());
  try {
    reader.read_header(io::ignore_missing_column, kLogNames[0], kLogNames[1], kLogNames[2],
                       kLogNames[3], kLogNames[4], kLogNames[5], kLogNames[6], kLogNames[7],
                       kLogNames[8], kLogNames[9], kLogNames[10], kLogNames[11], kLogNames[12],
                       kLogNames[13], kLogNames[14], kLogNames[15]);
  } catch (const io::error::base& e) {
    csv::rethrow(e, name, reader.get_file_line(), kLogHeader);
  }
  for (int c = 0; c < kRequiredLogColumns; ++c) {
    if (!reader.has_column(kLogNames[c])) {
      throw InputError(name, reader.get_file_line(),
                       fmt::format("header has no column '{}': expected '{}'", kLogNames[c], kLogHeader));
    }
  }
  bool has_optional[kOptionalLogColumns];
  for (int c = 0; c < kOptionalLogColumns; ++c) has_optional[c] = reader.has_column(kLogNames[kRequiredLogColumns + c]);

  std::vector<Sample> samples;
  std::string cell[kLogColumns];
  while (true) {
    try {
      if (!reader.read_row(cell[0], cell[1], cell[2], cell[3], cell[4], cell[5], cell[6], cell[7],
                           cell[8], cell[9], cell[10], cell[11], cell[12], cell[13], cell[14],
                           cell[15]))
        break;
    } catch (const io::error::base& e) {
      csv::rethrow(e, name, reader.get_file_line(), kLogHeader);
    }
    Sample s{};
    s.line = reader.get_file_line();
    s.t = csv::parse_finite(cell[0], "time", name, s.line);
    if (!samples.empty() && !(s.t > samples.back().t)) {
      throw InputError(name, s.line,
                       fmt::format("time {} is not after {} (line {}): the log must be sorted, "
                                   "without repeated time stamps",
                                   s.t, samples.back().t, samples.back().line));
    }
    double v[kLogColumns] = {};
    for (int c = 1; c < kRequiredLogColumns; ++c) v[c] = log_cell(cell[c], kLogNames[c], name, s.line, s.dropout);
    for (int c = 0; c < kOptionalLogColumns; ++c) {
      const int col = kRequiredLogColumns + c;
      v[col] = has_optional[c] ? log_cell(cell[col], kLogNames[col], name, s.line, s.dropout) : 0.0;
    }
    for (int j = 0; j < rt::kWheelCount; ++j) {
      s.in.torque[j] = v[1 + j];
      s.in.omega[j] = v[5 + j];
    }
    s.in.speed = v[9];
    s.in.front_load[0] = v[10];
    s.in.front_load[1] = v[11];
    s.in.draft = v[12];
    s.in.draft_vertical = v[13];
    s.in.accel_z = v[14];
    s.in.pitch = v[15];
    samples.push_back(s);
  }
  d.rows = static_cast<long>(samples.size());
  if (samples.size() < 2) {
    throw InputError(name, 0, fmt::format("{} data row(s): a log needs at least two samples", samples.size()));
  }

  std::vector<double> steps;
  for (std::size_t i = 1; i < samples.size(); ++i) steps.push_back(samples[i].t - samples[i - 1].t);
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  d.sample_time = sorted[sorted.size() / 2];
  // The estimator's filters assume one sample time: a log whose intervals (gaps aside)
  // stray from the median is refused rather than filtered at the wrong rate.
  std::size_t uneven = 0, first_uneven = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const bool gap = steps[i] > opt.gap_factor * d.sample_time;
    if (!gap && std::fabs(steps[i] - d.sample_time) > kSampleJitter * d.sample_time && uneven++ == 0) first_uneven = i;
  }
  if (static_cast<double>(uneven) > kMaxUnevenShare * static_cast<double>(steps.size())) {
    throw InputError(name, samples[first_uneven + 1].line,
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
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Sample& s = samples[i];
    if (i > 0 && s.t - samples[i - 1].t > opt.gap_factor * d.sample_time) {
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
  if (!d.slip.empty()) d.rho_e_mean = rho_sum / static_cast<double>(d.slip.size());
  return d;
}

// ---- Vehicle file ---------------------------------------------------------------------

using nlohmann::json;

unsigned line_of_byte(const std::string& text, std::size_t byte) {
  byte = std::min(byte, text.size());
  return 1u + static_cast<unsigned>(std::count(text.begin(), text.begin() + static_cast<long>(byte), '\n'));
}

void check_keys(const json& obj, const std::set<std::string>& allowed, const std::string& where,
                const std::string& path) {
  if (!obj.is_object()) throw InputError(path, 0, where + " must be a JSON object");
  for (const auto& item : obj.items()) {
    if (!allowed.count(item.key())) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InputError(path, 0, fmt::format("unknown key '{}' in {} (known: {})", item.key(), where, list));
    }
  }
}

double number(const json& obj, const char* key, const std::string& where, const std::string& path,
              std::optional<double> fallback = std::nullopt) {
  if (!obj.contains(key)) {
    if (fallback) return *fallback;
    throw InputError(path, 0, fmt::format("{} has no '{}'", where, key));
  }
  const json& v = obj.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    throw InputError(path, 0, fmt::format("'{}' in {} must be a finite number", key, where));
  }
  return v.get<double>();
}

}  // namespace

FieldData read_field_data(const std::string& path, FieldFormat format,
                          const rt::EstimatorConfig<double>* vehicle, const LogOptions& options) {
  const std::string text = read_input_file(path);
  if (format == FieldFormat::kAuto) {
    const std::vector<std::string> names = header_names(text);
    if (names.empty()) throw InputError(path, 0, fmt::format("the file is empty: expected a header row ('{}' or a log)", kPointsHeader));
    format = std::find(names.begin(), names.end(), "time") != names.end() ? FieldFormat::kLog
                                                                         : FieldFormat::kPoints;
  }
  if (format == FieldFormat::kPoints) return read_points(text, path);
  if (vehicle == nullptr) {
    throw InputError(path, 0, "a sensor log needs the vehicle parameters (--vehicle FILE)");
  }
  if (!(options.point_interval >= 0.0) || !(options.gap_factor > 1.0)) {
    throw std::invalid_argument("read_field_data: point_interval >= 0 and gap_factor > 1 needed");
  }
  return read_log(text, path, *vehicle, options);
}

rt::EstimatorConfig<double> read_vehicle_json(const std::string& path, double default_rho_i) {
  const std::string text = read_input_file(path);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(path, line_of_byte(text, e.byte), std::string("not valid JSON: ") + e.what());
  }
  check_keys(doc, {"mass", "gravity", "rear", "front", "estimator"}, "the vehicle", path);
  rt::EstimatorConfig<double> c;
  c.mass = number(doc, "mass", "the vehicle", path);
  c.gravity = number(doc, "gravity", "the vehicle", path, rt::kStandardGravity<double>);
  for (const char* axle : {"rear", "front"}) {
    if (!doc.contains(axle)) throw InputError(path, 0, fmt::format("the vehicle has no '{}' axle", axle));
    const json& a = doc.at(axle);
    const std::string where = fmt::format("the {} axle", axle);
    check_keys(a, {"r0", "width", "pressure", "inertia", "rho_i"}, where, path);
    rt::WheelParams<double> w;
    w.tyre = {number(a, "r0", where, path), number(a, "width", where, path),
              number(a, "pressure", where, path)};
    w.inertia = number(a, "inertia", where, path);
    w.rho_i = number(a, "rho_i", where, path, default_rho_i);
    const bool rear = std::string(axle) == "rear";
    c.wheel[rear ? rt::kRearLeft : rt::kFrontLeft] = w;
    c.wheel[rear ? rt::kRearRight : rt::kFrontRight] = w;
  }
  if (doc.contains("estimator")) {
    const json& e = doc.at("estimator");
    check_keys(e, {"cutoff_hz", "standstill_speed", "min_load", "settle_time"}, "the estimator", path);
    c.cutoff_hz = number(e, "cutoff_hz", "the estimator", path, c.cutoff_hz);
    c.standstill_speed = number(e, "standstill_speed", "the estimator", path, c.standstill_speed);
    c.min_load = number(e, "min_load", "the estimator", path, c.min_load);
    c.settle_time = number(e, "settle_time", "the estimator", path, c.settle_time);
  }
  // The estimator checks the rest (positivity, tyre sanity) once it has a sample time;
  // the obvious mistakes are named here.
  if (!(c.mass > 0.0)) throw InputError(path, 0, "'mass' must be positive (kg)");
  for (const auto& w : c.wheel) {
    if (!rt::TyreModel<double>::from(w.tyre).ok()) {
      throw InputError(path, 0, "tyre 'r0', 'width' and 'pressure' must be positive (m, m, bar)");
    }
    if (!(w.inertia >= 0.0) || !(w.rho_i >= 0.0)) {
      throw InputError(path, 0, "'inertia' and 'rho_i' must not be negative");
    }
  }
  return c;
}

void append_reference_curve(const std::string& path, const std::string& label,
                            const std::vector<double>& slip, const std::vector<double>& kappa_prime) {
  check_label(label, path, 0);
  std::string text;
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    text = read_input_file(path);
    for (const ReferenceCurve& c : csv::parse_curve_rows(text, path).curves) {
      if (c.label == label) {
        throw InputError(path, c.first_line,
                         fmt::format("the file already has a curve '{}': choose another --label", label));
      }
    }
    if (!text.empty() && text.back() != '\n') text += '\n';
  } else {
    text = "curve,slip,kappa_prime\n";
  }
  for (std::size_t j = 0; j < slip.size(); ++j) text += fmt::format("{},{},{}\n", label, slip[j], kappa_prime[j]);
  // Read back before anything is replaced: the new curve must come back as written,
  // the others as they were.
  const CurveSet back = csv::parse_curve_rows(text, path);
  const auto it = std::find_if(back.curves.begin(), back.curves.end(),
                               [&](const ReferenceCurve& c) { return c.label == label; });
  if (it == back.curves.end() || it->slip != slip || it->kappa_prime != kappa_prime) {
    throw InputError(path, 0, "the appended curve '" + label + "' does not read back as written; the file is kept");
  }
  write_file_atomically(path, text);
}

}  // namespace traction::calib
