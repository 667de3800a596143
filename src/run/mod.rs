//! The run layer: [`Simulation`] — a model with its output schedule and
//! files, the loop that steps it, checkpoints and `resume` — and the
//! writers below it: [`output`] (CSV, summary, checkpoint, ParaView) and
//! [`render`] (frames and diagnostics figures).

pub mod output;
pub mod render;
pub mod schedule;

pub use schedule::Schedule;

use crate::model::{BlowUp, Model, Stage};
use crate::scenario::{Scenario, ScenarioError};
use serde::Serialize;
use std::time::Instant;

/// Why a run stopped early, or could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad input.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The solution blew up; outputs written so far are kept.
    #[error(transparent)]
    BlowUp(#[from] BlowUp),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] crate::run::output::OutputError),
    /// `resume` of a run that has already reached its end time: nothing is
    /// run and no file is touched.
    #[error("the run is already at step {step} (t = {time_s} s), not before the end time {end_s} s: nothing to run, no file changed; give a later end time (`--end-s`) to extend it")]
    NothingToResume {
        /// The checkpoint's step.
        step: u64,
        /// The checkpoint's time (s), to the precision of Δt.
        time_s: String,
        /// The end time asked for (s).
        end_s: String,
    },
}

/// Final figures of a run, written as `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// `completed`, `interrupted` or `blew_up`.
    pub status: String,
    /// The blow-up message, if any.
    pub message: Option<String>,
    /// Grid size `[nx, ny]`.
    pub grid: [usize; 2],
    /// Time step (s).
    pub dt_s: f64,
    /// Steps of the run from t = 0 to `final_step` (a resumed run counts its
    /// earlier invocations too).
    pub steps: u64,
    /// Steps taken in this invocation (differs from `steps` after `resume`).
    pub steps_this_invocation: u64,
    /// The checkpoint step this invocation resumed from (`null`: it started
    /// at t = 0).
    pub resumed_from_step: Option<u64>,
    /// The step reached.
    pub final_step: u64,
    /// Simulated time (s).
    pub simulated_time_s: f64,
    /// Wall-clock time of this invocation's stepping loop, outputs
    /// included (s).
    pub wall_s: f64,
    /// Wall-clock microseconds per step of this invocation.
    pub us_per_step: f64,
    /// Lagrangian points at the end.
    pub n_points: usize,
    /// Points per cell ring.
    pub ring_points: usize,
    /// Points per wall.
    pub wall_points: Vec<usize>,
    /// The last diagnostics row.
    pub last: crate::run::output::Diagnostics,
    /// Microseconds per step of each stage.
    pub stage_us_per_step: std::collections::BTreeMap<String, f64>,
    /// Threads of the fluid step (1: serial; the results are the same).
    pub fluid_threads: usize,
}

/// The output schedules of a scenario: diagnostics and cell rows,
/// checkpoints, ParaView frames, pictures (`output.png_interval_s` and the
/// explicit `output.png_times_s`, with a warning for times past the end).
fn schedules(scenario: &Scenario) -> [Schedule; 4] {
    let (o, dt) = (&scenario.output, scenario.time.dt_s);
    if let Some(t) = o.png_times_s.iter().find(|&&t| t > scenario.time.end_s) {
        tracing::warn!(
            "output.png_times_s: {t} s lies beyond time.end_s = {} s and is not drawn",
            scenario.time.end_s
        );
    }
    [
        Schedule::every(o.interval_s, dt),
        Schedule::every_opt(o.checkpoint_interval_s, dt),
        Schedule::every_opt(o.vtk_interval_s, dt),
        Schedule::every_opt(o.png_interval_s, dt).or(Schedule::at(&o.png_times_s, dt)),
    ]
}

/// The scenario as a run writes it into `scenario.toml`: every key, the
/// automatic choices resolved. The ring point count is written as the
/// number used (the same ring); a wall's automatic `points = 0` stays 0,
/// since an explicit count spaces the points along a polyline differently,
/// and the count used is written beside it as a comment.
pub fn resolved_toml(model: &Model, scenario: &Scenario) -> String {
    let mut sc = scenario.resolved();
    sc.cells.points = model.params.ring_points;
    let text = sc.to_toml();
    let mut out = String::with_capacity(text.len() + 256);
    let mut wall = None::<usize>;
    for line in text.lines() {
        if line.trim() == "[[walls]]" {
            wall = Some(wall.map_or(0, |w| w + 1));
        } else if line.starts_with('[') {
            wall = None;
        }
        out.push_str(line);
        if let (Some(w), "points = 0") = (wall, line.trim()) {
            if let Some(n) = model.state.walls.get(w).map(|w| w.len()) {
                out.push_str(&format!(" # automatic: {n} points on this grid"));
            }
        }
        out.push('\n');
    }
    out
}

