#!/usr/bin/env python3
"""Speed of the Python module against the C++ it wraps (issue 14's Speed section); a benchmark,
not a test. Writes a JSON result.

  PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--n 10000] [--steps 1000]
      [--repeats 5] [--threads 1] [--json FILE]

1. Load: a 1e4-grain snapshot into numpy (Snapshot.load + every array property) against the C++
   load of the same file (`grainfork_bench_snapshot --load-file`: read + decode, file in the
   page cache), medians of wall and thread-CPU time. Target: within 2x.
2. Step: Simulation.step(steps) against `grainfork md --steps steps` on the same state (a LAMMPS
   data file of it; `grainfork import` gives the snapshot Python starts from), simple shear at
   constant sigma_yy, particle-steps/s of the stepping loop only in both (md's `loop` line,
   Simulation.loop_seconds). Target: within 2%. The final state hashes are compared too.

The state: `grainfork prepare` of an N-grain packing (a short preparation: it is a benchmark
state, not a paper one), cached in the work directory. Medians of the repeats; runs alternate
between the two sides so that machine load hits both alike.
"""
import argparse
import datetime
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent

PREP = """\
[system]
n = {n}
seed = 3
[preparation]
compaction_rate = 4e-3
relax_time = 20.0
tolerance = 0.05
check_every = 250
ke_per_grain = 1e-6
max_time = 2e4
[branches]
kinds = []
"""


def sh(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], check=True, capture_output=True, text=True, **kw)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--work", default="/tmp/grainfork-bench-python")
    ap.add_argument("--json", default="")
    a = ap.parse_args()
    build = pathlib.Path(a.build)
    sys.path.insert(0, str(build / "python"))
    import grainfork

    gf = build / "cli" / "grainfork"
    work = pathlib.Path(a.work) / f"n{a.n}"
    work.mkdir(parents=True, exist_ok=True)
    run = work / "run"
    if not (run / "prepared.gfsnap").exists():
        (work / "prep.toml").write_text(PREP.format(n=a.n))
        print(f"preparing {a.n} grains ...", file=sys.stderr, flush=True)
        sh([gf, "prepare", work / "prep.toml", "--out", run, "--quiet"])
    prepared = run / "prepared.gfsnap"
    data = work / "state.data"
    grainfork.Snapshot.load(prepared).write_lammps_data(data)
    start = work / "start.gfsnap"
    sh([gf, "import", data, "--out", start])
    env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
    load0 = os.getloadavg()[0]

    # 1. load into numpy vs the C++ load of the same file
    def py_load():
        t0, c0 = time.perf_counter(), time.thread_time()
        s = grainfork.Snapshot.load(start)
        arrays = [s.ids, s.positions, s.velocities, s.spins, s.radii, s.masses, s.forces,
                  s.torques, s.contacts]
        t, c = time.perf_counter() - t0, time.thread_time() - c0
        assert len(arrays[0]) == a.n
        return 1e3 * t, 1e3 * c

    reps = a.repeats * 6 + 1
    cpp = json.loads(sh([build / "bench" / "grainfork_bench_snapshot", "--load-file", start,
                         "--reps", reps]).stdout)
    py = [py_load() for _ in range(reps)]
    py_wall = statistics.median(w for w, _ in py)
    py_cpu = statistics.median(c for _, c in py)

    # 2. stepping: md vs Simulation.step on the same state and dynamics
    md = [gf, "md", "--data", data, "--steps", a.steps, "--every", a.steps, "--shear-rate",
          2.625e-5, "--sigma-yy", 1.014e-4, "--t-p", 2, "--b-ref", 1e-2, "--hash", "--threads",
          a.threads]
    md_rates, py_rates, hashes = [], [], set()
    for _ in range(a.repeats):
        out = sh(md, env=env).stdout
        md_rates.append(float(out.split("particle-steps/s ")[1].split()[0]))
        md_hash = out.split("state_hash ")[1].split()[0]
        sim = grainfork.Simulation(grainfork.Snapshot.load(start), threads=a.threads)
        sim.set_shear_rate(2.625e-5)
        sim.set_sigma_yy(1.014e-4, t_p=2.0, b_ref=1e-2)
        sim.step(a.steps)
        py_rates.append(a.steps * a.n / sim.loop_seconds)
        hashes.add((md_hash, sim.state_hash))
    res = {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "uname": " ".join(platform.uname()),
                    "loadavg_at_start": load0, "loadavg_at_end": os.getloadavg()[0]},
        "n": a.n, "steps": a.steps, "threads": a.threads, "repeats": a.repeats,
        "load": {"cpp_ms_wall_median": cpp["load_ms_wall"], "cpp_ms_cpu_median": cpp["load_ms_cpu"],
                 "python_ms_wall_median": py_wall, "python_ms_cpu_median": py_cpu,
                 "ratio_wall": py_wall / cpp["load_ms_wall"],
                 "ratio_cpu": py_cpu / cpp["load_ms_cpu"], "target_ratio": 2.0,
                 "repeats": reps},
        "step": {"md_particle_steps_per_s": md_rates, "python_particle_steps_per_s": py_rates,
                 "md_median": statistics.median(md_rates),
                 "python_median": statistics.median(py_rates),
                 "python_over_md": statistics.median(py_rates) / statistics.median(md_rates),
                 "target": ">= 0.98",
                 "hashes_equal": all(m == p for m, p in hashes)},
    }
    text = json.dumps(res, indent=2)
    print(text)
    if a.json:
        pathlib.Path(a.json).write_text(text + "\n")


if __name__ == "__main__":
    main()
