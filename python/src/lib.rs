//! `biofilm_ib._core`: the library's scenario, simulation and sweeps for
//! Python. Thin: every rule (validation, output files, checkpoints, the run
//! loop, sweeps) is the library's own, so a run from Python writes what
//! `biofilm-ib run` writes. The Python package (`biofilm_ib/`) adds the
//! pandas, xarray, progress-bar and Dask layers on top.
//!
//! Units at this boundary are the files' units: µm, s, µm/s, dyn/cm².

use biofilm_ib::model::Model;
use biofilm_ib::run::output::{self, OutDirRefusal};
use biofilm_ib::run::{Advance, RunError, Simulation};
use biofilm_ib::scenario::{self, Scenario, ScenarioError as LibScenarioError, UM};
use biofilm_ib::studies::sweep::{self as sweeps, Part, Sweep};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

create_exception!(
    _core,
    ScenarioError,
    PyValueError,
    "A scenario key, value or file the library refuses; the message names the key, the value and why (the CLI's message)."
);
create_exception!(
    _core,
    BlowUpError,
    PyRuntimeError,
    "The solution blew up: when and where; the outputs written so far are kept."
);
create_exception!(
    _core,
    OutputError,
    PyOSError,
    "An output directory or file cannot be written (or would overwrite a user's files)."
);

fn scenario_err(e: LibScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

fn run_err(e: RunError) -> PyErr {
    match e {
        RunError::Scenario(s) => scenario_err(s),
        RunError::BlowUp(b) => BlowUpError::new_err(b.to_string()),
        RunError::Output(o) => OutputError::new_err(o.to_string()),
        e @ RunError::NothingToResume { .. } => PyValueError::new_err(e.to_string()),
    }
}

/// A Python value as the text `--set key=value` would take: what the CLI's
/// parser reads back as the same TOML value.
fn value_text(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            "true"
        } else {
            "false"
        }
        .into());
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(v.extract::<i64>()?.to_string());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return Ok(match x {
            x if x.is_nan() => "nan".into(),
            x if x.is_infinite() => if x > 0.0 { "inf" } else { "-inf" }.into(),
            x => format!("{x:?}"),
        });
    }
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>();
    }
    // numpy scalars and other numbers: integers by `__index__`, reals by
    // `__float__`
    if v.hasattr("__index__")? {
        return Ok(v.call_method0("__index__")?.extract::<i64>()?.to_string());
    }
    if v.hasattr("__float__")? && !v.hasattr("__len__")? {
        let f = v.call_method0("__float__")?;
        return value_text(&f);
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut parts = Vec::new();
        for item in v.try_iter()? {
            let item = item?;
            parts.push(if item.is_instance_of::<PyString>() {
                toml::Value::String(item.extract()?).to_string()
            } else {
                value_text(&item)?
            });
        }
        return Ok(format!("[{}]", parts.join(", ")));
    }
    Err(PyValueError::new_err(format!(
        "a scenario value is a bool, int, float, str or a list of them, not {}",
        v.get_type().name()?
    )))
}

/// A scenario: a preset or TOML text with `set` overrides, validated as
/// the CLI validates `--set`.
#[pyclass(name = "Scenario", module = "biofilm_ib._core", from_py_object)]
#[derive(Clone)]
struct PyScenario {
    /// The base TOML text.
    text: String,
    /// Where it came from (messages name it).
    origin: String,
    /// The overrides, as `--set` takes them.
    sets: Vec<String>,
    /// The scenario with the overrides applied.
    inner: Scenario,
    /// The file it was read from, if any (a run never writes over it).
    path: Option<PathBuf>,
}

impl PyScenario {
    fn build(text: String, origin: String, sets: Vec<String>) -> PyResult<Self> {
        let inner = Scenario::from_toml(&text, &origin, &sets).map_err(scenario_err)?;
        Ok(PyScenario {
            text,
            origin,
            sets,
            inner,
            path: None,
        })
    }
}

#[pymethods]
impl PyScenario {
    /// A preset by name (`presets()` lists them).
    #[staticmethod]
    fn from_preset(name: &str) -> PyResult<Self> {
        let p = scenario::preset(name).map_err(scenario_err)?;
        Self::build(p.toml.into(), format!("preset {}", p.name), Vec::new())
    }

