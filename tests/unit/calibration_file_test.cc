// calib::parse_calibration: the tools' reader of a report or a generated header. The
// reference is what the compiler makes of the same text (generated_calibration, the
// committed header's literals compiled in) and the calibration the pipeline produced.
#include "traction_source_paths.hpp"
#include "traction/calib/calibration_file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "traction/io/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/report.hpp"
#include "traction/runtime/generated_calibration.hpp"

#include <nlohmann/json.hpp>

namespace {

using traction::calib::CalibrationFile;
using traction::io::InputError;
using traction::calib::parse_calibration;
namespace rt = traction::runtime;

const std::string kSource = TRACTION_SOURCE_DIR;

void expect_same_bits(const rt::Calibration<double>& a, const rt::Calibration<double>& b) {
  EXPECT_EQ(a.n, b.n);
  EXPECT_EQ(a.s1, b.s1);
  for (int i = 0; i < rt::kParamCount; ++i)
    for (int j = 0; j < rt::kSubparamsPerParam; ++j) EXPECT_EQ(a.sub[i][j], b.sub[i][j]) << i << "," << j;
}

TEST(CalibrationFile, CommittedHeaderReadsAsTheCompilerReadsIt) {
  const CalibrationFile f = traction::calib::read_calibration_file(kSource + "/generated/traction_params.hpp");
  EXPECT_EQ(f.format, "header");
  EXPECT_EQ(f.model, rt::generated_model());
  EXPECT_EQ(f.input_sha256, traction::generated::kInputSha256);
  EXPECT_EQ(f.method, traction::generated::kMethod);
  expect_same_bits(f.calibration, rt::generated_calibration<double>());
}

TEST(CalibrationFile, CommittedReportHoldsTheCompiledInFamily) {
  const CalibrationFile f = traction::calib::read_calibration_file(kSource + "/generated/traction_params.report.json");
  EXPECT_EQ(f.format, "report");
  EXPECT_EQ(f.input_sha256, traction::generated::kInputSha256);
  expect_same_bits(f.calibration, rt::generated_calibration<double>());
}

// What the generator writes and the pipeline's report, for both models, read back to
// the calibration they were made from, bit for bit.
TEST(CalibrationFile, GeneratedHeaderAndReportRoundTripBothModels) {
  for (const rt::CurveModel model : {rt::CurveModel::kTwoExponential, rt::CurveModel::kTwoExponentialLinear}) {
    traction::calib::CalibrationOptions opt;
    opt.model = model;
    const auto r = traction::calib::calibrate(traction::calib::read_curves_csv(kSource + "/data/soils.csv"), opt);
    ASSERT_TRUE(r.ok) << r.refusal;
    const CalibrationFile h = parse_calibration(traction::calib::generate_header(r), "h.hpp");
    const CalibrationFile j = parse_calibration(traction::calib::calibration_report(r).dump(2), "r.json");
    for (const CalibrationFile* f : {&h, &j}) {
      EXPECT_EQ(f->model, model);
      expect_same_bits(f->calibration, r.calibration);
    }
    if (model == rt::CurveModel::kTwoExponentialLinear) {
      EXPECT_NE(h.calibration.sub[rt::kD][0], 0.0);  // the linear term is there
    }
  }
}

std::string committed_header() {
  return traction::io::read_input_file(kSource + "/generated/traction_params.hpp");
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The message names file and line and the problem.
void expect_error(const std::string& text, unsigned line, const std::string& problem) {
  try {
    parse_calibration(text, "t.hpp");
    ADD_FAILURE() << "accepted: " << problem;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "t.hpp");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_THAT(e.problem(), testing::HasSubstr(problem));
  }
}

unsigned line_of(const std::string& text, const std::string& what) {
  const auto at = text.find(what);
  return 1u + static_cast<unsigned>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

TEST(CalibrationFile, HeaderOfAnotherShapeIsRefusedWithFileAndLine) {
  const std::string h = committed_header();
  const std::string not_a_line = "not a line of a generated traction_params.hpp";
  const unsigned schema = line_of(h, "inline constexpr int kSchemaVersion");
  expect_error(replaced(h, "kSchemaVersion = 3;", "kSchemaVersion = 4;"), schema,
               "schema version 4; this tool reads version 3");
  expect_error(replaced(h, "inline constexpr int kCurveCount", "inline constexpr int kNew = 1;\ninline constexpr int kCurveCount"),
               line_of(h, "inline constexpr int kCurveCount"), not_a_line);
  expect_error(replaced(h, "inline constexpr double kSlipMax = 0.5;", "inline constexpr double kSlipMax = 0.5;\ninline constexpr double kSlipMax = 0.5;"),
               line_of(h, "inline constexpr double kSlipMax") + 1, not_a_line);
  expect_error(replaced(h, "inline constexpr double kSlipMax = 0.5;\n", ""), line_of(h, "inline constexpr double kSlipMax"),
               "expected 'inline constexpr double kSlipMax = {s1};'");
  expect_error(replaced(h, "inline constexpr double kSlipMax = 0.5;", "inline constexpr double kSlipMax = 1e999;"),
               line_of(h, "inline constexpr double kSlipMax"), "not a finite number");
  // A header of the paper's model (the committed one is the default's choice), whose d row is 0.
  const std::string p = traction::calib::generate_header(
      traction::calib::calibrate(traction::calib::read_curves_csv(kSource + "/data/soils.csv")));
  expect_error(replaced(p, "{0.0, 0.0, 0.0},  // d\n", ""), line_of(p, "{0.0, 0.0, 0.0},  // d"), not_a_line);
  expect_error(replaced(p, "{0.0, 0.0, 0.0},  // d", "{0.0, 0.0, 0.01},  // d"), 0, "row d is not zero");
  expect_error(replaced(h, "namespace traction::generated {", "namespace other {"), line_of(h, "namespace traction"),
               not_a_line);
  expect_error(replaced(h, "kCurveCount = 25;", "kCurveCount = 1;"), 0, "the runtime rejects this family");
  expect_error(replaced(p, "\"two_exponential\"", "\"three_exponential\""), line_of(p, "inline constexpr char kModel"), "unknown curve model");
  expect_error("// " + std::string(5000, 'x') + "\n" + h, 1, "line longer than 1000 characters");
}

// Texts on which a compiler and a looser reader would read different tables: each is
// refused at the line where it leaves the generator's grammar.
TEST(CalibrationFile, HeaderThatACompilerReadsOtherwiseIsRefused) {
  const std::string h = committed_header();
  const unsigned guard = line_of(h, "#ifndef TRACTION_GENERATED");
  const unsigned count = line_of(h, "inline constexpr int kCurveCount");
  // The shipped table where the preprocessor skips it, another one after a #define.
  const std::string table_start = "inline constexpr int kSchemaVersion";
  const std::string code = h.substr(h.find(table_start), h.find("}  // namespace traction::generated") - h.find(table_start));
  expect_error(replaced(h, "#ifndef TRACTION_GENERATED_TRACTION_PARAMS_HPP\n",
                        "#ifndef __cplusplus\n" + code + "#endif\n#ifndef TRACTION_GENERATED_TRACTION_PARAMS_HPP\n"),
               guard, "expected '#ifndef TRACTION_GENERATED_TRACTION_PARAMS_HPP'");
  expect_error(replaced(h, "#define TRACTION_GENERATED_TRACTION_PARAMS_HPP\n",
                        "#define TRACTION_GENERATED_TRACTION_PARAMS_HPP\n#define kCurveCount kOther\n"),
               guard + 2, "not a line of a generated traction_params.hpp");
  // Octal to a compiler (25), 31 to a reader that only checks digits.
  expect_error(replaced(h, "kCurveCount = 25;", "kCurveCount = 031;"), count, "'031' is not a decimal integer");
  expect_error(replaced(h, "kSlipMax = 0.5;", "kSlipMax = 0x1p-1;"), count + 1, "'0x1p-1' is not a finite number");
  // A comment continued onto the d row for the compiler only.
  const unsigned c1 = line_of(h, "// c1");
  expect_error(replaced(h, "},  // c1\n", "},  // c1 \\\n"), c1, "a backslash");
  expect_error(replaced(h, "},  // c1\n", "},  // c1 ?\?/\n"), c1, "trigraph");
  // Line breaks and bytes the reader and a compiler may split differently.
  expect_error(replaced(h, "},  // c1\n", "},  // c1\r{9.0, 0.0, 0.0},\n"), c1, "control character 0x0D");
  expect_error(replaced(h, "},  // c1\n", std::string("},  // c1") + '\0' + "\n"), c1, "control character 0x00");
  expect_error(replaced(h, "soils.csv", "soils\u202e.csv"), 2, "bidirectional control character");
  // Cut short, or text after the end.
  expect_error(h.substr(0, h.size() - 1), line_of(h, "#endif"), "no line break");
  expect_error(h + "inline constexpr int kCurveCount2 = 3;\n", line_of(h, "#endif") + 1, "text after the end");
}

TEST(CalibrationFile, ReportOfAnotherShapeIsRefused) {
  const std::string r = traction::io::read_input_file(kSource + "/generated/traction_params.report.json");
  expect_error(replaced(r, "\"ok\": true", "\"ok\": false"), 0, "was refused");
  expect_error(replaced(r, "\"n_curves\"", "\"n_curve\""), 0, "key 'n_curves' is missing");
  expect_error(replaced(r, "\"s1\": 0.5", "\"s1\": 1e400"), 0, "a number out of the range of double");
  expect_error(replaced(r, "{\n  \"attempts\"", "{\n  ,\"attempts\""), 2, "not valid JSON");
  expect_error("", 0, "the file is empty");
}

TEST(CalibrationFile, JointReportCarriesTheSubparameterCovarianceConditionedOnTheIndices) {
  const std::string text = traction::io::read_input_file(kSource + "/generated/traction_params.report.json");
  const CalibrationFile f = parse_calibration(text, "report.json");
  ASSERT_TRUE(f.covariance.has_value()) << f.covariance_message;
  const nlohmann::json report = nlohmann::json::parse(text);
  const nlohmann::json& c = report["subparameter_covariance"];
  const auto& names = c["variables"];
  for (int b = 0; b < traction::calib::kSubparameterCount; ++b) {
    const std::string name = traction::calib::subparameter_name(b / 3, b % 3);
    const auto at = static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
    ASSERT_LT(at, names.size()) << name;
    const nlohmann::json& marginal = c["matrix"][at][at];
    // The rows that are zero (c1, b1, d of the shipped one-exponential family) have none.
    EXPECT_EQ(f.covariance->defined[static_cast<std::size_t>(b)], !marginal.is_null()) << name;
    if (marginal.is_null()) continue;
    const double v = f.covariance->matrix[static_cast<std::size_t>(b)][static_cast<std::size_t>(b)];
    // Conditioning on the indices can only remove variance.
    EXPECT_GT(v, 0.0) << name;
    EXPECT_LE(v, marginal.get<double>() * (1.0 + 1e-12)) << name;
    for (int k = 0; k < traction::calib::kSubparameterCount; ++k)
      EXPECT_DOUBLE_EQ(f.covariance->matrix[static_cast<std::size_t>(b)][static_cast<std::size_t>(k)],
                       f.covariance->matrix[static_cast<std::size_t>(k)][static_cast<std::size_t>(b)]);
  }
  // A header has none, and says so.
  const CalibrationFile h =
      parse_calibration(traction::io::read_input_file(kSource + "/generated/traction_params.hpp"), "p.hpp");
  EXPECT_FALSE(h.covariance.has_value());
  EXPECT_THAT(h.covariance_message, ::testing::HasSubstr("header holds no covariance"));
  // A matrix of the wrong shape or with a number where a variable is held is refused.
  nlohmann::json bad = report;
  bad["subparameter_covariance"]["matrix"].erase(0);
  expect_error(bad.dump(1), 0, "one row per variable");
  bad = report;
  bad["subparameter_covariance"]["matrix"][0][12] = 1.0;  // b1_0 is held
  expect_error(bad.dump(1), 0, "null where not");
  // A constrained covariance must say which conditions restrict it.
  bad = report;
  bad["subparameter_covariance"]["constrained"] = true;
  bad["subparameter_covariance"]["binding_conditions"] = nlohmann::json::array();
  expect_error(bad.dump(1), 0, "must name the conditions");
}

TEST(CalibrationFile, PaperMethodReportHasNoSubparameterCovarianceAndSaysWhy) {
  traction::calib::CalibrationOptions opt;
  opt.method = traction::calib::Method::kPaper;
  const auto r = traction::calib::calibrate(traction::calib::read_curves_csv(kSource + "/data/soils.csv"), opt);
  ASSERT_TRUE(r.ok) << r.refusal;
  const CalibrationFile f = parse_calibration(traction::calib::calibration_report(r).dump(2), "paper.json");
  EXPECT_FALSE(f.covariance.has_value());
  EXPECT_THAT(f.covariance_message, ::testing::HasSubstr("three stages have none"));
}

}  // namespace
