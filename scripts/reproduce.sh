#!/usr/bin/env bash
# The main job: reproduce the paper's four capture cases (and their LS
# twins) into results/, then print the side-by-side table.
# Installs what is missing (Debian 12, as root or with sudo), builds, runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh build
cmake --preset app >/dev/null
cmake --build --preset app --target capture-sim
out="${RESULTS_DIR:-results}"
mkdir -p "$out"
dirs=()
for sc in scenarios/paper_*.json; do
  name=$(basename "$sc" .json)
  build/app/client/capture-sim run "$sc" --out "$out/$name"
  dirs+=("$out/$name")
done
echo
build/app/client/capture-sim compare "${dirs[@]}" | tee "$out/compare.txt"
echo
echo "results in $out/ (trajectory.csv, summary.json, timing.json per case; compare.txt)"