    /// A scenario file (a path that exists, or a name ending in `.toml`) or
    /// TOML text.
    #[staticmethod]
    fn from_toml(source: &str) -> PyResult<Self> {
        let path = Path::new(source);
        let is_path = !source.contains('\n') && (source.ends_with(".toml") || path.is_file());
        if is_path {
            // the CLI's loader: its messages and its refusal of an empty file
            let inner = Scenario::load(source, &[]).map_err(scenario_err)?;
            let text = std::fs::read_to_string(path)
                .map_err(|e| scenario_err(LibScenarioError::Io(source.into(), e)))?;
            Ok(PyScenario {
                text,
                origin: source.into(),
                sets: Vec::new(),
                inner,
                path: Some(path.to_path_buf()),
            })
        } else {
            Self::build(source.into(), "<string>".into(), Vec::new())
        }
    }

    /// A copy with `key` set to `value` (checked now: a bad key or value
    /// raises `ScenarioError` with the CLI's message).
    fn with_value(&self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = value_text(value).map_err(|e| {
            Python::attach(|py| {
                ScenarioError::new_err(format!("invalid value for `{key}`: {}", e.value(py)))
            })
        })?;
        let mut sets = self.sets.clone();
        sets.push(format!("{key}={text}"));
        let mut next = Self::build(self.text.clone(), self.origin.clone(), sets)?;
        next.path = self.path.clone();
        Ok(next)
    }

    /// The overrides so far, as `--set` takes them.
    #[getter]
    fn sets(&self) -> Vec<String> {
        self.sets.clone()
    }

    /// Where the base text came from.
    #[getter]
    fn origin(&self) -> String {
        self.origin.clone()
    }

    /// The one-line description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Every key and value as TOML (what `biofilm-ib show` prints).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Every key as JSON text (the Python layer turns it into a dict).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The time step (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.inner.time.dt_s
    }

    /// The end time (s).
    #[getter]
    fn end_s(&self) -> f64 {
        self.inner.time.end_s
    }
}

/// A model with its outputs: the library's `Simulation`.
#[pyclass(name = "Simulation", module = "biofilm_ib._core")]
struct PySimulation {
    sim: Simulation,
    /// The fluid-step threads asked for (None: the CLI's automatic choice).
    threads: Option<usize>,
    /// Whether the last invocation finished (its summary is written).
    finished: bool,
    /// Why the run cannot go on (it blew up, or an output failed).
    dead: Option<String>,
    /// When Ctrl-C was last looked for.
    signals_checked: Instant,
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn set_threads(sim: &mut Simulation, threads: Option<usize>) -> PyResult<()> {
    let max = biofilm_ib::numerics::pool::MAX_THREADS;
    let n = match threads {
        Some(n) if n == 0 || n > max => {
            return Err(PyValueError::new_err(format!(
                "threads={n}: the fluid step runs on 1 to {max} threads"
            )))
        }
        Some(n) => n,
        None => Model::auto_threads(&sim.model.params.grid, cores()),
    };
    sim.model.set_threads(n);
    Ok(())
}

impl PySimulation {
    /// A new or resumed simulation, on `threads` fluid-step threads.
    fn wrap(mut sim: Simulation, threads: Option<usize>) -> PyResult<Self> {
        set_threads(&mut sim, threads)?;
        Ok(PySimulation {
            sim,
            threads,
            finished: false,
            dead: None,
            signals_checked: Instant::now(),
        })
    }

    /// Refuses to go on from a state that blew up (or whose outputs
    /// failed): that state is not worth stepping or saving.
    fn alive(&self) -> PyResult<()> {
        match &self.dead {
            None => Ok(()),
            Some(why) => Err(PyRuntimeError::new_err(format!(
                "this simulation stopped ({why}); it cannot go on from that state: Simulation.resume(dir) continues from the run's last checkpoint"
            ))),
        }
    }

    fn end_step(&self) -> u64 {
        self.sim.scenario.end_step()
    }

