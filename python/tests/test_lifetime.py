"""Arrays stay valid after their Snapshot (or Simulation) object is gone; views are read only,
copies independent."""
import gc
import sys

import numpy as np
import pytest

import grainfork


def test_views_outlive_their_snapshot(run_dir, manifest):
    f = run_dir / manifest["snapshots"][1]["file"]
    s = grainfork.Snapshot.load(f)
    want = {k: np.array(getattr(s, k)) for k in ("ids", "radii", "masses", "spins", "torques")}
    views = {k: getattr(s, k) for k in want}
    assert views["radii"].base is not None  # a view of the snapshot's own storage, no copy
    refs = sys.getrefcount(s)
    del s
    gc.collect()
    # other allocations must not reuse the snapshot's memory while the views live
    junk = [grainfork.Snapshot.load(f) for _ in range(3)]
    junk += [np.full(len(want["radii"]), -7.0) for _ in range(50)]
    for k, v in views.items():
        np.testing.assert_array_equal(v, want[k])
    assert refs >= 2


def test_views_are_read_only_and_copies_are_not(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    with pytest.raises(ValueError):
        s.radii[0] = 1.0
    p = s.positions
    p[0, 0] = 123.0  # a copy: the snapshot is unchanged
    assert s.positions[0, 0] != 123.0
    h = s.state_hash
    assert grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"]).state_hash == h


def test_state_arrays_outlive_the_simulation(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    sim = grainfork.Simulation(s, threads=1)
    sim.step(5)
    r = sim.state().radii
    spins = sim.state().spins
    want = np.array(spins)
    del sim, s
    gc.collect()
    np.testing.assert_array_equal(spins, want)
    assert len(r) == 64
