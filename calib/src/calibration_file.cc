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

#include "traction/calib/atomic_file.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/errors.hpp"
#include "traction/calib/json_reader.hpp"
#include "traction/calib/number.hpp"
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
    throw InputError(f.file, model_line,
                     fmt::format("unknown curve model '{}' (two_exponential or two_exponential_linear)", model));
  }
  f.model = *m;
  const rt::Calibration<double>& c = f.calibration;
  if (f.model == rt::CurveModel::kTwoExponential && (c.sub[rt::kD][0] != 0.0 || c.sub[rt::kD][1] != 0.0 || c.sub[rt::kD][2] != 0.0)) {
    throw InputError(f.file, 0, "the model two_exponential has no linear term, but the row d is not zero");
  }
  const rt::Family<double> family = rt::Family<double>::make(c);
  if (!family.ok()) {
    throw InputError(f.file, 0, fmt::format("the runtime rejects this family: {}", rt::status_message(family.status())));
  }
}

// The report's subparameter_covariance (report.cc writes it): the B part of the
// matrix; the curve indices' rows ("k:<label>") are not needed to use the family.
void parse_covariance(JsonReader& r, CalibrationFile& f) {
  if (!r.has("subparameter_covariance")) {
    f.covariance_message = "the report holds no subparameter_covariance (written by an older calibrate)";
    return;
  }
  JsonReader c(r.required_object("subparameter_covariance"), "subparameter_covariance", f.file);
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
  c.number("residual_variance", variance, 0.0, JsonReader::kInf);
  c.integer("dof", dof, 1, std::numeric_limits<int>::max());
  // Which conditions restrict it (report.cc): read so that a report is checked whole; the
  // matrix is the one to use either way.
  bool constrained = false;
  c.boolean("constrained", constrained);
  double held_se = 0.0;
  int rank = 0;
  c.number("binding_held_se", held_se, 0.0, JsonReader::kInf);
  c.integer("binding_rank", rank, 0, kSubparameterCount);
  const nlohmann::json* binding = c.array("binding_conditions");
  if (constrained && (binding == nullptr || binding->empty()))
    c.fail(c.where("binding_conditions"), "must name the conditions a constrained covariance is restricted by");
  const nlohmann::json* names = c.array("variables");
  const nlohmann::json* held = c.array("held");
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
  // The whole matrix over the defined variables, B first, for the conditioning below.
  std::vector<std::size_t> bvars, kvars;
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
    if (defined) (slot[a] >= 0 ? bvars : kvars).push_back(a);
  }
  // Conditional on the reference curves' indices, C_BB - C_Bk C_kk^-1 C_kB: the look-up
  // places the operating point on the family itself, so what matters is the family with
  // its reference curves where the fit put them; the marginal C_BB is dominated by the
  // trade between an index and B (relabelling the curves along k) and leaves the
  // families the runtime accepts (docs/calibration.md, "Uncertainty").
  auto sub = [&](const std::vector<std::size_t>& rows, const std::vector<std::size_t>& cols) {
    Eigen::MatrixXd out(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols.size()));
    for (std::size_t i = 0; i < rows.size(); ++i)
      for (std::size_t j = 0; j < cols.size(); ++j)
        out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
            full(static_cast<Eigen::Index>(rows[i]), static_cast<Eigen::Index>(cols[j]));
    return out;
  };
  Eigen::MatrixXd cbb = sub(bvars, bvars);
  if (!kvars.empty()) {
    const Eigen::LDLT<Eigen::MatrixXd> kk(sub(kvars, kvars));
    if (kk.info() != Eigen::Success || !kk.isPositive())
      c.fail(c.where("matrix"), "the block of the curve indices is not positive definite");
    const Eigen::MatrixXd cbk = sub(bvars, kvars);
    cbb -= cbk * kk.solve(cbk.transpose());
    cbb = (0.5 * (cbb + cbb.transpose())).eval();  // symmetric to the last bit, as a covariance is
  }
  for (std::size_t i = 0; i < bvars.size(); ++i)
    for (std::size_t j = 0; j < bvars.size(); ++j)
      m.matrix[static_cast<std::size_t>(slot[bvars[i]])][static_cast<std::size_t>(slot[bvars[j]])] =
          cbb(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
  f.covariance = m;
}

