#pragma once
// The compiler attributes the runtime and its firmware example use, in one place.
//
// Cost attributes: gcc and clang honour them; another compiler gets plain functions (the
// same results, the code size and speed of docs/performance.md are gcc's).
//   TRACTION_ALWAYS_INLINE  inlined even at -Os, where gcc would call a small function
//                           from the hot loops of the look-up and the set-point search;
//   TRACTION_NOINLINE       kept out of line: a function the firmware's cost tools
//                           measure by its symbol.
//   TRACTION_PRINTF(f, a)   argument f is a printf format for the arguments from a on
//                           (a diagnostic only).
//
// Meaning attributes, for the bare-metal start-up code (examples/firmware/startup.cc,
// built with arm-none-eabi-g++ only): without them the image would be wrong, not slower,
// so they have no empty fallback and code using them does not compile elsewhere.
//   TRACTION_MAY_ALIAS      a type whose accesses may alias any object (the word-wise
//                           memcpy and memset);
//   TRACTION_NO_LOOP_CALLS  gcc turns no loop of the function into a call of memcpy or
//                           memset (for memcpy and memset themselves, which would call
//                           themselves);
//   TRACTION_KEPT_IN(name)  the object is placed in the linker section name and kept
//                           though nothing refers to it (the vector table).

#if defined(__GNUC__)
#define TRACTION_ALWAYS_INLINE [[gnu::always_inline]]
#define TRACTION_NOINLINE [[gnu::noinline]]
#define TRACTION_PRINTF(f, a) [[gnu::format(printf, f, a)]]
#define TRACTION_MAY_ALIAS [[gnu::may_alias]]
#define TRACTION_KEPT_IN(name) [[gnu::section(name), gnu::used]]
#else
#define TRACTION_ALWAYS_INLINE
#define TRACTION_NOINLINE
#define TRACTION_PRINTF(f, a)
#endif
#if defined(__GNUC__) && !defined(__clang__)
#define TRACTION_NO_LOOP_CALLS [[gnu::optimize("no-tree-loop-distribute-patterns")]]
#endif
