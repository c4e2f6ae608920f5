#!/usr/bin/env bash
# Builds everything and runs the test suite, then (unless --quick) the same
# suite under ASan + UBSan (GCC) and each libFuzzer target for a bounded
# time. Installs what is missing (Debian 12, as root or with sudo).
#   scripts/test.sh                 everything (what CI runs)
#   scripts/test.sh --quick         the Release suite only
#   scripts/test.sh --quick -L unit one CTest label (unit, peer, integration, browser)
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
scripts/deps.sh test
cmake --preset dev >/dev/null
cmake --build --preset dev
ctest --preset dev "$@"
[ "$quick" = 1 ] && exit 0
echo "== the suite under ASan + UBSan"
cmake --preset asan >/dev/null
cmake --build --preset asan
# Label nosan: the Release stage only (the browser, Python and a few whole-campaign tests; tests/heavy.h).
# c-ares (gRPC's DNS resolver) leaks a few bytes at exit when it resolves "localhost": suppressed, ours are not.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ctest --preset asan -LE nosan "$@"
echo "== fuzzing, ${CAPTURE_FUZZ_SECONDS:-30} s per target"
scripts/fuzz.sh "${CAPTURE_FUZZ_SECONDS:-30}"
