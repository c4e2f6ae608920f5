#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each for a
# bounded time from the seed corpus in fuzz/corpus/.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30; the dashboard's JSON: 20)
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-30}"
scripts/deps.sh fuzz
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
for t in fuzz_scenario_json fuzz_simulate; do
  work=$(mktemp -d /tmp/capture-fuzz-$t.XXXXXX)
  echo "== $t for ${secs}s"
  build/fuzz/fuzz/$t -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1 \
    "$work" fuzz/corpus/scenario 2>&1 | grep -E "^#|stat::|ERROR|SUMMARY|Done" | tail -6
  rm -rf "$work"
done
# The dashboard's JSON: arbitrary bytes in every string field.
work=$(mktemp -d /tmp/capture-fuzz-dashboard.XXXXXX)
echo "== fuzz_dashboard_json for 20s"
build/fuzz/fuzz/fuzz_dashboard_json -max_total_time=20 -timeout=10 -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 \
  "$work" fuzz/corpus/dashboard 2>&1 | grep -E "^#|stat::|ERROR|SUMMARY|Done" | tail -6
rm -rf "$work"
