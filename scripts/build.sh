#!/usr/bin/env bash
# Configures and builds grainfork (Release, deterministic flags) into build/ after installing
# any missing Debian packages. Usage: scripts/build.sh [--target T]... [extra cmake args...]
# (default: every target: the executable, tests, benchmarks, the Python module)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
# Ninja (installed with the dependencies): it compiles objects of different targets side by side,
# so both cores stay busy. CMake reads this for a new tree only; an existing one keeps its own.
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"
build="${GRAINFORK_BUILD_DIR:-$root/build}"
targets=()
while [ "${1:-}" = "--target" ]; do
  targets+=(--target "$2")
  shift 2
done
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j"$(nproc)" "${targets[@]}"
