#!/usr/bin/env bash
# Builds the snapshot-reader fuzzer (libFuzzer + ASan + UBSan, clang) in build-fuzz/ and runs it.
#   scripts/fuzz.sh [SECONDS]     default 30; CI calls it with a short time
# The corpus grows in build-fuzz/fuzz/corpus (kept between runs); seeds come from the checked-in
# fixture tests/data/snapshot-v1.gfsnap, plus fuzz/regressions/ (inputs that once failed: add
# each new crash input there once it is fixed). A crash, sanitizer report or leak fails the script and
# leaves the input in build-fuzz/fuzz/artifacts/.
set -euo pipefail
seconds="${1:-30}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-fuzz"
jobs="${GRAINFORK_FUZZ_BUILD_JOBS:-2}"

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }
mkdir -p "$build"
if ! CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DGRAINFORK_FUZZ=ON -DGRAINFORK_TESTS=OFF >"$build/configure.log" 2>&1; then
  cat "$build/configure.log" >&2
  exit 2
fi
cmake --build "$build" -j"$jobs" --target fuzz_snapshot grainfork_fuzz_seeds

seeds="$build/fuzz/seeds"
corpus="$build/fuzz/corpus"
artifacts="$build/fuzz/artifacts"
rm -rf "$seeds"
mkdir -p "$corpus" "$artifacts"
"$build/fuzz/grainfork_fuzz_seeds" "$root/tests/data/snapshot-v1.gfsnap" "$seeds"

echo "fuzz.sh: fuzzing decode_snapshot for ${seconds}s" >&2
"$build/fuzz/fuzz_snapshot" -max_total_time="$seconds" -max_len=16384 -timeout=10 \
  -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$artifacts/" \
  "$corpus" "$seeds" "$root/fuzz/regressions"
