"""A run from Python is the CLI's run: the same files byte for byte, the
same fields as the ParaView frames, the same bits after a pause, a
checkpoint, a resume or Ctrl-C."""

import _thread
import json
import threading

import numpy as np
import pytest

import biofilm_ib as bf
from conftest import assert_same_run_files, run_cli

FIG2 = "fig2-motile-strong"


def test_python_run_of_fig2_writes_the_clis_files(tmp_path, cli):
    py, cl = tmp_path / "py", tmp_path / "cli"
    sim = bf.Simulation(bf.Scenario.from_preset(FIG2), out=py)
    assert sim.run(end_s=0.01, progress=False) == "completed"
    assert sim.iteration == 8000 and abs(sim.time - 0.01) < 1e-15
    run_cli(cli, "run", FIG2, "--end-s", "0.01", "--out", cl, "--quiet")
    assert_same_run_files(py, cl)
    # the DataFrame is the last rows of cells.csv
    import pandas as pd

    rows = pd.read_csv(py / "cells.csv")
    last = rows[rows.step == sim.iteration].reset_index(drop=True)
    pd.testing.assert_frame_equal(sim.cells, last, check_dtype=False, rtol=1e-9)


def test_semi_implicit_with_an_automatic_step_is_the_clis_run(tmp_path, cli):
    """`time.integrator = "semi-implicit"` with `time.dt_s = "auto"` from
    Python: the step the CLI chooses (Fig. 2: 2.5e-5 s, 20× the paper's,
    read back as the number) and the CLI's files byte for byte."""
    sc = (
        bf.Scenario.from_preset(FIG2)
        .set("time.integrator", "semi-implicit")
        .set("time.dt_s", "auto")
    )
    assert sc["time.dt_s"] == 2.5e-5
    py, cl = tmp_path / "py", tmp_path / "cli"
    sim = bf.Simulation(sc, out=py)
    assert sim.run(end_s=0.02, progress=False) == "completed"
    assert sim.iteration == 800
    run_cli(
        cli, "run", FIG2,
        "--set", 'time.integrator="semi-implicit"',
        "--set", 'time.dt_s="auto"',
        "--end-s", "0.02", "--out", cl, "--quiet",
    )
    assert_same_run_files(py, cl)


def test_steps_pauses_and_callbacks_give_the_same_run(tmp_path, cli):
    """--steps, a run in pieces, a callback every N steps and single steps
    write what one CLI run writes."""
    sc = bf.Scenario.from_preset(FIG2).set("domain.nx", 64).set("domain.ny", 32)
    sets = ["--set", "domain.nx=64", "--set", "domain.ny=32"]
    run_cli(cli, "run", FIG2, *sets, "--steps", "2400", "--out", tmp_path / "cli", "--quiet")

    sim = bf.Simulation(sc, out=tmp_path / "pieces")
    sim.run(steps=2400, progress=False)  # sets the end, as --steps does
    assert sim.iteration == 2400
    assert_same_run_files(tmp_path / "pieces", tmp_path / "cli")

    seen = []
    sim = bf.Simulation(sc, out=tmp_path / "cb")
    sim.run(steps=2400, progress=True, callback=lambda s: seen.append((s.iteration, s.time)),
            every_steps=500)
    assert [k for k, _ in seen] == [500, 1000, 1500, 2000]
    assert_same_run_files(tmp_path / "cb", tmp_path / "cli")

    dt = sc.dt_s
    sim = bf.Simulation(sc.copy().set("time.end_s", 2400 * dt), out=tmp_path / "paused")
    sim.step()  # once started, an end_s short of the end pauses there
    assert sim.run(end_s=700 * dt, progress=False) == "paused"
    for _ in range(3):
        sim.step()
    assert sim.iteration == 703
    hits = []
    assert sim.run(progress=False, callback=lambda s: hits.append(s.iteration),
                   every_s=1000 * dt) == "completed"
    assert hits == [1000, 2000]
    assert_same_run_files(tmp_path / "paused", tmp_path / "cli")


