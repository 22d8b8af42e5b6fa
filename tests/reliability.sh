#!/usr/bin/env bash
# What a hostile or careless user can do to `calibrate`, through the real executable:
#   tests/reliability.sh CALIBRATE SOURCE_DIR WORKDIR CASE
# Each case is one CTest (reliability.CASE, tests/reliability.tests.cmake). Every run is
# under `timeout`, so a hang fails the case instead of the suite.
set -u
exe=$1 src=$2 work=$3 case=$4
soils=$src/data/soils.csv
field=$src/tests/data/field
short=$src/tests/data/sim/short.json
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

fail() { echo "FAIL ($case): $*" >&2; exit 1; }

# run EXPECT CMD...: runs the tool (at most 30 s); EXPECT is ok or refused. A refused
# run must exit with an error (1 bad input, 2 a bad option) and a message, never
# hang (124), crash or die of a signal.
run() {
  local expect=$1
  shift
  timeout 30 "$exe" "$@" >out.txt 2>err.txt
  rc=$?
  if [[ $expect == ok && $rc -ne 0 ]]; then fail "exit $rc for: $* : $(cat err.txt)"; fi
  if [[ $expect == refused && $rc -ne 1 && $rc -ne 2 ]]; then fail "exit $rc (expected 1 or 2) for: $* : $(cat err.txt)"; fi
  if [[ $expect == refused && ! -s err.txt ]]; then fail "no message for: $*"; fi
  return 0
}
stderr_has() { grep -qE -- "$1" err.txt || fail "stderr does not match '$1': $(cat err.txt)"; }
same() { cmp -s "$1" "$2" || fail "$1 was changed"; }
absent() { for f in "$@"; do [[ ! -e $f && ! -L $f ]] || fail "$f was written"; done; }
no_temporaries() {
  local left
  left=$(find "${1:-.}" -name '*.traction-tmp.*')
  [[ -z $left ]] || fail "temporary files left: $left"
}
png() { [[ $(head -c 4 "$1" | od -An -c | tr -d ' ') == '211PNG' ]] || fail "$1 is not a PNG"; }

case $case in

planted_links_are_never_followed)
  # The temporary names of older versions, planted as links to a file the user owns.
  mkdir plots && echo v1 >v1 && cp v1 v1.orig
  for n in fits.png.tmp fits.png.log family.png.tmp parameters.png.tmp; do ln -s ../v1 "plots/$n"; done
  run ok --curves "$soils" --out h.hpp --plots plots --quiet
  same v1 v1.orig
  [[ -f plots/fits.png && ! -L plots/fits.png ]] || fail "fits.png is not a regular file"
  png plots/fits.png
  no_temporaries
  ;;

stale_temporaries_of_killed_runs_are_removed)
  # A run killed with -9 leaves .NAME.traction-tmp.PID.*; the next run removes those of
  # dead processes and leaves those of live ones (a concurrent run) alone.
  sh -c 'exit 0' & dead=$!
  wait $dead
  mkdir out
  # The run itself (no timeout in between, whose death would leave it running), killed
  # once its first output is staged: the transaction is open, nothing is committed.
  "$exe" simulate --scenario "$short" --out-dir out --quiet &
  victim=$!
  for _ in $(seq 3000); do
    compgen -G "out/.*.traction-tmp.$victim.*" >/dev/null && break
    kill -0 $victim 2>/dev/null || break
    sleep 0.01
  done
  kill -9 $victim 2>/dev/null || fail "the run ended before it was killed"
  wait $victim
  rc=$?
  [[ $rc -eq 137 ]] || fail "the killed run exited $rc, not by SIGKILL (137)"
  compgen -G "out/.*.traction-tmp.$victim.*" >/dev/null || fail "the killed run left no temporary file"
  absent out/summary.json out/trace.csv
  touch "out/.trace.csv.traction-tmp.$dead.AAAAAAAA" "out/.summary.json.traction-tmp.$$.BBBBBBBB"
  run ok simulate --scenario "$short" --out-dir out --quiet
  left=$(find out -name '*.traction-tmp.*')
  [[ $left == "out/.summary.json.traction-tmp.$$.BBBBBBBB" ]] || fail "left after the second run: $left"
  ;;

