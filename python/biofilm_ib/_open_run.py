"""``open_run``: a run directory as one ``xarray.Dataset``.

Reads the files the run wrote (docs/SCENARIO.md, "Outputs"): diagnostics.csv
and growth.csv on the ``time`` coordinate, cells.csv by cell id on the same
times, events.csv along ``event``, and the ParaView frames (``vtk/``) on
``field_time × y × x``. Units are in each variable's ``units`` attribute,
taken from the column names' suffixes.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

# column-name suffix → units (UDUNITS spelling), longest first
_UNITS = [
    ("_um2_s", "um2 s-1"),
    ("_um_s", "um s-1"),
    ("_dyn_cm2", "dyn cm-2"),
    ("_um2", "um2"),
    ("_um", "um"),
    ("_s", "s"),
    ("_h", "h"),
]


def _units(name: str) -> str:
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return unit
    return "1"


def _read_vti(path: Path) -> dict:
    """The point-data arrays of one of our ASCII ImageData files, by name,
    shaped (ny, nx) or (ny, nx, components)."""
    root = ET.parse(path).getroot()
    image = root.find("ImageData")
    x0, x1, y0, y1, _, _ = (int(v) for v in image.get("WholeExtent").split())
    nx, ny = x1 - x0 + 1, y1 - y0 + 1
    out = {}
    for arr in image.iter("DataArray"):
        comps = int(arr.get("NumberOfComponents", "1"))
        data = np.array(arr.text.split(), dtype=np.float64)
        shape = (ny, nx) if comps == 1 else (ny, nx, comps)
        out[arr.get("Name")] = data.reshape(shape)
    spacing = [float(v) for v in image.get("Spacing").split()]
    out["_grid"] = (nx, ny, spacing[0], spacing[1])
    return out


def _pvd(path: Path) -> list:
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def open_run(path) -> "xarray.Dataset":
    """The run in directory ``path`` as an ``xarray.Dataset``.

    - ``time`` (s): the output rows. Every diagnostics.csv column is a
      variable on it (``step``, ``n_cells``, ``flow_rate_um2_s``, …), and with
      growth, every growth.csv column as ``growth_<name>``.
    - ``cell``: cell ids; ``cell_x_um``, ``cell_y_um``, ``cell_motile``,
      ``cell_n_links``, ``cell_wall_links`` on (time, cell), NaN where a cell
      was not in the channel.
    - ``event``: events.csv rows (``event_time_s``, ``event_kind``, …).
    - ``field_time`` (s), ``y``, ``x`` (µm): the ParaView frames, if written:
      ``velocity_um_s`` (field_time, y, x, component), ``pressure_dyn_cm2``,
      ``substrate``, ``channel_region``.

    The resolved scenario is in ``attrs["scenario_toml"]``, the summary (if
    the run ended) in ``attrs["summary_json"]``; ``to_netcdf`` writes it all.
    """
    import pandas as pd
    import xarray as xr

    run = Path(os.fspath(path))
    diag_path = run / "diagnostics.csv"
    if not diag_path.is_file():
        raise FileNotFoundError(f"{run}: no diagnostics.csv — not a run directory")
    diag = pd.read_csv(diag_path)
    times = diag["time_s"].to_numpy()
    steps = diag["step"].to_numpy()
    ds = xr.Dataset(
        coords={"time": ("time", times, {"units": "s", "long_name": "simulated time"})}
    )
    for col in diag.columns:
        if col != "time_s":
            ds[col] = ("time", diag[col].to_numpy(), {"units": _units(col)})
    ds["step"].attrs["units"] = "1"

    growth = run / "growth.csv"
    if growth.is_file():
        g = pd.read_csv(growth).set_index("step").reindex(steps)
        for col in g.columns:
            if col != "time_s":
                ds[f"growth_{col}"] = ("time", g[col].to_numpy(), {"units": _units(col)})

    cells_path = run / "cells.csv"
    if cells_path.is_file():
        cells = pd.read_csv(cells_path)
        ids = np.unique(cells["id"].to_numpy()) if len(cells) else np.zeros(0, dtype=np.int64)
        ds = ds.assign_coords(cell=("cell", ids, {"long_name": "cell id"}))
        row = {s: k for k, s in enumerate(steps)}
        ti = cells["step"].map(row).to_numpy()
        keep = ~pd.isna(ti)
        ci = np.searchsorted(ids, cells["id"].to_numpy())
        for col in ["x_um", "y_um", "motile", "n_links", "wall_links"]:
            a = np.full((len(times), len(ids)), np.nan)
            a[ti[keep].astype(np.int64), ci[keep]] = cells[col].to_numpy()[keep]
            ds[f"cell_{col}"] = (("time", "cell"), a, {"units": _units(col)})

    events_path = run / "events.csv"
    if events_path.is_file():
        ev = pd.read_csv(events_path)
        for col in ev.columns:
            name = "event_kind" if col == "event" else f"event_{col}"
            values = ev[col].to_numpy()
            if col == "event":
                values = values.astype(str)
            ds[name] = ("event", values, {"units": "1" if col == "event" else _units(col)})

    pvd = run / "vtk" / "fields.pvd"
    if pvd.is_file():
        frames = _pvd(pvd)
        if frames:
            arrays = [_read_vti(run / "vtk" / f) for _, f in frames]
            nx, ny, hx, hy = arrays[0]["_grid"]
            ds = ds.assign_coords(
                field_time=("field_time", np.array([t for t, _ in frames]), {"units": "s"}),
                x=("x", np.arange(nx) * hx, {"units": "um"}),
                y=("y", np.arange(ny) * hy, {"units": "um"}),
                component=("component", np.array(["x", "y"])),
            )
            names = [k for k in arrays[0] if not k.startswith("_")]
            for name in names:
                stack = np.stack([a[name] for a in arrays])
                if name == "velocity_um_s":
                    ds[name] = (
                        ("field_time", "y", "x", "component"),
                        stack[..., :2],
                        {"units": "um s-1"},
                    )
                else:
                    ds[name] = (("field_time", "y", "x"), stack, {"units": _units(name)})

    ds.attrs["run_directory"] = str(run.resolve())
    scen = run / "scenario.toml"
    if scen.is_file():
        ds.attrs["scenario_toml"] = scen.read_text()
    summ = run / "summary.json"
    if summ.is_file():
        text = summ.read_text()
        ds.attrs["summary_json"] = text
        try:
            ds.attrs["status"] = str(json.loads(text).get("status", ""))
        except ValueError:
            pass
    return ds
