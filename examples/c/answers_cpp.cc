// The C++ reference of the C example: the same answers (answers.h) computed with the C++
// runtime directly, the way the C++ firmware does (examples/firmware): the compiled-in
// family GeneratedFamily<float> of traction_params.hpp, lookup_curve, optimal_setpoint,
// supervisor_step and TractionEstimator. Its output must equal the C example's byte for
// byte, on the host and on the Cortex-M4F.
#include <traction/runtime/estimator.hpp>
#include <traction/runtime/generated_calibration.hpp>
#include <traction/runtime/lookup.hpp>
#include <traction/runtime/setpoint.hpp>
#include <traction/runtime/supervisor.hpp>

#include "answers.h"

namespace {

namespace rt = traction::runtime;

void put_curve(example_line& l, const rt::CurveParams<float>& q) {
  for (int i = 0; i < rt::kParamCount; ++i) line_float(&l, q[i]);
}

std::uint32_t code(rt::Status s) { return static_cast<std::uint32_t>(s); }

}  // namespace

extern "C" int example_answers(example_put put) {
  example_line l;
  int failures = 0;
  // Made here, not as a global: the images run no static constructors.
  const rt::GeneratedFamily<float> family = rt::GeneratedFamily<float>::make(rt::generated_calibration<float>());

  line_start(&l, "table ");
  line_text(&l, traction::generated::kInputSha256);
  line_text(&l, " ");
  line_text(&l, traction::generated::kModel);
  line_hex(&l, static_cast<std::uint32_t>(traction::generated::kCurveCount));
  put(l.text);
  line_start(&l, "family");
  line_hex(&l, code(family.status()));
  line_float(&l, family.ok() ? family.slip_max() : 0.0f);
  put(l.text);
  if (!family.ok()) ++failures;

  for (int i = 0; i < EXAMPLE_POINTS; ++i) {
    float slip, kappa, rho_e;
    example_point(i, &slip, &kappa, &rho_e);
    const rt::LookupResult<float> look = rt::lookup_curve(family, rt::OperatingPoint<float>{slip, kappa, rho_e});
    line_start(&l, "lookup");
    line_hex(&l, code(look.status));
    line_float(&l, look.index);
    put_curve(l, look.params);
    line_float(&l, look.kappa_prime);
    put(l.text);
    if (look.status != rt::Status::kOk) continue;
    const rt::SetpointResult<float> sp =
        rt::optimal_setpoint<float, rt::generated_terms()>(
            rt::SetpointInput<float>{look.params, rho_e, 0.04f, example_sigma(i), family.slip_max()});
    line_start(&l, "setpoint");
    line_hex(&l, code(sp.status));
    line_float(&l, sp.setpoint);
    line_float(&l, sp.s0);
    line_float(&l, sp.kappa);
    line_float(&l, sp.efficiency);
    line_float(&l, sp.objective);
    put(l.text);
  }

  rt::SupervisorConfig<float> config;
  rt::SupervisorState<float> state = rt::supervisor_start(config);
  for (int i = 0; i < EXAMPLE_STEPS; ++i) {
    float slip, kappa, rho_e, sigma;
    int valid;
    example_measurement(i, &slip, &kappa, &rho_e, &valid, &sigma);
    config.sigma = sigma;
    const rt::SupervisorOutput<float> out = rt::supervisor_step(
        family, config, state, 0.01f,
        rt::Measurement<float>{slip, kappa, rho_e, valid ? rt::Status::kOk : rt::Status::kWarmingUp});
    if (out.event == rt::Event::kNone && i + 1 < EXAMPLE_STEPS) continue;
    line_start(&l, "supervisor");
    line_hex(&l, static_cast<std::uint32_t>(i));
    line_float(&l, out.setpoint);
    line_hex(&l, static_cast<std::uint32_t>(out.phase));
    line_hex(&l, static_cast<std::uint32_t>(out.event));
    line_hex(&l, code(out.status));
    line_hex(&l, static_cast<std::uint32_t>(out.trigger));
    put(l.text);
  }

  rt::EstimatorConfig<float> est_config;
  est_config.sample_time = 0.001f;
  est_config.mass = 6500.0f;
  for (rt::WheelParams<float>& w : est_config.wheel) w = {{0.8f, 0.467f, 1.2f}, 14.0f, 0.04f};
  rt::TractionEstimator<float> estimator(est_config);
  line_start(&l, "estimator");
  line_hex(&l, code(estimator.configured() ? rt::Status::kOk : rt::Status::kInvalidConfig));
  put(l.text);
  for (int i = 0; i < EXAMPLE_SAMPLES; ++i) {
    rt::EstimatorInput<float> in{};
    example_sample(i, in.torque, in.omega, &in.speed, in.front_load, &in.draft);
    const rt::Estimate<float> e = estimator.update(in);
    if ((i + 1) % EXAMPLE_SAMPLE_EVERY != 0) continue;
    line_start(&l, "estimate");
    line_hex(&l, e.status.bits());
    line_float(&l, e.slip);
    line_float(&l, e.kappa);
    line_float(&l, e.rho_e);
    for (int j = 0; j < rt::kWheelCount; ++j) {
      line_float(&l, e.mu[j]);
      line_float(&l, e.load[j]);
      line_float(&l, e.radius[j]);
    }
    line_float(&l, e.accel);
    put(l.text);
    if (i + 1 == EXAMPLE_SAMPLES && !e.ok()) ++failures;
  }
  return failures;
}
