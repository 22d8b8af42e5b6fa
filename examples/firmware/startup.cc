// Start-up code of the bare Cortex-M4F images (the firmware example and the target test
// images): what a vendor's startup file does, reduced to what they need. The FPU is
// enabled, .data copied, .bss zeroed, then app_main() of the image runs; there is no C
// library start-up and no static constructor.

#include <cstdint>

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
