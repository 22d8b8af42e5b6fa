// The `traction` Python module's compiled part (traction._traction): thin bindings over
// the libraries the `calibrate` tool runs, so that every number is the tool's. Arrays
// are converted and checked here (dtype, shape, finiteness, with the array and index in
// the message); everything else is the C++ code of calib/ and runtime/.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "traction/io/atomic_file.hpp"
#include "traction/calib/brixius.hpp"
#include "traction/calib/calibration_file.hpp"
#include "traction/calib/calibration_request.hpp"
#include "traction/calib/codegen.hpp"
#include "traction/calib/curves_csv.hpp"
#include "traction/io/errors.hpp"
#include "traction/calib/field_data.hpp"
#include "traction/calib/vehicle.hpp"
#include "traction/calib/pipeline.hpp"
#include "traction/calib/setpoint_answer.hpp"
#include "traction/io/provenance.hpp"
#include "traction/fit/field_fit.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/sim/report.hpp"
#include "traction/sim/scenario.hpp"
#include "traction/sim/simulation.hpp"
#include "traction/runtime/family.hpp"
#include "traction/runtime/status.hpp"

namespace py = pybind11;
namespace rt = traction::runtime;
namespace calib = traction::calib;
namespace io = traction::io;
namespace fit = traction::fit;
namespace sim = traction::sim;

namespace traction::cli {
const char* builtin_table_text();  // builtin_table.cc, written by cmake/embed_text.cmake
}  // namespace traction::cli

