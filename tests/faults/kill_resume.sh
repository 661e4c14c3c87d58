#!/usr/bin/env bash
# Kills calibration campaigns with SIGKILL at random times and restarts them with the same command
# until they finish, then compares each store with that of the same campaign run without
# interruption (docs/reliability.md):
#   - no completed run lost: every run found done after a kill is still done, never recomputed
#     (its ended_at is unchanged), and each row was computed once per attempt (the simulator's
#     trace has one line per attempt);
#   - none duplicated: the runs, their responses (bit for bit), the surrogates and the
#     calibrations are exactly the uninterrupted campaign's, and so is the last line,
#     "verified error: X %".
#
#   tests/faults/kill_resume.sh [N]      N kills of analytic campaigns (default 20)
#
# The analytic campaigns (sleep_s 0.1 s per run, 2 runs at a time, three rounds) are killed
# during a run, a commit, the fits or the optimisation, wherever the random time falls; each kill
# is classified by what the store shows right after it. When a campaign finishes before N kills,
# the next one (another seed, in the same store) takes the rest. Then the DEM part: `demcal
# calibrate --material P_32 --fidelity micro` killed DEMCAL_FAULT_DEM_KILLS times (default 3; 0
# skips it; about 15 minutes on 2 cores): every other start after it committed a run, at a random
# time of the next, the others 0.2-8 s after they started (opening the store, marking interrupted
# runs, planning, the first runs).
#
# Environment: DEMCAL (the executable; default build/bin/demcal), DEMCAL_FAULT_SEED (the random
# seed; default: the time), DEMCAL_FAULT_DEM_KILLS, DEMCAL_FAULT_JOBS (runs at a time; default 2),
# DEMCAL_FAULT_KEEP=1 (keep the work directory).
# Prints the counts; exits 1 on the first check that fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
demcal=${DEMCAL:-$root/build/bin/demcal}
kills=${1:-20}
dem_kills=${DEMCAL_FAULT_DEM_KILLS:-3}
jobs=${DEMCAL_FAULT_JOBS:-2}
seed=${DEMCAL_FAULT_SEED:-$(date +%s)}
RANDOM=$seed
work=$(mktemp -d "${TMPDIR:-/tmp}/demcal-kill-resume.XXXXXX")
if [ "${DEMCAL_FAULT_KEEP:-0}" = "1" ]; then
  echo "kill_resume: work directory $work (kept)"
else
  trap 'rm -rf "$work"' EXIT
fi
command -v sqlite3 >/dev/null || { echo "kill_resume: needs sqlite3 (apt-get install sqlite3)" >&2; exit 2; }
[ -x "$demcal" ] || { echo "kill_resume: no executable $demcal (build first, or set DEMCAL)" >&2; exit 2; }
echo "kill_resume: $kills kills, random seed $seed, $demcal"

fail() {
  echo "kill_resume: FAILED: $*" >&2
  exit 1
}

q() { sqlite3 -batch -noheader "$@"; }

# Sleeps a random time of lo..hi milliseconds.
random_sleep() {
  local ms=$(($1 + RANDOM % ($2 - $1 + 1)))
  sleep "$(printf '%d.%03d' $((ms / 1000)) $((ms % 1000)))"
}

