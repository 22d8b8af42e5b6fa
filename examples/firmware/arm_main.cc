// The firmware example on a bare Cortex-M4F: vector table, reset handler and main,
// no C library start-up, no I/O. It runs the same closed-loop scenario as the host
// build and leaves the result in `g_result` for a debugger. scripts/check-firmware
// builds it with arm-none-eabi-g++, checks that no heap, exception or software-double
// routine is linked, and reports code size and static RAM.

#include <cstdint>

#include "scenario.hpp"

// All the traction state of the firmware, in static storage. Both are constant-
// initialised (no static constructors run before main).
firmware::Controller g_controller;
volatile firmware::ScenarioResult g_result;

static_assert(sizeof(firmware::rt::SupervisorState<float>) <= 256, "supervisor state over budget");
static_assert(sizeof(firmware::Controller) <= 256, "traction state over budget");
// Read by scripts/check-firmware from the object file (`nm -S`) to report the state's
// size as the target compiler lays it out; unreferenced, so the linker drops it.
extern const unsigned char g_sizeof_supervisor_state[sizeof(firmware::rt::SupervisorState<float>)];
const unsigned char g_sizeof_supervisor_state[sizeof(firmware::rt::SupervisorState<float>)] = {};

// Called by Reset_Handler (C++ forbids calling main itself, and nothing here needs a C
// runtime's main).
[[noreturn]] void app_main() {
  const firmware::ScenarioResult r = firmware::run_scenario(g_controller);
  for (int i = 0; i < 3; ++i) {
    g_result.final_setpoint[i] = r.final_setpoint[i];
    g_result.final_index[i] = r.final_index[i];
  }
  g_result.boot = r.boot;
  g_result.updates = r.updates;
  for (;;) {
  }
}

// ---- start-up: what a vendor's startup file does, reduced to what this needs ----
[[noreturn]] void app_main();

extern "C" {
extern std::uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

[[noreturn]] void Reset_Handler() {
  // Enable the FPU (CP10, CP11 full access) before any float instruction runs.
  volatile std::uint32_t& cpacr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u);
  cpacr = cpacr | (0xFu << 20);
  for (std::uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (std::uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  app_main();
}

[[noreturn]] void Default_Handler() {
  for (;;) {
  }
}

using Handler = void (*)();
__attribute__((section(".isr_vector"), used)) const Handler g_vectors[16] = {
    reinterpret_cast<Handler>(&_estack),  // initial stack pointer
    Reset_Handler,   Default_Handler,  // NMI
    Default_Handler,                   // HardFault
    Default_Handler,                   // MemManage
    Default_Handler,                   // BusFault
    Default_Handler,                   // UsageFault
    nullptr, nullptr, nullptr, nullptr,
    Default_Handler,                   // SVCall
    Default_Handler,                   // DebugMonitor
    nullptr,
    Default_Handler,                   // PendSV
    Default_Handler,                   // SysTick
};
}
