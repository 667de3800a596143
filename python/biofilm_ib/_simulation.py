"""Scenario and Simulation: the library's own, with pandas and numpy at the edge.

Every rule — validation and its messages, the output files, checkpoints,
resume — is the Rust library's, so a run from Python writes what
``biofilm-ib run`` writes, byte for byte (apart from wall times in
summary.json). Units are the files' units: µm, s, µm/s, dyn/cm².
"""

from __future__ import annotations

import json
import os
import sys
import time as _time
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _core

PathLike = Union[str, "os.PathLike[str]"]


def presets() -> list:
    """The names of the presets (``biofilm-ib presets``), in order."""
    return [name for name, _ in _core.presets()]


def preset_descriptions() -> dict:
    """Preset name → one-line description."""
    return dict(_core.presets())


def _plain(value):
    """numpy scalars (and lists of them) as Python's own values."""
    if type(value).__module__ == "numpy" and hasattr(value, "item"):
        return value.item() if getattr(value, "ndim", 0) == 0 else value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _dotted(tree: dict, prefix: str = "") -> list:
    """Every dotted key of a nested dict."""
    keys = []
    for k, v in tree.items():
        name = f"{prefix}{k}"
        keys.append(name)
        if isinstance(v, dict):
            keys.extend(_dotted(v, name + "."))
    return keys


class Scenario:
    """A scenario: a preset or a TOML file/text, with overrides.

    ``set`` checks each override at once, as the CLI checks ``--set``: a bad
    key or value raises :class:`ScenarioError` with the CLI's message.
    """

    def __init__(self, core: "_core.Scenario"):
        self._core = core

    @classmethod
    def from_preset(cls, name: str) -> "Scenario":
        """A preset by name (:func:`presets` lists them)."""
        return cls(_core.Scenario.from_preset(name))

    @classmethod
    def from_toml(cls, source: PathLike) -> "Scenario":
        """A scenario file (a path) or TOML text."""
        return cls(_core.Scenario.from_toml(os.fspath(source)))

    def set(self, key: str, value: Any) -> "Scenario":
        """Sets ``key`` (``section.key``) to ``value`` (bool, int, float, str
        or a list of them; numpy scalars are taken as their Python values)
        and returns the scenario, so that sets chain."""
        self._core = self._core.with_value(key, _plain(value))
        return self

    def copy(self) -> "Scenario":
        return Scenario(self._core)

    def to_toml(self) -> str:
        """Every key and value as TOML (``biofilm-ib show``)."""
        return self._core.to_toml()

    def to_dict(self) -> dict:
        """Every key and value as a nested dict."""
        return json.loads(self._core.to_json())

    def __getitem__(self, key: str) -> Any:
        tree = self.to_dict()
        node: Any = tree
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                import difflib

                near = difflib.get_close_matches(key, _dotted(tree), n=3)
                hint = f"; did you mean {' or '.join(near)}?" if near else ""
                raise KeyError(f"no scenario key {key!r}{hint}")
            node = node[part]
        return node

    @property
    def sets(self) -> list:
        """The overrides so far, as ``--set`` takes them."""
        return list(self._core.sets)

    @property
    def description(self) -> str:
        return self._core.description

    @property
    def dt_s(self) -> float:
        return self._core.dt_s

    @property
    def end_s(self) -> float:
        return self._core.end_s

    def __repr__(self) -> str:
        sets = " ".join(self.sets)
        return f"Scenario({self._core.origin}{' with ' + sets if sets else ''})"


def _cells(n: int) -> str:
    return f"{n} cell{'' if n == 1 else 's'}"


