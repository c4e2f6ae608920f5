#!/usr/bin/env bash
# Builds everything and runs the test suite, then (unless --quick) the same
# suite under ASan + UBSan (GCC) and each libFuzzer target for a bounded
# time. Installs what is missing (Debian 12, as root or with sudo).
#   scripts/test.sh                 everything (what CI runs)
#   scripts/test.sh --quick         the Release suite only
#   scripts/test.sh --quick -L unit one CTest label (unit, peer, integration, browser)
# Ends with a table of each stage's wall time (also on failure, up to the stage that failed).
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
stages=()
stage_start=0
t0=$(date +%s)
begin() { stage_name="$1"; stage_start=$(date +%s); echo "== $1"; }
end() { stages+=("$(printf '%-22s %6d s' "$stage_name" $(( $(date +%s) - stage_start )))"); stage_name=""; }
table() {
  [ -n "${stage_name:-}" ] && stages+=("$(printf '%-22s %6d s  (failed here)' "$stage_name" $(( $(date +%s) - stage_start )))")
  echo "== stage table (wall time)"
  for s in "${stages[@]}"; do echo "   $s"; done
  printf '   %-22s %6d s\n' "total" $(( $(date +%s) - t0 ))
}
trap table EXIT
begin "dependencies check"; scripts/deps.sh test; end
begin "configure"; cmake --preset dev >/dev/null; end
begin "Release build"; cmake --build --preset dev; end
begin "Release tests"; ctest --preset dev "$@"; end
[ "$quick" = 1 ] && exit 0
begin "sanitizer configure"; cmake --preset asan >/dev/null; end
begin "sanitizer build"; cmake --build --preset asan; end
# Label nosan: the Release stage only (the browser, Python and a few whole-campaign tests; tests/heavy.h).
# c-ares (gRPC's DNS resolver) leaks a few bytes at exit when it resolves "localhost": suppressed, ours are not.
begin "sanitizer tests"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ctest --preset asan -LE nosan "$@"
end
begin "fuzz build"; CAPTURE_FUZZ_BUILD_ONLY=1 scripts/fuzz.sh; end
begin "fuzzers"; echo "${CAPTURE_FUZZ_SECONDS:-30} s per target"; CAPTURE_FUZZ_NO_BUILD=1 scripts/fuzz.sh "${CAPTURE_FUZZ_SECONDS:-30}"; end