/// A model with its output schedule and files: the run loop.
pub struct Simulation {
    /// The model.
    pub model: Model,
    /// The resolved scenario.
    pub scenario: Scenario,
    outputs: Option<crate::run::output::Outputs>,
    /// When a diagnostics row and the cells' rows are written.
    rows: Schedule,
    /// When a checkpoint is written (besides the end and Ctrl-C).
    checkpoints: Schedule,
    /// The ParaView writer, and when it writes a frame.
    vtk: Option<(Schedule, crate::run::output::VtkWriter)>,
    /// When a picture is drawn into `frames/`.
    pictures: Schedule,
    last: crate::run::output::Diagnostics,
    /// Set (e.g. by Ctrl-C) to stop the run after the current step with a
    /// checkpoint.
    pub stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Simulation {
    /// Builds the model and, if `out_dir` is given, creates the output files.
    pub fn new(scenario: Scenario, out_dir: Option<&std::path::Path>) -> Result<Self, RunError> {
        let model = Model::from_scenario(&scenario)?;
        Self::from_model(model, scenario, out_dir)
    }

    /// [`Simulation::new`] with the model already built from `scenario`
    /// (e.g. to check its stability limits before any file is written).
    pub fn from_model(
        model: Model,
        scenario: Scenario,
        out_dir: Option<&std::path::Path>,
    ) -> Result<Self, RunError> {
        let resolved = scenario.resolved();
        let outputs = match out_dir {
            Some(d) => Some(crate::run::output::Outputs::create(
                d,
                &resolved_toml(&model, &resolved),
            )?),
            None => None,
        };
        let vtk = match (out_dir, scenario.output.vtk_interval_s) {
            (Some(d), Some(_)) => Some(crate::run::output::VtkWriter::new(d, None)?),
            _ => None,
        };
        Ok(Self::assemble(model, resolved, outputs, vtk))
    }

    /// The one constructor behind [`Simulation::from_model`] and
    /// [`Simulation::resume`]: the model, its scenario, its open files and
    /// the schedules of the scenario.
    fn assemble(
        model: Model,
        scenario: Scenario,
        outputs: Option<crate::run::output::Outputs>,
        vtk: Option<crate::run::output::VtkWriter>,
    ) -> Self {
        let [rows, checkpoints, frames, pictures] = schedules(&scenario);
        Simulation {
            model,
            scenario,
            outputs,
            rows,
            checkpoints,
            vtk: vtk.map(|w| (frames, w)),
            pictures,
            last: Default::default(),
            stop: Default::default(),
        }
    }

    /// Continues the run in `dir` from its `checkpoint.json`: the scenario is
    /// read back from `scenario.toml` (with `sets` applied, e.g. a later
    /// `time.end_s`), the state from the checkpoint; rows written after the
    /// checkpoint are dropped and new ones appended. Bit for bit the run that
    /// was not interrupted.
    pub fn resume(dir: &std::path::Path, sets: &[String]) -> Result<Self, RunError> {
        let path = dir.join("scenario.toml");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| ScenarioError::Io(path.display().to_string(), e))?;
        let scenario = Scenario::from_toml(&text, &path.display().to_string(), sets)?;
        let ck_path = dir.join("checkpoint.json");
        let bytes = std::fs::read(&ck_path)
            .map_err(|e| ScenarioError::Io(ck_path.display().to_string(), e))?;
        let ck: crate::run::output::Checkpoint =
            serde_json::from_slice(&bytes).map_err(|e| ScenarioError::Parse {
                origin: ck_path.display().to_string(),
                message: e.to_string(),
            })?;
        let mut model = Model::from_scenario(&scenario)?;
        if let Err(part) = ck.check(&model) {
            return Err(ScenarioError::Parse {
                origin: ck_path.display().to_string(),
                message: format!("the checkpoint does not match the scenario: {part}"),
            }
            .into());
        }
        if scenario.end_step() <= ck.state.step {
            let dt = scenario.time.dt_s;
            return Err(RunError::NothingToResume {
                step: ck.state.step,
                time_s: crate::run::output::format_time(ck.state.step as f64 * dt, dt),
                end_s: crate::run::output::format_time(scenario.time.end_s, dt),
            });
        }
        model.state = ck.state;
        if !sets.is_empty() {
            crate::run::output::write_atomic(&path, scenario.to_toml().as_bytes())?;
        }
        let rows = Schedule::every(scenario.output.interval_s, scenario.time.dt_s);
        let outputs = Some(crate::run::output::Outputs::reopen(
            dir,
            model.state.step,
            rows.period().unwrap_or(1),
        )?);
        let vtk = match scenario.output.vtk_interval_s {
            Some(_) => Some(crate::run::output::VtkWriter::new(
                dir,
                Some(model.state.step),
            )?),
            None => None,
        };
        Ok(Self::assemble(model, scenario, outputs, vtk))
    }

