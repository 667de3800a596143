//! The outputs of a run as values: each [`Writer`] owns its files and its
//! [`Schedule`], and the loop walks them after every step, so adding an
//! output is adding a writer. The four: [`Tables`] (diagnostics.csv,
//! cells.csv, events.csv, summary.json), [`VtkFrames`] (ParaView),
//! [`Pictures`] (frames/*.png) and [`Checkpoints`] (checkpoint.json).

use crate::model::Model;
use crate::run::output::{Diagnostics, OutputError, Outputs, VtkWriter};
use crate::run::schedule::Schedule;
use crate::run::summary::Summary;
use std::path::{Path, PathBuf};

/// When the loop hands the model to its writers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Moment {
    /// Before the first step of a run that starts at t = 0.
    Start,
    /// After a step.
    Step,
    /// After the step at which the run was interrupted (Ctrl-C).
    Interrupted,
    /// The caller stopped stepping before the end and will go on (the Python
    /// package's `run(end_s=…)` short of the end, or a callback): event
    /// rows so far are flushed, nothing else is written.
    Paused,
    /// After the last step of a run that completed.
    End,
}

impl Moment {
    /// Whether a checkpoint is written at this moment, `when` being the
    /// checkpoint schedule: on its steps, on Ctrl-C and at the end, never
    /// before the first step.
    pub fn checkpoint_due(self, when: &Schedule, step: u64) -> bool {
        match self {
            Moment::Start | Moment::Paused => false,
            Moment::Step => when.due(step),
            Moment::Interrupted | Moment::End => true,
        }
    }
}

/// An output of a run.
pub trait Writer: Send + Sync {
    /// After every step, also the one that blew up: what the step itself
    /// produced (its events).
    fn stepped(&mut self, _model: &Model) -> Result<(), OutputError> {
        Ok(())
    }

    /// Writes what is due at `moment`; `row` holds the diagnostics where a
    /// row is due at this step.
    fn write(
        &mut self,
        model: &mut Model,
        moment: Moment,
        row: Option<&Diagnostics>,
    ) -> Result<(), OutputError>;

    /// At the end of the invocation, whatever its outcome.
    fn finish(&mut self, _summary: &Summary) -> Result<(), OutputError> {
        Ok(())
    }
}

/// diagnostics.csv and cells.csv (a row at each due step), events.csv (as
/// they happen, flushed with every row and at every checkpoint) and
/// summary.json (at the end).
pub struct Tables {
    files: Outputs,
    /// The checkpoints' steps: events are flushed there, before the
    /// checkpoint writer (walked after this one) writes.
    checkpoints: Schedule,
}

impl Tables {
    /// The tables of the open `files`; `checkpoints` are the steps at which
    /// checkpoints are written.
    pub fn new(files: Outputs, checkpoints: Schedule) -> Self {
        Tables { files, checkpoints }
    }
}

impl Writer for Tables {
    fn stepped(&mut self, model: &Model) -> Result<(), OutputError> {
        if !model.events.is_empty() {
            self.files.events(&model.events, model.params.dt)?;
        }
        Ok(())
    }

    fn write(
        &mut self,
        model: &mut Model,
        moment: Moment,
        row: Option<&Diagnostics>,
    ) -> Result<(), OutputError> {
        if let Some(d) = row {
            self.files.record(model, d)?;
        }
        let checkpoint = moment.checkpoint_due(&self.checkpoints, model.state.step);
        if checkpoint || moment == Moment::Paused {
            self.files.flush_events()?;
        }
        Ok(())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), OutputError> {
        self.files.flush_events()?;
        self.files.summary(summary)
    }
}

/// ParaView frames (`vtk/`) at the steps of a schedule.
pub struct VtkFrames {
    out: VtkWriter,
    when: Schedule,
}

impl VtkFrames {
    /// Frames by `out` at the steps of `when`.
    pub fn new(out: VtkWriter, when: Schedule) -> Self {
        VtkFrames { out, when }
    }
}

impl Writer for VtkFrames {
    fn write(
        &mut self,
        model: &mut Model,
        moment: Moment,
        _row: Option<&Diagnostics>,
    ) -> Result<(), OutputError> {
        if matches!(moment, Moment::Start | Moment::Step) && self.when.due(model.state.step) {
            self.out.frame(model)?;
        }
        Ok(())
    }
}

/// Pictures (`frames/frame_<time>s.png`) at the steps of a schedule.
pub struct Pictures {
    dir: PathBuf,
    when: Schedule,
}

impl Pictures {
    /// Pictures into `run_dir/frames` at the steps of `when`.
    pub fn new(run_dir: &Path, when: Schedule) -> Self {
        Pictures {
            dir: run_dir.join("frames"),
            when,
        }
    }
}

impl Writer for Pictures {
    fn write(
        &mut self,
        model: &mut Model,
        moment: Moment,
        _row: Option<&Diagnostics>,
    ) -> Result<(), OutputError> {
        let step = model.state.step;
        if !(matches!(moment, Moment::Start | Moment::Step) && self.when.due(step)) {
            return Ok(());
        }
        std::fs::create_dir_all(&self.dir).map_err(|e| OutputError {
            path: self.dir.clone(),
            source: e,
        })?;
        let path = self
            .dir
            .join(crate::run::output::frame_file_name(step, model.params.dt));
        crate::run::render::Frame::of(model)
            .draw()
            .save_png(&path)
            .map_err(|e| OutputError { path, source: e })
    }
}

/// checkpoint.json (the whole state): at the steps of a schedule, on
/// Ctrl-C and at the end of a completed run.
pub struct Checkpoints {
    dir: PathBuf,
    when: Schedule,
    /// The step of the last checkpoint written (not written twice).
    last: Option<u64>,
}

impl Checkpoints {
    /// Checkpoints into `run_dir` at the steps of `when`.
    pub fn new(run_dir: &Path, when: Schedule) -> Self {
        Checkpoints {
            dir: run_dir.to_path_buf(),
            when,
            last: None,
        }
    }
}

impl Writer for Checkpoints {
    fn write(
        &mut self,
        model: &mut Model,
        moment: Moment,
        _row: Option<&Diagnostics>,
    ) -> Result<(), OutputError> {
        let due = moment.checkpoint_due(&self.when, model.state.step);
        if due && self.last != Some(model.state.step) {
            crate::run::output::write_checkpoint(&self.dir, &model.state)?;
            self.last = Some(model.state.step);
        }
        Ok(())
    }
}
