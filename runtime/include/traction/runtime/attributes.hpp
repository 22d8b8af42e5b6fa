#pragma once
// The compiler attributes the runtime and its firmware example use, in one place. gcc
// and clang honour them; another compiler gets plain functions (the same results, the
// code size and speed of docs/performance.md are gcc's).
//   TRACTION_ALWAYS_INLINE  inlined even at -Os, where gcc would call a small function
//                           from the hot loops of the look-up and the set-point search;
//   TRACTION_NOINLINE       kept out of line: a function the firmware's cost tools
//                           measure by its symbol.

#if defined(__GNUC__)
#define TRACTION_ALWAYS_INLINE [[gnu::always_inline]]
#define TRACTION_NOINLINE [[gnu::noinline]]
#else
#define TRACTION_ALWAYS_INLINE
#define TRACTION_NOINLINE
#endif