namespace {

// What a report's and a simulation's provenance name as the command that made them.
const io::Provenance kModuleProvenance{"traction.calibrate"};

// traction.Error, a ValueError; set in PYBIND11_MODULE.
PyObject* g_error = nullptr;

struct PyError {
  std::string message;
};

[[noreturn]] void fail(const std::string& message) { throw PyError{message}; }

// One curve as Python gives it: its label and columns, with `rows` the positions in
// the caller's table (a DataFrame's row numbers) when it came from one.
struct CurveArrays {
  std::string label;
  std::vector<double> slip, kappa_prime, weight;
  std::vector<std::int64_t> rows;
};

// Where point j of curve c came from, for messages.
std::string where(const CurveArrays& c, std::size_t j) {
  if (!c.rows.empty()) return fmt::format("row {} (curve '{}')", c.rows[j], c.label);
  return fmt::format("curves['{}'][{}]", c.label, j);
}

// A one-dimensional array of reals as doubles; `name` for messages.
std::vector<double> real_vector(const py::handle& obj, const std::string& name) {
  py::module_ np = py::module_::import("numpy");
  py::array a = np.attr("asarray")(obj);
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') fail(fmt::format("{}: dtype {} is not an array of real numbers", name, std::string(py::str(a.dtype()))));
  if (a.ndim() != 1) fail(fmt::format("{}: expected a one-dimensional array, got {} dimensions", name, a.ndim()));
  py::array_t<double, py::array::c_style | py::array::forcecast> d(a);
  return std::vector<double>(d.data(), d.data() + d.size());
}

void check_finite(const std::vector<double>& v, const CurveArrays& c, const char* column) {
  for (std::size_t j = 0; j < v.size(); ++j)
    if (!std::isfinite(v[j])) fail(fmt::format("{}: {} is {}: every value must be a finite number", where(c, j), column, v[j]));
}

// A label as one CSV cell (RFC 4180), so that the reader sees it whole and applies its
// label rules to it.
std::string csv_cell(const std::string& label) {
  if (label.find_first_of(",\"\r\n") == std::string::npos) return label;
  std::string q = "\"";
  for (char ch : label) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

// The curves as the text of a curves file (shortest round-trip numbers), read by the
// tool's reader so that every rule of a curves file holds for arrays too; `lines` maps
// each line of the text to its (curve, point).
struct CurvesText {
  std::string text;
  std::vector<std::pair<int, std::size_t>> lines;  // index: line - 1; curve -1 for the header
};

CurvesText curves_text(const std::vector<CurveArrays>& curves) {
  bool weighted = false;
  for (const CurveArrays& c : curves) weighted = weighted || !c.weight.empty();
  CurvesText t;
  t.text = weighted ? "curve,slip,kappa_prime,weight\n" : "curve,slip,kappa_prime\n";
  t.lines.push_back({-1, 0});
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const CurveArrays& c = curves[i];
    if (weighted && c.weight.empty()) fail(fmt::format("curve '{}' has no weight while others have: give every curve weights or none", c.label));
    for (std::size_t j = 0; j < c.slip.size(); ++j) {
      t.text += weighted ? fmt::format("{},{},{},{}\n", csv_cell(c.label), c.slip[j], c.kappa_prime[j], c.weight[j])
                         : fmt::format("{},{},{}\n", csv_cell(c.label), c.slip[j], c.kappa_prime[j]);
      t.lines.push_back({static_cast<int>(i), j});
    }
  }
  return t;
}

py::object json_loads(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

const char* header_language(const std::string& language) {
  if (language != "cpp" && language != "c") fail(fmt::format("language '{}': expected cpp or c", language));
  return language.c_str();
}

// A calibration: the result of a run (with its curves, report and header) or a table
// read from a report or header. Its family is always the one a report of the run reads
// back as (`calibrate setpoint --calibration report.json`), in double and in float.
class Calibration {
 public:
  static Calibration from_run(calib::CurveSet set, calib::CalibrationResult result, std::string input_text) {
    Calibration c;
    c.report_text_ = calib::calibration_report(result, set).dump(2) + "\n";
    c.ok_ = result.ok;
    c.refusal_ = result.refusal;
    c.warnings_ = result.warnings;
    c.input_text_ = std::move(input_text);
    if (result.ok) {
      c.file_ = calib::parse_calibration(c.report_text_, set.file);
      c.set_family();
    }
    c.set_ = std::move(set);
    c.result_ = std::move(result);
    return c;
  }
  static Calibration from_file(calib::CalibrationFile file) {
    Calibration c;
    c.ok_ = true;
    c.file_ = std::move(file);
    c.set_family();
    return c;
  }

  bool ok() const { return ok_; }
  const std::string& refusal() const { return refusal_; }
  const std::vector<std::string>& warnings() const { return warnings_; }
  py::object report() const { return report_text_.empty() ? py::object(py::none()) : json_loads(report_text_); }
  const std::string& report_json() const { return report_text_; }
  py::object input_csv() const { return input_text_.empty() ? py::object(py::none()) : py::object(py::str(input_text_)); }

  const calib::CalibrationFile& file() const {
    if (!file_) fail("the calibration was refused: " + refusal_);
    return *file_;
  }

  std::string header(const std::string& language) const {
    header_language(language);
    if (!result_) fail("a calibration read from a file has no header of its own; calibrate the curves to make one");
    if (!result_->ok) fail("the calibration was refused, so it has no header: " + refusal_);
    return calib::generate_header(*result_, language == "c" ? calib::HeaderFormat::kC : calib::HeaderFormat::kCpp);
  }

  // The header to `path` as `calibrate --out` writes it: checked first, staged beside
  // the target and renamed into place; true when the file already held these bytes.
  bool write_header(const std::string& path, const std::string& language) const {
    const std::string text = header(language);
    io::OutputSet outputs;
    outputs.check(path);
    const bool unchanged = io::file_holds(path, text);
    outputs.stage(path, text);
    outputs.commit();
    return unchanged;
  }

  // Per reference curve: the report's entries for a run, label and params for a file.
  py::object curves() const {
    if (!report_text_.empty()) return json_loads(report_text_)["curves"];
    py::list out;
    for (const calib::StoredCurve& c : file().curves) {
      py::dict d;
      d["label"] = c.label;
      py::dict q;
      for (int i = 0; i < rt::kParamCount; ++i) q[rt::kParamNames[i]] = c.params[i];
      d["params"] = q;
      out.append(d);
    }
    return out;
  }

  py::dict subparameters() const {
    py::dict d;
    const rt::Calibration<double>& cal = file().calibration;
    for (int i = 0; i < rt::kParamCount; ++i) {
      py::list row;
      for (int j = 0; j < rt::kSubparamsPerParam; ++j) row.append(cal.sub[i][j]);
      d[rt::kParamNames[i]] = row;
    }
    return d;
  }
  int n() const { return file().calibration.n; }
  double s1() const { return file().calibration.s1; }
  std::string model() const { return rt::model_name(file().model); }
  std::string method() const { return file().method; }
  std::string input_sha256() const { return file().input_sha256; }

  // The family's curve parameters at index k (a0, c0, b0, c1, b1, d).
  py::list params_at(double k) const {
    const rt::CurveParams<double> q = file().calibration.params_at(k);
    py::list out;
    for (int i = 0; i < rt::kParamCount; ++i) out.append(q[i]);
    return out;
  }

  const rt::Family<double>& family64() const { file(); return *family64_; }
  const rt::Family<float>& family32() const { file(); return *family32_; }

 private:
  void set_family() {
    family64_ = rt::Family<double>::make(file_->calibration);
    family32_ = rt::Family<float>::make(file_->calibration.cast<float>());
  }
  bool ok_ = false;
  std::string refusal_;
  std::vector<std::string> warnings_;
  std::string report_text_;
  std::string input_text_;
  std::optional<calib::CurveSet> set_;
  std::optional<calib::CalibrationResult> result_;
  std::optional<calib::CalibrationFile> file_;
  std::optional<rt::Family<double>> family64_;
  std::optional<rt::Family<float>> family32_;
};

calib::CalibrationRequest request(const std::string& method, const std::string& model, const std::string& fix,
                                  const std::string& bounds, int starts, std::uint64_t seed,
                                  const std::vector<std::string>& start, int max_iterations) {
  calib::CalibrationRequest r;
  r.method = method;
  r.model = model;
  r.fix = fix;
  r.bounds = bounds;
  r.starts = starts;
  r.seed = seed;
  r.start = start;
  r.max_iterations = max_iterations;
  r.provenance = kModuleProvenance;
  std::string why;
  if (calib::CalibrationOptions check; !calib::calibration_options(r, check, why)) fail(why);
  return r;
}

Calibration calibrate_file(const std::string& path, const calib::CalibrationRequest& req) {
  calib::CurveSet set = calib::read_curves_csv(path);
  calib::CalibrationResult result = calib::run_calibration(set, req);
  return Calibration::from_run(std::move(set), std::move(result), "");
}

Calibration calibrate_arrays(const py::list& items, const std::string& name, const calib::CalibrationRequest& req) {
  std::vector<CurveArrays> curves;
  for (const py::handle& item : items) {
    const py::tuple t = item.cast<py::tuple>();
    CurveArrays c;
    c.label = t[0].cast<std::string>();
    c.slip = real_vector(t[1], fmt::format("curves['{}'] slip", c.label));
    c.kappa_prime = real_vector(t[2], fmt::format("curves['{}'] kappa_prime", c.label));
    if (!t[3].is_none()) c.weight = real_vector(t[3], fmt::format("curves['{}'] weight", c.label));
    if (!t[4].is_none()) c.rows = t[4].cast<std::vector<std::int64_t>>();
    if (c.kappa_prime.size() != c.slip.size() || (!c.weight.empty() && c.weight.size() != c.slip.size()))
      fail(fmt::format("curves['{}']: slip has {} values, kappa_prime {}{}", c.label, c.slip.size(), c.kappa_prime.size(),
                       c.weight.empty() ? "" : fmt::format(", weight {}", c.weight.size())));
    check_finite(c.slip, c, "slip");
    check_finite(c.kappa_prime, c, "kappa_prime");
    check_finite(c.weight, c, "weight");
    curves.push_back(std::move(c));
  }
  const CurvesText text = curves_text(curves);
  calib::CurveSet set;
  try {
    set = calib::parse_curves_csv(text.text, name);
  } catch (const io::InputError& e) {
    if (e.line() >= 2 && e.line() <= text.lines.size()) {
      const auto [curve, point] = text.lines[e.line() - 1];
      fail(fmt::format("{}: {}", where(curves[static_cast<std::size_t>(curve)], point), e.problem()));
    }
    fail(fmt::format("curves: {}", e.problem()));
  }
  calib::CalibrationResult result = calib::run_calibration(set, req);
  return Calibration::from_run(std::move(set), std::move(result), text.text);
}

// The operating points of lookup() and setpoint(): every argument as an array of the
// common dtype (float32 when the arguments are float32, else float64), broadcast to
// one shape and made contiguous.
struct Broadcast {
  bool single = false;  // float32
  std::vector<py::array> arrays;
  std::vector<py::ssize_t> shape;
  py::ssize_t size = 1;
};

Broadcast broadcast(const std::vector<std::pair<const char*, py::object>>& args) {
  py::module_ np = py::module_::import("numpy");
  std::vector<py::object> as_arrays;
  py::list for_type;
  for (const auto& [name, obj] : args) {
    py::array a = np.attr("asarray")(obj);
    const char kind = a.dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u')
      fail(fmt::format("{}: dtype {} is not an array of real numbers", name, std::string(py::str(a.dtype()))));
    for_type.append(py::isinstance<py::array>(obj) || py::isinstance(obj, np.attr("generic")) ? py::object(a.dtype()) : obj);
    as_arrays.push_back(a);
  }
  const py::dtype common = np.attr("result_type")(*for_type);
  Broadcast b;
  b.single = common.kind() == 'f' && common.itemsize() == 4;
  const py::dtype dt = b.single ? py::dtype::of<float>() : py::dtype::of<double>();
  py::list converted;
  for (const py::object& a : as_arrays) converted.append(np.attr("asarray")(a, dt));
  py::object shaped;
  try {
    shaped = np.attr("broadcast_arrays")(*converted);
  } catch (const py::error_already_set&) {
    std::string shapes;
    for (std::size_t i = 0; i < args.size(); ++i)
      shapes += fmt::format("{}{} {}", i ? ", " : "", args[i].first, std::string(py::str(converted[i].attr("shape"))));
    fail("the arrays do not broadcast to one shape: " + shapes);
  }
  for (const py::handle& a : shaped) b.arrays.push_back(np.attr("asarray")(a, py::arg("order") = "C"));
  for (py::ssize_t i = 0; i < b.arrays[0].ndim(); ++i) b.shape.push_back(b.arrays[0].shape(i));
  b.size = b.arrays[0].size();
  return b;
}

template <typename T>
py::dict run_points(const rt::Family<T>& family, const Broadcast& b, bool with_setpoint,
                    rt::LookupMethod lm, const std::string& search) {
  const T* in[5] = {};
  for (std::size_t i = 0; i < b.arrays.size(); ++i) in[i] = static_cast<const T*>(b.arrays[i].data());
  const std::vector<py::ssize_t> shape = b.shape;
  std::vector<py::ssize_t> pshape = shape;
  pshape.push_back(rt::kParamCount);
  py::array_t<T> index(shape), params(pshape), sp(shape), s0(shape), kappa(shape), eta(shape);
  py::array_t<std::uint8_t> status(shape);
  T* oi = index.mutable_data();
  T* op = params.mutable_data();
  T* os = sp.mutable_data();
  T* o0 = s0.mutable_data();
  T* ok = kappa.mutable_data();
  T* oe = eta.mutable_data();
  std::uint8_t* ost = status.mutable_data();
  rt::SetpointOptions<T> so;  // the tool's search, at T's default tolerance
  so.method = calib::search_options(search).method;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < b.size; ++i) {
      calib::BasicAnswer<T> a;
      if (with_setpoint) {
        a = calib::answer(family, in[0][i], in[1][i], in[2][i], in[3][i], in[4][i], lm, so);
      } else {
        a.lookup = rt::lookup_curve(family, {in[0][i], in[1][i], in[2][i]}, lm);
        a.status = a.lookup.status;
      }
      const bool found = a.lookup.upd_con();
      const bool good = a.status == rt::Status::kOk;
      oi[i] = found ? a.lookup.index : nan;
      for (int p = 0; p < rt::kParamCount; ++p) op[i * rt::kParamCount + p] = found ? a.lookup.params[p] : nan;
      os[i] = good && with_setpoint ? a.setpoint.setpoint : nan;
      o0[i] = good && with_setpoint ? a.setpoint.s0 : nan;
      ok[i] = good && with_setpoint ? a.setpoint.kappa : nan;
      oe[i] = good && with_setpoint ? a.setpoint.efficiency : nan;
      ost[i] = static_cast<std::uint8_t>(a.status);
    }
  }
  py::dict out;
  out["upd_con"] = py::array(status.attr("__eq__")(0));
  out["status_code"] = status;  // status and reason by code in traction/__init__.py
  out["index"] = index;
  out["params"] = params;
  if (with_setpoint) {
    out["setpoint"] = sp;
    out["s0"] = s0;
    out["kappa_at_setpoint"] = kappa;
    out["eta_t_at_setpoint"] = eta;
  }
  return out;
}

