/* traction/c/traction.h: the embedded runtime for C (C99; no C++ in its include chain).
 *
 * A C firmware gets the same answers as the C++ runtime, bit for bit in float: every
 * function below is the C++ runtime's (runtime/include/traction/runtime/), compiled
 * into the static library traction::c (runtime/c/traction_c.cc, built with
 * -fno-exceptions -fno-rtti; it needs no C++ library at link time). The table comes
 * from `calibrate --curves FILE --language c --out traction_params.h` (or
 * traction_generate_params(... LANGUAGE C)), a header of plain C data:
 *
 *   #include <traction/c/traction.h>
 *   #include <traction_params.h>
 *
 *   static traction_family family;
 *   static traction_supervisor_config config;
 *   static traction_supervisor_state state;
 *
 *   void boot(void) {
 *     if (traction_family_init(&family, traction_generated_table()) != TRACTION_OK) fault();
 *     traction_supervisor_config_default(&config);
 *     traction_supervisor_start(&config, &state);
 *   }
 *   void control_task(float slip, float kappa, float rho_e) {     (100 Hz)
 *     traction_supervisor_output out =
 *         traction_supervisor_step(&family, &config, &state, 0.01f, slip, kappa, rho_e, TRACTION_OK);
 *     slip_controller_set(out.setpoint);
 *   }
 *
 * Everything is float, heap-free and bounded; every input is checked and a status says
 * why a result is not valid (its numbers are then 0). The objects (traction_family,
 * traction_supervisor_state, traction_estimator) are storage the caller owns, written
 * only by these functions.
 */
#ifndef TRACTION_C_TRACTION_H
#define TRACTION_C_TRACTION_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The layout of traction_params.h this library reads (the C++ kGeneratedSchemaVersion). */
#define TRACTION_SCHEMA_VERSION 3
#define TRACTION_PARAM_COUNT 6 /* a0, c0, b0, c1, b1, d */
#define TRACTION_WHEEL_COUNT 4 /* rear left, rear right, front left, front right */

/* runtime::Status, value for value (status.hpp says what each means). */
typedef enum traction_status {
  TRACTION_OK = 0,
  TRACTION_NOT_FINITE,
  TRACTION_OUT_OF_RANGE,
  TRACTION_SLIP_TOO_SMALL,
  TRACTION_BELOW_FAMILY,
  TRACTION_ABOVE_FAMILY,
  TRACTION_INVALID_FAMILY,
  TRACTION_NEGATIVE_PARAMETER,
  TRACTION_FLAT_CURVE,
  TRACTION_NO_TRACTION,
  TRACTION_NOT_MONOTONE,
  TRACTION_NOT_CONVERGED,
  TRACTION_NO_ESTIMATE,
  TRACTION_TOO_FEW_POINTS,
  TRACTION_INVALID_CONFIG,
  TRACTION_BAD_SIGNAL,
  TRACTION_WARMING_UP,
  TRACTION_STANDSTILL,
  TRACTION_OPPOSITE_DIRECTION,
  TRACTION_BAD_LOAD,
  TRACTION_NO_REAR_LOAD,
  TRACTION_TYRE_OVERLOAD
} traction_status;

/* A stable snake_case name of a status ("ok", "below_family", ...). */
const char* traction_status_name(traction_status status);

/* The calibrated table, as traction_params.h holds it (q_i(k) = b_i0 + b_i1 k + b_i2 k^2,
 * rows a0, c0, b0, c1, b1, d). The numbers are the C++ header's doubles rounded to float
 * by the compiler, as generated_calibration<float>() rounds them. */
typedef struct traction_table {
  int schema_version;
  const char* input_sha256;
  const char* model;  /* "two_exponential" or "two_exponential_linear" */
  const char* method; /* "joint" or "paper" */
  int curve_count;
  float slip_max;
  float kappa_at_s1_first; /* kappa'(s1) of the curves k = 1 and k = curve_count */
  float kappa_at_s1_last;
  float subparameters[TRACTION_PARAM_COUNT][3];
} traction_table;

/* A curve's parameters q = (a0, c0, b0, c1, b1, d). */
typedef struct traction_curve {
  float a0, c0, b0, c1, b1, d;
} traction_curve;

/* The family q(k), checked when made (Family<float>::make). */
typedef struct traction_family {
  union {
    double align;
    unsigned char bytes[128];
  } opaque;
} traction_family;

/* Makes the family of `table` in `family`: TRACTION_OK, or why the table is refused
 * (TRACTION_OUT_OF_RANGE for another schema version or an unknown model, or the
 * family's own checks); a refused family answers TRACTION_INVALID_FAMILY everywhere. */
traction_status traction_family_init(traction_family* family, const traction_table* table);
traction_status traction_family_status(const traction_family* family);
float traction_family_slip_max(const traction_family* family); /* s1 */

/* Look-up (lookup.hpp, Newton): the curve through the operating point. */
typedef struct traction_lookup_result {
  traction_status status;
  float index; /* k in [1, n] */
  traction_curve params;
  float kappa_prime; /* kappa + rho_e */
} traction_lookup_result;
traction_lookup_result traction_lookup(const traction_family* family, float slip, float kappa, float rho_e);