    /// Continues a finished run in its own directory to `end_s` exactly as
    /// `biofilm-ib resume DIR --end-s END` would: from the checkpoint its
    /// end wrote, its rows after the checkpoint dropped.
    fn reopen_to(&mut self, end_s: f64) -> PyResult<()> {
        let dir = self.sim.dir().map(Path::to_path_buf);
        match dir {
            Some(d) => {
                let sets = vec![format!("time.end_s={end_s:e}")];
                let mut sim = Simulation::resume(&d, &sets).map_err(run_err)?;
                set_threads(&mut sim, self.threads)?;
                self.sim = sim;
            }
            None => self.sim.set_end(end_s).map_err(run_err)?,
        }
        self.finished = false;
        Ok(())
    }
}

#[pymethods]
impl PySimulation {
    /// `Simulation(scenario, out=None, force=False, threads=None)`: builds
    /// the model; with `out`, the run's files are created there, which must
    /// be a new or empty directory unless `force` (then an earlier run's
    /// outputs are removed, anything else kept, as `run --force` does).
    #[new]
    #[pyo3(signature = (scenario, out=None, force=false, threads=None, strict=false))]
    fn new(
        py: Python<'_>,
        scenario: &PyScenario,
        out: Option<PathBuf>,
        force: bool,
        threads: Option<usize>,
        strict: bool,
    ) -> PyResult<Self> {
        let sc = scenario.inner.clone();
        let model = Model::from_scenario(&sc).map_err(scenario_err)?;
        let dt = sc.time.dt_s;
        for (what, limit) in model.stability_limits() {
            if dt > limit {
                let msg = format!(
                    "time.dt_s = {dt:e} exceeds the stability estimate {limit:.3e} s of the {what}; the run may blow up"
                );
                if strict {
                    return Err(PyValueError::new_err(format!("{msg} (strict=True)")));
                }
                let warning = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
                PyErr::warn(
                    py,
                    &warning,
                    &std::ffi::CString::new(msg).expect("no NUL"),
                    2,
                )?;
            }
        }
        if let (Some(d), Some(p)) = (&out, &scenario.path) {
            // the run writes its resolved scenario.toml into out: never over
            // the file the scenario was read from
            if let (Ok(a), Ok(b)) = (p.canonicalize(), d.join("scenario.toml").canonicalize()) {
                if a == b {
                    return Err(OutputError::new_err(format!(
                        "out={}: the run writes its resolved scenario.toml there, over the scenario file {} it was read from; choose another output directory",
                        d.display(),
                        p.display()
                    )));
                }
            }
        }
        if let Some(d) = &out {
            match output::check_out_dir(d) {
                Err(OutDirRefusal::NotEmpty) if force => {
                    let kept = output::clear_run_outputs(d)
                        .map_err(|e| OutputError::new_err(e.to_string()))?;
                    if !kept.is_empty() {
                        let names: Vec<String> =
                            kept.iter().take(3).map(|p| p.display().to_string()).collect();
                        let msg = format!(
                            "force=True: the earlier run's outputs in {} were removed; {} left as {} ({})",
                            d.display(),
                            output::plural(kept.len(), "other entry").replace("entrys", "entries"),
                            if kept.len() == 1 { "it is" } else { "they are" },
                            names.join(", ")
                        );
                        let warning = py.get_type::<pyo3::exceptions::PyUserWarning>();
                        PyErr::warn(py, &warning, &std::ffi::CString::new(msg).expect("no NUL"), 2)?;
                    }
                }
                Err(OutDirRefusal::NotEmpty) => {
                    return Err(OutputError::new_err(format!(
                        "out={}: the directory exists and is not empty (use force=True to write into it, or Simulation.resume to continue a run)",
                        d.display()
                    )))
                }
                Err(r) => return Err(OutputError::new_err(format!("out={}: {r}", d.display()))),
                Ok(()) => {}
            }
        }
        let sim = Simulation::from_model(model, sc, out.as_deref()).map_err(run_err)?;
        Self::wrap(sim, threads)
    }

