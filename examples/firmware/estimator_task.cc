// The estimator task of a firmware that estimates the traction parameters on board with
// the Kalman filter (runtime/kalman.hpp) instead of the Butterworth + W(z) chain. The
// firmware example takes its estimates as inputs, so this image is linked on its own:
// scripts/check-firmware measures the task's code and worst-case stack apart from the
// control task's budgets: the filter carries a 10 x 10 covariance and its update works on
// copies of it, hence a stack budget of 2 KB, and the pitch's cosf/sinf bring newlib's
// argument reduction, hence 12 KB of code. It is not run on the emulator;
// the host tests check what it computes (tests/unit/kalman_test.cc).

#include "semihosting.hpp"
#include "traction/runtime/attributes.hpp"
#include "traction/runtime/kalman.hpp"

namespace firmware {

namespace rt = traction::runtime;

// One sample of the estimator task: the entry whose worst-case stack is measured.
TRACTION_NOINLINE rt::Estimate<float> estimator_step(rt::KalmanTractionEstimator<float>& estimator,
                                                     const rt::EstimatorInput<float>& in) {
  return estimator.update(in);
}

}  // namespace firmware

// Called by Reset_Handler: one configured filter, one sample, the status as exit code.
[[noreturn]] void app_main() {
  namespace rt = traction::runtime;
  rt::EstimatorConfig<float> config;
  config.sample_time = 0.001f;
  config.mass = 6500.0f;
  for (rt::WheelParams<float>& w : config.wheel) w = {{0.8f, 0.467f, 1.2f}, 14.0f, 0.04f};
  rt::KalmanTractionEstimator<float> estimator(config, rt::KalmanTuning<float>{});
  volatile float speed = 2.0f;  // not a constant: the update is compiled, not folded
  rt::EstimatorInput<float> in{};
  for (int j = 0; j < rt::kWheelCount; ++j) {
    in.torque[j] = 5000.0f;
    in.omega[j] = speed / 0.75f;
  }
  in.speed = speed;
  in.front_load[0] = in.front_load[1] = 12000.0f;
  const rt::Estimate<float> e = firmware::estimator_step(estimator, in);
  firmware::semihosting::exit(estimator.configured() && !e.ok() ? 0 : 1);
}
