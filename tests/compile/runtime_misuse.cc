// Misuse of the runtime that must not compile; CTest compiles this file once per
// MISUSE_* macro and expects the static_assert's message (runtime.compile_fail.*), and
// once with none as the control that the file itself is fine.

#include <traction/runtime/traction.hpp>

namespace rt = traction::runtime;

#if defined(MISUSE_INT_CALIBRATION)
rt::Calibration<int> calibration{};
#elif defined(MISUSE_INT_FAMILY)
rt::Family<int> family{};
#elif defined(MISUSE_INT_SETPOINT)
rt::SetpointResult<int> result = rt::optimal_setpoint(rt::SetpointInput<int>{});
#elif defined(MISUSE_INT_SUPERVISOR)
rt::SupervisorState<int> state = rt::supervisor_start(rt::SupervisorConfig<int>{});
#endif

rt::Family<double> family_ok = rt::Family<double>::make(rt::generated_calibration<double>());
