"""Sweeps on Dask: a LocalCluster with two worker processes gives the
results of `biofilm-ib sweep --jobs 2`, and a worker killed mid-sweep does
not stop it (its run is retried from a clean directory)."""

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

import biofilm_ib as bf
from biofilm_ib import _core
from conftest import ROOT, need, run_cli

distributed = need("distributed")


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def shortened(tmp_path: Path, name: str, sets, seeds) -> Path:
    """sweeps/links-x-motility.toml with its runs shortened."""
    spec = bf.load_sweep(ROOT / "sweeps" / "links-x-motility.toml")
    spec["set"] = list(spec["set"]) + list(sets)
    spec["seeds"] = seeds
    path = tmp_path / f"{name}.toml"
    path.write_text(_core.toml_from_json(json.dumps(spec)))
    return path


def without_wall(csv: str) -> str:
    """results.csv without its last column, wall_s."""
    return "".join(line.rsplit(",", 1)[0] + "\n" for line in csv.splitlines())


def test_dask_sweep_equals_the_clis(tmp_path, cli, client):
    f = shortened(tmp_path, "short", ["time.end_s = 0.003", "output.interval_s = 0.0005"], 2)
    run_cli(cli, "sweep", f, "--out", tmp_path / "cli", "--jobs", "2", "--quiet")
    r = bf.sweep(f, tmp_path / "dask", client=client)
    assert (r.total, r.finished, r.failed, r.ran) == (8, 8, 0, 8)
    for name in ["results.csv", "summary.csv"]:
        a = (tmp_path / "cli" / name).read_text()
        b = (tmp_path / "dask" / name).read_text()
        if name == "results.csv":
            a, b = without_wall(a), without_wall(b)
        assert a == b, name
    assert len(r.results) == 8 and set(r.results.status) == {"completed"}
    # finished runs are reused, not rerun
    again = bf.sweep(f, tmp_path / "dask", client=client)
    assert again.ran == 0 and again.finished == 8
    # and the same sweep without a cluster
    local = bf.sweep(f, tmp_path / "local", jobs=2)
    assert without_wall((tmp_path / "local" / "results.csv").read_text()) == without_wall(
        (tmp_path / "cli" / "results.csv").read_text()
    )
    assert local.finished == 8


def test_a_worker_killed_mid_sweep_does_not_stop_it(tmp_path, cli, client):
    f = shortened(tmp_path, "kill", ["time.end_s = 0.02", "output.interval_s = 0.001"], 1)
    out = tmp_path / "dask"
    done = {}

    def go():
        try:
            done["result"] = bf.sweep(f, out, client=client)
        except BaseException as e:  # reported below
            done["error"] = e

    t = threading.Thread(target=go)
    t.start()
    pids = client.run(os.getpid)
    victim, in_progress = None, None
    deadline = time.monotonic() + 120
    while victim is None and time.monotonic() < deadline and t.is_alive():
        for d in sorted((out / "runs").glob("p*")) if (out / "runs").is_dir() else []:
            if (d / "diagnostics.csv").is_file() and not (d / "result.json").exists():
                rows = (d / "diagnostics.csv").read_text().count("\n")
                if rows < 3:
                    continue  # not yet well into the run
                # the worker running this very run (one seed: run = point)
                run = int(d.name[1:4])
                prefix = f"biofilm-ib-run-{run}-"
                busy = client.processing()
                worker = next(
                    (w for w, keys in busy.items() if any(str(k).startswith(prefix) for k in keys)),
                    None,
                )
                if worker is not None and worker in pids:
                    in_progress, victim = d.name, pids[worker]
                    os.kill(victim, signal.SIGKILL)
                    break
        time.sleep(0.05)
    assert victim is not None, "no run was seen in progress to kill its worker"
    t.join(timeout=300)
    assert not t.is_alive()
    assert "error" not in done, done.get("error")
    r = done["result"]
    assert (r.finished, r.failed) == (4, 0)
    assert victim not in client.run(os.getpid).values()  # a new worker took its place
    run_cli(cli, "sweep", f, "--out", tmp_path / "cli", "--jobs", "2", "--quiet")
    assert without_wall((out / "results.csv").read_text()) == without_wall(
        (tmp_path / "cli" / "results.csv").read_text()
    )
    assert in_progress is not None