    /// Steps between output rows.
    pub fn output_every(&self) -> u64 {
        self.rows.period().unwrap_or(1)
    }

    fn record(&mut self) -> Result<(), RunError> {
        let t = Instant::now();
        let speed = self.model.check_fluid()?;
        self.last = crate::run::output::Diagnostics::of(&self.model, speed);
        if let Some(o) = &mut self.outputs {
            o.record(&self.model, &self.last)?;
        }
        self.model.work.timers.lap(Stage::Output, t);
        Ok(())
    }

    /// A ParaView frame and a picture if due at this step.
    fn vtk_frame(&mut self) -> Result<(), RunError> {
        let t = Instant::now();
        if let Some((frames, w)) = &mut self.vtk {
            if frames.due(self.model.state.step) {
                w.frame(&mut self.model)?;
            }
        }
        if let Some(o) = &self.outputs {
            let step = self.model.state.step;
            let due = self.pictures.due(step);
            if due {
                let dir = o.dir().join("frames");
                std::fs::create_dir_all(&dir).map_err(|e| crate::run::output::OutputError {
                    path: dir.clone(),
                    source: e,
                })?;
                let path = dir.join(crate::run::output::frame_file_name(
                    self.model.state.step,
                    self.model.params.dt,
                ));
                crate::run::render::Frame::of(&self.model)
                    .draw()
                    .save_png(&path)
                    .map_err(|e| crate::run::output::OutputError { path, source: e })?;
            }
        }
        self.model.work.timers.lap(Stage::Output, t);
        Ok(())
    }

    /// Runs until `end_step`, calling `progress` after every step. Writes
    /// an output row every `output.interval_s` and `summary.json` at the end,
    /// also when the run blows up (then the error is returned).
    pub fn run_until(
        &mut self,
        end_step: u64,
        progress: &mut dyn FnMut(&Model),
    ) -> Result<Summary, RunError> {
        let start = Instant::now();
        let first = self.model.state.step;
        if first == 0 {
            self.record()?;
            self.vtk_frame()?;
        }
        let mut failure = None;
        while self.model.state.step < end_step {
            let stepped = self.model.step();
            if let (Some(o), false) = (&mut self.outputs, self.model.events.is_empty()) {
                o.events(&self.model.events, self.model.params.dt)?;
            }
            if let Err(e) = stepped {
                failure = Some(e);
                break;
            }
            let step = self.model.state.step;
            if self.rows.due(self.model.state.step) || self.model.state.step == end_step {
                if let Err(e) = self.record() {
                    match e {
                        RunError::BlowUp(b) => {
                            failure = Some(b);
                            break;
                        }
                        other => return Err(other),
                    }
                }
            }
            self.vtk_frame()?;
            progress(&self.model);
            let interrupted = self.stop.load(std::sync::atomic::Ordering::Relaxed);
            if let Some(o) = &mut self.outputs {
                if interrupted || self.checkpoints.due(step) {
                    o.checkpoint(&self.model.state)?;
                }
            }
            if interrupted {
                break;
            }
        }
        let interrupted = failure.is_none() && self.model.state.step < end_step;
        if failure.is_none() && !interrupted {
            if let Some(o) = &mut self.outputs {
                o.checkpoint(&self.model.state)?;
            }
        }
        let steps = self.model.state.step - first;
        let wall = start.elapsed().as_secs_f64();
        let summary = Summary {
            status: if failure.is_some() {
                "blew_up"
            } else if interrupted {
                "interrupted"
            } else {
                "completed"
            }
            .into(),
            message: failure.as_ref().map(|f| f.to_string()),
            grid: [self.model.params.grid.nx, self.model.params.grid.ny],
            dt_s: self.model.params.dt,
            steps: self.model.state.step,
            steps_this_invocation: steps,
            resumed_from_step: (first > 0).then_some(first),
            final_step: self.model.state.step,
            simulated_time_s: self.model.time(),
            wall_s: wall,
            us_per_step: wall * 1e6 / steps.max(1) as f64,
            n_points: self.model.state.n_points(),
            ring_points: self.model.params.ring_points,
            wall_points: self.model.state.walls.iter().map(|w| w.len()).collect(),
            last: self.last.clone(),
            fluid_threads: self.model.threads(),
            stage_us_per_step: self
                .model
                .work
                .timers
                .per_step_us(steps)
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
        };
        if let Some(o) = &mut self.outputs {
            o.flush_events()?;
            o.summary(&summary)?;
        }
        match failure {
            Some(f) => Err(RunError::BlowUp(f)),
            None => Ok(summary),
        }
    }
}
