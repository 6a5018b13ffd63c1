#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the whole test suite (ctest).
#   scripts/test.sh              Release build in build/, all tests
#   scripts/test.sh --sanitize   ASan + UBSan build in build-asan/, the unit tests
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${1:-}" = "--sanitize" ]; then
  "$root/scripts/install-deps.sh"
  build="$root/build-asan"
  # -O1 -g1: the sanitizers need neither more optimisation nor more debug information than
  # line tables for their reports, and the tree builds in two thirds of the time of -O2 -g;
  # no benchmarks, no Python module (an ASan library cannot be loaded by a Python interpreter
  # built without it; the Release pass runs the Python tests)
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DGRAINFORK_SANITIZE=ON \
    -DGRAINFORK_BENCH=OFF -DGRAINFORK_PYTHON=OFF >/dev/null
  cmake --build "$build" -j"$(nproc)"
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # The unit tests; the end-to-end runs (whole pipelines through the binary) are left to the
  # Release pass, they exercise the same code at 3-5x the cost under the sanitizers. Two at a
  # time: they are single-threaded but for a few, and passive OpenMP waits keep those from
  # spinning against each other (results do not depend on it).
  exclude="Quickstart|^cli\\.|^campaign\\.|^lammps\\.|Plot\\.|Protocol\\.Preparation"
  OMP_WAIT_POLICY=passive ctest --test-dir "$build" --output-on-failure --timeout 1800 \
    -j"$(nproc)" -E "$exclude"
  exit
else
  "$root/scripts/build.sh"
  build="$root/build"
fi
# Two at a time, but the tests that use both cores (PROCESSORS 2: thread-count comparisons,
# branch processes, whole runs and campaigns) run alone.
ctest --test-dir "$build" --output-on-failure --timeout 900 -j"$(nproc)"