    /// `Simulation.resume(dir, end_s=None)`: the run in `dir` continued from
    /// its checkpoint, as `biofilm-ib resume` continues it.
    #[staticmethod]
    #[pyo3(signature = (dir, end_s=None, threads=None))]
    fn resume(dir: PathBuf, end_s: Option<f64>, threads: Option<usize>) -> PyResult<Self> {
        let sets: Vec<String> = end_s
            .map(|t| format!("time.end_s={t:e}"))
            .into_iter()
            .collect();
        let sim = Simulation::resume(&dir, &sets).map_err(run_err)?;
        Self::wrap(sim, threads)
    }

    /// The step the next `advance` runs to, for a run to `end_s` (s) or
    /// `steps` more steps (else the scenario's end). Before the first step
    /// the scenario's end becomes the one asked (as `run --end-s` or
    /// `--steps` set it, written into scenario.toml) unless `keep_end`; later,
    /// an end past the scenario's moves it (a finished run with files is
    /// continued from its checkpoint as `resume --end-s` would).
    #[pyo3(signature = (end_s=None, steps=None, keep_end=false))]
    fn prepare(&mut self, end_s: Option<f64>, steps: Option<u64>, keep_end: bool) -> PyResult<u64> {
        self.alive()?;
        let dt = self.sim.model.params.dt;
        let now = self.sim.model.state.step;
        if let Some(t) = end_s {
            if !(t.is_finite() && t > 0.0) {
                return Err(PyValueError::new_err(format!(
                    "end_s={t}: must be a positive finite time (s)"
                )));
            }
        }
        if steps == Some(0) {
            return Err(PyValueError::new_err(
                "steps=0: a run takes at least one step",
            ));
        }
        let end_time = match (end_s, steps) {
            (Some(_), Some(_)) => {
                return Err(PyValueError::new_err("give end_s or steps, not both"));
            }
            (Some(t), None) => Some(t),
            (None, Some(n)) => Some((now + n) as f64 * dt),
            (None, None) => None,
        };
        let fresh = now == 0 && !self.sim.is_paused() && !self.finished;
        match end_time {
            None => {}
            Some(t) if fresh && !keep_end => {
                self.sim.set_end(t).map_err(run_err)?;
            }
            Some(t) => {
                let target = (t / dt).round() as u64;
                if target <= now {
                    return Err(PyValueError::new_err(format!(
                        "the run is at step {now} (t = {} s): end_s must be later",
                        output::format_time(now as f64 * dt, dt)
                    )));
                }
                if target > self.end_step() {
                    if self.finished {
                        self.reopen_to(t)?;
                    } else {
                        self.sim.set_end(t).map_err(run_err)?;
                    }
                }
                return Ok(target);
            }
        }
        let end = self.end_step();
        if end <= self.sim.model.state.step {
            return Err(PyValueError::new_err(format!(
                "the run is at its end (step {end}, t = {} s): give a later end_s to go on",
                output::format_time(end as f64 * dt, dt)
            )));
        }
        Ok(end)
    }

