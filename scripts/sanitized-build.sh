#!/usr/bin/env bash
# The one sanitized build tree, build-san/: clang with ASan + UBSan, the libFuzzer targets and the
# unit tests, so that the fuzz pass (scripts/fuzz.sh) and the sanitizer pass of the unit tests
# (scripts/test.sh --sanitize) share every compiled library. Installs clang if it is missing.
#   scripts/sanitized-build.sh [TARGET...]   builds the targets (default: all)
# -O1 -g1: the sanitizers need neither more optimisation nor more debug information than line
# tables for their reports. No benchmarks, no Python module (an ASan library cannot be loaded by
# a Python interpreter built without it; the Release pass runs the Python tests).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-san"
"$root/scripts/install-deps.sh" --extra clang libclang-rt-14-dev libomp-14-dev
mkdir -p "$build"
if ! CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DGRAINFORK_SANITIZE=ON \
    -DGRAINFORK_FUZZ=ON -DGRAINFORK_TESTS=ON -DGRAINFORK_BENCH=OFF -DGRAINFORK_PYTHON=OFF \
    >"$build/configure.log" 2>&1; then
  cat "$build/configure.log" >&2
  exit 2
fi
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$build" -j"$(nproc)" "${targets[@]}"
