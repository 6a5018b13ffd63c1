"""Snapshot arrays and scalars equal `grainfork info --json` and the CLI's exports (md --dump,
replay --dump extended-XYZ frames)."""
import numpy as np

import grainfork
from conftest import cli, cli_info

# 16 grains of two sizes on a jittered 4 x 4 lattice, with velocities and spins: a LAMMPS data
# file (atom_style sphere: id type diameter density x y z), as `grainfork import` reads it.
def write_data(path):
    rng = np.random.default_rng(5)
    lines = ["LAMMPS data file for the python tests", "", "16 atoms", "2 atom types", "",
             "0 5.2 xlo xhi", "0 5.2 ylo yhi", "-0.5 0.5 zlo zhi", "0.3 0 0 xy xz yz", "",
             "Atoms # sphere", ""]
    for k in range(16):
        d = 1.0 if k % 2 else 1.4
        x = 0.65 + 1.3 * (k % 4) + rng.uniform(-0.05, 0.05)
        y = 0.65 + 1.3 * (k // 4) + rng.uniform(-0.05, 0.05)
        lines.append(f"{k + 1} {1 + k % 2} {d} 1.0 {x!r} {y!r} 0")
    lines += ["", "Velocities", ""]
    for k in range(16):
        vx, vy, w = rng.normal(0, 1e-3, 3)
        lines.append(f"{k + 1} {vx!r} {vy!r} 0 0 0 {w!r}")
    path.write_text("\n".join(lines) + "\n")


def test_info_equals_cli_info_json(gf, run_dir, manifest):
    for e in manifest["snapshots"]:
        f = (run_dir / e["file"]).resolve()
        s = grainfork.Snapshot.load(f)
        j = cli_info(gf, f)
        assert s.info() == j
        assert s.state_hash == j["state_hash"]
        assert (s.step, s.time, s.strain, s.n) == (j["step"], j["time"], j["strain"], j["n"])
        assert {k: s.box[k] for k in ("lx", "ly", "xy")} == j["box"]
        assert s.box["origin"] == (0.0, 0.0)
        assert s.provenance == j["provenance"]
        assert s.schema_version == j["schema_version"]
        assert len(s.contacts["i"]) == j["n_contacts"]


def test_arrays_equal_md_dump(gf, tmp_path):
    data = tmp_path / "g.data"
    write_data(data)
    snap = tmp_path / "g.gfsnap"
    cli(gf, "import", data, "--out", snap)
    # md's run-start evaluation on the same data gives the forces the imported snapshot holds
    cli(gf, "md", "--data", data, "--steps", 0, "--dump", tmp_path / "d.txt", "--threads", 1)
    dump = np.loadtxt(tmp_path / "d.txt", comments="#")  # id x y vx vy omega fx fy torque
    s = grainfork.Snapshot.load(snap)
    order = np.argsort(s.ids)
    assert s.ids.dtype == np.uint64
    np.testing.assert_array_equal(s.ids[order], dump[:, 0].astype(np.uint64))
    np.testing.assert_array_equal(s.positions[order], dump[:, 1:3])
    np.testing.assert_array_equal(s.velocities[order], dump[:, 3:5])
    np.testing.assert_array_equal(s.spins[order], dump[:, 5])
    np.testing.assert_array_equal(s.forces[order], dump[:, 6:8])
    np.testing.assert_array_equal(s.torques[order], dump[:, 8])
    # radii and masses as the data file defines them: d/2 and (4/3)π r³ ρ (LAMMPS's convention)
    r = np.where(s.ids % 2 == 0, 0.5, 0.7)
    np.testing.assert_array_equal(s.radii, r)
    np.testing.assert_allclose(s.masses, 4.0 / 3.0 * np.pi * r**3, rtol=1e-14)
    assert s.box == {"lx": 5.2, "ly": 5.2, "xy": 0.3, "origin": (0.0, 0.0)}


def test_contacts_of_a_sheared_state(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][-1]["file"])
    c = s.contacts
    n = len(c["i"])
    assert n > 0 and c["spring"].shape == (n, 2)
    assert np.all(c["i"] < c["j"])  # keyed (lo, hi) by id, sorted
    keys = list(zip(c["i"].tolist(), c["j"].tolist()))
    assert keys == sorted(keys)
    assert set(c["i"]).issubset(set(s.ids)) and set(c["j"]).issubset(set(s.ids))
    assert np.any(c["spring"] != 0.0)  # friction: tangential springs are loaded


def read_xyz_frames(path):
    lines = path.read_text().splitlines()
    frames, k = [], 0
    while k < len(lines):
        n = int(lines[k])
        rows = np.array([[float(v) for v in l.split()] for l in lines[k + 2:k + 2 + n]])
        frames.append((lines[k + 1], rows))
        k += n + 2
    return frames


def test_state_arrays_equal_replay_xyz_frames(gf, run_dir, manifest, tmp_path):
    f = run_dir / manifest["snapshots"][1]["file"]
    s = grainfork.Snapshot.load(f)
    cli(gf, "replay", f, "--to-step", s.step + 3, "--out", tmp_path / "r.gfsnap", "--dump-every", 1,
        "--dump", tmp_path / "r.xyz", "--threads", 1)
    frames = read_xyz_frames(tmp_path / "r.xyz")
    assert len(frames) == 3
    sim = grainfork.Simulation(s, threads=1)
    for header, rows in frames:
        sim.step(1)
        st = sim.state()
        assert f"Step={st.step} " in header
        # id radius x y z vx vy vz omega: ids, positions with 17 digits, the rest with 9
        np.testing.assert_array_equal(rows[:, 0].astype(np.uint64), st.ids)
        np.testing.assert_array_equal(rows[:, 2:4], st.positions)
        np.testing.assert_allclose(rows[:, 5:7], st.velocities, rtol=1e-8, atol=1e-300)
        np.testing.assert_allclose(rows[:, 8], st.spins, rtol=1e-8, atol=1e-300)
