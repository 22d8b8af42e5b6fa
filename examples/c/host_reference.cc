// The C example's C++ reference on the host: prints its answers (answers_cpp.cc).
#include <cstdio>

#include "answers.h"

int main() {
  return example_answers([](const char* line) { std::puts(line); }) == 0 ? 0 : 1;
}
