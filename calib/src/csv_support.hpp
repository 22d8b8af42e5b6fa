#pragma once
// Internal: the pieces every CSV reader of calib/ shares. fast-cpp-csv-parser (Debian
// libfccp-dev) splits lines and columns; cells are read as strings and converted here
// so that every message has the same form, "FILE:LINE: problem".

// csv.h uses std::numeric_limits without including <limits>.
#include <limits>

#include <libfccp/csv.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/table_format.hpp"

namespace traction::calib {
// fast-cpp-csv-parser's namespace ::io, named apart from the project's traction::io.
namespace fccp = ::io;
}  // namespace traction::calib

namespace traction::calib::csv {

// The reader configuration of the project: trimmed cells, RFC-4180 double quotes,
// '#' comment lines and blank lines skipped; the separator as csv_dialect.hpp finds it.
using Trim = fccp::trim_chars<' ', '\t', '\r'>;
template <char Separator>
using Quote = fccp::double_quote_escape<Separator, '"'>;
using Comment = fccp::single_and_empty_line_comment<'#'>;
template <unsigned Columns, char Separator = ','>
using Reader = fccp::CSVReader<Columns, Trim, Quote<Separator>, fccp::throw_on_overflow, Comment>;

// A byte source for the parser that streams `path` through InputStream (atomic_file.hpp):
// a regular file only, at most `limit` bytes, never held whole.
std::unique_ptr<fccp::ByteSourceBase> stream(const std::string& path, std::uint64_t limit);

// The lines of a text in memory as fccp::LineReader splits them: a UTF-8 byte-order mark
// at the start skipped, lines at each LF, one CR before it dropped, the last line with or
// without its LF, a line of kMaxLineBytes or more a line_length_limit_exceeded. Each line
// is copied into one buffer, reused, that the parser may change; the text itself is
// neither copied nor changed (LineReader copies all of it into a 48 MB buffer of its own).
class TextLines {
 public:
  static constexpr std::size_t kMaxLineBytes = std::size_t{1} << 24;  // LineReader's block_len
  TextLines(const char* begin, const char* end);
  // The next line, NUL-terminated; nullptr at the end of the text.
  char* next_line();
  // The line last returned, from 1.
  unsigned get_file_line() const { return line_; }

 private:
  const char* at_;
  const char* end_;
  unsigned line_ = 0;
  std::vector<char> buffer_;
};

// Reader<Columns, Separator> on a text in memory, reading its lines through TextLines:
// the same header matching, cells, comment rows and parser errors, without the copy.
template <unsigned Columns, char Separator>
class TextReader {
 public:
  TextReader(const char* begin, const char* end) : lines_(begin, end) {}

  // As Reader::read_header, the columns' names as the file spells them.
  void read_header(fccp::ignore_column policy, const std::string (&names)[Columns]) {
    char* line = nullptr;
    do {
      line = lines_.next_line();
      if (line == nullptr) throw fccp::error::header_missing();
    } while (Comment::is_comment(line));
    fccp::detail::parse_header_line<Columns, Trim, Quote<Separator>>(line, order_, names, policy);
  }

  // The cells of the next row that is not a comment, trimmed and unescaped, valid until
  // the next call; nullptr for a column the header does not have. False at the end.
  bool read_row(const char* (&cells)[Columns]) {
    char* line = nullptr;
    do {
      line = lines_.next_line();
      if (line == nullptr) return false;
    } while (Comment::is_comment(line));
    fccp::detail::parse_line<Trim, Quote<Separator>>(line, row_, order_);
    std::copy(row_, row_ + Columns, cells);
    return true;
  }

  unsigned get_file_line() const { return lines_.get_file_line(); }

 private:
  TextLines lines_;
  std::vector<int> order_;
  char* row_[Columns] = {};
};

// Checks the bytes of a CSV text as they are read, before the parser sees them: a NUL
// (which the parser takes for the end of a line, silently cutting a cell or dropping a
// row) is an InputError naming line and column; so is a file whose first line break is
// a lone CR (old Mac line ends: the parser would see one line).
class ByteCheck {
 public:
  explicit ByteCheck(std::string file) : file_(std::move(file)) {}
  void scan(const char* data, std::size_t size);
  // At the end of the text: a CR-only file whose last byte is its only CR.
  void finish();

 private:
  std::string file_;
  unsigned line_ = 1;
  std::size_t column_ = 0;
  bool seen_break_ = false;  // a line break decided (LF or CRLF)
  bool pending_cr_ = false;  // a CR before any LF, its next byte not yet seen
};

// ByteCheck over a whole text.
void check_bytes(const std::string& text, const std::string& file);

// Turns a parser error into an InputError for `file`; `line` is the reader's current
// line (the parser's own line number when it has one wins). `expected_header` is the
// header as a user should write it, for the message.
[[noreturn]] void rethrow(const fccp::error::base& e, const std::string& file, unsigned line,
                          const std::string& expected_header);

// Parses a whole cell as a finite double. Anything else (empty, trailing text, NaN,
// inf, out of range) is an InputError naming the column.
double parse_finite(std::string_view cell, const char* column, const std::string& file,
                    unsigned line);

// Parses a point weight: a finite number > 0, else an InputError naming the line.
double parse_weight(std::string_view cell, const std::string& file, unsigned line);

// The weights of a file's points are relative inverse variances (1 / sigma_j^2 up to one
// common factor): scaled in place to mean 1, so that a constant weight is the unweighted
// fit and the costs stay at the size the solvers' tolerances are made for. The largest
// may be at most kMaxWeightRatio times the smallest, else a few points would decide the
// fit alone (InputError for the file, line 0).
inline constexpr double kMaxWeightRatio = 1e6;
void normalise_weights(std::vector<double>& weights, const std::string& file);

// parse_curves_csv without the check of the number of curves: a curves file being
// built (field --append-to-curves) may hold fewer than kMinCurves.
CurveSet parse_curve_rows(const std::string& text, const std::string& name, const TableOptions& options = {});

}  // namespace traction::calib::csv
