#include "traction/calib/operating_points_csv.hpp"

#include <fmt/format.h>

#include "csv_dialect.hpp"
#include "csv_support.hpp"
#include "traction/io/atomic_file.hpp"

namespace traction::calib {

namespace {

constexpr const char* kHeader = "slip,kappa,rho_e[,rho_i][,sigma][,slip_sd][,kappa_sd][,rho_e_sd]";
constexpr std::size_t kColumns = 8;
constexpr std::size_t kEstimates = 3;  // slip, kappa, rho_e; the rest are optional in [0, 1]

const std::vector<csv::ColumnSpec>& columns_of_points() {
  static const std::vector<csv::Unit> none = {{"-", 1.0}};
  static const std::vector<csv::ColumnSpec> specs = {
      {"slip", true, csv::slip_units()},      {"kappa", true, csv::ratio_units()},
      {"rho_e", true, csv::ratio_units()},    {"rho_i", false, csv::ratio_units()},
      {"sigma", false, none},                 {"slip_sd", false, csv::slip_units()},
      {"kappa_sd", false, csv::ratio_units()}, {"rho_e_sd", false, csv::ratio_units()},
  };
  return specs;
}

template <char Sep>
std::vector<OperatingPoint> read_rows(const std::string& name, const csv::Dialect& dialect, const csv::Columns& columns) {
  csv::Reader<kColumns, Sep> reader(name, csv::stream(name, io::kMaxInputBytes));
  const auto& n = columns.parser_names;
  try {
    reader.read_header(fccp::ignore_extra_column | fccp::ignore_missing_column, n[0], n[1], n[2], n[3], n[4], n[5],
                       n[6], n[7]);
  } catch (const fccp::error::base& e) {
    csv::rethrow(e, name, reader.get_file_line(), kHeader);
  }
  const auto& specs = columns_of_points();
  std::vector<OperatingPoint> points;
  std::string cell[kColumns];
  while (true) {
    for (std::string& c : cell) c.clear();
    try {
      if (!reader.read_row(cell[0], cell[1], cell[2], cell[3], cell[4], cell[5], cell[6], cell[7])) break;
    } catch (const fccp::error::base& e) {
      csv::rethrow(e, name, reader.get_file_line(), kHeader);
    }
    if (csv::all_empty(cell, kColumns)) continue;
    const unsigned line = reader.get_file_line();
    if (points.size() == kMaxOperatingPoints) {
      throw io::InputError(name, line, fmt::format("more than {} operating points: split the file", kMaxOperatingPoints));
    }
    double v[kColumns] = {};
    for (std::size_t k = 0; k < kColumns; ++k) {
      if (!columns.has(k)) continue;
      v[k] = columns.to_documented(k, csv::parse_finite(csv::number_text(cell[k], dialect), specs[k].name, name, line));
      if (k >= kEstimates && !(v[k] >= 0.0 && v[k] <= 1.0)) {
        throw io::InputError(name, line, fmt::format("{} {} is outside [0, 1]", specs[k].name, v[k]));
      }
    }
    OperatingPoint p;
    p.line = line;
    p.slip = v[0];
    p.kappa = v[1];
    p.rho_e = v[2];
    std::optional<double>* optional[] = {&p.rho_i, &p.sigma, &p.slip_sd, &p.kappa_sd, &p.rho_e_sd};
    for (std::size_t k = kEstimates; k < kColumns; ++k)
      if (columns.has(k)) *optional[k - kEstimates] = v[k];
    points.push_back(p);
  }
  if (points.empty()) throw io::InputError(name, 0, "no operating points after the header");
  return points;
}

}  // namespace

std::vector<OperatingPoint> read_operating_points_csv(const std::string& path, const TableOptions& options) {
  csv::Dialect dialect;
  {
    fccp::LineReader lines(path, csv::stream(path, io::kMaxInputBytes));
    try {
      dialect = csv::read_dialect(lines, path);
    } catch (const fccp::error::base& e) {
      csv::rethrow(e, path, lines.get_file_line(), kHeader);
    }
  }
  if (dialect.header_line == 0) {
    throw io::InputError(path, 0, fmt::format("the file is empty: expected the header '{}'", kHeader));
  }
  const csv::Columns columns = csv::resolve_columns(dialect, columns_of_points(), options, path, kHeader, false);
  return csv::with_separator(dialect.separator,
                             [&](auto sep) { return read_rows<decltype(sep)::value>(path, dialect, columns); });
}

}  // namespace traction::calib
