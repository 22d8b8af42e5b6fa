#pragma once
// The traction part of a tractor's control firmware, as a firmware project would write
// it on top of the runtime: everything it keeps is in one Controller object, which a
// real firmware places in a global (it is constant-initialised: no static constructor,
// nothing on the heap) and drives from its control-period interrupt.
//
// It uses float throughout: the Cortex-M4F has a single-precision FPU, and double
// would be emulated in software.

#include <traction/runtime/attributes.hpp>
#include <traction/runtime/generated_calibration.hpp>
#include <traction/runtime/supervisor.hpp>

namespace firmware {

namespace rt = traction::runtime;

struct Controller {
  rt::GeneratedFamily<float> family;  // the compiled-in calibration, checked at boot (its held terms dropped)
  rt::SupervisorConfig<float> config;
  rt::SupervisorState<float> state;
};

// At boot: check the ROM calibration once and start collecting. A rejected family is a
// build or flash fault; the supervisor then keeps the conventional set-point.
inline rt::Status controller_boot(Controller& c, float sigma, float rho_i) noexcept {
  c.family = rt::GeneratedFamily<float>::make(rt::generated_calibration<float>());
  c.config.sigma = sigma;
  c.config.rho_i = rho_i;
  c.state = rt::supervisor_start(c.config);
  return c.family.status();
}

// Once per control period, with the estimator's latest output. Not inlined, so that
// the control task is one function whose stack and cost scripts/check-firmware and the
// target cost image can measure.
TRACTION_NOINLINE inline rt::SupervisorOutput<float> controller_step(Controller& c, float dt,
                                                   const rt::Measurement<float>& m) noexcept {
  return rt::supervisor_step(c.family, c.config, c.state, dt, m);
}

}  // namespace firmware
