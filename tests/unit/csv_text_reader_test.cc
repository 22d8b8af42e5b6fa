// The curves reader splits its text in memory (csv::TextLines, csv::TextReader) instead
// of through fast-cpp-csv-parser's LineReader, which copies the whole text first. Held
// here to the parser's own reader, csv::Reader, as the reference: on generated texts
// full of what a splitter gets wrong (CR, CRLF, a byte-order mark, no final LF, quotes,
// doubled quotes, unclosed quotes, comment and blank lines, separators in quotes,
// missing and extra columns, spaces and tabs around cells, a line at the 16 MiB limit)
// both must give the same rows, cells and line numbers, or the same error at the same
// line. And the reader's result on rows in any order against a reference made here.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include "csv_dialect.hpp"
#include "csv_support.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"

namespace {

using namespace traction::calib;
namespace fccp = ::io;

// What a reader made of a text: each row's line and cells ("" for a missing column),
// then the error it ended with (its type and the line the reader was on), if any.
struct Outcome {
  std::vector<std::pair<unsigned, std::vector<std::string>>> rows;
  std::string error;
  unsigned error_line = 0;
  bool operator==(const Outcome& o) const {
    return rows == o.rows && error == o.error && error_line == o.error_line;
  }
};

std::ostream& operator<<(std::ostream& os, const Outcome& o) {
  for (const auto& [line, cells] : o.rows) {
    os << line << ":";
    for (const std::string& c : cells) os << " [" << c << "]";
    os << "\n";
  }
  return os << "error " << o.error << " at " << o.error_line << "\n";
}

const std::string kNames[4] = {"curve", "slip", "kappa_prime", "weight"};
constexpr auto kIgnore = fccp::ignore_extra_column | fccp::ignore_missing_column;

template <char Sep>
Outcome with_parser(const std::string& text) {
  Outcome out;
  csv::Reader<4, Sep> reader("t.csv", text.data(), text.data() + text.size());
  try {
    reader.read_header(kIgnore, kNames[0], kNames[1], kNames[2], kNames[3]);
    std::vector<std::string> cell(4);
    while (true) {
      for (std::string& c : cell) c.clear();
      if (!reader.read_row(cell[0], cell[1], cell[2], cell[3])) break;
      out.rows.emplace_back(reader.get_file_line(), cell);
    }
  } catch (const fccp::error::base& e) {
    out.error = typeid(e).name();
    out.error_line = reader.get_file_line();
  }
  return out;
}

template <char Sep>
Outcome with_text_reader(const std::string& text) {
  Outcome out;
  csv::TextReader<4, Sep> reader(text.data(), text.data() + text.size());
  try {
    reader.read_header(kIgnore, kNames);
    const char* cell[4] = {};
    while (reader.read_row(cell)) {
      std::vector<std::string> row;
      for (const char* c : cell) row.emplace_back(c != nullptr ? c : "");
      out.rows.emplace_back(reader.get_file_line(), row);
    }
  } catch (const fccp::error::base& e) {
    out.error = typeid(e).name();
    out.error_line = reader.get_file_line();
  }
  return out;
}

// The dialect as read through a line source (the parser's LineReader or TextLines).
template <typename Lines>
std::string dialect_of(Lines&& lines) {
  const csv::Dialect d = csv::read_dialect(lines, "t.csv");
  std::string s = std::string(1, d.separator) + std::to_string(d.header_line);
  for (const csv::HeaderCell& c : d.cells) s += "|" + c.raw;
  return s;
}

// A text of random lines: mostly rows of as many cells as the header has, with every
// kind of trouble now and then.
std::string random_text(std::mt19937& rng, char sep) {
  const std::vector<std::string> cells = {"S1", "0.25", " 0.5 ", "\t1e-3", "\"q\"", "\"a\"\"b\"",
                                          "\"x" + std::string(1, sep) + "y\"", "", "-0", "  ", "\"\""};
  const std::vector<std::string> trouble = {"\"open", "#", "x\"y", "\" q \" ", "\"a\"b"};
  const std::vector<std::string> breaks = {"\n", "\r\n", "\r\r\n", "\n\n", "\n# comment\n", "\n \t \n", "\r"};
  const std::vector<std::string> headers = {"curve,slip,kappa_prime", "curve,slip,kappa_prime,weight",
                                            "slip,curve,kappa_prime", "curve,slip",
                                            "curve,slip,kappa_prime,extra", "\"curve\", slip ,kappa_prime",
                                            "# only a comment", ""};
  std::string t;
  if (rng() % 8 == 0) t += "\xEF\xBB\xBF";
  if (rng() % 4 == 0) t += "# a comment\n\n";
  std::string header = headers[rng() % headers.size()];
  const auto columns = static_cast<int>(std::count(header.begin(), header.end(), ',')) + 1;
  std::replace(header.begin(), header.end(), ',', sep);
  t += header + breaks[rng() % 3];
  const int rows = static_cast<int>(rng() % 12);
  for (int r = 0; r < rows; ++r) {
    const int n = rng() % 10 == 0 ? 2 + static_cast<int>(rng() % 4) : columns;
    for (int c = 0; c < n; ++c) {
      t += c > 0 ? std::string(1, sep) : "";
      t += rng() % 25 == 0 ? trouble[rng() % trouble.size()] : cells[rng() % cells.size()];
    }
    if (r + 1 < rows || rng() % 2 == 0) t += breaks[rng() % (rng() % 10 == 0 ? breaks.size() : 6)];
  }
  return t;
}

TEST(CsvTextReader, RowsCellsLinesAndErrorsAreTheParsersOnRandomTexts) {
  std::mt19937 rng(20261222);
  int errors = 0, rows = 0;
  for (int i = 0; i < 4000; ++i) {
    const char sep = i % 3 == 0 ? ';' : i % 3 == 1 ? '\t' : ',';
    const std::string text = random_text(rng, sep);
    const Outcome expected = sep == ';'    ? with_parser<';'>(text)
                             : sep == '\t' ? with_parser<'\t'>(text)
                                           : with_parser<','>(text);
    const Outcome got = sep == ';'    ? with_text_reader<';'>(text)
                        : sep == '\t' ? with_text_reader<'\t'>(text)
                                      : with_text_reader<','>(text);
    ASSERT_EQ(got, expected) << "text: [" << text << "]";
    ASSERT_EQ(dialect_of(csv::TextLines(text.data(), text.data() + text.size())),
              dialect_of(fccp::LineReader("t.csv", text.data(), text.data() + text.size()))) << "text: [" << text << "]";
    errors += expected.error.empty() ? 0 : 1;
    rows += static_cast<int>(expected.rows.size());
  }
  // The texts reach both the rows and the errors.
  EXPECT_GT(errors, 1500);
  EXPECT_LT(errors, 3000);
  EXPECT_GT(rows, 8000);
}

TEST(CsvTextReader, ALineOf16MiBIsRefusedAtItsLineAsByTheParser) {
  for (const std::size_t length : {csv::TextLines::kMaxLineBytes - 1, csv::TextLines::kMaxLineBytes}) {
    for (const std::string end : {"\n", "\r\n", ""}) {
      std::string text = "curve,slip,kappa_prime\na,0,0\n" + std::string(length - 4, 'x') + ",1,2" + end;
      const Outcome expected = with_parser<','>(text);
      ASSERT_EQ(with_text_reader<','>(text), expected);
      const std::size_t bytes = length + (end == "\r\n" ? 1 : 0);  // the CR is part of the line
      EXPECT_EQ(expected.error.empty(), bytes + 1 <= csv::TextLines::kMaxLineBytes) << expected;
    }
  }
}

TEST(CsvTextReader, ByteCheckFindsWhatTheByteWiseScanFinds) {
  std::mt19937 rng(7);
  const std::string common[] = {"a", ",", "\n", "0.5", "\r\n"};
  int refused = 0;
  for (int i = 0; i < 3000; ++i) {
    std::string text;
    const int n = static_cast<int>(rng() % 40);
    for (int k = 0; k < n; ++k) {
      const auto pick = rng() % 30;
      text += pick == 0 ? std::string(1, '\0') : pick == 1 ? std::string("\r") : common[pick % 5];
    }
    if (rng() % 3 == 0) text.insert(rng() % (text.size() + 1), 1, '\0');
    std::string expected, got;
    try {
      csv::ByteCheck check("t.csv");
      for (const char c : text) check.scan(&c, 1);
      check.finish();
    } catch (const traction::io::InputError& e) {
      expected = e.what();
    }
    try {
      csv::check_bytes(text, "t.csv");
    } catch (const traction::io::InputError& e) {
      got = e.what();
    }
    ASSERT_EQ(got, expected) << "text of " << text.size() << " bytes";
    refused += expected.empty() ? 0 : 1;
  }
  EXPECT_GT(refused, 1500);
  EXPECT_LT(refused, 2500);
}

// Rows of five curves with weights, shuffled, in varied spelling; each curve must come
// back in ascending slip with its own kappa' and weight, the weights scaled to mean 1.
TEST(CsvTextReader, RowsInAnyOrderComeBackSortedWithTheirOwnValues) {
  std::mt19937 rng(11);
  struct Point {
    std::string label;
    double slip, kappa, weight;
  };
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Point> points;
    for (int c = 0; c < 5; ++c) {
      const int n = 8 + static_cast<int>(rng() % 40);
      std::vector<int> slips(200);
      for (int j = 0; j < 200; ++j) slips[j] = j;
      std::shuffle(slips.begin(), slips.end(), rng);
      for (int j = 0; j < n; ++j) {
        const double s = slips[j] / 400.0;  // distinct within a curve, shared between curves
        points.push_back({"soil " + std::to_string(c), s, std::round(1e4 * (0.6 - 0.5 * std::exp(-9 * s))) / 1e4 + static_cast<double>(rng() % 7) * 1e-4,
                          1.0 + static_cast<double>(rng() % 5)});
      }
    }
    if (trial % 2 == 0) std::shuffle(points.begin(), points.end(), rng);
    std::string text = trial % 3 == 0 ? "\xEF\xBB\xBF# points\ncurve , slip,kappa_prime ,weight\r\n" : "curve,slip,kappa_prime,weight\n";
    for (const Point& p : points) {
      char line[128];
      std::snprintf(line, sizeof line, trial % 3 == 1 ? "%s,  %.17g,\t%.6f ,%g\r\n" : "%s,%.17g,%.6f,%g\n", p.label.c_str(), p.slip,
                    p.kappa, p.weight);
      text += line;
      if (rng() % 10 == 0) text += "\n# between\n";
    }
    const CurveSet set = parse_curves_csv(text, "any.csv");
    double mean = 0.0;
    for (const Point& p : points) mean += p.weight / static_cast<double>(points.size());
    std::map<std::string, std::vector<Point>> expected;
    for (const Point& p : points) expected[p.label].push_back(p);
    ASSERT_EQ(set.curves.size(), expected.size());
    for (const ReferenceCurve& c : set.curves) {
      std::vector<Point> e = expected.at(c.label);
      std::sort(e.begin(), e.end(), [](const Point& a, const Point& b) { return a.slip < b.slip; });
      ASSERT_EQ(c.slip.size(), e.size());
      for (std::size_t j = 0; j < e.size(); ++j) {
        EXPECT_EQ(c.slip[j], e[j].slip);
        EXPECT_NEAR(c.kappa_prime[j], e[j].kappa, 1e-12);
        EXPECT_NEAR(c.weight[j], e[j].weight / mean, 1e-12);
      }
    }
    // The first row of each curve, in file order, is its first line.
    EXPECT_EQ(set.curves.front().label, points.front().label);
  }
}

TEST(CsvTextReader, ARepeatedSlipNamesBothLinesInAnyOrder) {
  const std::string rows = "a,0.3,0.1\na,0.1,0.1\nb,0.2,0.1\na,0.2,0.1\na,0.1,0.2\n";
  try {
    parse_curves_csv("curve,slip,kappa_prime\n" + rows, "rep.csv");
    FAIL();
  } catch (const traction::io::InputError& e) {
    EXPECT_STREQ(e.what(), "rep.csv:6: curve 'a' repeats slip 0.1 (first at line 3)");
  }
}

}  // namespace
