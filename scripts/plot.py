#!/usr/bin/python3
"""grainfork figures (docs/analysis.md), from the CSV/JSON outputs only.

    /usr/bin/python3 scripts/plot.py DIR [--quiet]   # a run directory analysed by `grainfork analyze DIR`
    /usr/bin/python3 scripts/plot.py ADIR [--quiet]  # an ensemble (`grainfork analyze ... --out ADIR`)

--quiet: do not list the PNG files written on stdout.

Writes PNG and PDF into DIR/analysis/figures/ or ADIR/figures/. Needs Debian's python3 with
python3-matplotlib and python3-numpy (the Agg backend: no display). Exit status 0 on success,
2 for a directory that is neither, 3 if matplotlib or numpy is missing.

Reduced units throughout (MODEL.md §1): d̄ = ρ = E = 1; stress in E·d̄ (force per length in
2D), time in t₀ = d̄·sqrt(ρ/E); strains and the inertial number are dimensionless.
"""

import csv
import functools
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors as mcolors
    from matplotlib.ticker import FixedLocator, NullLocator
    import numpy as np
except ImportError as e:  # pragma: no cover
    sys.stderr.write(
        "grainfork plot: %s\n  the figures need Debian's python3 with matplotlib and numpy:\n"
        "  apt-get install python3-matplotlib python3-numpy (and run /usr/bin/python3)\n" % e
    )
    sys.exit(3)


def _enlarge_mathtext_cache():
    """matplotlib keeps 50 parsed mathtext strings: the log-axis tick labels and the labels of
    one figure are more than that, so each format parsed them all again (a quarter of the time
    of a run's figures). A pure cache: the output does not change."""
    from matplotlib import mathtext
    cached = getattr(mathtext.MathTextParser, "_parse_cached", None)
    if cached is not None and hasattr(cached, "__wrapped__"):
        mathtext.MathTextParser._parse_cached = functools.lru_cache(4096)(cached.__wrapped__)


_enlarge_mathtext_cache()

STRESS = r"E$\,\bar{d}$"  # unit of stress (and of moduli: stress per unit strain)
TIME = r"$t_0$"
UNITS_NOTE = (r"reduced units: $\bar{d} = \rho = E = 1$; stress in E$\,\bar{d}$ (force per length), "
              r"time in $t_0 = \bar{d}\sqrt{\rho/E}$")
PAPER_DC = 0.23  # critical damage of the paper (Discussion)
PAPER_MU1 = 0.28  # the paper's mu_1 (its mu(I) fit), the residual figures' fallback reference
FORMATS = ("png", "pdf")

plt.rcParams.update({
    "font.size": 10,
    "axes.titlesize": 10.5,
    "axes.labelsize": 10.5,
    "legend.fontsize": 8.5,
    "legend.framealpha": 0.85,
    "axes.grid": True,
    "grid.alpha": 0.25,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.5,
    "lines.markersize": 5,
    "savefig.dpi": 150,
    "figure.dpi": 100,
    "axes.spines.top": False,
    "axes.spines.right": False,
})


# --------------------------------------------------------------------------------------------
# reading

class Table:
    """A CSV table: t["col"] is a numpy float array (nan where not a number), t.s("col") strings."""

    def __init__(self, path):
        self.path = path
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        self.header = rows[0] if rows else []
        # a record of the wrong length (a last line still being written) is left out
        self.rows = [r for r in rows[1:] if len(r) == len(self.header)]

    def __len__(self):
        return len(self.rows)

    def has(self, col):
        return col in self.header

    def s(self, col):
        k = self.header.index(col)
        return [r[k] for r in self.rows]

    def __getitem__(self, col):
        def num(x):
            try:
                return float(x)
            except ValueError:
                return math.nan

        if col not in self.header:
            return np.full(len(self.rows), math.nan)
        return np.array([num(x) for x in self.s(col)], dtype=float)

    def where(self, mask):
        t = Table.__new__(Table)
        t.path, t.header = self.path, self.header
        t.rows = [r for r, m in zip(self.rows, mask) if m]
        return t


def read_table(path):
    return Table(path) if os.path.exists(path) else None


def read_json(path):
    with open(path) as f:
        return json.load(f)


def num(x):
    return math.nan if x is None else float(x)


# --------------------------------------------------------------------------------------------
# helpers

def fmt(v, digits=3):
    """1.014e-04 → '1.01×10⁻⁴' (mathtext)."""
    if v is None or not np.isfinite(v):
        return "n/a"
    if v == 0:
        return "0"
    # round to `digits` significant digits first, so 9.9996e-4 prints as 1.00×10⁻³
    v = float(("%." + str(digits - 1) + "e") % v)
    e = int(math.floor(math.log10(abs(v))))
    if -2 <= e <= 3:
        return ("%." + str(max(digits - 1 - e, 0)) + "f") % v
    m = v / 10 ** e
    return r"$%s\times10^{%d}$" % (("%." + str(digits - 1) + "f") % m, e)


def scale_of(*arrays):
    """(factor, e): values of magnitude ~10^e (|e| > 2) are shown divided by factor = 10^e with
    the axis label saying [10^e unit]; e is None when no scaling is needed."""
    vals = np.concatenate([np.abs(np.asarray(a, dtype=float)).ravel() for a in arrays])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if not vals.size:
        return 1.0, None
    e = int(math.floor(math.log10(np.percentile(vals, 95))))
    if -2 <= e <= 2:
        return 1.0, None
    return 10.0 ** e, e


def unit_label(name, e, unit=STRESS):
    """'name [10^e unit]', 'name [unit]', 'name [10^e]' or 'name'."""
    parts = ([r"$10^{%d}$" % e] if e is not None else []) + ([unit] if unit else [])
    return name + (" [" + " ".join(parts) + "]" if parts else "")


def save(fig, outdir, name, made):
    """Writes FORMATS with the units note under the panels, cropped to what is drawn.

    The layout and the crop box are computed once, by one draw, for every format (savefig's
    bbox_inches="tight" and a layout engine would each lay the figure out again per format:
    twice the time of the drawing itself)."""
    os.makedirs(outdir, exist_ok=True)
    fig.canvas.draw()  # runs the layout engine (constrained layout), places the legends
    y = -0.005
    for leg in fig.legends:  # a figure-level legend below the panels: the note goes under it
        y = min(y, leg.get_window_extent().transformed(fig.transFigure.inverted()).y0 - 0.005)
    fig.text(0.995, y, UNITS_NOTE, ha="right", va="top", fontsize=7, color="0.45")
    fig.set_layout_engine(None)  # keep the layout just computed (sizes are in points: any dpi)
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    for ext in FORMATS:
        fig.savefig(os.path.join(outdir, name + "." + ext), bbox_inches=box)
    plt.close(fig)
    made.append(name)


def condition_title(cond):
    parts = []
    if cond.get("n"):
        parts.append(r"$N = %d$" % cond["n"])
    if np.isfinite(num(cond.get("sigma_yy"))):
        parts.append(r"$\sigma_{yy} = $" + fmt(num(cond["sigma_yy"])) + " " + STRESS)
    if np.isfinite(num(cond.get("shear_rate"))):
        parts.append(r"$\dot\gamma = $" + fmt(num(cond["shear_rate"])) + r" $t_0^{-1}$")
    if np.isfinite(num(cond.get("I"))):
        parts.append(r"$I = $" + fmt(num(cond["I"])))
    if cond.get("seed") is not None:
        parts.append("seed %d" % cond["seed"])
    return ",  ".join(parts)


class StrainAxis:
    """Log-γ axis on which γ = 0 (the unsheared state) is drawn at a position left of the
    smallest positive strain, with a tick labelled 0 and a break mark."""

    def __init__(self, gammas):
        g = np.asarray(gammas, dtype=float)
        pos = g[np.isfinite(g) & (g > 0)]
        self.gmin = pos.min() if pos.size else 1e-4
        self.gmax = pos.max() if pos.size else 1.0
        self.zero = self.gmin / 4.0
        self.has_zero = bool(np.any(g == 0))

    def x(self, gammas):
        g = np.asarray(gammas, dtype=float)
        return np.where(g > 0, g, np.where(g == 0, self.zero, np.nan))

    def setup(self, ax, label=True):
        ax.set_xscale("log")
        lo = self.zero / 1.8 if self.has_zero else self.gmin / 1.8
        ax.set_xlim(lo, self.gmax * 1.8)
        if self.has_zero:
            ticks = [self.zero] + [10.0 ** k for k in range(-8, 2)
                                   if self.gmin / 1.01 <= 10.0 ** k <= self.gmax * 1.8]
            labels = ["0"] + [r"$10^{%d}$" % round(math.log10(t)) for t in ticks[1:]]
            ax.xaxis.set_major_locator(FixedLocator(ticks))
            ax.set_xticklabels(labels)
            ax.xaxis.set_minor_locator(NullLocator())
            brk = math.sqrt(self.zero * self.gmin)
            ax.axvline(brk, color="0.6", lw=0.8, ls=(0, (1, 2)))
        if label:
            ax.set_xlabel(r"shear strain $\gamma$")


