"""biofilm-ib from Python: the Rust simulator's scenarios, simulations,
runs as xarray datasets, and sweeps on Dask.

    import biofilm_ib as bf
    sc = bf.Scenario.from_preset("fig2-motile-strong").set("links.stiffness_dyn_per_cm2", 10.0)
    sim = bf.Simulation(sc, out="runs/fig2-weak")
    sim.run(end_s=0.1)
    sim.cells            # pandas DataFrame, cells.csv's columns
    sim.velocity()       # numpy (ny, nx, 2), µm/s
    ds = bf.open_run("runs/fig2-weak")   # xarray.Dataset on time

Units are the output files' units: µm, s, µm/s, dyn/cm².
"""

from ._core import BlowUpError, OutputError, ScenarioError, __version__
from ._open_run import open_run
from ._simulation import Scenario, Simulation, preset_descriptions, presets
from ._sweep import SweepResult, load_sweep, sweep

__all__ = [
    "BlowUpError",
    "OutputError",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "SweepResult",
    "__version__",
    "load_sweep",
    "open_run",
    "preset_descriptions",
    "presets",
    "sweep",
]