output_that_is_an_input_is_refused)
  cp "$soils" my.csv && cp my.csv orig.csv
  run refused --curves my.csv --out my.csv
  stderr_has "my.csv: is also an input"
  run refused --curves my.csv --out h.hpp --report my.csv
  ln -s my.csv link.hpp
  run refused --curves my.csv --out link.hpp
  ln my.csv hard.hpp
  run refused --curves my.csv --out hard.hpp
  mkdir pl && cp my.csv pl/fits.csv
  run refused --curves pl/fits.csv --out h.hpp --plots pl
  same pl/fits.csv orig.csv
  same my.csv orig.csv
  absent h.hpp pl/fits.png
  cp "$field/points.csv" d.csv && cp d.csv d.orig
  run refused field --data d.csv --report d.csv
  same d.csv d.orig
  mkdir o && cp "$short" o/summary.json && cp "$short" scenario.orig
  run refused simulate --scenario o/summary.json --out-dir o
  same o/summary.json scenario.orig
  absent o/trace.csv
  no_temporaries
  ;;

special_outputs_are_never_replaced)
  # As root a faulty tool could replace the machine's /dev/null, so root tests on a null
  # device of its own; anyone else cannot replace /dev/null and tests on it.
  null=/dev/null
  if [[ $(id -u) -eq 0 ]] && mknod null c 1 3 2>/dev/null; then null=$PWD/null; fi
  run ok --curves "$soils" --out "$null" --quiet
  [[ -c $null ]] || fail "$null is no longer a device"
  mkfifo fifo
  run refused --curves "$soils" --out fifo --quiet
  stderr_has "fifo: is a FIFO"
  [[ -p fifo ]] || fail "the FIFO was replaced"
  mkdir dir
  run refused --curves "$soils" --out dir --quiet
  stderr_has "dir: is a directory"
  echo keep >ro.hpp && chmod 444 ro.hpp
  run refused --curves "$soils" --out ro.hpp --quiet
  stderr_has "ro.hpp: is read-only"
  [[ $(cat ro.hpp) == keep && $(stat -c %a ro.hpp) == 444 ]] || fail "the read-only file was replaced"
  no_temporaries
  ;;

symlinked_output_is_written_through)
  mkdir real && echo old >real/h.hpp && chmod 640 real/h.hpp && ln -s real/h.hpp h.hpp
  run ok --curves "$soils" --out h.hpp --quiet
  [[ -L h.hpp ]] || fail "the link was replaced"
  grep -q "kFamily\|traction" real/h.hpp || fail "the link's target was not written"
  [[ $(stat -c %a real/h.hpp) == 640 ]] || fail "the replaced file lost its permissions"
  no_temporaries
  ;;

failed_run_writes_nothing)
  run refused --curves "$soils" --out missing_dir/h.hpp --report r.json --plots p
  stderr_has "missing_dir/h.hpp: directory missing_dir does not exist"
  absent r.json p
  # field: the curve to append is refused after the fit; the report and figures of the
  # run are not written either.
  echo 'curve,slip,kappa_prime' >cur.csv && cp cur.csv cur.orig
  run refused field --data "$field/points.csv" --report fr.json --plots fp --append-to-curves cur.csv --label 'a,b'
  stderr_has "has a comma"
  absent fr.json fp
  same cur.csv cur.orig
  no_temporaries
  ;;

refused_calibration_writes_diagnostics_never_the_header)
  # Only the diagnostics group of the transaction is committed: the report says why, the
  # existing header is left as it was.
  echo keep >h.hpp
  run refused --curves "$src/tests/data/curves/same_kappa_at_s1.csv" --out h.hpp --report r.json --plots p
  stderr_has "same_kappa_at_s1.csv: curves 'a' \\(line 2\\) and 'b' \\(line 12\\)"
  [[ $(cat h.hpp) == keep ]] || fail "the header was replaced by a refused run"
  grep -q '"ok": false' r.json || fail "the report of the refused run does not say ok: false"
  png p/fits.png
  no_temporaries
  ;;

runs_sharing_a_plots_directory_both_succeed)
  timeout 60 "$exe" --curves "$soils" --out a.hpp --plots shared --quiet 2>a.err & a=$!
  timeout 60 "$exe" --curves "$soils" --out b.hpp --plots shared --quiet 2>b.err & b=$!
  wait $a || fail "first run: $(cat a.err)"
  wait $b || fail "second run: $(cat b.err)"
  png shared/fits.png
  no_temporaries
  ;;