    /// Steps to `until` (≤ the end): the GIL is released while stepping
    /// and Ctrl-C is looked for every 0.1 s; it stops the run at a step
    /// boundary as the CLI's Ctrl-C does (checkpoint written) and raises
    /// `KeyboardInterrupt`. Returns "paused" or "completed"; a blow-up
    /// raises `BlowUpError` (outputs kept).
    fn advance(&mut self, py: Python<'_>, until: u64) -> PyResult<&'static str> {
        self.alive()?;
        let end = self.end_step();
        let sim = &mut self.sim;
        let mut signal: Option<PyErr> = None;
        let stop = sim.stop.clone();
        stop.store(false, Ordering::Relaxed);
        let checked = &mut self.signals_checked;
        let result = py.detach(|| {
            sim.advance(end, until, &mut |_| {
                if signal.is_none() && checked.elapsed() > Duration::from_millis(100) {
                    *checked = Instant::now();
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        signal = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                }
            })
        });
        self.sim.stop.store(false, Ordering::Relaxed);
        match result {
            Ok(Advance::Paused) => Ok("paused"),
            Ok(Advance::Finished(s)) => match signal {
                // stopped as the CLI's Ctrl-C stops: the state is intact and
                // a later run goes on from it
                Some(e) => Err(e),
                None => {
                    self.finished = true;
                    Ok(if s.status == "completed" {
                        "completed"
                    } else {
                        "interrupted"
                    })
                }
            },
            Err(e) => {
                let err = run_err(e);
                self.dead = Some(err.to_string());
                Err(err)
            }
        }
    }

    /// After an interruption between `advance` calls (Ctrl-C in Python
    /// code, a callback): what the CLI's Ctrl-C writes — a checkpoint, the
    /// summary `interrupted`. Nothing when no invocation is in progress.
    fn stop_here(&mut self) -> PyResult<bool> {
        self.alive()?;
        match self.sim.stop_here() {
            Ok(s) => Ok(s.is_some()),
            Err(e) => {
                let err = run_err(e);
                self.dead = Some(err.to_string());
                Err(err)
            }
        }
    }

    /// Writes the state as a checkpoint into `dir` (default: the run's own
    /// directory): `Simulation.resume(dir)` and `biofilm-ib resume dir`
    /// continue from it bit for bit.
    #[pyo3(signature = (dir=None))]
    fn checkpoint(&mut self, dir: Option<PathBuf>) -> PyResult<PathBuf> {
        self.alive()?;
        let d = match dir.or_else(|| self.sim.dir().map(Path::to_path_buf)) {
            Some(d) => d,
            None => {
                return Err(PyValueError::new_err(
                    "checkpoint(): this simulation writes no output directory; name one",
                ))
            }
        };
        self.sim.checkpoint_into(&d).map_err(run_err)?;
        Ok(d)
    }

    /// Steps taken.
    #[getter]
    fn step(&self) -> u64 {
        self.sim.model.state.step
    }

    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.sim.model.time()
    }

    /// The time step (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.sim.model.params.dt
    }

    /// The run's end time (s).
    #[getter]
    fn end_s(&self) -> f64 {
        self.sim.scenario.time.end_s
    }

    /// The run's end step.
    #[getter]
    fn end_step_(&self) -> u64 {
        self.end_step()
    }

    /// The output directory, if any.
    #[getter]
    fn out(&self) -> Option<PathBuf> {
        self.sim.dir().map(Path::to_path_buf)
    }

    /// The resolved scenario as TOML (what the run writes as scenario.toml).
    fn scenario_toml(&self) -> String {
        biofilm_ib::run::resolved_toml(&self.sim.model, &self.sim.scenario)
    }

    /// (nx, ny, hx_um, hy_um): nodes and mesh widths; node (i, j) lies at
    /// (i·hx, j·hy).
    #[getter]
    fn grid(&self) -> (usize, usize, f64, f64) {
        let g = self.sim.model.params.grid;
        (g.nx, g.ny, g.hx / UM, g.hy / UM)
    }

    /// Cells in the channel now.
    #[getter]
    fn n_cells(&self) -> usize {
        self.sim.model.state.cells.len()
    }

    /// Fluid-step threads.
    #[getter]
    fn threads(&self) -> usize {
        self.sim.model.threads()
    }