# The analytic seed workflow (examples/calibration/analytic_seed.json) with a 1 % tolerance, so
# that it refines twice, and an artificial 0.1 s per run; its runs are traced.
campaign_file() { # seed trace_file
  cat <<EOF
{
  "name": "kill-resume-$1",
  "simulator": {
    "kind": "analytic", "fidelity": "exact", "material": "synthetic",
    "sleep_s": 0.1, "trace_file": "$2",
    "offsets": {"mu_pp": 0.6, "e": 0.4, "rho_s": 1500},
    "scales": {"mu_pp": 0.3, "e": 0.2, "rho_s": 500},
    "responses": {
      "E_T": {"constant": 120, "noise_sd": 0.5, "terms": [
        {"of": ["mu_pp"], "coefficient": 25}, {"of": ["e"], "coefficient": -6},
        {"of": ["rho_s"], "coefficient": 18}, {"of": ["mu_pp", "mu_pp"], "coefficient": 4},
        {"of": ["mu_pp", "e"], "coefficient": 2}]},
      "bulk_density": {"constant": 640, "noise_sd": 1.0, "terms": [
        {"of": ["rho_s"], "coefficient": 210}, {"of": ["mu_pp"], "coefficient": -15}]}}
  },
  "factors": [
    {"name": "e", "low": 0.2, "high": 0.6}, {"name": "mu_pp", "low": 0.3, "high": 0.9},
    {"name": "chi", "low": 0.2, "high": 1.0}, {"name": "psi", "low": 0.2, "high": 1.0},
    {"name": "f0", "low": -0.005, "high": -0.0001},
    {"name": "surface_energy", "low": 0.001, "high": 0.1, "scale": "log"},
    {"name": "rho_s", "low": 1000, "high": 2000}
  ],
  "derived": [
    {"name": "mu_pg", "kind": "product", "operands": ["chi", "mu_pp"], "ratio_max": 1},
    {"name": "mu_pb", "kind": "product", "operands": ["psi", "mu_pp"], "ratio_max": 1}
  ],
  "design": "pb12", "surrogate": "linear", "optimizer": "cobyla",
  "targets": [{"response": "E_T", "measured": 131.0, "weight": 1},
              {"response": "bulk_density", "measured": 700.0, "weight": 1}],
  "tolerance": 1, "refine": 2, "seed": $1, "on_failure": "continue"
}
EOF
}

# What a store holds of one campaign, in a form two stores can be compared in: its runs by
# configuration hash with status and every response, its surrogates and calibrations in order.
# Row ids and times differ between stores and are left out.
fingerprint() { # store campaign_name
  q "$1" "
    SELECT 'campaign', status FROM campaigns WHERE name = '$2';
    SELECT 'run', r.config_hash, r.status, coalesce(r.reason, ''),
           (SELECT group_concat(x.name || '=' || coalesce(quote(x.value), x.curve), ';')
              FROM (SELECT * FROM responses WHERE run_id = r.id ORDER BY name) x)
      FROM runs r JOIN campaign_runs m ON m.run_id = r.id
      JOIN campaigns c ON c.id = m.campaign_id AND c.name = '$2'
      ORDER BY r.config_hash;
    SELECT 'surrogate', s.type, s.coefficients FROM surrogates s
      JOIN campaigns c ON c.id = s.campaign_id AND c.name = '$2' ORDER BY s.id;
    SELECT 'calibration', k.optimiser, k.optimum, k.predicted, quote(k.error), k.status
      FROM calibrations k JOIN campaigns c ON c.id = k.campaign_id AND c.name = '$2'
      ORDER BY k.id;"
}

# Runs of one campaign that are done, as "id ended_at" lines.
done_runs() { # store campaign_name
  q "$1" "SELECT r.id || ' ' || r.ended_at FROM runs r JOIN campaign_runs m ON m.run_id = r.id
          JOIN campaigns c ON c.id = m.campaign_id AND c.name = '$2' WHERE r.status = 'done'" \
    2>/dev/null || true
}

