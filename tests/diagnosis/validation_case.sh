#!/usr/bin/env bash
# One case of the diagnosis validation suite (bench/diagnosis/run.sh, docs/diagnosis.md,
# "Validation on data whose effect is withheld") as a CI test: the case's data are synthesised
# in a fresh directory, diagnosed without the truth, and the test fails unless the diagnosis
# says what the truth implies (the results row's "right" column). CI runs the null,
# rate_dependence and out_of_library cases of tests/diagnosis/cases (the suite's truths at a
# smaller design) with the candidates rate_dependence,wall_adhesion (docs/diagnosis.md, "In CI").
#   tests/diagnosis/validation_case.sh CASE
# Environment: DEMCAL (the executable), DEMCAL_BENCH_CASES, DEMCAL_BENCH_CANDIDATES,
# DEMCAL_BENCH_DIAGNOSE_ARGS, DEMCAL_BENCH_REPLICAS (as run.sh).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
case_name=${1:?usage: validation_case.sh CASE}
work=$(mktemp -d "${TMPDIR:-/tmp}/demcal-validation-$case_name.XXXXXX")
trap 'rm -rf "$work"' EXIT
if ! DEMCAL_BENCH_WORK="$work" bash "$root/bench/diagnosis/run.sh" "$case_name" > "$work/run.out" 2>&1; then
  cat "$work/run.out"
  for f in "$work"/*.log; do echo "== $f"; tail -n 20 "$f"; done
  exit 1
fi
row=$(grep "^| $case_name |" "$work/results.md")
echo "$row"
# The columns: case, truth's effects, verdict, named, top-1, score, expected, right, shrink
# predicted, shrink realised, within 20 %, wall.
right=$(printf '%s\n' "$row" | awk -F'|' '{gsub(/ /, "", $9); print $9}')
if [ "$right" != "yes" ]; then
  echo "validation case $case_name: the diagnosis is not what the truth implies" >&2
  for f in "$work"/*.log; do echo "== $f"; tail -n 30 "$f"; done
  exit 1
fi
