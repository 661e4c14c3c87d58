#!/usr/bin/env bash
# Standard bed benchmark (NOTES.md section 8), everything in one script so ratios compare runs on
# the same machine at the same time:
#   demcal: Hertz-Mindlin spheres, EEPA spheres, Hertz-Mindlin pairs (per sphere), 1 and 2 threads;
#   LIGGGHTS 3.8.0 on the same bed: Hertz (1 and 2 ranks) and EEPA `model edinburgh` (2 ranks).
#   bench/run_bed.sh [timed_steps]      (LIGGGHTS: DEMCAL_WITH_PEERS=1 bash scripts/setup.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=${1:-5000}
BUILD=${DEMCAL_BUILD_DIR:-build}
cmake --build "$BUILD" --target demcal_bench_bed > /dev/null
out=$(mktemp -d)
root=$PWD

rate_of() { # file threads -> particle-steps/s
  awk -v t="threads=$2" '$2 == t {for(i=1;i<=NF;i++) if($i ~ /^particle-steps/){split($i,a,"="); print a[2]}}' "$1"
}
for bed in hertz eepa pairs; do
  echo "== demcal bench/bed_$bed.json: settle 0.3 s, then $STEPS timed steps"
  (cd "$out" && "$root/$BUILD/bin/demcal_bench_bed" "$root/bench/bed_$bed.json" 0.3 "$STEPS" 1 2) | tee "$out/$bed.txt"
done
h1=$(rate_of "$out/hertz.txt" 1); h2=$(rate_of "$out/hertz.txt" 2)
e1=$(rate_of "$out/eepa.txt" 1); e2=$(rate_of "$out/eepa.txt" 2)
p1=$(rate_of "$out/pairs.txt" 1); p2=$(rate_of "$out/pairs.txt" 2)
ratio() { awk "BEGIN{printf \"%.2f\", $1 / $2}"; }

printf "\n%-28s %12s %12s\n" "demcal (sphere-steps/s)" "1 thread" "2 threads"
printf "%-28s %12.3e %12.3e\n" "Hertz-Mindlin spheres" "$h1" "$h2"
printf "%-28s %12.3e %12.3e\n" "EEPA spheres" "$e1" "$e2"
printf "%-28s %12.3e %12.3e\n" "Hertz-Mindlin pairs" "$p1" "$p2"
printf "%-28s %12s %12s\n" "EEPA cost / Hertz cost" "$(ratio "$h1" "$e1")" "$(ratio "$h2" "$e2")"
printf "%-28s %12s %12s\n" "pair cost / sphere cost" "$(ratio "$h1" "$p1")" "$(ratio "$h2" "$p2")"

if ! command -v liggghts > /dev/null; then
  echo "liggghts not installed (DEMCAL_WITH_PEERS=1 bash scripts/setup.sh): no peer figures"
  exit 0
fi
lrate() { grep "Loop time of" "$1" | tail -1 | awk '{print $12 * $9 / $4}'; }
echo "== LIGGGHTS 3.8.0, bench/peers/in.settle_bench (same bed)"
(cd "$out" && liggghts -in "$root/bench/peers/in.settle_bench" -var NSTEPS "$STEPS" -var PX 1 -log l1.log > /dev/null)
(cd "$out" && mpirun --allow-run-as-root --oversubscribe -np 2 liggghts -in "$root/bench/peers/in.settle_bench" \
  -var NSTEPS "$STEPS" -var PX 2 -log l2.log > /dev/null)
(cd "$out" && mpirun --allow-run-as-root --oversubscribe -np 2 liggghts -in "$root/bench/peers/in.settle_bench_eepa_e09" \
  -var NSTEPS "$STEPS" -log le.log > /dev/null)
l1=$(lrate "$out/l1.log"); l2=$(lrate "$out/l2.log"); le=$(lrate "$out/le.log")
printf "\n%-28s %12s %12s %12s\n" "" "demcal" "LIGGGHTS" "ratio"
printf "%-28s %12.3e %12.3e %12s\n" "Hertz, 1 core" "$h1" "$l1" "$(ratio "$h1" "$l1")"
printf "%-28s %12.3e %12.3e %12s\n" "Hertz, 2 cores" "$h2" "$l2" "$(ratio "$h2" "$l2")"
printf "%-28s %12.3e %12.3e %12s\n" "EEPA, 2 cores" "$e2" "$le" "$(ratio "$e2" "$le")"
