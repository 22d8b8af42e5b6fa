#pragma once
// ARM semihosting for the firmware images that run under an emulator or a debug probe:
// text out (SYS_WRITE0) and an exit status (SYS_EXIT_EXTENDED), each a `bkpt 0xAB`
// trap that the host side (qemu's -semihosting-config enable=on,target=native)
// services. Without a debugger or emulator attached, `bkpt` escalates to a HardFault,
// so only the test images and the example's report use it, never the control task.
//
// Output is line based: a Line collects text and numbers in a fixed buffer (no heap, no
// printf, whose newlib version alone is several KB) and sends it with its newline.
// Floats go out as the hex of their bits, so that the host reads them back exactly.

#include <cstdint>
#include <cstring>

namespace firmware::semihosting {

inline constexpr int kSysWrite0 = 0x04;
inline constexpr int kSysExitExtended = 0x20;
inline constexpr std::uint32_t kApplicationExit = 0x20026;  // ADP_Stopped_ApplicationExit

inline std::uint32_t call(std::uint32_t op, const void* arg) noexcept {
  register std::uint32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

inline void write(const char* text) noexcept { call(kSysWrite0, text); }

// Ends the emulation; qemu exits with `code`.
[[noreturn]] inline void exit(int code) noexcept {
  const std::uint32_t block[2] = {kApplicationExit, static_cast<std::uint32_t>(code)};
  call(kSysExitExtended, block);
  for (;;) {
  }
}

class Line {
 public:
  Line& text(const char* s) noexcept {
    while (*s != '\0' && used_ < kCapacity) buf_[used_++] = *s++;
    return *this;
  }
  Line& hex(std::uint32_t v) noexcept {
    char digits[9];
    for (int i = 0; i < 8; ++i) digits[i] = "0123456789abcdef"[(v >> (28 - 4 * i)) & 0xFu];
    digits[8] = '\0';
    return space().text(digits);
  }
  Line& bits(float f) noexcept {
    std::uint32_t b = 0;
    std::memcpy(&b, &f, sizeof b);
    return hex(b);
  }
  Line& dec(std::uint32_t v) noexcept {
    char digits[11];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    space();
    while (n > 0 && used_ < kCapacity) buf_[used_++] = digits[--n];
    return *this;
  }
  void send() noexcept {
    buf_[used_] = '\n';
    buf_[used_ + 1] = '\0';
    write(buf_);
    used_ = 0;
  }

 private:
  Line& space() noexcept { return used_ > 0 ? text(" ") : *this; }
  static constexpr int kCapacity = 158;
  char buf_[kCapacity + 2];
  int used_ = 0;
};

}  // namespace firmware::semihosting
