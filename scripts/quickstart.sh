#!/usr/bin/env bash
# The README's main job: build what is missing, then run the whole pipeline on the built-in
# quickstart example (prepare, shear to γ = 0.3 with 19 snapshots, branches, analysis, figures).
# Usage: scripts/quickstart.sh [OUT_DIR]   (default runs/quickstart; an existing one is replaced)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/runs/quickstart}"
"$root/scripts/build.sh" --target grainfork  # the executable only: scripts/test.sh builds the rest
rm -rf "$out"
"$root/build/cli/grainfork" run "$root/examples/quickstart/config.toml" --out "$out"
echo "quickstart: results in $out (manifest.json, thermo.csv, snapshots/, branches/, analysis/)"
