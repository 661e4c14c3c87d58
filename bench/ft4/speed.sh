#!/usr/bin/env bash
# FT4 speed (issue 12): wall time of one 100 mm/s BFE test of P_32 at a preset, demcal against a
# baseline demcal binary (another commit's build) in the same script, so ratios compare like with
# like on the same machine at the same time.
#   bench/ft4/speed.sh [BASELINE_BINARY] [PRESETS...]      (defaults: no baseline; micro quick)
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${DEMCAL_BUILD_DIR:-build}
cmake --build "$BUILD" --target demcal > /dev/null
base=${1:-}
shift || true
presets=${*:-micro quick}
out=$(mktemp -d)
run() { # binary preset threads -> "wall_s E_T_mJ steps"
  "$1" simulate ft4 --material P_32 --fidelity "$2" --seed 1 --threads "$3" --out "$out/r" \
    > /dev/null 2>&1
  python3 -c "import json; s=json.load(open('$out/r/summary.json')); \
print('%.2f %.1f %d' % (s['wall_time_s'], s['E_T_mJ'], s['steps']))"
}
printf "%-8s %-9s %8s %10s %10s %9s\n" preset binary threads wall_s E_T_mJ steps
for p in $presets; do
  for t in 1 2; do
    if [ -n "$base" ] && [ "$p" = micro ]; then
      read -r w e n <<< "$(run "$base" "$p" "$t")"
      printf "%-8s %-9s %8s %10s %10s %9s\n" "$p" baseline "$t" "$w" "$e" "$n"
    fi
    read -r w e n <<< "$(run "$BUILD/bin/demcal" "$p" "$t")"
    printf "%-8s %-9s %8s %10s %10s %9s\n" "$p" demcal "$t" "$w" "$e" "$n"
  done
done
