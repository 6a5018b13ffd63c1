#!/usr/bin/env python3
"""grainfork vs LAMMPS speed on the same packing, physics, Δt and number of steps.

Workload: the shear benchmark of bench/lammps/in.shear (Hertz/history with the paper's table,
Δt = 1.4e-3, simple shear γ̇ = 2.625e-5, σ_yy held at 1e-4 by stress control of L_y, skin
0.25) from one LAMMPS data file per N that both codes read (bench/lammps/in.bench for LAMMPS,
`grainfork md --sigma-yy` for grainfork; docs/validation.md). Cases per N: grainfork on 1 and
2 threads (final states must be bitwise identical: state hashes compared), LAMMPS serial and
on 2 MPI ranks, and the machine's ceiling: two independent 1-thread grainfork runs started
together (their summed rate; gf2/ceil is the 2-thread run's share of it). Each case is repeated and the median particle-steps/s reported, with neighbor
list builds of both codes. Timings are each code's stepping loop only (LAMMPS "Loop time",
grainfork md's "loop"), no file reading or setup.

Packings (cached in --work): N = 1000 and 10000 are prepared with bench/lammps/in.prep and
in.preshear (LAMMPS; a few minutes for 1e4, once); N = B·k² for B in (10000, 1000) is B's
packing replicated k×k (LAMMPS `replicate`: 1e5 = 1000 × 10², 1e6 = 10000 × 10²); any other
N is prepared directly. Every packing goes through grainfork once (`md --steps 0
--write-data`: origin at 0, 17 digits), and that file is what both codes read.

  bench/compare_lammps.py [--grainfork build/cli/grainfork] [--sizes 1e3,1e4,1e5]
                          [--steps 0] [--repeats 3] [--json FILE] [--work DIR] [--force]
  bench/compare_lammps.py --scaling [--sizes 1e3,1e4,1e5,1e6]    # 1 thread / serial only,
                          time per particle-step and peak memory per particle
  --branch: also the branch launch, a paper-length oscillatory test against its stepping and
            the local pool's summed rate against the ceiling (grainfork_bench_branch)
  --lanes auto|sse2|avx2: grainfork's contact-law lanes (the same bits)

Every grainfork run also reports the engine's own memory (state, working grains, neighbor list,
pair arrays: `md`'s engine-bytes line), per grain in the JSON and the tables.

It refuses to run when the machine is not idle (1-minute load average above --max-load, or
other processes using more than --max-busy cores just before a case) unless --force is given,
and then marks every disturbed case. Standard library only.
"""
import argparse
import datetime
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DECKS = os.path.join(HERE, "lammps")
DT, RATE, SIGMA, T_P, B_REF, SKIN = 1.4e-3, 2.625e-5, 1e-4, 2.0, 1e-2, 0.25


def die(msg, code=2):
    sys.stderr.write("compare_lammps: " + msg + "\n")
    sys.exit(code)


def loadavg():
    return float(open("/proc/loadavg").read().split()[0])


def busy_cores(seconds=1.0):
    """Cores' worth of CPU time used by anything during `seconds` (we are idle meanwhile)."""
    def sample():
        w = open("/proc/stat").readline().split()[1:]
        v = [int(x) for x in w]
        idle = v[3] + (v[4] if len(v) > 4 else 0)
        return sum(v[:8]), idle
    t0, i0 = sample()
    time.sleep(seconds)
    t1, i1 = sample()
    total = t1 - t0
    return (os.cpu_count() or 1) * (1.0 - (i1 - i0) / total) if total > 0 else 0.0


def run(cmd, cwd, what, env=None):
    """Runs a command; returns (stdout, peak RSS in bytes of the process itself)."""
    with open(os.path.join(cwd, "last_command.log"), "w") as log:
        p = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=log, text=True, env=env)
        out = p.stdout.read()
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        die("%s failed (exit %d): %s\n%s%s" % (what, p.returncode, " ".join(cmd), out[-2000:],
                                                open(os.path.join(cwd, "last_command.log")).read()[-2000:]))
    return out, usage.ru_maxrss * 1024


def lmp_cmd(lmp, ranks, deck, variables, log):
    cmd = ([] if ranks == 1 else ["mpirun", "--allow-run-as-root", "-np", str(ranks)]) + \
        [lmp, "-in", deck, "-log", log, "-screen", "none"]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    return cmd


