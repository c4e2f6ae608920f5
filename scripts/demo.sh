#!/usr/bin/env bash
# The main job: start capture-server on loopback, submit the paper's four
# cases and a spatial case with its LS twin, watch one live over DDS at real time, fetch every result into
# results/, and print the comparison table. Installs what is missing
# (Debian 12, as root or with sudo), builds, runs, stops the server.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh build
cmake --preset app >/dev/null
cmake --build --preset app --target capture-server capturectl capture-sim
bin=build/app
out="${RESULTS_DIR:-results}"
data="$out/server-data"
rm -rf "$data"  # a fresh store each demo, so the watched run is live
domain="${CAPTURE_DDS_DOMAIN:-0}"
mkdir -p "$out"
rm -f "$out/server.port"
export CYCLONEDDS_URI="file://$PWD/deploy/cyclonedds-loopback.xml"

"$bin/server/capture-server" --listen 127.0.0.1:0 --port-file "$out/server.port" --data-dir "$data" \
  --dds-domain "$domain" --dds-config deploy/cyclonedds-loopback.xml --log-level warn &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null; wait $server_pid 2>/dev/null || true' EXIT
for _ in $(seq 500); do [ -s "$out/server.port" ] && break; sleep 0.02; done
addr=$(cat "$out/server.port")
ctl=("$bin/client/capturectl" --server "$addr" --dds-domain "$domain" --dds-config deploy/cyclonedds-loopback.xml)
"${ctl[@]}" health
echo "capture-server on $addr (pid $server_pid), data in $data"

cases=(paper_t1_45deg_parametric_lse paper_t2_0deg_parametric_lse paper_t2_0deg_free_shape_lse
       paper_t1_45deg_parametric_ls paper_t1_45deg_free_shape_ls paper_t2_0deg_parametric_ls paper_t2_0deg_free_shape_ls)
declare -A run
for c in "${cases[@]}"; do
  run[$c]=$("${ctl[@]}" submit "scenarios/$c.json" --request-id "demo-$c")
  echo "submitted $c as ${run[$c]}"
done
watched=paper_t1_45deg_free_shape_lse
echo
echo "== watching $watched live over DDS, at real time =="
run[$watched]=$("${ctl[@]}" submit "scenarios/$watched.json" --realtime-factor 1 --request-id "demo-$watched-rt")
"${ctl[@]}" watch "${run[$watched]}" | awk 'NR % 10 == 1 || /event/'
echo
dirs=()
for c in "${cases[@]}" "$watched"; do
  "${ctl[@]}" wait "${run[$c]}" >/dev/null
  "${ctl[@]}" fetch "${run[$c]}" --out "$out/$c"
  dirs+=("$out/$c")
done
# A spatial case (the 7-DOF servicer from its URDF, 3-D reactionless capture) and its LS
# twin: the twin queued, the LSE case watched live, both fetched; in the table and figures below.
echo
sp=servicer_7dof_free_shape_lse_position
sp_ls=servicer_7dof_free_shape_ls_position
run[$sp_ls]=$("${ctl[@]}" submit "scenarios/spatial/$sp_ls.json" --request-id "demo-$sp_ls")
echo "submitted $sp_ls as ${run[$sp_ls]}"
echo "== watching $sp live over DDS, at real time =="
run[$sp]=$("${ctl[@]}" submit "scenarios/spatial/$sp.json" --realtime-factor 1 --request-id "demo-$sp-rt")
"${ctl[@]}" watch "${run[$sp]}" | awk 'NR % 10 == 1 || /event/'
for c in "$sp" "$sp_ls"; do
  "${ctl[@]}" wait "${run[$c]}" >/dev/null
  "${ctl[@]}" fetch "${run[$c]}" --out "$out/$c"
done
echo
"$bin/client/capture-sim" compare "${dirs[@]}" "$out/$sp" "$out/$sp_ls" | tee "$out/compare.txt"
echo
# The paper's figures of each case, and the two methods overlaid per target line.
"$bin/client/capture-sim" plot "${dirs[@]}" --out "$out/figures"
# The spatial pair: 3-D strobes, reaction moment and attitude of each, and LSE against LS.
"$bin/client/capture-sim" plot "$out/$sp" "$out/$sp_ls" --out "$out/figures/lse_vs_ls_$sp" >/dev/null
for t in t1_45deg t2_0deg; do
  "$bin/client/capture-sim" plot "$out/paper_${t}_parametric_lse" "$out/paper_${t}_free_shape_lse" --out "$out/figures/compare_$t" >/dev/null
  for m in parametric free_shape; do  # reactionless against the least-squares reference
    "$bin/client/capture-sim" plot "$out/paper_${t}_${m}_lse" "$out/paper_${t}_${m}_ls" --out "$out/figures/lse_vs_ls_${t}_${m}" >/dev/null
  done
done
echo
echo "results in $out/: trajectory.csv, summary.json, scenario.json per case (fetched from the server), compare.txt,"
echo "and figures/ (strobe, abscissa, joints, capture_error per case; compare_* parametric vs free-shape;"
echo "lse_vs_ls_* the reactionless runs against the LS reference; lse_vs_ls_$sp the spatial pair's 3-D"
echo "strobes, reaction moment and attitude), PNG and SVG"
