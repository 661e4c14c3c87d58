#!/usr/bin/env bash
# Time-step study of the FT4 test (the seed's Fig. 7): E_T and bulk density at several time steps
# (fractions of the Rayleigh time), mean and SD over seeds, at one preset.
#   bench/ft4/timestep_study.sh [PRESET] [SEEDS] [FRACTIONS...]
# e.g. bench/ft4/timestep_study.sh micro 5 0.2 0.1 0.07 0.05
# Runs JOBS simulations at a time (default: the number of cores), one thread each. Resumable: a
# run whose summary.json exists in OUT is not simulated again.
set -euo pipefail
cd "$(dirname "$0")/../.."
preset=${1:-micro}
seeds=${2:-5}
shift 2 || true
fractions=("$@")
[ ${#fractions[@]} -eq 0 ] && fractions=(0.2 0.1 0.07 0.05)
jobs=${JOBS:-$(nproc)}
exe=${DEMCAL:-build/bin/demcal}
material=${MATERIAL:-P_32}
out=${OUT:-out/bench/ft4_timestep_${preset}}
mkdir -p "$out"
list=()
for f in "${fractions[@]}"; do
  for s in $(seq 1 "$seeds"); do list+=("$f $s"); done
done
printf '%s\n' "${list[@]}" | xargs -P "$jobs" -L 1 bash -c '
  f=$0; s=$1
  d='"$out"'/dt${f}_seed${s}
  [ -f "$d/summary.json" ] && exit 0
  '"$exe"' simulate ft4 --material '"$material"' --fidelity '"$preset"' --seed "$s" \
    --dt-fraction "$f" --threads 1 --out "$d" > "$d.log" 2>&1 || echo "run dt=$f seed=$s failed (see $d.log)"'
python3 - "$out" "${fractions[@]}" <<'PY'
import json, math, sys, glob, os
out, fracs = sys.argv[1], sys.argv[2:]
print("| dt / T_R | seeds | E_T mean mJ | SD | SE | bulk density kg/m^3 | wall s per run |")
print("|---|---|---|---|---|---|---|")
for f in fracs:
    rows = []
    for p in sorted(glob.glob(os.path.join(out, f"dt{f}_seed*/summary.json"))):
        s = json.load(open(p))
        if s["status"] == "completed": rows.append(s)
    if not rows: print(f"| {f} | 0 | | | | | |"); continue
    e = [r["E_T_mJ"] for r in rows]; b = [r["bulk_density_kg_m3"] for r in rows]
    n = len(e); m = sum(e) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in e) / (n - 1)) if n > 1 else float("nan")
    w = sum(r["wall_time_s"] for r in rows) / n
    print(f"| {f} | {n} | {m:.1f} | {sd:.1f} | {sd / math.sqrt(n):.1f} | {sum(b) / n:.1f} | {w:.0f} |")
PY
