#include "traction/fit/maximize.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace traction::fit {

namespace {
// Keeps the best point of every evaluation of both stages, so that the result never
// depends on which stage happened to end where: the local polish may stop on a worse
// point than the global pass saw (flat or spiky functions), and a stage that throws
// (roundoff_limited) still leaves what it found.
//
// DIRECT works on the box scaled to [0, 1] and can ask for a bound off by one rounding,
// so every point is clamped into [lo, hi] before f sees it: the result is always inside.
struct Objective {
  const std::function<double(double)>* f;
  double lo;
  double hi;
  int evaluations = 0;
  double best_x = 0.0;
  double best_value = -HUGE_VAL;
};

double call(unsigned /*n*/, const double* x, double* /*grad*/, void* data) {
  auto* obj = static_cast<Objective*>(data);
  ++obj->evaluations;
  const double at = std::clamp(x[0], obj->lo, obj->hi);
  const double v = (*obj->f)(at);
  if (v > obj->best_value) {  // false for NaN: a NaN value is never the maximum
    obj->best_value = v;
    obj->best_x = at;
  }
  return v;
}

// Runs one stage; NLopt reports a stage that stopped on rounding by throwing, with x
// already updated, which is an answer here and not a failure.
nlopt::result run_stage(nlopt::opt& opt, std::vector<double>& x, double& value) {
  try {
    return opt.optimize(x, value);
  } catch (const nlopt::roundoff_limited&) {
    return nlopt::ROUNDOFF_LIMITED;
  }
}

const char* result_text(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval reached";
    case nlopt::MAXTIME_REACHED: return "maxtime reached";
    case nlopt::ROUNDOFF_LIMITED: return "roundoff limited";
    default: return "failure";
  }
}
}  // namespace

ScalarMaximum maximize_bounded(const std::function<double(double)>& f, double lo, double hi,
                               double x_tolerance) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
    throw std::invalid_argument("maximize_bounded: need finite lo <= hi");
  }
  if (!(x_tolerance > 0.0) || !std::isfinite(x_tolerance)) {
    throw std::invalid_argument("maximize_bounded: need a finite x_tolerance > 0");
  }
  ScalarMaximum out;
  if (lo == hi) {
    out.x = lo;
    out.value = f(lo);
    out.evaluations = 1;
    out.message = "empty interval";
    return out;
  }
  Objective obj{&f, lo, hi};
  obj.best_x = lo;  // the answer if f is NaN everywhere
  std::vector<double> x{0.5 * (lo + hi)};
  double best = 0.0;

  nlopt::opt global(nlopt::GN_DIRECT_L, 1);
  global.set_lower_bounds(lo);
  global.set_upper_bounds(hi);
  global.set_max_objective(call, &obj);
  global.set_xtol_abs(1e-4 * (hi - lo));
  global.set_maxeval(4000);
  run_stage(global, x, best);
  x[0] = obj.best_x;  // the local stage starts from the best point, inside the bounds

  nlopt::opt local(nlopt::LN_COBYLA, 1);
  local.set_lower_bounds(lo);
  local.set_upper_bounds(hi);
  local.set_max_objective(call, &obj);
  local.set_xtol_abs(x_tolerance);
  local.set_ftol_abs(0.0);
  local.set_initial_step(1e-3 * (hi - lo));
  local.set_maxeval(20000);
  const nlopt::result r = run_stage(local, x, best);

  out.x = obj.best_x;
  out.value = obj.best_value;
  out.evaluations = obj.evaluations;
  out.message = result_text(r);
  return out;
}

}  // namespace traction::fit