def place_inset(ax, xs, ys):
    """An inset box (axes fraction) free of data: the first of the candidates (two sizes, four
    corners; the lower ones leave room for the inset's tick labels) that no data point falls
    in. If every candidate is crowded, the y range is extended upwards to make room on top."""
    ax.autoscale_view()
    trans = ax.transData + ax.transAxes.inverted()
    ok = np.isfinite(xs) & np.isfinite(ys)
    xy = np.column_stack([xs, ys])[ok]
    if len(xy) > 4000:
        xy = xy[:: len(xy) // 4000]
    for w, h in ((0.5, 0.4), (0.44, 0.34)):
        for x0, y0 in ((0.97 - w, 0.2), (0.97 - w, 0.96 - h), (0.14, 0.96 - h), (0.14, 0.2)):
            pts = trans.transform(xy)
            inside = np.sum((pts[:, 0] > x0 - 0.1) & (pts[:, 0] < x0 + w + 0.03) &
                            (pts[:, 1] > y0 - 0.15) & (pts[:, 1] < y0 + h + 0.03))
            if inside == 0:
                return (x0, y0, w, h)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.85 * (hi - lo))
    return (0.97 - 0.5, 0.96 - 0.38, 0.5, 0.38)


def log_inset(ax, draw, xs, ys):
    """A log-γ inset (as in the paper) of the same curves; `draw(ax_inset)` plots them."""
    ins = ax.inset_axes(place_inset(ax, xs, ys))
    draw(ins)
    ins.set_xscale("log")
    ins.tick_params(labelsize=7.5)
    ins.set_xlabel(r"$\gamma$ (log scale)", fontsize=7.5, labelpad=1)
    ins.grid(True, alpha=0.2)
    for side in ("top", "right"):
        ins.spines[side].set_visible(True)
    ins.patch.set_alpha(0.92)
    return ins


def status_note(ax, n_bad, what="without a fit (see the CSV)"):
    if n_bad:
        ax.set_title("%d %s" % (n_bad, what), loc="right", fontsize=7.5, color="0.4")


# --------------------------------------------------------------------------------------------
# one run

def empty_figure(outdir, name, made, title, message):
    """A figure that says why there is nothing to draw (rather than no file at all)."""
    fig, ax = plt.subplots(figsize=(8, 3))
    ax.axis("off")
    ax.text(0.5, 0.6, title, ha="center", va="center", fontsize=12, transform=ax.transAxes)
    ax.text(0.5, 0.35, message, ha="center", va="center", fontsize=9.5, color="0.35",
            transform=ax.transAxes, wrap=True)
    save(fig, outdir, name, made)


def first_reasons(table, cols, k=3):
    """The distinct no-fit reasons of `cols` of a table, for an empty figure's message."""
    seen = []
    if table is not None:
        for c in cols:
            if table.has(c):
                for r in table.s(c):
                    if r and r not in seen:
                        seen.append(r)
    return "; ".join(seen[:k]) if seen else "no data"


def shear_series(run):
    t = read_table(os.path.join(run, "thermo.csv"))
    if t is None or len(t) == 0:
        return None
    if t.has("stage"):
        t = t.where([s == "shear" for s in t.s("stage")])
    return t if len(t) else None


def fig_shear_curves(run, summ, outdir, made):
    t = shear_series(run)
    if t is None:
        return empty_figure(outdir, "shear_curves", made, "Simple shear curves",
                            "no shear rows in thermo.csv: " + summ["shear"].get("reason", ""))
    rel = read_table(os.path.join(run, "analysis", "relaxation.csv"))
    g, syy = t["strain"], num(summ["condition"]["sigma_yy"])
    peak, stat = summ["shear"]["peak"], summ["shear"]["stationary"]
    fs_, us = scale_of(t["tau"], t["P"])
    panels = [("tau", "shear stress $\\tau$", True, "tab:blue", "tau_sigma_0", "tau"),
              ("P", "pressure $P$", True, "tab:red", "P_sigma_0", "P"),
              ("Z", "coordination number $Z$", False, "tab:green", "Z_0", "Z"),
              ("phi", "packing fraction $\\phi$", False, "tab:purple", None, "phi")]
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 7.6))
    titles = ("(a) shear stress", "(b) pressure", "(c) coordination number", "(d) packing fraction")
    for ax, (col, name, stress, color, snapcol, pkey), title in zip(axes.flat, panels, titles):
        f = fs_ if stress else 1.0
        y = t[col] / f
        ax.plot(g, y, color=color, lw=1.2)
        ax.axvspan(stat["strain_begin"], stat["strain_end"], color="0.92", zorder=0)
        pk, gp = num(peak[pkey]) / f, num(peak["strain"])
        if np.isfinite(pk) and np.isfinite(gp):
            ax.plot([gp], [pk], "o", color="k", ms=5, zorder=5)
        ax.set_ylabel(unit_label(name, us) if stress else name)
        ax.set_xlabel(r"shear strain $\gamma$")
        ax.set_xlim(left=0)
        ax.set_title(title, loc="left")
        handles = []
        if col == "tau" and np.isfinite(syy) and syy > 0:
            sec = ax.secondary_yaxis("right", functions=(lambda v, f=f: v * f / syy,
                                                              lambda v, f=f: v * syy / f))
            sec.set_ylabel(r"$\mu = \tau/\sigma_{yy}$")
            ax.spines["right"].set_visible(True)
            if stat["status"] == "ok":
                handles.append(ax.axhline(num(stat["mu"]) * syy / f, color="0.35", ls="--", lw=0.9,
                                          label=r"stationary $\mu = %.3f$" % num(stat["mu"])))
        if col == "P" and np.isfinite(syy):
            handles.append(ax.axhline(syy / f, color="0.35", ls=":", lw=0.9,
                                      label=r"$\sigma_{yy}$ (imposed)"))
        if col == "tau" and np.isfinite(gp):
            handles.insert(0, ax.plot([], [], "o", color="k", ms=5,
                                      label=r"peak $\tau$ at $\gamma = $" + fmt(gp))[0])

        def draw(ins, y=y, color=color, snapcol=snapcol, pk=pk, gp=gp, f=f):
            m = g > 0
            ins.plot(g[m], y[m], color=color, lw=1.0)
            if rel is not None and snapcol and len(rel):
                ins.plot(rel["target_strain"], rel[snapcol] / f, "o", mfc="none", mec="k", ms=3.2,
                         mew=0.7)
            if np.isfinite(pk) and np.isfinite(gp) and gp > 0:
                ins.plot([gp], [pk], "o", color="k", ms=3.5)

        log_inset(ax, draw, g, y)
        if handles:  # on the title line, clear of the data and of the inset
            ax.legend(handles=handles, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=len(handles),
                      fontsize=7.5, frameon=False, borderaxespad=0.1, handlelength=1.6,
                      columnspacing=1.0)
    c = dict(summ["condition"])
    c.update(n=summ["run"]["n"], seed=summ["run"]["seed"], I=stat["inertial_number"])
    fig.suptitle("Simple shear at constant $\\sigma_{yy}$ — " + condition_title(c)
                 + "\nblack dots: state at the $\\tau$ peak; grey band: stationary window; insets: "
                   "log $\\gamma$, open circles: states at the snapshots", fontsize=10)
    fig.tight_layout()
    save(fig, outdir, "shear_curves", made)


def broken(sx, gammas, *ys):
    """x positions on a StrainAxis and the values, with a gap (NaN) between the γ = 0 point and
    the rest so that no line crosses the axis break; values that are NaN (no fit) break the line
    too."""
    x = sx.x(gammas)
    order = np.argsort(x)
    x = x[order]
    ys = [np.asarray(y, dtype=float)[order] for y in ys]
    if np.any(x == sx.zero) and np.any(x > sx.zero):
        k = int(np.searchsorted(x, sx.zero, side="right"))
        x = np.insert(x, k, np.nan)
        ys = [np.insert(y, k, np.nan) for y in ys]
    return (x, *ys)


