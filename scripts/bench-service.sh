#!/usr/bin/env bash
# Service benchmarks (docs/benchmarks.md), each figure from a fresh server on
# loopback, bounded in time. Needs the dev build (cmake --preset dev && cmake
# --build --preset dev).
#
#   scripts/bench-service.sh load [REPS]      submit latency under load, --sync normal and full
#   scripts/bench-service.sh publish [REPS]   what DDS publishing costs an unpaced simulation
#   scripts/bench-service.sh stalled          a paced run's progress under N WatchRun readers that never read
set -euo pipefail
cd "$(dirname "$0")/.."
B=build/dev
MODE=${1:-load}
REPS=${2:-3}
WORK=$(mktemp -d /tmp/capture-bench.XXXXXX)
SERVER_PID=""
cleanup() { [ -n "$SERVER_PID" ] && kill "$SERVER_PID" 2>/dev/null; rm -rf "$WORK"; }
trap cleanup EXIT
[ -x $B/server/capture-server ] && [ -x $B/bench/capture-load ] || { echo "build first: cmake --preset dev && cmake --build --preset dev -j2" >&2; exit 1; }

# start_server NAME ARGS...: a fresh data dir and server; its log is $WORK/NAME.log
start_server() {
  local name=$1; shift
  rm -rf "$WORK/$name"; mkdir -p "$WORK/$name"
  $B/server/capture-server --listen 127.0.0.1:0 --port-file "$WORK/$name/port" --data-dir "$WORK/$name/data" "$@" \
    >"$WORK/$name.log" 2>&1 &
  SERVER_PID=$!
  for _ in $(seq 100); do [ -s "$WORK/$name/port" ] && return 0; sleep 0.1; done
  echo "server $name did not start:" >&2; cat "$WORK/$name.log" >&2; exit 1
}
stop_server() { kill -TERM "$SERVER_PID"; wait "$SERVER_PID" || true; SERVER_PID=""; }

case "$MODE" in
  load)
    for sync in normal full; do
      for r in $(seq "$REPS"); do
        start_server "load-$sync-$r" --workers 2 --max-queue 64 --dds-domain 95 --sync "$sync"
        echo "== --sync $sync, repetition $r"
        $B/bench/capture-load --server "$(cat "$WORK/load-$sync-$r/port")" --clients 16 --seconds 10 --duration 2 |
          grep -E "submit latency|reference|completed|errors"
        stop_server
        grep -o "submissions stored.*" "$WORK/load-$sync-$r.log"
      done
    done
    ;;
  publish)
    # Interleaved, so drift of the machine hits every setting alike. A DDS
    # reader reads everything published, as a dashboard would.
    for r in $(seq "$REPS"); do
      for setting in off 50hz every; do
        case $setting in
          off) args=(--dds-domain -1) ;;
          50hz) args=(--dds-domain 97) ;;
          every) args=(--dds-domain 97 --dds-rate 0) ;;
        esac
        start_server "pub-$setting-$r" --workers 2 --log-level info "${args[@]}"
        out=$($B/bench/capture-load --server "$(cat "$WORK/pub-$setting-$r/port")" --clients 4 --seconds 8 --duration 2 \
          --watch-every 0 --dds-reader 97)
        stop_server
        printf "%-6s rep %d: %s | %s | %s\n" "$setting" "$r" \
          "$(grep -o "runs ended.*" "$WORK/pub-$setting-$r.log")" \
          "$(echo "$out" | grep -o "simulated [0-9.]* s = [0-9.]* sim-s per wall-s")" \
          "$(echo "$out" | grep -o "DDS RunState samples read: [0-9]*")"
      done
    done
    ;;
  stalled)
    # One run at real time (10 s), N stalled streams at 1000 samples/s each.
    # Up to 64 from one identity (caps raised to 64 per token); 1000 against
    # the default caps (64 per server, 16 per token). Server RSS and threads
    # sampled mid-run.
    [ -x $B/bench/capture-stall-bench ] || { echo "build capture-stall-bench first" >&2; exit 1; }
    for n in 0 16 64 1000; do
      caps=(--max-streams-per-token 64)
      [ "$n" = 1000 ] && caps=()
      start_server "stall-$n" --workers 2 --dds-domain -1 "${caps[@]}"
      ( sleep 6; echo "server mid-run: $(grep -E '^(VmRSS|Threads)' /proc/$SERVER_PID/status | tr -s ' \t' ' ' | paste -sd,)" ) &
      sampler=$!
      $B/bench/capture-stall-bench --server "$(cat "$WORK/stall-$n/port")" --stalled "$n" --duration 10
      wait "$sampler"
      stop_server
    done
    ;;
  *) echo "usage: $0 load|publish|stalled [REPS]" >&2; exit 2 ;;
esac
