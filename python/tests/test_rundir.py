"""grainfork.Run(dir): config, manifest, thermo arrays, snapshots, branch results, analysis
tables, as the files hold them."""
import csv
import json
import math
import tomllib

import numpy as np

import grainfork


def test_config_and_manifest(run_dir):
    r = grainfork.Run(run_dir)
    assert r.config == tomllib.loads((run_dir / "config.toml").read_text())
    assert r.config["system"]["n"] == 64
    assert r.manifest == json.loads((run_dir / "manifest.json").read_text())


def test_thermo_columns_equal_the_csv(run_dir):
    t = grainfork.Run(run_dir).thermo
    with open(run_dir / "thermo.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 10
    assert set(t) == set(rows[0])
    for col, values in t.items():
        if col == "stage":
            assert values == [row["stage"] for row in rows]
        else:
            assert values.dtype == np.float64
            # 17 significant digits in the file: float() reads back the exact doubles
            np.testing.assert_array_equal(values, [float(row[col]) for row in rows])
    assert "shear" in t["stage"]


def test_snapshots_and_branch_results(run_dir, manifest):
    r = grainfork.Run(run_dir)
    assert r.snapshots == manifest["snapshots"]
    for e in manifest["snapshots"]:
        assert r.snapshot(e["index"]).state_hash == e["state_hash"]
    assert r.prepared().state_hash == manifest["prepared_hash"]
    res = r.branch_results()
    assert len(res) == 2 * len(manifest["snapshots"])
    for (stem, kind), v in res.items():
        assert v == json.loads((run_dir / "branches" / stem / kind / "result.json").read_text())
    stem, kind = next(iter(res))
    ts = r.branch_timeseries(stem, kind)
    assert len(ts["time"]) > 1


def test_analysis_tables(run_dir, manifest):
    r = grainfork.Run(run_dir)
    assert r.summary == json.loads((run_dir / "analysis" / "summary.json").read_text())
    m = r.table("moduli")
    with open(run_dir / "analysis" / "moduli.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(manifest["snapshots"])
    assert list(m) == list(rows[0])
    for col, values in m.items():
        if isinstance(values, list):
            assert values == [row[col] for row in rows]
        else:
            want = [float(row[col]) if row[col] else math.nan for row in rows]
            np.testing.assert_array_equal(values, want)
