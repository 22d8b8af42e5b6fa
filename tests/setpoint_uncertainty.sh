#!/bin/sh
# `calibrate setpoint --kappa-sd --rho-e-sd`: the propagated standard error of the
# set-point against the sample sd of the set-points of DRAWS operating points drawn
# from those distributions (Box-Muller in awk, fixed seed), all through one
# `calibrate setpoint --points` without the options: within +-15 %.
#   setpoint_uncertainty.sh CALIBRATE [DRAWS]
set -eu
exe=$1
draws=${2:-300}
slip=0.15 rho_i=0.04 sigma=0.25
point="--slip $slip --rho-i $rho_i --sigma $sigma"
kappa=0.45 rho_e=0.06 kappa_sd=0.005 rho_e_sd=0.005
reported=$("$exe" setpoint $point --kappa $kappa --rho-e $rho_e --kappa-sd $kappa_sd --rho-e-sd $rho_e_sd |
           sed -n 's/^    "setpoint_std_error": \([-0-9.e+]*\),*$/\1/p')
[ -n "$reported" ] || { echo "no setpoint_std_error in the answer"; exit 1; }
awk -v n="$draws" -v slip="$slip" -v k="$kappa" -v r="$rho_e" -v ks="$kappa_sd" -v rs="$rho_e_sd" 'BEGIN {
  srand(20261216); pi = atan2(0, -1); print "slip,kappa,rho_e"
  for (i = 0; i < n; ++i) {
    u1 = 1 - rand(); u2 = rand(); u3 = 1 - rand(); u4 = rand()
    printf "%s,%.9f,%.9f\n", slip, k + ks * sqrt(-2 * log(u1)) * cos(2 * pi * u2), r + rs * sqrt(-2 * log(u3)) * cos(2 * pi * u4)
  }
}' > draws.csv
"$exe" setpoint --rho-i $rho_i --sigma $sigma --points draws.csv > answers.csv
awk -F, '/^#/ { next }
  !c { for (i = 1; i <= NF; ++i) if ($i == "setpoint") c = i; if (!c) exit 1; next }
  { print ($c == "" ? "null" : $c) }' answers.csv > setpoints.txt
awk -v se="$reported" -v n="$draws" '
  $1 != "" && $1 != "null" { x[m++] = $1; s += $1 }
  END {
    if (m < 0.99 * n) { printf "only %d of %d draws have a set-point\n", m, n; exit 1 }
    mean = s / m; for (i = 0; i < m; ++i) ss += (x[i] - mean) ^ 2
    sd = sqrt(ss / (m - 1)); ratio = se / sd
    printf "propagated %.4g, sd of %d draws %.4g, ratio %.3f\n", se, m, sd, ratio
    if (ratio < 0.85 || ratio > 1.15) exit 1
  }' setpoints.txt
