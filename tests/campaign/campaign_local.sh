#!/usr/bin/env bash
# The quickstart campaign end to end on the local pool (docs/campaigns.md):
#  - it completes: every shear run, branch job, ensemble and the mu(I) analysis, with tables
#    and figures, results.json complete, --status exits 0;
#  - a rerun resumes: nothing is submitted again and the digests stay;
#  - interrupted by SIGTERM it stops its processes and exits 4; SIGKILLed (its process group)
#    while tasks run, none of them survives (checked by process id); the rerun completes with
#    the same campaign digest as the uninterrupted campaign.
# Leaves the uninterrupted campaign in OUT (default: a temporary directory) for campaign.slurm,
# which compares its Slurm campaign's digests with it.
# Usage: campaign_local.sh GRAINFORK_BINARY [OUT]
set -euo pipefail
gf="$1"
src="$(cd "$(dirname "$0")/../.." && pwd)"
campaign="$src/examples/quickstart/campaign.toml"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
out="${2:-$work/A}"
rm -rf "$out"
fail() { echo "FAIL: $*" >&2; exit 1; }
digest() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]+'/results.json'))['campaign_sha256'])" "$1"; }

echo "== the quickstart campaign, local pool"
"$gf" campaign "$campaign" --out "$out" --quiet 2> "$work/a.log" || { tail -30 "$work/a.log"; fail "campaign exited $?"; }
ref="$(digest "$out")"
[ -n "$ref" ] && [ "$ref" != None ] || fail "results.json has no campaign digest"
"$gf" campaign --out "$out" --status > "$work/status.txt" || { cat "$work/status.txt"; fail "--status of a complete campaign is not 0"; }
grep -q "63/63 tasks done" "$work/status.txt" || { cat "$work/status.txt"; fail "status does not say 63/63"; }
for f in ensembles/slow/moduli_stats.csv ensembles/fast/relaxation_stats.csv ensembles/slow/figures/ensemble_moduli.png \
         mu_of_i/ensemble.json mu_of_i/figures/mu_of_I.png mu_of_i/figures/mu_of_I.pdf \
         runs/fast_s3/analysis/moduli.csv runs/slow_s1/snapshots; do
    [ -e "$out/$f" ] || fail "missing $f"
done
/usr/bin/python3 - "$out" <<'PY' || fail "mu(I) points or ensemble sizes wrong"
import json, sys, csv
d = sys.argv[1]
e = json.load(open(d + "/mu_of_i/ensemble.json"))
assert e["mu_of_I"]["points"] == 6, e["mu_of_I"]              # 6 runs with a stationary mu
assert e["mu_of_I"]["conditions"] == 2, e["mu_of_I"]
rows = list(csv.DictReader(open(d + "/ensembles/slow/conditions.csv")))
assert len(rows) == 1 and rows[0]["runs"] == "3", rows
PY

echo "== rerun: resumes with nothing to do"
"$gf" campaign "$campaign" --out "$out" 2> "$work/b.log" || fail "rerun exited $?"
grep -q "63 tasks, 63 already done" "$work/b.log" || { cat "$work/b.log"; fail "rerun did not find everything done"; }
! grep -q "submitted" "$work/b.log" || fail "rerun submitted work again"
[ "$(digest "$out")" = "$ref" ] || fail "digest changed on rerun"

# From here on the figures are drawn by a stand-in (matplotlib's take longer than the tasks
# they draw; the digests compared do not include figures, campaign A's are checked above).
source "$src/tests/cli/common.sh"
stand_in_plot "$work/plot.py"
export GRAINFORK_PLOT_SCRIPT="$work/plot.py"

echo "== interrupted by SIGTERM, then resumed"
"$gf" campaign "$campaign" --out "$work/B" --quiet 2> "$work/c.log" &
pid=$!
for _ in $(seq 600); do  # until some branch jobs are done
    [ "$(ls "$work"/B/runs/*/branches/*/*/result.json 2>/dev/null | wc -l)" -ge 4 ] && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.1
done
kill -TERM $pid
rc=0; wait $pid || rc=$?
[ "$rc" = 4 ] || { tail "$work/c.log"; fail "interrupted campaign exited $rc, not 4"; }
! "$gf" campaign --out "$work/B" --status > /dev/null || fail "--status of an interrupted campaign is 0"

echo "== the resumed driver SIGKILLed with its process group: no task outlives it"
descendants() {  # pid:starttime of every descendant of $1
    local k t
    for k in $(cat /proc/"$1"/task/*/children 2>/dev/null || true); do
        t="$(cut -d' ' -f22 "/proc/$k/stat" 2>/dev/null || true)"
        [ -n "$t" ] && echo "$k:$t"
        descendants "$k"
    done
}
setsid "$gf" campaign "$campaign" --out "$work/B" --quiet > /dev/null 2> "$work/k.log" &
pid=$!
kids=""
for _ in $(seq 600); do  # until tasks run
    kids="$(descendants $pid)"
    [ -n "$kids" ] && break
    sleep 0.05
done
[ -n "$kids" ] || fail "no campaign task was seen running"
kill -KILL -- "-$pid"
wait $pid 2>/dev/null || true
for _ in $(seq 50); do
    alive=""
    for e in $kids; do
        [ "$(cut -d' ' -f22 "/proc/${e%%:*}/stat" 2>/dev/null)" = "${e#*:}" ] && alive="$alive ${e%%:*}"
    done
    [ -z "$alive" ] && break
    sleep 0.1
done
[ -z "$alive" ] || fail "processes outlived the SIGKILLed driver:$alive"
echo "   $(echo "$kids" | wc -w) task process(es) gone with it"
"$gf" campaign "$campaign" --out "$work/B" --quiet 2> "$work/d.log" || { tail -30 "$work/d.log"; fail "resumed campaign exited $?"; }
[ "$(digest "$work/B")" = "$ref" ] || fail "resumed campaign's digest differs from the uninterrupted one"

echo "== another campaign file on the same directory is refused"
sed 's/seeds = \[1, 2, 3\]/seeds = [1, 2]/' "$campaign" > "$work/other.toml"
cp "$src/examples/quickstart/config.toml" "$work/config.toml"
if "$gf" campaign "$work/other.toml" --out "$out" 2> "$work/e.log"; then fail "a different campaign was accepted"; fi
grep -q "holds another campaign" "$work/e.log" || { cat "$work/e.log"; fail "no clear message"; }

echo "campaign_local: OK (campaign_sha256 $ref)"
