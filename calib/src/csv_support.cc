#include "csv_support.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace traction::calib::csv {

void rethrow(const io::error::base& e, const std::string& file, unsigned line,
             const std::string& expected_header) {
  if (const auto* with_line = dynamic_cast<const io::error::with_file_line*>(&e)) {
    if (with_line->file_line > 0) line = static_cast<unsigned>(with_line->file_line);
  }
  if (const auto* open = dynamic_cast<const io::error::can_not_open_file*>(&e)) {
    throw InputError(file, 0,
                     std::string("cannot open the file") +
                         (open->errno_value ? std::string(": ") + std::strerror(open->errno_value) : ""));
  }
  if (dynamic_cast<const io::error::header_missing*>(&e)) {
    throw InputError(file, 0, "the file is empty: expected the header row '" + expected_header + "'");
  }
  if (const auto* col = dynamic_cast<const io::error::missing_column_in_header*>(&e)) {
    throw InputError(file, line,
                     std::string("header has no column '") + col->column_name + "': expected '" +
                         expected_header + "'");
  }
  if (const auto* col = dynamic_cast<const io::error::extra_column_in_header*>(&e)) {
    throw InputError(file, line,
                     std::string("header has an unknown column '") + col->column_name +
                         "': expected '" + expected_header + "'");
  }
  if (const auto* col = dynamic_cast<const io::error::duplicated_column_in_header*>(&e)) {
    throw InputError(file, line, std::string("header repeats the column '") + col->column_name + "'");
  }
  if (dynamic_cast<const io::error::too_few_columns*>(&e)) {
    throw InputError(file, line, "too few cells: expected the columns '" + expected_header + "'");
  }
  if (dynamic_cast<const io::error::too_many_columns*>(&e)) {
    throw InputError(file, line, "too many cells: expected the columns '" + expected_header + "'");
  }
  if (dynamic_cast<const io::error::escaped_string_not_closed*>(&e)) {
    throw InputError(file, line, "a quote opens a cell that is not closed on this line (labels cannot hold quotes or line breaks)");
  }
  if (dynamic_cast<const io::error::line_length_limit_exceeded*>(&e)) {
    throw InputError(file, line, "line too long");
  }
  throw InputError(file, line, e.what());
}

double parse_finite(const std::string& cell, const char* column, const std::string& file,
                    unsigned line) {
  if (cell.empty()) throw InputError(file, line, std::string("empty cell in column '") + column + "'");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(cell.c_str(), &end);
  if (end != cell.c_str() + cell.size()) {
    throw InputError(file, line,
                     std::string("'") + cell + "' in column '" + column + "' is not a number");
  }
  if (!std::isfinite(v) || errno == ERANGE) {
    if (!(errno == ERANGE && std::isfinite(v) && v != 0.0)) {  // subnormal underflow is fine
      throw InputError(file, line,
                       std::string("'") + cell + "' in column '" + column + "' is not a finite number");
    }
  }
  return v;
}

void check_label(const std::string& label, const std::string& file, unsigned line) {
  if (label.empty()) throw InputError(file, line, "empty curve label");
  if (label.size() > 64) throw InputError(file, line, "curve label longer than 64 bytes");
  for (unsigned char c : label) {
    if (c < 0x20 || c == 0x7f) throw InputError(file, line, "curve label has a control character");
    if (c == '"' || c == '\'' || c == '\\') {
      throw InputError(file, line, "curve label has a quote or backslash: '" + label + "'");
    }
  }
  if (label.find("*/") != std::string::npos || label.find("/*") != std::string::npos ||
      label.find("//") != std::string::npos) {
    throw InputError(file, line, "curve label has a comment delimiter: '" + label + "'");
  }
}

}  // namespace traction::calib::csv
