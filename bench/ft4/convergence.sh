#!/usr/bin/env bash
# Convergence over fidelity presets and repeatability: E_T (mean, SD, coefficient of variation over
# seeds), particle counts, time steps and wall times for one parameter set at several presets.
#   bench/ft4/convergence.sh [SEEDS] [PRESETS...]      e.g. bench/ft4/convergence.sh 5 micro quick
# The quick-preset line is the repeatability figure of docs/ft4.md (CV over 5 seeds). Resumable:
# a run whose summary.json exists in OUT is not simulated again (delete OUT for a fresh study).
set -euo pipefail
cd "$(dirname "$0")/../.."
seeds=${1:-5}
shift || true
presets=("$@")
[ ${#presets[@]} -eq 0 ] && presets=(micro quick)
jobs=${JOBS:-$(nproc)}
exe=${DEMCAL:-build/bin/demcal}
material=${MATERIAL:-P_32}
out=${OUT:-out/bench/ft4_convergence}
mkdir -p "$out"
list=()
for p in "${presets[@]}"; do
  for s in $(seq 1 "$seeds"); do list+=("$p $s"); done
done
printf '%s\n' "${list[@]}" | xargs -P "$jobs" -L 1 bash -c '
  p=$0; s=$1
  d='"$out"'/${p}_seed${s}
  [ -f "$d/summary.json" ] && exit 0
  '"$exe"' simulate ft4 --material '"$material"' --fidelity "$p" --seed "$s" --threads 1 \
    --out "$d" > "$d.log" 2>&1 || echo "run $p seed=$s failed (see $d.log)"'
python3 - "$out" "${presets[@]}" <<'PY'
import json, math, sys, glob, os
out, presets = sys.argv[1], sys.argv[2:]
print("| preset | seeds | pairs in bed | dt s | E_T mean mJ | SD | CV % | bulk density kg/m^3 | wall s per run |")
print("|---|---|---|---|---|---|---|---|---|")
for p in presets:
    rows = [json.load(open(f)) for f in sorted(glob.glob(os.path.join(out, f"{p}_seed*/summary.json")))]
    rows = [r for r in rows if r["status"] == "completed"]
    if not rows: print(f"| {p} | 0 | | | | | | | |"); continue
    e = [r["E_T_mJ"] for r in rows]; n = len(e); m = sum(e) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in e) / (n - 1)) if n > 1 else float("nan")
    print(f"| {p} | {n} | {sum(r['bed_particles'] for r in rows) / n:.0f} | {rows[0]['time_step_s']:.3g} | "
          f"{m:.1f} | {sd:.1f} | {100 * sd / m:.1f} | {sum(r['bulk_density_kg_m3'] for r in rows) / n:.1f} | "
          f"{sum(r['wall_time_s'] for r in rows) / n:.0f} |")
PY
