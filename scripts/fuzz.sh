#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan: the asan preset, whose
# product objects the sanitizer tests share) and runs each for a bounded time
# from the seed corpus in fuzz/corpus/.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30; the dashboard's JSON: 20)
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-30}"
# CAPTURE_FUZZ_BUILD_ONLY=1: build and stop; CAPTURE_FUZZ_NO_BUILD=1: run what is built (scripts/test.sh times them apart).
if [ "${CAPTURE_FUZZ_NO_BUILD:-0}" != 1 ]; then
  scripts/deps.sh test
  cmake --preset asan >/dev/null
  cmake --build --preset asan --target fuzz_scenario_json fuzz_simulate fuzz_dashboard_json fuzz_plot_script fuzz_urdf
fi
[ "${CAPTURE_FUZZ_BUILD_ONLY:-0}" = 1 ] && exit 0
fuzz_target() {  # NAME CORPUS SECONDS [MAX_LEN [EXTRA FLAGS]]
  local work
  work=$(mktemp -d /tmp/capture-fuzz-$1.XXXXXX)
  echo "== $1 for ${3}s"
  build/asan/fuzz/$1 -max_total_time="$3" -timeout=10 -rss_limit_mb=2048 -max_len="${4:-8192}" -print_final_stats=1 ${5:-} \
    "$work" "$2" 2>&1 | grep -E "^#|stat::|ERROR|SUMMARY|Done" | tail -6
  rm -rf "$work"
}
# Two targets at a time (each its own core; per-target time as given): 30 + 40 s instead of 130 s.
# Each target's lines are printed whole, in launch order, once its group ends.
logs=$(mktemp -d /tmp/capture-fuzz-logs.XXXXXX)
pids=()
names=()
launch() {  # NAME FUNCTION-CALL...: runs the call in the background, its output to NAME's log
  local name="$1"
  shift
  "$@" >"$logs/$name.log" 2>&1 &
  pids+=($!)
  names+=("$name")
}
drain() {
  local rc=0 i
  for i in "${!pids[@]}"; do
    wait "${pids[$i]}" || { echo "fuzz: ${names[$i]} failed"; rc=1; }
    cat "$logs/${names[$i]}.log"
  done
  pids=()
  names=()
  return $rc
}
small() {  # the dashboard's JSON and the plot script generator, one after the other
  # The dashboard's JSON: arbitrary bytes in every string field; 20 s (at most SECONDS).
  fuzz_target fuzz_dashboard_json fuzz/corpus/dashboard $(( secs < 20 ? secs : 20 ))
  # The plot script generator: labels only, a fast target; 20 s (at most SECONDS).
  fuzz_target fuzz_plot_script fuzz/corpus/plot $(( secs < 20 ? secs : 20 ))
}
launch fuzz_scenario_json fuzz_target fuzz_scenario_json fuzz/corpus/scenario "$secs"
launch fuzz_simulate fuzz_target fuzz_simulate fuzz/corpus/scenario "$secs"
drain
# The URDF loader: the shipped robots as seeds (up to 13 KB), URDF tokens as a dictionary.
launch fuzz_urdf fuzz_target fuzz_urdf fuzz/corpus/urdf "$secs" 16384 -dict=fuzz/urdf.dict
launch small small
drain
rm -rf "$logs"