hostile_names_reach_gnuplot_as_plain_strings)
  # A generated corpus: every character gnuplot or a shell treats specially, alone and
  # doubled, in the data file's name (a figure title) and in the --plots directory.
  tokens=("'" "''" "''''" '"`touch pwned`$(touch pwned)' '@x\%s' $'a\nb EOD' $'-x \u00e9\u202e')
  i=0
  for t in "${tokens[@]}"; do
    name="n${i}${t}z"
    i=$((i + 1))
    mkdir -p "w/$name"
    cp "$field/points.csv" "w/$name/$name.csv"
    run ok field --data "w/$name/$name.csv" --plots "w/$name/p$name" --quiet
    grep -q PNG err.txt && fail "PNG bytes in the message for $name"
    got=$(cd "w/$name/p$name" && ls | tr '\n' ' ')
    [[ $got == "field_efficiency.gp field_efficiency.png field_fit.gp field_fit.png " ]] ||
      fail "plots of '$name': $got"
    png "w/$name/p$name/field_fit.png"
    [[ $(find w -newer "$field/points.csv" -type f -printf x | wc -c) -eq $((5 * i)) ]] || fail "a file outside the plots for '$name'"
  done
  absent pwned w/pwned
  # The kept scripts still render (they name their image without a path).
  (cd "w/n1''z/pn1''z" && rm field_fit.png && gnuplot field_fit.gp) || fail "the kept script does not run"
  png "w/n1''z/pn1''z/field_fit.png"
  no_temporaries
  ;;

inputs_are_read_with_limits)
  mkfifo fifo
  truncate -s 2G sparse.csv
  for bad in /dev/zero /dev/urandom fifo sparse.csv; do
    run refused --curves "$bad" --out h.hpp
    stderr_has "$bad: (is not a regular file|is larger than the input limit)"
    # Field data are streamed (no size limit short of 16 GiB): 2 GB of zeros is one
    # line longer than the parser's 16 MiB, refused at once.
    run refused field --data "$bad"
    stderr_has "$bad(:1)?: (is not a regular file|a line is longer than 16 MiB|a NUL byte at column 1)"
    run refused field --data "$field/log.csv" --vehicle "$bad"
    stderr_has "$bad: (is not a regular file|is larger than the input limit)"
    run refused simulate --scenario "$bad" --out-dir o
    stderr_has "$bad: (is not a regular file|is larger than the input limit)"
  done
  absent h.hpp o
  ;;

labels_are_refused_unless_plain)
  rows() { grep -v '^#' "$soils" | tail -n +2; }
  printf 'curve,slip,kappa_prime\n' >bad_utf8.csv
  rows | sed $'s/^Bn=7,/Bn\xff7,/' >>bad_utf8.csv
  run refused --curves bad_utf8.csv --out h.hpp
  stderr_has "bad_utf8.csv:[0-9]+: curve label is not valid UTF-8"
  printf 'curve,slip,kappa_prime\n' >bidi.csv
  rows | sed $'s/^Bn=7,/Bn\u202e7,/' >>bidi.csv
  run refused --curves bidi.csv --out h.hpp
  stderr_has "bidi.csv:[0-9]+: curve label has the invisible or bidirectional control character U\\+202E"
  absent h.hpp
  # Appending to a curves file: each label the reader would misread is refused and the
  # file is kept; a plain one is appended and reads back.
  cp "$soils" cur.csv && cp cur.csv cur.orig
  first=$(rows | head -1 | cut -d, -f1)
  for label in 'a,b' '#x' " $first" "$first" '=cmd' '+1' '@x' 'a"b' $'a\u202eb' $'a\xffb'; do
    run refused field --data "$field/points.csv" --append-to-curves cur.csv --label "$label"
    same cur.csv cur.orig
  done
  run ok field --data "$field/points.csv" --append-to-curves cur.csv --label field_1 --quiet
  [[ $(grep -c '^field_1,' cur.csv) -gt 8 ]] || fail "the curve was not appended"
  head -c "$(stat -c %s cur.orig)" cur.csv | cmp -s - cur.orig || fail "the curves before it were changed"
  no_temporaries
  ;;

