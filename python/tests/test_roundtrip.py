"""Load/save round trip is bitwise: the same state hash, the same file bytes."""
import pathlib

import grainfork
from conftest import ROOT, cli_info

FIXTURE = ROOT / "tests" / "data" / "snapshot-v1.gfsnap"


def snapshot_files(run_dir, manifest):
    return [run_dir / "prepared.gfsnap"] + [run_dir / e["file"] for e in manifest["snapshots"]]


def test_round_trip_of_every_snapshot_is_bitwise(gf, run_dir, manifest, tmp_path):
    for f in snapshot_files(run_dir, manifest) + [FIXTURE]:
        s = grainfork.Snapshot.load(f)
        out = tmp_path / f.name
        s.save(out)
        back = grainfork.Snapshot.load(out)
        assert back.state_hash == s.state_hash
        # the provenance is kept as it was, and the encoder is deterministic: same bytes as the
        # file this build wrote (the committed fixture was written by an older encoder: there
        # only the state and its hash must come back)
        if f != FIXTURE:
            assert out.read_bytes() == f.read_bytes(), f
        assert back.provenance == s.provenance
        assert cli_info(gf, out)["state_hash"] == s.state_hash


def test_hashes_are_the_manifests(run_dir, manifest):
    for e in manifest["snapshots"]:
        assert grainfork.Snapshot.load(run_dir / e["file"]).state_hash == e["state_hash"]
    assert grainfork.Snapshot.load(run_dir / "prepared.gfsnap").state_hash == manifest["prepared_hash"]


def test_state_from_a_simulation_saves_and_loads_bitwise(run_dir, manifest, tmp_path):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    sim = grainfork.Simulation(s, threads=1)
    sim.step(7)
    st = sim.state()
    assert st.step == s.step + 7
    st.save(tmp_path / "x.gfsnap")
    back = grainfork.Snapshot.load(tmp_path / "x.gfsnap")
    assert back.state_hash == st.state_hash == sim.state_hash
    assert back.provenance["parent_hash"] == s.state_hash
    assert isinstance(pathlib.Path(back.file), pathlib.Path)


def test_rotation_angles(run_dir, manifest):
    # tracked in every state this build makes (schema version 2), absent from a version-1 file
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][-1]["file"])
    assert s.schema_version == 2
    assert s.angles.shape == s.spins.shape and s.angles.dtype == s.spins.dtype
    assert (s.angles != 0).any()  # the grains turned during the shear
    old = grainfork.Snapshot.load(FIXTURE)
    assert old.schema_version == 1 and old.angles is None
