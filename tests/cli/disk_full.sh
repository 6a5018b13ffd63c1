#!/usr/bin/env bash
# A full disk is a run failure (exit 1) naming the file, not bad input (exit 2), and damages
# nothing already written, on a real small file system (a 200 kB tmpfs: skipped, exit 77,
# where it cannot be mounted):
#  - `archive pack` onto it exits 1 and leaves no partial or temporary file;
#  - `grainfork run` onto it exits 1 during the shear; the manifest, the prepared state and
#    every snapshot it lists are intact (their state hashes check), no temporary file is left;
#  - once there is room again (remount), the same command finishes the run with the bits of a
#    run on a roomy disk (final and snapshot hashes, thermo.csv, moduli.csv, relaxation.csv).
# Usage: disk_full.sh GRAINFORK_BINARY
set -euo pipefail
gf="$(realpath "$1")"
here="$(cd "$(dirname "$0")" && pwd)"
work="$(mktemp -d)"
mnt="$work/small"
cleanup() {
    umount "$mnt" 2>/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT
trap "exit 1" INT TERM
cd "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
mkdir -p "$mnt"
if [ "$(id -u)" != 0 ] || ! mount -t tmpfs -o size=200k,mode=0755 tmpfs "$mnt" 2> mount.log; then
    echo "disk_full: SKIPPED: cannot mount a small tmpfs here ($(cat mount.log 2>/dev/null)); needs root"
    exit 77
fi

source "$here/common.sh"
small_run_config > cfg.toml
stand_in_plot plot.py  # matplotlib's figures would not fit in 200 kB
export GRAINFORK_PLOT_SCRIPT="$work/plot.py"
bits() { run_bits "$1"; }

"$gf" run cfg.toml --out REF --quiet 2> ref.log || { cat ref.log; fail "reference run exited $?"; }
ref="$(bits REF)"

echo "== archive pack onto a full disk"
rc=0; "$gf" archive pack REF -o "$mnt/ref.tar" 2> pack.log || rc=$?
[ "$rc" = 1 ] || { cat pack.log; fail "archive pack onto a full disk exited $rc, not 1"; }
grep -q "$mnt/ref.tar: .*No space left on device" pack.log || { cat pack.log; fail "the message does not name the archive and the cause"; }
[ -z "$(ls -A "$mnt")" ] || { ls -la "$mnt"; fail "archive pack left files behind"; }

echo "== grainfork run onto a full disk"
rc=0; "$gf" run cfg.toml --out "$mnt/run" --quiet 2> run.log || rc=$?
[ "$rc" = 1 ] || { cat run.log; fail "a run onto a full disk exited $rc, not 1"; }
grep -q "$mnt/run/.*No space left on device" run.log || { cat run.log; fail "the message does not name the file and the cause"; }
echo "   $(grep -o "$mnt/run/[^:]*: [^(]*(No space left on device)" run.log | head -1)"
/usr/bin/python3 - "$mnt/run" "$gf" <<'PY' || fail "what was written is damaged"
import json, subprocess, sys, pathlib
d, gf = pathlib.Path(sys.argv[1]), sys.argv[2]
m = json.load(open(d / "manifest.json"))  # a complete manifest (atomic writes)
assert m["prepared_hash"], "the disk filled before the shear: make the tmpfs larger"
def state_hash(f):
    return json.loads(subprocess.run([gf, "info", "--json", str(f)], check=True,
                                     capture_output=True).stdout)["state_hash"]
assert state_hash(d / "prepared.gfsnap") == m["prepared_hash"]
for s in m["snapshots"]:
    assert state_hash(d / s["file"]) == s["state_hash"], s["file"]
if m["checkpoint_hash"]:
    assert state_hash(d / "checkpoint.gfsnap") == m["checkpoint_hash"]
left = [str(p) for p in d.rglob(".*.tmp.*")]
assert not left, left
print("   intact: prepared state, %d snapshot(s), manifest (%s)" % (len(m["snapshots"]), m["shear_status"]))
PY

echo "== room again: the same command finishes the run"
mount -o remount,size=20m "$mnt"
"$gf" run cfg.toml --out "$mnt/run" --quiet 2> rerun.log || { cat rerun.log; fail "the rerun exited $?"; }
[ "$(bits "$mnt/run")" = "$ref" ] || fail "the rerun after a full disk differs from the reference"
echo "disk_full: OK"