numbers_and_options_that_would_mislead_are_refused)
  run refused field --data "$field/points.csv" --rho-i nan
  stderr_has "--rho-i: nan is not a number in"
  run refused field --data "$field/points.csv" --loss-scale nan
  run refused setpoint --slip '' --kappa 0.3 --rho-e 0.05 --rho-i 0.04
  stderr_has "--slip: '' is not a number"
  run ok setpoint --slip 12 --kappa 0.3 --rho-e 0.05 --rho-i 0.04
  stderr_has "slip 12 is above 1; slip is a fraction \\(12 % is 0.12\\)"
  timeout 30 "$exe" reference --bn 1e-308 >ref.csv 2>err.txt && fail "reference --bn 1e-308 printed a file"
  stderr_has "give curves the reader refuses"
  timeout 30 "$exe" reference --bn 7,7 >ref.csv 2>err.txt && fail "reference --bn 7,7 printed a file"
  stderr_has "mobility number 7 is given twice"
  sigmas=$(seq -s, 0.01 0.01 0.9)
  run refused setpoint-plots --plots maps --map-sigma "$sigmas"
  stderr_has "at most 8 maps fit in one figure, got 90"
  absent maps
  ;;

field_weights_and_sampling_that_would_mislead_are_refused)
  # Constant tiny weights are the unweighted fit; one huge weight is refused.
  run ok field --data "$field/points.csv" --report plain.json --quiet
  awk -F, 'BEGIN{OFS=","} /^#/ {next} !h {print "slip,kappa,weight"; h=1; next} {print $1, $2, "4e-320"}' \
    "$field/points.csv" >tiny.csv
  run ok field --data tiny.csv --report tiny.json --quiet
  rho() { python3 -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["rho_e"], 9))' "$1"; }
  [[ $(rho tiny.json) == $(rho plain.json) ]] || fail "constant weights changed rho_e: $(rho tiny.json) vs $(rho plain.json)"
  awk -F, 'BEGIN{OFS=","} /^#/ {next} !h {print "slip,kappa,weight"; h=1; next} {print $1, $2, (NR == 10 ? "1e308" : "1")}' \
    "$field/points.csv" >huge.csv
  run refused field --data huge.csv --report huge.json
  stderr_has "huge.csv: weights range from 1 to 1e\\+308"
  absent huge.json
  # A log sampled at 1 ms and 19 ms alternately is not a 19 ms log.
  awk -F, 'BEGIN{OFS=","} /^#/ {print; next} !h {print; h=1; next} {k++; $1=sprintf("%.4f", int(k/2)*0.02 + (k%2)*0.001); print}' \
    "$field/log.csv" >uneven.csv
  run refused field --data uneven.csv --vehicle "$field/vehicle.json" --report uneven.json
  stderr_has "uneven.csv:[0-9]+: the log is sampled unevenly: [0-9]+ of [0-9]+ intervals differ from the median 0.019 s"
  absent uneven.json
  ;;

field_fits_that_would_mislead_are_refused)
  # curve(RHO_E, A0_SCALE): noiseless points of a two-exponential soil.
  curve() {
    awk -v rho="$1" -v k="$2" 'BEGIN { print "slip,kappa"; for (j = 0; j < 60; ++j) { s = 0.01 + 0.49 * j / 59;
      printf "%.17g,%.17g\n", s, k * (0.4 * (1 - exp(-14 * s)) + 0.2 * (1 - exp(-3 * s))) - rho } }'
  }
  # A robust loss on clean data finds the clean curve (it once reported every
  # parameter 0 and rho_e = -2.4e7 as converged).
  curve 0.08 1 >clean.csv
  for loss in cauchy huber; do
    run ok field --data clean.csv --loss $loss
    awk '$1 == "rho_e" { d = $3 - 0.08; if (d < 0) d = -d; ok = d < 1e-6 } END { exit !ok }' out.txt ||
      fail "--loss $loss on clean data: $(grep rho_e out.txt)"
  done
  # An optimum that is no traction curve is refused, and nothing is written.
  curve 0.8 1 >resistance.csv
  run refused field --data resistance.csv --report r.json --plots p
  stderr_has "rho_e = 0\.8[0-9]* is not a rolling resistance ratio"
  curve 0.35 3 >pull.csv
  run refused field --data pull.csv --report r.json --plots p
  stderr_has "is not a traction ratio"
  absent r.json p
  # Slips 1e-15 apart are one abscissa: four slips cannot identify five parameters.
  printf 'slip,kappa\n' >close.csv
  for s in 0.1 0.2 0.3 0.4; do
    for e in 0 1e-15 -1e-15; do awk -v s=$s -v e=$e 'BEGIN { printf "%.17g,%.6f\n", s + e, s / 2 }' >>close.csv; done
  done
  run refused field --data close.csv
  stderr_has "fewer than 5 distinct slips"
  ;;

