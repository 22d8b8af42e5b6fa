#include "traction/fit/maximize.hpp"

#include <nlopt.hpp>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace traction::fit {

namespace {
struct Objective {
  const std::function<double(double)>* f;
  int evaluations = 0;
};

double call(unsigned /*n*/, const double* x, double* /*grad*/, void* data) {
  auto* obj = static_cast<Objective*>(data);
  ++obj->evaluations;
  return (*obj->f)(x[0]);
}

const char* result_text(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval reached";
    case nlopt::MAXTIME_REACHED: return "maxtime reached";
    default: return "failure";
  }
}
}  // namespace

ScalarMaximum maximize_bounded(const std::function<double(double)>& f, double lo, double hi,
                               double x_tolerance) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
    throw std::invalid_argument("maximize_bounded: need finite lo <= hi");
  }
  ScalarMaximum out;
  if (lo == hi) {
    out.x = lo;
    out.value = f(lo);
    out.evaluations = 1;
    out.message = "empty interval";
    return out;
  }
  Objective obj{&f};
  std::vector<double> x{0.5 * (lo + hi)};
  double best = 0.0;

  nlopt::opt global(nlopt::GN_DIRECT_L, 1);
  global.set_lower_bounds(lo);
  global.set_upper_bounds(hi);
  global.set_max_objective(call, &obj);
  global.set_xtol_abs(1e-4 * (hi - lo));
  global.set_maxeval(4000);
  global.optimize(x, best);

  nlopt::opt local(nlopt::LN_COBYLA, 1);
  local.set_lower_bounds(lo);
  local.set_upper_bounds(hi);
  local.set_max_objective(call, &obj);
  local.set_xtol_abs(x_tolerance);
  local.set_ftol_abs(0.0);
  local.set_initial_step(1e-3 * (hi - lo));
  local.set_maxeval(20000);
  const nlopt::result r = local.optimize(x, best);

  out.x = x[0];
  out.value = best;
  out.evaluations = obj.evaluations;
  out.message = result_text(r);
  return out;
}

}  // namespace traction::fit
