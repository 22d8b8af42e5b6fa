#pragma once
// Internal to cli/: the look-up and set-point of one operating point as the supervisor
// runs them, shared by `setpoint` and `setpoint-plots` (cmd_setpoint.cc).

#include <string>

#include "traction/runtime/family.hpp"
#include "traction/runtime/lookup.hpp"
#include "traction/runtime/setpoint.hpp"
#include "traction/runtime/status.hpp"

namespace traction::cli {

struct Answer {
  runtime::LookupResult<double> lookup;
  runtime::SetpointResult<double> setpoint;
  runtime::Status status;  // the first failure, or kOk
};

// The option names of `--lookup newton|scan` and `--search newton|golden`.
runtime::LookupMethod lookup_method(const std::string& name);
runtime::SetpointOptions<double> search_options(const std::string& name);

Answer answer(const runtime::Family<double>& family, double slip, double kappa, double rho_e, double rho_i,
              double sigma, runtime::LookupMethod lm, const runtime::SetpointOptions<double>& so);

}  // namespace traction::cli