scenario_work_is_bounded)
  echo '{"duration": 3600, "trace_interval": 1e-9}' >trace.json
  run refused simulate --scenario trace.json --out-dir o
  stderr_has "trace.json: key 'trace_interval' = 1e-09 gives 3.6e\\+06 trace rows; at most 4e\\+05"
  echo '{"duration": 3600, "time_step": 1e-5}' >steps.json
  run refused simulate --scenario steps.json --out-dir o
  stderr_has "steps.json: key 'duration'.* steps; at most 4e\\+06"
  python3 -c 'import json; print(json.dumps({"soil_schedule": [{"time": 0, "soil": "I"}] + [{"time": i * 0.001, "soil": "II"} for i in range(1, 10001)]}))' >schedule.json
  run refused simulate --scenario schedule.json --out-dir o
  stderr_has "schedule.json: key 'soil_schedule' has 10001 entries; at most 1000"
  absent o
  ;;

links_of_other_users_are_not_followed)
  # As fs.protected_symlinks: in a sticky world-writable directory a link is followed
  # only when it is the runner's or the directory owner's.
  [[ $(id -u) -eq 0 ]] || { echo "skipped: needs root (to act as root and as nobody)"; echo "ok: $case"; exit 0; }
  mkdir -p secret shared && chmod 700 secret && chmod 1777 shared && echo important >secret/important.conf
  cp secret/important.conf important.orig
  as_nobody() { setpriv --reuid=nobody --regid=nogroup --clear-groups -- "$@"; }
  as_nobody ln -s "$PWD/secret/important.conf" shared/h.hpp || fail "nobody cannot make a link"
  run refused --curves "$soils" --out shared/h.hpp --quiet
  stderr_has "is a symbolic link of another user \\(uid [0-9]+\\) in the sticky world-writable directory"
  same secret/important.conf important.orig
  as_nobody ln -s "$PWD/secret" shared/sim
  run refused simulate --scenario "$short" --out-dir shared/sim --quiet
  stderr_has "shared/sim: is a symbolic link of another user"
  [[ $(ls secret) == important.conf ]] || fail "simulate wrote into the linked directory: $(ls secret)"
  run refused --curves "$soils" --out shared/sim/h.hpp --quiet
  absent secret/h.hpp
  # The runner's own link in the same directory is followed, as is anyone's link in a
  # directory that is not sticky and world-writable.
  ln -s "$PWD/secret/mine.hpp" shared/mine.hpp
  run ok --curves "$soils" --out shared/mine.hpp --quiet
  [[ -L shared/mine.hpp && -s secret/mine.hpp ]] || fail "the runner's own link was not written through"
  mkdir plain && chown nobody plain && as_nobody ln -s "$PWD/secret/plain.hpp" plain/h.hpp
  run ok --curves "$soils" --out plain/h.hpp --quiet
  [[ -s secret/plain.hpp ]] || fail "a link outside a sticky directory was not followed"
  no_temporaries
  ;;

descriptors_are_written_not_replaced)
  # /dev/stdout names whatever stdout is: the descriptor is written, the file behind it
  # is never replaced.
  echo "earlier line" >build.log
  timeout 30 "$exe" --curves "$soils" --out /dev/stdout --quiet >>build.log 2>err.txt || fail "to >>build.log: $(cat err.txt)"
  [[ $(head -1 build.log) == "earlier line" ]] || fail "the earlier lines of build.log are gone"
  grep -q "kSubparameters" build.log || fail "the header was not appended to build.log"
  timeout 30 "$exe" --curves "$soils" --out /proc/self/fd/1 --quiet 2>err.txt | cat >piped.hpp
  [[ ${PIPESTATUS[0]} -eq 0 ]] && grep -q kSubparameters piped.hpp || fail "to a pipe: $(cat err.txt)"
  timeout 30 "$exe" --curves "$soils" --out /dev/stderr --quiet 2>>stderr.log || fail "to /dev/stderr"
  grep -q kSubparameters stderr.log || fail "/dev/stderr was not written"
  # A descriptor that is not open, or open only for reading, is refused before the work.
  run refused --curves "$soils" --out /dev/fd/9 --quiet
  stderr_has "/dev/fd/9: descriptor 9 is not open"
  run refused --curves "$soils" --out /dev/stdin --quiet </dev/null
  stderr_has "descriptor 0 is not open for writing"
  [[ ! -s out.txt ]] || fail "the refused run printed: $(cat out.txt)"
  no_temporaries
  ;;

