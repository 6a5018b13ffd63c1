"""Shared fixtures of the python tests (python/tests/CMakeLists.txt registers them in ctest).

GRAINFORK_BIN is the CLI, GRAINFORK_TEST_RUN the run directory make_run.py made; without them
(pytest run by hand with PYTHONPATH=build/python) the build tree's binary is used and the run is
made in a temporary directory."""
import json
import os
import pathlib
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent


@pytest.fixture(scope="session")
def gf() -> str:
    return os.environ.get("GRAINFORK_BIN", str(ROOT / "build" / "cli" / "grainfork"))


@pytest.fixture(scope="session")
def run_dir(gf, tmp_path_factory) -> pathlib.Path:
    d = os.environ.get("GRAINFORK_TEST_RUN")
    if d:
        return pathlib.Path(d)
    d = tmp_path_factory.mktemp("run") / "run"
    subprocess.run([sys.executable, str(HERE / "make_run.py"), gf, str(d)], check=True)
    return d


@pytest.fixture(scope="session")
def manifest(run_dir) -> dict:
    return json.loads((run_dir / "manifest.json").read_text())


def cli(gf: str, *args, check: bool = True) -> subprocess.CompletedProcess:
    """Runs the CLI; returns the completed process (stdout, stderr as text)."""
    r = subprocess.run([gf, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"grainfork {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def cli_info(gf: str, path) -> dict:
    return json.loads(cli(gf, "info", "--json", path).stdout)


def cli_error(gf: str, *args) -> str:
    """The message of a CLI run that must fail with exit 2 ("grainfork: error: MESSAGE")."""
    r = cli(gf, *args, check=False)
    assert r.returncode == 2, (r.returncode, r.stderr)
    prefix = "grainfork: error: "
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith(prefix), line
    return line[len(prefix):]
