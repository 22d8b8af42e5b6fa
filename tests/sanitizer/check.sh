#!/usr/bin/env bash
# csv_line_buffer.cc keeps the sanitizer's report of a line used after its reader, and
# shares its buffer only between readers that do not overlap:
#   check.sh SOURCE_DIR WORKDIR
set -u
src=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
clang++ -std=c++17 -O0 -fsanitize=address "$src/tests/sanitizer/line_reader_use.cc" \
  "$src/tests/sanitizer/csv_line_buffer.cc" -o line_reader_use -lpthread || exit 1
out=$(./line_reader_use reuse 2>&1)
[ "$out" = reused ] || { echo "FAIL: two readers in turn do not share the buffer: $out"; exit 1; }
out=$(./line_reader_use nested 2>&1)
[ "$out" = apart ] || { echo "FAIL: two readers alive at once: $out"; exit 1; }
out=$(./line_reader_use stale 2>&1)
[ "$out" = fresh ] || { echo "FAIL: a reader after a longer input sees its bytes: $out"; exit 1; }
if ASAN_OPTIONS=detect_leaks=0 ./line_reader_use dangling >dangling.log 2>&1; then
  echo "FAIL: a line read after its reader was gone was not reported"; cat dangling.log; exit 1
fi
grep -q "AddressSanitizer: use-after-poison" dangling.log || { echo "FAIL: no use-after-poison report"; cat dangling.log; exit 1; }
echo "ok: one line buffer for readers in turn, as fresh, two for readers at once, a dangling line reported"
