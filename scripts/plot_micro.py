"""The micro-mechanical figures of a run (`grainfork plot DIR --micro`, docs/micro.md).

Reads DIR/analysis/micro/ (written by the C++ side, run/MicroTables.hpp): frames.csv, one row
per shear snapshot, and the grains and contacts tables of the snapshots nearest γ = 0, 0.15,
0.3; relaxation/, the frames one snapshot's relaxation saved (the paper's t_A, t_B, t_C by
default). Draws into DIR/analysis/figures/:
  micro_force_chains     contacts as segments between centres, width and colour by |F_n|/<|F_n|>,
                         over the grains as disks, in a window of ~1000 grains at the centre
  micro_coordination     the same window, grains coloured by Z_i, rattlers marked
  micro_force_distribution  P(|F_n|/<|F_n|>) on log axes
  micro_sliding_fraction    fraction of sliding contacts against strain
  micro_relaxation_force_chains  the force chains of the relaxation frames, one panel per frame,
                         one colour scale: |F_n| over <|F_n|> of the first frame
  micro_relaxation_nonaffine     the non-affine displacement cumulated since the relaxation's
                         start, as arrows magnified by a stated factor, coloured by |u_na|
The relaxation figures are not drawn (and older ones removed) when the run has no frames.
Collections (EllipseCollection, LineCollection), not one artist per grain: a 1e4-grain frame
draws in well under 5 s.
"""
import csv
import math
import os
import sys

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection

WINDOW_GRAINS = 1000  # about this many grains in the map window (the paper's zoom)


