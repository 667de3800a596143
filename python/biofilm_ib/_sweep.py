"""Sweeps from Python: each run a task on a Dask cluster, or all in-process.

A task is the library's ``sweep --shard K/N`` with N the number of runs, so
task K is exactly run K−1 and writes only its own directory
(``runs/pNNN_sS/``); the tables are then built by ``sweep --merge``. The
results are the CLI's, apart from wall times. A run whose worker dies is
resubmitted by Dask (``distributed.scheduler.allowed-failures``, default
3) and starts afresh in a clean directory; a run that raises is retried
``retries`` times.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Optional, Union

from . import _core


def _sweep_source(spec) -> tuple:
    """(text, origin, directory its paths are relative to) of a sweep given
    as a file path, TOML text or a dict."""
    if isinstance(spec, dict):
        return _core.toml_from_json(json.dumps(spec)), "<dict>", os.getcwd()
    spec = os.fspath(spec)
    if "\n" not in spec and (spec.endswith(".toml") or Path(spec).is_file()):
        p = Path(spec)
        return p.read_text(), spec, str(p.resolve().parent)
    return spec, "<string>", os.getcwd()


def load_sweep(path) -> dict:
    """A sweep file as a dict (to change before :func:`sweep`). A scenario
    file named by its ``base`` stays relative to the sweep file's folder
    only when the file itself is passed to :func:`sweep`; from a dict it is
    relative to the working directory."""
    p = os.fspath(path)
    return json.loads(_core.json_from_toml(Path(p).read_text(), p))


def task_key(run: int, tag: str) -> str:
    """The Dask key of run ``run`` (its index in (point, seed) order) in
    the sweep call tagged ``tag``."""
    return f"biofilm-ib-run-{run}-{tag}"


def _run_share(text: str, origin: str, base: str, out: str, k: int, n: int, force: bool):
    """One Dask task: share k of n (here one run)."""
    from biofilm_ib import _core as core

    return core.sweep_shard(text, origin, base, out, k, n, force, 1)


class SweepResult:
    """What a sweep left in ``out``: ``results`` and ``summary`` as pandas
    DataFrames (results.csv, summary.csv), and the counts."""

    def __init__(self, out: Path, total: int, finished: int, failed: int, ran: int):
        self.out, self.total, self.finished, self.failed, self.ran = out, total, finished, failed, ran

    @property
    def results(self):
        import pandas as pd

        return pd.read_csv(self.out / "results.csv")

    @property
    def summary(self):
        import pandas as pd

        return pd.read_csv(self.out / "summary.csv")

    def __repr__(self) -> str:
        return (
            f"SweepResult({self.out}: {self.finished} of {self.total} runs finished "
            f"({self.ran} by this call), {self.failed} failed)"
        )


def sweep(
    spec: Union[str, "os.PathLike[str]", dict],
    out: Union[str, "os.PathLike[str]"],
    client=None,
    *,
    force: bool = False,
    jobs: Optional[int] = None,
    retries: int = 2,
) -> SweepResult:
    """Runs a sweep (a sweep file, its TOML text, or a dict of the same
    keys: docs/SWEEP_FORMAT.md) into ``out``.

    With ``client`` (a ``dask.distributed.Client`` — a ``LocalCluster``'s,
    or a ``dask_jobqueue.SLURMCluster``'s) every unfinished run is a task;
    without, the runs go on ``jobs`` threads here (default: every core).
    Finished runs are reused (``force=True`` reruns them). ``results.csv``
    and ``summary.csv`` are those of ``biofilm-ib sweep`` on the same file.
    """
    text, origin, base = _sweep_source(spec)
    n = _core.sweep_runs(text, origin, base)
    out = Path(os.fspath(out))
    if out.exists() and not out.is_dir():
        raise _core.OutputError(f"out={out}: exists and is not a directory")
    if out.is_dir() and not (out / "sweep.toml").exists() and not force:
        foreign = [e for e in out.iterdir() if e.name != "runs" and not e.name.startswith("sweep.toml")]
        if foreign:
            raise _core.OutputError(
                f"out={out}: the directory is not empty and holds no sweep (use force=True to write into it)"
            )
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    written = out / "sweep.toml"
    if not written.is_file() or written.read_text() != text:
        tmp = out / f"sweep.toml.{os.getpid()}.tmp"
        tmp.write_text(text)
        os.replace(tmp, written)
    todo = list(range(n)) if force else _core.sweep_pending(text, origin, base, str(out))
    if client is None:
        jobs = jobs or os.cpu_count() or 1
        _core.sweep_shard(text, origin, base, str(out), 1, 1, force, jobs)
    elif todo:
        # workers may start elsewhere: the directory as an absolute path;
        # keys unique to this call, so a rerun is never a cached result
        where = str(out.resolve())
        tag = uuid.uuid4().hex[:12]
        futures = [
            client.submit(
                _run_share, text, origin, base, where, i + 1, n, force,
                key=task_key(i, tag),
                pure=False,
                retries=retries,
            )
            for i in todo
        ]
        client.gather(futures)
    total, finished, failed = _core.sweep_merge(text, origin, base, str(out))
    return SweepResult(out, total, finished, failed, len(todo))