def fig_moduli(run, summ, name, roles, outdir, made):
    """The moduli of the kinds with a "moduli" role (bulk, shear): each its storage modulus with
    error bars and its loop's principal-axis slope vs γ; then the damages d = 1 − q/q_0 of the
    kinds with damage, and ν if moduli.csv has it."""
    m = read_table(os.path.join(run, "analysis", "moduli.csv"))
    syms = [r["symbol"] for r in roles]
    if m is None or len(m) == 0 or not np.any(np.isfinite(np.concatenate([m[q] for q in syms]))):
        return empty_figure(outdir, name, made, "Elastic moduli",
                            "no oscillatory fit: " + first_reasons(m, [q + "_reason" for q in syms]))
    sx = StrainAxis(m["target_strain"])
    damaged = [r for r in roles if r.get("damage") == "1"]
    count = len(roles) + (1 if damaged else 0) + (1 if m.has("nu") else 0)
    rows = (count + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(10.5, 3.8 * rows), squeeze=False)
    panels = iter(axes.flat)
    letters = iter("abcdefghijklmnop")
    for r in roles:
        ax, q = next(panels), r["symbol"]
        x, v, e, axis = broken(sx, m["target_strain"], m[q], m[q + "_err"], m[q + "_axis"])
        h1 = ax.errorbar(x, v, yerr=e, fmt="o-", color=r["color"], ms=4.5, capsize=2,
                         label=r"storage modulus $%s'$ (fit of trend + sin + cos)" % q)
        h2, = ax.plot(x, axis, "s", mfc="none", mec="k", mew=0.8, ms=7,
                      label="slope of the loop's principal axis")
        ax.set_ylabel(r"%s $%s$ [%s]" % (r["label"], q, STRESS))
        sx.setup(ax)
        ax.set_ylim(bottom=0, top=np.nanmax(np.concatenate([v, axis, [0]])) * 1.18 or 1)
        ax.legend(handles=[h1, h2], loc="lower left", fontsize=8)
        status_note(ax, int(np.sum([st != "ok" for st in m.s(q + "_status")])))
        ax.set_title("(%s) %s" % (next(letters), r["label"]), loc="left")
    if damaged:
        ax = next(panels)
        for r, mk in zip(damaged, "os^v"):
            q = r["symbol"]
            x, d = broken(sx, m["target_strain"], m["d_" + q])
            ax.plot(x, d, mk + "-", color=r["color"], ms=4.5, label=r"$d_%s = 1 - %s/%s_0$" % (q, q, q))
        ax.axhline(PAPER_DC, color="0.5", ls=":", lw=0.9)
        ax.text(1.0, PAPER_DC, r"paper's $d_c \approx 0.23$ ", transform=ax.get_yaxis_transform(),
                fontsize=7.5, color="0.4", va="bottom", ha="right")
        ax.axhline(0, color="0.5", lw=0.7)
        ax.set_ylabel("damage $d$")
        sx.setup(ax)
        ax.legend(loc="upper left")
        ax.set_title("(%s) damage" % next(letters), loc="left")
    if m.has("nu"):
        ax = next(panels)
        x, nu = broken(sx, m["target_strain"], m["nu"])
        ax.plot(x, nu, "o-", color="tab:olive", ms=4.5)
        ax.set_ylabel(r"$\nu_{2D} = (K - G)/(K + G)$")
        sx.setup(ax)
        status_note(ax, int(np.sum(~np.isfinite(m["nu"]))))
        ax.set_title(r"(%s) 2D Poisson ratio" % next(letters), loc="left")
    for ax in panels:
        ax.axis("off")
    fig.suptitle("Elastic moduli from the oscillatory tests (last %s of the cycles) at each saved strain"
                 % kind_default(summ, roles[0]["_kind"], "fit_cycles", 10), fontsize=11)
    fig.tight_layout()
    save(fig, outdir, name, made)


def gamma_colors(targets):
    pos = np.asarray([g for g in targets if g > 0])
    norm = mcolors.LogNorm(vmin=pos.min() if pos.size else 1e-4, vmax=pos.max() if pos.size else 1)
    # viridis without its pale yellow end, which is hard to see on white
    cmap = mcolors.LinearSegmentedColormap.from_list(
        "viridis_dark", plt.get_cmap("viridis")(np.linspace(0.0, 0.85, 256)))
    return norm, cmap, (lambda g: "k" if g == 0 else cmap(norm(g)))


def fig_curves(run, summ, name, roles, outdir, made):
    """A kind's records with their fits: its curve file (e.g. relaxation_curves.csv), one panel per
    role panel (column `y`, optional fit column `fit`, "stress" panels sharing one scale), against
    the role's `x` column on a log axis, coloured by the snapshot strain."""
    r = roles[0]
    table = table_of(summ, r["_table"])
    c = read_table(os.path.join(run, "analysis", table["files"][1]))
    if c is None or len(c) == 0:
        t = read_table(os.path.join(run, "analysis", table["files"][0]))
        reasons = [h for h in (t.header if t else []) if h.endswith("_reason")]
        return empty_figure(outdir, name, made, r["title"], "no record: " + first_reasons(t, reasons[:1]))
    idx, targets = c["index"].astype(int), c["target_strain"]
    tmap = {int(i): tg for i, tg in zip(idx, targets)}
    norm, cmap, color = gamma_colors(list(tmap.values()))
    panels = r["panels"]
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4.8), layout="constrained",
                             squeeze=False)
    axes = axes[0]
    fst, ust = scale_of(*[c[p["y"]] for p in panels if p.get("stress") == "1"])
    x = c[r["x"]]
    logx = r.get("logx", "1") == "1"
    for ax, p in zip(axes, panels):
        f = fst if p.get("stress") == "1" else 1.0
        label = unit_label(p["label"], ust) if p.get("stress") == "1" else p["label"]
        for i in sorted(tmap):
            m = (idx == i) & ((x > 0) if logx else np.isfinite(x))
            ax.plot(x[m], c[p["y"]][m] / f, color=color(tmap[i]), lw=2.0, alpha=0.55)
            if p.get("fit"):
                fit = c[p["fit"]][m] / f
                if np.any(np.isfinite(fit)):
                    ax.plot(x[m], fit, color="k", lw=0.8, ls=(0, (4, 2)))
        if logx:
            ax.set_xscale("log")
        if p.get("logy") == "1":
            ax.set_yscale("log")
        ax.set_xlabel(r["xlabel"])
        ax.set_ylabel(label)
        ax.set_title(p["title"], loc="left")
        if p.get("fit"):
            nbad = sum(1 for i in sorted(tmap) if not np.any(np.isfinite(c[p["fit"]][idx == i])))
            status_note(ax, nbad, "curve%s without a fit" % ("s" if nbad != 1 else ""))
    axes[0].plot([], [], color="0.3", lw=2.0, alpha=0.55, label="simulation")
    if r.get("fit_label"):
        axes[0].plot([], [], color="k", lw=0.8, ls=(0, (4, 2)), label=r["fit_label"])
    axes[0].legend(loc="lower left", fontsize=8)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=axes, pad=0.01, fraction=0.02)
    cb.set_label(r"strain $\gamma$ of the snapshot (black: $\gamma = 0$)")
    fig.suptitle(r["title"], fontsize=11)
    save(fig, outdir, name, made)


def mu_1_reference(ens=None):
    """(μ₁, label) of the residual figures' reference line μ₁·σ_yy (the paper's): μ₁ of the
    ensemble's μ(I) fit when it has one, else the paper's μ₁ = 0.28 (a single run, or an ensemble
    without a μ(I) fit: docs/analysis.md "Figures")."""
    f = (ens or {}).get("mu_of_I", {})
    if f.get("status") == "ok" and f.get("mu_1") is not None:
        note = "" if f.get("mu_1_constrained", True) else ", not constrained by the data"
        return float(f["mu_1"]), r"$\mu_1\sigma_{yy}$, $\mu_1 = %.3f$ ($\mu(I)$ fit%s)" % (f["mu_1"], note)
    return PAPER_MU1, r"$\mu_1\sigma_{yy}$, the paper's $\mu_1 = %.2f$ (no $\mu(I)$ fit here)" % PAPER_MU1


def draw_mu_1(ax, ens=None, scale=1.0):
    """The reference line μ₁·σ_yy on an axis of τ/σ_yy (scale = 1) or of τ (scale = σ_yy)."""
    mu1, label = mu_1_reference(ens)
    return ax.axhline(mu1 * scale, color="0.45", ls=(0, (5, 2)), lw=1.0, label=label)


def tn_axis(ax, t_n):
    """A right-hand axis of the same times over t_N (the paper's unit)."""
    if t_n is not None and np.isfinite(t_n) and t_n > 0:
        sec = ax.secondary_yaxis("right", functions=(lambda v: v / t_n, lambda v: v * t_n))
        sec.set_ylabel(r"over $t_N$ = %.4g $t_0$ (the paper's unit)" % t_n)
        ax.spines["right"].set_visible(True)


