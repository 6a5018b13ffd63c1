#!/usr/bin/env bash
# The one sanitized build tree, build-san/: clang with ASan + UBSan, the libFuzzer targets and the
# unit tests, so that the fuzz pass (scripts/fuzz.sh) and the sanitizer pass of the unit tests
# (scripts/test.sh --sanitize) share every compiled library. Installs clang if it is missing.
#   scripts/sanitized-build.sh [TARGET...]   builds the targets (default: all)
# -O1 -g1: line tables are all the sanitizers' reports need. Measured on 2 cores (cold, no
# ccache): -O1 compiles this tree in 425 CPU-s against 543 at -O2, and the unit tests take the
# same time under both (216 against 211 CPU-s); -O0 would halve the compile but make the tests
# 3-10x slower (the engine's loops, Eigen's fits). GRAINFORK_SAN_DEBUG_INFO=-g0 (CI: ~20% less
# compile) keeps UBSan's file:line (its checks embed them) and ASan's function names, without
# ASan's line numbers. No benchmarks, no Python module (an ASan library cannot be loaded by a Python interpreter
# built without it), no grainfork executable: the Release pass runs what goes through those.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-san"
"$root/scripts/install-deps.sh" --extra clang libclang-rt-14-dev libomp-14-dev
export CMAKE_GENERATOR="${CMAKE_GENERATOR:-Ninja}"  # a new tree only (scripts/build.sh)
mkdir -p "$build"
if ! CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 ${GRAINFORK_SAN_DEBUG_INFO:--g1} -DNDEBUG" \
    -DGRAINFORK_SANITIZE=ON -DGRAINFORK_FUZZ=ON -DGRAINFORK_TESTS=ON -DGRAINFORK_BENCH=OFF \
    -DGRAINFORK_PYTHON=OFF -DGRAINFORK_CLI=OFF \
    >"$build/configure.log" 2>&1; then
  cat "$build/configure.log" >&2
  exit 2
fi
targets=()
for t in "$@"; do targets+=(--target "$t"); done
cmake --build "$build" -j"$(nproc)" "${targets[@]}"
