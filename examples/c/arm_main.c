/* The C example on the Cortex-M4F (qemu's netduinoplus2, scripts/run-firmware-qemu):
 * prints its answers (answers_c.c) over ARM semihosting and exits with their verdict.
 * Semihosting is a `bkpt 0xAB` trap the emulator services: SYS_WRITE0 for text,
 * SYS_EXIT_EXTENDED for the exit status. */
#include <stdint.h>

#include "answers.h"
#include "arm_semihosting.h"

static void put_line(const char* line) {
  static char buffer[260];
  int n = 0;
  while (line[n] != '\0' && n < (int)sizeof buffer - 2) {
    buffer[n] = line[n];
    ++n;
  }
  buffer[n] = '\n';
  buffer[n + 1] = '\0';
  semihosting_call(SEMIHOSTING_WRITE0, buffer);
}

void app_main(void) { semihosting_exit(example_answers(put_line) == 0 ? 0 : 1); }