def read_columns(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def frames_table(micro_dir):
    with open(os.path.join(micro_dir, "frames.csv")) as f:
        return list(csv.DictReader(f))


def window(frame, grains):
    """(x0, x1, y0, y1): a square at the cell's centre holding ~WINDOW_GRAINS grains (the whole
    cell's bounding box for a smaller packing)."""
    lx, ly, xy = float(frame["lx"]), float(frame["ly"]), float(frame["xy"])
    n = len(grains["id"])
    cx, cy = 0.5 * (lx + xy), 0.5 * ly
    if n <= WINDOW_GRAINS:
        return min(0.0, xy), max(lx, lx + xy), 0.0, ly
    half = 0.5 * math.sqrt(WINDOW_GRAINS * lx * ly / n)
    return cx - half, cx + half, cy - half, cy + half


def inside(x, y, w, margin=0.0):
    return (x >= w[0] - margin) & (x <= w[1] + margin) & (y >= w[2] - margin) & (y <= w[3] + margin)


def draw_disks(ax, grains, w, colors, edge="0.6"):
    x, y, r = grains["x"], grains["y"], grains["radius"]
    sel = inside(x, y, w, 1.0)
    d = 2.0 * r[sel]
    disks = EllipseCollection(d, d, np.zeros(d.size), units="xy", offsets=np.column_stack(
        [x[sel], y[sel]]), offset_transform=ax.transData, facecolors=colors[sel] if
        isinstance(colors, np.ndarray) and colors.ndim > 1 else colors, edgecolors=edge,
        linewidths=0.2)
    ax.add_collection(disks)
    return sel


def frame_axes(ax, w, title):
    ax.set_xlim(w[0], w[1])
    ax.set_ylim(w[2], w[3])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def force_chain_panel(ax, fig, frame, grains, contacts, w, title=None, mean_fn=None):
    """`mean_fn`: the <|F_n|> the forces are scaled by (default: this frame's own)."""
    title = title or r"$\gamma$ = %.3g" % float(frame["strain"])
    draw_disks(ax, grains, w, "0.93", edge="0.75")
    if not contacts:
        frame_axes(ax, w, title + " (no contacts)")
        return None
    index = {int(i): k for k, i in enumerate(grains["id"])}
    a = np.array([index[int(i)] for i in contacts["i"]])
    xi, yi = grains["x"][a], grains["y"][a]
    # from grain i to its partner's nearest image: x_j = x_i − l
    xj, yj = xi - contacts["lx"], yi - contacts["ly"]
    fn = contacts["fn"] / max(mean_fn or np.mean(contacts["fn"]), 1e-300)
    sel = inside(xi, yi, w, 1.0) | inside(xj, yj, w, 1.0)
    segs = np.stack([np.column_stack([xi[sel], yi[sel]]), np.column_stack([xj[sel], yj[sel]])],
                    axis=1)
    norm = plt.Normalize(0.0, 3.0)
    lc = LineCollection(segs, linewidths=0.4 + 1.2 * np.minimum(fn[sel], 4.0), cmap="inferno_r",
                        norm=norm)
    lc.set_array(fn[sel])
    ax.add_collection(lc)
    frame_axes(ax, w, title)
    return lc


def coordination_panel(ax, frame, grains, w):
    z = grains["z"]
    cmap = plt.get_cmap("viridis", 8)
    colors = cmap(np.clip(z, 0, 7) / 7.0)
    rattler = grains["rattler"] > 0.5
    colors[rattler] = (0.85, 0.85, 0.85, 1.0)
    draw_disks(ax, grains, w, colors, edge="0.4")
    sel = inside(grains["x"], grains["y"], w) & rattler
    ax.plot(grains["x"][sel], grains["y"][sel], "x", color="crimson", ms=2.5, mew=0.6,
            label="rattler")
    frame_axes(ax, w, r"$\gamma$ = %.3g" % float(frame["strain"]))
    return plt.cm.ScalarMappable(norm=plt.Normalize(-0.5, 7.5), cmap=cmap)


def map_frames(micro_dir, frames):
    out = []
    for fr in frames:
        if fr["map"] != "1":
            continue
        g = read_columns(os.path.join(micro_dir, fr["file"] + ".csv"))
        c = read_columns(os.path.join(micro_dir, fr["file"] + "_contacts.csv"))
        out.append((fr, g, c))
    return out


RELAXATION_FIGURES = ("micro_relaxation_force_chains", "micro_relaxation_nonaffine")


def relaxation_frames(micro_dir):
    """(frame row, grains, contacts) of every relaxation frame, or [] if there are none."""
    d = os.path.join(micro_dir, "relaxation")
    if not os.path.exists(os.path.join(d, "frames.csv")):
        return []
    out = []
    for fr in frames_table(d):
        g = read_columns(os.path.join(d, fr["file"] + ".csv"))
        c = read_columns(os.path.join(d, fr["file"] + "_contacts.csv"))
        out.append((fr, g, c))
    return out


def nice_factor(x):
    """The largest of 1, 2, 5 × 10^k not above x (the arrows' magnification, a round number)."""
    k = math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * 10 ** k <= x:
            return m * 10 ** k
    return 10 ** k


def relaxation_title(fr):
    return r"$t$ = %.3g $t_N$ ($\gamma$ = %.3g)" % (float(fr["t_tN"]), float(fr["strain"]))


def plot_relaxation(rel, outdir, save, made):
    """The two relaxation figures; `rel` as relaxation_frames gives it (not empty)."""
    n = len(rel)
    snapshot = rel[0][0]["snapshot"]
    # force chains: one scale for every panel, the first frame's <|F_n|>
    mean_fn = float(rel[0][0]["mean_fn"]) or None
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.9), squeeze=False)
    lc = None
    for ax, (fr, g, c) in zip(axes[0], rel):
        lc = force_chain_panel(ax, fig, fr, g, c, window(fr, g), relaxation_title(fr),
                               mean_fn) or lc
    if lc is not None:
        fig.colorbar(lc, ax=list(axes[0]), shrink=0.8,
                     label=r"$|F_n|/\langle|F_n|\rangle$ of the first frame")
    fig.suptitle("force chains during the relaxation from %s (window of ~%d grains)"
                 % (snapshot, WINDOW_GRAINS), fontsize=10)
    save(fig, outdir, RELAXATION_FIGURES[0], made)
    # cumulative non-affine displacement: arrows magnified so that the largest panel's 95th
    # percentile of |u| is drawn up to two mean diameters long (one factor for every panel)
    mags = [np.hypot(g["ux"], g["uy"]) for fr, g, c in rel]
    p95 = max(float(np.percentile(m, 95)) for m in mags)
    factor = nice_factor(2.0 / p95) if p95 > 0 else 1
    norm = plt.Normalize(0.0, max(float(np.percentile(m, 99)) for m in mags) or 1.0)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.9), squeeze=False)
    q = None
    for ax, (fr, g, c), m in zip(axes[0], rel, mags):
        w = window(fr, g)
        sel = draw_disks(ax, g, w, "0.95", edge="0.8")
        q = ax.quiver(g["x"][sel], g["y"][sel], g["ux"][sel], g["uy"][sel], m[sel],
                      cmap="viridis", norm=norm, angles="xy", scale_units="xy",
                      scale=1.0 / factor, width=0.004, headwidth=3.5, headlength=4)
        frame_axes(ax, w, relaxation_title(fr))
    fig.colorbar(q, ax=list(axes[0]), shrink=0.8, label=r"$|u_{na}|$ [$\bar d$]")
    fig.suptitle("non-affine displacement since the start of the relaxation from %s "
                 "(arrows magnified %g×)" % (snapshot, factor), fontsize=10)
    save(fig, outdir, RELAXATION_FIGURES[1], made)


