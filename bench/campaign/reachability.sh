#!/usr/bin/env bash
# Whether the bundled target of every material is reachable at a preset (docs/calibrate.md,
# "Bundled targets"): `demcal calibrate --material M --fidelity PRESET` for each of the six
# materials, with calibrate's defaults (PB-12, linear, COBYLA, 3 rounds of refinement, 3 %), one
# store per preset in bench/campaign/stores/reach_PRESET.sqlite, so that an interrupted check
# resumes and a finished one recomputes nothing. A target is reachable when the campaign
# converges: calibrate exits 0 with its verified error within the tolerance. Prints one table row
# per material and preset and writes them to out/reachability/results.md.
#   bench/campaign/reachability.sh [BUILD_DIR] [PRESET ...]      (default: micro)
# REACH_MATERIALS="P_32 P_5" checks only those; REACH_STORE_DIR moves the stores; REACH_ARGS
# adds calibrate options (e.g. "--replicates 4" at micro, whose seed scatter exceeds 3 %).
# Cost on 2 cores: about 5 minutes per material at micro, about 35 at quick.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
shift || true
presets=("$@")
if [ ${#presets[@]} -eq 0 ]; then presets=(micro); fi
demcal="$build/bin/demcal"
[ -x "$demcal" ] || { echo "no $demcal: build the demcal target first" >&2; exit 2; }
out=out/reachability
stores=${REACH_STORE_DIR:-bench/campaign/stores}
mkdir -p "$out" "$stores"
extra=()
[ -n "${REACH_ARGS:-}" ] && read -r -a extra <<<"$REACH_ARGS"
materials=()
for f in experiments/data/materials/*.json; do materials+=("$(basename "$f" .json)"); done
# shellcheck disable=SC2206 # names, one per word
[ -n "${REACH_MATERIALS:-}" ] && materials=($REACH_MATERIALS)
results="$out/results.md"
{
  echo "| material | preset | target E_T mJ | target bulk density kg/m^3 | verified error | runs | reachable | wall s |"
  echo "|---|---|---|---|---|---|---|---|"
} > "$results"
status=0
for preset in "${presets[@]}"; do
  for m in "${materials[@]}"; do
    log="$out/$m.$preset.log"
    start=$(date +%s)
    rc=0
    "$demcal" calibrate --material "$m" --fidelity "$preset" "${extra[@]}" \
      --db "$stores/reach_$preset.sqlite" --out "$out/$m.$preset" > "$log" 2>&1 ||
      rc=$?
    wall=$(($(date +%s) - start))
    # 0: converged; 1: every round ran without reaching the tolerance; anything else is an error.
    if [ "$rc" -gt 1 ]; then
      echo "calibrate $m at $preset failed (exit $rc): see $log" >&2
      exit 1
    fi
    [ "$rc" -eq 0 ] || status=1
    python3 - "$m" "$preset" "$rc" "$wall" "$log" >> "$results" <<'PY'
import re, sys
m, preset, rc, wall, log = sys.argv[1:]
text = open(log).read()
err = re.findall(r"^verified error: (.*)$", text, re.M)
runs = re.findall(r"^campaign .*?: (\d+) runs \(", text, re.M)
et = re.search(r"E_T = ([0-9.]+) mJ at 100 mm/s", text)
rho = re.search(r"bulk density = ([0-9.]+) kg/m\^3", text)
print("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
    m, preset, et.group(1) if et else "-", rho.group(1) if rho else "-",
    err[-1] if err else "-", runs[-1] if runs else "-", "yes" if rc == "0" else "no", wall))
PY
    tail -n 1 "$results"
  done
done
exit $status
