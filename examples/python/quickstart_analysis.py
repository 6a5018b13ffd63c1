#!/usr/bin/env python3
"""A worked example of the Python module (docs/python.md): open the quickstart run, plot the
shear modulus G against strain, draw a snapshot's force chains, fork a relaxation test from it
and plot its stress.

    scripts/quickstart.sh                       # makes runs/quickstart (once)
    PYTHONPATH=build/python /usr/bin/python3 examples/python/quickstart_analysis.py \\
        [runs/quickstart] [--out figures-dir] [--relaxation-time 570]

Writes g_vs_strain.png, force_chains.png and relaxation.png into --out (default: the current directory).
"""
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402

import grainfork  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default="runs/quickstart")
    ap.add_argument("--out", default=".")
    ap.add_argument("--relaxation-time", type=float, default=570.0,
                    help="T_r of the forked test [τ] (the run's config has 5700: the paper's)")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    # 1. The run: its analysis table and thermo as numpy arrays.
    run = grainfork.Run(a.run)
    print(f"{run.dir}: N = {run.config['system']['n']}, shear {run.manifest['shear_status']}, "
          f"{len(run.snapshots)} snapshots")
    moduli = run.table("moduli")  # analysis/moduli.csv, one row per snapshot
    thermo = run.thermo
    shear = np.array([s == "shear" for s in thermo["stage"]])

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    g = moduli["strain"]
    ok = np.isfinite(moduli["G"]) & (g > 0)
    ax1.errorbar(g[ok], moduli["G"][ok], yerr=moduli["G_err"][ok], fmt="o-", ms=3)
    ax1.set_xscale("log")
    ax1.set_xlabel("strain γ")
    ax1.set_ylabel("G  [E·d̄]")
    ax2.plot(thermo["strain"][shear], thermo["tau"][shear] / thermo["P"][shear])
    ax2.set_xlabel("strain γ")
    ax2.set_ylabel("τ / P")
    fig.tight_layout()
    fig.savefig(out / "g_vs_strain.png", dpi=120)
    print(f"wrote {out / 'g_vs_strain.png'}")

    # 2. A snapshot in the stationary stage: arrays, and a relaxation test forked from it in this
    #    process (the same numbers as `grainfork branch SNAP --kind relaxation --out D
    #    --set branches.relaxation_time=...`).
    last = run.snapshots[-1]
    snap = run.snapshot(last["index"])
    print(f"snapshot {last['file']}: γ = {snap.strain:.4g}, {len(snap.contacts['i'])} contacts, "
          f"mean speed {np.linalg.norm(snap.velocities, axis=1).mean():.3g}, "
          f"hash {snap.state_hash[:12]}")

    # 3. Its force chains (the fields of `grainfork export`): each contact a segment from grain
    #    i to the image of j at x_i - l, width by |F_n| / <|F_n|>, over the grains (rattlers pale).
    m = snap.micro()
    c, g = m["contacts"], m["grains"]
    xi = snap.positions[c["a"]]
    xj = xi - np.column_stack([c["lx"], c["ly"]])
    f = c["fn"] / c["fn"].mean()
    fig, ax = plt.subplots(figsize=(5, 5))
    d = 2 * snap.radii
    ax.add_collection(EllipseCollection(d, d, 0, units="xy", offsets=snap.positions,
                                        offset_transform=ax.transData,
                                        facecolors=np.where(g["rattler"], "0.95", "0.8")))
    ax.add_collection(LineCollection(np.stack([xi, xj], axis=1), linewidths=1.5 * f,
                                     colors="firebrick"))
    b = snap.box
    ax.plot([0, b["lx"], b["lx"] + b["xy"], b["xy"], 0], [0, 0, b["ly"], b["ly"], 0], "k-", lw=0.8)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(f"force chains at γ = {snap.strain:.3g}: {len(f)} contacts, "
                 f"{int(c['sliding'].sum())} sliding")
    fig.tight_layout()
    fig.savefig(out / "force_chains.png", dpi=120)
    print(f"wrote {out / 'force_chains.png'}")

    # frames=[]: no saved states (the run's own relaxations hold its frames, docs/branches.md);
    # the run's frame times may lie beyond this shorter relaxation
    rel = grainfork.run_branch(snap, "relaxation", relaxation_time=a.relaxation_time, frames=[])
    s = rel.result["summary"]
    print(f"relaxation: P {s['P_0']:.4g} -> {s['P_c']:.4g}, tau {s['tau_0']:.4g} -> "
          f"{s['tau_c']:.4g} (T_r = {a.relaxation_time} τ)")
    ts = rel.timeseries
    t = ts["time"][1:]
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.plot(t, ts["tau"][1:], label="τ")
    ax.plot(t, ts["P"][1:] - s["P_c"], label="P − P_c")
    ax.set_xscale("log")
    ax.set_xlabel("t  [τ]")
    ax.set_ylabel("stress  [E·d̄]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "relaxation.png", dpi=120)
    print(f"wrote {out / 'relaxation.png'}")


if __name__ == "__main__":
    main()
