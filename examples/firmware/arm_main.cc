// The firmware example on a bare Cortex-M4F (start-up code in startup.cc): it runs the
// same closed-loop scenario as the host build and reports the result over semihosting,
// one line per item, numbers and the bits of floats in hex (one formatter: less code):
//   boot STATUS
//   soil I SETPOINT INDEX                     (I = 0, 1, 2: the end of each soil)
//   counts UPDATES FAILED REJECTED STEPS
//   decisions DIGEST                          (FNV-1a of every step's phase, event, status)
//   record STEP EVENT STATUS SETPOINT INDEX   (every update attempt)
//   end
// (statuses and events as their enum values), then exits 0, or 1 if the boot failed.
// Under qemu (scripts/run-firmware-qemu) the host's traction_firmware_check compares it
// with the host's float build; scripts/check-firmware checks the image's symbols, size
// and stack.

#include <cstdint>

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

namespace {
std::uint32_t u(firmware::rt::Status s) { return static_cast<std::uint32_t>(s); }
}  // namespace

// Called by Reset_Handler (C++ forbids calling main itself).
[[noreturn]] void app_main() {
  namespace sh = firmware::semihosting;
  static firmware::ScenarioResult r;  // static: keeps the 400-byte result off the stack
  r = firmware::run_scenario(g_controller);
  sh::Line line;
  line.text("boot").hex(u(r.boot)).send();
  for (std::uint32_t i = 0; i < 3; ++i)
    line.text("soil").hex(i).bits(r.final_setpoint[i]).bits(r.final_index[i]).send();
  line.text("counts").hex(r.updates).hex(r.failed_updates).hex(r.rejected_steps).hex(r.steps).send();
  line.text("decisions").hex(r.decisions).send();
  for (int i = 0; i < r.records; ++i) {
    const firmware::UpdateRecord& x = r.record[i];
    line.text("record").hex(x.step).hex(static_cast<std::uint32_t>(x.event)).hex(u(x.status))
        .bits(x.setpoint).bits(x.index).send();
  }
  line.text("end").send();
  sh::exit(r.boot == firmware::rt::Status::kOk ? 0 : 1);
}
