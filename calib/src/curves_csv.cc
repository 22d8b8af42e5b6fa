#include "traction/calib/curves_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <vector>
#include <stdexcept>
#include <string_view>

#include "csv_dialect.hpp"
#include "csv_support.hpp"
#include "traction/io/atomic_file.hpp"
#include "traction/io/sha256.hpp"
#include "traction/runtime/constants.hpp"

namespace traction::calib {

namespace {

constexpr const char* kHeader = "curve,slip,kappa_prime[,weight]";
constexpr double kMaxAbsKappaPrime = runtime::kMaxAbsKappaInput;

// A curve's rows in file order, column by column.
struct Rows {
  std::vector<double> slip, kappa_prime, weight;  // weight empty without a weight column
  std::vector<unsigned> line;
};

void check_row(double slip, double kappa_prime, unsigned line, const std::string& file, bool percent_unit) {
  const char* read_as = percent_unit ? " (read from percent)" : "";
  if (slip < 0.0 || slip > 1.0) {
    throw io::InputError(file, line,
                     fmt::format("slip {} is outside [0, 1]{}{}", slip, read_as,
                                 csv::looks_like_percent(slip, 1.0) ? csv::percent_fix("slip") : ""));
  }
  if (std::fabs(kappa_prime) > kMaxAbsKappaPrime) {
    throw io::InputError(file, line,
                     fmt::format("kappa_prime {} is not a traction ratio (|kappa'| <= {}){}", kappa_prime,
                                 kMaxAbsKappaPrime,
                                 csv::looks_like_percent(kappa_prime, kMaxAbsKappaPrime)
                                     ? csv::percent_fix("kappa_prime")
                                     : ""));
  }
}

const std::vector<csv::ColumnSpec>& curve_columns() {
  static const std::vector<csv::ColumnSpec> specs = {
      {"curve", true, {}},
      {"slip", true, csv::slip_units()},
      {"kappa_prime", true, csv::ratio_units()},
      {"weight", false, {}},
  };
  return specs;
}

// The rows of a curves file with the dialect's separator, in file order.
template <char Sep>
void read_rows(const std::string& text, const std::string& name, const csv::Dialect& dialect,
               const csv::Columns& columns, std::vector<std::string>& labels, std::vector<Rows>& rows,
               double& max_written_slip) {
  std::map<std::string, std::size_t, std::less<>> index_of;
  const bool weighted = columns.has(3);
  const bool comma_decimal = dialect.separator != ',';
  csv::TextReader<4, Sep> reader(text.data(), text.data() + text.size());
  const auto& n = columns.parser_names;
  try {
    const std::string names[4] = {n[0], n[1], n[2], n[3]};
    reader.read_header(fccp::ignore_extra_column | fccp::ignore_missing_column, names);
  } catch (const fccp::error::base& e) {
    csv::rethrow(e, name, reader.get_file_line(), kHeader);
  }
  const char* raw[4] = {};
  std::string_view cell[4];
  std::string decimal;  // a cell with its decimal comma made a point
  // The cell as a C-locale number text, copied only where a decimal comma is replaced.
  const auto number = [&](std::string_view c) -> std::string_view {
    if (!comma_decimal) return c;
    decimal = csv::number_text(std::string(c), dialect);
    return decimal;
  };
  Rows* current = nullptr;  // the last row's curve
  std::string_view current_label;
  while (true) {
    try {
      if (!reader.read_row(raw)) break;
    } catch (const fccp::error::base& e) {
      csv::rethrow(e, name, reader.get_file_line(), kHeader);
    }
    for (int k = 0; k < 4; ++k) cell[k] = raw[k] != nullptr ? std::string_view(raw[k]) : std::string_view();
    if (std::all_of(cell, cell + 4, [](std::string_view c) { return c.empty(); })) continue;
    const unsigned line = reader.get_file_line();
    const std::string_view label = cell[0];
    // A curve's rows mostly follow each other: its label is checked and looked up once.
    const bool same_curve = current != nullptr && label == current_label;
    if (!same_curve) check_label(std::string(label), name, line);
    const double written = csv::parse_finite(number(cell[1]), "slip", name, line);
    max_written_slip = std::max(max_written_slip, written);
    const double slip = columns.to_documented(1, written);
    const double kappa_prime = columns.to_documented(2, csv::parse_finite(number(cell[2]), "kappa_prime", name, line));
    const double weight = weighted ? csv::parse_weight(number(cell[3]), name, line) : 1.0;
    check_row(slip, kappa_prime, line, name, !columns.documented(1));
    if (!same_curve) {
      auto it = index_of.find(label);
      if (it == index_of.end()) {
        it = index_of.emplace(std::string(label), labels.size()).first;
        labels.emplace_back(label);
        rows.emplace_back();
      }
      current = &rows[it->second];
      current_label = it->first;
    }
    current->slip.push_back(slip);
    current->kappa_prime.push_back(kappa_prime);
    if (weighted) current->weight.push_back(weight);
    current->line.push_back(line);
  }
}

// Puts a curve's rows in ascending slip, rows of one slip in file order (a stable sort;
// nothing moves when they are in order already, as they mostly are).
void sort_by_slip(Rows& r) {
  if (std::is_sorted(r.slip.begin(), r.slip.end())) return;
  std::vector<std::size_t> order(r.slip.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return r.slip[a] < r.slip[b]; });
  const auto permute = [&](auto& v) {
    if (v.empty()) return;
    std::remove_reference_t<decltype(v)> out;
    out.reserve(v.size());
    for (const std::size_t j : order) out.push_back(v[j]);
    v = std::move(out);
  };
  permute(r.slip);
  permute(r.kappa_prime);
  permute(r.weight);
  permute(r.line);
}

}  // namespace

