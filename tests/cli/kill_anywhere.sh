#!/usr/bin/env bash
# Kill it anywhere (issue 18), through the real binary on a small run with branches:
#  - `grainfork run` SIGKILLed as a whole process group at random instants (one of them while
#    branch jobs run, which must die with it: checked by process id), then the same command
#    again: final state hash, every snapshot hash, thermo.csv, moduli.csv and relaxation.csv
#    equal to an uninterrupted run's; twice in a row in one directory too;
#  - the same with SIGTERM and with SIGINT (Ctrl-C: the foreground process group) — exit 4,
#    then the rerun finishes the job;
#  - the older chain `shear --resume`, `branch`, `analyze`, `plot` on a killed run gives the
#    same bits;
#  - a rerun with a changed configuration is refused (exit 2, naming the keys) and changes
#    nothing in the directory, killed or complete;
#  - wall-clock checkpoints (every 0.12 s in the killed runs) change no result: the reference
#    run has none.
# The instants are drawn at random (printed; KILL_SEED=N repeats a draw). The figures are drawn
# by a stand-in script (common.sh) that takes a moment and writes one file.
# Usage: kill_anywhere.sh GRAINFORK_BINARY
set -euo pipefail
gf="$(realpath "$1")"
here="$(cd "$(dirname "$0")" && pwd)"
work="$(mktemp -d)"
pids_file="$work/started"
cleanup() {  # nothing of ours may outlive the test, whatever happened
    if [ -s "$pids_file" ]; then while read -r p; do kill -KILL -- "-$p" 2>/dev/null || true; done < "$pids_file"; fi
    rm -rf "$work"
}
trap cleanup EXIT
trap "exit 1" INT TERM
cd "$work"
seed="${KILL_SEED:-$RANDOM}"
RANDOM=$seed
echo "kill_anywhere: KILL_SEED=$seed"
fail() { echo "FAIL: $*" >&2; exit 1; }

source "$here/common.sh"
stand_in_plot plot.py
export GRAINFORK_PLOT_SCRIPT="$work/plot.py"
{ small_run_config; echo "checkpoint_minutes = 0.0"; } > ref.toml
{ small_run_config; echo "checkpoint_minutes = 0.002"; } > cfg.toml
bits() { run_bits "$1"; }
now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
secs() { printf '%d.%03d' $(($1 / 1000)) $(($1 % 1000)); }  # milliseconds as sleep's seconds
instant() { secs $((T * ($1 + RANDOM % $2) / 100)); }           # a random instant, in % of T
# grainfork run in its own process group (setsid; a background job of a script is no group
# leader, so setsid execs in place), in the background; sets pid, which is also the group id
start_run() {  # DIR [CONFIG]
    setsid "$gf" run "${2:-cfg.toml}" --out "$1" --quiet > /dev/null 2>> "$work/log" &
    pid=$!
    echo $pid >> "$pids_file"
}
# pid:starttime of every descendant of $1 (start times tell a reused pid apart)
descendants() {
    local kids
    kids="$(cat /proc/"$1"/task/*/children 2>/dev/null || true)"
    for k in $kids; do
        local t
        t="$(cut -d' ' -f22 "/proc/$k/stat" 2>/dev/null || true)"
        [ -n "$t" ] && echo "$k:$t"  # else it has just ended
        descendants "$k"
    done
}
none_alive() {  # pid:starttime lines; true once none of them lives (waits up to 5 s)
    for _ in $(seq 50); do
        local alive=0
        for e in $1; do
            [ "$(cut -d' ' -f22 "/proc/${e%%:*}/stat" 2>/dev/null)" = "${e#*:}" ] && alive=1
        done
        [ $alive = 0 ] && return 0
        sleep 0.1
    done
    return 1
}
phase() {  # what DIR was doing (for the log)
    /usr/bin/python3 - "$1" <<'PY'
import json, os, sys
d = sys.argv[1]
try:
    m = json.load(open(d + "/manifest.json"))
except Exception:
    print("preparation"); sys.exit()
if not m["prepared_hash"]: print("preparation (checkpoint at step %d)" % m["checkpoint_step"]); sys.exit()
if m["shear_status"] != "complete": print("shear, %d snapshots" % len(m["snapshots"])); sys.exit()
jobs = [r for r, _, f in os.walk(d + "/branches") if "result.json" in f]
print("branches (%d done) or analysis" % len(jobs))
PY
}
finish_rerun() {  # DIR: the same command again, to the end
    "$gf" run cfg.toml --out "$1" --quiet 2>> "$work/log" || { tail -20 "$work/log"; fail "rerun in $1 exited $?"; }
}

