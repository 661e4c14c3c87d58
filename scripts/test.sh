#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs the CI test suite: format check, every CTest
# suite except the ones labelled slow (unit, physics, integration), then the unit and physics
# suites again under AddressSanitizer and UndefinedBehaviorSanitizer (scripts/sanitize.sh asan,
# docs/reliability.md). DEMCAL_SANITIZE=0 skips the sanitizer build.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash scripts/setup.sh
bash scripts/check_format.sh
built=$(date +%s)
# Tests run one at a time, each with all cores: OpenMP threads of parallel tests would only
# compete.
ctest --test-dir "${DEMCAL_BUILD_DIR:-build}" -LE slow --output-on-failure
tested=$(date +%s)
echo "test: setup and build $((built - start)) s, tests $((tested - built)) s"
if [ "${DEMCAL_SANITIZE:-1}" != "0" ]; then
  bash scripts/sanitize.sh asan
fi
echo "test: all passed in $(($(date +%s) - start)) s"