def test_fields_equal_the_paraview_frames(tmp_path):
    sc = (
        bf.Scenario.from_preset("fig5-chemotaxis-both-walls")
        .set("domain.nx", 64).set("domain.ny", 32)
        .set("output.vtk_interval_s", 0.001)
    )
    sim = bf.Simulation(sc, out=tmp_path / "run")
    sim.run(end_s=0.002, progress=False)
    ds = bf.open_run(tmp_path / "run")
    last = ds.isel(field_time=-1)
    assert abs(float(last.field_time) - sim.time) < 1e-12
    # ASCII frames carry 10 significant digits: relative 5e-10
    vel, p, c = sim.velocity(), sim.pressure(), sim.substrate()
    assert vel.shape == (32, 64, 2) and c.shape == (32, 64)
    for mine, theirs in [
        (vel, last.velocity_um_s.values),
        (p, last.pressure_dyn_cm2.values),
        (c, last.substrate.values),
    ]:
        scale = np.abs(theirs).max()
        assert scale > 0
        np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9 * scale)
    # a real flow, with the channel's walls still: not a vacuous equality
    assert np.abs(vel[..., 0]).max() > 100.0


def test_checkpoint_and_resume_are_bit_for_bit_with_the_cli(tmp_path, cli):
    sets = ["--set", "domain.nx=64", "--set", "domain.ny=32"]
    sc = bf.Scenario.from_preset(FIG2).set("domain.nx", 64).set("domain.ny", 32)
    dt = sc.dt_s
    run_cli(cli, "run", FIG2, *sets, "--steps", "3000", "--out", tmp_path / "cli", "--quiet")

    # a checkpoint elsewhere, continued by Python and by the CLI
    sim = bf.Simulation(sc.copy().set("time.end_s", 3000 * dt))
    sim.step()
    sim.run(end_s=1234 * dt, progress=False)  # a pause: the end stays 3000 steps
    sim.checkpoint(tmp_path / "ck")
    with pytest.raises(bf.OutputError, match="not empty"):
        sim.checkpoint(tmp_path / "ck")  # never over a user's files
    resumed = bf.Simulation.resume(tmp_path / "ck")
    assert resumed.iteration == 1234
    resumed.run(progress=False)
    final = (tmp_path / "cli" / "checkpoint.json").read_bytes()
    assert (tmp_path / "ck" / "checkpoint.json").read_bytes() == final
    # the CLI's resume of the same checkpoint
    sim.checkpoint(tmp_path / "ck-cli")
    run_cli(cli, "resume", tmp_path / "ck-cli", "--quiet")
    assert (tmp_path / "ck-cli" / "checkpoint.json").read_bytes() == final
    sim.run(progress=False)  # the original goes on too
    sim.checkpoint(tmp_path / "ck2")
    assert (tmp_path / "ck2" / "checkpoint.json").read_bytes() == final

    # a finished run extended, against `run` then `resume --end-s`
    run_cli(cli, "run", FIG2, *sets, "--steps", "1500", "--out", tmp_path / "cli2", "--quiet")
    run_cli(cli, "resume", tmp_path / "cli2", "--end-s", repr(3000 * dt), "--quiet")
    sim = bf.Simulation(sc, out=tmp_path / "py2")
    sim.run(steps=1500, progress=False)
    sim.run(end_s=3000 * dt, progress=False)
    assert_same_run_files(tmp_path / "py2", tmp_path / "cli2")
    assert (tmp_path / "py2" / "checkpoint.json").read_bytes() == final


@pytest.mark.parametrize("how", ["quiet", "progress bar", "callback"])
def test_ctrl_c_stops_at_a_step_boundary_and_the_run_goes_on(tmp_path, cli, how):
    sc = bf.Scenario.from_preset(FIG2).set("domain.nx", 64).set("domain.ny", 32)
    run_cli(cli, "run", FIG2, "--set", "domain.nx=64", "--set", "domain.ny=32",
            "--end-s", "0.1", "--out", tmp_path / "cli", "--quiet")
    sim = bf.Simulation(sc, out=tmp_path / "py")
    kw = {
        "quiet": dict(progress=False),
        "progress bar": dict(progress=True),
        "callback": dict(progress=False, callback=lambda s: None, every_steps=10),
    }[how]
    timer = threading.Timer(0.3, _thread.interrupt_main)  # as Ctrl-C does
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sim.run(end_s=0.1, **kw)  # 80 000 steps, about 2 s
    timer.join()
    stopped = sim.iteration
    assert 0 < stopped < 80000
    # the CLI's Ctrl-C: a checkpoint at the step, summary "interrupted"
    ck = json.loads((tmp_path / "py" / "checkpoint.json").read_text())
    assert ck["state"]["step"] == stopped
    assert json.loads((tmp_path / "py" / "summary.json").read_text())["status"] == "interrupted"
    assert sim.run(progress=False) == "completed"
    assert_same_run_files(tmp_path / "py", tmp_path / "cli", continued=True)


