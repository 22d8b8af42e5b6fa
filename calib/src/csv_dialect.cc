#include "csv_dialect.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

namespace traction::calib {

bool parse_column_names(const std::string& text, std::map<std::string, std::string>& columns,
                        std::string& error) {
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t end = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, end - at);
    at = end + 1;
    if (item.empty() && end == text.size() && !columns.empty()) break;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      error = "--columns: '" + item + "' is not NAME=COLUMN (e.g. curve=Soil,slip=Slip)";
      return false;
    }
    std::string key = item.substr(0, eq);
    std::transform(key.begin(), key.end(), key.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (!columns.emplace(key, item.substr(eq + 1)).second) {
      error = "--columns: '" + key + "' is given twice";
      return false;
    }
  }
  return true;
}

bool parse_slip_unit(const std::string& text, SlipUnit& unit) {
  if (text == "percent") unit = SlipUnit::kPercent;
  else if (text == "fraction") unit = SlipUnit::kFraction;
  else return false;
  return true;
}

namespace csv {

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s, const char* chars = " \t\r") {
  const auto b = s.find_first_not_of(chars);
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(chars) - b + 1);
}

// A unit as compared: lower case, without spaces, '*' and the middle dot.
std::string unit_key(const std::string& unit) {
  std::string out;
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(unit[i]);
    if (c == ' ' || c == '*') continue;
    if (c == 0xC2 && i + 1 < unit.size() && static_cast<unsigned char>(unit[i + 1]) == 0xB7) {
      ++i;
      continue;
    }
    out += static_cast<char>(std::tolower(c));
  }
  return out;
}

// Splits a header line as the parser does: separators outside double quotes, each cell
// trimmed, then its quotes removed ("" is one quote).
std::vector<std::string> split(const std::string& line, char separator) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == separator && !quoted) {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  cells.push_back(cell);
  for (std::string& s : cells) {
    s = trim(s);
    if (s.size() >= 2 && s.front() == '"' && s.back() == '"') {
      std::string u;
      for (std::size_t i = 1; i + 1 < s.size(); ++i) {
        u += s[i];
        if (s[i] == '"' && s[i + 1] == '"') ++i;
      }
      s = u;
    }
  }
  return cells;
}

// Separators of the header outside quotes.
std::size_t count_outside_quotes(const std::string& line, char separator) {
  std::size_t n = 0;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    n += (c == separator && !quoted) ? 1 : 0;
  }
  return n;
}

HeaderCell header_cell(const std::string& raw) {
  HeaderCell h;
  h.raw = raw;
  std::string name = raw;
  const char close = name.empty() ? '\0' : name.back();
  const char open = close == ']' ? '[' : close == ')' ? '(' : '\0';
  if (open != '\0') {
    const std::size_t at = name.rfind(open);
    if (at != std::string::npos && at > 0) {
      h.unit = trim(name.substr(at + 1, name.size() - at - 2));
      name = name.substr(0, at);
    }
  }
  h.name = lower(trim(name));
  return h;
}

std::string unit_list(const std::vector<Unit>& units) {
  std::string out;
  for (const Unit& u : units) out += (out.empty() ? "" : ", ") + std::string("[") + u.spelling + "]";
  return out;
}

}  // namespace

namespace {

template <class Lines>
Dialect dialect_of(Lines& lines, const std::string& file) {
  Dialect d;
  while (true) {
    const char* raw = nullptr;
    try {
      raw = lines.next_line();
    } catch (const fccp::error::base& e) {
      rethrow(e, file, lines.get_file_line(), "a header row");
    }
    if (raw == nullptr) return d;
    const std::string line = raw;
    // The parser's comment rule: '#' first, or only blanks.
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t") == std::string::npos) continue;
    std::size_t best = count_outside_quotes(line, ',');
    for (const char candidate : {';', '\t'}) {
      const std::size_t n = count_outside_quotes(line, candidate);
      if (n > best) best = n, d.separator = candidate;
    }
    d.header_line = lines.get_file_line();
    for (const std::string& cell : split(line, d.separator)) d.cells.push_back(header_cell(cell));
    return d;
  }
}

}  // namespace

