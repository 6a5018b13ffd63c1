"""Snapshot.micro(ref) equals `grainfork export --format csv | contacts` of the same snapshot,
with and without --ref, bit for bit (the exports print 17 significant digits); its grain and
contact counts are those of `info --json`; a ref of other grains raises ValueError with the
library's message."""
import csv

import numpy as np
import pytest

import grainfork
from conftest import cli, cli_error, cli_info
from test_info import write_data

# The grain columns of the csv export that are not micro() fields: the Snapshot's own arrays.
STATE_COLUMNS = {"x", "y", "radius"}


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[k] for r in rows[1:]] for k, name in enumerate(rows[0])}


def assert_bits_equal(got, text, name):
    """`got` (an array of micro()) holds exactly the numbers `text` (the export's strings)."""
    if got.dtype == np.bool_:
        np.testing.assert_array_equal(got, [v == "1" for v in text], err_msg=name)
        assert set(text) <= {"0", "1"}, name
    elif got.dtype == np.int64 or got.dtype == np.uint64:
        np.testing.assert_array_equal(got, [int(v) for v in text], err_msg=name)
    else:
        want = np.array([float(v) for v in text])  # %.17g and "nan": float() is exact
        assert got.dtype == np.float64, name
        nan = np.isnan(want)
        np.testing.assert_array_equal(np.isnan(got), nan, err_msg=name)
        np.testing.assert_array_equal(got[~nan].view(np.uint64), want[~nan].view(np.uint64),
                                      err_msg=name)  # to the bit (-0.0 too)


def export(gf, tmp_path, fmt, snap, ref=None):
    out = tmp_path / ("g." + ("txt" if fmt == "contacts" else fmt))
    cli(gf, "export", snap, *(["--ref", ref] if ref else []), "--format", fmt, "--out", out)
    return out


def read_dump_local(path):
    """The entries of a LAMMPS `dump local` file as columns of str."""
    lines = path.read_text().splitlines()
    k = next(n for n, l in enumerate(lines) if l.startswith("ITEM: ENTRIES"))
    names = lines[k].split()[2:]
    rows = [l.split() for l in lines[k + 1:]]
    assert int(lines[lines.index("ITEM: NUMBER OF ENTRIES") + 1]) == len(rows)
    return {name: [r[c] for r in rows] for c, name in enumerate(names)}


def snapshots(run_dir, manifest):
    return [(run_dir / e["file"]).resolve() for e in manifest["snapshots"]]


@pytest.mark.parametrize("with_ref", [False, True])
def test_micro_equals_the_csv_export(gf, run_dir, manifest, tmp_path, with_ref):
    files = snapshots(run_dir, manifest)
    f, ref = files[-1], files[1] if with_ref else None
    s = grainfork.Snapshot.load(f)
    m = s.micro(ref=grainfork.Snapshot.load(ref) if ref else None)
    assert set(m) == {"grains", "contacts"}
    grains = read_csv(export(gf, tmp_path, "csv", f, ref))
    contacts = read_csv(tmp_path / "g_contacts.csv")

    g = m["grains"]
    assert set(g) == set(grains) - STATE_COLUMNS
    assert {"ux", "uy", "d2min"} <= set(g) if with_ref else not {"ux", "uy", "d2min"} & set(g)
    np.testing.assert_array_equal(g["id"], s.ids)  # the snapshot's storage order
    order = np.argsort(g["id"])  # the export's: by id
    for name, values in g.items():
        assert values.shape == (s.n,), name
        assert_bits_equal(values[order], grains[name], name)
    assert_bits_equal(s.positions[order, 0], grains["x"], "x")
    assert_bits_equal(s.positions[order, 1], grains["y"], "y")
    assert_bits_equal(s.radii[order], grains["radius"], "radius")
    assert g["z"].dtype == np.int64 and g["rattler"].dtype == np.bool_
    if with_ref:
        assert np.any(g["ux"] != 0.0) and np.any(np.isfinite(g["d2min"]))

    c = m["contacts"]
    assert set(c) == set(contacts) | {"a", "b"}
    assert len(c["i"]) > 0 and np.all(c["i"] < c["j"])
    for name in contacts:
        assert_bits_equal(c[name], contacts[name], name)
    assert c["sliding"].dtype == np.bool_ and c["i"].dtype == np.uint64
    # a, b: the rows of i and j in the snapshot's arrays
    np.testing.assert_array_equal(s.ids[c["a"]], c["i"])
    np.testing.assert_array_equal(s.ids[c["b"]], c["j"])


@pytest.mark.parametrize("with_ref", [False, True])
def test_micro_equals_the_contacts_export(gf, run_dir, manifest, tmp_path, with_ref):
    files = snapshots(run_dir, manifest)
    f, ref = files[2], files[0] if with_ref else None
    c = grainfork.Snapshot.load(f).micro(ref=grainfork.Snapshot.load(ref) if ref else None)
    c = c["contacts"]
    dump = read_dump_local(export(gf, tmp_path, "contacts", f, ref))
    assert dump.pop("index") == [str(k + 1) for k in range(len(c["i"]))]
    assert set(dump) == set(c) - {"a", "b"}
    for name, text in dump.items():
        assert_bits_equal(c[name], text, name)


def test_counts_equal_info_json(gf, run_dir, manifest):
    for f in snapshots(run_dir, manifest):
        m = grainfork.Snapshot.load(f).micro()
        j = cli_info(gf, f)
        assert len(m["grains"]["id"]) == j["n"]
        assert len(m["contacts"]["i"]) == j["n_contacts"]
        assert all(len(v) == j["n"] for v in m["grains"].values())
        assert all(len(v) == j["n_contacts"] for v in m["contacts"].values())


def test_ref_of_other_grains_raises_the_library_message(gf, run_dir, manifest, tmp_path):
    f = snapshots(run_dir, manifest)[1]
    write_data(tmp_path / "g.data")
    other = (tmp_path / "other.gfsnap").resolve()
    cli(gf, "import", tmp_path / "g.data", "--out", other)
    s, o = grainfork.Snapshot.load(f), grainfork.Snapshot.load(other)
    with pytest.raises(ValueError) as e:
        s.micro(ref=o)
    msg = cli_error(gf, "export", f, "--ref", other, "--format", "csv", "--out", tmp_path / "x.csv")
    assert msg.startswith(f"--ref {other} and {f} are not states of the same run: ")
    assert str(e.value) == "ref " + msg[len("--ref "):]
    assert "16 and 64 grains" in str(e.value)  # ref first
    with pytest.raises(grainfork.Error, match=r"^ref \(memory\) and .*different grains"):
        s.micro(ref=grainfork.Simulation(o, threads=1).state())
    with pytest.raises(TypeError):
        s.micro(ref=str(other))
