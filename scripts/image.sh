#!/usr/bin/env bash
# Builds the container image with podman, without a Docker engine: the base
# images are made with debootstrap from the Debian mirror apt already uses,
# then deploy/Dockerfile is built (its test stage runs the suite; the runtime
# stage only builds if that passed). Where Docker exists,
# `docker build -f deploy/Dockerfile -t capture:dev .` works unchanged.
#   scripts/image.sh [TAG]      (default capture:dev)
set -euo pipefail
cd "$(dirname "$0")/.."
tag="${1:-capture:dev}"
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
for p in podman debootstrap; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="${missing:-} $p"
done
if [ -n "${missing:-}" ]; then
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
fi
if ! podman image exists docker.io/library/debian:bookworm; then
  mirror=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
  mirror="${mirror:-http://deb.debian.org/debian}"
  rootfs=$(mktemp -d /tmp/capture-rootfs.XXXXXX)
  $SUDO debootstrap --variant=minbase bookworm "$rootfs" "$mirror"
  $SUDO tar -C "$rootfs" -c . | podman import - docker.io/library/debian:bookworm
  $SUDO rm -rf "$rootfs"
  podman tag docker.io/library/debian:bookworm docker.io/library/debian:bookworm-slim
fi
podman build --isolation=chroot --pull=never -f deploy/Dockerfile --target test -t "${tag%:*}:test" .
podman build --isolation=chroot --pull=never -f deploy/Dockerfile --target runtime -t "$tag" .
podman image inspect "$tag" --format 'built {{.RepoTags}}: user {{.Config.User}}, entrypoint {{.Config.Entrypoint}}'
