#!/usr/bin/env bash
# scripts/fuzz must fail when a target crashes and pass when none does:
#   check.sh SOURCE_DIR WORKDIR
set -u
src=$1 work=$2
rm -rf "$work" && mkdir -p "$work/seeds" && cd "$work" || exit 1
clang++ -g -fsanitize=fuzzer,address "$src/tests/fuzz_script/crash_on_purpose.cc" -o crasher || exit 1
cp -r "$src/scripts" . && mkdir -p fuzz  # scripts/fuzz works from its checkout's root
printf "traction: crash on purpose" >seeds/crash
if scripts/fuzz --binary "$PWD/crasher" 5 "$PWD/seeds" >crash.log 2>&1; then
  echo "FAIL: scripts/fuzz passed a target that crashes"; cat crash.log; exit 1
fi
grep -q "fuzz: crasher failed" crash.log || { echo "FAIL: no failure message"; cat crash.log; exit 1; }
printf fine >seeds/crash
rm -rf build-fuzz
scripts/fuzz --binary "$PWD/crasher" 2 "$PWD/seeds" >pass.log 2>&1 || { echo "FAIL: a clean target failed"; cat pass.log; exit 1; }
echo "ok: scripts/fuzz fails on a crashing target and passes a clean one"
