// One operating point through the runtime's look-up and set-point search (setpoint_answer.hpp).

#include "traction/calib/setpoint_answer.hpp"

namespace traction::calib {

runtime::LookupMethod lookup_method(const std::string& name) {
  return name == "scan" ? runtime::LookupMethod::kScan : runtime::LookupMethod::kHalley;
}

runtime::SetpointOptions<double> search_options(const std::string& name) {
  runtime::SetpointOptions<double> opt;
  opt.method = name == "golden" ? runtime::SearchMethod::kGoldenSection : runtime::SearchMethod::kHalley;
  return opt;
}

}  // namespace traction::calib
