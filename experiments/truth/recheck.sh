#!/usr/bin/env bash
# Checks that the bundled twins regenerate bit for bit without paying for all of them again
# (docs/truth.md, "The stores"): copies the stores of experiments/truth/stores to
# out/twins-recheck/, deletes from the copies the FT4 runs at one tip speed (default 100 mm/s,
# the cheapest: about 2.5 core-minutes per powder at the quick preset) and, with --mixing, the
# mixing runs too, then runs regenerate.sh on the copies. regenerate.sh recomputes exactly the
# deleted runs and rewrites the bundled files in place, so
#   - the recomputed runs' stored responses (every scalar and every curve, as SQLite holds them)
#     are compared with the originals', and
#   - `git diff --exit-code experiments/data experiments/truth/baseline` says whether the bundled
#     files came out the same, byte for byte.
#   bash experiments/truth/recheck.sh [BUILD_DIR] [TIP_SPEED_MM_S] [--mixing]
# Exit status 0 only when both agree; 2 when the stores are missing or incomplete or the bundled
# files already differ from the commit. The complete check is a regeneration from empty stores
# (TWIN_STORE_DIR=out/fresh bash experiments/truth/regenerate.sh), about 5.5 core-hours.
set -euo pipefail
cd "$(dirname "$0")/../.."
mixing=""
positional=()
for a in "$@"; do
  case "$a" in --mixing) mixing=--mixing ;; *) positional+=("$a") ;; esac
done
build=${positional[0]:-build}
speed=${positional[1]:-100}
src=experiments/truth/stores
shopt -s nullglob
stores=("$src"/*.sqlite)
if [ ${#stores[@]} -eq 0 ]; then
  echo "recheck: no stores in $src: run experiments/truth/regenerate.sh first" >&2
  exit 2
fi
pending=0
for db in "${stores[@]}"; do
  pending=$((pending + $(sqlite3 "$db" "SELECT count(*) FROM runs WHERE status <> 'done'")))
done
if [ "$pending" -gt 0 ]; then
  echo "recheck: the stores hold $pending run(s) not done: finish regenerate.sh first, or the" \
    "check becomes a regeneration of everything missing" >&2
  exit 2
fi
if ! git diff --quiet experiments/data experiments/truth/baseline; then
  echo "recheck: experiments/data or experiments/truth/baseline differ from the commit; the" \
    "check compares the regenerated files with the committed ones" >&2
  exit 2
fi
dir=out/twins-recheck
rm -rf "$dir"
mkdir -p "$dir"
tip=$(awk -v s="$speed" 'BEGIN { printf "%.17g", s / 1000 }')
where="experiment = 'ft4' AND json_extract(config, '$.experiment.tip_speed') = $tip"
if [ "$mixing" = "--mixing" ]; then where="($where) OR experiment = 'mixer'"; fi
responses="SELECT r.config_hash, x.name, quote(x.value), coalesce(x.curve, '') FROM runs r
  JOIN responses x ON x.run_id = r.id WHERE r.status = 'done' AND ($where)
  ORDER BY r.config_hash, x.name"
deleted=0
for db in "${stores[@]}"; do
  name=$(basename "$db")
  sqlite3 "$db" ".backup '$dir/$name'"
  sqlite3 "$dir/$name" "$responses" > "$dir/${name%.sqlite}.before"
  n=$(sqlite3 "$dir/$name" "PRAGMA foreign_keys = ON; DELETE FROM runs WHERE $where; SELECT changes();")
  echo "$name: deleted $n run(s) to recompute"
  deleted=$((deleted + n))
done
if [ "$deleted" -eq 0 ]; then
  echo "recheck: no run at $speed mm/s${mixing:+ and no mixing run} in $src: nothing to recompute" >&2
  exit 2
fi
start=$(date +%s)
TWIN_STORE_DIR="$dir" bash experiments/truth/regenerate.sh "$build"
echo "recheck: $deleted run(s) recomputed in $(($(date +%s) - start)) s wall"
status=0
for db in "$dir"/*.sqlite; do
  name=$(basename "$db" .sqlite)
  sqlite3 "$db" "$responses" > "$dir/$name.after"
  if cmp -s "$dir/$name.before" "$dir/$name.after"; then
    echo "$name: $(wc -l < "$dir/$name.after") recomputed responses identical"
  else
    echo "$name: recomputed responses differ from the stored ones" >&2
    status=1
  fi
done
if git diff --exit-code --stat experiments/data experiments/truth/baseline; then
  echo "recheck: the bundled files regenerated bit for bit"
else
  echo "recheck: the bundled files differ (git diff above)" >&2
  status=1
fi
exit $status
