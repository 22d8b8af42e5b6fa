// A known answer for scripts/firmware-stack, checked by scripts/check-firmware: the
// worst case of probe_chain is its frame plus probe_leaf's, and the analysis must refuse
// a recursion and an indirect call rather than return a number.

#include <traction/runtime/attributes.hpp>

extern "C" {
TRACTION_NOINLINE int probe_leaf(int x) {
  volatile char buf[64];
  buf[0] = static_cast<char>(x);
  return buf[0];
}
TRACTION_NOINLINE int probe_chain(int x) {
  volatile char buf[100];
  buf[0] = static_cast<char>(x);
  return probe_leaf(buf[0]) + 1;
}
TRACTION_NOINLINE int probe_recursion(volatile int n) {
  volatile char buf[8];
  buf[0] = static_cast<char>(n);
  return n <= 0 ? 0 : probe_recursion(n - 1) + buf[0];
}
int (*volatile probe_target)(int) = probe_leaf;
TRACTION_NOINLINE int probe_indirect(int x) { return probe_target(x) + 1; }
[[noreturn]] void probe_main() {
  volatile int sink = probe_chain(1) + probe_recursion(3) + probe_indirect(2);
  (void)sink;
  for (;;) {
  }
}
}