rt::LookupMethod lookup_method(const std::string& name) {
  if (name != "newton" && name != "scan") fail(fmt::format("lookup '{}': expected newton or scan", name));
  return calib::lookup_method(name);
}

void check_search(const std::string& name) {
  if (name != "newton" && name != "golden") fail(fmt::format("search '{}': expected newton or golden", name));
}

py::dict lookup(const Calibration& cal, const py::object& slip, const py::object& kappa, const py::object& rho_e,
                const std::string& method) {
  const rt::LookupMethod lm = lookup_method(method);
  const Broadcast b = broadcast({{"slip", slip}, {"kappa", kappa}, {"rho_e", rho_e}});
  return b.single ? run_points<float>(cal.family32(), b, false, lm, "newton")
                  : run_points<double>(cal.family64(), b, false, lm, "newton");
}

py::dict setpoint(const Calibration& cal, const py::object& slip, const py::object& kappa, const py::object& rho_e,
                  const py::object& rho_i, const py::object& sigma, const std::string& method,
                  const std::string& search) {
  const rt::LookupMethod lm = lookup_method(method);
  check_search(search);
  const Broadcast b =
      broadcast({{"slip", slip}, {"kappa", kappa}, {"rho_e", rho_e}, {"rho_i", rho_i}, {"sigma", sigma}});
  return b.single ? run_points<float>(cal.family32(), b, true, lm, search)
                  : run_points<double>(cal.family64(), b, true, lm, search);
}

