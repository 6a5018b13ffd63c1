#!/usr/bin/env bash
# grainfork export: the VTU read back by an independent reader (meshio, Debian's
# python3-meshio) has N points, one line cell per contact and the fields of the CSV export;
# the extended XYZ parses back (frame, Lattice, columns) and agrees with the CSV; the dump-local
# contacts agree with the CSV; a --ref of another run, an unknown format and an unknown field
# exit 2 naming them; a relaxation's frames are snapshots (info, replay) and the relaxation
# maps are drawn from them, or not drawn (saying why) without them. Usage: export.sh
# GRAINFORK_BINARY
set -euo pipefail
gf="$1"
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/common.sh"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
# one relaxation (from the last snapshot, 20 τ = 5.3 t_N) with frames at small times
{ small_run_config | sed -e '/^\[branches\]/,/^jobs/d'
  printf '[branches]\nkinds = ["relaxation"]\nrelaxation_time = 20.0\nrelaxation_samples = 10\n'
  printf 'frames = [0.5, 1.5, 5.0]\n[branches.at]\nrelaxation = [0.04]\n'; } > run.toml
"$gf" prepare run.toml --out run --quiet > /dev/null
"$gf" shear run --quiet > /dev/null
"$gf" branch run --quiet > /dev/null
snap="$(ls run/snapshots/*.gfsnap | tail -1)"
ref="$(ls run/snapshots/*.gfsnap | sed -n 3p)"
for f in vtu csv xyz contacts; do
  "$gf" export "$snap" --ref "$ref" --format "$f" --out "frame.$f" > /dev/null
done
test -s frame_cell.vtu && test -s frame_contacts.csv
/usr/bin/python3 - <<'PY'
import csv, math
import meshio
import numpy as np

grains = list(csv.DictReader(open("frame.csv")))
contacts = list(csv.DictReader(open("frame_contacts.csv")))
n, c = len(grains), len(contacts)
assert n == 64 and c > n, (n, c)
m = meshio.read("frame.vtu")
assert len(m.points) == n, len(m.points)
lines = [b for b in m.cells if b.type == "line"]
assert len(lines) == 1 and len(lines[0].data) == c, [(b.type, len(b.data)) for b in m.cells]
for k, g in enumerate(grains):            # points in id order, as the CSV rows
    assert m.point_data["id"][k] == int(g["id"])
    assert m.points[k][0] == float(g["x"]) and m.points[k][1] == float(g["y"])
    for name, v in g.items():
        if name in ("x", "y"):
            continue
        got = m.point_data[name][k]
        assert (math.isnan(got) and v == "nan") or got == float(v), (name, k, got, v)
ids = m.point_data["id"]
for k, row in enumerate(contacts):
    a, b = lines[0].data[k]
    assert (ids[a], ids[b]) == (int(row["i"]), int(row["j"])), (k, row)
    for name, v in row.items():
        assert m.cell_data[name][0][k] == float(v), (name, k)
assert set(["ux", "uy", "d2min", "z", "rattler", "stress_xy"]) <= set(m.point_data)
assert set(["fn", "ft", "sliding", "periodic"]) <= set(m.cell_data)
cell = meshio.read("frame_cell.vtu")
assert len(cell.points) == 4

# extended XYZ: one frame, the Lattice with the tilt, the columns of the Properties key
lines_ = open("frame.xyz").read().splitlines()
assert int(lines_[0]) == n and len(lines_) == n + 2
head = lines_[1]
lat = [float(x) for x in head.split('Lattice="')[1].split('"')[0].split()]
assert lat[1] == 0 and lat[4] != 0 and lat[8] == 1, lat
props = head.split("Properties=")[1].split()[0].split(":")
cols = []
for k in range(0, len(props), 3):
    cols += [props[k]] * int(props[k + 2]) if int(props[k + 2]) == 1 else \
        [props[k] + "_" + "xyzw"[d] for d in range(int(props[k + 2]))]
