#!/usr/bin/env bash
# Builds demcal with a sanitizer and runs the tests it is meant for (docs/reliability.md):
#
#   scripts/sanitize.sh asan   GCC, AddressSanitizer + UndefinedBehaviorSanitizer (leaks included),
#                              build-asan/, ctest -L 'unit|physics' (less one long bed)
#   scripts/sanitize.sh tsan   clang 14, ThreadSanitizer with libomp and its Archer tool,
#                              build-tsan/, the engine tests that run with more than one thread
#
# Any report fails the run: UBSan does not recover, ASan and TSan exit non-zero on the first
# report. DEMCAL_JOBS sets the build's parallelism (default: all cores); the build directories
# are kept, so a second run only rebuilds what changed.
set -euo pipefail
cd "$(dirname "$0")/.."

kind="${1:-}"
jobs="${DEMCAL_JOBS:-$(nproc)}"
case "$kind" in
asan)
  dir=build-asan
  # MPI is off: the cluster suite is an integration test, outside what this build runs, and
  # Open MPI's own allocations would only add suppressions. GCC 12's -Wmaybe-uninitialized gives
  # false positives on ASan-instrumented code (std::regex and std::function in the tests), which
  # GCC's manual warns of; they stay warnings here instead of errors.
  # -O1 -g1 (line tables only), as the ASan manual suggests: about half the compile time of
  # RelWithDebInfo's -O2 -g, with file:line in every report. Without NDEBUG, so that the
  # standard library's and Eigen's own assertions run too.
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEMCAL_MPI=OFF \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
    -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -Wno-error=maybe-uninitialized" \
    >/dev/null
  start=$(date +%s)
  # Only the suites labelled unit or physics (and what they depend on): the integration suites
  # and benchmarks are not run here, so they are not built either.
  targets=$(grep -ho 'demcal_add_test([a-z_0-9]* LABEL \(unit\|physics\)' tests/*/CMakeLists.txt |
    sed 's/demcal_add_test(\([a-z_0-9]*\) .*/\1/')
  # shellcheck disable=SC2086 # one target per word
  ninja -C "$dir" -j "$jobs" $targets
  built=$(date +%s)
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # Two tests at a time: with a passive OpenMP wait policy a test's idle threads sleep instead
  # of spinning, so a threaded physics test next to another one costs nothing extra, and the
  # instrumented suites take about 40 % less time than one at a time.
  # The 2000-particle EEPA settling test is left out: instrumented it takes 165 s, 2.4 times the
  # next longest, and runs the same EEPA pair loop, integrator and cell grid as the smaller EEPA
  # beds that do run here; it runs uninstrumented in the main suite.
  OMP_WAIT_POLICY=passive ctest --test-dir "$dir" -L 'unit|physics' -E '2000 particles' \
    -j "${DEMCAL_TEST_JOBS:-2}" --output-on-failure
  echo "sanitize asan: build $((built - start)) s, tests $(($(date +%s) - built)) s"
  ;;
tsan)
  dir=build-tsan
  archer=/usr/lib/llvm-14/lib/libarcher.so
  if [ ! -f "$archer" ]; then
    echo "sanitize tsan: $archer is missing (apt-get install libomp-14-dev)" >&2
    exit 2
  fi
  # GCC's libgomp synchronises through futexes TSan cannot see, so every OpenMP barrier would be
  # reported; libomp with Archer tells TSan about its barriers, tasks and reductions.
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEMCAL_MPI=OFF \
    -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_CXX_FLAGS="-fsanitize=thread -fno-omit-frame-pointer" \
    -DOpenMP_CXX_FLAGS=-fopenmp=libomp -DOpenMP_CXX_LIB_NAMES=omp \
    -DOpenMP_omp_LIBRARY=/usr/lib/llvm-14/lib/libomp.so >/dev/null
  start=$(date +%s)
  ninja -C "$dir" -j "$jobs" test_engine_physics
  built=$(date +%s)
  export OMP_TOOL_LIBRARIES="$archer"
  export ARCHER_OPTIONS="verbose=1"
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:ignore_noninstrumented_modules=1"
  export OMP_NUM_THREADS=4
  # The engine tests whose scenarios set "threads" to 2 (tests/engine): the determinism suite,
  # its golden regression, and the mixed-law bed across thread counts.
  ctest --test-dir "$dir" --output-on-failure -R \
    'test_engine_physics:(Same inputs and thread count|Results are also bit-identical across thread counts|Golden regression|A bed of two materials with three laws is bit-identical across thread counts)'
  echo "sanitize tsan: build $((built - start)) s, tests $(($(date +%s) - built)) s"
  ;;
*)
  echo "usage: scripts/sanitize.sh asan|tsan" >&2
  exit 2
  ;;
esac
