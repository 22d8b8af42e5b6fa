// The firmware example on a bare Cortex-M4F (start-up code in startup.cc): it runs the
// same closed-loop scenario as the host build and reports its result (ScenarioResult,
// scenario.hpp) over semihosting as it lies in memory, in 32-bit words, 15 to a line:
//   result OFFSET WORD ...                    (OFFSET: the first word's index)
//   end
// all in hex, then exits 0, or 1 if the boot failed. Under qemu (scripts/run-firmware-qemu)
// the host's traction_firmware_check reads the words back into its own ScenarioResult
// (the same layout: both little-endian, natural alignment; it checks the size) and
// compares them with the host's float build; scripts/check-firmware checks the image's
// symbols, size and stack.

#include <cstdint>
#include <cstring>

#include "scenario.hpp"
#include "semihosting.hpp"

// All the traction state of the firmware, in static storage, constant-initialised (no
// static constructors run before main).
firmware::Controller g_controller;

static_assert(sizeof(firmware::rt::SupervisorState<float>) <= 256, "supervisor state over budget");
static_assert(sizeof(firmware::Controller) <= 256, "traction state over budget");
// Read by scripts/check-firmware from the object file (`nm -S`) to report the state's
// size as the target compiler lays it out; unreferenced, so the linker drops it.
extern const unsigned char g_sizeof_supervisor_state[sizeof(firmware::rt::SupervisorState<float>)];
const unsigned char g_sizeof_supervisor_state[sizeof(firmware::rt::SupervisorState<float>)] = {};

// Called by Reset_Handler (C++ forbids calling main itself).
[[noreturn]] void app_main() {
  namespace sh = firmware::semihosting;
  static firmware::ScenarioResult r;  // static: keeps the 300-byte result off the stack
  r = firmware::run_scenario(g_controller);
  constexpr std::uint32_t kWords = sizeof r / 4, kPerLine = 15;
  static_assert(sizeof r % 4 == 0, "the result is sent in whole words");
  sh::Line line;
  for (std::uint32_t i = 0; i < kWords; i += kPerLine) {
    line.text("result").hex(i);
    for (std::uint32_t j = i; j < kWords && j < i + kPerLine; ++j) {
      std::uint32_t word = 0;
      std::memcpy(&word, reinterpret_cast<const unsigned char*>(&r) + 4 * j, sizeof word);
      line.hex(word);
    }
    line.send();
  }
  line.text("end").send();
  sh::exit(r.boot == firmware::rt::Status::kOk ? 0 : 1);
}
