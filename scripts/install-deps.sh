#!/usr/bin/env bash
# Installs grainfork's build and test dependencies from Debian 12 packages.
# Skips apt entirely when every package is already present (fast on a warm machine).
set -euo pipefail
packages=(
  build-essential cmake pkg-config
  libeigen3-dev capnproto libcapnp-dev libzstd-dev libgtest-dev libgmock-dev
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libarchive-dev
  libssl-dev python3 python3-matplotlib python3-numpy
)
if [ "${1:-}" = "--extra" ]; then shift; packages+=("$@"); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
