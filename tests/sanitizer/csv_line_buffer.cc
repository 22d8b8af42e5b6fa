// One CSV line buffer for a whole run, in the AddressSanitizer builds only (the fuzz
// targets that read CSV; the test suite and `calibrate` of scripts/sanitize).
//
// fast-cpp-csv-parser's LineReader allocates 3 * 2^24 bytes per reader (its block size
// is a constant of csv.h), and AddressSanitizer poisons all of it on every free: 6 MB of
// shadow memory written and faulted in, about 36 ms of CPU per reader, which made the
// CSV fuzz targets run a few inputs per second and the tests that read many generated
// sets take minutes. Here operator new[] hands that one size a buffer kept for the run.
// The reader touches only the first input-size + 1 bytes (csv.h reads an input shorter
// than 2^25 bytes whole into the start of the buffer), so on delete[] the first kGuarded
// bytes are poisoned again: a line used after its reader is gone is still a sanitizer
// report (use-after-poison) for any input up to kGuarded bytes, at 1/12 of the cost.
// A second reader alive at the same time gets a buffer of its own, as without this file.
// Every other array goes to the sanitizer's malloc (the non-array and aligned forms are
// untouched): leaks, overflows and uses after free are reported as by the sanitizer's
// own allocator; of the mismatches, new[] released by free() is the one this file hides.

#include <sanitizer/asan_interface.h>

#include <atomic>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TRACTION_ASAN 1
#endif
#endif
#if !defined(TRACTION_ASAN) && !defined(__SANITIZE_ADDRESS__)
#error "csv_line_buffer.cc is for AddressSanitizer builds: without it the buffer would never be poisoned"
#endif

namespace {

constexpr std::size_t kLineBuffer = std::size_t{3} << 24;  // csv.h: new char[3 * block_len]
constexpr std::size_t kGuarded = std::size_t{4} << 20;     // above every seed and test file but the 10^6-row ones

std::atomic<char*> line_buffer{nullptr};  // written only by the thread that took it
std::atomic<bool> line_buffer_taken{false};

void* allocate(std::size_t size) {
  void* p = std::malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

// At start-up: a buffer given back must be poisoned, else this file would hide the use
// after free it is meant to keep. The operators are called by name, as `new char[]`
// would be: a new-expression here is one the compiler tries to evaluate at compile time
// (a constant initialiser), 48 MB of it, which took clang 17 s and 3.6 GB.
[[maybe_unused]] const bool checked = [] {
  char* p = static_cast<char*>(operator new[](kLineBuffer));
  p[0] = 'x';
  operator delete[](p);
  if (p != line_buffer.load() || !__asan_address_is_poisoned(p) || !__asan_address_is_poisoned(p + kGuarded - 1)) {
    std::fputs("csv_line_buffer.cc: the line buffer given back is not poisoned\n", stderr);
    std::abort();
  }
  return true;
}();

}  // namespace

void* operator new[](std::size_t size) {
  if (size != kLineBuffer || line_buffer_taken.exchange(true, std::memory_order_acquire)) return allocate(size);
  char* p = line_buffer.load(std::memory_order_relaxed);
  if (p == nullptr) {
    p = static_cast<char*>(allocate(kLineBuffer));
    line_buffer.store(p, std::memory_order_relaxed);
  } else {
    ASAN_UNPOISON_MEMORY_REGION(p, kGuarded);
    // csv.h reads buffer[data_end] before it checks the bound, so a '\n' an earlier, longer
    // input left there would end a line past the data and run the next scan off the
    // buffer. Handed out again, the buffer reads as a fresh one (zeros), all of it when the
    // last reader's input reached beyond kGuarded.
    std::memset(p, 0, p[kGuarded] != 0 ? kLineBuffer : kGuarded + 1);
  }
  return p;
}

void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return operator new[](size);
  } catch (const std::bad_alloc&) {
    return nullptr;
  }
}

void operator delete[](void* p) noexcept {
  char* const buffer = line_buffer.load(std::memory_order_relaxed);
  if (p != nullptr && p == buffer) {
    ASAN_POISON_MEMORY_REGION(buffer, kGuarded);
    line_buffer_taken.store(false, std::memory_order_release);
    return;
  }
  std::free(p);
}

void operator delete[](void* p, std::size_t) noexcept { operator delete[](p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { operator delete[](p); }