def plot_micro(run, save, empty_figure):
    """Draws the figures; `save(fig, outdir, name, made)` and `empty_figure` are plot.py's."""
    micro_dir = os.path.join(run, "analysis", "micro")
    outdir = os.path.join(run, "analysis", "figures")
    made = []
    frames = frames_table(micro_dir)
    maps = map_frames(micro_dir, frames)
    n = max(len(maps), 1)
    # force chains
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.9), squeeze=False)
    lc = None
    for ax, (fr, g, c) in zip(axes[0], maps):
        lc = force_chain_panel(ax, fig, fr, g, c, window(fr, g)) or lc
    if lc is not None:
        fig.colorbar(lc, ax=list(axes[0]), shrink=0.8, label=r"$|F_n|/\langle|F_n|\rangle$")
    fig.suptitle("force chains (window of ~%d grains at the centre)" % WINDOW_GRAINS, fontsize=10)
    save(fig, outdir, "micro_force_chains", made)
    # coordination
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3.9), squeeze=False)
    sm = None
    for ax, (fr, g, c) in zip(axes[0], maps):
        sm = coordination_panel(ax, fr, g, window(fr, g))
    if sm is not None:
        fig.colorbar(sm, ax=list(axes[0]), shrink=0.8, ticks=range(8),
                     label=r"$Z_i$ (rattlers grey, $\times$)")
    fig.suptitle("coordination", fontsize=10)
    save(fig, outdir, "micro_coordination", made)
    # P(|F_n|/<|F_n|>)
    fig, ax = plt.subplots(figsize=(4.6, 3.6))
    drawn = False
    for fr, g, c in maps:
        if not c or len(c["fn"]) < 2:
            continue
        f = c["fn"] / np.mean(c["fn"])
        f = f[f > 0]
        bins = np.logspace(math.log10(f.min()), math.log10(f.max()) + 1e-9, 30)
        h, e = np.histogram(f, bins=bins, density=True)
        mid = np.sqrt(e[1:] * e[:-1])
        ax.loglog(mid[h > 0], h[h > 0], "o-", ms=3, label=r"$\gamma$ = %.3g" % float(fr["strain"]))
        drawn = True
    ax.set_xlabel(r"$|F_n|/\langle|F_n|\rangle$")
    ax.set_ylabel("probability density")
    if drawn:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no contacts", transform=ax.transAxes, ha="center")
    save(fig, outdir, "micro_force_distribution", made)
    # sliding fraction against strain
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    strain = np.array([float(r["strain"]) for r in frames])
    contacts = np.array([float(r["contacts"]) for r in frames])
    sliding = np.array([float(r["sliding"]) for r in frames])
    frac = np.where(contacts > 0, sliding / np.maximum(contacts, 1), np.nan)
    ax.plot(strain, frac, "o-", ms=3)
    ax.set_xlabel(r"shear strain $\gamma$")
    ax.set_ylabel("fraction of sliding contacts")
    ax.set_ylim(bottom=0)
    save(fig, outdir, "micro_sliding_fraction", made)
    # the relaxation frames (t_A, t_B, t_C by default), if the run saved any
    rel = relaxation_frames(micro_dir)
    if rel:
        plot_relaxation(rel, outdir, save, made)
    else:
        for name in RELAXATION_FIGURES:
            for ext in ("png", "pdf"):
                f = os.path.join(outdir, name + "." + ext)
                if os.path.exists(f):
                    os.remove(f)  # of an earlier run of this script: not this run's frames
        sys.stderr.write("grainfork plot --micro: %s not drawn: the run has no relaxation "
                         "frames (%s absent; docs/micro.md)\n"
                         % (", ".join(RELAXATION_FIGURES),
                            os.path.join(micro_dir, "relaxation", "frames.csv")))
    return outdir, made