CurveSet read_curves_csv(const std::string& path, const TableOptions& options) {
  return parse_curves_csv(io::read_input_file(path), path, options);
}

CurveSet parse_curves_csv(const std::string& text, const std::string& name, const TableOptions& options) {
  CurveSet set = csv::parse_curve_rows(text, name, options);
  if (static_cast<int>(set.curves.size()) < kMinCurves) {
    throw io::InputError(name, 0,
                     fmt::format("{} curve(s) found; the quadratic regressions need at least {}",
                                 set.curves.size(), kMinCurves));
  }
  return set;
}

CurveSet csv::parse_curve_rows(const std::string& text, const std::string& name, const TableOptions& options) {
  CurveSet set;
  set.file = name;
  set.sha256 = io::sha256_hex(text);

  std::vector<std::string> labels;
  std::vector<Rows> rows;
  csv::Dialect dialect;
  csv::check_bytes(text, name);
  {
    csv::TextLines lines(text.data(), text.data() + text.size());
    dialect = csv::read_dialect(lines, name);
  }
  if (dialect.header_line == 0) {
    throw io::InputError(name, 0, fmt::format("the file is empty: expected the header row '{}'", kHeader));
  }
  const csv::Columns columns = csv::resolve_columns(dialect, curve_columns(), options, name, kHeader, false);
  const bool weighted = columns.has(3);
  double max_written_slip = 0.0;
  csv::with_separator(dialect.separator, [&](auto sep) {
    read_rows<decltype(sep)::value>(text, name, dialect, columns, labels, rows, max_written_slip);
  });
  if (!columns.documented(1) && !labels.empty() && max_written_slip <= 1.0) {
    throw io::InputError(name, dialect.header_line,
                     fmt::format("slip is read as percent, but no slip is above 1 %: the slips look like "
                                 "fractions; {}",
                                 options.slip_unit == SlipUnit::kPercent ? "drop --slip-unit percent"
                                                                         : "write the header 'slip' or 'slip [-]'"));
  }
  if (labels.empty()) throw io::InputError(name, 0, "no data rows after the header");
  for (std::size_t c = 0; c < labels.size(); ++c) {
    Rows& rs = rows[c];
    const unsigned first_line = rs.line.front();  // the rows are in file order
    sort_by_slip(rs);
    for (std::size_t j = 1; j < rs.slip.size(); ++j) {
      if (rs.slip[j] == rs.slip[j - 1]) {
        const unsigned first = std::min(rs.line[j], rs.line[j - 1]);
        const unsigned second = std::max(rs.line[j], rs.line[j - 1]);
        throw io::InputError(name, second,
                         fmt::format("curve '{}' repeats slip {} (first at line {})", labels[c],
                                     rs.slip[j], first));
      }
    }
    if (static_cast<int>(rs.slip.size()) < kMinPointsPerCurve) {
      throw io::InputError(name, first_line,
                       fmt::format("curve '{}' has {} points; at least {} are needed to fit its "
                                   "parameters",
                                   labels[c], rs.slip.size(), kMinPointsPerCurve));
    }
    ReferenceCurve curve;
    curve.label = labels[c];
    curve.first_line = first_line;
    curve.slip = std::move(rs.slip);
    curve.kappa_prime = std::move(rs.kappa_prime);
    curve.weight = std::move(rs.weight);
    rs.line = {};
    set.curves.push_back(std::move(curve));
  }
  if (weighted) {
    // Scaled over the whole file, so that the curves keep their weights relative to
    // each other (the joint fit weighs them against each other).
    std::vector<double> all;
    for (const ReferenceCurve& c : set.curves) all.insert(all.end(), c.weight.begin(), c.weight.end());
    csv::normalise_weights(all, name);
    std::size_t at = 0;
    for (ReferenceCurve& c : set.curves)
      for (double& w : c.weight) w = all[at++];
  }
  return set;
}

const ReferenceCurve& CurveSet::curve(const std::string& label) const {
  const auto it = std::find_if(curves.begin(), curves.end(), [&](const ReferenceCurve& c) { return c.label == label; });
  if (it == curves.end()) throw std::out_of_range("no curve '" + label + "' in " + file);
  return *it;
}

void append_reference_curve(const std::string& path, const std::string& label, const std::vector<double>& slip,
                            const std::vector<double>& kappa_prime, const io::Staging& to) {
  check_label(label, path, 0);
  std::string text;
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    text = io::read_input_file(path);
    const CurveSet existing = csv::parse_curve_rows(text, path);
    {
      // Rows are appended in the documented dialect: the file must be in it too.
      fccp::LineReader lines(path, text.data(), text.data() + text.size());
      const csv::Dialect dialect = csv::read_dialect(lines, path);
      const bool plain = dialect.separator == ',' &&
                         std::all_of(dialect.cells.begin(), dialect.cells.end(), [](const csv::HeaderCell& h) {
                           return h.raw == "curve" || h.raw == "slip" || h.raw == "kappa_prime" || h.raw == "weight";
                         });
      if (!plain) {
        throw io::InputError(path, dialect.header_line,
                         "the file is not in the documented form (header curve,slip,kappa_prime, ',' between "
                         "cells, slip a fraction): append to such a file, or add the curve by hand");
      }
    }
    if (!existing.curves.empty() && !existing.curves.front().weight.empty()) {
      throw io::InputError(path, 1,
                       "the file has a weight column and the fitted curve has no weights of its own: append to a "
                       "file without weights, or add the curve with weights by hand");
    }
    for (const ReferenceCurve& c : existing.curves) {
      if (c.label == label) {
        throw io::InputError(path, c.first_line,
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
    throw io::InputError(path, 0, "the appended curve '" + label + "' does not read back as written; the file is kept");
  }
  to.write(path, text);
}

}  // namespace traction::calib
