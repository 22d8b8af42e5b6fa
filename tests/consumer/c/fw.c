/* A C firmware on the C interface with its own table: builds the family, looks the
 * operating point up and computes its set-point; prints the table's input hash (so the
 * test can tell which CSV made it) and exits 0 when every step succeeded. */
#include <stdio.h>

#include <traction/c/traction.h>
#include <traction_params.h>

int main(void) {
  static traction_family family;
  traction_lookup_result look;
  traction_setpoint_result sp;
  if (traction_family_init(&family, traction_generated_table()) != TRACTION_OK) return 1;
  look = traction_lookup(&family, 0.12f, 0.45f, 0.05f);
  if (look.status != TRACTION_OK) return 2;
  sp = traction_setpoint(&family, &look.params, 0.05f, 0.04f, 0.25f);
  if (sp.status != TRACTION_OK) return 3;
  printf("input_sha256 %s\nindex %.9g\nsetpoint %.9g\n", traction_generated_table()->input_sha256, (double)look.index,
         (double)sp.setpoint);
  return 0;
}
