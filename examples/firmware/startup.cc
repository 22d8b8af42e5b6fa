// Start-up code of the bare Cortex-M4F images (the firmware example and the target test
// images): what a vendor's startup file does, reduced to what they need. The FPU is
// enabled, .data copied, .bss zeroed, then app_main() of the image runs; there is no C
// library start-up and no static constructor.

#include <cstddef>
#include <cstdint>

#include <traction/runtime/attributes.hpp>

[[noreturn]] void app_main();

extern "C" {
extern std::uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

void* memcpy(void* dst, const void* src, std::size_t n);
void* memset(void* dst, int value, std::size_t n);
// .data from its load address in flash, .bss zeroed (word-aligned by the linker script).
inline void copy_and_clear() {
  memcpy(&_sdata, &_sidata, static_cast<std::size_t>(&_edata - &_sdata) * 4u);
  memset(&_sbss, 0, static_cast<std::size_t>(&_ebss - &_sbss) * 4u);
}

[[noreturn]] void Reset_Handler() {
  // Enable the FPU (CP10, CP11 full access) before any float instruction runs.
  volatile std::uint32_t& cpacr = *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u);
  cpacr = cpacr | (0xFu << 20);
  copy_and_clear();
  app_main();
}

// The images' memcpy and memset, which gcc calls for struct copies and zeroing (and for
// the loops above): words where the pointers and the size allow, else bytes. newlib's
// are unrolled for speed, 470 B of code; the copies here are a few hundred bytes at
// boot and a result or two per look-up. Loop distribution is off in them, or gcc would
// turn their loops back into calls of themselves.
using Word TRACTION_MAY_ALIAS = std::uint32_t;
TRACTION_NO_LOOP_CALLS void* memcpy(void* dst, const void* src, std::size_t n) {
  if (((reinterpret_cast<std::uintptr_t>(dst) | reinterpret_cast<std::uintptr_t>(src) | n) & 3u) == 0u) {
    for (std::size_t i = 0; i < n / 4u; ++i) static_cast<Word*>(dst)[i] = static_cast<const Word*>(src)[i];
  } else {
    for (std::size_t i = 0; i < n; ++i) static_cast<unsigned char*>(dst)[i] = static_cast<const unsigned char*>(src)[i];
  }
  return dst;
}
TRACTION_NO_LOOP_CALLS void* memset(void* dst, int value, std::size_t n) {
  const auto byte = static_cast<unsigned char>(value);
  if (((reinterpret_cast<std::uintptr_t>(dst) | n) & 3u) == 0u) {
    const Word word = byte * 0x01010101u;
    for (std::size_t i = 0; i < n / 4u; ++i) static_cast<Word*>(dst)[i] = word;
  } else {
    for (std::size_t i = 0; i < n; ++i) static_cast<unsigned char*>(dst)[i] = byte;
  }
  return dst;
}

[[noreturn]] void Default_Handler() {
  for (;;) {
  }
}

using Handler = void (*)();
TRACTION_KEPT_IN(".isr_vector") const Handler g_vectors[16] = {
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