    /// The fluid velocity (µm/s), shape (ny, nx, 2): one pass converts the
    /// state's two CGS planes, and the array is handed to numpy without
    /// another copy.
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.sim.model.params.grid;
        let (u, v) = (&self.sim.model.state.u, &self.sim.model.state.v);
        let mut data = Vec::with_capacity(2 * g.len());
        for k in 0..g.len() {
            data.push(u[k] / UM);
            data.push(v[k] / UM);
        }
        Ok(PyArray1::from_vec(py, data)
            .reshape([g.ny, g.nx, 2])?
            .into_any())
    }

    /// The substrate concentration (dimensionless, 0 off the channel),
    /// shape (ny, nx); None without substrate.
    fn substrate<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let g = self.sim.model.params.grid;
        let c = &self.sim.model.state.c;
        if c.is_empty() {
            return Ok(None);
        }
        Ok(Some(
            PyArray1::from_slice(py, c)
                .reshape([g.ny, g.nx])?
                .into_any(),
        ))
    }

    /// The pressure (dyn/cm², mean zero), shape (ny, nx): recovered from the
    /// last step's velocity as the ParaView frames' pressure is.
    fn pressure<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.sim.model.params.grid;
        let mut p = vec![0.0; g.len()];
        self.sim.model.pressure(&mut p);
        Ok(PyArray1::from_vec(py, p).reshape([g.ny, g.nx])?.into_any())
    }

    /// The cells now as the columns of cells.csv (a dict of lists).
    fn cells_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let rows = output::cell_rows(&self.sim.model);
        let d = PyDict::new(py);
        let step = self.sim.model.state.step;
        let t = self.sim.model.time();
        d.set_item("step", vec![step; rows.len()])?;
        d.set_item("time_s", vec![t; rows.len()])?;
        d.set_item("id", rows.iter().map(|r| r.id).collect::<Vec<_>>())?;
        d.set_item("x_um", rows.iter().map(|r| r.x_um).collect::<Vec<_>>())?;
        d.set_item("y_um", rows.iter().map(|r| r.y_um).collect::<Vec<_>>())?;
        d.set_item(
            "motile",
            rows.iter().map(|r| u32::from(r.motile)).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "n_links",
            rows.iter().map(|r| r.n_links).collect::<Vec<_>>(),
        )?;
        d.set_item(
            "wall_links",
            rows.iter().map(|r| r.wall_links).collect::<Vec<_>>(),
        )?;
        Ok(d)
    }

    /// Every immersed-boundary point (walls, then cells) as columns:
    /// structure ("wall" or "cell"), owner (wall index or cell id), index
    /// along it, x_um, y_um (not wrapped).
    fn points_columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let st = &self.sim.model.state;
        let (mut kind, mut owner, mut index, mut x, mut y) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (w, wall) in st.walls.iter().enumerate() {
            for (k, p) in wall.points.iter().enumerate() {
                kind.push("wall");
                owner.push(w as u64);
                index.push(k);
                x.push(p[0] / UM);
                y.push(p[1] / UM);
            }
        }
        for c in &st.cells {
            for (k, p) in c.ring.points.iter().enumerate() {
                kind.push("cell");
                owner.push(c.id);
                index.push(k);
                x.push(p[0] / UM);
                y.push(p[1] / UM);
            }
        }
        let d = PyDict::new(py);
        d.set_item("structure", kind)?;
        d.set_item("owner", owner)?;
        d.set_item("index", index)?;
        d.set_item("x_um", x)?;
        d.set_item("y_um", y)?;
        Ok(d)
    }

    /// The diagnostics now, as a row of diagnostics.csv (JSON text).
    fn diagnostics_json(&self) -> PyResult<String> {
        let speed = self
            .sim
            .model
            .check_fluid()
            .map_err(|b| BlowUpError::new_err(b.to_string()))?;
        let d = output::Diagnostics::of(&self.sim.model, speed);
        serde_json::to_string(&d).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Stability estimates (what, Δt bound in s) the CLI warns about.
    fn stability_limits(&self) -> Vec<(&'static str, f64)> {
        self.sim.model.stability_limits()
    }
}

/// (name, description) of every preset.
#[pyfunction]
fn presets() -> PyResult<Vec<(String, String)>> {
    scenario::PRESETS
        .iter()
        .map(|p| {
            let sc = Scenario::from_toml(p.toml, p.name, &[]).map_err(scenario_err)?;
            Ok((p.name.to_string(), sc.description))
        })
        .collect()
}

/// JSON text of TOML text (a sweep file read into a dict, on every
/// Python ≥ 3.9, which `tomllib` is not).
#[pyfunction]
fn json_from_toml(text: &str, origin: &str) -> PyResult<String> {
    let v: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ScenarioError::new_err(format!("{origin}: {e}")))?;
    serde_json::to_string(&v).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// TOML text of a JSON object (a sweep given as a dict).
