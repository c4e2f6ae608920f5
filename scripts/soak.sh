#!/usr/bin/env bash
# Soak: one capture-server (SQLite, loopback, DDS off the network) runs N short runs one after the
# other; its resident memory and open file descriptors are sampled every STEP runs. Bounded in count
# and time; stops by itself. Not part of CI (figures in docs/security.md).
#   scripts/soak.sh [N=1000] [STEP=100]      (needs build/dev: cmake --build --preset dev)
#   SOAK_DDS_DOMAIN=-1 scripts/soak.sh ...   the same with DDS off (default: domain 7, loopback only)
#   SOAK_SERVER_FLAGS="--ros2-topics" scripts/soak.sh ...   more capture-server flags (split on spaces)
set -euo pipefail
cd "$(dirname "$0")/.."
n="${1:-1000}"
step="${2:-100}"
bin=build/dev
work=$(mktemp -d /tmp/capture-soak.XXXXXX)
export CYCLONEDDS_URI="file://$PWD/deploy/cyclonedds-loopback.xml"
scenario="$work/short.json"
python3 - "$scenario" <<'PY'
import json, sys
sc = json.load(open("scenarios/paper_t1_45deg_free_shape_lse.json"))
sc["sim"]["duration"] = 0.5
sc["sim"]["realtime_factor"] = 0
json.dump(sc, open(sys.argv[1], "w"))
PY
"$bin/server/capture-server" --listen 127.0.0.1:0 --port-file "$work/port" --data-dir "$work/data" \
  --workers 2 --max-queue 64 --dds-domain ${SOAK_DDS_DOMAIN:-7} ${SOAK_SERVER_FLAGS:-} >"$work/server.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
addr="$(cat "$work/port")"
sample() {
  local rss fds
  rss=$(awk '/VmRSS/ {print $2}' "/proc/$pid/status")
  fds=$(ls "/proc/$pid/fd" | wc -l)
  printf '%6d runs  rss %8d KiB  fds %4d\n' "$1" "$rss" "$fds"
}
deadline=$(( $(date +%s) + 1800 ))
sample 0
for i in $(seq "$n"); do
  run=$("$bin/client/capturectl" --server "$addr" submit "$scenario")
  "$bin/client/capturectl" --server "$addr" wait "$run" >/dev/null
  if (( i % step == 0 )); then sample "$i"; fi
  if (( $(date +%s) > deadline )); then echo "soak: stopped at the 30 min bound after $i runs"; break; fi
done
