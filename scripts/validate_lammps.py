#!/usr/bin/env python3
"""grainfork against LAMMPS gran/hertz/history on one packing (docs/validation.md).

One dense, pre-sheared packing is prepared with the LAMMPS decks of bench/lammps (short
stages), written once through grainfork as a LAMMPS data file (origin at 0, 17 digits), and
fed to both codes. Checks, each against a stated tolerance:

  step0    forces and torques of the run-start evaluation, and the stress tensor
  plain    1000 steps at fixed box: positions, velocities, spins, forces, stress every 100 steps
  shear    simple shear at fixed L_y (LAMMPS `fix deform xy erate R remap x`, grainfork
           `md --shear-rate R`), the same quantities
  consistent  (measured, not checked) the "consistent" kinematics on the shear case: how far it
           moves from LAMMPS

Usage: validate_lammps.py --grainfork BUILD/cli/grainfork [--lmp LMP] [--n 1000] [--work DIR]
                          [--json FILE] [--keep]
Exit: 0 all checks pass, 1 a check failed, 2 a run failed, 77 LAMMPS is not installed (skip).
Standard library only.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DECKS = os.path.join(REPO, "bench", "lammps")
VALIDATE_DECK = os.path.join(REPO, "tests", "lammps", "in.validate")
SKIP = 77

# Tolerances, each with the value measured on this machine (N = 1000, GCC 12 -O3
# -ffp-contract=off, LAMMPS 29Sep2021) in brackets; docs/validation.md explains them.
# Step 0: both codes evaluate the same formula on the same doubles. Grains away from the cell
# edges agree to round-off [4.7e-16]; about half of them are bitwise equal. Contacts across
# the periodic boundary differ by the image arithmetic (LAMMPS: ghost x_j + L_x, rounded;
# grainfork: minimum image of x_i - x_j), ~ulp(L) = 4e-15 in the branch vector, which with
# overlaps of ~1e-3 d̄ is ~1e-12 of the force [2.2e-12].
TOL_FORCE0_INTERIOR = 1e-14  # max |ΔF| / max |F| over grains >= 1.5 d̄ from the cell edges
TOL_FORCE0 = 1e-11           # the same over all grains (and for torques)
TOL_STRESS0 = 1e-13          # max |Δσ_αβ| / P [1.1e-14]
# After n steps, round-off differences (LAMMPS also re-wraps every grain through fractional
# coordinates at each neighbor build and each fix deform step, ~1 ulp) are amplified by the
# dynamics; forces see position differences divided by the overlap, hence their larger share.
# Plain dynamics, 1000 steps:
TOL_PLAIN = {"pos": 1e-12,   # max |Δx| in d̄, minimum image [1.4e-14]
             "vel": 1e-10,   # max |Δv| / max |v| (and spins) [8.8e-13]
             "force": 1e-9,  # max |ΔF| / max |F| (and torques) [2.8e-11]
             "stress": 1e-11}  # max |Δσ_αβ| / P over the samples (every 100 steps) [8.7e-14]
# Simple shear at γ̇ = 1e-3 (I ≈ 0.1: fast, so that 2000 steps reach γ = 2.8e-3 and grains move
# affinely by up to 0.09 d̄; many contacts slide), 2000 steps:
TOL_SHEAR = {"pos": 1e-10, "vel": 1e-9, "force": 1e-7, "stress": 1e-10}
#            [2.7e-12, 3.5e-11, 3.4e-9, 5.9e-12]
PLAIN_STEPS = 1000
SHEAR_STEPS = 2000
SHEAR_RATE = 1e-3
EVERY = 100


def run(cmd, cwd, what):
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        sys.stderr.write("validate_lammps: %s failed (exit %d): %s\n%s\n"
                         % (what, p.returncode, " ".join(cmd), p.stdout[-3000:]))
        sys.exit(2)
    return p.stdout


def lammps(lmp, deck, variables, cwd, log):
    cmd = [lmp, "-in", deck, "-log", log, "-screen", "none"]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       env=env)
    if p.returncode != 0:
        tail = open(os.path.join(cwd, log)).read()[-3000:] if os.path.exists(os.path.join(cwd, log)) else ""
        sys.stderr.write("validate_lammps: LAMMPS %s failed (exit %d)\n%s\n%s\n"
                         % (deck, p.returncode, p.stdout[-2000:], tail))
        sys.exit(2)


def read_lammps_dump(path):
    """id -> (x, y, vx, vy, omega, fx, fy, torque) from a sorted custom dump."""
    lines = open(path).read().splitlines()
    k = next(i for i, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    out = {}
    for l in lines[k + 1:]:
        w = l.split()
        if w:
            out[int(w[0])] = tuple(float(v) for v in w[1:9])
    return out


def read_gf_dump(path):
    out = {}
    for l in open(path):
        if l.startswith("#"):
            continue
        w = l.split()
        if w:
            out[int(w[0])] = tuple(float(v) for v in w[1:9])
    return out


def read_lammps_thermo(log):
    """step -> (sxx, syy, sxy, ke, lx, ly, xy) from a log written by tests/lammps/in.validate."""
    out = {}
    lines = open(log).read().splitlines()
    on = False
    for l in lines:
        w = l.split()
        if w[:2] == ["Step", "Pxx"]:
            on = True
            continue
        if on:
            if not w or not w[0].isdigit():
                on = False
                continue
            out[int(w[0])] = tuple(float(v) for v in w[1:8])
    return out


def read_gf_thermo(csv):
    out = {}
    lines = open(csv).read().splitlines()
    head = lines[0].split(",")
    col = {c: i for i, c in enumerate(head)}
    for l in lines[1:]:
        w = l.split(",")
        g = lambda c: float(w[col[c]])
        out[int(w[0])] = (g("sxx"), g("syy"), g("sxy"), g("ke"), g("lx"), g("ly"), g("xy"))
    return out


def with_positions(src, dst, pos):
    """Copies data file `src` to `dst` with the Atoms positions replaced by pos[id] = (x, y)."""
    out, section, moved = [], None, 0
    for l in open(src).read().splitlines():
        w = l.split()
        if w and w[0] in ("Atoms", "Velocities"):
            section = w[0]
        elif section == "Atoms" and len(w) >= 7:
            x, y = pos[int(w[0])]
            moved = max(moved, abs(x - float(w[4])), abs(y - float(w[5])))
            w[4], w[5] = repr(x), repr(y)
            l = " ".join(w)
        out.append(l)
    open(dst, "w").write("\n".join(out) + "\n")
    return moved


def min_image(dx, dy, lx, ly, xy):
    n = round(dy / ly)
    dy -= n * ly
    dx -= n * xy
    dx -= round(dx / lx) * lx
    return dx, dy


def compare_particles(a, b, box, margin=1.5):
    """Deviations between two per-particle tables (a, b: id -> 8-tuple); also the force and
    torque deviations over grains at least `margin` from the cell edges (no periodic image in
    their contacts)."""
    if set(a) != set(b):
        raise SystemExit("validate_lammps: the two dumps hold different particle ids")
    lx, ly, xy = box
    dpos = dv = dw = df = dt = 0.0
    vmax = wmax = fmax = tmax = 0.0
    dfi = dti = 0.0
    for i, u in a.items():
        w = b[i]
        sy = w[1] / ly
        sx = w[0] - xy * sy
        if margin < w[1] < ly - margin and margin < sx < lx - margin:
            dfi = max(dfi, math.hypot(u[5] - w[5], u[6] - w[6]))
            dti = max(dti, abs(u[7] - w[7]))
        dx, dy = min_image(u[0] - w[0], u[1] - w[1], lx, ly, xy)
        dpos = max(dpos, math.hypot(dx, dy))
        dv = max(dv, math.hypot(u[2] - w[2], u[3] - w[3]))
        dw = max(dw, abs(u[4] - w[4]))
        df = max(df, math.hypot(u[5] - w[5], u[6] - w[6]))
        dt = max(dt, abs(u[7] - w[7]))
        vmax = max(vmax, math.hypot(w[2], w[3]))
        wmax = max(wmax, abs(w[4]))
        fmax = max(fmax, math.hypot(w[5], w[6]))
        tmax = max(tmax, abs(w[7]))
    rel = lambda d, m: d / m if m > 0 else d
    return {"pos": dpos, "vel": rel(dv, vmax), "spin": rel(dw, wmax), "force": rel(df, fmax),
            "torque": rel(dt, tmax), "force_interior": rel(dfi, fmax),
            "torque_interior": rel(dti, tmax), "max_force": fmax, "max_speed": vmax}


def compare_stress(a, b):
    """max over common steps of max |Δσ_αβ| / P (P from LAMMPS)."""
    steps = sorted(set(a) & set(b))
    worst = 0.0
    for s in steps:
        p = 0.5 * (b[s][0] + b[s][1])
        worst = max(worst, max(abs(a[s][k] - b[s][k]) for k in range(3)) / abs(p))
    return worst, len(steps)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grainfork", required=True, help="the grainfork binary")
    ap.add_argument("--lmp", default=os.environ.get("GRAINFORK_LMP", "lmp"),
                    help="the LAMMPS binary (default: $GRAINFORK_LMP, else lmp on PATH)")
    ap.add_argument("--n", type=int, default=1000, help="number of grains (default 1000)")
    ap.add_argument("--work", help="work directory (default: a temporary one, removed at the end)")
    ap.add_argument("--json", help="write the measured deviations to this file")
    ap.add_argument("--shear-rate", type=float, default=SHEAR_RATE,
                    help="shear rate of the shear case (default %g; the tolerances are for it)" % SHEAR_RATE)
    ap.add_argument("--shear-steps", type=int, default=SHEAR_STEPS,
                    help="steps of the shear case (default %d)" % SHEAR_STEPS)
    ap.add_argument("--keep", action="store_true", help="keep the temporary work directory")
    a = ap.parse_args()

    lmp = shutil.which(a.lmp)
    if lmp is None:
        print("SKIP: LAMMPS binary '%s' not found (Debian: apt-get install lammps); "
              "the grainfork/LAMMPS validation did not run" % a.lmp)
        return SKIP
    gf = os.path.abspath(a.grainfork)
    work = a.work or tempfile.mkdtemp(prefix="gf-validate-")
    os.makedirs(work, exist_ok=True)
    try:
        return validate(lmp, gf, a.n, work, a.json, a.shear_rate, a.shear_steps)
    finally:
        if not a.work and not a.keep:
            shutil.rmtree(work, ignore_errors=True)
        elif a.keep:
            print("work directory kept: " + work)


def validate(lmp, gf, n, work, json_path, shear_rate, shear_steps):
    for f in ("in.prep", "in.preshear", "shear_fixes.inc"):
        shutil.copy(os.path.join(DECKS, f), work)
    shutil.copy(VALIDATE_DECK, work)
    # A short version of the reference preparation: dense, frictionless-compressed, then
    # pre-sheared with friction so that grains move and contacts slide.
    lammps(lmp, "in.prep", {"N": n, "ncomp": 5000, "nbaro": 5000, "nquench": 3000}, work, "prep.log")
    lammps(lmp, "in.preshear", {"N": n, "nsteps": 2500}, work, "preshear.log")
    # Through grainfork once: origin at (0, 0) and 17 digits, so both codes read the same doubles.
    run([gf, "md", "--data", "sheared_%d.data" % n, "--steps", "0", "--threads", "1",
         "--write-data", "start.data"], work, "grainfork md (normalise the packing)")

    results = {"n": n, "dt": 1.4e-3, "shear_rate": shear_rate, "shear_steps": shear_steps,
               "cases": {}}
    failures = []

    def check(case, name, value, tol):
        ok = value <= tol
        print("  %-8s %-22s %10.3e  (tolerance %.0e) %s" % (case, name, value, tol, "ok" if ok else "FAIL"))
        if not ok:
            failures.append("%s %s = %.3e > %.0e" % (case, name, value, tol))

    def case(tag, steps, erate, kinematics="lammps"):
        lammps(lmp, "in.validate", {"data": "start.data", "nsteps": steps, "erate": erate,
                                    "every": EVERY, "dump": "lmp_%s.dump" % tag},
               work, "lmp_%s.log" % tag)
        data = "start.data"
        if steps == 0:
            # In a triclinic cell LAMMPS wraps atoms through fractional coordinates at setup
            # (x -> lamda -> x), which moves positions by an ulp (~4e-15 in a 32 d̄ cell; not
            # idempotent, so no file is a fixed point). With overlaps of ~1e-3 d̄ that alone
            # changes forces by ~1e-11 relative; grainfork is given the positions LAMMPS
            # computed its forces with.
            L = read_lammps_dump(os.path.join(work, "lmp_%s.dump" % tag))
            data = "step0.data"
            results["lammps_setup_moves_positions_by"] = with_positions(
                os.path.join(work, "start.data"), os.path.join(work, data),
                {i: (v[0], v[1]) for i, v in L.items()})
        cmd = [gf, "md", "--data", data, "--steps", str(steps), "--dt", "1.4e-3",
               "--threads", "1", "--kinematics", kinematics, "--every", str(EVERY),
               "--thermo", "gf_%s.csv" % tag, "--dump", "gf_%s.dump" % tag]
        if erate:
            cmd += ["--shear-rate", repr(erate)]
        run(cmd, work, "grainfork md (%s)" % tag)
        L = read_lammps_dump(os.path.join(work, "lmp_%s.dump" % tag))
        G = read_gf_dump(os.path.join(work, "gf_%s.dump" % tag))
        lt = read_lammps_thermo(os.path.join(work, "lmp_%s.log" % tag))
        gt = read_gf_thermo(os.path.join(work, "gf_%s.csv" % tag))
        last = lt[max(lt)]
        d = compare_particles(G, L, (last[4], last[5], last[6]))
        d["stress"], d["stress_samples"] = compare_stress(gt, lt)
        d["strain"] = last[6] / last[5] - lt[0][6] / lt[0][5]
        d["tau_lammps"] = -last[2]
        d["tau_grainfork"] = -gt[max(gt)][2]
        d["pressure"] = 0.5 * (last[0] + last[1])
        d["pressure_grainfork"] = 0.5 * (gt[max(gt)][0] + gt[max(gt)][1])
        # τ/P and P at every sample, both codes (docs/validation.md quotes them)
        d["series"] = [{"step": s, "tau_over_p_lammps": -lt[s][2] / (0.5 * (lt[s][0] + lt[s][1])),
                        "tau_over_p_grainfork": -gt[s][2] / (0.5 * (gt[s][0] + gt[s][1])),
                        "p_lammps": 0.5 * (lt[s][0] + lt[s][1]),
                        "p_grainfork": 0.5 * (gt[s][0] + gt[s][1])} for s in sorted(set(lt) & set(gt))]
        results["cases"][tag] = d
        return d

    print("grainfork vs LAMMPS gran/hertz/history, N = %d, dt = 1.4e-3 (work: %s)" % (n, work))
    d = case("step0", 0, 0)
    check("step0", "force, interior", d["force_interior"], TOL_FORCE0_INTERIOR)
    check("step0", "torque, interior", d["torque_interior"], TOL_FORCE0_INTERIOR)
    check("step0", "force (rel. max)", d["force"], TOL_FORCE0)
    check("step0", "torque (rel. max)", d["torque"], TOL_FORCE0)
    check("step0", "stress (rel. P)", d["stress"], TOL_STRESS0)
    print("  step0    P = %.6g, max |F| = %.3g; LAMMPS's setup moved positions by up to %.2g d"
          % (d["pressure"], d["max_force"], results["lammps_setup_moves_positions_by"]))
    for tag, steps, erate, tol in (("plain", PLAIN_STEPS, 0, TOL_PLAIN),
                                   ("shear", shear_steps, shear_rate, TOL_SHEAR)):
        d = case(tag, steps, erate)
        check(tag, "position [d]", d["pos"], tol["pos"])
        check(tag, "velocity (rel. max)", d["vel"], tol["vel"])
        check(tag, "spin (rel. max)", d["spin"], tol["vel"])
        check(tag, "force (rel. max)", d["force"], tol["force"])
        check(tag, "torque (rel. max)", d["torque"], tol["force"])
        check(tag, "stress (rel. P)", d["stress"], tol["stress"])
        print("  %-8s %d steps, strain %.3g, tau/P = %.6g (LAMMPS) %.6g (grainfork)"
              % (tag, steps, d["strain"], d["tau_lammps"] / d["pressure"],
                 d["tau_grainfork"] / d["pressure_grainfork"]))
    d = case("consistent", shear_steps, shear_rate, "consistent")
    print("  consistent kinematics vs LAMMPS on the shear case (measured, not a check):")
    print("           position %.3e d, velocity %.3e, spin %.3e, force %.3e (rel. max), stress %.3e P"
          % (d["pos"], d["vel"], d["spin"], d["force"], d["stress"]))
    print("           at the end: tau/P = %.4g, P = %.4g (consistent) vs tau/P = %.4g, P = %.4g (LAMMPS)"
          % (d["tau_grainfork"] / d["pressure_grainfork"], d["pressure_grainfork"],
             d["tau_lammps"] / d["pressure"], d["pressure"]))
    if json_path:
        with open(json_path, "w") as f:
            json.dump(results, f, indent=2)
    if failures:
        print("FAILED: " + "; ".join(failures))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
