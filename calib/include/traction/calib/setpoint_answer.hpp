#pragma once
// The look-up and set-point of one operating point as the supervisor runs them: what
// `calibrate setpoint` answers and the Python module's Calibration.setpoint computes.

#include <string>

#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/status.hpp"

namespace traction::calib {

template <typename T>
struct BasicAnswer {
  runtime::LookupResult<T> lookup;
  runtime::SetpointResult<T> setpoint;
  runtime::Status status;  // the first failure, or kOk
};
using Answer = BasicAnswer<double>;

// The option names of `--lookup newton|scan` and `--search newton|golden`.
runtime::LookupMethod lookup_method(const std::string& name);
runtime::SetpointOptions<double> search_options(const std::string& name);

// The look-up of (slip, kappa, rho_e) in `family`, then, where it found the curve, the
// optimal set-point for (rho_i, sigma) up to the family's s1, in T (float as on the
// controller, or double).
template <typename T>
BasicAnswer<T> answer(const runtime::Family<T>& family, T slip, T kappa, T rho_e, T rho_i, T sigma,
                      runtime::LookupMethod lm, const runtime::SetpointOptions<T>& so) {
  BasicAnswer<T> a;
  a.lookup = runtime::lookup_curve(family, {slip, kappa, rho_e}, lm);
  a.status = a.lookup.status;
  if (a.lookup.upd_con()) {
    a.setpoint = runtime::optimal_setpoint(
        runtime::SetpointInput<T>{a.lookup.params, rho_e, rho_i, sigma, family.slip_max()}, so);
    a.status = a.setpoint.status;
  }
  return a;
}

}  // namespace traction::calib
