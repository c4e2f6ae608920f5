#!/usr/bin/env bash
# A throw-away PostgreSQL cluster on loopback, for scripts and
# manual tests; the C++ tests use tests/pg_cluster.h.
#
#   scripts/pg-throwaway.sh start DIR [PORT]   initdb into DIR (once), start postgres on
#                                              127.0.0.1:PORT (a free one by default),
#                                              create database "capture", print its URI
#   scripts/pg-throwaway.sh stop DIR           fast shutdown (pg_ctl stop -m fast)
#   scripts/pg-throwaway.sh uri DIR            the URI again
#   scripts/pg-throwaway.sh destroy DIR        stop, then remove DIR
#
# As root the cluster runs as the `postgres` user (or `capture-pg`, created if
# neither exists): initdb and postgres refuse to run as root. Trust
# authentication on 127.0.0.1 only; fsync on unless PG_FSYNC=off.
set -euo pipefail
BIN=${CAPTURE_PG_BIN:-/usr/lib/postgresql/15/bin}
cmd=${1:?usage: $0 start|stop|uri|destroy DIR [PORT]}
dir=${2:?usage: $0 start|stop|uri|destroy DIR [PORT]}
[[ -x $BIN/initdb && -x $BIN/postgres ]] || { echo "pg-throwaway: PostgreSQL binaries not in $BIN (scripts/deps.sh installs postgresql)" >&2; exit 3; }

as_user() {
  if [[ $(id -u) -eq 0 ]]; then
    local u=postgres
    if ! id "$u" >/dev/null 2>&1; then
      u=capture-pg
      id "$u" >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin "$u"
    fi
    chown -R "$u": "$dir"
    runuser -u "$u" -- "$@"
  else
    "$@"
  fi
}

free_port() {
  /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

uri() { echo "postgresql://postgres@127.0.0.1:$(cat "$dir/port")/capture?sslmode=disable"; }

case $cmd in
  start)
    mkdir -p "$dir"
    dir=$(cd "$dir" && pwd)
    if [[ ! -f $dir/data/PG_VERSION ]]; then
      as_user "$BIN/initdb" -D "$dir/data" -A trust -U postgres -E UTF8 --locale=C --no-sync >"$dir/initdb.log" 2>&1 ||
        { cat "$dir/initdb.log" >&2; exit 1; }
    fi
    port=${3:-$( [[ -f $dir/port ]] && cat "$dir/port" || free_port )}
    echo "$port" >"$dir/port"
    as_user "$BIN/pg_ctl" -D "$dir/data" -l "$dir/postgres.log" -w -t 30 \
      -o "-c listen_addresses=127.0.0.1 -p $port -k $dir -c fsync=${PG_FSYNC:-on}" start >/dev/null ||
      { tail -20 "$dir/postgres.log" >&2; exit 1; }
    "$BIN/psql" -qAt -h 127.0.0.1 -p "$port" -U postgres -d postgres \
      -c "SELECT 1 FROM pg_database WHERE datname = 'capture'" | grep -q 1 ||
      "$BIN/psql" -q -h 127.0.0.1 -p "$port" -U postgres -d postgres -c "CREATE DATABASE capture"
    uri
    ;;
  stop)
    [[ -f $dir/data/postmaster.pid ]] && as_user "$BIN/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null
    ;;
  uri) uri ;;
  destroy)
    [[ -f $dir/data/postmaster.pid ]] && as_user "$BIN/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null || true
    rm -rf "$dir"
    ;;
  *) echo "usage: $0 start|stop|uri|destroy DIR [PORT]" >&2; exit 2 ;;
esac
