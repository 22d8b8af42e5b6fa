#!/bin/sh
# `calibrate setpoint --points`: every row's answer is the single-point JSON's of the same
# operating point (the row's values, the options for the columns the file leaves out),
# field for field and digit for digit: both print a double's shortest round-trip digits,
# so the same text is the same double. Rows with a set-point (one at sigma 1, one with
# per-row standard errors), one without pull (kappa 0: below the family) and bad ones
# (kappa 5, negative slip: out of range). Then bad files: exit 1 and FILE:LINE: problem.
#   setpoint_batch.sh CALIBRATE
set -eu
exe=$1
cat > ops.csv <<'CSV'
# operating points; the blank line below is skipped
slip,kappa,rho_e,sigma,kappa_sd

0.12,0.30,0.05,0.25,0
0.15,0.45,0.06,1,0.005
0.1,0,0.05,0.25,0
0.2,5,0.05,0.25,0.01
-0.1,0.3,0.05,0.25,0
0.08,0.2,0.04,0,0.01
CSV
"$exe" setpoint --points ops.csv --rho-i 0.05 --rho-e-sd 0.004 > batch.csv
# The CSV as name=value lines per data row (a double-quoted cell may hold commas).
awk '
  function split_csv(line, out,   n, i, c, q, cell) {
    n = 0; cell = ""; q = 0
    for (i = 1; i <= length(line); ++i) {
      c = substr(line, i, 1)
      if (q) { if (c == "\"") { if (substr(line, i + 1, 1) == "\"") { cell = cell c; ++i } else q = 0 } else cell = cell c }
      else if (c == "\"") q = 1
      else if (c == ",") { out[++n] = cell; cell = "" }
      else cell = cell c
    }
    out[++n] = cell
    return n
  }
  /^#/ { next }
  !h { h = split_csv($0, name); next }
  { n = split_csv($0, v); if (n != h) { print "row with " n " cells, header " h; exit 1 }
    for (i = 1; i <= n; ++i) print v[1] " " name[i] "=" v[i] }' batch.csv > batch.txt
rows=0
for line in 4 5 6 7 8 9; do
  row=$(sed -n "${line}p" ops.csv)
  IFS=, read -r s k r sg ksd <<ROW
$row
ROW
  "$exe" setpoint --slip "$s" --kappa "$k" --rho-e "$r" --sigma "$sg" --kappa-sd "$ksd" --rho-i 0.05 \
      --rho-e-sd 0.004 > single.json
  # The JSON flattened to the CSV's column names: nested objects' keys (lookup/status as
  # lookup_status), params and the inputs as themselves, lists joined by spaces, null empty.
  awk -v line="$line" '
    function put(key, value) {
      gsub(/^"|"$/, "", value); if (value == "null") value = ""
      if (top == "params" || top == "input" || top == "") name = key
      else if (top == "uncertainty" && key ~ /_std_error$/) name = key
      else name = top "_" key
      if (top == "family" || top == "uncertainty" && (key == "method" || depth > 2)) return
      if (name == "params") name = "a0"  # null params: the first parameter column empty
      print line " " name "=" value
    }
    /^\{$|^\}$/ { next }
    {
      match($0, /^ */); indent = RLENGTH / 2
      text = substr($0, RLENGTH + 1); sub(/,$/, "", text)
      if (text == "}" || text == "]") { if (text == "]") put(list_key, list); depth = indent; if (indent == 1) top = ""; inlist = 0; next }
      if (inlist) { gsub(/^"|"$/, "", text); list = list (list == "" ? "" : " ") text; next }
      key = text; sub(/":.*/, "", key); sub(/^"/, "", key)
      value = text; sub(/^"[^"]*": /, "", value)
      depth = indent
      if (value == "{") { if (indent == 1) top = key; depth = indent + 1; next }
      if (value == "[") { inlist = 1; list = ""; list_key = key; next }
      if (value == "[]") value = ""
      if (value == "{}") next
      put(key, value)
    }' single.json > single.txt
  # Each field of the single answer is in the row, with the same text (the flattening
  # has found the fields: those of every answer, and of a set-point where there is one).
  fields="upd_con status reason uncertainty_message lookup_status search_status slip kappa rho_i sigma kappa_sd rho_e_sd"
  grep -q "^$line status=ok$" single.txt &&
    fields="$fields index setpoint s0 kappa_at_setpoint eta_t_at_setpoint a0 d setpoint_std_error uncertainty_holds"
  for field in $fields; do
    grep -q "^$line $field=" single.txt || { echo "line $line: no $field in the single answer"; exit 1; }
  done
  while IFS= read -r f; do
    grep -qxF -- "$f" batch.txt || { echo "line $line: the single answer has '$f', the batch row has"; grep "^$line ${f%%=*}=" batch.txt || echo "(no such column)"; exit 1; }
  done < single.txt
  rows=$((rows + 1))
done
[ "$(grep -c ' status=' batch.txt)" -eq 6 ] || { echo "the batch has not 6 rows"; exit 1; }
grep -q '^6 status=below_family$' batch.txt || { echo "the row without pull has no below_family"; exit 1; }
grep -q '^8 setpoint=$' batch.txt || { echo "the negative slip has a set-point"; exit 1; }
echo "$rows rows the same as the single-point answers"

# --out writes the same rows (the first line names the command); an output that is an
# input is refused, the input kept.
"$exe" setpoint --points ops.csv --rho-i 0.05 --rho-e-sd 0.004 --out out.csv
[ "$(tail -n +2 out.csv)" = "$(tail -n +2 batch.csv)" ] || { echo "--out wrote other rows"; exit 1; }
cp ops.csv keep.csv
if "$exe" setpoint --points ops.csv --out ops.csv 2> err.txt; then echo "--out ops.csv accepted"; exit 1; fi
cmp ops.csv keep.csv

# Bad files: exit 1, "FILE:LINE: problem" on stderr, nothing on stdout.
bad() {  # bad NAME EXPECTED-MESSAGE CONTENT
  printf '%b' "$3" > "$1"
  if "$exe" setpoint --points "$1" > out.txt 2> err.txt; then echo "$1 accepted"; exit 1; fi
  [ ! -s out.txt ] || { echo "$1: output on stdout"; exit 1; }
  grep -qF -- "$2" err.txt || { echo "$1: expected '$2', got:"; cat err.txt; exit 1; }
}
bad cell.csv "cell.csv:3: 'abc' in column 'kappa' is not a number" 'slip,kappa,rho_e\n0.1,0.3,0.05\n0.1,abc,0.05\n'
bad nan.csv "nan.csv:2: 'nan' in column 'slip' is not a finite number" 'slip,kappa,rho_e\nnan,0.3,0.05\n'
bad header.csv "header.csv:1: header has an unknown column 'kapa'" 'slip,kapa,rho_e\n0.1,0.3,0.05\n'
bad missing.csv "missing.csv:1:" 'slip,kappa\n0.1,0.3\n'
bad sigma.csv "sigma.csv:3: sigma 2 is outside [0, 1]" 'slip,kappa,rho_e,sigma\n0.1,0.3,0.05,1\n0.1,0.3,0.05,2\n'
bad sd.csv "sd.csv:2: kappa_sd -0.01 is outside [0, 1]" 'slip,kappa,rho_e,kappa_sd\n0.1,0.3,0.05,-0.01\n'
bad short.csv "short.csv:2: too few cells" 'slip,kappa,rho_e\n0.1,0.3\n'
bad empty.csv "empty.csv: the file is empty" ''
bad rows.csv "rows.csv: no operating points after the header" 'slip,kappa,rho_e\n'
echo "bad files refused"