def fig_relaxation_parameters(run, summ, figure, roles, outdir, made):
    r = read_table(os.path.join(run, "analysis", "relaxation.csv"))
    if r is None or len(r) == 0 or not np.any(np.isfinite(np.concatenate([r["P_sigma_c"], r["tau_sigma_c"]]))):
        return empty_figure(outdir, figure, made, "Relaxation",
                            "no relaxation record: " + first_reasons(r, ["P_reason", "tau_reason"]))
    syy = num(summ["condition"]["sigma_yy"])
    norm_ = syy if np.isfinite(syy) and syy > 0 else 1.0
    sx = StrainAxis(r["target_strain"])
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 7.6))
    series = (("P", "tab:red", "o", r"pressure $P$", "P"), ("tau", "tab:blue", "s", r"shear stress $\tau$", r"\tau"))
    for q, color, mk, name, sym in series:
        x, b, be, ts, tse, fin = broken(sx, r["target_strain"], r[q + "_beta"], r[q + "_beta_err"],
                                        r[q + "_t_star"], r[q + "_t_star_err"], r[q + "_finished"])
        axes[0, 0].errorbar(x, b, yerr=be, fmt=mk + "-", color=color, ms=4.5, capsize=2, label=name)
        axes[0, 1].errorbar(x, ts, yerr=tse, fmt=mk + "-", color=color, ms=4.5, capsize=2, label=name)
        # fits whose decay did not finish within the record (t* > T_r/10): open markers
        un = (fin == 0) & np.isfinite(b)
        for ax, y in ((axes[0, 0], b), (axes[0, 1], ts)):
            ax.plot(x[un], y[un], mk, mfc="white", mec=color, ms=6.5, zorder=4)
    axes[0, 0].axhline(1.0, color="0.5", ls=":", lw=0.9)
    axes[0, 0].text(1.0, 1.0, r"$\beta = 1$: exponential ", transform=axes[0, 0].get_yaxis_transform(),
                    ha="right", va="bottom", fontsize=7.5, color="0.4")
    axes[0, 0].set_ylabel(r"exponent $\beta$ ($\beta > 1$: compressed)")
    axes[0, 0].set_title(r"(a) relaxation exponent ($\sigma_c$ fixed)", loc="left")
    axes[0, 1].set_ylabel(r"$t^* = (\iota^*/\beta)\,\Gamma(1/\beta)$ [%s]" % TIME)
    axes[0, 1].set_yscale("log")
    axes[0, 1].set_title(r"(b) relaxation time", loc="left")
    tn_axis(axes[0, 1], num(summ["condition"].get("t_N")))
    nbad = [sum(1 for st in r.s(q + "_status") if st != "ok") for q in ("P", "tau")]
    status_note(axes[0, 1], nbad[0] + nbad[1], "P/τ records without a fit")
    for (q, color, mk, name, sym), ax, sub in zip(series, axes[1], ("c", "d")):
        x, sc, sce, s0 = broken(sx, r["target_strain"], r[q + "_sigma_c"] / norm_,
                                r[q + "_sigma_c_err"] / norm_, r[q + "_sigma_0"] / norm_)
        ax.plot(x, s0, mk, mfc="none", mec=color, ms=5.5, alpha=0.8,
                label=r"initial $%s_0$ (at the snapshot)" % sym)
        ax.errorbar(x, sc, yerr=sce, fmt=mk + "-", color=color, ms=4.5, capsize=2,
                    label=r"residual $%s_c$ (mean over $t \geq T_r/2$)" % sym)
        ax.axhline(0, color="0.5", lw=0.7)
        ax.set_ylabel(r"$%s/\sigma_{yy}$" % (sym + "_c") if norm_ != 1.0 else
                      r"$%s_c$ [%s]" % (sym, STRESS))
        sx.setup(ax)
        if q == "tau":
            draw_mu_1(ax, scale=1.0 if norm_ != 1.0 else num(syy))
        ax.set_ylim(top=ax.get_ylim()[1] * 1.25)
        ax.legend(loc="upper right", fontsize=7.5)
        ax.set_title("(%s) residual %s" % (sub, "pressure" if q == "P" else "shear stress"), loc="left")
    for ax in axes[0]:
        sx.setup(ax)
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(r"Relaxation $(\sigma - \sigma_c)/(\sigma_0 - \sigma_c) = \exp[-(t/\iota^*)^\beta]$ "
                 r"at each snapshot, $\sigma_c$ the final-window mean" "\n"
                 r"open markers: decay not finished within the record ($t^* > T_r/10$)", fontsize=10.5)
    fig.tight_layout()
    save(fig, outdir, figure, made)


def fig_residual_vs_damage(run, summ, name, roles, outdir, made):
    r = read_table(os.path.join(run, "analysis", "relaxation.csv"))
    m = read_table(os.path.join(run, "analysis", "moduli.csv"))
    if r is None or m is None or len(r) == 0:
        return empty_figure(outdir, name, made, "Residual stresses vs damage",
                            "no snapshots")
    syy = num(summ["condition"]["sigma_yy"])
    norm_ = syy if np.isfinite(syy) and syy > 0 else 1.0
    d = {int(i): (dk, dg) for i, dk, dg in zip(m["index"], m["d_K"], m["d_G"])}
    norm, cmap, color = gamma_colors(list(r["target_strain"]))
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.4), layout="constrained")
    for ax, q, k, lab, dl in ((axes[0], "P", 0, "P_c", "d_K"), (axes[1], "tau", 1, r"\tau_c", "d_G")):
        xs, ys, es, cs = [], [], [], []
        # σ_c is reported whatever the fit (no_decay: a large residual stress, kept)
        for i, g, sc, err in zip(r["index"].astype(int), r["target_strain"], r[q + "_sigma_c"],
                                 r[q + "_sigma_c_err"]):
            if not np.isfinite(sc) or int(i) not in d or not np.isfinite(d[int(i)][k]):
                continue
            xs.append(d[int(i)][k]), ys.append(sc / norm_), es.append(err / norm_), cs.append(g)
        if xs:
            ax.errorbar(xs, ys, yerr=np.nan_to_num(es), fmt="none", ecolor="0.6", capsize=2, zorder=1)
            ax.scatter(xs, ys, c=[color(g) for g in cs], s=32, zorder=2, edgecolors="k",
                       linewidths=0.4)
        else:
            ax.text(0.5, 0.5, "no snapshot with both a damage and a residual stress",
                    transform=ax.transAxes, ha="center", color="0.4")
        ax.axvline(PAPER_DC, color="0.5", ls=":", lw=0.9)
        ax.text(PAPER_DC, 0.98, r" paper's $d_c$", transform=ax.get_xaxis_transform(), fontsize=7.5,
                color="0.4", va="top")
        ax.axhline(0, color="0.5", lw=0.7)
        if q == "tau":
            draw_mu_1(ax, scale=1.0 if norm_ != 1.0 else num(syy))
            ax.legend(loc="best", fontsize=7.5)
        ax.set_xlabel(r"damage $%s$" % dl)
        ax.set_ylabel(r"residual $%s/\sigma_{yy}$" % lab if norm_ != 1.0 else r"$%s$ [%s]" % (lab, STRESS))
    axes[0].set_title("(a) residual pressure vs bulk damage", loc="left")
    axes[1].set_title("(b) residual shear stress vs shear damage", loc="left")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=axes, pad=0.01, fraction=0.03)
    cb.set_label(r"strain $\gamma$ of the snapshot (black: $\gamma = 0$)")
    save(fig, outdir, name, made)


