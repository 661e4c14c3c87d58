#!/usr/bin/env bash
# The validation suite of the diagnosis (docs/diagnosis.md, "Validation on data whose effect is
# withheld"): for each truth case in bench/diagnosis/cases/, `demcal synth` generates a dataset
# under an opaque name (case_<hash>.json) with a neutral "source" on every number, so that nothing
# in what `demcal diagnose` reads names the truth; diagnose then runs on it without the
# truth, with the materials' bundled parameter sets as the calibrated model (the truths perturb
# exactly those), and the script scores what it says against the truth it was not told:
#   - null: no significant gap (no false alarm);
#   - one effect of the library: that effect ranked first (top-1) and the verdict;
#   - two_effects: both effects named;
#   - out_of_library (a truth-only perturbation): not_explained.
#
#   bench/diagnosis/run.sh [CASE ...]        default: every case, in alphabetical order
#
# The cases are read from DEMCAL_BENCH_CASES (default bench/diagnosis/cases; CI's smaller
# variants are in tests/diagnosis/cases).
#
# Resumable: every simulation (the truth's and the diagnosis's) is stored in WORK/*.sqlite as
# it finishes, so the suite can run across several sittings; a finished case recomputes
# nothing. The data are generated at the truths' preset (micro, overridden by
# DEMCAL_BENCH_FIDELITY) and diagnosed at the same one, so the model has no discretisation
# error against its data: u_num is 0 (--u-num 0).
#
# Where effects are named, the predicted shrink (part 2's test-part gaps, 1 - rms after / rms
# before) is compared with the realised one: the diagnosed model scored against a second dataset
# from the same truth with new noise and new simulation seeds (DEMCAL_BENCH_REALISED=0 skips it).
#
# Environment: DEMCAL (default build/bin/demcal), DEMCAL_BENCH_CASES, DEMCAL_BENCH_WORK (default
# bench/diagnosis/stores, whose *.sqlite git keeps: a sitting's runs survive a fresh checkout
# once committed), DEMCAL_BENCH_FIDELITY, DEMCAL_BENCH_JOBS (simulations at a time, default
# 2), DEMCAL_BENCH_CANDIDATES (diagnose --candidates; default: every candidate effect),
# DEMCAL_BENCH_DIAGNOSE_ARGS (more diagnose options, e.g. --no-base-refit), DEMCAL_BENCH_RESULTS
# (the results file, default WORK/results.md: two runs of the script sharing WORK and its stores
# name different ones).
# Writes the results file (one row per case) and prints it.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
demcal=${DEMCAL:-$root/build/bin/demcal}
work=${DEMCAL_BENCH_WORK:-$root/bench/diagnosis/stores}
jobs=${DEMCAL_BENCH_JOBS:-2}
# Seeds per predicted condition: u_seed is a sample sd with replicas - 1 degrees of freedom,
# which the tests account for (docs/diagnosis.md, "Estimated uncertainties"): with 4 replicas
# they keep their level but miss gaps of several u_seed; with 8 they are at alpha and sharp.
replicas=${DEMCAL_BENCH_REPLICAS:-8}
cases_dir=${DEMCAL_BENCH_CASES:-$root/bench/diagnosis/cases}
mkdir -p "$work"
cases=("$@")
if [ ${#cases[@]} -eq 0 ]; then
  for f in "$cases_dir"/*.json; do cases+=("$(basename "$f" .json)"); done
fi
fidelity_args=()
[ -n "${DEMCAL_BENCH_FIDELITY:-}" ] && fidelity_args=(--fidelity "$DEMCAL_BENCH_FIDELITY")
candidate_args=()
[ -n "${DEMCAL_BENCH_CANDIDATES:-}" ] && candidate_args=(--candidates "$DEMCAL_BENCH_CANDIDATES")
extra_args=()
# shellcheck disable=SC2206 # options, one per word
[ -n "${DEMCAL_BENCH_DIAGNOSE_ARGS:-}" ] && extra_args=($DEMCAL_BENCH_DIAGNOSE_ARGS)

results=${DEMCAL_BENCH_RESULTS:-$work/results.md}
{
  echo "| case | truth's effects | verdict | named | top-1 | score | expected | right | shrink predicted | shrink realised | within 20 % | wall [s] |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
} > "$results"
for c in "${cases[@]}"; do
  truth="$cases_dir/$c.json"
  [ -f "$truth" ] || { echo "no case $c ($truth)" >&2; exit 2; }
  # Opaque to the analysis, and the same for a case whichever cases a run names (its stores).
  opaque="case_$(printf %s "$c" | sha1sum | cut -c1-8)"
  start=$(date +%s)
  # The dataset as the analysis sees it: an opaque file name, and a neutral "source" on every
  # number (the format requires one; synth's default would name the truth file).
  "$demcal" synth --truth "$truth" --out "$work/$opaque.json" "${fidelity_args[@]}" \
    --source "validation data" --jobs "$jobs" --db "$work/$c.truth.sqlite" \
    > "$work/$c.synth.log" 2>&1
  fidelity=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1])).get('fidelity','quick'))" "$truth")
  [ -n "${DEMCAL_BENCH_FIDELITY:-}" ] && fidelity=$DEMCAL_BENCH_FIDELITY
  stroke=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1])).get('ft4',{}).get('stroke_mm',70))" "$truth")
  # The calibrated model: each material's bundled parameter set (what the truths perturb).
  params=""
  for m in $(python3 -c "import json,sys; print(' '.join(json.load(open(sys.argv[1]))['powders']))" "$truth"); do
    python3 -c "import json,sys; json.dump(json.load(open(sys.argv[1]))['dem_parameters'], open(sys.argv[2],'w'))" \
      "$root/experiments/data/materials/$m.json" "$work/$opaque.$m.params.json"
    params+="${params:+,}$m=$work/$opaque.$m.params.json"
  done
  "$demcal" diagnose --data "$work/$opaque.json" --parameters "$params" --fidelity "$fidelity" \
    --stroke "$stroke" --u-num 0 --replicas "$replicas" --jobs "$jobs" --db "$work/$opaque.sqlite" \
    --out "$work/$opaque.diagnosis" "${candidate_args[@]}" "${extra_args[@]}" \
    > "$work/$opaque.log" 2>&1
  # The realised shrink: a second dataset from the same truth with new noise and new simulation
  # seeds (synth --seed: the truth's seed + 1), on which the calibrated model and the diagnosed
  # one (DIR/model/: the named effects at their fitted parameters, the base factors refitted)
  # are scored by part 1 alone. The calibrated model's runs are those of the first diagnosis
  # (same sets, same seeds, same store); the diagnosed model's are new.
  realised="-"
  named=$(python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]))['effects_named']))" \
    "$work/$opaque.diagnosis/diagnosis.json")
  if [ "${DEMCAL_BENCH_REALISED:-1}" != 0 ] && [ "$named" -gt 0 ]; then
    seed2=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1])).get('seed', 1) + 1)" "$truth")
    "$demcal" synth --truth "$truth" --seed "$seed2" --out "$work/${opaque}_2.json" \
      "${fidelity_args[@]}" --source "validation data" --jobs "$jobs" --db "$work/$c.truth.sqlite" \
      > "$work/$c.synth2.log" 2>&1
    model_params=$(python3 -c "import json,sys; m=json.load(open(sys.argv[1]))['model']['parameters']; print(','.join('%s=%s' % kv for kv in sorted(m.items())))" \
      "$work/$opaque.diagnosis/diagnosis.json")
    for which in before2 after2; do
      if [ "$which" = before2 ]; then model_args=(--parameters "$params")
      else model_args=(--parameters "$model_params" --effects "$work/$opaque.diagnosis/model/effects.json"); fi
      "$demcal" diagnose --data "$work/${opaque}_2.json" "${model_args[@]}" --fidelity "$fidelity" \
        --stroke "$stroke" --u-num 0 --replicas "$replicas" --jobs "$jobs" --db "$work/$opaque.sqlite" \
        --out "$work/$opaque.$which" --candidates none > "$work/$opaque.$which.log" 2>&1
    done
    realised="$work/$opaque"
  fi
  wall=$(($(date +%s) - start))
  python3 - "$truth" "$work/$opaque.diagnosis/diagnosis.json" "$c" "$wall" "$realised" >> "$results" <<'PY'
import json, math, sys
truth = json.load(open(sys.argv[1])); d = json.load(open(sys.argv[2]))
case, wall, realised = sys.argv[3], sys.argv[4], sys.argv[5]

def rms(gaps):
    return math.sqrt(sum(g * g for g in gaps) / len(gaps)) if gaps else float("nan")

def shrink(before, after):
    # 1 - rms(gap after) / rms(gap before) over the same groups: the fraction of the gap removed.
    b = {g["group"]: g["gap"] for g in before}; a = {g["group"]: g["gap"] for g in after}
    common = sorted(set(b) & set(a))
    return 1.0 - rms([a[k] for k in common]) / rms([b[k] for k in common]) if common else float("nan")

# Predicted: part 2's test-part gaps (each group with the effects fitted on the other groups).
predicted = shrink(d["part2"]["selection"]["baseline"], d["part2"]["selection"]["final_gaps"]) \
    if d.get("part2") and d["part2"]["selection"]["selected"] else float("nan")
real = float("nan")
if realised != "-":
    before2 = json.load(open(realised + ".before2/diagnosis.json"))["groups"]
    after2 = json.load(open(realised + ".after2/diagnosis.json"))["groups"]
    real = shrink(before2, after2)
fmt = lambda x: "-" if math.isnan(x) else "%.0f %%" % (100 * x)
within = "-" if math.isnan(predicted) or math.isnan(real) else \
    ("yes" if abs(predicted - real) <= 0.2 * abs(real) else "no")
effects = sorted(truth.get("effects", {}))
named = d.get("effects_named", [])
ranking = d.get("ranking", [])
top = ranking[0]["effect"] if ranking else "-"
score = "%.3g +- %.2g" % (ranking[0]["score"], ranking[0]["score_sd"]) if ranking else "-"
verdict = d["verdict"]
if not effects:
    expected, right = "no_significant_gap", verdict == "no_significant_gap"
elif case == "out_of_library":
    expected, right = "not_explained", verdict == "not_explained"
elif len(effects) > 1:
    expected, right = "both named", set(effects) <= set(named)
else:
    expected, right = "top-1 " + effects[0], top == effects[0]
print("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
    case, ", ".join(effects) or "none", verdict, ", ".join(named) or "-", top, score, expected,
    "yes" if right else "no", fmt(predicted), fmt(real), within, wall))
PY
  tail -n 1 "$results"
done
cat "$results"
