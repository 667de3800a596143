"""open_run: a run directory as an xarray Dataset on time, with units, the
cells by id, the events and the ParaView fields; written to netCDF and read
back unchanged."""

import numpy as np
import pandas as pd

import biofilm_ib as bf


def _run(tmp_path, name="fig2-motile-strong", end_s=0.004, vtk=0.001):
    sc = (
        bf.Scenario.from_preset(name)
        .set("domain.nx", 64).set("domain.ny", 32)
        .set("output.interval_s", 0.0005)
        .set("output.vtk_interval_s", vtk)
    )
    out = tmp_path / "run"
    sim = bf.Simulation(sc, out=out)
    sim.run(end_s=end_s, progress=False)
    return sim, out


def test_dataset_matches_the_files(tmp_path):
    sim, out = _run(tmp_path)
    ds = bf.open_run(out)
    diag = pd.read_csv(out / "diagnostics.csv")
    np.testing.assert_array_equal(ds.time.values, diag.time_s.values)
    np.testing.assert_array_equal(ds.flow_rate_um2_s.values, diag.flow_rate_um2_s.values)
    assert ds.flow_rate_um2_s.attrs["units"] == "um2 s-1"
    assert ds.max_speed_um_s.attrs["units"] == "um s-1"
    assert ds.time.attrs["units"] == "s"
    assert ds.n_cells.attrs["units"] == "1"
    # cells by id on the same times: each cells.csv row lands in its place
    cells = pd.read_csv(out / "cells.csv")
    assert list(ds.cell.values) == sorted(cells.id.unique())
    for _, r in cells.sample(20, random_state=1).iterrows():
        v = ds.cell_x_um.sel(cell=r.id).values[list(ds.step.values).index(r.step)]
        assert v == r.x_um
    # the final cells agree with the simulation's DataFrame (the files
    # carry 10 significant digits)
    last = ds.isel(time=-1)
    for _, r in sim.cells.iterrows():
        assert abs(last.cell_y_um.sel(cell=r.id).item() - r.y_um) <= 1e-9 * abs(r.y_um)
    # ParaView frames: one per 0.001 s, from t = 0
    assert ds.sizes["field_time"] == 5
    assert ds.velocity_um_s.dims == ("field_time", "y", "x", "component")
    assert ds.x.size == 64 and ds.y.size == 32
    np.testing.assert_allclose(ds.x.values[1], 80.0 / 64)  # an 80 µm box
    ev = pd.read_csv(out / "events.csv")
    assert ds.sizes.get("event", 0) == len(ev)
    assert "fig2" in ds.attrs["scenario_toml"] or "Fig. 2" in ds.attrs["scenario_toml"]
    assert ds.attrs["status"] == "completed"


def test_to_netcdf_round_trips(tmp_path):
    import xarray as xr

    _, out = _run(tmp_path, end_s=0.002)
    ds = bf.open_run(out)
    path = tmp_path / "run.nc"
    ds.to_netcdf(path)
    back = xr.open_dataset(path)
    for name in ["flow_rate_um2_s", "cell_x_um", "velocity_um_s", "pressure_dyn_cm2"]:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
        assert back[name].attrs["units"] == ds[name].attrs["units"]
    back.close()


def test_growth_runs_carry_growth_columns(tmp_path):
    sc = bf.Scenario.from_preset("growth-single-cell").set("time.end_s", 0.002)
    sim = bf.Simulation(sc, out=tmp_path / "g")
    sim.run(progress=False)
    ds = bf.open_run(tmp_path / "g")
    assert "growth_biomass_um2" in ds
    assert ds.growth_biomass_um2.attrs["units"] == "um2"
    assert np.isfinite(ds.growth_biomass_um2.values).all()
