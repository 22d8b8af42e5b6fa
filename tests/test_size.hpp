#pragma once
// The size of the heavy tests' loops (replicates, corpus entries, random inputs). The
// normal run uses the full size. With TRACTION_TEST_SIZE=small in the environment (set
// by scripts/sanitize) they run the same code on fewer items: the sanitizers check
// code paths, which a few items reach, and the figures that need the full size (the
// spread of many refits against the standard errors they report) are asserted by the
// normal run only; a test says which of its checks it keeps at the small size.

#include <cstdlib>
#include <cstring>

namespace traction::test {

inline bool small_size() {
  const char* v = std::getenv("TRACTION_TEST_SIZE");
  return v != nullptr && std::strcmp(v, "small") == 0;
}

// `full` in the normal run, `small` with TRACTION_TEST_SIZE=small.
inline int test_size(int full, int small) { return small_size() ? small : full; }

}  // namespace traction::test
