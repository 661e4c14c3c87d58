#!/usr/bin/env bash
# Standard bed benchmark (NOTES.md section 8): demcal and LIGGGHTS 3.8.0 on the same bed in one
# script, 1 and 2 cores. Prints particle-steps/s and the ratios demcal / LIGGGHTS.
#   bench/run_bed.sh [timed_steps]      (needs DEMCAL_WITH_PEERS=1 scripts/setup.sh for LIGGGHTS)
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=${1:-5000}
BUILD=${DEMCAL_BUILD_DIR:-build}
cmake --build "$BUILD" --target demcal_bench_bed > /dev/null
out=$(mktemp -d)

echo "== demcal (bench/bed_hertz.json: settle 0.3 s, then $STEPS timed steps)"
"$BUILD/bin/demcal_bench_bed" bench/bed_hertz.json 0.3 "$STEPS" 1 2 | tee "$out/demcal.txt"
d1=$(awk '/threads=1 /{for(i=1;i<=NF;i++) if($i ~ /^particle-steps/){split($i,a,"="); print a[2]}}' "$out/demcal.txt")
d2=$(awk '/threads=2 /{for(i=1;i<=NF;i++) if($i ~ /^particle-steps/){split($i,a,"="); print a[2]}}' "$out/demcal.txt")

if ! command -v liggghts > /dev/null; then
  echo "liggghts not installed (DEMCAL_WITH_PEERS=1 bash scripts/setup.sh): no peer figures"
  exit 0
fi
rate() { # log -> particle-steps/s of the last run (the timed one)
  grep "Loop time of" "$1" | tail -1 | awk '{print $12 * $9 / $4}'
}
echo "== LIGGGHTS 3.8.0 (bench/peers/in.settle_bench, same bed)"
(cd "$out" && liggghts -in "$OLDPWD/bench/peers/in.settle_bench" -var NSTEPS "$STEPS" -var PX 1 -log l1.log > /dev/null)
(cd "$out" && mpirun --allow-run-as-root --oversubscribe -np 2 liggghts -in "$OLDPWD/bench/peers/in.settle_bench" \
  -var NSTEPS "$STEPS" -var PX 2 -log l2.log > /dev/null)
l1=$(rate "$out/l1.log"); l2=$(rate "$out/l2.log")
grep "Loop time of" "$out/l1.log" | tail -1
grep "Loop time of" "$out/l2.log" | tail -1
printf "\n%-10s %14s %14s %8s\n" cores demcal LIGGGHTS ratio
printf "%-10s %14.3e %14.3e %8.2f\n" 1 "$d1" "$l1" "$(awk "BEGIN{print $d1 / $l1}")"
printf "%-10s %14.3e %14.3e %8.2f\n" 2 "$d2" "$l2" "$(awk "BEGIN{print $d2 / $l2}")"
