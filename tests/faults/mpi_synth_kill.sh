#!/usr/bin/env bash
# `demcal synth --executor mpi --db` under mpirun with 3 ranks, a worker rank killed with SIGKILL
# once two simulations are committed (docs/cluster.md): Open MPI ends the job; the same command
# again recomputes only the simulations that were in flight or not started, serves the others
# from the store, and writes exactly the dataset of an uninterrupted local synth.
#
#   tests/faults/mpi_synth_kill.sh      (about 1 minute on 2 cores at the micro preset)
#
# Environment: DEMCAL (default build/bin/demcal), MPIRUN (default mpirun), DEMCAL_FAULT_KEEP=1.
# Prints the store before and after the rerun; exits 1 on the first check that fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
demcal=${DEMCAL:-$root/build/bin/demcal}
mpirun=${MPIRUN:-mpirun}
work=$(mktemp -d)
[ "${DEMCAL_FAULT_KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
cd "$work"
cat > truth.json <<'JSON'
{"format": "demcal-truth", "schema_version": 1, "name": "kill_micro", "fidelity": "micro",
 "seed": 5, "effects": {"rate_dependence": {"exponent": 0.6}},
 "powders": {"P_5": {}, "W_6": {}},
 "ft4": {"tip_speeds_mm_s": [100, 50], "repeats": 2, "stroke_mm": 15},
 "mixing": [{"experiment": "dry_P_5_W_6", "stops_s": [0, 0.5]}]}
JSON
fail() { echo "FAIL: $*" >&2; exit 1; }
sql() { sqlite3 s.sqlite "$1"; }
"$demcal" synth --truth truth.json --out reference.json --jobs 2 > reference.out 2>&1 ||
  fail "the local synth failed"
mpi=("$mpirun" --oversubscribe --allow-run-as-root --mca btl_vader_single_copy_mechanism none
     -np 3 "$demcal" synth --truth truth.json --out mpi.json --jobs 1 --executor mpi --db s.sqlite)
"${mpi[@]}" > first.out 2> first.err &
launcher=$!
done_at_kill=0
for _ in $(seq 1 600); do
  sleep 0.2
  done_at_kill=$(sql "select count(*) from runs where status = 'done'" 2> /dev/null || echo 0)
  [ "${done_at_kill:-0}" -ge 2 ] && break
done
[ "$done_at_kill" -ge 2 ] || fail "no two simulations were committed within 2 minutes"
worker=""
for p in $(pgrep -P "$launcher"); do
  tr '\0' '\n' < "/proc/$p/environ" | grep -qx "OMPI_COMM_WORLD_RANK=1" && worker=$p
done
[ -n "$worker" ] || fail "rank 1 not found"
kill -9 "$worker"
rc=0
wait "$launcher" || rc=$?
[ "$rc" -ne 0 ] || fail "the job survived the death of a rank"
echo "killed rank 1 with $done_at_kill simulations committed; mpirun exit status $rc"
echo "store after the kill (id|status|attempts|ended_at):"
sql "select id, status, attempts, ended_at from runs order by id" | tee after_kill.txt
"${mpi[@]}" > second.out 2> second.err || fail "the rerun failed: $(tail -3 second.err)"
echo "store after the rerun:"
sql "select id, status, attempts, ended_at from runs order by id" | tee after_rerun.txt
grep "simulations served from it" second.out
# Every simulation done at the kill is untouched (same attempt and end time); the rest are done.
while IFS='|' read -r id status attempts ended; do
  [ "$status" = done ] || continue
  grep -qx "$id|done|$attempts|$ended" after_rerun.txt || fail "run $id was recomputed"
done < after_kill.txt
[ "$(sql "select count(*) from runs where status != 'done'")" = 0 ] || fail "runs left undone"
[ "$(sql "select count(*) from runs")" = "$(wc -l < after_kill.txt)" ] || fail "runs duplicated"
committed=$(grep -c "|done|" after_kill.txt)
grep -q "store s.sqlite: $committed of" second.out || fail "the rerun did not serve the committed runs"
cmp -s mpi.json reference.json || fail "the resumed dataset differs from the local one"
echo "OK: the resumed MPI synth recomputed only the lost simulations; its dataset is the local one"