def detrended_loop(t, strain, stress, period, cycles=10):
    """The last `cycles` periods with the settling drift removed: each signal minus its running
    mean over one period (which is zero for the sinusoid and follows a drift of any shape), so
    the loop closes even where the drift is not linear. The fits use a linear trend instead
    (analysis/Oscillation.hpp); this is only for the picture."""
    dt = np.median(np.diff(t)) if len(t) > 1 else 0
    if not dt > 0:
        return None
    k = max(int(round(period / dt)), 1)
    m = t >= t[-1] - cycles * period * (1 + 1e-9) - k * dt
    t, e, s = t[m], strain[m], stress[m]
    if len(t) < 2 * k + 8:
        return None
    kernel = np.ones(k) / k
    keep = slice(k // 2, len(t) - (k - 1 - k // 2))  # samples with a full window
    e_mean = np.convolve(e, kernel, mode="valid")
    s_mean = np.convolve(s, kernel, mode="valid")
    return e[keep] - e_mean, s[keep] - s_mean


def fig_loops(run, summ, name, roles, outdir, made):
    """One panel per kind with a "loops" role: its detrended stress–strain loops (recorded stress
    against recorded strain) at three snapshots with fits, and their principal axes (slope =
    the role's sign × the tabulated axis slope)."""
    from matplotlib import patheffects

    m = read_table(os.path.join(run, "analysis", "moduli.csv"))
    man = os.path.join(run, "manifest.json")
    if m is None or len(m) == 0 or not os.path.exists(man):
        return empty_figure(outdir, name, made, "Oscillation loops", "no snapshots")
    stems = {int(s["index"]): os.path.splitext(os.path.basename(s["file"]))[0]
             for s in read_json(man).get("snapshots", [])}
    index = list(m["index"].astype(int))
    norm, cmap, color = gamma_colors(list(m["target_strain"]))
    fig, axes = plt.subplots(1, len(roles), figsize=(5.25 * len(roles), 4.6), squeeze=False)
    any_loop = False
    cycles = kind_default(summ, roles[0]["_kind"], "fit_cycles", 10)
    for ax, r in zip(axes[0], roles):
        kind, q, sign = r["kind"], r["symbol"], float(r["sign"])
        ok = [i for i, st in zip(index, m.s(q + "_status")) if st == "ok"]
        picks = sorted(set([ok[0], ok[len(ok) // 2], ok[-1]])) if ok else []
        loops = []
        for i in picks:
            d = os.path.join(run, "branches", stems.get(i, ""), kind)
            ts = read_table(os.path.join(d, "timeseries.csv"))
            if ts is None:
                continue
            period = kind_default(summ, kind, "period", math.nan)
            try:
                period = float(read_json(os.path.join(d, "spec.json"))["params"].get("period", period))
            except Exception:
                pass
            loop = detrended_loop(ts["time"], ts["strain"], ts["stress"], period, cycles)
            if loop is not None:
                loops.append((i, loop))
        if not loops:
            ax.text(0.5, 0.5, "no %s branch with a fit" % kind, transform=ax.transAxes, ha="center",
                    color="0.4")
        fe, ue = scale_of(*[lp[0] for _, lp in loops]) if loops else (1.0, None)
        fsg, us = scale_of(*[lp[1] for _, lp in loops]) if loops else (1.0, None)
        for i, (e, sg) in loops:
            row = index.index(i)
            g = m["target_strain"][row]
            col = color(g)
            ax.plot(e / fe, sg / fsg, color=col, lw=0.7, alpha=0.75)
            ee = np.linspace(e.min(), e.max(), 2)
            ax.plot(ee / fe, sign * m[q + "_axis"][row] * ee / fsg, color=col, lw=1.6, ls="--",
                    path_effects=[patheffects.withStroke(linewidth=3.2, foreground="white")],
                    label=r"$\gamma = $" + fmt(g) + r":  $%s' = $" % q + fmt(m[q][row]) +
                    ", axis " + fmt(m[q + "_axis"][row]))
            any_loop = True
        ax.set_xlabel(unit_label(r["strain"], ue, unit=None))
        ax.set_ylabel(unit_label(r["stress"] + r" $-$ drift", us))
        if loops:
            ax.legend(loc="upper right", fontsize=7.5, title="dashed: principal axis of the loop",
                      title_fontsize=7.5)
        ax.set_title(r["title"], loc="left")
    if not any_loop:
        plt.close(fig)
        return empty_figure(outdir, name, made, "Oscillation loops",
                            "no oscillatory fit: " + first_reasons(m, [r["symbol"] + "_reason" for r in roles]))
    slopes = " and ".join("$%s%s$" % ("-" if float(r["sign"]) < 0 else "+", r["symbol"]) for r in roles)
    fig.suptitle("Stress–strain loops of the last %s oscillation cycles (drift removed by a one-period "
                 "running mean; compressive stress\npositive, so the slopes are %s)" % (cycles, slopes),
                 fontsize=10.5)
    fig.tight_layout()
    save(fig, outdir, name, made)


def figure_roles(summ, ensemble):
    """{figure name: [the roles of the kinds drawn in it, by order]} from the "kinds" of
    summary.json / ensemble.json, each role with its kind's name and table as "_kind", "_table"."""
    if "kinds" not in summ:
        sys.stderr.write("grainfork plot: the analysis has no \"kinds\" description (written by an "
                         "older grainfork): run `grainfork analyze` again\n")
        sys.exit(2)
    figures = {}
    for k in summ["kinds"]:
        for r in k["figures"]:
            if bool(r["ensemble"]) == ensemble:
                figures.setdefault(r["figure"], []).append(dict(r, _kind=k["name"], _table=k["table"]))
    for roles in figures.values():
        roles.sort(key=lambda r: r["order"])
    return figures


def table_of(summ, name):
    return next(t for t in summ["tables"] if t["name"] == name)


def kind_default(summ, kind, key, fallback):
    """The default of a kind's parameter (from summary.json "kinds" "params")."""
    for k in summ.get("kinds", []):
        if k["name"] == kind:
            for p in k["params"]:
                if p["key"] == key:
                    return p["default"]
    return fallback


# --------------------------------------------------------------------------------------------
# events (issue 15, docs/events.md): DIR/events.csv and the branches of the rewound states

def power_law_fit(sizes):
    """Maximum-likelihood exponent α of p(s) ∝ s^-α for s >= s_min = min(sizes) (the continuous
    estimator α = 1 + n / Σ ln(s/s_min)) and its standard error (α − 1)/√n."""
    s = np.asarray([x for x in sizes if x > 0], dtype=float)
    if s.size < 2:
        return math.nan, math.nan, math.nan
    smin = s.min()
    logs = np.log(s / smin).sum()
    if logs <= 0:
        return math.nan, math.nan, smin
    alpha = 1.0 + s.size / logs
    return alpha, (alpha - 1.0) / math.sqrt(s.size), smin


def fig_event_sizes(run, ev, outdir, made):
    drops = ev.where([k == "drop" for k in ev.s("kind")])
    sizes = drops["size"] if len(drops) else np.array([])
    if sizes.size < 5:
        return empty_figure(outdir, "event_sizes", made, "Stress-drop sizes",
                            "%d drops in events.csv: too few for a distribution" % sizes.size)
    alpha, err, smin = power_law_fit(sizes)
    f, e = scale_of(sizes)
    edges = np.logspace(math.log10(sizes.min()), math.log10(sizes.max()) * (1 + 1e-12),
                        max(4, min(20, sizes.size // 3)) + 1)
    counts, _ = np.histogram(sizes, bins=edges)
    density = counts / (np.diff(edges) * sizes.size)
    centers = np.sqrt(edges[1:] * edges[:-1])
    fig, ax = plt.subplots(figsize=(5.2, 4))
    ok = counts > 0
    ax.loglog(centers[ok] / f, density[ok] * f, "o", color="tab:blue",
              label="%d drops" % sizes.size)
    if np.isfinite(alpha):
        xs = np.logspace(math.log10(sizes.min()), math.log10(sizes.max()), 50)
        ax.loglog(xs / f, ((alpha - 1) / smin) * (xs / smin) ** (-alpha) * f, "-", color="tab:red",
                  label=r"$P(\Delta\tau)\propto\Delta\tau^{-\alpha}$, $\alpha$ = %.2f ± %.2f"
                  % (alpha, err))
    ax.set_xlabel(unit_label(r"drop size $\Delta\tau$", e))
    ax.set_ylabel("probability density")
    ax.set_title("Stress-drop sizes (maximum-likelihood exponent)")
    ax.legend(fontsize=8)
    save(fig, outdir, "event_sizes", made)


def fig_events_on_shear(run, ev, outdir, made):
    t = shear_series(run)
    if t is None:
        return empty_figure(outdir, "events_shear_curve", made, "Events on the shear curve",
                            "no shear rows in thermo.csv")
    manifest = read_json(os.path.join(run, "manifest.json"))
    rewound = {e["event"] for e in manifest.get("event_snapshots", [])}
    f, e = scale_of(t["tau"])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t["strain"], t["tau"] / f, "-", color="0.6", lw=0.8, label=r"$\tau$ (thermo.csv)")
    styles = {"drop": ("v", "tab:red"), "peak": ("*", "tab:purple"),
              "ke_burst": ("^", "tab:orange"), "z_crossing": ("|", "tab:green")}
    for kind, (marker, color) in styles.items():
        sel = ev.where([k == kind for k in ev.s("kind")])
        if not len(sel):
            continue
        ax.plot(sel["onset_strain"], sel["tau_onset"] / f, marker, color=color, ms=6,
                ls="none", label="%s (%d)" % (kind, len(sel)))
    ids = ev["id"]
    mask = np.array([int(i) in rewound for i in ids])
    if mask.any():
        ax.plot(ev["onset_strain"][mask], ev["tau_onset"][mask] / f, "o", mfc="none",
                mec="k", ms=11, ls="none", label="rewound (%d)" % mask.sum())
    ax.set_xlabel(r"strain $\gamma$")
    ax.set_ylabel(unit_label(r"$\tau$", e))
    ax.set_title("Catalogued events on the shear curve")
    ax.legend(fontsize=7, ncol=2)
    save(fig, outdir, "events_shear_curve", made)


def fig_event_moduli(run, ev, outdir, made):
    """The modulus of each rewound event's branches just before against just after it."""
    manifest = read_json(os.path.join(run, "manifest.json"))
    pairs = {}
    for e in manifest.get("event_snapshots", []):
        stem = os.path.splitext(os.path.basename(e["file"]))[0]
        bdir = os.path.join(run, "branches", stem)
        if not os.path.isdir(bdir):
            continue
        for kind in sorted(os.listdir(bdir)):
            res = os.path.join(bdir, kind, "result.json")
            if not os.path.exists(res):
                continue
            m = read_json(res).get("summary", {}).get("modulus")
            if m is not None:
                pairs.setdefault(kind, {}).setdefault(e["event"], {})[e["when"]] = float(m)
    both = {k: {i: v for i, v in d.items() if "before" in v and "after" in v}
            for k, d in pairs.items()}
    both = {k: d for k, d in both.items() if d}
    if not both:
        return empty_figure(outdir, "event_moduli", made, "Moduli around events",
                            "no rewound event has a modulus before and after it "
                            "([events] rewind_after and kinds)")
    sizes = dict(zip([int(i) for i in ev["id"]], ev["size"]))
    fig, ax = plt.subplots(figsize=(5, 4.5))
    allv = [v for d in both.values() for p in d.values() for v in p.values()]
    f, e = scale_of(allv)
    for k, d in both.items():
        xs = np.array([p["before"] for p in d.values()]) / f
        ys = np.array([p["after"] for p in d.values()]) / f
        ax.plot(xs, ys, "o", label="%s (%d events)" % (k, len(d)))
        for i, x, y in zip(d.keys(), xs, ys):
            ax.annotate("%d" % i, (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
    lo, hi = min(allv) / f, max(allv) / f
    ax.plot([lo, hi], [lo, hi], "--", color="0.5", lw=0.8, label="after = before")
    ax.set_xlabel(unit_label("modulus just before the event", e))
    ax.set_ylabel(unit_label("modulus just after the event", e))
    ax.set_title("Moduli just before vs just after the rewound events")
    ax.legend(fontsize=7)
    save(fig, outdir, "event_moduli", made)


def plot_events(run, outdir, made):
    path = os.path.join(run, "events.csv")
    if not os.path.exists(path):
        return
    ev = read_table(path)
    if ev is None or len(ev) == 0:
        return empty_figure(outdir, "event_sizes", made, "Stress-drop sizes",
                            "events.csv holds no event")
    fig_event_sizes(run, ev, outdir, made)
    fig_events_on_shear(run, ev, outdir, made)
    fig_event_moduli(run, ev, outdir, made)


def plot_run(run):
    summ = read_json(os.path.join(run, "analysis", "summary.json"))
    outdir = os.path.join(run, "analysis", "figures")
    made = []
    fig_shear_curves(run, summ, outdir, made)
    plot_events(run, outdir, made)
    for name, roles in figure_roles(summ, ensemble=False).items():
        RENDERERS[roles[0]["renderer"]](run, summ, name, roles, outdir, made)
    return outdir, made



# --------------------------------------------------------------------------------------------
# ensemble

def cond_info(adir):
    conds = read_table(os.path.join(adir, "conditions.csv"))
    info = {}
    for k, cid in enumerate(conds.s("condition")):
        info[cid] = dict(rate=conds["shear_rate"][k], syy=conds["sigma_yy"][k],
                         I=conds["I_mean"][k], I_nom=conds["I_nominal"][k], runs=int(conds["runs"][k]),
                         n=int(conds["n"][k]) if np.isfinite(conds["n"][k]) else 0)
    ids = list(info)
    cmap = plt.get_cmap("plasma")
    several_n = len({c["n"] for c in info.values()}) > 1
    for k, cid in enumerate(ids):
        info[cid]["color"] = cmap(0.05 + 0.8 * k / max(len(ids) - 1, 1)) if len(ids) > 1 else "tab:blue"
        c = info[cid]
        I = c["I"] if np.isfinite(c["I"]) else c["I_nom"]
        c["label"] = ((r"$N = %d$, " % c["n"] if several_n else "") + r"$I = $" + fmt(I, 2)
                      + r"  ($\sigma_{yy} = $" + fmt(c["syy"], 3) + r", $\dot\gamma = $"
                      + fmt(c["rate"], 3) + "; %d run%s)" % (c["runs"], "s" if c["runs"] != 1 else ""))
    return info


def band(ax, x, mean, std, color, label=None, marker=None, ls="-"):
    m = np.isfinite(x) & np.isfinite(mean)
    s = np.where(np.isfinite(std), std, 0.0)
    # `where` (not indexing) so that a gap (no value, or the γ = 0 axis break) breaks the band
    xf = np.where(m, x, 0.0)
    ax.fill_between(xf, np.where(m, mean - s, 0.0), np.where(m, mean + s, 0.0), where=m,
                    color=color, alpha=0.2, lw=0)
    return ax.plot(x, np.where(m, mean, np.nan), color=color, label=label, marker=marker, ms=3.5, ls=ls,
                   mfc="none" if ls != "-" else color)[0]


def condition_legend(fig, info, extra=(),
                     title=r"loading conditions (bands: mean $\pm$ standard deviation over the seeds)"):
    handles = [plt.Line2D([], [], color=ci["color"], lw=2) for ci in info.values()] + [h for h, _ in extra]
    labels = [ci["label"] for ci in info.values()] + [lab for _, lab in extra]
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=2 if len(labels) > 1 else 1, fontsize=8.5, frameon=False,
               title=title, title_fontsize=8.5)


def fig_ensemble_shear(adir, info, outdir, made):
    t = read_table(os.path.join(adir, "shear_stats.csv"))
    if t is None or len(t) == 0:
        return empty_figure(outdir, "ensemble_shear", made, "Simple shear, ensembles",
                            "no run has shear rows in thermo.csv")
    same_syy = len(set(np.round(np.log10([c["syy"] for c in info.values()]), 9))) <= 1
    fst, ust = scale_of(t["tau_mean"], t["P_mean"])
    panels = [("mu", r"$\mu = \tau/\sigma_{yy}$", 1.0) if not same_syy
              else ("tau", unit_label(r"shear stress $\tau$", ust), fst),
              ("P", unit_label("pressure $P$", ust), fst), ("Z", r"coordination number $Z$", 1.0),
              ("phi", r"packing fraction $\phi$", 1.0)]
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 7.6))
    cid = t.s("condition")
    for ax, (q, label, f), sub in zip(axes.flat, panels, ("(a) shear stress", "(b) pressure",
                                                          "(c) coordination number", "(d) packing fraction")):
        xs_all, ys_all = [], []
        for c, ci in info.items():
            m = np.array([x == c for x in cid])
            g, mean, std = t["strain"][m], t[q + "_mean"][m] / f, t[q + "_std"][m] / f
            band(ax, g, mean, std, ci["color"])
            xs_all.append(g), ys_all.append(mean)
        ax.set_ylabel(label)
        ax.set_xlabel(r"shear strain $\gamma$")
        ax.set_xlim(left=0)
        ax.axvspan(0.15, 0.3, color="0.92", zorder=0)
        ax.set_title(sub, loc="left")
        xs_all, ys_all = np.concatenate(xs_all), np.concatenate(ys_all)

        def draw(ins, q=q, f=f):
            for c, ci in info.items():
                m = np.array([x == c for x in cid])
                g = t["strain"][m]
                k = g > 0
                band(ins, g[k], t[q + "_mean"][m][k] / f, t[q + "_std"][m][k] / f, ci["color"])

        log_inset(ax, draw, xs_all, ys_all)
    fig.suptitle(r"Simple shear: ensemble mean $\pm$ standard deviation over seeds "
                 "(grey: stationary window; insets: log $\\gamma$)", fontsize=11)
    fig.tight_layout()
    condition_legend(fig, info)
    save(fig, outdir, "ensemble_shear", made)


def fig_per_strain(d, summ, name, roles, outdir, made, info=None):
    """Panels of columns against the snapshot strain: the panels of every role (sorted by their
    "order"), each with up to two columns (solid, dashed) of the role's table; a run's table
    (<table>.csv, error bars from <column>_err) or, for an ensemble, the condition bands of
    <table>.csv (<column>_mean ± <column>_std)."""
    r = roles[0]
    table = r["table"] + ".csv"
    t = read_table(os.path.join(d, table) if info is not None else os.path.join(d, "analysis", table))
    if t is None or len(t) == 0:
        return empty_figure(outdir, name, made, r["title"], "no snapshots in " + table)
    panels = sorted((p for role in roles for p in role["panels"]), key=lambda p: int(p["order"]))
    sx = StrainAxis(t["target_strain"])
    rows = (len(panels) + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(10.5, 3.8 * rows), squeeze=False)
    for ax, p in zip(axes.flat, panels):
        cols = p["columns"].split(",")
        if info is not None:
            cid = t.s("condition")
            for c, ci in info.items():
                m = np.array([x == c for x in cid])
                for col, ls in zip(cols, ("-", "--")):
                    x, mean, std = broken(sx, t["target_strain"][m], t[col + "_mean"][m], t[col + "_std"][m])
                    band(ax, x, mean, std, ci["color"], marker="o" if ls == "-" else "s", ls=ls)
        else:
            for col, ls, color in zip(cols, ("-", "--"), ("tab:purple", "tab:green")):
                x, v, e = broken(sx, t["target_strain"], t[col], t[col + "_err"])
                ax.errorbar(x, v, yerr=e, fmt=("o" if ls == "-" else "s") + ls, color=color, ms=4.5,
                            capsize=2, mfc=color if ls == "-" else "none")
            status = cols[0].split("_")[0] + "_status"
            if t.has(status):
                status_note(ax, int(np.sum([st != "ok" for st in t.s(status)])))
        ax.set_ylabel(p["label"])
        ax.set_title(p["title"], loc="left")
        sx.setup(ax)
        if p.get("logy") == "1":
            ax.set_yscale("log")
        if p.get("reference") == "mu_1":  # the paper's μ₁·σ_yy on an axis of τ/σ_yy
            draw_mu_1(ax, summ if info is not None else None)
            ax.legend(loc="upper right", fontsize=7.5)
        if p.get("t_N_axis") == "1":
            tn_axis(ax, time_unit_t_N(summ))
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    fig.suptitle(r["title"], fontsize=11)
    fig.tight_layout()
    extra = []
    if r.get("series"):  # what the solid and the dashed line of a two-column panel are
        solid, dashed = r["series"].split("|")
        extra = [(plt.Line2D([], [], color="0.3", marker="o", ms=3.5), solid),
                 (plt.Line2D([], [], color="0.3", ls="--", marker="s", mfc="none", ms=3.5), dashed)]
    if info is not None:
        condition_legend(fig, info, extra)
    elif extra:
        fig.legend(*zip(*extra), loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, frameon=False)
    save(fig, outdir, name, made)


def time_unit_t_N(summ):
    """t_N of a run's summary.json, or of an ensemble.json whose conditions share one (else None)."""
    if "condition" in summ:
        return num(summ["condition"].get("t_N"))
    values = {c.get("t_N") for c in summ.get("conditions", [])}
    return num(values.pop()) if len(values) == 1 else None


def fig_ensemble_residual_vs_damage(adir, summ, name, roles, outdir, made, info=None):
    m = read_table(os.path.join(adir, "moduli_stats.csv"))
    r = read_table(os.path.join(adir, "relaxation_stats.csv"))
    if m is None or r is None or len(m) == 0:
        return empty_figure(outdir, name, made,
                            "Residual stresses vs damage", "no snapshots")
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.4))
    for ax, dq, sq, lab in ((axes[0], "d_K", "P_c_over_syy", "P_c"), (axes[1], "d_G", "tau_c_over_syy", r"\tau_c")):
        for c, ci in info.items():
            mm = np.array([x == c for x in m.s("condition")])
            rm = np.array([x == c for x in r.s("condition")])
            # both tables hold the same target strains per condition, in the same order
            x, xe = m[dq + "_mean"][mm], m[dq + "_std"][mm]
            y, ye = r[sq + "_mean"][rm], r[sq + "_std"][rm]
            n = min(len(x), len(y))
            x, xe, y, ye = x[:n], xe[:n], y[:n], ye[:n]
            ok = np.isfinite(x) & np.isfinite(y)
            ax.errorbar(x[ok], y[ok], xerr=np.nan_to_num(xe[ok]), yerr=np.nan_to_num(ye[ok]), fmt="o",
                        color=ci["color"], ms=4.5, capsize=2, lw=0.8, mec="k", mew=0.4)
        ax.axvline(PAPER_DC, color="0.5", ls=":", lw=0.9)
        ax.text(PAPER_DC, 0.98, r" paper's $d_c$", transform=ax.get_xaxis_transform(), fontsize=7.5,
                color="0.4", va="top")
        ax.axhline(0, color="0.5", lw=0.7)
        if dq == "d_G":
            draw_mu_1(ax, summ)
            ax.legend(loc="upper right", fontsize=7.5)
        ax.set_xlabel(r"damage $%s$" % dq)
        ax.set_ylabel(r"residual $%s/\sigma_{yy}$" % lab)
    axes[0].set_title("(a) residual pressure vs bulk damage", loc="left")
    axes[1].set_title("(b) residual shear stress vs shear damage", loc="left")
    fig.suptitle(r"Residual stresses against damage, one point per saved strain (mean $\pm$ std)",
                 fontsize=11)
    fig.tight_layout()
    condition_legend(fig, info, title=r"loading conditions (error bars: mean $\pm$ std over the seeds)")
    save(fig, outdir, name, made)


def fig_mu_of_i(adir, info, ens, outdir, made):
    runs = read_table(os.path.join(adir, "runs.csv"))
    conds = read_table(os.path.join(adir, "conditions.csv"))
    if runs is None or conds is None:
        return empty_figure(outdir, "mu_of_I", made, "mu(I)", "no runs.csv / conditions.csv")
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    ax.plot(runs["I"], runs["mu"], ".", color="0.5", ms=5, zorder=2)
    for k, cid in enumerate(conds.s("condition")):
        ci = info[cid]
        ax.errorbar([conds["I_mean"][k]], [conds["mu_mean"][k]], yerr=[np.nan_to_num(conds["mu_std"][k])],
                    xerr=[np.nan_to_num(conds["I_std"][k])], fmt="o", color=ci["color"], ms=7,
                    capsize=3, zorder=3, mec="k", mew=0.5)
    f = ens["mu_of_I"]
    I = runs["I"][np.isfinite(runs["I"])]
    extra = [(plt.Line2D([], [], ls="none", marker=".", color="0.5"), "single runs")]
    if f["status"] == "ok" and I.size:
        lo, hi = I.min() / 3, I.max() * 3
        xi = np.logspace(math.log10(lo), math.log10(hi), 200)
        mu1, mu2, i0 = f["mu_1"], f["mu_2"], f["I_0"]
        h = ax.plot(xi, mu1 + (mu2 - mu1) / (i0 / xi + 1), "k-", lw=1.3, zorder=1)[0]
        extra.append((h, r"fit $\mu(I) = \mu_1 + (\mu_2 - \mu_1)/(I_0/I + 1)$"))
        def flag(key):
            return "" if f.get(key + "_constrained", True) else " (not constrained)"
        txt = (r"$\mu_1 = %.4f \pm %.2g$%s" "\n" r"$\mu_2 = %.4f \pm %.2g$%s" "\n" r"$I_0 = $%s $\pm$ %s%s"
               "\n" r"$R^2 = %.4f$, %d runs, %d conditions" "\n" r"data: $I$ from %s to %s") % (
                   mu1, f["mu_1_err"], flag("mu_1"), mu2, f["mu_2_err"], flag("mu_2"), fmt(i0),
                   fmt(f["I_0_err"], 2), flag("I_0"), f["r2"], f["points"], f["conditions"],
                   fmt(num(f.get("I_min")), 2), fmt(num(f.get("I_max")), 2))
        ax.text(0.03, 0.97, txt, transform=ax.transAxes, va="top", fontsize=8.5,
                bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    else:
        ax.text(0.03, 0.97, "no μ(I) fit: " + f.get("reason", ""), transform=ax.transAxes, va="top",
                fontsize=8.5, color="0.3", wrap=True)
    ax.set_xscale("log")
    ax.set_xlabel(r"inertial number $I = \dot\gamma\,\bar{d}\,\sqrt{\rho/P}$ ($P$: stationary mean)")
    ax.set_ylabel(r"stationary friction $\mu = \tau/\sigma_{yy}$ over $\gamma \in [0.15, 0.3]$")
    ax.set_title(r"Effective friction against the inertial number (mean $\pm$ std per condition)",
                 loc="left", fontsize=10)
    fig.tight_layout()
    condition_legend(fig, info, extra, title=r"loading conditions (error bars: mean $\pm$ std over the seeds)")
    save(fig, outdir, "mu_of_I", made)


def size_groups(info):
    """The conditions that differ only in N, as {(σ_yy, γ̇): [condition ids by increasing N]},
    keeping only the groups with more than one N (a size study)."""
    groups = {}
    for cid, c in info.items():
        key = (float("%.9g" % c["syy"]), float("%.9g" % c["rate"]))
        groups.setdefault(key, []).append(cid)
    out = {}
    for key, ids in groups.items():
        ids.sort(key=lambda cid: info[cid]["n"])
        if len({info[cid]["n"] for cid in ids}) > 1:
            out[key] = ids
    return out


def size_colors(info, groups):
    ns = sorted({info[cid]["n"] for ids in groups.values() for cid in ids})
    cmap = plt.get_cmap("viridis")
    return {n: cmap(0.85 * k / max(len(ns) - 1, 1)) for k, n in enumerate(ns)}


def fig_size_shear(adir, info, groups, outdir, made):
    """The paper's size-effect figure: τ and Z against γ for each N (ensemble mean ± std over the
    seeds), the peak of the mean τ curve marked on both, log-γ insets."""
    t = read_table(os.path.join(adir, "shear_stats.csv"))
    if t is None or len(t) == 0:
        return empty_figure(outdir, "size_shear", made, "Size effects", "no run has shear rows")
    colors = size_colors(info, groups)
    styles = ("-", "--", ":", "-.")
    cid_col = t.s("condition")
    fst, ust = scale_of(t["tau_mean"])
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.4))
    handles = []
    for ax, q, label, f in ((axes[0], "tau", unit_label(r"shear stress $\tau$", ust), fst),
                            (axes[1], "Z", r"coordination number $Z$", 1.0)):
        xs_all, ys_all, curves = [], [], []
        for (key, ids), ls in zip(groups.items(), styles):
            for cid in ids:
                m = np.array([x == cid for x in cid_col])
                g, mean, std = t["strain"][m], t[q + "_mean"][m] / f, t[q + "_std"][m] / f
                tau = t["tau_mean"][m]
                k = int(np.nanargmax(tau)) if np.any(np.isfinite(tau)) else None
                color = colors[info[cid]["n"]]
                h = band(ax, g, mean, std, color, ls=ls)
                if k is not None:
                    ax.plot([g[k]], [mean[k]], "o", color=color, mec="k", mew=0.6, ms=6, zorder=5)
                if q == "tau":
                    handles.append((h, r"$N = %d$ (%d runs)" % (info[cid]["n"], info[cid]["runs"])
                                    + ("" if len(groups) == 1 else
                                       r", $\sigma_{yy} = $%s, $\dot\gamma = $%s" % (fmt(key[0]), fmt(key[1])))))
                curves.append((g, mean, std, color, ls, k))
                xs_all.append(g), ys_all.append(mean)
        ax.set_xlabel(r"shear strain $\gamma$")
        ax.set_ylabel(label)
        ax.set_xlim(left=0)

        def draw(ins, curves=curves):
            for g, mean, std, color, ls, k in curves:
                pos = g > 0
                band(ins, g[pos], mean[pos], std[pos], color, ls=ls)
                if k is not None and g[k] > 0:
                    ins.plot([g[k]], [mean[k]], "o", color=color, mec="k", mew=0.6, ms=4.5, zorder=5)

        log_inset(ax, draw, np.concatenate(xs_all), np.concatenate(ys_all))
    axes[0].set_title(r"(a) shear stress", loc="left")
    axes[1].set_title(r"(b) coordination number", loc="left")
    fig.suptitle(r"Size effects: ensemble mean $\pm$ std over the seeds per $N$; dots: the peak of the "
                 r"mean $\tau$ curve", fontsize=10.5)
    fig.tight_layout()
    fig.legend([h for h, _ in handles], [lab for _, lab in handles], loc="upper center",
               bbox_to_anchor=(0.5, 0.0), ncol=min(len(handles), 4), fontsize=8.5, frameon=False)
    save(fig, outdir, "size_shear", made)


def fig_size_variability(adir, info, groups, outdir, made):
    """The paper's variability figure: the standard deviation over the seeds of τ_max (the peak
    τ), τ_plt (τ at the end of the shear, γ = gamma_max = 0.3), Z_max (Z at the τ peak) and
    Z_plt against N (conditions.csv), and the same relative to the mean."""
    conds = read_table(os.path.join(adir, "conditions.csv"))
    ids = conds.s("condition")
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 7.4))
    quantities = ((0, "peak_tau", r"$\tau_{max}$", "o", "-"), (0, "end_tau", r"$\tau_{plt}$", "s", "--"),
                  (1, "peak_Z", r"$Z_{max}$", "o", "-"), (1, "end_Z", r"$Z_{plt}$", "s", "--"))
    colors = ("tab:blue", "tab:red", "tab:green", "tab:purple")
    for (key, members), color in zip(groups.items(), colors):
        rows = [ids.index(cid) for cid in members]
        n = np.array([info[cid]["n"] for cid in members], dtype=float)
        for col, q, label, mk, ls in quantities:
            std = conds[q + "_std"][rows]
            mean = conds[q + "_mean"][rows]
            lab = label + ("" if len(groups) == 1 else
                           r" ($\sigma_{yy} = $%s, $\dot\gamma = $%s)" % (fmt(key[0]), fmt(key[1])))
            axes[0, col].plot(n, std, mk + ls, color=color, mfc=color if ls == "-" else "white", label=lab)
            axes[1, col].plot(n, 100 * std / np.abs(mean), mk + ls, color=color,
                              mfc=color if ls == "-" else "white", label=lab)
    for ax in axes.flat:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"number of grains $N$")
        ax.legend(loc="upper right", fontsize=8)
    axes[0, 0].set_ylabel(r"std of $\tau$ over the seeds [%s]" % STRESS)
    axes[0, 1].set_ylabel(r"std of $Z$ over the seeds")
    axes[1, 0].set_ylabel(r"std / mean of $\tau$ [%]")
    axes[1, 1].set_ylabel(r"std / mean of $Z$ [%]")
    axes[0, 0].set_title("(a) shear stress at the peak and at the end", loc="left")
    axes[0, 1].set_title("(b) coordination number at the peak and at the end", loc="left")
    axes[1, 0].set_title("(c) relative to the mean", loc="left")
    axes[1, 1].set_title("(d) relative to the mean", loc="left")
    fig.suptitle(r"Variability over the seeds against the system size (max: at the $\tau$ peak; "
                 r"plt: at the end of the shear)", fontsize=10.5)
    fig.tight_layout()
    save(fig, outdir, "size_variability", made)