Dialect read_dialect(fccp::LineReader& lines, const std::string& file) { return dialect_of(lines, file); }

Dialect read_dialect(TextLines& lines, const std::string& file) { return dialect_of(lines, file); }

namespace {

// What resolve_columns works on: the header, the specs, the user's options and the
// message's parts.
struct HeaderMatch {
  const Dialect& dialect;
  const std::vector<ColumnSpec>& specs;
  const TableOptions& options;
  const std::string& file;
  const std::string& expected_header;

  std::vector<ColumnSpec>::const_iterator spec_named(const std::string& name) const {
    return std::find_if(specs.begin(), specs.end(), [&](const ColumnSpec& s) { return name == s.name; });
  }
  [[noreturn]] void fail(const std::string& problem) const {
    throw io::InputError(file, dialect.header_line, problem);
  }
};

// Every key of --columns must be a column of the file's kind.
void check_renames(const HeaderMatch& m) {
  std::string known;
  for (const ColumnSpec& s : m.specs) known += (known.empty() ? "" : ", ") + std::string(s.name);
  for (const auto& [key, name] : m.options.columns) {
    if (m.spec_named(key) == m.specs.end())
      m.fail(fmt::format("--columns names '{}', which is not a column of this file (columns: {})", key, known));
  }
}

// Which header cell is which spec (renamed columns go by their new name only); a cell
// that is no column is refused unless `ignore_unknown`, then listed in c.ignored.
void match_cells(const HeaderMatch& m, bool ignore_unknown, Columns& c) {
  for (std::size_t i = 0; i < m.dialect.cells.size(); ++i) {
    const HeaderCell& h = m.dialect.cells[i];
    if (h.name.empty()) continue;  // a spreadsheet's trailing empty cells
    std::string as = h.name;
    bool renamed = false;
    for (const auto& [key, name] : m.options.columns) {
      if (lower(name) == h.name) as = key, renamed = true;
    }
    if (!renamed && m.options.columns.count(h.name) != 0) as.clear();
    const auto spec = as.empty() ? m.specs.end() : m.spec_named(as);
    if (spec == m.specs.end()) {
      if (ignore_unknown) {
        c.ignored.push_back(h.raw);
        continue;
      }
      const auto renamed_away = m.options.columns.find(h.name);
      if (renamed_away != m.options.columns.end()) {
        m.fail(fmt::format("header has the column '{}', and --columns {}={} names another for it: drop "
                           "that item of --columns, or the column",
                           h.raw, renamed_away->first, renamed_away->second));
      }
      m.fail(fmt::format("header has an unknown column '{}': expected '{}' (any case, a unit in "
                         "brackets); if it holds one of them, say which with --columns NAME={}",
                         h.raw, m.expected_header, h.name));
    }
    const std::size_t k = static_cast<std::size_t>(spec - m.specs.begin());
    if (c.cell[k] >= 0) {
      m.fail(fmt::format("header has two columns for '{}': '{}' and '{}'; keep one", spec->name,
                         m.dialect.cells[static_cast<std::size_t>(c.cell[k])].raw, h.raw));
    }
    c.cell[k] = static_cast<int>(i);
  }
}

[[noreturn]] void missing_column(const HeaderMatch& m, const ColumnSpec& s) {
  const auto renamed = m.options.columns.find(s.name);
  if (renamed == m.options.columns.end()) {
    m.fail(fmt::format("header has no column '{}': expected '{}' (any case, a unit in brackets; "
                       "another name: --columns {}=NAME)",
                       s.name, m.expected_header, s.name));
  }
  std::string names;
  for (const HeaderCell& h : m.dialect.cells)
    if (!h.raw.empty()) names += (names.empty() ? "'" : ", '") + h.raw + "'";
  m.fail(fmt::format("header has no column '{}' (--columns {}={}); its names: {}", renamed->second, s.name,
                     renamed->second, names));
}

// Spec k's unit in the file: the one its header cell names (a unit the column does not
// take is refused), or for the slip without one, --slip-unit's; the header and
// --slip-unit may not disagree.
void resolve_unit(const HeaderMatch& m, std::size_t k, Columns& c) {
  const ColumnSpec& s = m.specs[k];
  const HeaderCell& h = m.dialect.cells[static_cast<std::size_t>(c.cell[k])];
  const bool slip = std::string(s.name) == "slip";
  if (h.unit.empty()) {
    if (slip && m.options.slip_unit == SlipUnit::kPercent) c.unit[k] = Unit{"%", 1.0, 100.0};
    return;
  }
  if (s.units.empty()) return;  // a column without a unit (weights): any label is kept
  const auto u = std::find_if(s.units.begin(), s.units.end(),
                              [&](const Unit& x) { return unit_key(x.spelling) == unit_key(h.unit); });
  if (u == s.units.end()) {
    m.fail(fmt::format("column '{}' has the unit [{}]; it takes {} (or write no unit for [{}])", h.raw, h.unit,
                       unit_list(s.units), s.units.front().spelling));
  }
  c.unit[k] = *u;
  if (slip && m.options.slip_unit != SlipUnit::kHeader &&
      (m.options.slip_unit == SlipUnit::kPercent) != !c.documented(k)) {
    m.fail(fmt::format("the header says '{}' and --slip-unit says {}: drop one of them", h.raw,
                       m.options.slip_unit == SlipUnit::kPercent ? "percent" : "fraction"));
  }
}

}  // namespace

