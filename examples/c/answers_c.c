/* The C example's answers, through <traction/c/traction.h> only: the family of the
 * generated C table, look-ups and set-points over a sweep, a supervisor run and an
 * estimator run (answers.h has the inputs and the line format). */
#include <traction/c/traction.h>
#include <traction_params.h>

#include "answers.h"

static traction_family family;
static traction_supervisor_state supervisor;
static traction_estimator estimator;

static void put_curve(example_line* l, const traction_curve* q) {
  line_float(l, q->a0);
  line_float(l, q->c0);
  line_float(l, q->b0);
  line_float(l, q->c1);
  line_float(l, q->b1);
  line_float(l, q->d);
}

int example_answers(example_put put) {
  example_line l;
  traction_supervisor_config config;
  traction_estimator_config est_config;
  const traction_table* table = traction_generated_table();
  int i, j, failures = 0;

  line_start(&l, "table ");
  line_text(&l, table->input_sha256);
  line_text(&l, " ");
  line_text(&l, table->model);
  line_hex(&l, (uint32_t)table->curve_count);
  put(l.text);
  line_start(&l, "family");
  line_hex(&l, (uint32_t)traction_family_init(&family, table));
  line_float(&l, traction_family_slip_max(&family));
  put(l.text);
  if (traction_family_status(&family) != TRACTION_OK) ++failures;

  for (i = 0; i < EXAMPLE_POINTS; ++i) {
    float slip, kappa, rho_e;
    traction_lookup_result look;
    traction_setpoint_result sp;
    example_point(i, &slip, &kappa, &rho_e);
    look = traction_lookup(&family, slip, kappa, rho_e);
    line_start(&l, "lookup");
    line_hex(&l, (uint32_t)look.status);
    line_float(&l, look.index);
    put_curve(&l, &look.params);
    line_float(&l, look.kappa_prime);
    put(l.text);
    if (look.status != TRACTION_OK) continue;
    sp = traction_setpoint(&family, &look.params, rho_e, 0.04f, example_sigma(i));
    line_start(&l, "setpoint");
    line_hex(&l, (uint32_t)sp.status);
    line_float(&l, sp.setpoint);
    line_float(&l, sp.s0);
    line_float(&l, sp.kappa);
    line_float(&l, sp.efficiency);
    line_float(&l, sp.objective);
    put(l.text);
  }

  traction_supervisor_config_default(&config);
  traction_supervisor_start(&config, &supervisor);
  for (i = 0; i < EXAMPLE_STEPS; ++i) {
    float slip, kappa, rho_e, sigma;
    int valid;
    traction_supervisor_output out;
    example_measurement(i, &slip, &kappa, &rho_e, &valid, &sigma);
    config.sigma = sigma;
    out = traction_supervisor_step(&family, &config, &supervisor, 0.01f, slip, kappa, rho_e,
                                   valid ? TRACTION_OK : TRACTION_WARMING_UP);
    if (out.event == TRACTION_EVENT_NONE && i + 1 < EXAMPLE_STEPS) continue;
    line_start(&l, "supervisor");
    line_hex(&l, (uint32_t)i);
    line_float(&l, out.setpoint);
    line_hex(&l, (uint32_t)out.phase);
    line_hex(&l, (uint32_t)out.event);
    line_hex(&l, (uint32_t)out.status);
    line_hex(&l, (uint32_t)out.trigger);
    put(l.text);
  }

  traction_estimator_config_default(&est_config);
  est_config.sample_time = 0.001f;
  est_config.mass = 6500.0f;
  for (j = 0; j < TRACTION_WHEEL_COUNT; ++j) {
    est_config.wheel[j].r0 = 0.8f;
    est_config.wheel[j].width = 0.467f;
    est_config.wheel[j].pressure = 1.2f;
    est_config.wheel[j].inertia = 14.0f;
    est_config.wheel[j].rho_i = 0.04f;
  }
  line_start(&l, "estimator");
  line_hex(&l, (uint32_t)traction_estimator_init(&estimator, &est_config));
  put(l.text);
  for (i = 0; i < EXAMPLE_SAMPLES; ++i) {
    traction_estimator_input in;
    traction_estimate e;
    memset(&in, 0, sizeof in);
    example_sample(i, in.torque, in.omega, &in.speed, in.front_load, &in.draft);
    e = traction_estimator_step(&estimator, &in);
    if ((i + 1) % EXAMPLE_SAMPLE_EVERY != 0) continue;
    line_start(&l, "estimate");
    line_hex(&l, e.status_bits);
    line_float(&l, e.slip);
    line_float(&l, e.kappa);
    line_float(&l, e.rho_e);
    for (j = 0; j < TRACTION_WHEEL_COUNT; ++j) {
      line_float(&l, e.mu[j]);
      line_float(&l, e.load[j]);
      line_float(&l, e.radius[j]);
    }
    line_float(&l, e.accel);
    put(l.text);
    if (i + 1 == EXAMPLE_SAMPLES && e.status != TRACTION_OK) ++failures;
  }
  return failures;
}