#[pyfunction]
fn toml_from_json(json: &str) -> PyResult<String> {
    let v: toml::Value =
        serde_json::from_str(json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::to_string(&v).map_err(|e| PyValueError::new_err(e.to_string()))
}

fn load_sweep(text: &str, origin: &str, dir: &Path) -> PyResult<Sweep> {
    Sweep::from_toml(text, origin, dir).map_err(|e| ScenarioError::new_err(e.to_string()))
}

/// Runs in the sweep: points × seeds.
#[pyfunction]
fn sweep_runs(text: &str, origin: &str, dir: PathBuf) -> PyResult<usize> {
    Ok(load_sweep(text, origin, &dir)?.n_runs())
}

/// Runs the `k`-th of `n` shares of a sweep into `out` (`sweep --shard
/// k/n`), the GIL released; returns (total, skipped, ran, failed) of the
/// share.
#[pyfunction]
#[pyo3(signature = (text, origin, dir, out, k, n, force=false, jobs=1))]
#[allow(clippy::too_many_arguments)]
fn sweep_shard(
    py: Python<'_>,
    text: &str,
    origin: &str,
    dir: PathBuf,
    out: PathBuf,
    k: usize,
    n: usize,
    force: bool,
    jobs: usize,
) -> PyResult<(usize, usize, usize, usize)> {
    let sw = load_sweep(text, origin, &dir)?;
    if !(1..=n).contains(&k) {
        return Err(PyValueError::new_err(format!("shard {k}/{n}: K is 1 to N")));
    }
    let opts = sweeps::Options {
        jobs: jobs.max(1),
        part: Part::Shard { k, n },
        force,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let mut signal = None;
    let r = py
        .detach(|| {
            std::thread::scope(|scope| {
                let runs = scope.spawn(|| sweeps::run(&sw, &out, &opts, &|_, _| {}));
                // Ctrl-C: the runs in flight are abandoned (redone next
                // time), as the CLI's sweep does
                while !runs.is_finished() {
                    std::thread::sleep(Duration::from_millis(100));
                    if signal.is_none() {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            signal = Some(e);
                            opts.stop.store(true, Ordering::Relaxed);
                        }
                    }
                }
                runs.join().expect("the sweep's thread does not panic")
            })
        })
        .map_err(|e| OutputError::new_err(e.to_string()))?;
    if let Some(e) = signal {
        return Err(e);
    }
    Ok((r.total, r.skipped, r.ran, r.failed))
}

/// The runs of a sweep in `out` not yet finished (indices in (point, seed)
/// order).
#[pyfunction]
fn sweep_pending(text: &str, origin: &str, dir: PathBuf, out: PathBuf) -> PyResult<Vec<usize>> {
    let sw = load_sweep(text, origin, &dir)?;
    Ok(sweeps::pending(&sw, &out))
}

/// Builds results.csv, summary.csv and the plots from the runs in `out`
/// (`sweep --merge`); returns (total, finished, failed).
#[pyfunction]
fn sweep_merge(
    py: Python<'_>,
    text: &str,
    origin: &str,
    dir: PathBuf,
    out: PathBuf,
) -> PyResult<(usize, usize, usize)> {
    let sw = load_sweep(text, origin, &dir)?;
    let opts = sweeps::Options {
        jobs: 1,
        part: Part::Merge,
        force: false,
        stop: Arc::new(AtomicBool::new(false)),
    };
    let r = py
        .detach(|| sweeps::run(&sw, &out, &opts, &|_, _| {}))
        .map_err(|e| OutputError::new_err(e.to_string()))?;
    let finished = r.records.iter().filter(|x| x.is_some()).count();
    Ok((r.total, finished, r.failed))
}

/// The core's effective clock (GHz), read as the benchmarks read it
/// (`biofilm_ib::studies::bench::effective_clock_ghz`), to print beside a
/// wall time.
#[pyfunction]
fn effective_clock_ghz() -> f64 {
    biofilm_ib::studies::bench::effective_clock_ghz(20_000_000)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // The library's warnings (e.g. a picture time past the end) on stderr,
    // as the CLI prints them; BIOFILM_LOG sets the level as for the CLI.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("BIOFILM_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_target(false)
        .try_init();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("BlowUpError", py.get_type::<BlowUpError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimulation>()?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(toml_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(json_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_runs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_shard, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_pending, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_merge, m)?)?;
    m.add_function(wrap_pyfunction!(effective_clock_ghz, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
