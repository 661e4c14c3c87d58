#!/usr/bin/env bash
# Cost growth from 10^4 to 10^6 particles, the 2-thread speed-up and the memory per particle
# (bench/README.md, "Cost growth"): bench/bench_scale.cpp's static lattice bed at each N, each N
# in its own process (its peak memory is its own), 1 and 2 threads in the same process.
#   bench/run_scale.sh [timed_steps] [N ...]      defaults: 200; 10000 100000 1000000
# Prints per N: ns per particle-step at 1 and 2 threads, its ratio to the smallest N, the
# 2-thread speed-up, the peak resident memory per particle, and the marginal memory per particle
# between consecutive N (the process's fixed cost, code and libraries, cancels there).
set -euo pipefail
cd "$(dirname "$0")/.."
STEPS=${1:-200}
shift || true
sizes=("$@")
[ ${#sizes[@]} -eq 0 ] && sizes=(10000 100000 1000000)
BUILD=${DEMCAL_BUILD_DIR:-build}
cmake --build "$BUILD" --target demcal_bench_scale > /dev/null
out=$(mktemp -d)
for n in "${sizes[@]}"; do
  echo "== N = $n, $STEPS timed steps"
  "$BUILD/bin/demcal_bench_scale" "$n" "$STEPS" 1 2 | tee "$out/$n.txt"
done
python3 - "$out" "${sizes[@]}" <<'PY'
import re, sys
out, sizes = sys.argv[1], sys.argv[2:]
rows = {}
for n in sizes:
    for line in open(f"{out}/{n}.txt"):
        m = re.search(r"N=(\d+) threads=(\d+) .*ns/particle-step=([0-9.]+) .*peak_kB=(\d+)", line)
        if m:
            rows.setdefault(int(m.group(1)), {})[int(m.group(2))] = (float(m.group(3)), int(m.group(4)))
ns = sorted(rows)
base = rows[ns[0]]
print("\n| N | ns/particle-step, 1 thread | 2 threads | cost vs N = %d, 1 / 2 threads | 2-thread speed-up | peak bytes/particle | marginal bytes/particle |" % ns[0])
print("|---|---|---|---|---|---|---|")
prev = None
for n in ns:
    r = rows[n]
    t1, t2 = r[1][0], r[2][0]
    peak = max(r[1][1], r[2][1]) * 1024.0
    marginal = "-" if prev is None else "%.0f" % ((peak - prev[1]) / (n - prev[0]))
    print("| %d | %.1f | %.1f | %.2f / %.2f | %.2f | %.0f | %s |" % (
        n, t1, t2, t1 / base[1][0], t2 / base[2][0], t1 / t2, peak / n, marginal))
    prev = (n, peak)
PY
