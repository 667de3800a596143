//! `summary.json`: the final figures of a run.

use serde::Serialize;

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