def plot_ensemble(adir):
    ens = read_json(os.path.join(adir, "ensemble.json"))
    outdir = os.path.join(adir, "figures")
    made = []
    info = cond_info(adir)
    fig_ensemble_shear(adir, info, outdir, made)
    for name, roles in figure_roles(ens, ensemble=True).items():
        RENDERERS[roles[0]["renderer"]](adir, ens, name, roles, outdir, made, info=info)
    fig_mu_of_i(adir, info, ens, outdir, made)
    groups = size_groups(info)
    if groups:  # conditions that differ in N: the size figures
        fig_size_shear(adir, info, groups, outdir, made)
        fig_size_variability(adir, info, groups, outdir, made)
    return outdir, made


# The figure functions the kinds name in their figure roles (kinds/*.cpp, FigureRole::renderer):
# fn(dir, summary_or_ensemble_json, figure_name, roles, outdir, made[, info=conditions]).
RENDERERS = {
    "moduli": fig_moduli,
    "loops": fig_loops,
    "curves": fig_curves,
    "per_strain": fig_per_strain,
    "relaxation_parameters": fig_relaxation_parameters,
    "residual_vs_damage": fig_residual_vs_damage,
    "ensemble_residual_vs_damage": fig_ensemble_residual_vs_damage,
}


def main(argv):
    args = [a for a in argv[1:] if a not in ("--quiet", "--micro")]
    quiet = "--quiet" in argv[1:]
    if len(args) != 1:
        sys.stderr.write("usage: plot.py DIR|ADIR [--quiet] [--micro]\n")
        return 2
    d = args[0]
    if "--micro" in argv[1:]:  # scripts/plot_micro.py, from DIR/analysis/micro/
        import plot_micro
        outdir, made = plot_micro.plot_micro(d, save, empty_figure)
    elif os.path.exists(os.path.join(d, "ensemble.json")):
        outdir, made = plot_ensemble(d)
    elif os.path.exists(os.path.join(d, "analysis", "summary.json")):
        outdir, made = plot_run(d)
    else:
        sys.stderr.write("grainfork plot: %s holds neither analysis/summary.json (a run: run "
                         "`grainfork analyze DIR` first) nor ensemble.json (an ensemble)\n" % d)
        return 2
    if not quiet:
        for name in made:
            print(os.path.join(outdir, name + ".png"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
