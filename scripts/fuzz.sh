#!/usr/bin/env bash
# Builds the libFuzzer targets (libFuzzer + ASan + UBSan, clang) in build-fuzz/ and runs each.
#   scripts/fuzz.sh [SECONDS [TARGET...]]   SECONDS per target, default 30; CI calls it with a
#                                            short time. Targets (default: all):
#     snapshot          the snapshot reader (decode_snapshot)
#     run_config        the TOML run configuration (RunConfig::from_string)
#     campaign          the campaign file and its expansion (CampaignSpec, CampaignPlan)
#     lammps_data       LAMMPS data files (parse_lammps_data)
#     archive_manifest  archive manifests (parse_archive_manifest)
# A target's corpus grows in build-fuzz/fuzz/corpus/TARGET (kept between runs); its seeds are
# fuzz/seeds/TARGET/ (the snapshot's are made from the fixture tests/data/snapshot-v1.gfsnap)
# and fuzz/regressions/TARGET/ (inputs that once failed: add each new crash input there once
# it is fixed). A crash, a sanitizer report, a leak or a violated property fails the script and
# leaves the input in build-fuzz/fuzz/artifacts/TARGET/.
set -euo pipefail
seconds="${1:-30}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(snapshot run_config campaign lammps_data archive_manifest)
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-fuzz"
jobs="${GRAINFORK_FUZZ_BUILD_JOBS:-2}"

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }
mkdir -p "$build"
# -O1: the fuzzers' inputs are small, instrumented code needs little optimisation to be fast
if ! CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" \
    -DGRAINFORK_FUZZ=ON -DGRAINFORK_TESTS=OFF -DGRAINFORK_BENCH=OFF >"$build/configure.log" 2>&1; then
  cat "$build/configure.log" >&2
  exit 2
fi
names=()
for t in "${targets[@]}"; do names+=("fuzz_$t"); done
cmake --build "$build" -j"$jobs" --target "${names[@]}" grainfork_fuzz_seeds

for t in "${targets[@]}"; do
  seeds="$root/fuzz/seeds/$t"
  corpus="$build/fuzz/corpus/$t"
  artifacts="$build/fuzz/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  if [ "$t" = snapshot ]; then
    seeds="$build/fuzz/seeds/snapshot"
    rm -rf "$seeds"
    "$build/fuzz/grainfork_fuzz_seeds" "$root/tests/data/snapshot-v1.gfsnap" "$seeds"
  fi
  max_len=4096
  [ "$t" = snapshot ] && max_len=16384
  echo "fuzz.sh: fuzzing $t for ${seconds}s" >&2
  "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$artifacts/" \
    "$corpus" "$seeds" "$root/fuzz/regressions/$t"
done
