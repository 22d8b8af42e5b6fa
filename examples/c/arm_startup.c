/* Start-up code of the C example's Cortex-M4F images, in C: enable the FPU, copy .data,
 * zero .bss, run app_main() (examples/firmware/cortex_m4.ld's memory map). */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
void app_main(void);
void Reset_Handler(void);
void Default_Handler(void);

void Reset_Handler(void) {
  volatile uint32_t* cpacr = (volatile uint32_t*)0xE000ED88u;
  uint32_t* src = &_sidata;
  uint32_t* dst;
  *cpacr = *cpacr | (0xFu << 20); /* CP10, CP11 full access before any float instruction */
  for (dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  app_main();
  for (;;) {
  }
}

void Default_Handler(void) {
  for (;;) {
  }
}

typedef void (*handler)(void);
/* The initial stack pointer, then the handlers: the reset, the NMI and the faults. */
__attribute__((section(".isr_vector"), used)) const uintptr_t vectors[16] = {
    (uintptr_t)&_estack,          (uintptr_t)Reset_Handler,   (uintptr_t)Default_Handler,
    (uintptr_t)Default_Handler,   (uintptr_t)Default_Handler, (uintptr_t)Default_Handler,
    (uintptr_t)Default_Handler,   0,                          0,
    0,                            0,                          (uintptr_t)Default_Handler,
    (uintptr_t)Default_Handler,   0,                          (uintptr_t)Default_Handler,
    (uintptr_t)Default_Handler};