def test_refusals_before_anything_is_written(tmp_path):
    out = tmp_path / "used"
    out.mkdir()
    (out / "mine.txt").write_text("a user's file")
    with pytest.raises(bf.OutputError, match="not empty"):
        bf.Simulation(bf.Scenario.from_preset(FIG2), out=out)
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
    # force removes an earlier run's outputs only
    with pytest.warns(UserWarning, match="mine.txt"):
        sim = bf.Simulation(bf.Scenario.from_preset("lone-swimmer"), out=out, force=True)
    assert (out / "mine.txt").read_text() == "a user's file"
    with pytest.raises(ValueError, match="end_s"):
        sim.run(end_s=-1.0)
    with pytest.raises(ValueError, match="every_steps"):
        sim.run(steps=10, callback=print)
    with pytest.raises(ValueError, match="steps=0"):
        sim.run(steps=0)
    with pytest.raises(ValueError, match="strict"):
        bf.Simulation(bf.Scenario.from_preset(FIG2).set("time.dt_s", 1e-4), strict=True)
    with pytest.warns(RuntimeWarning, match="stability estimate"):
        bf.Simulation(bf.Scenario.from_preset(FIG2).set("time.dt_s", 1e-4))


def test_a_blow_up_raises_with_when_and_where_and_keeps_the_outputs(tmp_path):
    sc = (
        bf.Scenario.from_preset(FIG2).set("time.dt_s", 1e-5).set("domain.nx", 64)
        .set("domain.ny", 32).set("output.interval_s", 1e-5)
        .set("output.checkpoint_interval_s", 2e-5)
    )
    with pytest.warns(RuntimeWarning):
        sim = bf.Simulation(sc, out=tmp_path / "b")
    with pytest.raises(bf.BlowUpError, match="step"):
        sim.run(end_s=0.05, progress=False)
    summary = (tmp_path / "b" / "summary.json").read_text()
    assert json.loads(summary)["status"] == "blew_up"
    assert (tmp_path / "b" / "diagnostics.csv").read_text().count("\n") >= 2
    # nothing goes on from the blown-up state, nor overwrites the last good
    # checkpoint or the summary that says where it blew up
    good = (tmp_path / "b" / "checkpoint.json").read_bytes()
    for attempt in (lambda: sim.run(progress=False), sim.step, sim.checkpoint,
                    lambda: sim.run(end_s=0.1, progress=False)):
        with pytest.raises(RuntimeError, match="cannot go on"):
            attempt()
    assert (tmp_path / "b" / "checkpoint.json").read_bytes() == good
    assert (tmp_path / "b" / "summary.json").read_text() == summary
    assert bf.Simulation.resume(tmp_path / "b").iteration == json.loads(good)["state"]["step"]


def test_force_never_writes_over_the_scenario_file_it_reads(tmp_path, cli):
    run = tmp_path / "run"
    run_cli(cli, "run", "lone-swimmer", "--steps", "10", "--out", run, "--quiet")
    (run / "scenario.toml").write_text((run / "scenario.toml").read_text() + "# my notes\n")
    before = (run / "scenario.toml").read_text()
    sc = bf.Scenario.from_toml(run / "scenario.toml")
    with pytest.raises(bf.OutputError, match="over the scenario file"):
        bf.Simulation(sc, out=run, force=True)
    assert (run / "scenario.toml").read_text() == before
    # force keeps a user's own files and says so
    (run / "mine.txt").write_text("mine")
    with pytest.warns(UserWarning, match="mine.txt"):
        bf.Simulation(bf.Scenario.from_preset("lone-swimmer"), out=run, force=True)
    assert (run / "mine.txt").read_text() == "mine"


def test_an_end_before_one_step_is_refused_naming_the_key(tmp_path):
    sim = bf.Simulation(bf.Scenario.from_preset("lone-swimmer"), out=tmp_path / "r")
    toml = (tmp_path / "r" / "scenario.toml").read_text()
    with pytest.raises(bf.ScenarioError, match="time.end_s"):
        sim.run(end_s=1e-9)
    assert (tmp_path / "r" / "scenario.toml").read_text() == toml


def test_a_simulation_runs_in_another_thread(tmp_path):
    sim = bf.Simulation(bf.Scenario.from_preset("lone-swimmer"))
    done = []
    t = threading.Thread(target=lambda: done.append(sim.run(steps=200, progress=False)))
    t.start()
    t.join()
    assert done == ["completed"] and sim.iteration == 200
