"""grainfork.branch(snapshot, kind, **params) is the CLI's result.json, run_branch's timeseries
the CLI's timeseries.csv."""
import json

import grainfork
from conftest import cli


def test_branch_equals_the_runs_own_result_json(run_dir, manifest):
    # the run's config (found from the snapshot's directory) gives the run's branch parameters
    e = manifest["snapshots"][1]
    stem = e["file"].split("/")[-1].removesuffix(".gfsnap")
    s = grainfork.Snapshot.load(run_dir / e["file"])
    for kind in ("oscillatory-shear", "relaxation"):
        job = run_dir / "branches" / stem / kind
        out = grainfork.run_branch(s, kind)
        assert out.result == json.loads((job / "result.json").read_text())
        assert out.timeseries_csv == (job / "timeseries.csv").read_text()
        assert grainfork.branch(s, kind) == out.result
        assert out.final_state.state_hash == out.result["final_state_hash"]


def test_branch_with_params_equals_cli_set(gf, run_dir, manifest, tmp_path):
    f = run_dir / manifest["snapshots"][2]["file"]
    s = grainfork.Snapshot.load(f)
    cli(gf, "branch", f, "--kind", "relaxation", "--out", tmp_path, "--quiet",
        "--set", "branches.relaxation_time=2.5", "--set", "branches.relaxation_samples=7",
        "--set", 'branches.relaxation_start_velocity="streaming"')
    want = json.loads((tmp_path / "relaxation" / "result.json").read_text())
    got = grainfork.branch(s, "relaxation", relaxation_time=2.5, relaxation_samples=7,
                           relaxation_start_velocity="streaming")
    assert got == want
    # the parameters matter: another time gives another spec
    assert grainfork.branch(s, "relaxation", relaxation_time=2.0)["spec_hash"] != want["spec_hash"]


def test_branch_timeseries_columns(run_dir, manifest):
    s = grainfork.Snapshot.load(run_dir / manifest["snapshots"][1]["file"])
    out = grainfork.run_branch(s, "relaxation", relaxation_time=1.0, relaxation_samples=5)
    ts = out.timeseries
    assert "time" in ts and "P" in ts and "tau" in ts
    assert ts["time"][0] == 0.0 and len(ts["time"]) == out.result["summary"]["samples"]
    assert ts["P"][0] == out.result["summary"]["P_0"]


def test_branch_frames_equal_the_cli_branch_frames(gf, run_dir, manifest, tmp_path):
    f = run_dir / manifest["snapshots"][2]["file"]
    s = grainfork.Snapshot.load(f)
    cli(gf, "branch", f, "--kind", "relaxation", "--out", tmp_path, "--quiet",
        "--set", "branches.relaxation_time=5.0", "--set", "branches.frames=[0.1, 0.5]")
    want = json.loads((tmp_path / "relaxation" / "result.json").read_text())
    out = grainfork.run_branch(s, "relaxation", relaxation_time=5.0, frames=[0.1, 0.5])
    assert out.result == want
    assert [x["file"] for x in want["frames"]] == ["frames/t_0.gfsnap", "frames/t_1.gfsnap"]
    for k, frame in enumerate(out.frames):  # in memory here, files of the branch process there
        assert frame.state_hash == want["frames"][k]["state_hash"]
        on_disk = grainfork.Snapshot.load(tmp_path / "relaxation" / want["frames"][k]["file"])
        assert on_disk.state_hash == frame.state_hash
    # the run's default frames (the paper's t_A, t_B, t_C) are beyond a 5 τ relaxation: skipped
    plain = grainfork.run_branch(s, "relaxation", relaxation_time=5.0)
    assert plain.frames == [] and len(plain.result["frames_skipped"]) == 3
    assert plain.timeseries_csv == out.timeseries_csv
    assert plain.result["final_state_hash"] == out.result["final_state_hash"]
