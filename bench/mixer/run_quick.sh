#!/usr/bin/env bash
# The mixer's quick-preset budget (docs/mixer.md, "Presets"): the default schedule must finish in
# at most 15 minutes on 2 cores. Runs the dry pair (P_5 + W_6) and the wet pair (P_32 + B_30) one
# after the other with all cores, and prints particles, simulated and wall times per phase and in
# total from each run's summary.json.
#   bench/mixer/run_quick.sh [BUILD_DIR] [OUT_DIR] [extra simulate-mixer options...]
# e.g. bench/mixer/run_quick.sh build out/bench-mixer --stops 1,2   (a shortened schedule)
set -euo pipefail
build=${1:-build}
out=${2:-out/bench-mixer}
shift $(( $# > 2 ? 2 : $# )) || true
demcal="$build/bin/demcal"
[ -x "$demcal" ] || { echo "no $demcal: build the demcal target first" >&2; exit 2; }
mkdir -p "$out"
for pair in "P_5 W_6 dry" "P_32 B_30 wet"; do
  set -- $pair "$@"
  a=$1; b=$2; tag=$3; shift 3
  start=$(date +%s)
  "$demcal" simulate mixer --materials "$a" "$b" --fidelity quick --out "$out/$tag" "$@" \
    > "$out/$tag.log" 2>&1 || { echo "$tag run failed: see $out/$tag.log" >&2; exit 1; }
  end=$(date +%s)
  python3 - "$out/$tag/summary.json" "$tag" "$((end - start))" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]}: {j['powder_a']['name']} + {j['powder_b']['name']}, "
      f"{j['powder_a']['pairs']} + {j['powder_b']['pairs']} pairs, fill {j['fill_level_percent']:.1f} %, "
      f"{j['steps']} steps, wall {j['wall_time_s']:.0f} s (process {sys.argv[3]} s)")
for p in j["phases"]:
    print(f"  {p['name']:<10} {p['sim_time_s']:8.3f} s simulated {p['wall_time_s']:8.1f} s wall")
for s in j["stops"]:
    print(f"  t = {s['t_s']:5.2f} s: RSD whole {s['rsd_whole']['rsd']}, central "
          f"{s['rsd_central']['rsd']}, chroma {s['rsd_chroma']}")
PY
done