assert cols[:3] == ["id", "radius", "pos_x"], cols
for k, line in enumerate(lines_[2:]):
    row = dict(zip(cols, line.split()))
    g = grains[k]
    assert row["id"] == g["id"] and float(row["pos_x"]) == float(g["x"])
    assert float(row["velo_x"]) == float(g["vx"]) and float(row["displacement_y"]) == float(g["uy"])
    assert row["z"] == g["z"] and float(row["stress_xy"]) == float(g["stress_xy"])
    # OVITO's Orientation: the quaternion of a rotation by the CSV's theta about z
    th = float(g["theta"])
    assert row["Orientation_x"] == "0" and row["Orientation_y"] == "0", row
    assert abs(float(row["Orientation_z"]) - math.sin(th / 2)) <= 1e-15, (row, th)
    assert abs(float(row["Orientation_w"]) - math.cos(th / 2)) <= 1e-15, (row, th)
assert any(float(g["theta"]) != 0 for g in grains), "no grain has rotated"

# dump local: the contacts' entries, in the CSV's order
d = open("frame.contacts").read().splitlines()
assert d[0] == "ITEM: TIMESTEP" and int(d[3]) == c and d[4].startswith("ITEM: BOX BOUNDS xy")
names = d[8].split()[2:]
assert names[:3] == ["index", "i", "j"], names
for k, line in enumerate(d[9:]):
    row = dict(zip(names, line.split()))
    assert row["i"] == contacts[k]["i"] and float(row["fn"]) == float(contacts[k]["fn"])
