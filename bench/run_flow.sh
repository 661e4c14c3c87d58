#!/usr/bin/env bash
# Flowing benchmarks (issue 12: static beds flatter neighbour-list codes), demcal and LIGGGHTS
# 3.8.0 in the same script on the same machine, the standard bed's 10000 spheres and material
# (NOTES.md section 8), 1 thread against 1 rank and 2 threads against 2 ranks (split along x):
#   pour: bench/bed_hertz.json against bench/peers/in.settle_bench (the same cylinder region,
#         z from 2 to 200 mm, spheres at -0.5 m/s): the first POUR_STEPS steps after the
#         insertion (and 50 warm-up steps), timed while the spheres fall onto the base and pile;
#   drum: bench/drum_hertz.json against bench/peers/in.drum_bench, a drum turning at 30 rpm about
#         a horizontal axis, the same STL mesh for both (bench/peers/make_drum_stl.py); DRUM_WARM_S
#         (default 0.6 s, 0.3 of a turn) to reach the flow, then DRUM_STEPS timed steps.
#   bench/run_flow.sh [POUR_STEPS] [DRUM_STEPS]      (LIGGGHTS: DEMCAL_WITH_PEERS=1 bash scripts/setup.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
POUR=${1:-15000}
DRUM=${2:-5000}
WARM=${DRUM_WARM_S:-0.6}
# LIGGGHTS: the same warm-up in steps of 1e-5 s, and the 50 steps demcal_bench_bed runs before timing.
NWARM=$(awk "BEGIN{printf \"%d\", $WARM / 1e-5 + 50}")
BUILD=${DEMCAL_BUILD_DIR:-build}
cmake --build "$BUILD" --target demcal_bench_bed > /dev/null
out=$(mktemp -d)
root=$PWD
python3 bench/peers/make_drum_stl.py "$out/drum.stl"
cp bench/drum_hertz.json "$out/drum_hertz.json"

rate_of() { # file threads -> particle-steps/s
  awk -v t="threads=$2" '$2 == t {for(i=1;i<=NF;i++) if($i ~ /^particle-steps/){split($i,a,"="); print a[2]}}' "$1"
}
ratio() { awk "BEGIN{printf \"%.2f\", $1 / $2}"; }
lrate() { grep "Loop time of" "$1" | tail -1 | awk '{print $12 * $9 / $4}'; }

echo "== demcal pour: bench/bed_hertz.json, $POUR steps from the insertion"
(cd "$out" && "$root/$BUILD/bin/demcal_bench_bed" "$root/bench/bed_hertz.json" 1e-5 "$POUR" 1 2) | tee "$out/pour.txt"
echo "== demcal drum: bench/drum_hertz.json, $WARM s, then $DRUM timed steps"
(cd "$out" && "$root/$BUILD/bin/demcal_bench_bed" "$out/drum_hertz.json" "$WARM" "$DRUM" 1 2) | tee "$out/drum.txt"
p1=$(rate_of "$out/pour.txt" 1); p2=$(rate_of "$out/pour.txt" 2)
d1=$(rate_of "$out/drum.txt" 1); d2=$(rate_of "$out/drum.txt" 2)
if ! command -v liggghts > /dev/null; then
  printf "\n%-24s %12s %12s\n" "demcal (sphere-steps/s)" "1 thread" "2 threads"
  printf "%-24s %12.3e %12.3e\n" "pour" "$p1" "$p2"
  printf "%-24s %12.3e %12.3e\n" "drum, 30 rpm" "$d1" "$d2"
  echo "liggghts not installed (DEMCAL_WITH_PEERS=1 bash scripts/setup.sh): no peer figures"
  exit 0
fi
echo "== LIGGGHTS 3.8.0 pour (bench/peers/in.settle_bench) and drum (bench/peers/in.drum_bench)"
mpi=(mpirun --allow-run-as-root --oversubscribe -np 2)
(cd "$out" && liggghts -in "$root/bench/peers/in.settle_bench" -var HINS 0.2 -var NSETTLE 50 \
  -var NSTEPS "$POUR" -var PX 1 -log lp1.log > /dev/null)
(cd "$out" && "${mpi[@]}" liggghts -in "$root/bench/peers/in.settle_bench" -var HINS 0.2 \
  -var NSETTLE 50 -var NSTEPS "$POUR" -var PX 2 -log lp2.log > /dev/null)
(cd "$out" && liggghts -in "$root/bench/peers/in.drum_bench" -var NWARM "$NWARM" -var NSTEPS "$DRUM" \
  -var PX 1 -log ld1.log > /dev/null)
(cd "$out" && "${mpi[@]}" liggghts -in "$root/bench/peers/in.drum_bench" -var NWARM "$NWARM" \
  -var NSTEPS "$DRUM" -var PX 2 -log ld2.log > /dev/null)
lp1=$(lrate "$out/lp1.log"); lp2=$(lrate "$out/lp2.log")
ld1=$(lrate "$out/ld1.log"); ld2=$(lrate "$out/ld2.log")
printf "\n%-24s %12s %12s %12s\n" "(sphere-steps/s)" "demcal" "LIGGGHTS" "ratio"
printf "%-24s %12.3e %12.3e %12s\n" "pour, 1 core" "$p1" "$lp1" "$(ratio "$p1" "$lp1")"
printf "%-24s %12.3e %12.3e %12s\n" "pour, 2 cores" "$p2" "$lp2" "$(ratio "$p2" "$lp2")"
printf "%-24s %12.3e %12.3e %12s\n" "drum 30 rpm, 1 core" "$d1" "$ld1" "$(ratio "$d1" "$ld1")"
printf "%-24s %12.3e %12.3e %12s\n" "drum 30 rpm, 2 cores" "$d2" "$ld2" "$(ratio "$d2" "$ld2")"