class Bench:
    def __init__(self, a):
        self.a = a
        self.gf = os.path.abspath(a.grainfork)
        self.lmp = shutil.which(a.lmp)
        self.work = os.path.abspath(a.work)
        self.env1 = dict(os.environ, OMP_NUM_THREADS="1")
        self.disturbed = []

    # ---- packings -------------------------------------------------------------------------
    def lammps(self, deck, variables, log, ranks=1):
        run(lmp_cmd(self.lmp, ranks, deck, variables, log), self.work, "LAMMPS " + deck, self.env1)

    def normalise(self, src, dst):
        run([self.gf, "md", "--data", src, "--steps", "0", "--threads", "1", "--write-data", dst],
            self.work, "grainfork md (normalise %s)" % src)

    def packing(self, n):
        path = os.path.join(self.work, "packing_%d.data" % n)
        if os.path.exists(path):
            return path
        for base in (10000, 1000):
            k = math.isqrt(n // base) if n % base == 0 else 0
            if k >= 2 and k * k * base == n:
                src = self.packing(base)
                print("  packing N = %d: replicating N = %d %dx%d" % (n, base, k, k), flush=True)
                with open(os.path.join(self.work, "in.replicate"), "w") as f:
                    f.write("units lj\ndimension 2\natom_style sphere\nboundary p p p\n"
                            "read_data %s\nreplicate %d %d 1\nwrite_data rep_%d.data\n"
                            % (os.path.basename(src), k, k, n))
                self.lammps("in.replicate", {}, "replicate_%d.log" % n)
                self.normalise("rep_%d.data" % n, path)
                return path
        t0 = time.time()
        print("  packing N = %d: in.prep + in.preshear (LAMMPS)%s ..."
              % (n, " (quick)" if self.a.quick_prep else ""), flush=True)
        prep = {"N": n}
        shear = {"N": n}
        if self.a.quick_prep:
            prep.update(ncomp=5000, nbaro=5000, nquench=3000)
            shear.update(nsteps=2500)
        self.lammps("in.prep", prep, "prep_%d.log" % n, ranks=2 if n >= 5000 else 1)
        self.lammps("in.preshear", shear, "preshear_%d.log" % n, ranks=2 if n >= 5000 else 1)
        self.normalise("sheared_%d.data" % n, path)
        print("  packing N = %d ready (%.0f s)" % (n, time.time() - t0), flush=True)
        return path

    # ---- one measurement ------------------------------------------------------------------
    def idle_check(self, what):
        b = busy_cores()
        if b > self.a.max_busy:
            msg = "%s: other processes used %.2f cores just before it" % (what, b)
            if not self.a.force:
                die("machine not idle: " + msg + " (--force to measure anyway)")
            print("  WARNING: " + msg, flush=True)
            self.disturbed.append(msg)
        return b

    def gf_cmd(self, data, steps, threads, csv):
        return [self.gf, "md", "--data", data, "--steps", str(steps), "--dt", repr(DT),
                "--shear-rate", repr(RATE), "--sigma-yy", repr(SIGMA), "--t-p", repr(T_P),
                "--b-ref", repr(B_REF), "--skin", repr(SKIN), "--threads", str(threads),
                "--every", str(steps), "--thermo", csv, "--hash", "--lanes", self.a.lanes]

    def run_grainfork(self, data, n, steps, threads):
        csv = os.path.join(self.work, "gf_thermo.csv")
        out, rss = run(self.gf_cmd(data, steps, threads, csv), self.work, "grainfork md",
                       dict(os.environ, OMP_NUM_THREADS=str(threads)))
        return self.parse_grainfork(out, csv, n, steps, rss)

    def run_grainfork_pair(self, data, n, steps):
        """The machine's ceiling: two independent 1-thread runs started together."""
        procs = []
        for k in range(2):
            csv = os.path.join(self.work, "gf_thermo_pair%d.csv" % k)
            log = open(os.path.join(self.work, "pair%d.log" % k), "w")
            procs.append((subprocess.Popen(self.gf_cmd(data, steps, 1, csv), cwd=self.work,
                                           stdout=subprocess.PIPE, stderr=log, text=True,
                                           env=dict(os.environ, OMP_NUM_THREADS="1")), csv, log))
        rs = []
        for p, csv, log in procs:
            out = p.stdout.read()
            p.wait()
            log.close()
            if p.returncode != 0:
                die("grainfork md (ceiling pair) failed (exit %d)" % p.returncode)
            rs.append(self.parse_grainfork(out, csv, n, steps, None))
        return {"seconds": max(r["seconds"] for r in rs), "rate": sum(r["rate"] for r in rs),
                "rates": [r["rate"] for r in rs], "rebuilds": rs[0]["rebuilds"],
                "hash": rs[0]["hash"] if rs[0]["hash"] == rs[1]["hash"] else "DIFFERENT",
                "peak_rss": None}

    def parse_grainfork(self, out, csv, n, steps, rss):
        m = re.search(r"^loop (\S+) s steps (\d+) threads (\d+) particle-steps/s (\S+) "
                      r"neighbor-builds (\d+)$", out, re.M)
        h = re.search(r"^state_hash (\S+)$", out, re.M)
        mem = re.search(r"^engine-bytes (\d+) state (\d+) grains (\d+) list (\d+) pairs (\d+)",
                        out, re.M)
        if not m or not h:
            die("unexpected grainfork md output:\n" + out)
        last = open(csv).read().splitlines()
        row = dict(zip(last[0].split(","), last[-1].split(",")))
        r = {"seconds": float(m.group(1)), "rate": n * steps / float(m.group(1)),
             "rebuilds": int(m.group(5)), "hash": h.group(1), "peak_rss": rss,
             "syy": float(row["syy"]), "tau": float(row["tau"])}
        if mem:
            r["engine_bytes"] = dict(zip(("total", "state", "grains", "list", "pairs"),
                                         (int(x) for x in mem.groups())))
        return r

    def run_lammps(self, data, n, steps, ranks):
        log = "lmp_bench.log"
        _, rss = run(lmp_cmd(self.lmp, ranks, os.path.join(DECKS, "in.bench"),
                             {"data": os.path.basename(data), "nsteps": steps, "dt": DT,
                              "erate": RATE, "P": SIGMA, "Pdamp": T_P, "Bmod": B_REF,
                              "skin": SKIN}, log),
                     self.work, "LAMMPS in.bench (%d ranks)" % ranks, self.env1)
        text = open(os.path.join(self.work, log)).read()
        m = re.search(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
        b = re.search(r"Neighbor list builds = (\d+)", text)
        mem = re.search(r"Per MPI rank memory allocation \(min/avg/max\) = \S+ \| (\S+) \| \S+ Mbytes",
                        text)
        th = re.findall(r"^\s*%d\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)" % steps, text, re.M)
        if not m or not b or int(m.group(3)) != steps or int(m.group(4)) != n:
            die("unexpected LAMMPS log %s" % os.path.join(self.work, log))
        r = {"seconds": float(m.group(1)), "rate": n * steps / float(m.group(1)),
             "rebuilds": int(b.group(1)), "peak_rss": rss if ranks == 1 else None,
             "lammps_mem_per_rank_mb": float(mem.group(1)) if mem else None}
        if th:
            r["syy"], r["tau"] = float(th[-1][2]), -float(th[-1][3])
        return r

    def cases(self, n, steps, scaling):
        data = self.packing(n)
        plan = [("grainfork", 1)] + ([] if scaling else [("grainfork", 2), ("ceiling", 2)]) + \
            [("lammps", 1)] + ([] if scaling else [("lammps", 2)])
        res = {c: [] for c in plan}
        for rep in range(self.a.repeats):
            for code, k in plan:
                busy = self.idle_check("N = %d, %s x%d, repeat %d" % (n, code, k, rep + 1))
                r = (self.run_grainfork(data, n, steps, k) if code == "grainfork"
                     else self.run_grainfork_pair(data, n, steps) if code == "ceiling"
                     else self.run_lammps(data, n, steps, k))
                r["busy_cores_before"] = busy
                res[(code, k)].append(r)
        return res


def median(rs, key):
    v = [r[key] for r in rs if r.get(key) is not None]
    return statistics.median(v) if v else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grainfork", default=os.path.join(REPO, "build", "cli", "grainfork"))
    ap.add_argument("--lmp", default="lmp", help="LAMMPS binary (default lmp on PATH)")
    ap.add_argument("--sizes", help="comma-separated N (default 1e3,1e4,1e5; --scaling 1e3,1e4,1e5,1e6)")
    ap.add_argument("--steps", type=int, default=0,
                    help="steps per run (0: about 2e7 particle-steps, 500 to 20000 steps)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scaling", action="store_true",
                    help="scaling mode: grainfork 1 thread and LAMMPS serial, time per particle-step and peak RSS per particle")
    ap.add_argument("--json", help="write all measurements to this file")
    ap.add_argument("--work", default=os.path.join(REPO, "build", "compare-lammps"),
                    help="work directory; packings are cached here (default build/compare-lammps)")
    ap.add_argument("--quick-prep", action="store_true",
                    help="short preparation stages (smoke tests; packings cached separately)")
    ap.add_argument("--max-load", type=float, default=0.5, help="refuse above this 1-minute load average")
    ap.add_argument("--max-busy", type=float, default=0.3,
                    help="refuse (or with --force, mark) a case when other processes used more cores than this just before it")
    ap.add_argument("--force", action="store_true", help="measure even on a busy machine (results marked)")
    ap.add_argument("--lanes", default="auto", choices=["auto", "sse2", "avx2", "avx512vl"],
                    help="grainfork md --lanes (the same bits)")
    ap.add_argument("--branch", action="store_true",
                    help="also run build/bench/grainfork_bench_branch (launch overhead, a paper-length "
                         "oscillatory test against its stepping, the pool against the ceiling) "
                         "and add its JSON as 'branch'")
    a = ap.parse_args()
    sizes = [int(float(s)) for s in (a.sizes or ("1e3,1e4,1e5,1e6" if a.scaling else "1e3,1e4,1e5")).split(",")]
    if a.quick_prep:
        a.work = a.work.rstrip("/") + "-quick"
    b = Bench(a)
    if not os.access(b.gf, os.X_OK):
        die("grainfork binary %s not found (build it: cmake --build build --target grainfork)" % b.gf)
    if b.lmp is None:
        die("LAMMPS binary '%s' not found (Debian: apt-get install lammps)" % a.lmp)
    if not a.scaling and shutil.which("mpirun") is None:
        die("mpirun not found (needed for the 2-rank LAMMPS runs)")
    os.makedirs(b.work, exist_ok=True)
    for f in ("in.prep", "in.preshear", "shear_fixes.inc"):
        shutil.copy(os.path.join(DECKS, f), b.work)
    load0 = loadavg()
    ncpu = os.cpu_count() or 1
    print("compare_lammps: %s, %d CPUs, load average %.2f, work %s" % (b.gf, ncpu, load0, b.work))
    if load0 > a.max_load:
        msg = ("the machine is not idle (1-minute load average %.2f > %.2f): timings would be "
               "wrong, and multi-thread ones badly so" % (load0, a.max_load))
        if not a.force:
            die(msg + ". Wait, or pass --force to measure anyway (results are marked).")
        print("!" * 78 + "\nWARNING: " + msg + "\n" + "!" * 78, flush=True)
        b.disturbed.append("load average %.2f at start" % load0)

    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "machine": {"cpus": ncpu, "uname": " ".join(os.uname()), "loadavg_at_start": load0},
              "grainfork": b.gf, "lammps": b.lmp, "mode": "scaling" if a.scaling else "compare",
              "workload": {"law": "hertz/history", "kn": 2.2, "kt": 1.81, "gamma_n": 99.8,
                           "gamma_t": 94.2, "mu": 0.7, "dt": DT, "shear_rate": RATE,
                           "sigma_yy": SIGMA, "t_p": T_P, "b_ref": B_REF, "skin": SKIN},
              "repeats": a.repeats, "results": []}
    try:
        report["grainfork_version"] = subprocess.run([b.gf, "--version"], stdout=subprocess.PIPE,
                                                     text=True).stdout.strip()
    except OSError:
        pass
    rows = []
    for n in sizes:
        steps = a.steps or max(500, min(20000, int(2e7 / n)))
        if a.scaling and not a.steps:
            steps = max(100, min(20000, int(2e7 / n)))
        res = b.cases(n, steps, a.scaling)
        entry = {"n": n, "steps": steps, "runs": {}}
        for (code, k), rs in res.items():
            key = "%s_%d" % (code, k)
            entry["runs"][key] = rs
            entry[key] = {"median_particle_steps_per_second": median(rs, "rate"),
                          "median_seconds": median(rs, "seconds"),
                          "neighbor_builds": sorted({r["rebuilds"] for r in rs}),
                          "peak_rss_bytes": median(rs, "peak_rss")}
        hashes = sorted({r["hash"] for (c, _), rs in res.items() if c in ("grainfork", "ceiling")
                         for r in rs})
        if ("ceiling", 2) in res:
            entry["two_threads_over_ceiling"] = (entry["grainfork_2"]["median_particle_steps_per_second"] /
                                                 entry["ceiling_2"]["median_particle_steps_per_second"])
            entry["ceiling_over_one_thread"] = (entry["ceiling_2"]["median_particle_steps_per_second"] /
                                                entry["grainfork_1"]["median_particle_steps_per_second"])
            # the same ratio repeat by repeat (the 2-thread run and the ceiling pair measured
            # one after the other), whose median a change of the VM's state between repeats
            # cannot mix
            entry["two_threads_over_ceiling_per_repeat"] = [
                g["rate"] / c["rate"] for g, c in zip(res[("grainfork", 2)], res[("ceiling", 2)])]
        eb = [r["engine_bytes"]["total"] for r in res[("grainfork", 1)] if "engine_bytes" in r]
        if eb:
            entry["engine_bytes_per_grain"] = statistics.median(eb) / n
            entry["engine_bytes"] = res[("grainfork", 1)][0]["engine_bytes"]
        entry["grainfork_bitwise_identical"] = len(hashes) == 1
        entry["grainfork_state_hash"] = hashes
        g1, l1 = res[("grainfork", 1)][0], res[("lammps", 1)][0]
        if "syy" in l1:
            entry["final_sigma_yy"] = {"grainfork": g1["syy"], "lammps": l1["syy"]}
            entry["final_tau"] = {"grainfork": g1["tau"], "lammps": l1["tau"]}
        report["results"].append(entry)
        rows.append(entry)
        print_row(entry, a.scaling, header=len(rows) == 1)
    if a.branch:
        bb = os.path.join(os.path.dirname(b.gf), "..", "bench", "grainfork_bench_branch")
        out, _ = run([bb, "--n", "10000", "--repeats", "10", "--binary", b.gf], b.work,
                     "grainfork_bench_branch")
        report["branch"] = json.loads(out)
        br = report["branch"]
        # the pool against this run's ceiling too (the sheared, stress-controlled md pair at
        # N = 1e4), beside grainfork_bench_branch's own (plain stepping, fixed box)
        at_1e4 = [r for r in rows if r["n"] == 10000 and "ceiling_2" in r]
        if at_1e4:
            br["pool"]["compare_ceiling_particle_steps_per_second"] = \
                at_1e4[0]["ceiling_2"]["median_particle_steps_per_second"]
            br["pool"]["pool_over_compare_ceiling"] = (
                br["pool"]["particle_steps_per_second"] /
                br["pool"]["compare_ceiling_particle_steps_per_second"])
        print("branch launch (spawn -> first step), N = 1e4: median %.1f ms (target <= 20); "
              "paper-length oscillatory test %.2fx its stepping (target <= 1.2); the pool's "
              "summed rate %.2fx the ceiling of plain stepping%s (target >= 0.9)" % (
                  br["launch_to_first_step"]["median_ms"],
                  br["paper_oscillation"]["branch_over_stepping"],
                  br["pool"]["pool_over_ceiling"],
                  ", %.2fx this run's (sheared md) at N = 1e4" % br["pool"]["pool_over_compare_ceiling"]
                  if "pool_over_compare_ceiling" in br["pool"] else ""))
    report["disturbed"] = b.disturbed
    report["machine"]["loadavg_at_end"] = loadavg()
    print_summary(rows, a.scaling)
    if b.disturbed:
        print("WARNING: measured on a busy machine (%d disturbed cases); see 'disturbed' in the JSON"
              % len(b.disturbed))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)
        print("wrote " + a.json)
    if not all(e["grainfork_bitwise_identical"] for e in rows):
        die("grainfork runs with different thread counts (or repeats) are not bitwise identical", 1)
    return 0