// The table this build's firmware compiles in (generated/traction_params.hpp), read as
// the tool reads its built-in table.
calib::CalibrationFile builtin_table() {
  return calib::parse_calibration(traction::cli::builtin_table_text(), "the built-in table (traction_params.hpp of this build)");
}

py::object optional_number(const std::optional<double>& v) { return v ? py::object(py::float_(*v)) : py::object(py::none()); }

// fit::fit_field, the fit of `calibrate field`, of arrays, with the set-points of the
// fitted curve for each strategy up to the family's s1.
py::dict fit_field(const py::object& slip_in, const py::object& kappa_in, const py::object& weight_in,
                   const std::string& mode, const Calibration* cal, const std::string& loss, double loss_scale,
                   const std::vector<double>& sigmas, double rho_i) {
  const std::vector<double> slip = real_vector(slip_in, "slip");
  const std::vector<double> kappa = real_vector(kappa_in, "kappa");
  const std::vector<double> weight = weight_in.is_none() ? std::vector<double>{} : real_vector(weight_in, "weight");
  if (kappa.size() != slip.size() || (!weight.empty() && weight.size() != slip.size()))
    fail(fmt::format("slip has {} values, kappa {}{}", slip.size(), kappa.size(),
                     weight.empty() ? "" : fmt::format(", weight {}", weight.size())));
  for (const auto& [name, v] : {std::pair<const char*, const std::vector<double>*>{"slip", &slip}, {"kappa", &kappa}, {"weight", &weight}})
    for (std::size_t j = 0; j < v->size(); ++j)
      if (!std::isfinite((*v)[j])) fail(fmt::format("{}[{}] is {}: every value must be a finite number", name, j, (*v)[j]));
  if (mode != "free" && mode != "family") fail(fmt::format("mode '{}': expected free or family", mode));
  if (loss != "none" && loss != "huber" && loss != "cauchy") fail(fmt::format("loss '{}': expected none, huber or cauchy", loss));
  fit::FieldFitOptions opt;
  opt.mode = mode == "family" ? fit::FieldMode::kFamily : fit::FieldMode::kFree;
  opt.loss = loss == "huber" ? fit::Loss::kHuber : loss == "cauchy" ? fit::Loss::kCauchy : fit::Loss::kSquared;
  opt.loss_scale = loss_scale;
  opt.family = cal ? cal->file().calibration : builtin_table().calibration;
  fit::FieldFitSummary f;
  {
    py::gil_scoped_release release;
    f = fit::fit_field(slip, kappa, weight, opt);
  }
  if (f.termination == fit::Termination::kInvalidInput) fail(f.message);
  if (!f.usable())
    fail(fmt::format("{}: {}", f.termination == fit::Termination::kImplausible ? "the fit is no traction curve" : "the fit failed",
                     f.message));
  py::dict out;
  py::dict params, se;
  for (int i = 0; i < rt::kParamCount; ++i) {
    params[rt::kParamNames[i]] = f.params[i];
    se[rt::kParamNames[i]] = optional_number(f.params_std_error[i]);
  }
  py::dict at_bound;
  for (std::size_t i = 0; i < f.names.size(); ++i) {
    se[py::str(f.names[i])] = optional_number(f.std_error[i]);
    at_bound[py::str(f.names[i])] = static_cast<bool>(f.at_bound[i]);
  }
  out["mode"] = fit::to_string(f.mode);
  out["params"] = params;
  out["rho_e"] = f.rho_e;
  if (f.mode == fit::FieldMode::kFamily) out["curve_index"] = f.curve_index;
  out["std_error"] = se;
  out["fitted"] = f.names;
  out["at_bound"] = at_bound;
  out["covariance"] = f.covariance_available ? py::object(py::cast(f.covariance)) : py::object(py::none());
  out["correlation"] = f.covariance_available ? py::object(py::cast(f.correlation)) : py::object(py::none());
  out["covariance_message"] = f.covariance_message;
  out["limited"] = f.limited;
  out["warnings"] = f.warnings;
  out["n_points"] = f.num_points;
  out["rmse"] = f.rmse;
  out["nrmse"] = f.nrmse;
  out["termination"] = fit::to_string(f.termination);
  out["message"] = f.message;
  out["iterations"] = f.iterations;
  out["final_cost"] = f.final_cost;
  py::list rows;
  for (double sigma : sigmas) {
    const rt::SetpointResult<double> r =
        rt::optimal_setpoint(rt::SetpointInput<double>{f.params, f.rho_e, rho_i, sigma, opt.family.s1});
    const bool ok = r.status == rt::Status::kOk;
    py::dict row;
    row["sigma"] = sigma;
    row["setpoint"] = ok ? py::object(py::float_(r.setpoint)) : py::object(py::none());
    row["kappa"] = ok ? py::object(py::float_(r.kappa)) : py::object(py::none());
    row["eta_t"] = ok ? py::object(py::float_(r.efficiency)) : py::object(py::none());
    row["status"] = rt::status_name(r.status);
    rows.append(row);
  }
  out["rho_i"] = rho_i;
  out["slip_max"] = opt.family.s1;
  out["setpoints"] = rows;
  return out;
}

