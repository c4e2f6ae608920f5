#!/usr/bin/env bash
# capture-load against 1, 2 and 3 capture-server replicas on one
# PostgreSQL (a throw-away cluster on 127.0.0.1), beside one server on SQLite,
# the same load each (docs/replicas.md). Bounded: ~15 s per setting.
#
#   scripts/bench-replicas.sh [REPS] [SECONDS]
#
# Needs the dev build (capture-server, capture-load) and Debian's postgresql
# (/usr/lib/postgresql/15/bin); the cluster is scripts/pg-throwaway.sh's (as
# root it runs as the unprivileged user `postgres`: initdb refuses root).
set -euo pipefail
cd "$(dirname "$0")/.."
B=build/dev
REPS=${1:-1}
SECONDS_LOAD=${2:-10}
PGBIN=${CAPTURE_PG_BIN:-/usr/lib/postgresql/15/bin}
[ -x $B/server/capture-server ] && [ -x $B/bench/capture-load ] || { echo "build first: cmake --build --preset dev --target capture-server capture-load" >&2; exit 1; }
WORK=$(mktemp -d /tmp/capture-bench-replicas.XXXXXX)
chmod 755 "$WORK"  # the cluster's user must reach its folder inside
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  scripts/pg-throwaway.sh destroy "$WORK/pg" || true
  rm -rf "$WORK"
}
trap cleanup EXIT
# The throw-away cluster (scripts/pg-throwaway.sh: 127.0.0.1, a free port, fsync on).
URI=$(PG_FSYNC=on scripts/pg-throwaway.sh start "$WORK/pg")
PGPORT=$(cat "$WORK/pg/port")
echo "PostgreSQL $("$PGBIN/postgres" --version | awk '{print $3}') on 127.0.0.1:$PGPORT (fsync on, synchronous_commit on): $URI"

# start_servers NAME N ARGS...: N servers; their addresses in $WORK/NAME.addr (comma-separated)
start_servers() {
  local name=$1 n=$2; shift 2
  local addrs=""
  for i in $(seq "$n"); do
    mkdir -p "$WORK/$name-$i"
    $B/server/capture-server --listen 127.0.0.1:0 --port-file "$WORK/$name-$i/port" --data-dir "$WORK/$name-$i/data" \
      --replica-id "$name-$i" "$@" >"$WORK/$name-$i.log" 2>&1 &
    PIDS+=($!)
  done
  for i in $(seq "$n"); do
    for _ in $(seq 100); do [ -s "$WORK/$name-$i/port" ] && break; sleep 0.1; done
    [ -s "$WORK/$name-$i/port" ] || { echo "server $name-$i did not start:" >&2; cat "$WORK/$name-$i.log" >&2; exit 1; }
    addrs="$addrs${addrs:+,}$(cat "$WORK/$name-$i/port")"
  done
  echo "$addrs" >"$WORK/$name.addr"
}
stop_servers() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  PIDS=()
}
load() {  # load NAME: capture-load against the servers of NAME, the figures on one line
  local out
  out=$($B/bench/capture-load --server "$(cat "$WORK/$1.addr")" --clients 16 --seconds "$SECONDS_LOAD" --duration 2 || true)
  printf "%-22s %s | %s | %s\n" "$1" \
    "$(echo "$out" | grep -o "completed: .*runs/s")" \
    "$(echo "$out" | grep -o "submit latency: .*")" \
    "$(echo "$out" | grep -o "errors beyond RESOURCE_EXHAUSTED: [0-9]*")"
}

for r in $(seq "$REPS"); do
  echo "== repetition $r: 16 clients, ${SECONDS_LOAD} s, unpaced 2 s runs, 2 workers per server, max queue 64"
  start_servers "sqlite-r$r" 1 --workers 2 --max-queue 64 --dds-domain -1
  load "sqlite-r$r"
  stop_servers
  for n in 1 2 3; do
    db="bench_${n}_$r"
    "$PGBIN/psql" -q -h 127.0.0.1 -p "$PGPORT" -U postgres -d postgres -c "CREATE DATABASE $db" >/dev/null
    start_servers "postgres-x$n-r$r" "$n" --store "postgresql://postgres@127.0.0.1:$PGPORT/$db?sslmode=disable" \
      --workers 2 --max-queue 64 --dds-domain -1
    load "postgres-x$n-r$r"
    stop_servers
  done
done
echo "(the machine's $(nproc) cores run the servers, PostgreSQL and capture-load alike: see docs/replicas.md)"
