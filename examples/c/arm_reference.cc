// The C example's C++ reference on the Cortex-M4F: prints its answers (answers_cpp.cc)
// over semihosting, like arm_main.c, so that the two images' outputs can be compared.
#include "answers.h"
#include "arm_semihosting.h"

extern "C" void app_main() {
  static char buffer[260];
  const example_put put = [](const char* line) {
    int n = 0;
    while (line[n] != '\0' && n < static_cast<int>(sizeof buffer) - 2) {
      buffer[n] = line[n];
      ++n;
    }
    buffer[n] = '\n';
    buffer[n + 1] = '\0';
    semihosting_call(SEMIHOSTING_WRITE0, buffer);
  };
  semihosting_exit(example_answers(put) == 0 ? 0 : 1);
}
