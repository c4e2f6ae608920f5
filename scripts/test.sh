#!/usr/bin/env bash
# Builds everything and runs the test suite (GCC, Release), then (unless --quick)
# the same suite under ASan + UBSan (clang; that build also holds the libFuzzer
# targets, so they share its objects) and each libFuzzer target for a bounded
# time. Installs what is missing (Debian 12, as root or with sudo).
#   scripts/test.sh                 everything (what CI runs)
#   scripts/test.sh --quick         the Release suite only
#   scripts/test.sh --quick -L unit one CTest label (unit, peer, integration, browser)
# The sanitizer build runs beside the Release tests, at the lowest CPU priority (nice 19), so it takes
# the cores the tests leave idle (the fuzz build beside the sanitizer tests slowed them more than it
# saved: docs/ci.md). Ends with a table of each stage's start and wall time (also on failure, up to
# the stage that failed); overlapping stages overlap in it.
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
stages=()
stage_start=0
t0=$(date +%s)
row() {  # NAME START END [NOTE]
  stages+=("$(printf '%-22s %6d s  (from %4d s)%s' "$1" $(( $3 - $2 )) $(( $2 - t0 )) "${4:+  $4}")")
}
begin() { stage_name="$1"; stage_start=$(date +%s); echo "== $1"; }
end() { row "$stage_name" "$stage_start" "$(date +%s)"; stage_name=""; }
bg_pids=()
table() {
  local rc=$?
  for b in "${bg_pids[@]}"; do
    [ -f "build/$b.end" ] || [ ! -f "build/$b.pgid" ] || kill -- "-$(cat "build/$b.pgid")" 2>/dev/null || true
  done
  [ -n "${stage_name:-}" ] && row "$stage_name" "$stage_start" "$(date +%s)" "(failed here)"
  echo "== stage table (wall time, start from the beginning)"
  for s in "${stages[@]}"; do echo "   $s"; done
  printf '   %-22s %6d s\n' "total" $(( $(date +%s) - t0 ))
  return $rc
}
trap table EXIT
# Background builds: started in their own process group (killed if the script ends first), their log
# printed when they are waited for.
mkdir -p build
start_bg() {  # NAME COMMAND...: runs the command at nice 19; writes build/NAME.{log,start,end,rc}
  local name="$1"
  shift
  date +%s >"build/$name.start"
  # setsid makes the command a process group of its own (its leader writes its id for the trap to kill).
  setsid bash -c 'echo $$ >"build/$0.pgid"; nice -n 19 "$@" >"build/$0.log" 2>&1; echo $? >"build/$0.rc"
    date +%s >"build/$0.end"' "$name" "$@" &
  bg_pids+=("$name")
}
wait_bg() {  # NAME STAGE: waits, adds the stage's row, prints the log's end (all of it on failure)
  local name="$1" label="$2" rc
  echo "== $label (waiting for it)"
  stage_start=$(date +%s)
  while [ ! -f "build/$name.end" ]; do sleep 1; done
  rc=$(cat "build/$name.rc")
  if [ "$rc" != 0 ]; then
    cat "build/$name.log"
    stage_name="$label"; stage_start=$(cat "build/$name.start")
    echo "== $label failed (exit $rc)"
    exit "$rc"
  fi
  tail -n 3 "build/$name.log"
  local waited=$(( $(cat "build/$name.end") - stage_start ))
  row "$label" "$(cat "build/$name.start")" "$(cat "build/$name.end")" "at nice 19; waited for $(( waited > 0 ? waited : 0 )) s"
}
rm -f build/san-build.*
begin "dependencies check"; scripts/deps.sh test; end
begin "configure"; cmake --preset dev >/dev/null; [ "$quick" = 1 ] || cmake --preset asan >/dev/null; end
begin "Release build"; cmake --build --preset dev; end
[ "$quick" = 1 ] || start_bg san-build cmake --build --preset asan
begin "Release tests"; ctest --preset dev "$@"; end
[ "$quick" = 1 ] && exit 0
wait_bg san-build "sanitizer build"
# Label nosan: the Release stage only (the browser, Python and a few whole-campaign tests; tests/heavy.h).
# c-ares (gRPC's DNS resolver) leaks a few bytes at exit when it resolves "localhost": suppressed, ours are not.
begin "sanitizer tests"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=suppressions=$PWD/tests/lsan.supp \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ctest --preset asan -LE nosan "$@"
end
begin "fuzz build"; CAPTURE_FUZZ_BUILD_ONLY=1 scripts/fuzz.sh; end
begin "fuzzers"; echo "${CAPTURE_FUZZ_SECONDS:-30} s per target"; CAPTURE_FUZZ_NO_BUILD=1 scripts/fuzz.sh "${CAPTURE_FUZZ_SECONDS:-30}"; end
