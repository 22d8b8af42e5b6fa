#include "csv_support.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include "traction/io/atomic_file.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/number.hpp"

namespace traction::calib::csv {

namespace {

class StreamSource final : public fccp::ByteSourceBase {
 public:
  StreamSource(const std::string& path, std::uint64_t limit) : in_(path, limit), check_(path) {}
  int read(char* buffer, int size) override {
    const std::size_t n = in_.read(buffer, static_cast<std::size_t>(size));
    check_.scan(buffer, n);
    if (n == 0) check_.finish();
    return static_cast<int>(n);
  }

 private:
  io::InputStream in_;
  ByteCheck check_;
};

[[noreturn]] void cr_only(const std::string& file) {
  throw io::InputError(file, 1, "lines end in a lone CR (old Mac line breaks): save the file with LF or CRLF line breaks");
}

}  // namespace

void ByteCheck::scan(const char* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    const char c = data[i];
    if (pending_cr_) {
      if (c != '\n') cr_only(file_);
      pending_cr_ = false;
    }
    ++column_;
    if (c == '\0') {
      throw io::InputError(file_, line_,
                       fmt::format("a NUL byte at column {}: not a text file, or a cell cut short", column_));
    }
    if (c == '\r' && !seen_break_) pending_cr_ = true;
    if (c == '\n') {
      seen_break_ = true;
      ++line_;
      column_ = 0;
    }
  }
}

void ByteCheck::finish() {
  if (pending_cr_) cr_only(file_);
}

void check_bytes(const std::string& text, const std::string& file) {
  // Only a NUL, or a CR before the first LF, can fail the check: the byte-wise scan
  // runs up to the first LF, and beyond it only from a NUL found by memchr on (it
  // throws there, naming the NUL's line and column).
  ByteCheck check(file);
  const char* const begin = text.data();
  const std::size_t size = text.size();
  const void* lf = std::memchr(begin, '\n', size);
  const std::size_t head = lf != nullptr ? static_cast<std::size_t>(static_cast<const char*>(lf) - begin) + 1 : size;
  check.scan(begin, head);
  if (std::memchr(begin + head, '\0', size - head) != nullptr) check.scan(begin + head, size - head);
  check.finish();
}

TextLines::TextLines(const char* begin, const char* end) : at_(begin), end_(end) {
  if (end - begin >= 3 && begin[0] == '\xEF' && begin[1] == '\xBB' && begin[2] == '\xBF') at_ += 3;
}

char* TextLines::next_line() {
  if (at_ == end_) return nullptr;
  ++line_;
  const void* lf = std::memchr(at_, '\n', static_cast<std::size_t>(end_ - at_));
  const char* const stop = lf != nullptr ? static_cast<const char*>(lf) : end_;
  std::size_t length = static_cast<std::size_t>(stop - at_);
  if (length + 1 > kMaxLineBytes) {
    fccp::error::line_length_limit_exceeded e;
    e.set_file_line(static_cast<int>(line_));
    throw e;
  }
  buffer_.assign(at_, stop);
  if (length > 0 && buffer_[length - 1] == '\r') buffer_[--length] = '\0';
  buffer_.push_back('\0');
  at_ = lf != nullptr ? stop + 1 : end_;
  return buffer_.data();
}

std::unique_ptr<fccp::ByteSourceBase> stream(const std::string& path, std::uint64_t limit) {
  return std::make_unique<StreamSource>(path, limit);
}

void rethrow(const fccp::error::base& e, const std::string& file, unsigned line,
             const std::string& expected_header) {
  if (const auto* with_line = dynamic_cast<const fccp::error::with_file_line*>(&e)) {
    if (with_line->file_line > 0) line = static_cast<unsigned>(with_line->file_line);
  }
  if (const auto* open = dynamic_cast<const fccp::error::can_not_open_file*>(&e)) {
    throw io::InputError(file, 0,
                     std::string("cannot open the file") +
                         (open->errno_value ? std::string(": ") + std::strerror(open->errno_value) : ""));
  }
  if (dynamic_cast<const fccp::error::header_missing*>(&e)) {
    throw io::InputError(file, 0, "the file is empty: expected the header row '" + expected_header + "'");
  }
  if (const auto* col = dynamic_cast<const fccp::error::missing_column_in_header*>(&e)) {
    throw io::InputError(file, line,
                     std::string("header has no column '") + col->column_name + "': expected '" +
                         expected_header + "'");
  }
  if (const auto* col = dynamic_cast<const fccp::error::extra_column_in_header*>(&e)) {
    throw io::InputError(file, line,
                     std::string("header has an unknown column '") + col->column_name +
                         "': expected '" + expected_header + "'");
  }
  if (const auto* col = dynamic_cast<const fccp::error::duplicated_column_in_header*>(&e)) {
    throw io::InputError(file, line, std::string("header repeats the column '") + col->column_name + "'");
  }
  if (dynamic_cast<const fccp::error::too_few_columns*>(&e)) {
    throw io::InputError(file, line, "too few cells: expected the columns '" + expected_header + "'");
  }
  if (dynamic_cast<const fccp::error::too_many_columns*>(&e)) {
    throw io::InputError(file, line, "too many cells: expected the columns '" + expected_header + "'");
  }
  if (dynamic_cast<const fccp::error::escaped_string_not_closed*>(&e)) {
    throw io::InputError(file, line, "a quote opens a cell that is not closed on this line (labels cannot hold quotes or line breaks)");
  }
  if (dynamic_cast<const fccp::error::line_length_limit_exceeded*>(&e)) {
    throw io::InputError(file, line, "a line is longer than 16 MiB: is this a CSV text file?");
  }
  throw io::InputError(file, line, e.what());
}