// A stored curve's covariance {"b0": {"c0": ...}} (null off the free parameters), dof and
// goodness.reduced_chi2, for its bands; a curve without them keeps has_covariance false.
void read_stored_covariance(const nlohmann::json& curve, const JsonReader& e, StoredCurve& sc) {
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
  const nlohmann::json doc = parse_json(text, name);
  JsonReader r(doc, "", name);
  CalibrationFile f;
  f.file = name;
  f.format = "report";
  bool ok = false;
  if (!r.has("ok")) r.fail(r.where("ok"), "is missing: not a report of `calibrate --report`");
  r.boolean("ok", ok);
  if (!ok) {
    std::string why;
    r.string("refusal", why);
    throw InputError(name, 0, "the report is of a calibration that was refused, it holds no family: " + why);
  }
  std::string model;
  for (const char* key : {"model", "method"})
    if (!r.has(key)) r.fail(r.where(key), "is missing");
  r.string("model", model);
  r.string("method", f.method);
  JsonReader input(r.required_object("input"), "input", name);
  if (!input.has("sha256")) input.fail(input.where("sha256"), "is missing");
  input.string("sha256", f.input_sha256);
  f.calibration.s1 = r.required_number("s1", 0.0, 1.0, /*open_lo=*/true);
  if (!r.has("n_curves")) r.fail(r.where("n_curves"), "is missing");
  r.integer("n_curves", f.calibration.n, 2, 1000000);
  JsonReader sub(r.required_object("subparameters"), "subparameters", name);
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
      JsonReader e((*curves)[c], path, name);
      StoredCurve sc;
      if (!e.has("label")) e.fail(e.where("label"), "is missing");
      e.string("label", sc.label);
      JsonReader q(e.required_object("params"), e.child("params"), name);
      for (int i = 0; i < kP; ++i) sc.params[i] = q.required_number(rt::kParamNames[i], 0.0, JsonReader::kInf);
      read_stored_covariance((*curves)[c], e, sc);
      f.curves.push_back(sc);
    }
  }
  parse_covariance(r, f);
  check(f, model, 0);
  return f;
}

// ---- the generated header ----

