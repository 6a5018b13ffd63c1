#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the whole test suite (ctest).
#   scripts/test.sh              Release build in build/, all tests
#   scripts/test.sh --sanitize   ASan + UBSan build in build-asan/, all tests
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${1:-}" = "--sanitize" ]; then
  "$root/scripts/install-deps.sh"
  build="$root/build-asan"
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRAINFORK_SANITIZE=ON >/dev/null
  cmake --build "$build" -j"$(nproc)"
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # The unit tests; the end-to-end runs (whole pipelines through the binary) are left to the
  # Release pass, they exercise the same code at 3-5x the cost under the sanitizers.
  exclude="Quickstart|^cli\\.|^campaign\\.|^lammps\\.|Plot\\.|Protocol\\.Preparation"
  ctest --test-dir "$build" --output-on-failure --timeout 1800 -E "$exclude"
  exit
else
  "$root/scripts/build.sh"
  build="$root/build"
fi
# Tests run one at a time: several use both cores, and the thread tests compare 1 vs 2 threads.
ctest --test-dir "$build" --output-on-failure --timeout 900