/* The optimal slip set-point of a curve (setpoint.hpp, Halley search, default
 * tolerance) on the family's slip range [0, s1]. */
typedef struct traction_setpoint_result {
  traction_status status;
  float setpoint;
  float s0;
  float kappa;
  float efficiency;
  float objective;
} traction_setpoint_result;
traction_setpoint_result traction_setpoint(const traction_family* family, const traction_curve* params,
                                           float rho_e, float rho_i, float sigma);

/* The supervisor (supervisor.hpp), single-point identification. */
typedef enum traction_phase { TRACTION_COLLECTING = 0, TRACTION_TRACKING, TRACTION_HOLDING } traction_phase;
typedef enum traction_event {
  TRACTION_EVENT_NONE = 0,
  TRACTION_EVENT_UPDATED,
  TRACTION_EVENT_UPDATE_FAILED,
  TRACTION_EVENT_REJECTED
} traction_event;
typedef enum traction_trigger {
  TRACTION_TRIGGER_NONE = 0,
  TRACTION_TRIGGER_FIRST,
  TRACTION_TRIGGER_SOIL_CHANGE,
  TRACTION_TRIGGER_FIT_QUALITY,
  TRACTION_TRIGGER_REFINEMENT,
  TRACTION_TRIGGER_STRATEGY
} traction_trigger;

typedef struct traction_supervisor_config {
  float sigma;                 /* strategy: 0 efficiency ... 1 pull */
  float rho_i;                 /* internal rolling resistance of the tyres */
  float conventional_setpoint; /* slip during collection */
  float collection_time;       /* s */
  float delta_kappa;           /* look-up trigger on |kappa - kappa_ref| */
  float hold_time;             /* s after a failed update */
} traction_supervisor_config;
/* The C++ runtime's defaults (SupervisorConfig<float>{}). */
void traction_supervisor_config_default(traction_supervisor_config* config);

typedef struct traction_supervisor_state {
  union {
    double align;
    unsigned char bytes[64];
  } opaque;
} traction_supervisor_state;
void traction_supervisor_start(const traction_supervisor_config* config, traction_supervisor_state* state);

typedef struct traction_supervisor_output {
  float setpoint;
  traction_phase phase;
  traction_event event;
  traction_status status;
  traction_trigger trigger;
} traction_supervisor_output;
/* One control period of dt seconds; estimate_status is the estimator's verdict
 * (traction_estimate.status). */
traction_supervisor_output traction_supervisor_step(const traction_family* family,
                                                    const traction_supervisor_config* config,
                                                    traction_supervisor_state* state, float dt, float slip,
                                                    float kappa, float rho_e, traction_status estimate_status);

/* The estimator (estimator.hpp: Butterworth low-pass and backward differences). */
typedef struct traction_wheel {
  float r0;       /* unloaded radius, m */
  float width;    /* section width, m */
  float pressure; /* inflation pressure, bar */
  float inertia;  /* kg m^2 */
  float rho_i;
} traction_wheel;
typedef struct traction_estimator_config {
  float sample_time; /* s */
  float mass;        /* kg */
  traction_wheel wheel[TRACTION_WHEEL_COUNT];
  float cutoff_hz;
  float standstill_speed; /* m/s */
  float settle_time;      /* s; <= 0: 2 / cutoff_hz */
  float min_load;         /* N */
  float gravity;          /* m/s^2 */
} traction_estimator_config;
/* The C++ runtime's defaults (EstimatorConfig<float>{}: sample time, mass and wheels 0,
 * to be set). The signal plausibility limits are the runtime's defaults. */
void traction_estimator_config_default(traction_estimator_config* config);

typedef struct traction_estimator {
  union {
    double align;
    unsigned char bytes[768];
  } opaque;
} traction_estimator;
/* TRACTION_OK, or TRACTION_INVALID_CONFIG (every step then says so). */
traction_status traction_estimator_init(traction_estimator* estimator, const traction_estimator_config* config);

typedef struct traction_estimator_input {
  float torque[TRACTION_WHEEL_COUNT]; /* N m */
  float omega[TRACTION_WHEEL_COUNT];  /* rad/s */
  float speed;                        /* m/s */
  float front_load[2];                /* N */
  float draft;                        /* N */
  float draft_vertical;               /* N, 0 without a sensor */
  float accel_z;                      /* m/s^2, 0 without a sensor */
  float pitch;                        /* rad, 0 without a sensor */
} traction_estimator_input;
typedef struct traction_estimate {
  float slip;
  float kappa;
  float rho_e;
  float wheel_slip[TRACTION_WHEEL_COUNT];
  float mu[TRACTION_WHEEL_COUNT];
  float load[TRACTION_WHEEL_COUNT];
  float radius[TRACTION_WHEEL_COUNT];
  float accel;
  uint32_t status_bits;   /* bit s set for every traction_status s that holds */
  traction_status status; /* the first of them; TRACTION_OK when the estimate is valid */
} traction_estimate;
traction_estimate traction_estimator_step(traction_estimator* estimator, const traction_estimator_input* in);

#ifdef __cplusplus
}
#endif

#endif /* TRACTION_C_TRACTION_H */