every_input_is_registered)
  # Inputs are registered when a reader opens them, so no command can forget one.
  timeout 60 "$exe" --curves "$soils" --out h.hpp --report cal.json --quiet || fail "making a report"
  cp cal.json cal.orig
  run refused field --data "$field/points.csv" --mode family --calibration cal.json --report cal.json
  stderr_has "cal.json: is also an input of this run"
  same cal.json cal.orig
  mkdir sp && cp cal.json sp/setpoint_map.csv
  run refused setpoint-plots --plots sp --calibration sp/setpoint_map.csv
  stderr_has "sp/setpoint_map.csv: is also an input of this run"
  same sp/setpoint_map.csv cal.orig
  absent sp/setpoint_vs_sigma.csv sp/setpoint_vs_sigma.png
  mkdir o && cp cal.json o/summary.json
  run refused simulate --scenario "$short" --calibration o/summary.json --out-dir o
  same o/summary.json cal.orig
  no_temporaries
  ;;

concurrent_appends_keep_every_curve)
  # Read, extend and rename under a lock: parallel appends to one curves file each add
  # their curve.
  cp "$soils" cur.csv
  before=$(grep -v '^#' cur.csv | cut -d, -f1 | sort -u | grep -vc curve)
  for pair in 1 2 3 4 5 6; do
    timeout 60 "$exe" field --data "$field/points.csv" --append-to-curves cur.csv --label "a$pair" --quiet 2>a.err & a=$!
    timeout 60 "$exe" field --data "$field/points.csv" --append-to-curves cur.csv --label "b$pair" --quiet 2>b.err & b=$!
    wait $a || fail "pair $pair, a: $(cat a.err)"
    wait $b || fail "pair $pair, b: $(cat b.err)"
  done
  got=$(grep -v '^#' cur.csv | cut -d, -f1 | sort -u | grep -vc curve)
  [[ $got -eq $((before + 12)) ]] || fail "12 curves appended to $before in 6 parallel pairs, $got in the file"
  no_temporaries
  ;;

failed_device_write_replaces_nothing)
  # Devices are written before any file is renamed: a full disk leaves every file as it was.
  echo old >old.json && cp old.json old.orig
  mkdir oldplots && echo old >oldplots/fits.png && cp oldplots/fits.png fits.orig
  run refused --curves "$soils" --out /dev/full --report old.json --plots oldplots --quiet
  stderr_has "/dev/full: write failed: No space left on device; no file was replaced"
  same old.json old.orig
  same oldplots/fits.png fits.orig
  [[ $(ls oldplots) == fits.png ]] || fail "files added to oldplots: $(ls oldplots)"
  no_temporaries
  ;;

nul_bytes_and_lone_crs_are_refused)
  python3 - "$soils" "$field/points.csv" <<'PY'
import sys
curves, points = (open(p).read().split('\n') for p in sys.argv[1:3])
def data_rows(lines): return [k for k, l in enumerate(lines) if l[:1].isalnum() and ',' in l][1:]
c = list(curves); k = data_rows(c)[3]; c[k] = c[k].replace(',0.', ',0.1\0 0', 1)
open('cell.csv', 'w').write('\n'.join(c))
c = list(curves); k = data_rows(c)[3]; c[k] = '\0' + c[k]
open('start.csv', 'w').write('\n'.join(c))
p = list(points); k = data_rows(p)[5]; p[k] = p[k].replace(',', ',\0', 1)
open('points.csv', 'w').write('\n'.join(p))
open('cr.csv', 'w').write('\r'.join(curves).rstrip('\r'))
PY
  run refused --curves cell.csv --out h.hpp
  stderr_has "cell.csv:[0-9]+: a NUL byte at column [0-9]+"
  run refused --curves start.csv --out h.hpp
  stderr_has "start.csv:[0-9]+: a NUL byte at column 1"
  run refused field --data points.csv
  stderr_has "points.csv:[0-9]+: a NUL byte at column [0-9]+"
  run refused --curves cr.csv --out h.hpp
  stderr_has "cr.csv:1: lines end in a lone CR"
  absent h.hpp
  ;;

