#!/usr/bin/env bash
# One dependency script for every entry point (README commands, .ci/run, deploy/Dockerfile).
# Installs the Debian 12 packages the build, tests and benchmarks need, only if missing.
# Usage: scripts/deps.sh [build|test]   (default: test, a superset of build)
set -euo pipefail
profile="${1:-test}"

build_pkgs=(build-essential cmake ninja-build pkg-config git lld
  libeigen3-dev libprotobuf-dev protobuf-compiler libcli11-dev
  libgrpc++-dev protobuf-compiler-grpc grpc-proto cyclonedds-dev cyclonedds-tools
  libspdlog-dev libsqlite3-dev gnuplot-nox libcpp-httplib-dev liburdfdom-dev
  libjs-three  # the dashboard's 3D view (three.js r111, embedded in capture-dashboard)
  libpq-dev)   # the PostgreSQL store backend (libpq)
test_pkgs=(libgtest-dev libgmock-dev libbenchmark-dev libmujoco-dev libqhull-dev libgl-dev libglx-dev libopengl-dev
  python3-grpcio python3-protobuf python3-yaml chromium python3-websocket openssl
  # the Python package (pybind11 bindings, gRPC client) and its notebook
  pybind11-dev python3-dev python3-numpy python3-matplotlib python3-pytest
  python3-ipykernel jupyter-nbconvert python3-nbconvert python3-nbformat
  # a second DDS vendor (Fast DDS) reads our topics
  libfastrtps-dev fastddsgen
  # a throw-away PostgreSQL server for the store and replica tests
  postgresql
  # tests/test_ros2_mcap checks the MCAP writer's CRCs against zlib's crc32 (find_package(ZLIB))
  zlib1g-dev
  # tests/test_dashboard_map reads the dashboard's HTTP answers with curl
  curl)

# clang: the sanitizer build (ASan + UBSan) and the libFuzzer targets it includes
fuzz_pkgs=(clang libclang-rt-14-dev)

pkgs=("${build_pkgs[@]}")
case "$profile" in
  test) pkgs+=("${test_pkgs[@]}" "${fuzz_pkgs[@]}") ;;
esac

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# the MCAP check reads files with @mcap/core on Node.js (node and npm). The machine image may
# carry NodeSource's nodejs (npm bundled), which conflicts with Debian's npm: with node present, add
# Debian's npm only beside Debian's nodejs (a dpkg-installed nodejs whose version is not NodeSource's).
if [ "$profile" = test ]; then
  if ! command -v node >/dev/null; then
    missing+=(nodejs npm)
  elif ! command -v npm >/dev/null; then
    node_deb="$(dpkg-query -W -f='${Status} ${Version}' nodejs 2>/dev/null || true)"
    if [[ "$node_deb" == "install ok installed "* && "$node_deb" != *nodesource* ]]; then
      missing+=(npm)
    else
      echo "deps.sh: node is not Debian's nodejs and has no npm: install npm with that node (the MCAP tests need it)" >&2
    fi
  fi
fi
if [ "${#missing[@]}" -eq 0 ]; then
  echo "deps.sh: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "deps.sh: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
