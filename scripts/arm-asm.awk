# Helpers shared by the awk programs of scripts/firmware-stack and scripts/firmware-cost,
# which read ARM disassembly (objdump's and qemu's).

# The value of a hexadecimal string without 0x (mawk has no strtonum).
function hex(s,   v, i) {
  v = 0
  s = tolower(s)
  for (i = 1; i <= length(s); ++i) v = v * 16 + index("0123456789abcdef", substr(s, i, 1)) - 1
  return v
}

# 32-bit words moved by a register list such as "{r4, r5, lr}", "{d8-d10}", "{s16, s17}":
# a d register is two words.
function reglist_words(list,   n, i, parts, count, r, lo, hi, size) {
  gsub(/[{}]/, "", list)
  n = split(list, parts, /, */)
  count = 0
  for (i = 1; i <= n; ++i) {
    r = parts[i]
    size = (r ~ /^d/) ? 2 : 1
    if (r ~ /-/) {
      lo = r; sub(/-.*$/, "", lo); gsub(/[^0-9]/, "", lo)
      hi = r; sub(/^.*-/, "", hi); gsub(/[^0-9]/, "", hi)
      count += (hi - lo + 1) * size
    } else {
      count += size
    }
  }
  return count
}