failed_writes_to_stdout_fail)
  for args in "reference --bn 7,10" "setpoint --slip 0.12 --kappa 0.45 --rho-e 0.05" "simulate --print-scenario"; do
    # shellcheck disable=SC2086
    timeout 30 "$exe" $args >/dev/full 2>err.txt
    rc=$?
    [[ $rc -eq 1 ]] || fail "exit $rc for $args >/dev/full"
    stderr_has "cannot write to stdout: No space left on device"
    # shellcheck disable=SC2086
    timeout 30 "$exe" $args >&- 2>err.txt
    rc=$?
    [[ $rc -eq 1 ]] || fail "exit $rc for $args with stdout closed"
    stderr_has "cannot write to stdout: Bad file descriptor"
  done
  # A full disk behind stdout: the file is cut short, and the run says so.
  if [[ $(id -u) -eq 0 ]] && mkdir small && mount -t tmpfs -o size=12k tmpfs small 2>/dev/null; then
    timeout 30 "$exe" reference --bn 7,10,15,20,30,45,80 >small/ref.csv 2>err.txt
    rc=$?
    umount small
    [[ $rc -eq 1 ]] || fail "exit $rc for reference into a full 12 KB tmpfs"
    stderr_has "cannot write to stdout: No space left on device"
  else
    echo "the full file system part is skipped: needs root to mount a tmpfs"
  fi
  ;;

