#!/usr/bin/env bash
# Builds the libFuzzer targets of the input readers in build-fuzz/ (clang 14, -DDEMCAL_FUZZ=ON:
# coverage, ASan and UBSan on every library) and runs each for a bounded time from its seed
# corpus, the repository's own files (docs/reliability.md):
#
#   tests/fuzz/run.sh [SECONDS_PER_TARGET]     (default 60)
#
#   scenario    engine::load_scenario          examples/, tests/cli/bad/, tests/engine/*.json
#   parameters  experiments::load_parameters   experiments/data/materials/
#   stl         engine::read_stl               tests/engine/data/*.stl
#   csv         experiments::import_*_csv      tests/fuzz/seeds/csv/
#   dataset     experiments::load_dataset      experiments/data/, tests/experiments/data/
#
# Accepted: the input loads, or the reader refuses it with demcal::InputError. Anything else
# (another exception type, a sanitizer report, a run over 5 s, more than 2 GB, a leak) is a
# finding: libFuzzer stops that target and saves the input as tests/fuzz/findings/<target>-*.
# Reproduce one with build-fuzz/bin/fuzz_<target> FILE. Prints executions, executions per second
# and findings per target; exits 1 when a target found something. DEMCAL_JOBS: build parallelism
# (default: all cores). FUZZ_TARGETS: the targets to run (default: all five).
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds="${1:-60}"
jobs="${DEMCAL_JOBS:-$(nproc)}"
dir=build-fuzz
targets=(${FUZZ_TARGETS:-scenario parameters stl csv dataset})

cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DDEMCAL_FUZZ=ON -DDEMCAL_MPI=OFF -DOpenMP_CXX_FLAGS=-fopenmp=libomp -DOpenMP_CXX_LIB_NAMES=omp \
  -DOpenMP_omp_LIBRARY=/usr/lib/llvm-14/lib/libomp.so >/dev/null
fuzzers=()
for t in "${targets[@]}"; do fuzzers+=("fuzz_$t"); done
ninja -C "$dir" -j "$jobs" "${fuzzers[@]}"

seeds_of() {
  case "$1" in
  scenario) ls examples/chung_ooi/*.json examples/beds/*.json tests/cli/bad/*.json tests/engine/*.json ;;
  parameters) ls experiments/data/materials/*.json ;;
  stl) ls tests/engine/data/*.stl ;;
  csv) ls tests/fuzz/seeds/csv/*.csv ;;
  dataset) ls experiments/data/materials/*.json experiments/data/mixing/*.json tests/experiments/data/*.json ;;
  esac
}

mkdir -p tests/fuzz/findings
# The readers resolve relative paths (a scenario's STL files) from the input's directory; the
# inputs live in memory, so nothing the fuzzer writes reaches the file system but findings.
export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export OMP_NUM_THREADS=1
status=0
summary=()
for t in "${targets[@]}"; do
  corpus="$dir/corpus/$t"
  mkdir -p "$corpus"
  seeds=$(seeds_of "$t")
  # shellcheck disable=SC2086 # one path per word
  cp $seeds "$corpus/" 2>/dev/null || true
  log="$dir/fuzz_$t.log"
  before=$(find tests/fuzz/findings -name "$t-*" | wc -l)
  rc=0
  "$dir/bin/fuzz_$t" -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="tests/fuzz/findings/$t-" "$corpus" >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  after=$(find tests/fuzz/findings -name "$t-*" | wc -l)
  found=$((after - before))
  line="fuzz $t: ${execs:-?} executions, ${rate:-?} exec/s, coverage ${cov:-?} edges, corpus $(ls "$corpus" | wc -l) inputs, $found findings"
  if [ "$rc" -ne 0 ] || [ "$found" -gt 0 ]; then
    status=1
    line="$line (exit $rc; see $log)"
    grep -m1 -E "ERROR: |terminate called|==ERROR|runtime error" "$log" | sed 's/^/    /' || true
  fi
  echo "$line"
  summary+=("$line")
done
echo
printf '%s\n' "${summary[@]}"
exit $status
