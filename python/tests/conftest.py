"""Helpers for the Python package's tests: the CLI binary they compare
against, and file comparisons that ignore only wall-clock times."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli() -> str:
    """The `biofilm-ib` binary: $BIOFILM_IB_BIN, else the workspace's
    release build (built if missing)."""
    exe = os.environ.get("BIOFILM_IB_BIN")
    if exe:
        return exe
    exe = ROOT / "target" / "release" / "biofilm-ib"
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "biofilm-ib"],
        cwd=ROOT,
        check=True,
    )
    return str(exe)


def need(module: str):
    """The module, or the test skipped without it, unless the package's
    extras are required (scripts/test sets BIOFILM_REQUIRE_PY_EXTRAS=1,
    having installed them): then a missing one fails."""
    if os.environ.get("BIOFILM_REQUIRE_PY_EXTRAS"):
        import importlib

        return importlib.import_module(module)
    return pytest.importorskip(module)


def run_cli(cli, *args, check=True):
    return subprocess.run([cli, *map(str, args)], capture_output=True, text=True, check=check)


# summary.json fields that are wall-clock measurements: the only ones that
# differ between two runs of the same scenario
WALL_FIELDS = {"wall_s", "us_per_step", "stage_us_per_step"}


# and the fields saying where this invocation started (a continued run's)
INVOCATION_FIELDS = {"steps_this_invocation", "resumed_from_step"}


def summary_without_wall(path: Path, ignore=frozenset()) -> dict:
    s = json.loads(path.read_text())
    return {k: v for k, v in s.items() if k not in WALL_FIELDS | set(ignore)}


def assert_same_run_files(a: Path, b: Path, continued=False):
    """Every file of run directory `a` is in `b` byte for byte (summary.json
    apart from its wall-clock fields, and with `continued` the fields of
    where the last invocation started), and `b` has no other."""
    ignore = INVOCATION_FIELDS if continued else frozenset()
    files_a = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    assert files_a == files_b
    for rel in files_a:
        if rel.name == "summary.json":
            assert summary_without_wall(a / rel, ignore) == summary_without_wall(b / rel, ignore), rel
        else:
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), f"{rel} differs"
