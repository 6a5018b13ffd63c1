#!/usr/bin/env bash
# The quickstart campaign through a REAL single-node Slurm (scripts/slurm-local.sh starts
# munged, slurmctld and slurmd in a private directory and this script stops them at exit):
#  1. cancel: the driver is killed (SIGKILL) and every job of the campaign scancel'ed while it
#     runs; rerunning the command resumes it;
#  2. a failing task (a branch job made to fail on every attempt by the test hook
#     GRAINFORK_TEST_BRANCH_FAULT) is reported FAILED, exit 1, the rest of the campaign
#     (ensembles and mu(I) included) completes; meanwhile a running shear task is warned
#     (USR1, as before its time limit): it checkpoints and requeues itself, and another running
#     shear task is scancel'ed: it is resubmitted and resumes;
#  3. rerun without the fault: only what failed (and the analyses that read it) runs again and
#     the campaign digest equals that of the same campaign on the local pool (LOCAL_OUT, made
#     by campaign.local; computed here if absent).
# Skips (exit 77) when Slurm is not installed or we are not root.
# Usage: campaign_slurm.sh GRAINFORK_BINARY [LOCAL_OUT]
set -euo pipefail
gf="$(readlink -f "$1")"
src="$(cd "$(dirname "$0")/../.." && pwd)"
campaign="$src/examples/quickstart/campaign.toml"
for b in slurmctld slurmd munged sbatch squeue scontrol scancel; do
    command -v "$b" > /dev/null || { echo "SKIP: $b not installed (apt-get install slurmctld slurmd slurm-client munge)"; exit 77; }
done
[ "$(id -u)" = 0 ] || { echo "SKIP: the local Slurm runs its daemons as root"; exit 77; }
work="$(mktemp -d /tmp/gf-slurm-test.XXXXXX)"
chmod 755 "$work"
slurm="$work/slurm"
cleanup() {
    scancel --user=root > /dev/null 2>&1 || true  # our private cluster's jobs (SLURM_CONF)
    "$src/scripts/slurm-local.sh" stop "$slurm" || true
    rm -rf "$work"
}
trap cleanup EXIT
eval "$(SLURM_LOCAL_PORT=7817 "$src/scripts/slurm-local.sh" start "$slurm")"
# the figures by a stand-in (the digests compared do not include figures; campaign.local
# checks the real ones); sbatch passes the environment on to the tasks
source "$src/tests/cli/common.sh"
stand_in_plot "$work/plot.py"
export GRAINFORK_PLOT_SCRIPT="$work/plot.py"
export SLURM_CONF
fail() { echo "FAIL: $*" >&2; exit 1; }
digest() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]+'/results.json'))['campaign_sha256'])" "$1"; }
jobs_of() { squeue -h -o "%i %T %j" 2>/dev/null | grep "gf-quickstart-$1" || true; }
started_shear() {  # started_shear [EXCEPT]: a RUNNING shear job whose process has begun its work
    for _ in $(seq 1200); do
        local j name
        while read -r j name; do
            [ "$j" = "${1:-}" ] && continue
            # its grainfork process runs (a log line could be an earlier attempt's)
            pgrep -f "campaign-task $out shear/${name#gf-quickstart-shear_} " > /dev/null && { echo "$j"; return 0; }
        done < <(squeue -h -t RUNNING -o "%i %j" | grep " gf-quickstart-shear_" || true)
        sleep 0.1
    done
    return 1
}

local_out="${2:-}"
if [ -z "$local_out" ] || [ ! -f "$local_out/results.json" ]; then
    echo "== reference: the campaign on the local pool"
    local_out="$work/local"
    "$gf" campaign "$campaign" --out "$local_out" --quiet 2> "$work/local.log" || { tail "$work/local.log"; fail "local campaign"; }
fi
ref="$(digest "$local_out")"
out="$work/S"

echo "== 1. cancel the campaign while it runs (driver SIGKILL + scancel), then resume"
"$gf" campaign "$campaign" --out "$out" --executor slurm --quiet 2> "$work/1.log" &
pid=$!
started_shear > /dev/null || { tail "$work/1.log"; fail "no shear job started"; }
kill -9 $pid
wait $pid 2> /dev/null || true
scancel --user=root
for _ in $(seq 100); do [ -z "$(squeue -h)" ] && break; sleep 0.1; done
"$gf" campaign --out "$out" --status > "$work/status1.txt" && fail "--status says a cancelled campaign is complete"

echo "== 2. resume with a failing task; warn a running shear, cancel another one"
export GRAINFORK_TEST_BRANCH_FAULT="fail:relaxation@fast_s2/branches/01_"
"$gf" campaign "$campaign" --out "$out" --executor slurm 2> "$work/2.log" &
pid=$!
warned="$(started_shear)" || fail "no shear job started"
cancelled="$(started_shear "$warned")" || fail "no second shear job started"  # 2 run at once
scancel "$cancelled"
scancel --signal=USR1 --batch "$warned"
for _ in $(seq 200); do  # the requeued job waits for its BeginTime (2 min): release it now
    case "$(squeue -h -j "$warned" -o "%T %r" 2>/dev/null || true)" in
        *BeginTime*) scontrol update JobId="$warned" StartTime=now; break ;;
    esac
    sleep 0.1
done
rc=0; wait $pid || rc=$?
[ "$rc" = 1 ] || { tail -30 "$work/2.log"; fail "campaign with a failing task exited $rc, not 1"; }
grep -q "requeueing job $warned" "$out"/logs/shear_*.log || fail "the warned shear job $warned did not requeue itself"
grep -q "ended without a result (CANCELLED" "$work/2.log" || { cat "$work/2.log"; fail "the cancelled job $cancelled was not resubmitted"; }
grep -q "FAILED branches/fast_s2\[[0-9]*\]" "$work/2.log" || { tail -30 "$work/2.log"; fail "the failing task is not reported"; }
"$gf" campaign --out "$out" --status > "$work/status2.txt" && fail "--status is 0 with a failed task"
grep -q "^FAILED branches/fast_s2" "$work/status2.txt" || { cat "$work/status2.txt"; fail "--status does not list the failure"; }
grep -q "^mu-of-i .* 1 .* 1 " "$work/status2.txt" || { cat "$work/status2.txt"; fail "mu(I) not done despite one failed branch"; }

echo "== 3. rerun without the fault: only the failed task and its analyses run"
unset GRAINFORK_TEST_BRANCH_FAULT
"$gf" campaign "$campaign" --out "$out" --executor slurm 2> "$work/3.log" || { tail -30 "$work/3.log"; fail "rerun exited $?"; }
n="$(grep -c "submitted" "$work/3.log")"
[ "$n" = 3 ] || { cat "$work/3.log"; fail "rerun submitted $n units, expected 3 (the branch, ensemble/fast, mu-of-i)"; }
got="$(digest "$out")"
[ "$got" = "$ref" ] || fail "Slurm campaign digest $got differs from the local pool's $ref"
echo "campaign_slurm: OK (campaign_sha256 $got, the same on the local pool and on Slurm)"