# Checks the killed-and-resumed campaign against its uninterrupted run. Arguments: store,
# reference store, campaign name, last stdout line of each, file of "id ended_at" lines seen done
# after the kills, trace file (empty: no trace).
compare() {
  local store=$1 ref=$2 name=$3 last=$4 ref_last=$5 seen=$6 trace=$7
  [ "$(q "$store" 'PRAGMA integrity_check')" = "ok" ] || fail "$name: integrity_check of $store"
  fingerprint "$store" "$name" >"$work/a.txt"
  fingerprint "$ref" "$name" >"$work/b.txt"
  if ! cmp -s "$work/a.txt" "$work/b.txt"; then
    diff "$work/a.txt" "$work/b.txt" | head -20 >&2
    fail "$name: the store differs from the uninterrupted campaign's"
  fi
  [ "$last" = "$ref_last" ] || fail "$name: last line \"$last\", uninterrupted \"$ref_last\""
  local lost=0
  while read -r id ended; do
    local now
    now=$(q "$store" "SELECT status || ' ' || ended_at FROM runs WHERE id = $id")
    [ "$now" = "done $ended" ] || lost=$((lost + 1))
  done < <(sort -u "$seen")
  [ "$lost" -eq 0 ] || fail "$name: $lost runs done at a kill were lost or recomputed"
  local runs distinct attempts
  runs=$(q "$store" "SELECT count(*) FROM runs r JOIN campaign_runs m ON m.run_id = r.id
                      JOIN campaigns c ON c.id = m.campaign_id AND c.name = '$name'")
  distinct=$(q "$store" "SELECT count(DISTINCT r.config_hash) FROM runs r
                          JOIN campaign_runs m ON m.run_id = r.id
                          JOIN campaigns c ON c.id = m.campaign_id AND c.name = '$name'")
  [ "$runs" -eq "$distinct" ] || fail "$name: $((runs - distinct)) duplicated runs"
  attempts=$(q "$store" "SELECT sum(r.attempts) FROM runs r JOIN campaign_runs m
                          ON m.run_id = r.id JOIN campaigns c ON c.id = m.campaign_id
                          AND c.name = '$name'")
  if [ -n "$trace" ]; then
    local traced
    traced=$(wc -l <"$trace")
    [ "$traced" -eq "$attempts" ] ||
      fail "$name: the simulator ran $traced times for $attempts attempts on the rows"
  fi
  echo "$runs $attempts $(sort -u "$seen" | wc -l)"
}

# ---- analytic campaigns ------------------------------------------------------------------------
store=$work/killed.sqlite
killed_total=0 in_run_total=0 between_total=0 startup_total=0 restarts_total=0 campaigns=0
while [ "$killed_total" -lt "$kills" ]; do
  campaigns=$((campaigns + 1))
  name=kill-resume-$campaigns
  trace=$work/trace-$campaigns.txt
  : >"$trace"
  campaign_file "$campaigns" "$trace" >"$work/c$campaigns.json"
  : >"$work/seen.txt"
  k=0 in_run=0 between=0 startup=0 starts=0
  while :; do
    starts=$((starts + 1))
    "$demcal" campaigns run --config "$work/c$campaigns.json" --db "$store" --jobs "$jobs" \
      >"$work/out.txt" 2>"$work/err.txt" &
    pid=$!
    if [ "$killed_total" -lt "$kills" ]; then
      random_sleep 100 1200
      if kill -9 "$pid" 2>/dev/null; then
        wait "$pid" 2>/dev/null || true
        k=$((k + 1))
        killed_total=$((killed_total + 1))
        if [ ! -s "$store" ] || [ -z "$(q "$store" "SELECT id FROM campaigns WHERE name = '$name'" 2>/dev/null)" ]; then
          startup=$((startup + 1)) # before the campaign row existed
        elif [ "$(q "$store" "SELECT count(*) FROM runs WHERE status = 'running'")" -gt 0 ]; then
          in_run=$((in_run + 1)) # a claimed run was in flight
        else
          between=$((between + 1)) # between runs: a commit, a fit, the optimiser, start-up
        fi
        done_runs "$store" "$name" >>"$work/seen.txt"
        continue
      fi
    fi
    rc=0
    wait "$pid" || rc=$?
    [ "$rc" -le 1 ] || { cat "$work/err.txt" >&2; fail "$name: exit status $rc after $k kills"; }
    break
  done
  last=$(tail -n 1 "$work/out.txt")
  # The same campaign without interruption, in its own store.
  ref_trace=$work/ref-trace-$campaigns.txt
  campaign_file "$campaigns" "$ref_trace" >"$work/r$campaigns.json"
  # The trace file is outside the campaign's identity, so both files name the same campaign.
  rc=0
  "$demcal" campaigns run --config "$work/r$campaigns.json" --db "$work/ref-$campaigns.sqlite" \
    --jobs "$jobs" >"$work/ref-out.txt" 2>"$work/ref-err.txt" || rc=$?
  [ "$rc" -le 1 ] || { cat "$work/ref-err.txt" >&2; fail "$name: reference exit status $rc"; }
  read -r runs attempts seen_done < <(compare "$store" "$work/ref-$campaigns.sqlite" "$name" "$last" \
    "$(tail -n 1 "$work/ref-out.txt")" "$work/seen.txt" "$trace")
  echo "kill_resume: campaign $name: $k kills ($in_run during a run, $between between runs," \
    "$startup at start-up), $starts starts; $runs runs, $seen_done seen done at a kill and kept," \
    "$((attempts - runs)) re-run in place, 0 lost, 0 duplicated; same result as uninterrupted" \
    "($last)"
  in_run_total=$((in_run_total + in_run))
  between_total=$((between_total + between))
  startup_total=$((startup_total + startup))
  restarts_total=$((restarts_total + starts - 1))
done
echo "kill_resume: analytic: $killed_total kills over $campaigns campaigns in one store" \
  "($in_run_total during a run, $between_total between runs, $startup_total at start-up)," \
  "$restarts_total restarts, every check passed"

# ---- the DEM calibration at the micro preset --------------------------------------------------
if [ "$dem_kills" -gt 0 ]; then
  target=$root/tests/experiments/data/P_32_micro_target.json
  args=(calibrate --material P_32 --fidelity micro --data "$target" --tolerance 10 --refine 0
    --jobs "$jobs")
  dstore=$work/dem.sqlite
  : >"$work/seen.txt"
  k=0 in_run=0 between=0 starts=0
  name=""
  start=$(date +%s)
  while :; do
    starts=$((starts + 1))
    "$demcal" "${args[@]}" --db "$dstore" --out "$work/dem-out" >"$work/out.txt" \
      2>"$work/err.txt" &
    pid=$!
    if [ "$k" -lt "$dem_kills" ]; then
      if [ $((k % 2)) -eq 0 ]; then
        # A micro FT4 run takes a minute or more: every other start first commits a run of its
        # own, then is killed at a random time of the next one (or of the fit), so that the
        # campaign moves on however many kills are asked for.
        before=$(q "$dstore" "SELECT count(*) FROM runs WHERE status = 'done'" 2>/dev/null || echo 0)
        while kill -0 "$pid" 2>/dev/null &&
          [ "$(q "$dstore" "SELECT count(*) FROM runs WHERE status = 'done'" 2>/dev/null || echo 0)" -le "$before" ]; do
          sleep 1
        done
        random_sleep 1000 40000
      else
        # The others die early: while the store is opened, interrupted runs are marked, the
        # plan is recorded, or the first runs start.
        random_sleep 200 8000
      fi
      if kill -9 "$pid" 2>/dev/null; then
        wait "$pid" 2>/dev/null || true
        k=$((k + 1))
        name=$(q "$dstore" "SELECT name FROM campaigns LIMIT 1" 2>/dev/null || true)
        if [ "$(q "$dstore" "SELECT count(*) FROM runs WHERE status = 'running'" 2>/dev/null || echo 0)" -gt 0 ]; then
          in_run=$((in_run + 1))
        else
          between=$((between + 1))
        fi
        [ -n "$name" ] && done_runs "$dstore" "$name" >>"$work/seen.txt"
        continue
      fi
    fi
    rc=0
    wait "$pid" || rc=$?
    [ "$rc" -le 1 ] || { cat "$work/err.txt" >&2; fail "calibrate: exit status $rc after $k kills"; }
    break
  done
  killed_s=$(($(date +%s) - start))
  last=$(tail -n 1 "$work/out.txt")
  name=$(q "$dstore" "SELECT name FROM campaigns LIMIT 1")
  start=$(date +%s)
  "$demcal" "${args[@]}" --db "$work/dem-ref.sqlite" --out "$work/dem-ref-out" \
    >"$work/ref-out.txt" 2>"$work/ref-err.txt" || true
  ref_s=$(($(date +%s) - start))
  read -r runs attempts seen_done < <(compare "$dstore" "$work/dem-ref.sqlite" "$name" "$last" \
    "$(tail -n 1 "$work/ref-out.txt")" "$work/seen.txt" "")
  echo "kill_resume: calibrate P_32 micro: $k kills ($in_run during a run, $between between" \
    "runs), $starts starts, ${killed_s} s (uninterrupted ${ref_s} s); $runs runs, $seen_done seen" \
    "done at a kill and kept, $((attempts - runs)) re-run in place, 0 lost, 0 duplicated; same" \
    "result as uninterrupted ($last)"
fi
echo "kill_resume: passed"
