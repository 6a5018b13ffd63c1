#!/usr/bin/env bash
# Events end to end through the binary (issue 15): `grainfork run` with [events] writes
# events.csv and the rewound states; each "before" state is bitwise the state `replay` reaches
# from prepared.gfsnap at its step; a shear killed with SIGKILL and resumed writes the same
# catalog and rewound states; `events` prints the catalog; `branch --at-event` runs a kind from
# one; `replay --verify` covers them; bad [events] keys are refused with exit 2.
# Usage: events.sh GRAINFORK_BINARY
set -euo pipefail
gf="$1"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
cat > cfg.toml <<'CFG'
[system]
n = 64
seed = 11
[preparation]
compaction_rate = 4e-3
relax_time = 20.0
check_every = 100
ke_per_grain = 1e-8
tolerance = 0.02
[shear]
dt = 5e-3
rate = 5e-4
gamma_max = 0.04
[snapshots]
strains = [0.0, 0.01, 0.02, 0.04]
[branches]
kinds = []
[output]
thermo_every = 50
checkpoint_minutes = 0
[events]
every = 10
drop_relative = 0.02
rewind_peak = true
rewind_largest = 3
rewind_before_steps = 120
rewind_after = true
rewind_after_steps = 30
keyframe_every = 1500
CFG
fail() { echo "FAIL: $*" >&2; exit 1; }
py() { /usr/bin/python3 -c "$@"; }
hash_of() { "$gf" info --json "$1" | py 'import json,sys; print(json.load(sys.stdin)["state_hash"])'; }
event_states() { py "import json,sys; m=json.load(open(sys.argv[1]+'/manifest.json')); print(' '.join(e['file']+':'+e['state_hash'] for e in m.get('event_snapshots', [])))" "$1"; }
count_snaps() { py "import json,sys; print(len(json.load(open(sys.argv[1]+'/manifest.json'))['snapshots']))" "$1" 2>/dev/null || echo 0; }
# kill_mid_shear DIR PID WHAT: SIGKILL once DIR lists 2 snapshots (of 4), before the end
kill_mid_shear() {
  for _ in $(seq 1 1000); do
    [ "$(count_snaps "$1")" -ge 2 ] && break
    sleep 0.01
  done
  kill -9 "$2" 2>/dev/null || fail "the $3 finished before it could be killed"
  wait "$2" 2>/dev/null || true
  [ "$(count_snaps "$1")" -lt 4 ] || fail "the $3 was killed too late"
}

"$gf" run cfg.toml --out A --quiet 2> run.log || fail "run failed: $(cat run.log)"
[ -s A/events.csv ] || fail "no events.csv"
ref="$(event_states A)"
[ -n "$ref" ] || fail "no rewound states"
# each before state = a fresh replay from the prepared state to its step
py "import json; m=json.load(open('A/manifest.json')); print('\n'.join(f\"{e['file']} {e['step']} {e['state_hash']}\" for e in m['event_snapshots'] if e['when']=='before'))" > before.txt
n=0
while read -r file step hash; do
  "$gf" replay A/prepared.gfsnap --to-step "$step" --out fresh.gfsnap > /dev/null
  [ "$(hash_of fresh.gfsnap)" = "$hash" ] || fail "$file differs from a fresh replay to step $step"
  n=$((n + 1))
done < before.txt
[ "$n" -ge 3 ] || fail "only $n before states"
echo "ok: $n rewound states are those of a fresh replay from prepared.gfsnap"

# SIGKILL mid-shear, then resume: the same catalog and rewound states
"$gf" prepare cfg.toml --out B --quiet
"$gf" shear B --quiet & pid=$!
kill_mid_shear B "$pid" shear
"$gf" shear B --resume --quiet
cmp A/events.csv B/events.csv || fail "events.csv differs after kill + resume"
[ "$(event_states B)" = "$ref" ] || fail "rewound states differ after kill + resume"
echo "ok: SIGKILL + resume gives the same catalog and rewound states"

# `run` makes the rewinds in its branch pool (events/rewind_<id>/, a job each, the states as
# `shear` makes them in its own process); SIGKILL mid-shear and rerun: the same states again
n=$(ls A/events/rewind_*/result.json 2> /dev/null | wc -l)
[ "$n" -ge 3 ] || fail "run made $n rewinds in the pool"
ls A/events/rewind_*/stderr.log > /dev/null || fail "no pool process ran the rewinds"
"$gf" prepare cfg.toml --out C --quiet
export GRAINFORK_PYTHON=/bin/true  # C's figures are not what this checks: not drawn
"$gf" run cfg.toml --out C --quiet & pid=$!
kill_mid_shear C "$pid" run
"$gf" run cfg.toml --out C --quiet 2> rerun.log || fail "rerun failed: $(cat rerun.log)"
[ "$(event_states C)" = "$ref" ] || fail "rewound states differ after kill + rerun of run"
unset GRAINFORK_PYTHON
echo "ok: run's pool rewinds, SIGKILL + rerun gives the same rewound states"

"$gf" events A > events.txt
grep -q " peak " events.txt || fail "events does not list the peak: $(cat events.txt)"
grep -q "events/event_" events.txt || fail "events does not list the rewound states"
"$gf" events A --csv | cmp - A/events.csv || fail "events --csv is not events.csv"
"$gf" replay --verify A > verify.txt || fail "verify failed: $(cat verify.txt)"
grep -q "events/event_.*match" verify.txt || fail "verify does not cover the rewound states"
grep -q "keyframes/.*match" verify.txt || fail "verify does not cover the keyframes"
echo "ok: events, replay --verify"

"$gf" branch A --at-event largest:1 --kind oscillatory-shear --quiet
ls A/branches/event_*_before/oscillatory-shear/result.json > /dev/null || fail "no branch result from the event state"
set +e; "$gf" branch A --at-event largest:x --kind oscillatory-shear --quiet 2> bad.txt; rc=$?; set -e
[ "$rc" = 2 ] || fail "--at-event largest:x: exit $rc"
grep -q "N must be an integer" bad.txt || fail "--at-event message: $(cat bad.txt)"
echo "ok: branch --at-event"

printf '[events]\nevery = 10\npeak_fraction = 2\n' > bad.toml
set +e; "$gf" run bad.toml --out X 2> bad.txt; rc=$?; set -e
[ "$rc" = 2 ] || fail "bad [events]: exit $rc"
grep -q "events.peak_fraction = 2: must be in (0, 1)" bad.txt || fail "message: $(cat bad.txt)"
[ ! -e X ] || fail "a refused config left a directory"
echo "ok: bad [events] input"