def fmt(v):
    return "%10.4g" % v if v is not None else "%10s" % "-"


def print_row(e, scaling, header):
    rate = lambda k: e[k]["median_particle_steps_per_second"] if k in e else None
    builds = lambda k: "/".join(str(x) for x in e[k]["neighbor_builds"]) if k in e else "-"
    if scaling:
        if header:
            print("\n%9s %6s | %10s %9s %8s %9s | %10s %9s %8s %9s | %s" % (
                "N", "steps", "gf ps/s", "ns/p-step", "B/grain", "rebuilds",
                "lmp ps/s", "ns/p-step", "B/grain", "rebuilds", "gf engine B/grain"))
        cells = []
        for k in ("grainfork_1", "lammps_1"):
            r = rate(k)
            rss = e[k]["peak_rss_bytes"]
            cells.append("%s %9.1f %8.0f %9s" % (fmt(r), 1e9 / r, rss / e["n"] if rss else float("nan"), builds(k)))
        print("%9d %6d | %s | %s | %.0f" % (e["n"], e["steps"], cells[0], cells[1],
                                             e.get("engine_bytes_per_grain", float("nan"))),
              flush=True)
        return
    if header:
        print("\nparticle-steps/s, median of repeats (neighbor builds in brackets: grainfork / LAMMPS)")
        print("%9s %6s | %10s %10s %10s | %10s %10s | %8s %8s %8s %8s %7s | %s" % (
            "N", "steps", "gf 1 thr", "gf 2 thr", "2 x 1 thr", "lmp 1", "lmp 2 MPI", "gf1/lmp1",
            "gf2/lmp2", "gf2/gf1", "gf2/ceil", "B/grain", "bitwise, builds"))
    g1, g2, c2, l1, l2 = (rate(k) for k in ("grainfork_1", "grainfork_2", "ceiling_2", "lammps_1",
                                            "lammps_2"))
    print("%9d %6d | %s %s %s | %s %s | %8.2f %8.2f %8.2f %8.2f %7.0f | %s, [%s / %s]" % (
        e["n"], e["steps"], fmt(g1), fmt(g2), fmt(c2), fmt(l1), fmt(l2), g1 / l1, g2 / l2, g2 / g1,
        g2 / c2, e.get("engine_bytes_per_grain", float("nan")),
        "identical" if e["grainfork_bitwise_identical"] else "DIFFERENT",
        builds("grainfork_1"), builds("lammps_1")), flush=True)