// The operating points a logged run gives, as `calibrate field --data LOG --vehicle V`
// reads them (the streaming estimator): slip, kappa, and what was read and skipped.
py::tuple estimate_points(const std::string& log, const std::string& vehicle, double rho_i, double point_interval) {
  const rt::EstimatorConfig<double> config = calib::read_vehicle_json(vehicle, rho_i);
  calib::FieldDataOptions options;
  options.point_interval = point_interval;
  calib::FieldData d;
  {
    py::gil_scoped_release release;
    d = calib::read_field_data(log, calib::FieldFormat::kLog, &config, options);
  }
  py::dict info;
  info["rows"] = d.rows;
  info["sample_time"] = d.sample_time;
  info["gaps"] = d.gaps;
  info["estimator_rho_e_mean"] = d.rho_e_mean;
  info["point_interval"] = point_interval;
  info["skipped"] = d.skipped;
  info["ignored_columns"] = d.ignored_columns;
  return py::make_tuple(py::array(py::cast(d.slip)), py::array(py::cast(d.kappa)), info);
}

// sim::run_study of a scenario (JSON text; empty: the built-in default scenario) with the
// firmware's table `cal` (None: the built-in one): (summary.json's text, trace.csv's text).
std::pair<std::string, std::string> simulate(const std::string& scenario_text, const Calibration* cal) {
  const sim::Scenario sc = scenario_text.empty() ? sim::default_scenario() : sim::parse_scenario(scenario_text, "scenario");
  const rt::Calibration<double> table = cal ? cal->file().calibration : builtin_table().calibration;
  py::gil_scoped_release release;
  const sim::Study study = sim::run_study(sc, table);
  return {sim::summary_json(study, kModuleProvenance).dump(2) + "\n", sim::trace_csv(study.run, kModuleProvenance)};
}

}  // namespace

