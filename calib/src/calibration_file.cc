#include "traction/calib/calibration_file.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <vector>
#include <map>
#include <optional>
#include <regex>

#include "traction/io/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/io/errors.hpp"
#include "traction/io/json_reader.hpp"
#include "traction/io/number.hpp"
#include "traction/runtime/status.hpp"

namespace traction::calib {

namespace {

namespace rt = traction::runtime;
constexpr int kP = rt::kParamCount;
constexpr int kS = rt::kSubparamsPerParam;
// Longer than any line the generator writes (about 100 characters); also keeps the
// regular expressions, which recurse per character, off megabyte-long lines.
constexpr std::size_t kMaxHeaderLine = 1000;

std::optional<rt::CurveModel> model_of(const std::string& name) {
  for (const rt::CurveModel m : {rt::CurveModel::kTwoExponential, rt::CurveModel::kTwoExponentialLinear})
    if (name == rt::model_name(m)) return m;
  return std::nullopt;
}

// The checks both forms share: a known model, the paper's model without d, and a family
// the runtime accepts.
void check(CalibrationFile& f, const std::string& model, unsigned model_line) {
  const std::optional<rt::CurveModel> m = model_of(model);
  if (!m) {
    throw io::InputError(f.file, model_line,
                     fmt::format("unknown curve model '{}' (two_exponential or two_exponential_linear)", model));
  }
  f.model = *m;
  const rt::Calibration<double>& c = f.calibration;
  if (f.model == rt::CurveModel::kTwoExponential && (c.sub[rt::kD][0] != 0.0 || c.sub[rt::kD][1] != 0.0 || c.sub[rt::kD][2] != 0.0)) {
    throw io::InputError(f.file, 0, "the model two_exponential has no linear term, but the row d is not zero");
  }
  const rt::Family<double> family = rt::Family<double>::make(c);
  if (!family.ok()) {
    throw io::InputError(f.file, 0, fmt::format("the runtime rejects this family: {}", rt::status_message(family.status())));
  }
}

// The report's subparameter_covariance (report.cc writes it): the B part of the
// matrix; the curve indices' rows ("k:<label>") are not needed to use the family.
void parse_covariance(io::JsonReader& r, CalibrationFile& f) {
  if (!r.has("subparameter_covariance")) {
    f.covariance_message = "the report holds no subparameter_covariance (written by an older calibrate)";
    return;
  }
  io::JsonReader c(r.required_object("subparameter_covariance"), "subparameter_covariance", f.file);
  bool available = false;
  if (!c.has("available")) c.fail(c.where("available"), "is missing");
  c.boolean("available", available);
  c.string("message", f.covariance_message);
  if (!available) {
    c.finish();
    if (f.covariance_message.empty()) f.covariance_message = "the report says there is none";
    return;
  }
  double variance = 0.0;
  int dof = 0;
  c.number("residual_variance", variance, 0.0, io::JsonReader::kInf);
  c.integer("dof", dof, 1, std::numeric_limits<int>::max());
  // Which conditions restrict it (report.cc), and how firmly: delta_method gives no
  // figure from a matrix restricted by conditions the data do not clearly hold.
  bool constrained = false;
  c.boolean("constrained", constrained);
  double held_se = 0.0;
  int rank = 0;
  c.number("binding_held_se", held_se, 0.0, io::JsonReader::kInf);
  c.integer("binding_rank", rank, 0, kSubparameterCount);
  const nlohmann::json* binding = c.array("binding_conditions");
  if (constrained && (binding == nullptr || binding->empty()))
    c.fail(c.where("binding_conditions"), "must name the conditions a constrained covariance is restricted by");
  const nlohmann::json* names = c.array("variables");
  const nlohmann::json* held = c.array("held");
  c.array("not_identifiable_alone");  // for the reader of the report, not for the family
  const nlohmann::json* matrix = c.array("matrix");
  if (names == nullptr || held == nullptr || matrix == nullptr)
    c.fail(c.where(names == nullptr ? "variables" : held == nullptr ? "held" : "matrix"), "is missing");
  c.finish();
  if (matrix->size() != names->size()) c.fail(c.where("matrix"), "must have one row per variable");
  std::vector<int> slot;  // B index of each variable, -1 for a curve index
  for (std::size_t a = 0; a < names->size(); ++a) {
    const nlohmann::json& v = (*names)[a];
    if (!v.is_string()) c.fail(c.where("variables"), fmt::format("[{}] is not a name", a));
    int at = -1;
    for (int b = 0; b < kSubparameterCount; ++b)
      if (v.get<std::string>() == subparameter_name(b / kS, b % kS)) at = b;
    if (at < 0 && v.get<std::string>().rfind("k:", 0) != 0)
      c.fail(c.where("variables"), fmt::format("[{}] = '{}' is neither a subparameter nor a curve index 'k:LABEL'", a,
                                               v.get<std::string>()));
    slot.push_back(at);
  }
  SubparameterCovarianceMatrix m;
  m.constrained = constrained;
  m.held_se = held_se;
  std::vector<std::size_t> bvars;
  Eigen::MatrixXd full = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(slot.size()), static_cast<Eigen::Index>(slot.size()));
  for (std::size_t a = 0; a < slot.size(); ++a) {
    const nlohmann::json& row = (*matrix)[a];
    if (!row.is_array() || row.size() != slot.size()) c.fail(c.where("matrix"), fmt::format("row {} must hold {} entries", a, slot.size()));
    const bool defined = !row[a].is_null();
    if (slot[a] >= 0) m.defined[static_cast<std::size_t>(slot[a])] = defined;
    for (std::size_t b = 0; b < slot.size(); ++b) {
      const nlohmann::json& x = row[b];
      if (x.is_null()) continue;
      if (!x.is_number() || !std::isfinite(x.get<double>()) || (*matrix)[b][b].is_null() || !defined)
        c.fail(c.where("matrix"), fmt::format("[{}][{}] must be a finite number where both variables are defined, null where not", a, b));
      if (a == b && x.get<double>() < 0.0) c.fail(c.where("matrix"), fmt::format("[{}][{}] is a negative variance", a, b));
      full(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = x.get<double>();
    }
    if (defined && slot[a] >= 0) bvars.push_back(a);
  }
  // The marginal block of B: the family does not hold the reference curves' indices,
  // and calibrate's matrix is scaled along each axis to what the cost allows, so the
  // trade between an index and B carries only the spread the data leave it
  // (fit/family_fit.hpp; docs/accuracy.md compares it with refits).
  for (std::size_t i : bvars)
    for (std::size_t j : bvars)
      m.matrix[static_cast<std::size_t>(slot[i])][static_cast<std::size_t>(slot[j])] =
          full(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
  f.covariance = m;
}

// A stored curve's covariance {"b0": {"c0": ...}} (null off the free parameters), dof and
// goodness.reduced_chi2, for its bands; a curve without them keeps has_covariance false.
void read_stored_covariance(const nlohmann::json& curve, const io::JsonReader& e, StoredCurve& sc) {
  const auto cov = curve.find("covariance");
  const auto dof = curve.find("dof");
  const auto goodness = curve.find("goodness");
  if (cov == curve.end() || !cov->is_object() || dof == curve.end() || !dof->is_number_integer() ||
      goodness == curve.end() || !goodness->is_object() || !goodness->contains("reduced_chi2") ||
      !(*goodness)["reduced_chi2"].is_number())
    return;
  for (int i = 0; i < kP; ++i) {
    const auto row = cov->find(rt::kParamNames[i]);
    if (row == cov->end() || !row->is_object()) e.fail(e.where("covariance"), fmt::format("has no row {}", rt::kParamNames[i]));
    for (int k = 0; k < kP; ++k) {
      const auto x = row->find(rt::kParamNames[k]);
      if (x == row->end() || x->is_null()) continue;
      if (!x->is_number() || !std::isfinite(x->get<double>()))
        e.fail(e.where("covariance"), fmt::format("[{}][{}] is not a finite number", rt::kParamNames[i], rt::kParamNames[k]));
      sc.covariance[i][k] = x->get<double>();
      if (i == k) sc.free[i] = true;
    }
  }
  sc.dof = dof->get<int>();
  sc.reduced_chi2 = (*goodness)["reduced_chi2"].get<double>();
  sc.has_covariance = sc.dof > 0 && std::isfinite(sc.reduced_chi2) && sc.reduced_chi2 >= 0.0;
}

// ---- the JSON report of `calibrate --report` ----
// Only the keys that make the family are read; a report holds many more.

CalibrationFile parse_report(const std::string& text, const std::string& name) {
  const nlohmann::json doc = io::parse_json(text, name);
  io::JsonReader r(doc, "", name);
  CalibrationFile f;
  f.file = name;
  f.format = "report";
  bool ok = false;
  if (!r.has("ok")) r.fail(r.where("ok"), "is missing: not a report of `calibrate --report`");
  r.boolean("ok", ok);
  if (!ok) {
    std::string why;
    r.string("refusal", why);
    throw io::InputError(name, 0, "the report is of a calibration that was refused, it holds no family: " + why);
  }
  std::string model;
  for (const char* key : {"model", "method"})
    if (!r.has(key)) r.fail(r.where(key), "is missing");
  r.string("model", model);
  r.string("method", f.method);
  io::JsonReader input(r.required_object("input"), "input", name);
  if (!input.has("sha256")) input.fail(input.where("sha256"), "is missing");
  input.string("sha256", f.input_sha256);
  f.calibration.s1 = r.required_number("s1", 0.0, 1.0, /*open_lo=*/true);
  if (!r.has("n_curves")) r.fail(r.where("n_curves"), "is missing");
  r.integer("n_curves", f.calibration.n, 2, 1000000);
  io::JsonReader sub(r.required_object("subparameters"), "subparameters", name);
  for (int i = 0; i < kP; ++i) {
    const nlohmann::json* row = sub.array(rt::kParamNames[i]);
    if (row == nullptr) sub.fail(sub.where(rt::kParamNames[i]), "is missing");
    if (row->size() != static_cast<std::size_t>(kS))
      sub.fail(sub.where(rt::kParamNames[i]), fmt::format("must hold {} numbers (b_i0, b_i1, b_i2)", kS));
    for (int j = 0; j < kS; ++j) {
      const nlohmann::json& b = (*row)[static_cast<std::size_t>(j)];
      if (!b.is_number() || !std::isfinite(b.get<double>()))
        sub.fail(sub.where(rt::kParamNames[i]), fmt::format("[{}] is not a finite number", j));
      f.calibration.sub[i][j] = b.get<double>();
    }
  }
  sub.finish();  // no row the model does not have
  if (const nlohmann::json* curves = r.array("curves")) {
    for (std::size_t c = 0; c < curves->size(); ++c) {
      const std::string path = fmt::format("curves[{}]", c);
      if (!(*curves)[c].is_object()) r.fail(path, "is not an object");
      io::JsonReader e((*curves)[c], path, name);
      StoredCurve sc;
      if (!e.has("label")) e.fail(e.where("label"), "is missing");
      e.string("label", sc.label);
      io::JsonReader q(e.required_object("params"), e.child("params"), name);
      for (int i = 0; i < kP; ++i) sc.params[i] = q.required_number(rt::kParamNames[i], 0.0, io::JsonReader::kInf);
      read_stored_covariance((*curves)[c], e, sc);
      f.curves.push_back(sc);
    }
  }
  parse_covariance(r, f);
  check(f, model, 0);
  return f;
}

// ---- the generated header ----
// Read against the generator's own templates (codegen.hpp, header_template()): every
// line must be the line the generator writes there, byte for byte outside its fields,
// and each field of the code is one token of a fixed form (a decimal integer, a
// decimal double literal, a name, a hash), so the reader reads the table the compiler
// compiles and refuses anything else (preprocessor lines of its own, octal numbers, a
// comment continued by a backslash).

// One piece of a template line: literal text, or a field {name} / {name:spec}.
struct Piece {
  bool field;
  std::string text;  // the literal, or the field's name
};
// A template line, or a run of lines of a line template ({curve_lines} and the like).
struct TemplateLine {
  std::vector<Piece> pieces;
  std::string repeated;  // the field's name for a run of lines; empty for one line
};

// Splits fmt syntax into lines of pieces ({{ and }} are literal braces).
std::vector<TemplateLine> template_lines(const std::string& fmt_text) {
  std::vector<TemplateLine> lines(1);
  auto literal = [&](char c) {
    if (c == '\n') {
      lines.emplace_back();
      return;
    }
    auto& pieces = lines.back().pieces;
    if (pieces.empty() || pieces.back().field) pieces.push_back({false, ""});
    pieces.back().text += c;
  };
  for (std::size_t i = 0; i < fmt_text.size(); ++i) {
    const char c = fmt_text[i];
    if ((c == '{' || c == '}') && i + 1 < fmt_text.size() && fmt_text[i + 1] == c) {
      literal(c);
      ++i;
    } else if (c == '{') {
      const std::size_t close = fmt_text.find('}', i);
      std::string name = fmt_text.substr(i + 1, close - i - 1);
      name = name.substr(0, name.find(':'));
      if (name == "curve_lines" || name == "regression_lines" || name == "subparameter_rows") {
        // A run of whole lines, each ending in '\n': what follows starts a new line.
        lines.back().repeated = name;
        lines.emplace_back();
      } else {
        lines.back().pieces.push_back({true, name});
      }
      i = close;
    } else {
      literal(c);
    }
  }
  if (lines.back().pieces.empty() && lines.back().repeated.empty()) lines.pop_back();  // after the last '\n'
  return lines;
}

std::string shown(const TemplateLine& t) {
  std::string out;
  for (const Piece& p : t.pieces) out += p.field ? "{" + p.text + "}" : p.text;
  return out;
}

bool all_of_chars(const std::string& s, const char* set) {
  return !s.empty() && s.find_first_not_of(set) == std::string::npos;
}

// A decimal integer as the generator writes it: no sign, no leading zero (031 is octal
// to a compiler).
bool decimal_integer(const std::string& s) {
  return all_of_chars(s, "0123456789") && s.size() <= 9 && (s == "0" || s[0] != '0');
}

// A double literal as cpp_double_literal writes it: -?(0|[1-9][0-9]*)(.[0-9]+)?(e[-+][0-9]+)?
// with a '.' or an exponent.
bool decimal_double(const std::string& s) {
  static const std::regex literal(R"(-?(0|[1-9][0-9]*)(\.[0-9]+)?(e[-+][0-9]+)?)");
  return s.size() <= 40 && std::regex_match(s, literal) && s.find_first_of(".e") != std::string::npos;
}

struct HeaderReader {
  std::string file;
  unsigned line = 0;
  CalibrationFile out;
  std::string model;
  unsigned model_line = 0;

  [[noreturn]] void fail(const std::string& problem) const { throw io::InputError(file, line, problem); }

  // The values of the fields of `t` in `text`, or nullopt when the literal text differs.
  // A field ends where the next literal first occurs (no field of the generator's holds
  // the literal after it: labels have no quotes, numbers no spaces).
  std::optional<std::vector<std::string>> match(const TemplateLine& t, const std::string& text) const {
    std::vector<std::string> values;
    std::size_t at = 0;
    for (std::size_t k = 0; k < t.pieces.size(); ++k) {
      const Piece& p = t.pieces[k];
      if (!p.field) {
        if (text.compare(at, p.text.size(), p.text) != 0) return std::nullopt;
        at += p.text.size();
        continue;
      }
      std::size_t end = text.size();
      if (k + 1 < t.pieces.size()) {
        end = text.find(t.pieces[k + 1].text, at);
        if (end == std::string::npos) return std::nullopt;
      }
      values.push_back(text.substr(at, end - at));
      at = end;
    }
    if (at != text.size()) return std::nullopt;
    return values;
  }

  double number(const std::string& text) const {
    const std::optional<double> x = io::parse_finite_number(text);
    if (!decimal_double(text) || !x) fail(fmt::format("'{}' is not a finite number as the generator writes it", text));
    return *x;
  }

  int integer(const std::string& text) const {
    if (!decimal_integer(text)) fail(fmt::format("'{}' is not a decimal integer as the generator writes it", text));
    return std::stoi(text);
  }

  // Takes the value of one field of the code; `row` is the subparameter row, or -1.
  void take(const std::string& name, const std::string& v, int row) {
    if (name == "schema_version") {
      const int version = integer(v);
      if (version != kHeaderSchemaVersion) {
        fail(fmt::format("the header is of schema version {}; this tool reads version {}: regenerate it with "
                         "`calibrate --curves CURVES.csv --out FILE`",
                         version, kHeaderSchemaVersion));
      }
    } else if (name == "n") {
      out.calibration.n = integer(v);
    } else if (name == "rows") {
      if (integer(v) != kP) fail(fmt::format("kSubparameters must have {} rows", kP));
    } else if (name == "s1") {
      out.calibration.s1 = number(v);
    } else if (name == "kappa_at_s1_first" || name == "kappa_at_s1_last") {
      (void)number(v);
    } else if (name == "sha256") {
      if (v.size() != 64 || !all_of_chars(v, "0123456789abcdef")) fail("kInputSha256 is not a SHA-256 in hex");
      out.input_sha256 = v;
    } else if (name == "model" || name == "method") {
      if (v.size() > 64 || !all_of_chars(v, "abcdefghijklmnopqrstuvwxyz_")) fail(fmt::format("'{}' is not a name", v));
      if (name == "model") model = v, model_line = line;
      else out.method = v;
    } else if ((name == "b0" || name == "b1" || name == "b2") && row >= 0) {
      out.calibration.sub[row][name[1] - '0'] = number(v);
    } else if (name == "name" && row >= 0) {
      if (v != rt::kParamNames[row]) fail(fmt::format("row {} of kSubparameters must be that of {}", row + 1, rt::kParamNames[row]));
    } else {
      fail(fmt::format("the field {{{}}} of the generator's template is unknown to this reader", name));
    }
  }

  // The fields of a line: those after "//" are comment text (the compiler ignores them,
  // the file-wide checks keep them from reaching the code), the others are read.
  void take_line(const TemplateLine& t, const std::vector<std::string>& values, int row, bool read_comment_fields) {
    bool comment = false;
    std::size_t v = 0;
    for (const Piece& p : t.pieces) {
      if (!p.field) {
        comment = comment || p.text.find("//") != std::string::npos;
        continue;
      }
      const std::string& value = values[v++];
      if (!comment || read_comment_fields) take(p.text, value, row);
    }
  }

  CalibrationFile read(const std::string& text) {
    out.file = file;
    out.format = "header";
    // File-wide: what would make the compiler read a different text than the lines
    // below (a backslash continuing a comment, a trigraph for one, a CR, NUL or other
    // control byte, a bidirectional override).
    {
      unsigned l = 1;
      for (std::size_t i = 0; i < text.size(); ++i) {
        const unsigned char c = static_cast<unsigned char>(text[i]);
        line = l;
        if (c == '\n') ++l;
        else if (c < 0x20 || c == 0x7f) fail(fmt::format("control character 0x{:02X}: not a line of a generated traction_params.hpp", c));
        else if (c == '\\') fail("a backslash: not a line of a generated traction_params.hpp");
        else if (c == 0xE2 && i + 2 < text.size()) {
          const unsigned char b1 = static_cast<unsigned char>(text[i + 1]), b2 = static_cast<unsigned char>(text[i + 2]);
          if ((b1 == 0x80 && b2 >= 0xAA && b2 <= 0xAE) || (b1 == 0x81 && b2 >= 0xA6 && b2 <= 0xA9))
            fail("a bidirectional control character: not a line of a generated traction_params.hpp");
        }
      }
      line = 0;
      if (!text.empty() && text.back() != '\n') {
        line = l;
        fail("the last line has no line break: the file is cut short");
      }
    }
    std::vector<std::string> lines;
    for (std::size_t pos = 0; pos < text.size();) {
      const std::size_t nl = text.find('\n', pos);
      lines.push_back(text.substr(pos, nl - pos));
      pos = nl + 1;
      line = static_cast<unsigned>(lines.size());
      if (lines.back().size() > kMaxHeaderLine) fail(fmt::format("line longer than {} characters", kMaxHeaderLine));
      if (lines.back().size() >= 3 && lines.back().compare(lines.back().size() - 3, 3, "?\?/") == 0)
        fail("a line ends in the trigraph ?\?/ (a backslash to some compilers)");
    }
    const HeaderTemplate tmpl = header_template();
    const std::vector<TemplateLine> shape = template_lines(tmpl.header);
    const std::map<std::string, TemplateLine> repeated = {
        {"curve_lines", template_lines(tmpl.curve_line).front()},
        {"regression_lines", template_lines(tmpl.regression_line).front()},
        {"subparameter_rows", template_lines(tmpl.subparameter_row).front()}};
    std::size_t at = 0;
    const auto expect = [&](const TemplateLine& t) {
      line = static_cast<unsigned>(at + 1);
      if (at >= lines.size()) fail(fmt::format("the file ends early: expected '{}'", shown(t)));
      const std::optional<std::vector<std::string>> values = match(t, lines[at]);
      if (!values) {
        fail(fmt::format("not a line of a generated traction_params.hpp (schema {}): expected '{}'",
                         kHeaderSchemaVersion, shown(t)));
      }
      ++at;
      return *values;
    };
    for (const TemplateLine& t : shape) {
      if (t.repeated.empty()) {
        take_line(t, expect(t), -1, false);
        continue;
      }
      const TemplateLine& each = repeated.at(t.repeated);
      if (t.repeated == "curve_lines") {
        // One line per reference curve: as many as match.
        std::size_t count = 0;
        while (at < lines.size() && match(each, lines[at])) ++at, ++count;
        if (count == 0) expect(each);
      } else {
        for (int row = 0; row < kP; ++row) take_line(each, expect(each), row, t.repeated == "subparameter_rows");
      }
    }
    line = static_cast<unsigned>(at + 1);
    if (at != lines.size()) fail("text after the end of a generated traction_params.hpp");
    line = 0;
    check(out, model, model_line);
    return out;
  }
};

}  // namespace

std::string subparameter_name(int param, int power) {
  return fmt::format("{}_{}", rt::kParamNames[param], power);
}

CalibrationFile parse_calibration(const std::string& text, const std::string& name) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) throw io::InputError(name, 0, "the file is empty: expected a report or a header");
  if (text[first] == '{') return parse_report(text, name);
  HeaderReader reader;
  reader.file = name;
  CalibrationFile f = reader.read(text);
  f.covariance_message = "a generated header holds no covariance of its subparameters (use a report of calibrate --report)";
  return f;
}

CalibrationFile read_calibration_file(const std::string& path) {
  // A report of a few hundred curves is well under a megabyte; a header far less.
  return parse_calibration(io::read_input_file(path, io::kMaxJsonBytes), path);
}

}  // namespace traction::calib