def _clock(seconds: float) -> str:
    """h:mm:ss."""
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class _Progress:
    """A progress bar: tqdm's where it is installed, else one line on stderr."""

    def __init__(self, first: int, target: int, dt: float):
        self.first, self.target, self.dt = first, target, dt
        self.total = max(target - first, 1)
        self.chunk = max(self.total // 100, 1)
        self.start = _time.monotonic()
        try:
            from tqdm.auto import tqdm  # type: ignore

            self.bar = tqdm(total=self.total, unit="step", unit_scale=True)
        except ImportError:
            self.bar = None
        self.shown = first
        self.last_pct = -1.0

    def update(self, step: int, n_cells: int) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"t = {step * self.dt:.6g} s, {_cells(n_cells)}", refresh=False)
            self.bar.update(step - self.shown)
        else:
            done = step - self.first
            elapsed = _time.monotonic() - self.start
            rate = done / max(elapsed, 1e-9)
            pct = 100 * done / self.total
            # on a terminal every update, redrawn; to a file or pipe a line
            # every tenth of the run
            tty = sys.stderr.isatty()
            if not tty and int(pct // 10) == int(self.last_pct // 10) and step < self.target:
                self.shown = step
                return
            self.last_pct = pct
            left = (self.target - step) / max(rate, 1e-9)
            sys.stderr.write(
                f"{chr(13) if tty else ''}{pct:5.1f}%  t = {step * self.dt:.6g} of "
                f"{self.target * self.dt:.6g} s, {_cells(n_cells)}, {rate:.0f} steps/s, "
                f"{_clock(elapsed)} elapsed, {_clock(left)} left{'' if tty else chr(10)}"
            )
            sys.stderr.flush()
        self.shown = step

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif sys.stderr.isatty():
            sys.stderr.write("\n")
            sys.stderr.flush()


class Simulation:
    """A model with its outputs (the library's ``Simulation``).

    ``Simulation(scenario, out=None)`` builds the model of a :class:`Scenario`
    (or a preset name or scenario file, as ``biofilm-ib run`` takes them); with ``out`` the run's
    files go there — a new or empty directory, unless ``force=True`` (then
    an earlier run's outputs are removed and anything else is kept, as
    ``run --force`` does). ``threads`` is the fluid step's threads (default:
    the CLI's automatic choice); ``strict=True`` refuses a time step beyond
    the stability estimate, which otherwise warns.
    """

    def __init__(
        self,
        scenario: Union[Scenario, str, "os.PathLike[str]"],
        out: Optional[PathLike] = None,
        *,
        force: bool = False,
        threads: Optional[int] = None,
        strict: bool = False,
    ):
        if isinstance(scenario, (str, os.PathLike)):
            # a preset name, or a scenario file, as `biofilm-ib run` takes them
            name = os.fspath(scenario)
            is_file = name.endswith(".toml") or os.path.isfile(name)
            scenario = Scenario.from_toml(name) if is_file else Scenario.from_preset(name)
        self._core = _core.Simulation(
            scenario._core,
            out=None if out is None else os.fspath(out),
            force=force,
            threads=threads,
            strict=strict,
        )

    @classmethod
    def resume(
        cls, path: PathLike, end_s: Optional[float] = None, *, threads: Optional[int] = None
    ) -> "Simulation":
        """The run in ``path`` (a run directory, or one written by
        :meth:`checkpoint`) continued from its checkpoint, as ``biofilm-ib
        resume`` continues it; ``end_s`` moves its end."""
        sim = cls.__new__(cls)
        sim._core = _core.Simulation.resume(os.fspath(path), end_s=end_s, threads=threads)
        return sim

    # ----------------------------------------------------------------- running

    def run(
        self,
        end_s: Optional[float] = None,
        steps: Optional[int] = None,
        *,
        progress: bool = True,
        callback: Optional[Callable[["Simulation"], Any]] = None,
        every_steps: Optional[int] = None,
        every_s: Optional[float] = None,
    ) -> str:
        """Runs to ``end_s`` (s, simulated) or for ``steps`` more steps, else
        to the scenario's end.

        Before the first step, ``end_s`` / ``steps`` become the run's end, as
        ``run --end-s`` / ``--steps`` do. Later, an ``end_s`` short of the end
        pauses there (call ``run`` again to go on: the same rows, the same
        bits) and one past it moves the end (``resume --end-s``).

        ``callback(sim)`` is called every ``every_steps`` steps or every
        ``every_s`` simulated seconds. Ctrl-C stops at a step boundary,
        writes a checkpoint as the CLI does and raises ``KeyboardInterrupt``;
        the state is intact and ``run`` goes on from there. A blow-up raises
        :class:`BlowUpError` with when and where; the outputs are kept.

        Returns ``"completed"`` at the end, ``"paused"`` short of it.
        """
        target = self._core.prepare(end_s, steps)
        period = self._period(callback, every_steps, every_s)
        bar = _Progress(self.iteration, target, self.dt_s) if progress else None
        status = "paused"
        try:
            while self.iteration < target:
                nxt = target
                if period:
                    nxt = min(nxt, (self.iteration // period + 1) * period)
                if bar is not None:
                    nxt = min(nxt, self.iteration + bar.chunk)
                status = self._core.advance(nxt)
                if bar is not None:
                    bar.update(self.iteration, self._core.n_cells)
                if period and self.iteration % period == 0 and callback is not None:
                    callback(self)
        except KeyboardInterrupt:
            # Ctrl-C between two pieces of the run (in the progress bar or a
            # callback): stop here as the CLI stops — checkpoint, summary
            self._core.stop_here()
            raise
        finally:
            if bar is not None:
                bar.close()
        return status

    def _period(self, callback, every_steps, every_s) -> Optional[int]:
        if callback is None:
            if every_steps is not None or every_s is not None:
                raise ValueError("every_steps / every_s need a callback")
            return None
        if (every_steps is None) == (every_s is None):
            raise ValueError("a callback needs every_steps or every_s (one of them)")
        if every_s is not None:
            if not (every_s > 0 and np.isfinite(every_s)):
                raise ValueError(f"every_s={every_s}: must be a positive time (s)")
            period = round(every_s / self.dt_s)
            if period < 1 or abs(period * self.dt_s - every_s) > 1e-9 * every_s:
                raise ValueError(
                    f"every_s={every_s}: must be a whole number of time steps "
                    f"(Δt = {self.dt_s:g} s)"
                )
            return period
        if int(every_steps) < 1:
            raise ValueError(f"every_steps={every_steps}: must be at least 1")
        return int(every_steps)

    def step(self) -> None:
        """One time step (the end of the run is kept; past it, moved)."""
        target = self._core.prepare(steps=1, keep_end=True)
        self._core.advance(target)

    def checkpoint(self, path: Optional[PathLike] = None) -> Path:
        """Writes the state as a checkpoint into ``path`` (default: the run's
        own directory; elsewhere a new or empty directory, which then holds
        the resolved scenario and the checkpoint). :meth:`resume` and
        ``biofilm-ib resume`` continue from it bit for bit."""
        return Path(self._core.checkpoint(None if path is None else os.fspath(path)))

    # ------------------------------------------------------------------ state

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._core.time

    @property
    def iteration(self) -> int:
        """Steps taken."""
        return self._core.step

    @property
    def dt_s(self) -> float:
        """The time step (s)."""
        return self._core.dt_s

    @property
    def end_s(self) -> float:
        """The run's end time (s)."""
        return self._core.end_s

    @property
    def out(self) -> Optional[Path]:
        """The output directory, if any."""
        o = self._core.out
        return None if o is None else Path(o)

    @property
    def scenario_toml(self) -> str:
        """The resolved scenario (what the run writes as scenario.toml)."""
        return self._core.scenario_toml()

    @property
    def grid(self) -> dict:
        """nx, ny and the mesh widths hx_um, hy_um; node (i, j) lies at
        (i·hx, j·hy)."""
        nx, ny, hx, hy = self._core.grid
        return {"nx": nx, "ny": ny, "hx_um": hx, "hy_um": hy}

    @property
    def x_um(self) -> np.ndarray:
        """The nodes' x (µm), length nx."""
        g = self.grid
        return np.arange(g["nx"]) * g["hx_um"]

    @property
    def y_um(self) -> np.ndarray:
        """The nodes' y (µm), length ny."""
        g = self.grid
        return np.arange(g["ny"]) * g["hy_um"]

    @property
    def cells(self):
        """The cells now: a pandas DataFrame of cells.csv's columns."""
        import pandas as pd

        return pd.DataFrame(self._core.cells_columns())

    def points(self):
        """Every immersed-boundary point (walls, then cells): a DataFrame
        with structure ("wall"/"cell"), owner (wall index or cell id), index,
        x_um, y_um."""
        import pandas as pd

        return pd.DataFrame(self._core.points_columns())

    def velocity(self) -> np.ndarray:
        """The fluid velocity (µm/s), shape (ny, nx, 2): [..., 0] is u, [..., 1] v."""
        return self._core.velocity()

    def substrate(self) -> Optional[np.ndarray]:
        """The substrate concentration (0 to 1), shape (ny, nx); None without substrate."""
        return self._core.substrate()

    def pressure(self) -> np.ndarray:
        """The pressure (dyn/cm², mean zero), shape (ny, nx), recovered from
        the last step as the ParaView frames' pressure is: zero before the
        first step and right after a resume (the checkpoint holds no
        pressure), until one step has been taken."""
        return self._core.pressure()

    def diagnostics(self) -> dict:
        """The diagnostics now: one row of diagnostics.csv as a dict."""
        return json.loads(self._core.diagnostics_json())

    @property
    def threads(self) -> int:
        return self._core.threads

    def __repr__(self) -> str:
        return (
            f"Simulation(t = {self.time:.6g} s of {self.end_s:.6g} s, step {self.iteration}, "
            f"{_cells(self._core.n_cells)}, out={self.out})"
        )