double parse_finite(std::string_view cell, const char* column, const std::string& file,
                    unsigned line) {
  if (cell.empty()) throw io::InputError(file, line, std::string("empty cell in column '") + column + "'");
  const std::optional<double> v = io::parse_number(cell);
  if (!v) {
    throw io::InputError(file, line,
                     "'" + std::string(cell) + "' in column '" + column + "' is not a number");
  }
  if (!std::isfinite(*v)) {
    throw io::InputError(file, line,
                     "'" + std::string(cell) + "' in column '" + column + "' is not a finite number");
  }
  return *v;
}

double parse_weight(std::string_view cell, const std::string& file, unsigned line) {
  const double w = parse_finite(cell, "weight", file, line);
  if (!(w > 0.0)) throw io::InputError(file, line, fmt::format("weight {} is not positive", w));
  return w;
}

void normalise_weights(std::vector<double>& weights, const std::string& file) {
  if (weights.empty()) return;
  const auto [lo, hi] = std::minmax_element(weights.begin(), weights.end());
  if (!(*hi / *lo <= kMaxWeightRatio)) {
    throw io::InputError(file, 0,
                     fmt::format("weights range from {} to {}, more than a factor {:g}: a few points would "
                                 "decide the fit alone",
                                 *lo, *hi, kMaxWeightRatio));
  }
  // Divided by the largest first: a constant 4e-320 then becomes 1, not a cost below
  // the solver's tolerances.
  const double top = *hi;
  double mean = 0.0;
  for (double w : weights) mean += w / top;
  mean /= static_cast<double>(weights.size());
  for (double& w : weights) w = w / top / mean;
}

}  // namespace traction::calib::csv

namespace traction::calib {

namespace {

// Decodes one UTF-8 sequence at s[i]; returns its length, 0 when it is not valid
// (overlong, surrogate, above U+10FFFF, truncated).
std::size_t utf8_sequence(const std::string& s, std::size_t i, char32_t& cp) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char c = b(0);
  std::size_t n = 0;
  if (c < 0x80) {
    cp = c;
    return 1;
  }
  if ((c & 0xE0) == 0xC0) n = 2, cp = c & 0x1F;
  else if ((c & 0xF0) == 0xE0) n = 3, cp = c & 0x0F;
  else if ((c & 0xF8) == 0xF0) n = 4, cp = c & 0x07;
  else return 0;
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((b(k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b(k) & 0x3F);
  }
  static constexpr char32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

// Code points that change how the text around them is shown or read, or show as
// nothing, so that two labels look identical: C1 controls, bidirectional embeddings,
// overrides and isolates, line and paragraph separators, the byte-order mark, and
// Unicode's default-ignorable code points (soft hyphen, combining grapheme joiner,
// Hangul fillers, Mongolian and other variation selectors, invisible operators,
// interlinear annotations, tags).
bool invisible_or_bidi(char32_t cp) {
  return (cp >= 0x80 && cp <= 0x9F) || cp == 0x00AD || cp == 0x034F || cp == 0x061C || cp == 0x115F ||
         cp == 0x1160 || cp == 0x17B4 || cp == 0x17B5 || (cp >= 0x180B && cp <= 0x180F) ||
         (cp >= 0x200B && cp <= 0x200F) || (cp >= 0x2028 && cp <= 0x202E) || (cp >= 0x2060 && cp <= 0x206F) ||
         cp == 0x3164 || (cp >= 0xFE00 && cp <= 0xFE0F) || cp == 0xFEFF || cp == 0xFFA0 ||
         (cp >= 0xFFF0 && cp <= 0xFFFB) || (cp >= 0x1BCA0 && cp <= 0x1BCA3) || (cp >= 0x1D173 && cp <= 0x1D17A) ||
         (cp >= 0xE0000 && cp <= 0xE0FFF);
}

}  // namespace

void check_label(const std::string& label, const std::string& file, unsigned line, const char* what) {
  const std::string w = what;
  if (label.empty()) throw io::InputError(file, line, "empty " + w);
  if (label.size() > 64) throw io::InputError(file, line, w + " longer than 64 bytes");
  for (std::size_t i = 0; i < label.size();) {
    char32_t cp = 0;
    const std::size_t n = utf8_sequence(label, i, cp);
    if (n == 0) throw io::InputError(file, line, w + " is not valid UTF-8");
    if (cp < 0x20 || cp == 0x7f) throw io::InputError(file, line, w + " has a control character");
    if (invisible_or_bidi(cp)) {
      throw io::InputError(file, line,
                       fmt::format("{} has the invisible or bidirectional control character U+{:04X}", w,
                                   static_cast<unsigned>(cp)));
    }
    i += n;
  }
  // Printed into C++ comments, JSON, CSV cells and plot titles, read back by the
  // curves reader (which trims cells and skips '#' lines) and opened by spreadsheets.
  if (label.find_first_of("\"'\\") != std::string::npos) {
    throw io::InputError(file, line, w + " has a quote or backslash: '" + label + "'");
  }
  if (label.find(',') != std::string::npos) throw io::InputError(file, line, w + " has a comma: '" + label + "'");
  if (label.find("*/") != std::string::npos || label.find("/*") != std::string::npos ||
      label.find("//") != std::string::npos) {
    throw io::InputError(file, line, w + " has a comment delimiter: '" + label + "'");
  }
  if (label.front() == ' ' || label.back() == ' ') {
    throw io::InputError(file, line, w + " starts or ends with a space: '" + label + "'");
  }
  if (label.front() == '#') throw io::InputError(file, line, w + " starts with '#', which marks a comment line");
  if (std::strchr("=+-@", label.front()) != nullptr) {
    throw io::InputError(file, line, w + " starts with '" + label.substr(0, 1) + "', which spreadsheets read as a formula");
  }
}

}  // namespace traction::calib
