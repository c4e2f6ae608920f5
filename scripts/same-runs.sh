#!/usr/bin/env bash
# Runs every shipped scenario (scenarios/, campaigns and invalid ones aside) with two capture-sim
# binaries and compares the results: trajectory.csv byte for byte, summary.json field by field
# (a field only one side has is listed, not a difference). For refactorings that must not change a bit.
#   scripts/same-runs.sh OLD_CAPTURE_SIM NEW_CAPTURE_SIM [WORK_DIR]
# With RTOL set (e.g. RTOL=1e-12), for changes of round-off only: every trajectory column within
# RTOL times that column's largest magnitude (in either run), and summary.json the same except for
# numbers within RTOL relative (a number near zero: within RTOL times the largest of its kind);
# events, outcomes and capture flags must be identical. Prints each column's worst relative difference.
set -euo pipefail
cd "$(dirname "$0")/.."
old="$1" new="$2" work="${3:-$(mktemp -d /tmp/capture-same-runs.XXXXXX)}"
export CAPTURE_ROBOTS="$PWD/robots"
mapfile -t files < <(find scenarios -name '*.json' -not -path '*/invalid/*' -not -path '*/campaigns/*' \
  -not -name 'sweep_*' | sort)
mkdir -p "$work/old" "$work/new"
same=0 differ=0
for f in "${files[@]}"; do
  name="${f#scenarios/}"; name="${name%.json}"; name="${name//\//_}"
  for side in old new; do
    bin="$old"; [ "$side" = new ] && bin="$new"
    rm -rf "$work/$side/$name"
    "$bin" run "$f" --out "$work/$side/$name" >/dev/null 2>"$work/$side.$name.err" || true
  done
  if [ -n "${RTOL:-}" ]; then
    if report=$(/usr/bin/python3 scripts/close-runs.py "$RTOL" "$work/old/$name" "$work/new/$name"); then
      echo "close    $name ($report)"; same=$((same + 1))
    else
      echo "DIFFERS  $name: $report"; differ=$((differ + 1))
    fi
    continue
  fi
  if ! cmp -s "$work/old/$name/trajectory.csv" "$work/new/$name/trajectory.csv"; then
    echo "DIFFERS  $name: trajectory.csv"; differ=$((differ + 1)); continue
  fi
  report=$(/usr/bin/python3 - "$work/old/$name/summary.json" "$work/new/$name/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
def walk(x, y, path):
    if isinstance(x, dict) and isinstance(y, dict):
        for k in sorted(set(x) | set(y)):
            if k not in y: print(f"only old: {path}{k}")
            elif k not in x: print(f"new field: {path}{k}")
            else: walk(x[k], y[k], f"{path}{k}.")
    elif x != y and path not in ("wall_time_s.", "steps_per_second."):
        print(f"DIFF {path[:-1]}: {x!r} -> {y!r}")
walk(a, b, "")
PY
)
  if grep -q -e DIFF -e "only old" <<<"$report"; then
    echo "DIFFERS  $name: summary.json"; echo "$report" | sed 's/^/         /'; differ=$((differ + 1))
  else
    echo "same     $name${report:+ ($(echo "$report" | tr '\n' ';'))}"; same=$((same + 1))
  fi
done
echo "$same of ${#files[@]} the same, $differ differ (results in $work)"
[ "$differ" = 0 ]