print("export ok:", n, "grains,", c, "contacts")
PY
# replay --dump-format: the start and every K-th step as a sequence
step0="$(/usr/bin/python3 -c 'import json,sys; m=json.load(open("run/manifest.json")); print([s["step"] for s in m["snapshots"] if s["file"]==sys.argv[1]][0])' "${ref#run/}")"
"$gf" replay "$ref" --to-step $((step0 + 300)) --out end.gfsnap --dump-every 100 \
  --dump seq.pvd --dump-format vtu > /dev/null
"$gf" replay "$ref" --to-step $((step0 + 300)) --out end2.gfsnap --dump-every 100 \
  --dump seq.xyz --dump-format xyz > /dev/null
/usr/bin/python3 - "$step0" <<'PY'
import sys, xml.etree.ElementTree as ET
import meshio
step0 = int(sys.argv[1])
sets = ET.parse("seq.pvd").getroot().find("Collection").findall("DataSet")
files = [d.get("file") for d in sets]
steps = [step0] + [k for k in range(step0 + 1, step0 + 301) if k % 100 == 0]  # multiples of K
want = ["seq_%d%s" % (k, suf) for k in steps for suf in (".vtu", "_cell.vtu")]
assert files == want, files
times = [float(d.get("timestep")) for d in sets[::2]]
assert times == sorted(times) and len(set(times)) == len(steps), times
first = meshio.read("seq_%d.vtu" % step0)
assert abs(first.point_data["ux"]).max() == 0 and abs(first.point_data["uy"]).max() == 0
last = meshio.read("seq_%d.vtu" % steps[-1])
assert abs(last.point_data["ux"]).max() > 0
lines = open("seq.xyz").read().splitlines()
n = int(lines[0])
assert len(lines) == len(steps) * (n + 2), len(lines)
print("replay --dump-format ok")
PY
# bad input: another run as --ref names both files; unknown format and field name the allowed
sed -e 's/^n = 64/n = 70/' run.toml > other.toml
"$gf" prepare other.toml --out other --quiet > /dev/null
set +e
"$gf" export "$snap" --ref other/prepared.gfsnap --format csv --out bad.csv 2> err.txt
rc=$?
set -e
test "$rc" = 2 && grep -q "other/prepared.gfsnap" err.txt && grep -q "$snap" err.txt || {
  cat err.txt; echo "--ref of another run: rc $rc"; exit 1; }
test ! -e bad.csv
set +e
"$gf" export "$snap" --format vtk --out bad.vtk 2> err.txt; rc=$?
set -e
test "$rc" = 2 && grep -q 'vtk' err.txt && grep -q 'vtu, xyz, contacts, csv' err.txt || {
  cat err.txt; exit 1; }
set +e
"$gf" export "$snap" --format csv --fields fn,force --out bad.csv 2> err.txt; rc=$?
set -e
test "$rc" = 2 && grep -q '"force"' err.txt && grep -q 'sliding' err.txt || { cat err.txt; exit 1; }
set +e
"$gf" export "$snap" --format csv --fields d2min --out bad.csv 2> err.txt; rc=$?
set -e
test "$rc" = 2 && grep -q 'needs a reference' err.txt || { cat err.txt; exit 1; }
# the relaxation's frames: snapshots like any other (info checks the stored hash; replaying the
# first to the second's step gives the second's state)
job=run/branches/03_gamma_4.0000e-02/relaxation
"$gf" info "$job/frames/t_0.gfsnap" --json > t0.json
"$gf" info "$job/frames/t_1.gfsnap" --json > t1.json
step1="$(/usr/bin/python3 -c 'import json; print(json.load(open("t1.json"))["step"])')"
"$gf" replay "$job/frames/t_0.gfsnap" --to-step "$step1" --out t1_again.gfsnap > /dev/null
"$gf" info t1_again.gfsnap --json > t1_again.json
/usr/bin/python3 - "$job" <<'PY'
import json, sys
r = json.load(open(sys.argv[1] + "/result.json"))
f = r["frames"]
assert [x["file"] for x in f] == ["frames/t_%d.gfsnap" % k for k in range(3)], f
assert r["frames_skipped"] == [], r["frames_skipped"]
assert json.load(open("t0.json"))["state_hash"] == f[0]["state_hash"]
assert json.load(open("t1.json"))["state_hash"] == f[1]["state_hash"]
assert json.load(open("t1_again.json"))["state_hash"] == f[1]["state_hash"]
print("frames ok:", [x["step"] for x in f])
PY
# grainfork plot DIR --micro: the real figure script; each figure exists and is not blank
unset GRAINFORK_PLOT_SCRIPT
"$gf" plot run --micro > plotted.txt 2> plot.log
test -s run/analysis/micro/frames.csv
grep -q "relaxation frames: 3 of 03_gamma_4.0000e-02" plot.log || { cat plot.log; exit 1; }
/usr/bin/python3 - <<'PY'
import csv, math
import matplotlib.image as mpimg
import numpy as np
rows = list(csv.DictReader(open("run/analysis/micro/relaxation/frames.csv")))
assert [float(r["t_asked_tN"]) for r in rows] == [0.5, 1.5, 5.0], rows
for r in rows:  # the cumulative non-affine displacement from the start, tabulated per frame
    g = list(csv.DictReader(open("run/analysis/micro/relaxation/%s.csv" % r["file"])))
    assert len(g) == 64 and {"ux", "uy", "d2min", "z"} <= set(g[0])
    u = max(math.hypot(float(x["ux"]), float(x["uy"])) for x in g)
    assert abs(u - float(r["u_max"])) <= 1e-12 * u and u > 0, (u, r["u_max"])
    assert int(r["contacts"]) == len(open("run/analysis/micro/relaxation/%s_contacts.csv"
                                          % r["file"]).readlines()) - 1
names = ["micro_force_chains", "micro_coordination", "micro_force_distribution",
         "micro_sliding_fraction", "micro_relaxation_force_chains", "micro_relaxation_nonaffine"]
listed = open("plotted.txt").read()
for n in names:
    f = "run/analysis/figures/%s.png" % n
    assert f in listed, (f, listed)
    img = mpimg.imread(f)
    rgb = img[..., :3].reshape(-1, 3)
    # not blank: more than a handful of colours, and a sizeable part not white
    assert len(np.unique(np.round(rgb * 255), axis=0)) > 20, n
    assert (rgb.min(axis=1) < 0.9).mean() > 0.01, n
print("plot --micro ok")
PY
# a run without relaxation frames: the relaxation maps are not drawn (the old ones removed), and
# the log says why
cp -r run nofr
rm -rf nofr/branches
"$gf" plot nofr --micro > /dev/null 2> nofr.log
grep -q "relaxation frames: none" nofr.log && grep -q "micro_relaxation_nonaffine not drawn" nofr.log || {
  cat nofr.log; exit 1; }
test -e nofr/analysis/figures/micro_force_chains.png
test ! -e nofr/analysis/figures/micro_relaxation_force_chains.png
test ! -e nofr/analysis/figures/micro_relaxation_nonaffine.pdf
test ! -e nofr/analysis/micro/relaxation
echo "export.sh: all checks passed"
