#!/usr/bin/env bash
# Builds the libFuzzer targets (libFuzzer + ASan + UBSan, clang) in build-san/ and runs each.
#   scripts/fuzz.sh [SECONDS [TARGET...]]   SECONDS per target, default 30; CI calls it with a
#                                            short time. Targets (default: all):
#     snapshot          the snapshot reader (decode_snapshot)
#     run_config        the TOML run configuration (RunConfig::from_string)
#     campaign          the campaign file and its expansion (CampaignSpec, CampaignPlan)
#     lammps_data       LAMMPS data files (parse_lammps_data)
#     archive_manifest  archive manifests (parse_archive_manifest)
# A target's corpus grows in build-san/fuzz/corpus/TARGET (kept between runs); its seeds are
# fuzz/seeds/TARGET/ (the snapshot's are made from the fixture tests/data/snapshot-v1.gfsnap)
# and fuzz/regressions/TARGET/ (inputs that once failed: add each new crash input there once
# it is fixed). A crash, a sanitizer report, a leak or a violated property fails the script and
# leaves the input in build-san/fuzz/artifacts/TARGET/.
set -euo pipefail
seconds="${1:-30}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(snapshot run_config campaign lammps_data archive_manifest)
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-san"  # shared with the sanitized unit tests (scripts/sanitized-build.sh)
names=()
for t in "${targets[@]}"; do names+=("fuzz_$t"); done
"$root/scripts/sanitized-build.sh" "${names[@]}" grainfork_fuzz_seeds

# The targets run side by side (each for SECONDS of wall time), each into its own log, printed
# when it ends; the script fails if any fails.
pids=()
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
    "$corpus" "$seeds" "$root/fuzz/regressions/$t" > "$build/fuzz/$t.log" 2>&1 &
  pids+=("$!")
done
failed=()
for k in "${!targets[@]}"; do
  t="${targets[$k]}"
  if wait "${pids[$k]}"; then
    echo "fuzz.sh: $t: $(grep -E '^Done [0-9]+ runs' "$build/fuzz/$t.log" || echo 'done')" >&2
  else
    cat "$build/fuzz/$t.log" >&2
    failed+=("$t")
  fi
done
[ ${#failed[@]} -eq 0 ] || { echo "fuzz.sh: FAILED: ${failed[*]} (inputs in $build/fuzz/artifacts/)" >&2; exit 1; }