// Declarations the header of schema kHeaderSchemaVersion holds, each exactly once.
enum class Kind { kInt, kText, kDouble, kTable };
const std::map<std::string, Kind>& declarations() {
  static const std::map<std::string, Kind> d = {
      {"kSchemaVersion", Kind::kInt},    {"kInputSha256", Kind::kText},    {"kModel", Kind::kText},
      {"kMethod", Kind::kText},          {"kCurveCount", Kind::kInt},      {"kSlipMax", Kind::kDouble},
      {"kKappa50First", Kind::kDouble},  {"kKappa50Last", Kind::kDouble},  {"kSubparameters", Kind::kTable}};
  return d;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// The line without a trailing `// comment` (no declaration holds "//" in a value).
std::string code_of(const std::string& line) {
  const auto c = line.find("//");
  return trim(c == std::string::npos ? line : line.substr(0, c));
}

struct HeaderReader {
  std::string file;
  unsigned line = 0;
  CalibrationFile out;
  std::map<std::string, unsigned> seen;  // name -> line
  std::string model;
  unsigned model_line = 0;
  int table_row = -1;  // inside kSubparameters: the next row; -1 outside

  [[noreturn]] void fail(const std::string& problem) const { throw InputError(file, line, problem); }

  double number(const std::string& text) const {
    const std::optional<double> x = parse_finite_number(trim(text));
    if (!x) fail(fmt::format("'{}' is not a finite number", trim(text)));
    return *x;
  }

  int integer(const std::string& text) const {
    int v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size()) fail(fmt::format("'{}' is not an integer", text));
    return v;
  }

  void declare(const std::string& name, Kind kind) {
    const auto d = declarations().find(name);
    if (d == declarations().end()) {
      fail(fmt::format("unknown declaration '{}': not a header of schema version {}", name, kHeaderSchemaVersion));
    }
    if (d->second != kind) fail(fmt::format("'{}' is declared with the wrong type", name));
    if (seen.empty() && name != "kSchemaVersion") fail("the first declaration must be kSchemaVersion");
    if (!seen.emplace(name, line).second) fail(fmt::format("'{}' is declared twice (first on line {})", name, seen[name]));
  }

  void table_row_line(const std::string& code) {
    static const std::regex row(R"(\{([^,{}]+),([^,{}]+),([^,{}]+)\},?)");
    std::smatch m;
    if (code == "};") {
      if (table_row != kP) fail(fmt::format("kSubparameters has {} rows, expected {}", table_row, kP));
      table_row = -1;
      return;
    }
    if (table_row >= kP) fail(fmt::format("kSubparameters has more than {} rows", kP));
    if (!std::regex_match(code, m, row)) fail("expected a row '{b_i0, b_i1, b_i2},' of kSubparameters");
    for (int j = 0; j < kS; ++j) out.calibration.sub[table_row][j] = number(m[j + 1].str());
    ++table_row;
  }

  void statement(const std::string& code) {
    static const std::regex int_decl(R"(inline constexpr int (\w+) = (-?\d+);)");
    static const std::regex text_decl(R"re(inline constexpr char (\w+)\[\] = "([^"\\]*)";)re");
    static const std::regex double_decl(R"(inline constexpr double (\w+) = ([^;\s]+);)");
    static const std::regex table_decl(R"(inline constexpr double (\w+)\[(\d+)\]\[(\d+)\] = \{)");
    static const std::regex guard(R"(#(ifndef|define|endif)\b.*)");
    std::smatch m;
    if (std::regex_match(code, m, guard) || code == "namespace traction::generated {" || code == "}") return;
    if (std::regex_match(code, m, int_decl)) {
      declare(m[1], Kind::kInt);
      const int v = integer(m[2]);
      if (m[1] == "kSchemaVersion" && v != kHeaderSchemaVersion) {
        fail(fmt::format("the header is of schema version {}; this tool reads version {}: regenerate it with "
                         "`calibrate --curves CURVES.csv --out FILE`",
                         v, kHeaderSchemaVersion));
      }
      if (m[1] == "kCurveCount") out.calibration.n = v;
    } else if (std::regex_match(code, m, text_decl)) {
      declare(m[1], Kind::kText);
      if (m[1] == "kModel") model = m[2], model_line = line;
      if (m[1] == "kMethod") out.method = m[2];
      if (m[1] == "kInputSha256") out.input_sha256 = m[2];
    } else if (std::regex_match(code, m, table_decl)) {
      declare(m[1], Kind::kTable);
      if (m[2] != std::to_string(kP) || m[3] != std::to_string(kS))
        fail(fmt::format("kSubparameters must be [{}][{}]", kP, kS));
      table_row = 0;
    } else if (std::regex_match(code, m, double_decl)) {
      declare(m[1], Kind::kDouble);
      const double v = number(m[2]);
      if (m[1] == "kSlipMax") out.calibration.s1 = v;
    } else {
      fail(fmt::format("not a line of a generated traction_params.hpp: '{}'", code));
    }
  }

  CalibrationFile read(const std::string& text) {
    out.file = file;
    out.format = "header";
    std::size_t pos = 0;
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      const std::string raw = text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
      pos = nl == std::string::npos ? text.size() : nl + 1;
      ++line;
      if (raw.size() > kMaxHeaderLine) fail(fmt::format("line longer than {} characters", kMaxHeaderLine));
      const std::string code = code_of(raw);
      if (code.empty()) continue;
      if (table_row >= 0) table_row_line(code);
      else statement(code);
    }
    if (table_row >= 0) fail("the file ends inside kSubparameters");
    line = 0;
    for (const auto& [name, kind] : declarations())
      if (!seen.count(name)) fail(fmt::format("no declaration of {}: not a generated traction_params.hpp", name));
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
  if (first == std::string::npos) throw InputError(name, 0, "the file is empty: expected a report or a header");
  if (text[first] == '{') return parse_report(text, name);
  HeaderReader reader;
  reader.file = name;
  CalibrationFile f = reader.read(text);
  f.covariance_message = "a generated header holds no covariance of its subparameters (use a report of calibrate --report)";
  return f;
}

CalibrationFile read_calibration_file(const std::string& path) {
  // A report of a few hundred curves is well under a megabyte; a header far less.
  return parse_calibration(read_input_file(path, std::size_t{16} << 20), path);
}

}  // namespace traction::calib
