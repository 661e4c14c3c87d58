#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs the CI test suite: format check, then every CTest
# suite except the ones labelled slow (unit, physics, integration).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/check_format.sh
# Tests run one at a time, each with all cores: OpenMP threads of parallel tests would only
# compete.
ctest --test-dir "${DEMCAL_BUILD_DIR:-build}" -LE slow --output-on-failure
