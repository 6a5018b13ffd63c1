#!/usr/bin/env bash
# Configures and builds grainfork (Release, deterministic flags) into build/ after installing
# any missing Debian packages. Usage: scripts/build.sh [extra cmake args...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
# Ninja (installed with the dependencies): it compiles objects of different targets side by side,
# so both cores stay busy. CMake reads this for a new tree only; an existing one keeps its own.
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
build="${GRAINFORK_BUILD_DIR:-$root/build}"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j"$(nproc)"
