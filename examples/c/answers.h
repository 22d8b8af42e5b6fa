/* The inputs and the output format shared by the C example (answers_c.c, through
 * <traction/c/traction.h>) and its C++ reference (answers_cpp.cc, through the C++
 * runtime directly): both print one line per answer, floats as the hex of their bits,
 * so that the two outputs are compared byte for byte. Valid C99 and C++17; no heap, no
 * printf (newlib's is large), so the same code runs on the host and on the Cortex-M4F. */
#ifndef TRACTION_EXAMPLE_ANSWERS_H
#define TRACTION_EXAMPLE_ANSWERS_H

#include <stdint.h>
#include <string.h>

/* Receives each line (without its newline). */
typedef void (*example_put)(const char* line);

/* Prints every answer through `put`; 0 when every call returned what it should. */
#ifdef __cplusplus
extern "C"
#endif
    int example_answers(example_put put);

typedef struct example_line {
  char text[256];
  int used;
} example_line;

static inline void line_text(example_line* l, const char* s) {
  while (*s != '\0' && l->used < (int)sizeof l->text - 1) l->text[l->used++] = *s++;
  l->text[l->used] = '\0';
}
static inline void line_hex(example_line* l, uint32_t v) {
  char digits[10];
  int i;
  digits[0] = ' ';
  for (i = 0; i < 8; ++i) digits[i + 1] = "0123456789abcdef"[(v >> (28 - 4 * i)) & 0xFu];
  digits[9] = '\0';
  line_text(l, digits);
}
static inline void line_float(example_line* l, float f) {
  uint32_t b;
  memcpy(&b, &f, sizeof b);
  line_hex(l, b);
}
static inline void line_start(example_line* l, const char* tag) {
  l->used = 0;
  l->text[0] = '\0';
  line_text(l, tag);
}

/* The operating points of the look-up and set-point sweep: slips 3 % ... 45 %, kappa
 * from below the family to above it, three rolling resistances. */
enum { EXAMPLE_POINTS = 240 };
static inline void example_point(int i, float* slip, float* kappa, float* rho_e) {
  *slip = 0.03f + 0.42f * (float)(i % 12) / 11.0f;
  *kappa = -0.05f + 0.85f * (float)((i / 12) % 20) / 19.0f;
  *rho_e = i % 3 == 0 ? 0.03f : i % 3 == 1 ? 0.05f : 0.08f;
}
static inline float example_sigma(int i) { return i % 4 == 0 ? 0.0f : i % 4 == 1 ? 0.25f : i % 4 == 2 ? 0.75f : 1.0f; }

/* The supervisor's run: 100 Hz, a soil that firms up at 12 s and softens at 24 s, a
 * dropped estimate every 97th step and a strategy change at 30 s. */
enum { EXAMPLE_STEPS = 4000 };
static inline void example_measurement(int step, float* slip, float* kappa, float* rho_e, int* valid,
                                       float* sigma) {
  const float t = 0.01f * (float)step;
  const float level = t < 12.0f ? 0.30f : t < 24.0f ? 0.55f : 0.40f;
  *slip = 0.10f + 0.0005f * (float)(step % 40);
  *kappa = level + 0.004f * (float)(step % 7) - 0.012f;
  *rho_e = 0.05f;
  *valid = step % 97 != 0;
  *sigma = t < 30.0f ? 0.25f : 0.75f;
}

/* The estimator's sensor samples, 1 kHz: a tractor pulling at about 2 m/s with torque,
 * speed and load ripple. */
enum { EXAMPLE_SAMPLES = 3000, EXAMPLE_SAMPLE_EVERY = 73 };
static inline void example_sample(int i, float torque[4], float omega[4], float* speed, float front_load[2],
                                  float* draft) {
  const float r = (float)(i % 50) / 50.0f; /* a saw tooth, no trigonometry */
  int j;
  *speed = 2.0f + 0.02f * r;
  for (j = 0; j < 4; ++j) {
    torque[j] = (j < 2 ? 9000.0f : 6000.0f) + 300.0f * r + 50.0f * (float)j;
    omega[j] = (*speed / 0.75f) * (1.12f + 0.01f * (float)j) + 0.05f * r;
  }
  front_load[0] = 14000.0f + 200.0f * r;
  front_load[1] = 14100.0f - 200.0f * r;
  *draft = 30000.0f + 500.0f * r;
}

#endif /* TRACTION_EXAMPLE_ANSWERS_H */