def print_summary(rows, scaling):
    if scaling and rows:
        ref = rows[0]
        for k, name in (("grainfork_1", "grainfork"), ("lammps_1", "LAMMPS")):
            # marginal memory: the process's fixed footprint (~17 MB for grainfork) cancels
            marg = ["%d: %.0f" % (e["n"], (e[k]["peak_rss_bytes"] - ref[k]["peak_rss_bytes"]) /
                                  (e["n"] - ref["n"])) for e in rows[1:]
                    if e[k]["peak_rss_bytes"] and ref[k]["peak_rss_bytes"]]
            if marg:
                print("%s: bytes per grain, peak RSS difference from N = %d: %s" % (
                    name, ref["n"], ", ".join(marg)))
                for e in rows[1:]:
                    e[k]["marginal_bytes_per_grain"] = (e[k]["peak_rss_bytes"] - ref[k]["peak_rss_bytes"]) / (e["n"] - ref["n"])
        for k, name in (("grainfork_1", "grainfork"), ("lammps_1", "LAMMPS")):
            t0 = 1.0 / ref[k]["median_particle_steps_per_second"]
            spread = [(1.0 / e[k]["median_particle_steps_per_second"]) / t0 for e in rows]
            print("%s: time per particle-step relative to N = %d: %s" % (
                name, ref["n"], ", ".join("%.2f" % s for s in spread)))
    for e in rows:
        if "final_tau" in e:
            print("N = %d final state, grainfork vs LAMMPS (1 thread/serial): sigma_yy %.6g vs %.6g, "
                  "tau %.6g vs %.6g" % (e["n"], e["final_sigma_yy"]["grainfork"],
                                        e["final_sigma_yy"]["lammps"], e["final_tau"]["grainfork"],
                                        e["final_tau"]["lammps"]))


if __name__ == "__main__":
    sys.exit(main())
