/* ARM semihosting for the example images (C99 with GNU inline assembly; also C++). */
#ifndef TRACTION_EXAMPLE_ARM_SEMIHOSTING_H
#define TRACTION_EXAMPLE_ARM_SEMIHOSTING_H

#include <stdint.h>

#define SEMIHOSTING_WRITE0 0x04u
#define SEMIHOSTING_EXIT_EXTENDED 0x20u
#define SEMIHOSTING_APPLICATION_EXIT 0x20026u /* ADP_Stopped_ApplicationExit */

static inline uint32_t semihosting_call(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

/* Ends the emulation; qemu exits with `code`. */
static inline void semihosting_exit(int code) {
  uint32_t block[2];
  block[0] = SEMIHOSTING_APPLICATION_EXIT;
  block[1] = (uint32_t)code;
  semihosting_call(SEMIHOSTING_EXIT_EXTENDED, block);
  for (;;) {
  }
}

#endif /* TRACTION_EXAMPLE_ARM_SEMIHOSTING_H */
