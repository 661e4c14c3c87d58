#!/usr/bin/env bash
# Regenerates the synthetic twins bundled in experiments/data from the truth files here
# (docs/truth.md, "Twins"): each truth's dataset goes to out/twins/NAME.json and replaces the
# measurements of the bundled material files and the bundled mixing files it names; each
# baseline (baseline/NAME.json, the model the seed calibrated) writes its noise-free mixing
# prediction to baseline/NAME.prediction.json, which the relations test compares with the twins.
#   bash experiments/truth/regenerate.sh [BUILD_DIR] [TRUTH ...]
# Default: every truth file here and in baseline/, build/. Deterministic: the same binary and
# truth give the same files bit for bit. Cost at the quick preset: about 45 core-minutes per
# powder (30 of them the 10 mm/s test, 80 s of simulated time) and 10 per mixing experiment,
# about 5.5 core-hours in all; the truths run in parallel, each with TWIN_JOBS simulations at a
# time (default 1). Resumable: each truth's simulations are stored in
# experiments/truth/stores/NAME.sqlite as they finish (synth --db; TWIN_STORE_DIR moves them), so
# an interrupted regeneration run again computes only what is missing, and a finished one
# recomputes nothing. The stores are part of the repository: they are the record of every
# simulation behind the bundled twins, and a regeneration that spans several sittings resumes
# from them. Delete them (or point TWIN_STORE_DIR at an empty folder) to regenerate from scratch.
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
shift || true
named=("$@")
if [ ${#named[@]} -eq 0 ]; then named=(experiments/truth/*.json experiments/truth/baseline/*.json); fi
# A baseline's prediction sits next to it and is output, not a truth (also when a glob names it).
truths=()
for t in "${named[@]}"; do
  case "$t" in *.prediction.json) ;; *) truths+=("$t") ;; esac
done
stores=${TWIN_STORE_DIR:-experiments/truth/stores}
mkdir -p out/twins "$stores"
pids=()
for t in "${truths[@]}"; do
  name=$(basename "$t" .json)
  case "$t" in
    */baseline/*) what=(--out "$(dirname "$t")/$name.prediction.json") ;;
    *) what=(--out "out/twins/$name.json"
             --source "synthetic twin, not a measurement: demcal synth --truth $t --update experiments/data (quick preset; experiments/truth/regenerate.sh, docs/truth.md)"
             --update experiments/data) ;;
  esac
  (
    start=$(date +%s)
    "$build/bin/demcal" synth --truth "$t" --threads 1 --jobs "${TWIN_JOBS:-1}" \
      --db "$stores/$name.sqlite" "${what[@]}" > "out/twins/$name.log" 2>&1
    echo "$name: $(( $(date +%s) - start )) s wall" >> "out/twins/$name.log"
  ) &
  pids+=($!)
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=1; done
tail -n 3 out/twins/*.log
exit $status
