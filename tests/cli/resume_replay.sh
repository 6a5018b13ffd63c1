#!/usr/bin/env bash
# End-to-end exactness of the shear pipeline through the real binary:
#  - a run killed with SIGKILL mid-shear and resumed (`shear --resume`) writes bitwise the
#    snapshots, thermo.csv and final state of an uninterrupted run;
#  - SIGTERM writes a checkpoint and exits 4; resuming with another thread count is bitwise;
#  - replay from snapshot k to the step of snapshot k+1 reproduces its hash; replay --verify
#    passes on an intact run and fails (exit 1) naming the snapshot on a tampered one.
# Usage: resume_replay.sh GRAINFORK_BINARY
set -euo pipefail
gf="$1"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
cat > cfg.toml <<'CFG'
[system]
n = 64
seed = 7
[preparation]
compaction_rate = 4e-3
relax_time = 50.0
check_every = 250
ke_per_grain = 1e-8
[shear]
dt = 5e-3
rate = 1e-4
gamma_max = 0.06
[snapshots]
strains = [0.0, 0.002, 0.004, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06]
[output]
thermo_every = 200
checkpoint_every = 3000
[branches]
kinds = []
CFG
fail() { echo "FAIL: $*" >&2; exit 1; }
snap_hashes() { /usr/bin/python3 -c "import json,sys; m=json.load(open(sys.argv[1]+'/manifest.json')); print(' '.join(s['state_hash'] for s in m['snapshots']), m['final_hash'], m['shear_status'])" "$1"; }
count_snaps() { /usr/bin/python3 -c "import json,sys; print(len(json.load(open(sys.argv[1]+'/manifest.json'))['snapshots']))" "$1" 2>/dev/null || echo 0; }

"$gf" run cfg.toml --out A --quiet
ref="$(snap_hashes A)"
case "$ref" in *complete) ;; *) fail "reference run did not complete: $ref" ;; esac

# SIGKILL mid-shear, then resume
"$gf" prepare cfg.toml --out B --quiet
"$gf" shear B --quiet --threads 2 & pid=$!
for _ in $(seq 1 600); do
  [ "$(count_snaps B)" -ge 3 ] && break
  sleep 0.01
done
kill -9 "$pid" 2>/dev/null || fail "the shear finished before it could be killed (make it longer)"
wait "$pid" 2>/dev/null || true
[ "$(count_snaps B)" -lt 9 ] || fail "killed too late"
"$gf" shear B --resume --quiet --threads 1
[ "$(snap_hashes B)" = "$ref" ] || fail "kill+resume differs: $(snap_hashes B) vs $ref"
cmp A/thermo.csv B/thermo.csv || fail "thermo.csv differs after kill+resume"
for f in A/snapshots/*.gfsnap; do
  [ "$("$gf" info --json "$f" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')" = \
    "$("$gf" info --json "B/snapshots/$(basename "$f")" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')" ] || fail "snapshot $f differs"
done
echo "ok: SIGKILL + resume is bitwise"

# SIGTERM: checkpoint + exit 4, resume with a different thread count
"$gf" prepare cfg.toml --out C --quiet
"$gf" shear C --quiet --threads 1 & pid=$!
for _ in $(seq 1 600); do
  [ "$(count_snaps C)" -ge 2 ] && break
  sleep 0.01
done
kill -TERM "$pid"
set +e; wait "$pid"; rc=$?; set -e
[ "$rc" = 4 ] || fail "SIGTERM exit code $rc, expected 4"
[ -f C/checkpoint.gfsnap ] || fail "no checkpoint after SIGTERM"
"$gf" shear C --resume --quiet --threads 2
[ "$(snap_hashes C)" = "$ref" ] || fail "SIGTERM+resume differs"
cmp A/thermo.csv C/thermo.csv || fail "thermo.csv differs after SIGTERM+resume"
echo "ok: SIGTERM checkpoint + resume (1 -> 2 threads) is bitwise"

# replay k -> k+1
first="$(ls A/snapshots | sed -n 3p)"; second="$(ls A/snapshots | sed -n 4p)"
step2="$("$gf" info --json "A/snapshots/$second" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["step"])')"
"$gf" replay "A/snapshots/$first" --to-step "$step2" --out replayed.gfsnap --dump-every 50 --dump frames.xyz > /dev/null
h1="$("$gf" info --json replayed.gfsnap | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')"
h2="$("$gf" info --json "A/snapshots/$second" | /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["state_hash"])')"
[ "$h1" = "$h2" ] || fail "replay $first -> step $step2 differs from $second"
[ -s frames.xyz ] || fail "no XYZ frames dumped"
"$gf" replay --verify A > verify.txt || fail "verify failed on an intact run: $(cat verify.txt)"
[ "$(grep -c ' match ' verify.txt)" = 9 ] || fail "verify did not report 9 matches: $(cat verify.txt)"
echo "ok: replay and replay --verify"

# tamper: swap two snapshot files -> verify fails and names them
cp A/snapshots/"$(ls A/snapshots | sed -n 6p)" A/snapshots/"$(ls A/snapshots | sed -n 5p)"
set +e; "$gf" replay --verify A > verify2.txt; rc=$?; set -e
[ "$rc" = 1 ] || fail "verify on a tampered run returned $rc"
grep -q MISMATCH verify2.txt || fail "verify did not report the mismatch"
echo "ok: replay --verify catches a tampered snapshot"
