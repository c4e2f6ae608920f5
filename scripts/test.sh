#!/usr/bin/env bash
# Builds everything and runs the test suite. Installs what is missing
# (Debian 12, as root or with sudo).
#   scripts/test.sh                 all tests
#   scripts/test.sh -L unit         only a CTest label (unit, integration, slow, peer)
#   CAPTURE_PRESET=asan scripts/test.sh   under ASan + UBSan
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh test
preset="${CAPTURE_PRESET:-dev}"
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset"
ctest --preset "$preset" "$@"