figures_are_complete_or_not_written)
  # gnuplot renders in the staging area beside the figure (TMPDIR plays no part), and an
  # image is committed only when it is complete.
  mkdir ro_tmp && chmod 500 ro_tmp
  TMPDIR=$PWD/ro_tmp run ok --curves "$soils" --out h.hpp --plots p --quiet
  for f in p/*.png; do
    tail -c 8 "$f" | od -An -tx1 | tr -d ' \n' | grep -q '^49454e44ae426082$' || fail "$f has no IEND chunk"
  done
  # gnuplot exits 0 with its image cut short (as on a full disk): nothing is written.
  mkdir bin && cp p/fits.png real.png
  printf '#!/bin/sh\nhead -c 3000 %s/real.png >figure.png\n' "$PWD" >bin/gnuplot && chmod +x bin/gnuplot
  PATH=$PWD/bin:$PATH run refused --curves "$soils" --out cut.hpp --plots cut --quiet
  stderr_has "gnuplot exited 0 but wrote an incomplete image"
  absent cut.hpp cut
  # A private directory of a killed run (dead pid) is removed by the next run.
  sh -c 'exit 0' & dead=$!
  wait $dead
  mkdir "p/.fits.png.traction-tmp.$dead.AAAAAAAA" && echo x >"p/.fits.png.traction-tmp.$dead.AAAAAAAA/figure.png"
  run ok --curves "$soils" --out h.hpp --plots p --quiet
  no_temporaries
  if [[ $(id -u) -eq 0 ]] && mkdir small && mount -t tmpfs -o size=80k tmpfs small 2>/dev/null; then
    echo old >small/fits.png && cp small/fits.png fits.orig
    timeout 60 "$exe" --curves "$soils" --out h2.hpp --plots small --quiet 2>err.txt
    rc=$?
    left=$(find small -name '*.traction-tmp.*')
    umount_and=$(same small/fits.png fits.orig 2>&1)
    umount small
    [[ $rc -eq 1 ]] || fail "exit $rc on a full file system"
    stderr_has "(incomplete image|No space left on device)"
    [[ -z $umount_and ]] || fail "fits.png was replaced on a full file system"
    [[ -z $left ]] || fail "left on the full file system: $left"
    absent h2.hpp
  else
    echo "the full file system part is skipped: needs root to mount a tmpfs"
  fi
  ;;

bidi_file_names_do_not_reach_the_header)
  name=$'rtl\u202ex.csv'
  cp "$soils" "$name"
  run ok --curves "$name" --out h.hpp --quiet
  if command -v g++ >/dev/null; then
    g++ -std=c++17 -fsyntax-only -Werror=bidi-chars -x c++ h.hpp 2>err.txt || fail "the header fails -Werror=bidi-chars: $(cat err.txt)"
  fi
  LC_ALL=C grep -q $'\u202e' h.hpp && fail "U+202E is in the header"
  run ok setpoint --slip 0.12 --kappa 0.45 --rho-e 0.05 --calibration h.hpp
  ;;

json_inputs_are_bounded)
  head -c 1000000 /dev/zero | tr '\0' '[' >deep.json
  run refused simulate --scenario deep.json --out-dir o
  stderr_has "deep.json: nests arrays and objects deeper than 64 levels"
  truncate -s 17M big.json
  run refused simulate --scenario big.json --out-dir o
  stderr_has "big.json: is larger than the JSON input limit of 16 MiB"
  run refused field --data "$field/log.csv" --vehicle deep.json
  stderr_has "deep.json: nests arrays and objects deeper than 64 levels"
  absent o
  ;;

smaller_promises_hold)
  # A replaced file keeps its permissions but never set-user-ID.
  echo old >suid.hpp
  [[ $(id -u) -eq 0 ]] && chown nobody suid.hpp
  chmod 4755 suid.hpp  # after chown, which clears the bit
  run ok --curves "$soils" --out suid.hpp --quiet
  [[ $(stat -c %a suid.hpp) == 755 ]] || fail "replaced setuid file has mode $(stat -c %a suid.hpp)"
  # A file with other hard links is not split; two outputs that are one file are refused.
  echo old >a.hpp && ln a.hpp b.hpp
  run refused --curves "$soils" --out a.hpp --quiet
  stderr_has "a.hpp: has 2 hard links"
  [[ $(cat b.hpp) == old ]] || fail "b.hpp changed"
  rm b.hpp
  run refused --curves "$soils" --out a.hpp --report a.hpp --quiet
  stderr_has "given twice"
  # Labels that look identical to another are refused.
  cp "$soils" cur.csv && cp cur.csv cur.orig
  for label in $'a\u00adb' $'a\U000e0041b' $'a\u180eb' $'a\ufff9b' $'a\u034fb' $'a\u3164b'; do
    run refused field --data "$field/points.csv" --append-to-curves cur.csv --label "$label"
    stderr_has "invisible or bidirectional control character U\\+"
    same cur.csv cur.orig
  done
  # 1e-400 is a number (0 to double), not "not finite".
  awk -F, 'BEGIN{OFS=","} /^#/ {next} !h {print; h=1; next} NR == 4 {$2 = "1e-400"} {print}' "$field/points.csv" >tiny.csv
  awk -F, 'BEGIN{OFS=","} /^#/ {next} !h {print; h=1; next} NR == 4 {$2 = "0"} {print}' "$field/points.csv" >zero.csv
  run ok field --data tiny.csv --quiet --report tiny.json
  run ok field --data zero.csv --quiet --report zero.json
  rho() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["rho_e"])' "$1"; }
  [[ $(rho tiny.json) == $(rho zero.json) ]] || fail "1e-400 and 0 give different fits"
  # Outputs in /sys and figure names are checked before the work.
  start=$SECONDS
  run refused --curves "$soils" --out /sys/kernel/h.hpp --quiet
  stderr_has "(a kernel interface|is not writable|does not exist)"
  mkdir sp && mkdir sp/setpoint_map.png
  run refused setpoint-plots --plots sp
  stderr_has "sp/setpoint_map.png: is a directory"
  absent sp/setpoint_vs_sigma.csv sp/setpoint_vs_sigma.png
  no_temporaries
  ;;

every_figure_is_checked_before_the_work)
  # Each file a run writes, taken by a directory of that name, refuses the next run
  # before its work: no stage-1 line, no simulated time on stdout.
  run ok --curves "$soils" --out h.hpp --plots p --quiet
  run ok simulate --scenario "$short" --out-dir o --quiet
  [[ $(ls p | wc -l) -ge 8 && $(ls o | wc -l) -ge 12 ]] || fail "fewer files than expected: $(ls p o)"
  for f in $(ls p); do
    rm -rf q && mkdir -p "q/$f"
    run refused --curves "$soils" --out h2.hpp --plots q
    stderr_has "q/$f: is a directory"
    ! grep -q "stage 1" out.txt || fail "calibrate ran its stages before refusing q/$f"
  done
  for f in $(ls o); do
    rm -rf r && mkdir -p "r/$f"
    run refused simulate --scenario "$short" --out-dir r
    stderr_has "r/$f: is a directory"
    ! grep -q "t = " out.txt || fail "simulate ran before refusing r/$f"
  done
  absent h2.hpp
  no_temporaries
  ;;

*)
  fail "unknown case"
  ;;
esac
echo "ok: $case"
