// A libFuzzer target that crashes on one input, "traction: crash on purpose" (the seed of
// the test), and on nothing a short run can find: it compares a hash, which coverage
// guidance cannot invert. The proof that scripts/fuzz fails when a target crashes
// (tests/fuzz_script.tests.cmake).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

namespace {
constexpr std::uint64_t fnv1a(const char* s, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(s[i])) * 1099511628211ull;
  return h;
}
constexpr char kCrash[] = "traction: crash on purpose";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (fnv1a(reinterpret_cast<const char*>(data), size) == fnv1a(kCrash, sizeof kCrash - 1)) std::abort();
  return 0;
}
