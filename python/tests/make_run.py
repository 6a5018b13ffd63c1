#!/usr/bin/env python3
"""The python tests' run directory: 64 grains prepared and sheared to γ = 0.01 with the CLI
(`grainfork run`), an oscillatory-shear and a relaxation branch from every snapshot, analysis,
the plastic events (a few stress drops; the two largest rewound before and after).
Usage: make_run.py GRAINFORK_BINARY DIR (kept if DIR already holds the finished run)."""
import json
import pathlib
import shutil
import subprocess
import sys

CONFIG = """\
[system]
n = 64
seed = 7
[preparation]
compaction_rate = 4e-3
relax_time = 50.0
check_every = 250
ke_per_grain = 1e-8
[shear]
dt = 5e-3
rate = 1e-4
gamma_max = 0.01
[snapshots]
strains = [0.0, 0.002, 0.005, 0.01]
[output]
thermo_every = 100
[branches]
kinds = ["oscillatory-shear", "relaxation"]
cycles = 4
fit_cycles = 2
relaxation_time = 5.0
relaxation_samples = 20
[events]
every = 20
drop_relative = 0.002
rewind_largest = 2
rewind_before_steps = 100
rewind_after = true
rewind_after_steps = 50
"""


def finished(d: pathlib.Path) -> bool:
    try:
        m = json.loads((d / "manifest.json").read_text())
        return m["shear_status"] == "complete" and (d / "analysis" / "summary.json").exists()
    except (OSError, ValueError, KeyError):
        return False


def main() -> None:
    gf, d = sys.argv[1], pathlib.Path(sys.argv[2])
    # reused only if made from this config by this binary (a rebuilt one may write more keys)
    if (finished(d) and (d.parent / "test-run.toml").read_text() == CONFIG
            and (d / "manifest.json").stat().st_mtime > pathlib.Path(gf).stat().st_mtime):
        return
    shutil.rmtree(d, ignore_errors=True)
    d.parent.mkdir(parents=True, exist_ok=True)
    cfg = d.parent / "test-run.toml"
    cfg.write_text(CONFIG)
    subprocess.run([gf, "run", str(cfg), "--out", str(d), "--quiet"], check=True)
    if not finished(d):
        sys.exit(f"make_run: {d} did not finish")


if __name__ == "__main__":
    main()