PYBIND11_MODULE(_traction, m) {
  m.doc() = "Compiled part of the traction module (use `import traction`).";
  static py::exception<PyError> error(m, "Error", PyExc_ValueError);
  g_error = error.ptr();
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const PyError& e) {
      PyErr_SetString(g_error, e.message.c_str());
    } catch (const io::InputError& e) {
      PyErr_SetString(g_error, e.what());
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(g_error, e.what());
    } catch (const std::runtime_error& e) {
      PyErr_SetString(g_error, e.what());
    }
  });
  m.attr("__version__") = io::version();
  m.attr("git_describe") = io::git_describe();

  py::class_<Calibration>(m, "Calibration")
      .def_property_readonly("ok", &Calibration::ok, "Whether a valid family was found (False: see refusal).")
      .def_property_readonly("refusal", &Calibration::refusal, "Why the run was refused, as the tool says it; empty when ok.")
      .def_property_readonly("warnings", &Calibration::warnings, "The run's warnings (also in the report).")
      .def_property_readonly("report", &Calibration::report, "The report of `calibrate --report` as a dict (None for a file).")
      .def_property_readonly("report_json", &Calibration::report_json, "The report's text, as `--report` writes it.")
      .def_property_readonly("input_csv", &Calibration::input_csv,
                             "The curves given as arrays, as the curves file `calibrate --curves` reads to the same header.")
      .def_property_readonly("curves", &Calibration::curves, "Per reference curve: the report's entries (label, params, nrmse, ...).")
      .def_property_readonly("subparameters", &Calibration::subparameters,
                             "{'a0': [b0, b1, b2], ...}: q_i(k) = b0 + b1 k + b2 k^2 for a0, c0, b0, c1, b1, d.")
      .def_property_readonly("n", &Calibration::n)
      .def_property_readonly("s1", &Calibration::s1)
      .def_property_readonly("model", &Calibration::model)
      .def_property_readonly("method", &Calibration::method)
      .def_property_readonly("input_sha256", &Calibration::input_sha256)
      .def("params_at", &Calibration::params_at, py::arg("k"), "[a0, c0, b0, c1, b1, d] of the family at index k.")
      .def("header", &Calibration::header, py::arg("language") = "cpp",
           "The generated header, the bytes `calibrate --out` writes (language 'c': `--language c`).")
      .def("write_header", [](const Calibration& c, const py::object& path, const std::string& language) {
             return c.write_header(py::str(py::module_::import("os").attr("fspath")(path)), language);
           }, py::arg("path"), py::arg("language") = "cpp",
           "Writes the header to path as `calibrate --out` does (checked, staged, renamed into place); "
           "True when the file already held these bytes. Raises Error for a refused run.")
      .def("lookup", &lookup, py::arg("slip"), py::arg("kappa"), py::arg("rho_e"), py::arg("method") = "newton",
           "The family's curve through each operating point, as the runtime finds it. The arguments broadcast "
           "(numpy rules); float32 arguments run the float runtime, others double. Returns a dict of arrays: "
           "upd_con, status, reason, status_code, index, params (..., 6); NaN where no curve was found. "
           "Bad estimates (NaN, out of range) give a status, not an error.")
      .def("setpoint", &setpoint, py::arg("slip"), py::arg("kappa"), py::arg("rho_e"), py::arg("rho_i") = 0.04,
           py::arg("sigma") = 0.25, py::arg("lookup") = "newton", py::arg("search") = "newton",
           "The optimal slip set-point of each operating point, as `calibrate setpoint` and the runtime compute it. "
           "The arguments broadcast (numpy rules); float32 arguments run the float runtime, others double; the GIL "
           "is released in the loop. Returns a dict of arrays: upd_con, status, reason, status_code, index, "
           "params, setpoint, s0, kappa_at_setpoint, eta_t_at_setpoint (NaN where there is none).");

  py::class_<calib::CalibrationRequest>(m, "_Request");
  m.def("_request", &request);
  m.def("_calibrate_file", &calibrate_file);
  m.def("_calibrate_arrays", &calibrate_arrays);
  m.def("load_calibration", [](const std::string& path) { return Calibration::from_file(calib::read_calibration_file(path)); },
        py::arg("path"), "A report or generated header, read as --calibration reads it.");
  m.def("_reference_csv", &calib::brixius_reference_csv);
  py::list names, reasons;
  for (int c = 0; c < rt::kStatusCount; ++c) {
    names.append(rt::status_name(static_cast<rt::Status>(c)));
    reasons.append(rt::status_message(static_cast<rt::Status>(c)));
  }
  m.attr("_status_names") = names;
  m.attr("_status_reasons") = reasons;
  m.def("_fit_field", &fit_field);
  m.def("_simulate", &simulate);
  m.def("_estimate_points", &estimate_points);
  m.def("_default_scenario", [] { return sim::default_scenario_text(); });
  m.def("builtin_calibration", [] { return Calibration::from_file(builtin_table()); },
        "The table this build compiles in (generated/traction_params.hpp), the tool's built-in table.");
  m.attr("default_seed") = traction::fit::kDefaultSeed;
  m.attr("default_max_iterations") = traction::fit::LeastSquaresOptions{}.max_iterations;
  m.attr("default_model") = traction::calib::CalibrationRequest{}.model;
}
