"""Run.events() equals `grainfork events DIR --csv` (events.csv, the columns of docs/events.md);
Run.event_snapshots() lists manifest.json `event_snapshots` with their rewound states loaded."""
import csv
import io
import json
import shutil

import numpy as np
import pytest

import grainfork
from conftest import ROOT, cli, cli_error


def documented_columns():
    """The header docs/events.md spells out for DIR/events.csv."""
    for line in (ROOT / "docs" / "events.md").read_text().splitlines():
        if line.startswith("`id,kind,"):
            return line.strip("`").split(",")
    raise AssertionError("docs/events.md: no events.csv header line")


def test_events_equal_events_csv(gf, run_dir):
    e = grainfork.Run(run_dir).events()
    text = cli(gf, "events", run_dir, "--csv").stdout
    assert text == (run_dir / "events.csv").read_text()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) > 0, "the fixture run catalogues no event"
    assert list(e) == documented_columns() == list(rows[0])
    for col, values in e.items():
        if col == "kind":
            assert values == [row["kind"] for row in rows]
            assert set(values) <= {"drop", "peak", "ke_burst", "z_crossing"}
        else:
            assert values.dtype == np.float64
            # %.17g in the file: float() reads back the exact doubles
            np.testing.assert_array_equal(values, [float(row[col]) for row in rows], err_msg=col)
    np.testing.assert_array_equal(e["id"], np.arange(1, len(rows) + 1))


def test_event_snapshots_are_the_rewound_states(run_dir, manifest):
    r = grainfork.Run(run_dir)
    entries = r.event_snapshots()
    assert len(entries) == len(manifest["event_snapshots"]) > 0
    assert {e["when"] for e in entries} == {"before", "after"}
    events = r.events()
    for got, want in zip(entries, manifest["event_snapshots"]):
        s = got.pop("snapshot")
        assert got == want
        assert isinstance(s, grainfork.Snapshot)
        assert s.file == str((run_dir / want["file"]).resolve())
        assert (s.state_hash, s.step, s.strain, s.time) == (
            want["state_hash"], want["step"], want["strain"], want["time"])
        k = list(events["id"]).index(want["event"])
        if want["when"] == "before":
            assert s.step <= events["onset_step"][k]
        else:
            assert s.step > events["end_step"][k]


def test_a_run_without_events_has_the_cli_message(gf, run_dir, tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    m = json.loads((run_dir / "manifest.json").read_text())
    m["event_snapshots"] = []
    (d / "manifest.json").write_text(json.dumps(m))
    shutil.copy(run_dir / "config.toml", d)
    r = grainfork.Run(d)
    with pytest.raises(ValueError, match="no events.csv") as e:
        r.events()
    assert str(e.value) == cli_error(gf, "events", d, "--csv")
    assert r.event_snapshots() == []
