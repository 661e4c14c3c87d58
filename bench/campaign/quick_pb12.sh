#!/usr/bin/env bash
# Campaign throughput on one machine (docs/cluster.md, "Measured"): the quick-preset PB-12 plus
# its verification (13 FT4 runs: `calibrate --material P_32 --fidelity quick --refine 0`) with
# one run at a time and with two, each in a store of its own so that nothing is reused. Prints
# each wall time, their ratio, and whether the two stores hold the same runs with the same
# responses (the run-level parallelism must not change a result).
#   bench/campaign/quick_pb12.sh [BUILD_DIR] [OUT_DIR] [MATERIAL]
# Needs a quiet machine: the two campaigns run one after the other with every core.
set -euo pipefail
build=${1:-build}
out=${2:-out/bench-campaign}
material=${3:-P_32}
demcal="$build/bin/demcal"
[ -x "$demcal" ] || { echo "no $demcal: build the demcal target first" >&2; exit 2; }
rm -rf "$out"
mkdir -p "$out"
declare -A wall
for jobs in 1 2; do
  start=$(date +%s)
  "$demcal" calibrate --material "$material" --fidelity quick --refine 0 --jobs "$jobs" \
    --db "$out/jobs$jobs.sqlite" --out "$out/jobs$jobs" > "$out/jobs$jobs.log" 2>&1 || {
    rc=$?
    # 1: ran to the end without reaching the tolerance, which is still a complete campaign.
    [ "$rc" -eq 1 ] || { echo "--jobs $jobs failed (exit $rc): see $out/jobs$jobs.log" >&2; exit 1; }
  }
  wall[$jobs]=$(($(date +%s) - start))
  grep -m1 "^executor:" "$out/jobs$jobs.log" || true
  echo "jobs $jobs: ${wall[$jobs]} s wall"
done
awk -v a="${wall[1]}" -v b="${wall[2]}" 'BEGIN { printf "ratio (jobs 1 / jobs 2): %.2f\n", a / b }'
dump() {
  sqlite3 "$1" "SELECT r.config_hash, r.status, p.name, p.value, p.curve FROM runs r
                LEFT JOIN responses p ON p.run_id = r.id ORDER BY r.config_hash, p.name"
}
if [ "$(dump "$out/jobs1.sqlite")" = "$(dump "$out/jobs2.sqlite")" ]; then
  echo "stores: the same $(sqlite3 "$out/jobs1.sqlite" 'SELECT COUNT(*) FROM runs') runs with identical responses"
else
  echo "stores differ" >&2
  exit 1
fi
