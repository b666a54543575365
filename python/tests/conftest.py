"""Fixtures of the vtla Python tests (run by tools/test-python on a freshly
built wheel).

The binaries the tests compare against come from the environment
(``VTLA_BIN``: the core crate's ``vtla``; ``VTLA_DATAGEN``: ``datagen``) or,
when unset, from ``cargo build`` in the repository.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))  # read_episodes (the spec-only reader)


def _binary(env, package, name):
    path = os.environ.get(env)
    if path:
        return path
    subprocess.run(["cargo", "build", "-q", "-p", package, "--bin", name], cwd=ROOT, check=True)
    return str(ROOT / "target" / "debug" / name)


@pytest.fixture(scope="session")
def vtla_bin():
    """Path of the `vtla` CLI (core crate, no libtorch)."""
    return _binary("VTLA_BIN", "vtla", "vtla")


@pytest.fixture(scope="session")
def run_cli(vtla_bin):
    """`vtla robustness ARGS...` -> the parsed JSON output."""

    def run(*args):
        out = subprocess.run([vtla_bin, "robustness", *args], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)["robustness"]

    return run


def _generate(tmp_path_factory, name, args):
    datagen = _binary("VTLA_DATAGEN", "vtla-datagen", "datagen")
    out = tmp_path_factory.mktemp(name) / "ds"
    cmd = [datagen, *args, "--out", str(out), "--jobs", "2", "--records-per-file", "2"]
    made = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert made.returncode == 0, f"{' '.join(cmd)} failed:\n{made.stderr}"
    return out


@pytest.fixture(scope="session")
def panda_dir(tmp_path_factory):
    """A small Panda dataset: 3 records in two files, both palettes, 48 px views."""
    cfg = tmp_path_factory.mktemp("cfg") / "fast.toml"
    cfg.write_text("[panda.solver]\niterations = 100\nrestarts = 0\n")
    return _generate(tmp_path_factory, "panda", [
        "--domain", "panda", "--records", "3", "--resolution", "48", "--palette", "both",
        "--demos-per-record", "2", "--seed", "7", "--config", str(cfg)])


@pytest.fixture(scope="session")
def antmaze_dir(tmp_path_factory):
    """A small AntMaze dataset: 2 records."""
    return _generate(tmp_path_factory, "antmaze", ["--domain", "antmaze", "--records", "2"])
