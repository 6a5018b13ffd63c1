"""Bad paths, damaged snapshots, bad parameters and wrong argument types raise Python exceptions
with the CLI's messages (ValueError for bad input, RuntimeError for a blow-up), never a crash."""
import pytest

import grainfork
from conftest import cli_error


def test_exception_classes():
    assert issubclass(grainfork.Error, ValueError)
    assert issubclass(grainfork.BlowUp, RuntimeError)


def test_missing_file_has_the_cli_message(gf, tmp_path):
    p = tmp_path / "nothing.gfsnap"
    with pytest.raises(ValueError) as e:
        grainfork.Snapshot.load(p)
    assert str(e.value) == cli_error(gf, "info", p)


@pytest.mark.parametrize("damage", ["truncate", "flip", "magic", "empty"])
def test_damaged_snapshot_has_the_cli_message(gf, run_dir, manifest, tmp_path, damage):
    b = bytearray((run_dir / manifest["snapshots"][1]["file"]).read_bytes())
    if damage == "truncate":
        b = b[: len(b) // 2]
    elif damage == "flip":
        b[len(b) // 2] ^= 0x40
    elif damage == "magic":
        b[0] ^= 0xFF
    else:
        b = bytearray()
    p = tmp_path / f"{damage}.gfsnap"
    p.write_bytes(bytes(b))
    with pytest.raises(grainfork.Error) as e:
        grainfork.Snapshot.load(p)
    assert str(e.value) == cli_error(gf, "info", p)
    assert str(p) in str(e.value)


def test_bad_branch_input_has_the_cli_message(gf, run_dir, manifest, tmp_path):
    f = run_dir / manifest["snapshots"][1]["file"]
    s = grainfork.Snapshot.load(f)
    with pytest.raises(ValueError) as e:
        grainfork.branch(s, "wobble")
    assert str(e.value) == cli_error(gf, "branch", f, "--kind", "wobble", "--out", tmp_path).replace(
        "--kinds", "kind")
    with pytest.raises(ValueError) as e:
        grainfork.branch(s, "relaxation", relaxation_time=-1.0)
    cli_msg = cli_error(gf, "branch", f, "--kind", "relaxation", "--out", tmp_path, "--set",
                        "branches.relaxation_time=-1.0")
    assert str(e.value) == cli_msg.replace("--set", "branch()")
    with pytest.raises(ValueError, match="no_such_key"):
        grainfork.branch(s, "relaxation", no_such_key=1)
    with pytest.raises(TypeError):
        grainfork.branch(s, "relaxation", relaxation_time=[1.0])


def test_wrong_argument_types_raise_type_error(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    with pytest.raises(TypeError):
        grainfork.Snapshot.load(3)
    with pytest.raises(TypeError):
        grainfork.Simulation("not a snapshot")
    with pytest.raises(TypeError):
        grainfork.Simulation(s, threads="two")
    sim = grainfork.Simulation(s)
    with pytest.raises(TypeError):
        sim.step("ten")
    with pytest.raises(TypeError):
        sim.step(-1)
    with pytest.raises(TypeError):
        grainfork.branch(s, 5)
    with pytest.raises(TypeError):
        grainfork.Run(None)


def test_bad_values_raise_value_error(run_dir, manifest, tmp_path):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    with pytest.raises(ValueError, match="threads"):
        grainfork.Simulation(s, threads=0)
    sim = grainfork.Simulation(s, threads=1)
    with pytest.raises(ValueError, match="every"):
        sim.step(10, callback=lambda m: None, every=0)
    with pytest.raises(ValueError, match="sigma_yy"):
        sim.set_sigma_yy(-1.0)
    with pytest.raises(ValueError, match="never reached"):
        sim.set_shear_rate(0.0)
        sim.run_to_strain(1.0)
    with pytest.raises(ValueError, match="not a grainfork run directory"):
        grainfork.Run(tmp_path)
    with pytest.raises(ValueError, match="lists no snapshot 99"):
        grainfork.Run(run_dir).snapshot(99)


def test_blow_up_raises_runtime_error(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    sim = grainfork.Simulation(s, threads=1)
    # σ_yy far above the packing's: the cell collapses until grains overlap beyond the limit
    # (a much faster collapse would turn L_y negative first: an Error naming box.ly)
    sim.set_sigma_yy(1.0, t_p=5.0, b_ref=1e-2)
    with pytest.raises(RuntimeError) as e:
        sim.step(20000)
    assert isinstance(e.value, grainfork.BlowUp)
    assert str(e.value).startswith("numerical blow-up at step ") and " particles " in str(e.value)
