#!/usr/bin/env bash
# Installs grainfork's build and test dependencies from Debian 12 packages.
# Skips apt entirely when every package is already present (fast on a warm machine).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev capnproto libcapnp-dev libzstd-dev libgtest-dev libgmock-dev
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libarchive-dev
  libssl-dev python3 python3-matplotlib python3-numpy ccache
  python3-dev pybind11-dev python3-pybind11 python3-pytest python3-meshio
)
# --extra PKG...: more packages (CI: clang for the fuzzer, lammps for the validation test,
# slurmctld slurmd slurm-client munge for the campaign test on a real local Slurm)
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
# Without an init system (containers, CI), packages with daemons (munge, slurmd, ...) would try
# to start them: a temporary policy-rc.d forbids that; the project starts what it needs itself.
policy=/usr/sbin/policy-rc.d
own_policy=0
if [ ! -e "$policy" ] && [ "$(cat /proc/1/comm 2>/dev/null)" != systemd ]; then
  printf '#!/bin/sh\nexit 101\n' | $SUDO tee "$policy" >/dev/null && $SUDO chmod +x "$policy" && own_policy=1
fi
trap '[ "$own_policy" = 1 ] && $SUDO rm -f "$policy"' EXIT
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
