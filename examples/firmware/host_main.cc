// The firmware example on a PC: runs the closed-loop scenario and checks that the
// supervisor ends each soil at that soil's optimal set-point, computed independently
// in double. Exit 0 on success; the CTest entry `firmware.native` runs it.

#include <cmath>
#include <cstdio>

#include <traction/runtime/traction.hpp>

#include "scenario.hpp"

int main() {
  namespace rt = traction::runtime;
  static firmware::Controller controller;  // as in the firmware: static storage
  const firmware::ScenarioResult r = firmware::run_scenario(controller);
  std::printf("boot: %s; state %zu B, family %zu B, config %zu B\n", rt::status_name(r.boot),
              sizeof(controller.state), sizeof(controller.family), sizeof(controller.config));
  if (r.boot != rt::Status::kOk) return 1;

  const auto family = rt::Family<double>::make(rt::generated_calibration<double>());
  bool ok = r.failed_updates == 0 && r.rejected_steps == 50 && r.updates >= 3;
  for (int i = 0; i < 3; ++i) {
    const firmware::Soil& s = firmware::kSoils[i];
    const double k = 1.0 + static_cast<double>(s.index) * (family.size() - 1);
    const auto want = rt::optimal_setpoint(rt::SetpointInput<double>{
        family.params_at(k), static_cast<double>(s.rho_e), static_cast<double>(controller.config.rho_i),
        static_cast<double>(controller.config.sigma),
        family.slip_max()});
    const bool good = want.status == rt::Status::kOk &&
                      std::fabs(static_cast<double>(r.final_setpoint[i]) - want.setpoint) < 2e-3 &&
                      std::fabs(static_cast<double>(r.final_index[i]) - k) < 0.05;
    std::printf("soil %d from %4.1f s: curve k = %6.3f (true %6.3f), set-point %.4f (optimum %.4f) %s\n",
                i + 1, static_cast<double>(s.start), static_cast<double>(r.final_index[i]), k,
                static_cast<double>(r.final_setpoint[i]), want.setpoint, good ? "ok" : "WRONG");
    ok = ok && good;
  }
  std::printf("%d updates, %d failed, %d rejected steps (sensor drop-out): %s\n", r.updates,
              r.failed_updates, r.rejected_steps, ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
