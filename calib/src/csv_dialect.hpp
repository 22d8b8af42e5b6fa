#pragma once
// Internal: the spreadsheet dialect of a table (table_format.hpp), shared by the curves
// and field readers. The header row decides the separator and which file column is which
// documented column (names in any case, a unit in brackets or parentheses, renames from
// TableOptions::columns); fast-cpp-csv-parser then reads the rows with that separator,
// given the header cells as the file spells them.

#include <string>
#include <type_traits>
#include <vector>

#include "csv_support.hpp"
#include "traction/calib/table_format.hpp"

namespace traction::calib::csv {

struct HeaderCell {
  std::string raw;   // as the parser sees it: trimmed, quotes removed
  std::string name;  // lower case, without the unit
  std::string unit;  // inside the brackets, trimmed; empty: none given
};

struct Dialect {
  char separator = ',';
  unsigned header_line = 0;  // 0: the file has no header row
  std::vector<HeaderCell> cells;
};

// The first line of `lines` that is neither blank nor a '#' comment, split into cells.
Dialect read_dialect(fccp::LineReader& lines, const std::string& file);
Dialect read_dialect(TextLines& lines, const std::string& file);

// A unit a column accepts: its spelling (compared without case, spaces, '*' or U+00B7)
// and the conversion to the documented unit, value * times / per (a division by 100 or
// 1000 rather than a product with 0.01, so that 12.5 % is the double nearest 0.125).
struct Unit {
  const char* spelling;
  double times;
  double per = 1.0;
};

// The units of a slip column and of a traction ratio column (kappa, kappa'): the
// fraction first (the documented unit), or percent.
const std::vector<Unit>& slip_units();
const std::vector<Unit>& ratio_units();

struct ColumnSpec {
  const char* name;
  bool required;
  std::vector<Unit> units;  // the first is the documented one; no unit written means it
};

struct Columns {
  std::vector<int> cell;                   // per spec: index into Dialect::cells, -1 absent
  std::vector<Unit> unit;                  // per spec: its unit in the file
  std::vector<std::string> parser_names;   // per spec: the header name to give the parser
  std::vector<std::string> ignored;        // named header cells that are no column (logs)
  bool has(std::size_t spec) const { return cell[spec] >= 0; }
  // A value of column `spec` in the documented unit.
  double to_documented(std::size_t spec, double value) const { return value * unit[spec].times / unit[spec].per; }
  // Whether column `spec` is in its documented unit.
  bool documented(std::size_t spec) const { return unit[spec].times == 1.0 && unit[spec].per == 1.0; }
};

// Matches the header to the specs. The spec named "slip" follows options.slip_unit.
// InputError at the header line, with the fix: a required column missing, two cells for
// one column, a unit the column does not take, a --columns name that is no column or not
// in the header, and (unless `ignore_unknown`) a named cell that is no column.
Columns resolve_columns(const Dialect& dialect, const std::vector<ColumnSpec>& specs,
                        const TableOptions& options, const std::string& file,
                        const std::string& expected_header, bool ignore_unknown);

// The cell as a C-locale number text: in a ';' or tab file one decimal comma becomes a point.
std::string number_text(const std::string& cell, const Dialect& dialect);

// True when every cell is empty: a spreadsheet's blank row (",,"), skipped.
bool all_empty(const std::string* cells, std::size_t n);

// The percent heuristic of every reader: `value` is outside [-limit, limit] but within
// 100 times it. Then percent_fix names the header (and option) that say so.
bool looks_like_percent(double value, double limit);
std::string percent_fix(const char* column);

// Calls f(std::integral_constant<char, SEP>{}) for the dialect's separator, so that a
// reader is written once as a template on its separator.
template <class F>
decltype(auto) with_separator(char separator, F&& f) {
  switch (separator) {
    case ';':
      return f(std::integral_constant<char, ';'>{});
    case '\t':
      return f(std::integral_constant<char, '\t'>{});
    default:
      return f(std::integral_constant<char, ','>{});
  }
}

}  // namespace traction::calib::csv