Columns resolve_columns(const Dialect& dialect, const std::vector<ColumnSpec>& specs,
                        const TableOptions& options, const std::string& file,
                        const std::string& expected_header, bool ignore_unknown) {
  const HeaderMatch m{dialect, specs, options, file, expected_header};
  check_renames(m);
  Columns c;
  c.cell.assign(specs.size(), -1);
  c.unit.assign(specs.size(), Unit{"", 1.0});
  match_cells(m, ignore_unknown, c);
  for (std::size_t k = 0; k < specs.size(); ++k) {
    if (c.cell[k] >= 0) {
      resolve_unit(m, k, c);
    } else if (specs[k].required) {
      missing_column(m, specs[k]);
    }
  }
  for (std::size_t k = 0; k < specs.size(); ++k) {
    c.parser_names.push_back(c.cell[k] >= 0 ? dialect.cells[static_cast<std::size_t>(c.cell[k])].raw
                                            : std::string("\x1f(absent) ") + specs[k].name);
  }
  return c;
}

std::string number_text(const std::string& cell, const Dialect& dialect) {
  if (dialect.separator == ',') return cell;
  const std::size_t comma = cell.find(',');
  if (comma == std::string::npos || cell.find(',', comma + 1) != std::string::npos ||
      cell.find('.') != std::string::npos)
    return cell;
  std::string out = cell;
  out[comma] = '.';
  return out;
}

bool all_empty(const std::string* cells, std::size_t n) {
  return std::all_of(cells, cells + n, [](const std::string& c) { return c.empty(); });
}

const std::vector<Unit>& slip_units() {
  static const std::vector<Unit> units = {{"-", 1.0}, {"1", 1.0}, {"fraction", 1.0}, {"%", 1.0, 100.0}, {"percent", 1.0, 100.0}};
  return units;
}

const std::vector<Unit>& ratio_units() {
  static const std::vector<Unit> units = {{"-", 1.0}, {"1", 1.0}, {"%", 1.0, 100.0}, {"percent", 1.0, 100.0}};
  return units;
}

bool looks_like_percent(double value, double limit) {
  return std::fabs(value) > limit && std::fabs(value) <= 100.0 * limit;
}

std::string percent_fix(const char* column) {
  return fmt::format(": it looks like percent; write the header '{} [%]'{}, or give it as a fraction (15 % as 0.15)",
                     column, std::string(column) == "slip" ? " or pass --slip-unit percent" : "");
}

}  // namespace csv
}  // namespace traction::calib