echo "== reference: uninterrupted, no wall-clock checkpoints"
t0="$(now_ms)"
"$gf" run ref.toml --out REF --quiet 2>> "$work/log" || { tail -20 "$work/log"; fail "reference run exited $?"; }
T=$(($(now_ms) - t0))  # milliseconds
ref="$(bits REF)"
case "$ref" in complete*) ;; *) fail "reference run did not complete: $ref" ;; esac
echo "   $(secs $T) s"
[ "$(ls REF/snapshots | wc -l)" = 4 ] || fail "expected 4 snapshots"

echo "== SIGKILL of the whole process group while branch jobs run: none of them survives"
start_run K0
kids=""
for _ in $(seq 600); do
    kids="$(descendants "$pid")"
    [ -n "$kids" ] && break
    sleep 0.02
done
[ -n "$kids" ] || fail "no branch job was seen running (is the run too short?)"
kill -KILL -- "-$pid"
wait "$pid" 2>/dev/null || true
none_alive "$kids" || fail "processes outlived their SIGKILLed parent: $kids"
echo "   $(echo "$kids" | wc -w) child process(es) gone with it"
finish_rerun K0
[ "$(bits K0)" = "$ref" ] || fail "SIGKILL (branches running) + rerun differs"

for k in 1 2 3; do
    at="$(instant 5 90)"
    echo "== SIGKILL at $at s, then the same command"
    start_run "K$k"
    sleep "$at"
    kids="$(descendants "$pid")"
    echo "   killed in: $(phase "K$k")"
    kill -KILL -- "-$pid" 2>/dev/null || echo "   (it had finished)"
    wait "$pid" 2>/dev/null || true
    none_alive "$kids" || fail "processes outlived their SIGKILLed parent: $kids"
    finish_rerun "K$k"
    [ "$(bits "K$k")" = "$ref" ] || fail "SIGKILL at $at s + rerun differs"
done

echo "== killed twice in one directory; meanwhile a changed configuration is refused there and"
echo "   on a complete run, and changes nothing"
start_run KK; sleep "$(instant 10 30)"
kill -KILL -- "-$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true
start_run KK; sleep "$(instant 10 30)"
kill -KILL -- "-$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true
listing() { (cd "$1" && find . -printf '%p %s %T@\n' | sort && find . -type f -exec sha256sum {} + | sort); }
sed -e 's/^seed = 3/seed = 4/' -e 's/^rate = 1e-4/rate = 2e-4/' cfg.toml > other.toml
for d in KK REF; do
    before="$(listing "$d")"
    rc=0; "$gf" run other.toml --out "$d" --quiet 2> refused.log || rc=$?
    [ "$rc" = 2 ] || { cat refused.log; fail "a changed config on $d exited $rc, not 2"; }
    grep -q "system.seed = 3 in the run, 4 in the config" refused.log || { cat refused.log; fail "system.seed not named"; }
    grep -q "shear.rate" refused.log || { cat refused.log; fail "shear.rate not named"; }
    [ "$(listing "$d")" = "$before" ] || fail "the refused rerun changed $d"
done
finish_rerun KK
[ "$(bits KK)" = "$ref" ] || fail "two SIGKILLs (and a refused config) + rerun differ"

for sig in TERM INT; do
    at="$(instant 10 60)"
    echo "== SIG$sig at $at s (the process group, as a terminal's Ctrl-C), then the same command"
    start_run "S$sig"
    sleep "$at"
    kids="$(descendants "$pid")"
    echo "   stopped in: $(phase "S$sig")"
    expect=4
    kill "-$sig" -- "-$pid" 2>/dev/null || { expect=0; echo "   (it had finished)"; }
    rc=0; wait "$pid" || rc=$?
    [ "$rc" = $expect ] || fail "SIG$sig: exit $rc, expected $expect"
    none_alive "$kids" || fail "processes outlived the interrupted parent: $kids"
    finish_rerun "S$sig"
    [ "$(bits "S$sig")" = "$ref" ] || fail "SIG$sig + rerun differs"
done

echo "== the chain shear --resume, branch, analyze, plot on a killed run"
start_run CH
for _ in $(seq 3000); do [ -f CH/prepared.gfsnap ] && break; sleep 0.01; done
sleep "$(instant 0 40)"
echo "   killed in: $(phase CH)"
kill -KILL -- "-$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true
"$gf" shear CH --resume --quiet 2>> "$work/log" || fail "shear --resume exited $?"
"$gf" branch CH --quiet 2>> "$work/log" || fail "branch exited $?"
"$gf" analyze CH > /dev/null 2>> "$work/log" || fail "analyze exited $?"
"$gf" plot CH > /dev/null 2>> "$work/log" || fail "plot exited $?"
[ "$(bits CH)" = "$ref" ] || fail "the chain differs"

echo "kill_anywhere: OK"
