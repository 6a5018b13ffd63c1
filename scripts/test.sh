#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the whole test suite (ctest).
#   scripts/test.sh              Release build in build/, all tests
#   scripts/test.sh --sanitize   ASan + UBSan (clang) build in build-san/, the unit tests
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${1:-}" = "--sanitize" ]; then
  # clang ASan + UBSan in build-san/, the tree the fuzz targets are built in too
  "$root/scripts/sanitized-build.sh"
  build="$root/build-san"
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # The unit tests; the end-to-end runs (whole pipelines through the binary) are left to the
  # Release pass, they exercise the same code at 3-5x the cost under the sanitizers: this tree
  # has no grainfork executable, so they are not defined here, and the branch-process tests that
  # start it skip. Two at a time: they are single-threaded but for a few, and passive OpenMP
  # waits keep those from spinning against each other (results do not depend on it).
  # Also left out: the determinism tests that repeat one path many times over (a restart or a
  # neighbor-list rebuild at every step, a whole protocol twice): the same code as the tests
  # that run here once, at 10-20 s each under the sanitizers.
  exclude="Plot\\.|Protocol\\.Preparation|Protocol\\.SameSeed|Determinism\\.RestartAtEveryStep|Determinism\\.RebuildEveryStep"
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
