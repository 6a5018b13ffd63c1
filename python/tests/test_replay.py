"""Simulation.step(n) and run_to_strain reach the states `grainfork replay` reaches, bit for bit,
for any thread count and chunking; the callback fires every K steps."""
import math
import shutil

import grainfork
from conftest import cli, cli_info


def replay_hash(gf, snap, tmp_path, *target):
    out = tmp_path / "replayed.gfsnap"
    cli(gf, "replay", snap, *target, "--out", out, "--threads", 1)
    return cli_info(gf, out)


def test_step_reaches_replay_to_step(gf, run_dir, manifest, tmp_path):
    a, b = manifest["snapshots"][1], manifest["snapshots"][2]
    s = grainfork.Snapshot.load(run_dir / a["file"])
    n = b["step"] - a["step"]
    assert n > 0
    expected = replay_hash(gf, run_dir / a["file"], tmp_path, "--to-step", b["step"])
    assert expected["state_hash"] == b["state_hash"]  # the CLI re-derives the saved snapshot
    for threads in (1, 2):
        sim = grainfork.Simulation(s, threads=threads)
        sim.step(n)
        assert sim.step_count == b["step"]
        assert sim.state_hash == b["state_hash"]
    # chunked: steps in uneven pieces, and through a callback, change no bit
    sim = grainfork.Simulation(s, threads=1)
    sim.step(3)
    sim.step(n - 3)
    assert sim.state().state_hash == b["state_hash"]


def test_prepared_state_starts_the_runs_shear(run_dir, manifest):
    # as `replay prepared.gfsnap`: the run's shear protocol begins, its strain events advance
    # the protocol state, and the snapshots of the run are reached bit for bit
    sim = grainfork.Simulation(grainfork.Run(run_dir).prepared(), threads=1)
    assert sim.protocol_driven
    for e in manifest["snapshots"][:3]:
        sim.step(e["step"] - sim.step_count)
        assert sim.state_hash == e["state_hash"], e["file"]


def test_step_outside_a_run_directory(gf, run_dir, manifest, tmp_path):
    # a copy of a snapshot outside its run: replay steps the state's own dynamics, as Python does
    src = tmp_path / "lone.gfsnap"
    shutil.copy(run_dir / manifest["snapshots"][1]["file"], src)
    s = grainfork.Snapshot.load(src)
    expected = replay_hash(gf, src, tmp_path, "--to-step", s.step + 250)
    sim = grainfork.Simulation(s)
    assert not sim.protocol_driven
    sim.step(250)
    assert sim.state_hash == expected["state_hash"]


def test_run_to_strain_equals_replay_to_strain(gf, run_dir, manifest, tmp_path):
    a = manifest["snapshots"][1]
    s = grainfork.Snapshot.load(run_dir / a["file"])
    g = 0.0031
    expected = replay_hash(gf, run_dir / a["file"], tmp_path, "--to-strain", g)
    sim = grainfork.Simulation(s, threads=1)
    sim.run_to_strain(g)
    assert sim.strain >= g
    assert sim.step_count == expected["step"]
    assert sim.state_hash == expected["state_hash"]
    # already there: nothing happens
    sim.run_to_strain(g)
    assert sim.step_count == expected["step"]


def test_callback_every_k_steps(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    seen = []
    sim = grainfork.Simulation(s, threads=1)
    sim.step(100, callback=lambda m: seen.append((m.step_count, m.observe()["P"])), every=30)
    first = s.step + (30 - s.step % 30)
    assert [k for k, _ in seen] == list(range(first, s.step + 101, 30))
    assert all(p > 0 for _, p in seen)
    plain = grainfork.Simulation(s, threads=1)
    plain.step(100)
    assert plain.state_hash == sim.state_hash
    # run_to_strain calls back too, and a callback's exception stops the stepping
    calls = []
    sim2 = grainfork.Simulation(s, threads=1)

    def stop(m):
        calls.append(m.step_count)
        if len(calls) == 2:
            raise KeyError("stop here")

    try:
        sim2.run_to_strain(0.0049, callback=stop, every=10)
        raise AssertionError("the callback's exception was not raised")
    except KeyError:
        pass
    assert len(calls) == 2 and sim2.step_count == calls[-1]


def test_observe_is_the_thermo_row(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    o = grainfork.Simulation(s).observe()
    for k in ("P", "tau", "sxx", "syy", "sxy", "Z", "phi", "ke", "I", "Z_nr", "contacts", "lx"):
        assert k in o
    assert o["step"] == s.step and o["strain"] == s.strain
    assert o["P"] == 0.5 * (o["sxx"] + o["syy"])
    assert o["I"] == abs(grainfork.Simulation(s).shear_rate) / math.sqrt(o["P"])
    assert o["I"] > 0


def test_setters_change_the_dynamics(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    sim = grainfork.Simulation(s, threads=1)
    assert sim.shear_rate == 1e-4  # the run's [shear] rate
    sim.set_shear_rate(0.0)
    g0 = sim.strain
    sim.step(50)
    assert sim.strain == g0  # the tilt is frozen
    sim.set_shear_rate(2e-4)
    sim.step(10)
    assert sim.strain > g0
    ly = sim.box["ly"]
    sim.set_sigma_yy(None)
    sim.step(10)
    assert sim.box["ly"] == ly  # L_y fixed
    sim.set_sigma_yy(2e-4, t_p=1.0, b_ref=1e-2)
    sim.step(10)
    assert sim.box["ly"] != ly
    # the state records the new drives: a snapshot of it steps on the same way
    a = grainfork.Simulation(sim.state(), threads=1)
    sim.step(20)
    a.step(20)
    assert a.state_hash == sim.state_hash


def test_step_equals_md_on_the_same_data_file(gf, run_dir, manifest, tmp_path):
    # the state as a LAMMPS data file; `import` makes the snapshot md's run starts from
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][-1]["file"])
    data = tmp_path / "s.data"
    s.write_lammps_data(data)
    cli(gf, "import", data, "--out", tmp_path / "i.gfsnap")
    r = cli(gf, "md", "--data", data, "--steps", 300, "--every", 100, "--shear-rate", 1e-4,
            "--sigma-yy", 1e-4, "--t-p", 2, "--b-ref", 1e-2, "--hash", "--threads", 1)
    md_hash = r.stdout.split("state_hash ")[1].split()[0]
    sim = grainfork.Simulation(grainfork.Snapshot.load(tmp_path / "i.gfsnap"), threads=2)
    sim.set_shear_rate(1e-4)
    sim.set_sigma_yy(1e-4, t_p=2.0, b_ref=1e-2)
    sim.step(300)
    assert sim.state_hash == md_hash
