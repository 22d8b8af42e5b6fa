/* The C example on the host: prints its answers (answers_c.c) on stdout. */
#include <stdio.h>

#include "answers.h"

static void put_line(const char* line) { puts(line); }

int main(void) { return example_answers(put_line) == 0 ? 0 : 1; }
