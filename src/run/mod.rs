//! The run layer: [`Simulation`] — a model with its output schedule and
//! files, the loop that steps it, checkpoints and `resume` — and the
//! writers below it: [`output`] (CSV, summary, checkpoint, ParaView) and
//! [`render`] (frames and diagnostics figures).

pub mod output;
pub mod render;
pub mod schedule;
pub mod summary;
pub mod writer;

pub use schedule::Schedule;
pub use summary::Summary;
use writer::{Moment, Writer};

use crate::model::{BlowUp, Model, Stage};
use crate::scenario::{Scenario, ScenarioError};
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

/// Warns of a picture time past the end (it is not drawn).
fn warn_late_pictures(scenario: &Scenario) {
    if let Some(t) = scenario
        .output
        .png_times_s
        .iter()
        .find(|&&t| t > scenario.time.end_s)
    {
        tracing::warn!(
            "output.png_times_s: {t} s lies beyond time.end_s = {} s and is not drawn",
            scenario.time.end_s
        );
    }
}

/// The output schedules of a scenario: diagnostics and cell rows,
/// checkpoints, ParaView frames, pictures (`output.png_interval_s` and the
/// explicit `output.png_times_s`, with a warning for times past the end).
fn schedules(scenario: &Scenario) -> [Schedule; 4] {
    let (o, dt) = (&scenario.output, scenario.time.dt_s);
    warn_late_pictures(scenario);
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

/// What [`Simulation::advance`] did.
#[derive(Debug)]
pub enum Advance {
    /// Stopped at the step asked for, before the end: the invocation goes
    /// on with the next call.
    Paused,
    /// The invocation ended (completed, or interrupted by `stop`); its
    /// summary.
    Finished(Box<Summary>),
}

/// An invocation of the loop in progress: where it started, the time spent
/// stepping (pauses between [`Simulation::advance`] calls are not counted),
/// and the stage timers at its start.
#[derive(Clone, Debug)]
struct Invocation {
    first: u64,
    active: std::time::Duration,
    timers: crate::model::StageTimers,
}

/// A model with its output schedule and files: the run loop.
pub struct Simulation {
    /// The model.
    pub model: Model,
    /// The resolved scenario.
    pub scenario: Scenario,
    /// The output writers, walked in this order after every step: the
    /// tables (diagnostics, cells, events, summary), ParaView frames,
    /// pictures, checkpoints.
    writers: Vec<Box<dyn Writer>>,
    /// When a diagnostics row (and the blow-up check) is due.
    rows: Schedule,
    /// When a checkpoint is due (the blow-up check runs first, so that a
    /// checkpoint never saves a state that has blown up).
    checkpoints: Schedule,
    last: crate::run::output::Diagnostics,
    /// Set (e.g. by Ctrl-C) to stop the run after the current step with a
    /// checkpoint.
    pub stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// The invocation in progress (paused between [`Simulation::advance`]
    /// calls).
    invocation: Option<Invocation>,
    /// Whether the start (the row at t = 0) has been written.
    started: bool,
    /// When the current [`Simulation::advance`] (or [`Simulation::stop_here`])
    /// call began: its time counts towards the invocation's wall time.
    call_started: Instant,
    /// The output directory, if any.
    dir: Option<std::path::PathBuf>,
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
                model.params.growth.is_some(),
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
        let mut writers: Vec<Box<dyn Writer>> = Vec::new();
        let dir = outputs.as_ref().map(|o| o.dir().to_path_buf());
        if let Some(o) = outputs {
            let dir = o.dir().to_path_buf();
            writers.push(Box::new(writer::Tables::new(o, checkpoints.clone())));
            if let Some(w) = vtk {
                writers.push(Box::new(writer::VtkFrames::new(w, frames)));
            }
            if !pictures.is_never() {
                writers.push(Box::new(writer::Pictures::new(&dir, pictures)));
            }
            writers.push(Box::new(writer::Checkpoints::new(
                &dir,
                checkpoints.clone(),
            )));
        }
        Simulation {
            model,
            scenario,
            writers,
            rows,
            checkpoints,
            last: Default::default(),
            stop: Default::default(),
            invocation: None,
            started: false,
            call_started: Instant::now(),
            dir,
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
        model.restore(ck.state);
        let rows = Schedule::every(scenario.output.interval_s, scenario.time.dt_s);
        let outputs = Some(crate::run::output::Outputs::reopen(
            dir,
            model.state.step,
            rows.period().unwrap_or(1),
        )?);
        if !sets.is_empty() {
            // as the run wrote it (and as `set_end` writes it)
            crate::run::output::write_atomic(&path, resolved_toml(&model, &scenario).as_bytes())?;
        }
        let vtk = match scenario.output.vtk_interval_s {
            Some(_) => Some(crate::run::output::VtkWriter::new(
                dir,
                Some(model.state.step),
            )?),
            None => None,
        };
        Ok(Self::assemble(model, scenario, outputs, vtk))
    }

    /// The output directory, if the run writes one.
    pub fn dir(&self) -> Option<&std::path::Path> {
        self.dir.as_deref()
    }

    /// Whether an invocation is paused between [`Simulation::advance`]
    /// calls (started and neither finished nor stopped).
    pub fn is_paused(&self) -> bool {
        self.invocation.is_some()
    }

    /// Moves the end of the run to `end_s` (s), later than now: the
    /// scenario's `time.end_s`, and its `scenario.toml` in the output
    /// directory, as `resume --end-s` does.
    pub fn set_end(&mut self, end_s: f64) -> Result<(), RunError> {
        let now = self.model.time();
        if !(end_s.is_finite() && end_s > now) {
            return Err(ScenarioError::Invalid {
                key: "time.end_s".into(),
                value: format!("{end_s}"),
                reason: format!("the run is already at t = {now} s: the end must be later"),
            }
            .into());
        }
        let mut sc = self.scenario.clone();
        sc.time.end_s = end_s;
        sc.validate()?;
        warn_late_pictures(&sc);
        self.scenario = sc;
        if let Some(d) = &self.dir {
            crate::run::output::write_atomic(
                &d.join("scenario.toml"),
                resolved_toml(&self.model, &self.scenario).as_bytes(),
            )?;
        }
        Ok(())
    }

    /// Writes the state as `checkpoint.json` into `dir`, with what
    /// [`Simulation::resume`] needs beside it: into the run's own output
    /// directory as its periodic checkpoints are written (events flushed
    /// first); elsewhere into a new or empty directory, with the resolved
    /// scenario and empty tables, so that a run resumed there continues
    /// this one from this step (never over an existing directory's files).
    pub fn checkpoint_into(&mut self, dir: &std::path::Path) -> Result<(), RunError> {
        // never a state that has blown up (as every checkpoint of the loop)
        self.model.check_fluid()?;
        let own = match (&self.dir, dir.canonicalize()) {
            (Some(d), Ok(c)) => d.canonicalize().is_ok_and(|d| d == c),
            _ => false,
        };
        if own {
            for w in &mut self.writers {
                w.write(&mut self.model, Moment::Paused, None)?;
            }
        } else {
            crate::run::output::check_out_dir(dir).map_err(|reason| {
                crate::run::output::OutputError {
                    path: dir.to_path_buf(),
                    source: std::io::Error::other(reason.to_string()),
                }
            })?;
            crate::run::output::Outputs::create(
                dir,
                &resolved_toml(&self.model, &self.scenario),
                self.model.params.growth.is_some(),
            )?;
        }
        crate::run::output::write_checkpoint(dir, &self.model.state)?;
        Ok(())
    }

    /// Steps between output rows.
    pub fn output_every(&self) -> u64 {
        self.rows.period().unwrap_or(1)
    }

    /// Hands the model to every writer at `moment`; `row` is true where a
    /// diagnostics row is due (the blow-up check runs first).
    fn write_all(&mut self, moment: Moment, row: bool) -> Result<(), RunError> {
        let t = Instant::now();
        let checkpoint = moment.checkpoint_due(&self.checkpoints, self.model.state.step);
        let diag = if row {
            let speed = self.model.check_fluid()?;
            self.last = crate::run::output::Diagnostics::of(&self.model, speed);
            Some(&self.last)
        } else {
            if checkpoint {
                self.model.check_fluid()?;
            }
            None
        };
        for w in &mut self.writers {
            w.write(&mut self.model, moment, diag)?;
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
        match self.advance(end_step, end_step, progress)? {
            Advance::Finished(s) => Ok(*s),
            Advance::Paused => unreachable!("a run to its end step finishes"),
        }
    }

    /// Steps towards `end_step`, the end of the run, but stops at `until`
    /// (≤ `end_step`) if that comes first: then [`Advance::Paused`] (event
    /// rows flushed, nothing else written) and a later call goes on as if
    /// there had been no pause — the same rows, the same bits. Reaching
    /// `end_step`, a stop (`stop`) or a blow-up finishes the invocation as
    /// [`Simulation::run_until`] does (summary written; the blow-up
    /// returned as the error). A call after a finished invocation starts a
    /// new one from the current step, as `resume` would.
    pub fn advance(
        &mut self,
        end_step: u64,
        until: u64,
        progress: &mut dyn FnMut(&Model),
    ) -> Result<Advance, RunError> {
        self.call_started = Instant::now();
        let result = self.advance_inner(end_step, until.min(end_step), progress);
        if let Some(inv) = &mut self.invocation {
            inv.active += self.call_started.elapsed();
        }
        if result.is_err() {
            // an output error: this invocation is over (a blow-up has
            // already finished it)
            self.invocation = None;
        }
        result
    }

    fn advance_inner(
        &mut self,
        end_step: u64,
        until: u64,
        progress: &mut dyn FnMut(&Model),
    ) -> Result<Advance, RunError> {
        if self.invocation.is_none() {
            self.invocation = Some(Invocation {
                first: self.model.state.step,
                active: std::time::Duration::ZERO,
                timers: self.model.work.timers.clone(),
            });
            if self.model.state.step == 0 && !self.started {
                self.started = true;
                match self.write_all(Moment::Start, true) {
                    Err(RunError::BlowUp(b)) => return self.finish(end_step, Some(b)),
                    other => other?,
                }
            }
        }
        while self.model.state.step < until {
            let stepped = self.model.step();
            for w in &mut self.writers {
                w.stepped(&self.model)?;
            }
            if let Err(e) = stepped {
                return self.finish(end_step, Some(e));
            }
            let step = self.model.state.step;
            let row = self.rows.due(step) || step == end_step;
            match self.write_all(Moment::Step, row) {
                Err(RunError::BlowUp(b)) => return self.finish(end_step, Some(b)),
                other => other?,
            }
            progress(&self.model);
            if self.stop.load(std::sync::atomic::Ordering::Relaxed) {
                return self.interrupt(end_step);
            }
        }
        if self.model.state.step < end_step {
            self.write_all(Moment::Paused, false)?;
            return Ok(Advance::Paused);
        }
        match self.write_all(Moment::End, false) {
            Err(RunError::BlowUp(b)) => self.finish(end_step, Some(b)),
            other => {
                other?;
                self.finish(end_step, None)
            }
        }
    }

    /// Stops the paused invocation here as Ctrl-C stops it (a checkpoint,
    /// the summary with status `interrupted`), for a caller that was
    /// interrupted between [`Simulation::advance`] calls. Without an
    /// invocation in progress, nothing is written and None returned.
    pub fn stop_here(&mut self) -> Result<Option<Summary>, RunError> {
        if self.invocation.is_none() {
            return Ok(None);
        }
        self.call_started = Instant::now();
        let end = self.scenario.end_step();
        match self.interrupt(end)? {
            Advance::Finished(s) => Ok(Some(*s)),
            Advance::Paused => unreachable!("interrupt finishes the invocation"),
        }
    }

    /// The Ctrl-C moment: the checkpoint (after the blow-up check), then the
    /// end of the invocation.
    fn interrupt(&mut self, end_step: u64) -> Result<Advance, RunError> {
        match self.write_all(Moment::Interrupted, false) {
            Err(RunError::BlowUp(b)) => self.finish(end_step, Some(b)),
            other => {
                other?;
                self.finish(end_step, None)
            }
        }
    }

    /// Ends the invocation: the summary, handed to every writer.
    fn finish(&mut self, end_step: u64, failure: Option<BlowUp>) -> Result<Advance, RunError> {
        let inv = self.invocation.take().unwrap_or_else(|| Invocation {
            first: self.model.state.step,
            active: std::time::Duration::ZERO,
            timers: self.model.work.timers.clone(),
        });
        let first = inv.first;
        let interrupted = failure.is_none() && self.model.state.step < end_step;
        let steps = self.model.state.step - first;
        // (the time of the call that finishes is added by `advance` after
        // this returns: counted here from the call's own start)
        let wall = (inv.active + self.call_started.elapsed()).as_secs_f64();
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
                .since(&inv.timers)
                .per_step_us(steps)
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
        };
        for w in &mut self.writers {
            w.finish(&summary)?;
        }
        match failure {
            Some(f) => Err(RunError::BlowUp(f)),
            None => Ok(Advance::Finished(Box::new(summary))),
        }
    }
}
