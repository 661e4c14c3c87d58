#!/usr/bin/env bash
# The diagnosis of the bundled synthetic twins (docs/truth.md, "Twins"; docs/diagnosis.md, "The
# bundled twins"): for each mixing pair, `demcal diagnose` on the pair's bundled files alone, as
# a user would diagnose the seed's data: it calibrates both powders on E_T at 100 mm/s and the
# bulk density (exactly as `demcal calibrate --material M` does, so a stored calibrate campaign
# of the same data is reused), predicts every held-out observation (the other tip speeds, the
# E_f segments, every mixing reading) and says where the calibrated model misses them.
#
#   bench/diagnosis/twins.sh [BUILD_DIR] [PAIR ...]      PAIR: dry (P_5 + W_6), wet (P_32 + B_30)
#
# Resumable: every simulation is stored as it finishes in TWINS_STORE (default
# bench/diagnosis/stores/twins_quick.sqlite), so the diagnosis can run across several sittings
# and a finished one recomputes nothing. Cost at the quick preset on 2 cores: the two
# calibrations (about 35 minutes each), then per powder TWINS_REPLICAS FT4 tests at each of the
# four tip speeds (about 45 core-minutes per replica, 30 of them at 10 mm/s) and the in-tolerance
# samples, and per pair TWINS_REPLICAS mixing runs of the truths' 30 s schedule (about 50
# core-minutes each for the dry pair, 25 for the wet): several core-hours per pair.
#
# The twins were generated at the quick preset, so a quick-preset model has no discretisation
# error against them: u_num is 0 (TWINS_U_NUM). At a coarser preset the preset's own u_num per
# observable (docs/diagnosis.md, "u_num": at micro the change from micro to quick) is the right
# one: TWINS_U_NUM=preset leaves --u-num out.
#
# Environment: TWINS_STORE, TWINS_FIDELITY (quick), TWINS_REPLICAS (2), TWINS_JOBS (2: runs at a
# time), TWINS_CANDIDATES (diagnose --candidates; default none: part 1 only, where the gap lies;
# "all" runs part 2 over the whole effect library), TWINS_ARGS (more diagnose options; e.g.
# "--calibration ID,ID" diagnoses with the powders' stored calibrations instead of calibrating:
# copy bench/campaign/stores/reach_PRESET.sqlite to TWINS_STORE, whose calibrations table lists
# them, and their in-tolerance sets give u_input and the identifiability table).
# Writes out/twins_diagnosis/PAIR/{diagnosis.json,report.md,...} and prints each summary.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
shift || true
pairs=("$@")
if [ ${#pairs[@]} -eq 0 ]; then pairs=(dry wet); fi
demcal="$build/bin/demcal"
[ -x "$demcal" ] || { echo "no $demcal: build the demcal target first" >&2; exit 2; }
store=${TWINS_STORE:-bench/diagnosis/stores/twins_quick.sqlite}
candidates=${TWINS_CANDIDATES:-none}
candidate_args=()
[ "$candidates" != all ] && candidate_args=(--candidates "$candidates")
extra=()
# shellcheck disable=SC2206 # options, one per word
[ -n "${TWINS_ARGS:-}" ] && extra=($TWINS_ARGS)
mkdir -p "$(dirname "$store")"
status=0
for pair in "${pairs[@]}"; do
  case "$pair" in
    dry) materials=(P_5 W_6) experiment=dry_P_5_W_6 ;;
    wet) materials=(P_32 B_30) experiment=wet_P_32_B_30 ;;
    *) echo "unknown pair $pair (dry or wet)" >&2; exit 2 ;;
  esac
  out=out/twins_diagnosis/$pair
  # The pair's bundled files alone: diagnose reads every material of --data.
  rm -rf "$out/data"
  mkdir -p "$out/data/materials" "$out/data/mixing"
  for m in "${materials[@]}"; do cp "experiments/data/materials/$m.json" "$out/data/materials/"; done
  cp "experiments/data/mixing/$experiment.json" "$out/data/mixing/"
  start=$(date +%s)
  rc=0
  u_num_args=(--u-num "${TWINS_U_NUM:-0}")
  [ "${TWINS_U_NUM:-}" = preset ] && u_num_args=()
  "$demcal" diagnose --data "$out/data" --fidelity "${TWINS_FIDELITY:-quick}" \
    --jobs "${TWINS_JOBS:-2}" --replicas "${TWINS_REPLICAS:-2}" "${u_num_args[@]}" \
    --db "$store" --out "$out" \
    "${candidate_args[@]}" "${extra[@]}" > "$out/diagnose.log" 2>&1 || rc=$?
  echo "== $pair ($experiment): diagnose exit status $rc, $(( $(date +%s) - start )) s wall"
  tail -n 40 "$out/diagnose.log"
  [ "$rc" -eq 0 ] || status=1
done
exit $status
