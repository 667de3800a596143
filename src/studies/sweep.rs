//! Parameter sweeps and ensembles: many independent runs of one base
//! scenario, varying one mechanism at a time over many seeds, on every core.
//!
//! A sweep file (TOML, `deny_unknown_fields`) names a base preset or
//! scenario file, fixed overrides for every run, the swept parameters (a
//! cartesian product of `[[parameter]]` lists, or explicit `[points]` rows),
//! the seeds, what to keep of each run and the metrics to collect:
//!
//! ```toml
//! base = "fig2-motile-strong"
//! set = ["time.end_s = 0.1"]
//! seeds = 4                      # seeds 1..=4, or a list: [3, 7]
//! metrics = ["wall_linked_end", "flux_end_ratio"]
//!
//! [[parameter]]
//! key = "links.stiffness_dyn_per_cm2"
//! values = [10, 100]
//!
//! [[parameter]]
//! key = "motility.swimming"
//! values = [true, false]
//! ```
//!
//! Every value is applied with the scenario's own `--set` mechanism, so it is
//! validated like a scenario file; a value the scenario rejects, or a run that
//! blows up, makes that run `failed` with its message and the sweep goes on.
//!
//! Each run has its directory `DIR/runs/p{point:03}_s{seed}/`, and is
//! finished when its `result.json` exists: the record is written atomically,
//! last. A rerun reuses finished `completed` records made with the same
//! overrides and reruns everything else (failed, interrupted, never started,
//! or made from a different sweep file). `results.csv` has one row per run
//! ordered by (point, seed) whatever the order of completion, so the number
//! of worker threads changes only its last column, `wall_s`.

use crate::run::output::{write_atomic, OutputError};
use crate::run::render::Image;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Problems with a sweep file or its output directory.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// Not valid TOML, or not the sweep schema.
    #[error("{origin}: {message}")]
    Parse {
        /// The sweep file.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A value of the sweep file is rejected.
    #[error("{origin}: invalid value for `{key}` = {value}: {reason}")]
    Invalid {
        /// The sweep file.
        origin: String,
        /// The key, e.g. `seeds` or `parameter[1].key`.
        key: String,
        /// The value as written.
        value: String,
        /// Why.
        reason: String,
    },
    /// The sweep file cannot be read.
    #[error("cannot read {0}: {1}")]
    Io(String, std::io::Error),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl SweepError {
    /// Bad input (exit code 2) rather than a failure to write.
    pub fn is_input(&self) -> bool {
        !matches!(self, SweepError::Output(_))
    }
}

/// What is kept of each run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Keep {
    /// `scenario.toml`, `diagnostics.csv`, `summary.json` and `result.json`;
    /// no cells/events/checkpoint files, no ParaView frames or pictures.
    #[default]
    Summary,
    /// Every output the scenario asks for.
    All,
}

/// One swept parameter of a cartesian product.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// A scenario key, `section.key`.
    pub key: String,
    /// Its values, as TOML values.
    pub values: Vec<toml::Value>,
}

/// Explicit points instead of a product: one row of values per point.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointsSpec {
    /// The scenario keys, `section.key`.
    pub keys: Vec<String>,
    /// One row per point, a value per key.
    pub rows: Vec<Vec<toml::Value>>,
}

/// The sweep file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// One line saying what the sweep is for.
    #[serde(default)]
    pub description: String,
    /// A preset name, or a scenario file (relative to the sweep file).
    pub base: String,
    /// Overrides applied to every run, `section.key = value`.
    #[serde(default)]
    pub set: Vec<String>,
    /// Swept parameters: every combination of their values is a point.
    #[serde(default)]
    pub parameter: Vec<ParameterSpec>,
    /// Or explicit points.
    #[serde(default)]
    pub points: Option<PointsSpec>,
    /// Seeds per point: a count n (seeds 1..=n) or a list.
    #[serde(default)]
    pub seeds: Option<toml::Value>,
    /// What is kept of each run: `"summary"` (default) or `"all"`.
    #[serde(default)]
    pub keep: Keep,
    /// Metrics to collect (default: all of [`METRICS`]).
    #[serde(default)]
    pub metrics: Option<Vec<String>>,
    /// `time_to_occlusion_s`: the first time the flux falls below this
    /// fraction of the flux at the first output after t = 0 (default 0.1).
    #[serde(default = "default_occlusion")]
    pub occlusion_fraction: f64,
}

fn default_occlusion() -> f64 {
    0.1
}

/// The metrics a sweep can collect, with their meaning. All are computed
/// from a completed run's `diagnostics.csv` rows except the two per-wall
/// counts, taken from the final state's links.
pub const METRICS: &[(&str, &str)] = &[
    ("cells_end", "cells in the box at the end"),
    (
        "wall_linked_end",
        "cells with at least one cell–wall link at the end",
    ),
    (
        "cells_upper_wall",
        "cells linked to a wall above the channel point (fluid.channel_point_um) at the end",
    ),
    (
        "cells_lower_wall",
        "cells linked to a wall below the channel point at the end",
    ),
    (
        "biofilm_upper_wall",
        "cells attached to a wall above the channel point directly or through a chain of cell–cell links, at the end",
    ),
    (
        "biofilm_lower_wall",
        "cells attached to a wall below the channel point directly or through a chain of links, at the end",
    ),
    (
        "captured_fraction",
        "fraction of the inserted cells that formed a link during the run",
    ),
    (
        "time_to_capture_s",
        "mean time from insertion to the first link of the inserted cells that formed one (s)",
    ),
    (
        "free_time_s",
        "mean time an inserted cell swam unlinked: until its first link, its removal or the end (s)",
    ),
    (
        "tumbles_per_cell",
        "tumbles of the inserted cells while unlinked, per inserted cell",
    ),
    ("links_end", "cell–cell plus cell–wall links at the end"),
    ("links_formed", "links formed over the run"),
    ("links_broken", "links broken over the run"),
    ("cells_inserted", "cells inserted over the run"),
    ("cells_removed", "cells removed over the run"),
    (
        "flux_end_um2_s",
        "mean volume flux over the last 5 % of the run (µm²/s)",
    ),
    (
        "flux_end_ratio",
        "flux_end_um2_s over the flux at the first output after t = 0",
    ),
    (
        "time_to_occlusion_s",
        "first output time at which the flux is below occlusion_fraction × the flux at the first output after t = 0; empty if never",
    ),
    ("max_speed_end_um_s", "largest fluid speed at the end (µm/s)"),
    ("mean_substrate_end", "mean substrate at the end"),
    ("min_substrate_end", "minimum substrate at the end"),
];

/// One point of the sweep: its overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// `(key, value as TOML)` per swept parameter, in the file's order.
    pub values: Vec<(String, String)>,
}

/// A loaded and checked sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The file as written.
    pub file: SweepFile,
    /// Its text (copied into the output directory and the report).
    pub text: String,
    /// Where it came from.
    pub origin: String,
    /// The base as `Scenario::load` takes it: a preset name or a path.
    pub base: String,
    /// The swept keys, in order.
    pub keys: Vec<String>,
    /// The points, the first parameter varying slowest.
    pub points: Vec<Point>,
    /// Seeds of every point.
    pub seeds: Vec<u64>,
    /// Metrics collected, in order.
    pub metrics: Vec<String>,
}

/// The TOML text of a value, as `--set` reads it back; floats in their
/// shortest exact form (`1e-12`, not `0.000000000001`).
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) if x.is_finite() => {
            if x.fract() == 0.0 && x.abs() < 1e15 {
                format!("{x:.1}")
            } else if (1e-3..1e7).contains(&x.abs()) {
                format!("{x}")
            } else {
                format!("{x:e}")
            }
        }
        other => other.to_string(),
    }
}

impl Sweep {
    /// Reads and checks a sweep file.
    pub fn load(path: &Path) -> Result<Sweep, SweepError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SweepError::Io(path.display().to_string(), e))?;
        let dir = path.parent().unwrap_or(Path::new(""));
        Sweep::from_toml(&text, &path.display().to_string(), dir)
    }

    /// Parses and checks sweep text; a scenario-file `base` is relative to
    /// `dir`.
    pub fn from_toml(text: &str, origin: &str, dir: &Path) -> Result<Sweep, SweepError> {
        let file: SweepFile = toml::from_str(text).map_err(|e| SweepError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |key: &str, value: String, reason: String| SweepError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            value,
            reason,
        };
        let base = if file.base.ends_with(".toml") {
            dir.join(&file.base).display().to_string()
        } else {
            file.base.clone()
        };
        let base_sc = Scenario::load(&base, &file.set).map_err(|e| {
            invalid(
                "base",
                format!("{:?} with set = {:?}", file.base, file.set),
                e.to_string(),
            )
        })?;
        // keys and points
        let (keys, points) = match (&file.points, file.parameter.is_empty()) {
            (Some(_), false) => {
                return Err(invalid(
                    "points",
                    "[points]".into(),
                    "give either [[parameter]] lists or [points] rows, not both".into(),
                ))
            }
            (None, true) => {
                return Err(invalid(
                    "parameter",
                    "[]".into(),
                    "a sweep needs at least one [[parameter]] (key and values) or [points]".into(),
                ))
            }
            (Some(p), true) => {
                if p.keys.is_empty() || p.rows.is_empty() {
                    return Err(invalid(
                        "points",
                        format!("{} keys, {} rows", p.keys.len(), p.rows.len()),
                        "needs at least one key and one row".into(),
                    ));
                }
                let mut pts = Vec::new();
                for (r, row) in p.rows.iter().enumerate() {
                    if row.len() != p.keys.len() {
                        return Err(invalid(
                            &format!("points.rows[{r}]"),
                            toml::Value::Array(row.clone()).to_string(),
                            format!("has {} values for {} keys", row.len(), p.keys.len()),
                        ));
                    }
                    pts.push(Point {
                        values: p
                            .keys
                            .iter()
                            .cloned()
                            .zip(row.iter().map(value_text))
                            .collect(),
                    });
                }
                (p.keys.clone(), pts)
            }
            (None, false) => {
                let mut pts = vec![Point { values: vec![] }];
                for (k, p) in file.parameter.iter().enumerate() {
                    if p.values.is_empty() {
                        return Err(invalid(
                            &format!("parameter[{k}].values"),
                            "[]".into(),
                            format!("`{}` needs at least one value", p.key),
                        ));
                    }
                    pts = pts
                        .iter()
                        .flat_map(|pt| {
                            p.values.iter().map(move |v| {
                                let mut values = pt.values.clone();
                                values.push((p.key.clone(), value_text(v)));
                                Point { values }
                            })
                        })
                        .collect();
                }
                (file.parameter.iter().map(|p| p.key.clone()).collect(), pts)
            }
        };
        let base_text = match crate::scenario::preset(&base) {
            Ok(p) if !base.ends_with(".toml") => p.toml.to_string(),
            _ => std::fs::read_to_string(&base).map_err(|e| SweepError::Io(base.clone(), e))?,
        };
        for (k, key) in keys.iter().enumerate() {
            if keys[..k].contains(key) {
                return Err(invalid(
                    "parameter.key",
                    format!("{key:?}"),
                    "swept twice".into(),
                ));
            }
            if key == "seed" {
                return Err(invalid(
                    "parameter.key",
                    "\"seed\"".into(),
                    "seeds are given by `seeds`, not as a parameter".into(),
                ));
            }
            // An unknown key would fail every run: refuse it now. (A bad
            // value only fails its own runs.)
            let first = &points[0].values[k].1;
            let mut sets = file.set.clone();
            sets.push(format!("{key}={first}"));
            if let Err(e) = Scenario::from_toml(&base_text, &file.base, &sets) {
                let m = e.to_string();
                if m.contains("unknown field")
                    || matches!(e, crate::scenario::ScenarioError::Override(..))
                {
                    return Err(invalid("parameter.key", format!("{key:?}"), m));
                }
            }
        }
        // seeds
        let seeds = match &file.seeds {
            None => vec![base_sc.seed],
            Some(toml::Value::Integer(n)) if (1..=100_000).contains(n) => (1..=*n as u64).collect(),
            Some(toml::Value::Array(a)) if !a.is_empty() => {
                let mut s = Vec::new();
                for v in a {
                    match v {
                        toml::Value::Integer(n) if *n >= 0 && !s.contains(&(*n as u64)) => {
                            s.push(*n as u64)
                        }
                        _ => {
                            return Err(invalid(
                                "seeds",
                                toml::Value::Array(a.clone()).to_string(),
                                format!("{v} is not a distinct integer ≥ 0"),
                            ))
                        }
                    }
                }
                s
            }
            Some(v) => {
                return Err(invalid(
                    "seeds",
                    v.to_string(),
                    "a count from 1 to 100000 (seeds 1..=n) or a non-empty list of integers ≥ 0"
                        .into(),
                ))
            }
        };
        // metrics
        let valid: Vec<&str> = METRICS.iter().map(|m| m.0).collect();
        let metrics = match &file.metrics {
            None => valid.iter().map(|s| s.to_string()).collect(),
            Some(list) => {
                if list.is_empty() {
                    return Err(invalid(
                        "metrics",
                        "[]".into(),
                        "name at least one metric (or leave the key out for all)".into(),
                    ));
                }
                for m in list {
                    if !valid.contains(&m.as_str()) {
                        return Err(invalid(
                            "metrics",
                            format!("{m:?}"),
                            format!("unknown metric; the metrics are: {}", valid.join(", ")),
                        ));
                    }
                }
                list.clone()
            }
        };
        let f = file.occlusion_fraction;
        if !(f > 0.0 && f < 1.0) {
            return Err(invalid(
                "occlusion_fraction",
                f.to_string(),
                "must be between 0 and 1 (exclusive)".into(),
            ));
        }
        Ok(Sweep {
            text: text.to_string(),
            origin: origin.to_string(),
            base,
            keys,
            points,
            seeds,
            metrics,
            file,
        })
    }

    /// Number of runs: points × seeds.
    pub fn n_runs(&self) -> usize {
        self.points.len() * self.seeds.len()
    }

    /// Every override of one run, seed last.
    pub fn sets(&self, point: usize, seed: u64) -> Vec<String> {
        let mut s = self.file.set.clone();
        for (k, v) in &self.points[point].values {
            s.push(format!("{k}={v}"));
        }
        s.push(format!("seed={seed}"));
        s
    }

    /// A run's directory name.
    pub fn run_dir_name(point: usize, seed: u64) -> String {
        format!("p{point:03}_s{seed}")
    }
}

/// The result record of one run (`result.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Point index.
    pub point: usize,
    /// Seed.
    pub seed: u64,
    /// The base preset or scenario.
    pub base: String,
    /// Every override, as `--set` takes them.
    pub sets: Vec<String>,
    /// `completed` or `failed`.
    pub status: String,
    /// Why it failed.
    pub error: Option<String>,
    /// Every metric of [`METRICS`] (empty when failed; None when undefined).
    pub metrics: BTreeMap<String, Option<f64>>,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub simulated_time_s: f64,
    /// Wall-clock time of the run (s): the only nondeterministic field.
    pub wall_s: f64,
}

/// Which of a sweep's runs an invocation does (for job arrays on a
/// cluster, docs/CLUSTER.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Part {
    /// Every run, then the tables and plots.
    #[default]
    All,
    /// The `k`-th of `n` disjoint shares (1-based): the runs whose index in
    /// (point, seed) order is `k − 1` modulo `n`. Writes the runs' own
    /// files only, so shares can run at once into one output directory.
    Shard {
        /// Which share, 1 to `n`.
        k: usize,
        /// How many shares.
        n: usize,
    },
    /// No run: the tables and plots from the runs already in the output
    /// directory (the shards'); runs not there are `pending`.
    Merge,
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct Options {
    /// Worker threads.
    pub jobs: usize,
    /// Which runs.
    pub part: Part,
    /// Rerun every run, even finished ones.
    pub force: bool,
    /// Set (Ctrl-C, or a test) to stop: in-flight runs are abandoned without
    /// a record and no new run starts.
    pub stop: Arc<AtomicBool>,
}

/// What a sweep invocation did.
#[derive(Clone, Debug)]
pub struct Report {
    /// Runs in the sweep.
    pub total: usize,
    /// Finished runs reused from an earlier invocation.
    pub skipped: usize,
    /// Runs run (and finished) by this invocation.
    pub ran: usize,
    /// Failed runs among all finished ones.
    pub failed: usize,
    /// Stopped before every run finished.
    pub interrupted: bool,
    /// Wall-clock time of this invocation (s).
    pub wall_s: f64,
    /// Worker threads used.
    pub jobs: usize,
    /// Load average (1 min) when the sweep started, if known.
    pub load_at_start: Option<f64>,
    /// Records by (point, seed) order; None for unfinished runs.
    pub records: Vec<Option<RunRecord>>,
    /// Plot files written (`DIR/plots/...`).
    pub plots: Vec<PathBuf>,
}

fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Metrics of a completed run from its diagnostics rows, its events and
/// final model.
fn metrics_of(
    diag: &str,
    events: &str,
    model: &crate::model::Model,
    scenario: &Scenario,
    occlusion_fraction: f64,
) -> BTreeMap<String, Option<f64>> {
    let rows = crate::run::output::diagnostics_rows(diag);
    let mut m = BTreeMap::new();
    let last = rows.last().cloned().unwrap_or_else(|| vec![f64::NAN; 15]);
    let (flux_ref, flux_end) = crate::run::output::flux_start_end(&rows);
    let occluded = if flux_ref.is_finite() && flux_ref > 0.0 {
        rows.iter()
            .find(|r| r[0] > 0.0 && r[12] < occlusion_fraction * flux_ref)
            .map_or(f64::NAN, |r| r[1])
    } else {
        f64::NAN
    };
    // per-wall counts: a wall is above or below the channel point by the
    // mean y of its vertices
    let (n_up, n_low) = model.wall_linked_by_side(&scenario.upper_walls());
    let (n_up, n_low) = (n_up as f64, n_low as f64);
    let (b_up, b_low) = model.biofilm_by_side(&scenario.upper_walls());
    let cap = crate::run::output::capture_stats(events, model.time());
    let values = [
        ("cells_end", last[2]),
        ("wall_linked_end", last[4]),
        ("cells_upper_wall", n_up),
        ("cells_lower_wall", n_low),
        ("biofilm_upper_wall", b_up as f64),
        ("biofilm_lower_wall", b_low as f64),
        (
            "captured_fraction",
            cap.captured as f64 / cap.inserted.max(1) as f64,
        ),
        ("time_to_capture_s", cap.mean_time_to_capture_s),
        ("free_time_s", cap.mean_free_s),
        ("tumbles_per_cell", cap.tumbles_per_cell),
        ("links_end", last[5] + last[6]),
        ("links_formed", last[7]),
        ("links_broken", last[8]),
        ("cells_inserted", last[9]),
        ("cells_removed", last[10]),
        ("flux_end_um2_s", flux_end),
        ("flux_end_ratio", flux_end / flux_ref),
        ("time_to_occlusion_s", occluded),
        ("max_speed_end_um_s", last[11]),
        ("mean_substrate_end", last[13]),
        ("min_substrate_end", last[14]),
    ];
    debug_assert_eq!(values.len(), METRICS.len());
    for (k, v) in values {
        m.insert(k.to_string(), v.is_finite().then_some(v));
    }
    m
}

/// A run's outcome: None when stopped, else its summary and metrics; the
/// message when it failed.
type Attempt = Result<Option<(crate::run::Summary, BTreeMap<String, Option<f64>>)>, String>;

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs one (point, seed) into `dir`; None when stopped before the end.
fn run_one(
    sweep: &Sweep,
    point: usize,
    seed: u64,
    dir: &Path,
    stop: &Arc<AtomicBool>,
) -> Option<RunRecord> {
    let t0 = std::time::Instant::now();
    let sets = sweep.sets(point, seed);
    let mut rec = RunRecord {
        point,
        seed,
        base: sweep.file.base.clone(),
        sets: sets.clone(),
        status: "failed".into(),
        error: None,
        metrics: BTreeMap::new(),
        steps: 0,
        simulated_time_s: 0.0,
        wall_s: 0.0,
    };
    // a stale directory (an interrupted or failed attempt) starts afresh
    if dir.exists() {
        let _ = std::fs::remove_dir_all(dir);
    }
    let attempt = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> Attempt {
        let mut sc = Scenario::load(&sweep.base, &sets).map_err(|e| e.to_string())?;
        if sweep.file.keep == Keep::Summary {
            sc.output.vtk_interval_s = None;
            sc.output.png_interval_s = None;
            sc.output.png_times_s.clear();
            sc.output.checkpoint_interval_s = None;
        }
        let mut sim = crate::run::Simulation::new(sc, Some(dir)).map_err(|e| e.to_string())?;
        sim.stop = stop.clone();
        let end = sim.scenario.end_step();
        let s = sim.run_until(end, &mut |_| {}).map_err(|e| e.to_string())?;
        if s.status == "interrupted" {
            return Ok(None);
        }
        let diag = std::fs::read_to_string(dir.join("diagnostics.csv"))
            .map_err(|e| format!("{}: {e}", dir.join("diagnostics.csv").display()))?;
        let events = std::fs::read_to_string(dir.join("events.csv")).unwrap_or_default();
        let m = metrics_of(
            &diag,
            &events,
            &sim.model,
            &sim.scenario,
            sweep.file.occlusion_fraction,
        );
        Ok(Some((s, m)))
    }));
    match attempt {
        Ok(Ok(None)) => return None,
        Ok(Ok(Some((s, m)))) => {
            rec.status = "completed".into();
            rec.metrics = m;
            rec.steps = s.steps;
            rec.simulated_time_s = s.simulated_time_s;
        }
        Ok(Err(e)) => rec.error = Some(e),
        Err(p) => rec.error = Some(format!("the run panicked: {}", panic_message(&*p))),
    }
    if stop.load(Ordering::Relaxed) && rec.status != "completed" {
        // a failure while stopping may be the stop's doing: no record
        return None;
    }
    if let Some(e) = &rec.error {
        tracing::warn!("point {point} seed {seed} failed: {e}");
    }
    if let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) {
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
            rec.steps = v["final_step"].as_u64().unwrap_or(rec.steps);
            rec.simulated_time_s = v["simulated_time_s"]
                .as_f64()
                .unwrap_or(rec.simulated_time_s);
        }
    }
    if sweep.file.keep == Keep::Summary {
        for f in ["cells.csv", "events.csv", "checkpoint.json"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
    }
    rec.wall_s = t0.elapsed().as_secs_f64();
    Some(rec)
}

fn read_record(path: &Path) -> Option<RunRecord> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// The (point, seed) pairs of `sweep` in run order: the run with index
/// `i` is `runs()[i]`.
fn runs_of(sweep: &Sweep) -> Vec<(usize, u64)> {
    (0..sweep.points.len())
        .flat_map(|p| sweep.seeds.iter().map(move |&s| (p, s)))
        .collect()
}

/// The records of the runs of `sweep` already finished in `out` (by run
/// index; None where a run is not there, did not complete, or was run
/// with other settings): what an invocation reuses.
pub fn finished_records(sweep: &Sweep, out: &Path) -> Vec<Option<RunRecord>> {
    let runs_dir = out.join("runs");
    runs_of(sweep)
        .into_iter()
        .map(|(p, s)| {
            let path = runs_dir.join(Sweep::run_dir_name(p, s)).join("result.json");
            read_record(&path).filter(|r| {
                r.status == "completed" && r.sets == sweep.sets(p, s) && r.base == sweep.file.base
            })
        })
        .collect()
}

/// The run indices of `sweep` not yet finished in `out`, in run order.
pub fn pending(sweep: &Sweep, out: &Path) -> Vec<usize> {
    let records = finished_records(sweep, out);
    (0..records.len())
        .filter(|&i| records[i].is_none())
        .collect()
}

/// Runs every point and seed of `sweep` into `out` on `opts.jobs` threads,
/// reusing finished runs; calls `progress(None, reused)` once before the
/// first run and `progress(Some(record), finished)` after each run (from the
/// worker thread). Writes `results.csv`, `summary.csv` and the
/// plots, also when stopped (unfinished runs are `pending`).
pub fn run(
    sweep: &Sweep,
    out: &Path,
    opts: &Options,
    progress: &(dyn Fn(Option<&RunRecord>, usize) + Sync),
) -> Result<Report, SweepError> {
    let t0 = std::time::Instant::now();
    let load_at_start = load_average();
    let oerr = |p: &Path| {
        let p = p.to_path_buf();
        move |e| OutputError { path: p, source: e }
    };
    // sweep.toml first: shards starting together into one directory see a
    // sweep there, not a foreign directory
    std::fs::create_dir_all(out).map_err(oerr(out))?;
    let written = out.join("sweep.toml");
    if std::fs::read_to_string(&written).ok().as_deref() != Some(sweep.text.as_str()) {
        // a temporary name of this process's own: shards write it at once
        let tmp = out.join(format!("sweep.toml.{}.tmp", std::process::id()));
        std::fs::write(&tmp, sweep.text.as_bytes()).map_err(oerr(&tmp))?;
        std::fs::rename(&tmp, &written).map_err(oerr(&written))?;
    }
    let runs_dir = out.join("runs");
    std::fs::create_dir_all(&runs_dir).map_err(oerr(&runs_dir))?;
    let jobs_list = runs_of(sweep);
    let mut records = finished_records(sweep, out);
    if opts.force {
        records.iter_mut().for_each(|r| *r = None);
    }
    let mut pending: Vec<usize> = (0..records.len())
        .filter(|&i| records[i].is_none())
        .collect();
    let skipped = jobs_list.len() - pending.len();
    match opts.part {
        Part::All => {}
        Part::Shard { k, n } => pending.retain(|&i| i % n == k - 1),
        Part::Merge => pending.clear(),
    }
    let share = match opts.part {
        Part::Shard { k, n } => (0..jobs_list.len()).filter(|i| i % n == k - 1).count(),
        _ => jobs_list.len(),
    };
    // the share's runs already finished before this invocation
    let reused_share = share - pending.len().min(share);
    progress(None, skipped);
    let results = Mutex::new(records);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(skipped);
    let first_error: Mutex<Option<SweepError>> = Mutex::new(None);
    let jobs = opts.jobs.max(1).min(pending.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                if opts.stop.load(Ordering::Relaxed) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = pending.get(k) else { break };
                let (p, s) = jobs_list[i];
                let dir = runs_dir.join(Sweep::run_dir_name(p, s));
                let Some(rec) = run_one(sweep, p, s, &dir, &opts.stop) else {
                    continue;
                };
                let text = serde_json::to_string_pretty(&rec).expect("record serialises");
                if let Err(e) = std::fs::create_dir_all(&dir)
                    .map_err(oerr(&dir))
                    .and_then(|_| write_atomic(&dir.join("result.json"), text.as_bytes()))
                {
                    first_error.lock().unwrap().get_or_insert(e.into());
                    opts.stop.store(true, Ordering::Relaxed);
                    break;
                }
                results.lock().unwrap()[i] = Some(rec.clone());
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(Some(&rec), n);
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap() {
        return Err(e);
    }
    let records = results.into_inner().unwrap();
    let finished = records.iter().filter(|r| r.is_some()).count();
    let failed = records
        .iter()
        .flatten()
        .filter(|r| r.status != "completed")
        .count();
    if let Part::Shard { k, n } = opts.part {
        // the share's runs only: the tables are the merge's
        let mine = |i: &usize| i % n == k - 1;
        let done_here = (0..records.len())
            .filter(mine)
            .filter(|&i| records[i].is_some())
            .count();
        return Ok(Report {
            total: share,
            skipped: reused_share,
            ran: done_here - reused_share,
            failed: (0..records.len())
                .filter(mine)
                .filter_map(|i| records[i].as_ref())
                .filter(|r| r.status != "completed")
                .count(),
            interrupted: done_here < share,
            wall_s: t0.elapsed().as_secs_f64(),
            jobs,
            load_at_start,
            records,
            plots: Vec::new(),
        });
    }
    write_atomic(
        &out.join("results.csv"),
        results_csv(sweep, &records).as_bytes(),
    )?;
    let summary = summarise(sweep, &records);
    write_atomic(
        &out.join("summary.csv"),
        summary_csv(sweep, &summary).as_bytes(),
    )?;
    let plots_dir = out.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(oerr(&plots_dir))?;
    let mut plots = Vec::new();
    let mut panels = Vec::new();
    for (mi, m) in sweep.metrics.iter().enumerate() {
        let mut row = Vec::new();
        for (k, key) in sweep.keys.iter().enumerate() {
            let img = plot(sweep, &summary, mi, k);
            let path = plots_dir.join(format!("{m}_vs_{}.png", file_safe(key)));
            img.save_png(&path).map_err(oerr(&path))?;
            plots.push(path);
            row.push(img);
        }
        panels.push(row);
    }
    let path = plots_dir.join("overview.png");
    overview(&panels).save_png(&path).map_err(oerr(&path))?;
    plots.push(path);
    Ok(Report {
        total: jobs_list.len(),
        skipped,
        ran: finished - skipped,
        failed,
        interrupted: finished < jobs_list.len(),
        wall_s: t0.elapsed().as_secs_f64(),
        jobs,
        load_at_start,
        records,
        plots,
    })
}

fn file_safe(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A CSV field, quoted when it needs to be.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number as written in the CSV files: integers as integers, others in
/// the shortest form that reads back exactly; empty when undefined.
pub fn fmt_num(x: Option<f64>) -> String {
    match x {
        Some(x) if x.is_finite() => {
            if x.fract() == 0.0 && x.abs() < 1e15 {
                format!("{}", x as i64)
            } else if (1e-3..1e7).contains(&x.abs()) {
                format!("{x}")
            } else {
                format!("{x:e}")
            }
        }
        _ => String::new(),
    }
}

/// `results.csv`: one row per run in (point, seed) order.
pub fn results_csv(sweep: &Sweep, records: &[Option<RunRecord>]) -> String {
    let mut head = vec!["point".to_string(), "seed".into()];
    head.extend(sweep.keys.iter().cloned());
    head.push("status".into());
    head.extend(sweep.metrics.iter().cloned());
    head.push("error".into());
    head.push("wall_s".into());
    let mut s = head
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    let mut i = 0;
    for (p, pt) in sweep.points.iter().enumerate() {
        for &seed in &sweep.seeds {
            let rec = records[i].as_ref();
            i += 1;
            let mut row = vec![p.to_string(), seed.to_string()];
            row.extend(pt.values.iter().map(|(_, v)| csv_field(v)));
            row.push(rec.map_or("pending".into(), |r| r.status.clone()));
            for m in &sweep.metrics {
                row.push(fmt_num(
                    rec.and_then(|r| r.metrics.get(m).copied().flatten()),
                ));
            }
            row.push(csv_field(
                rec.and_then(|r| r.error.as_deref()).unwrap_or(""),
            ));
            row.push(rec.map_or(String::new(), |r| format!("{:.3}", r.wall_s)));
            s.push_str(&row.join(","));
            s.push('\n');
        }
    }
    s
}

/// Mean, sample standard deviation and count of one metric at one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stat {
    /// Mean over the completed runs with the metric defined.
    pub mean: Option<f64>,
    /// Sample standard deviation (n − 1); None below 2 values.
    pub sd: Option<f64>,
    /// Number of values.
    pub n: usize,
}

/// One row of `summary.csv`.
#[derive(Clone, Debug)]
pub struct PointSummary {
    /// Point index.
    pub point: usize,
    /// Runs finished (completed or failed).
    pub finished: usize,
    /// Failed runs.
    pub failed: usize,
    /// Per metric, in the sweep's order.
    pub stats: Vec<Stat>,
}

/// Statistics per point over its seeds.
pub fn summarise(sweep: &Sweep, records: &[Option<RunRecord>]) -> Vec<PointSummary> {
    let ns = sweep.seeds.len();
    (0..sweep.points.len())
        .map(|p| {
            let recs: Vec<&RunRecord> = records[p * ns..(p + 1) * ns].iter().flatten().collect();
            let stats = sweep
                .metrics
                .iter()
                .map(|m| {
                    let v: Vec<f64> = recs
                        .iter()
                        .filter(|r| r.status == "completed")
                        .filter_map(|r| r.metrics.get(m).copied().flatten())
                        .collect();
                    let n = v.len();
                    let mean = (n > 0).then(|| v.iter().sum::<f64>() / n as f64);
                    let sd = mean.filter(|_| n > 1).map(|mu| {
                        (v.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
                    });
                    Stat { mean, sd, n }
                })
                .collect();
            PointSummary {
                point: p,
                finished: recs.len(),
                failed: recs.iter().filter(|r| r.status != "completed").count(),
                stats,
            }
        })
        .collect()
}

/// `summary.csv`: per point its values, runs, failures and per metric
/// mean, sd, n.
pub fn summary_csv(sweep: &Sweep, summary: &[PointSummary]) -> String {
    let mut head = vec!["point".to_string()];
    head.extend(sweep.keys.iter().cloned());
    head.push("runs".into());
    head.push("failed".into());
    for m in &sweep.metrics {
        head.push(format!("{m}_mean"));
        head.push(format!("{m}_sd"));
        head.push(format!("{m}_n"));
    }
    let mut s = head.join(",");
    s.push('\n');
    for ps in summary {
        let mut row = vec![ps.point.to_string()];
        row.extend(
            sweep.points[ps.point]
                .values
                .iter()
                .map(|(_, v)| csv_field(v)),
        );
        row.push(ps.finished.to_string());
        row.push(ps.failed.to_string());
        for st in &ps.stats {
            row.push(fmt_num(st.mean));
            row.push(fmt_num(st.sd));
            row.push(st.n.to_string());
        }
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// A short number for axis labels.
fn short(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-2..1e5).contains(&x.abs()) {
        let s = format!("{x:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{x:.2e}")
    }
}

const PALETTE: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [23, 190, 207],
];

/// One metric against one swept parameter: mean ± sd per point, one series
/// per combination of the other parameters' values. The swept values sit
/// at equal spacing along x, in numeric order when all are numbers.
pub fn plot(sweep: &Sweep, summary: &[PointSummary], metric: usize, param: usize) -> Image {
    let (w, h) = (640usize, 400usize);
    let mut img = Image::new(w, h);
    let black = [0, 0, 0];
    // x categories
    let mut xs: Vec<String> = Vec::new();
    let mut series: Vec<String> = Vec::new();
    for pt in &sweep.points {
        let x = &pt.values[param].1;
        if !xs.contains(x) {
            xs.push(x.clone());
        }
        let other = series_label(pt, param);
        if !series.contains(&other) {
            series.push(other);
        }
    }
    if xs.iter().all(|x| x.parse::<f64>().is_ok()) {
        xs.sort_by(|a, b| {
            a.parse::<f64>()
                .unwrap()
                .total_cmp(&b.parse::<f64>().unwrap())
        });
    }
    let shown = series.len().min(PALETTE.len());
    let top = 36.0 + 16.0 * shown as f64;
    let (left, right, bottom) = (96.0, 24.0, 48.0);
    let (x0, x1, y0, y1) = (left, w as f64 - right, h as f64 - bottom, top);
    img.text(
        &format!("{} vs {}", sweep.metrics[metric], sweep.keys[param]),
        8,
        8,
        black,
    );
    for (s, label) in series.iter().take(shown).enumerate() {
        let y = 30 + 16 * s as i64;
        for dx in 0..10 {
            for dy in 0..10 {
                img.put(12 + dx, y + dy, PALETTE[s]);
            }
        }
        img.text(
            if label.is_empty() { "all" } else { label },
            30,
            y - 2,
            black,
        );
    }
    img.line([x0, y0], [x1, y0], black, 1);
    img.line([x0, y0], [x0, y1], black, 1);
    // y range
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for ps in summary {
        let st = ps.stats[metric];
        if let Some(m) = st.mean {
            let sd = st.sd.unwrap_or(0.0);
            lo = lo.min(m - sd);
            hi = hi.max(m + sd);
        }
    }
    if !lo.is_finite() {
        img.text(
            "no data",
            (x0 + 20.0) as i64,
            ((y0 + y1) / 2.0) as i64,
            black,
        );
        return img;
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        lo -= 0.5 * hi.abs().max(1.0);
        hi += 0.5 * hi.abs().max(1.0);
    }
    let pad = 0.08 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let ypx = |v: f64| y0 - (y0 - y1) * (v - lo) / (hi - lo);
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let y = ypx(v);
        img.line([x0 - 5.0, y], [x0, y], black, 1);
        let label = short(v);
        img.text(
            &label,
            (x0 - 8.0) as i64 - 12 * label.chars().count() as i64,
            y as i64 - 7,
            black,
        );
    }
    let nx = xs.len();
    let xpx = |i: usize| x0 + (x1 - x0) * (i as f64 + 0.5) / nx as f64;
    for (i, x) in xs.iter().enumerate() {
        let px = xpx(i);
        img.line([px, y0], [px, y0 + 5.0], black, 1);
        let label: String = x.chars().take(12).collect();
        img.text(
            &label,
            px as i64 - 6 * label.chars().count() as i64,
            (y0 + 10.0) as i64,
            black,
        );
    }
    let spread = 8.0;
    for (s, label) in series.iter().enumerate().take(shown) {
        let col = PALETTE[s];
        let dx = spread * (s as f64 - (shown as f64 - 1.0) / 2.0);
        let mut pts: Vec<(usize, [f64; 2])> = Vec::new();
        for (ps, pt) in summary.iter().zip(&sweep.points) {
            if &series_label(pt, param) != label {
                continue;
            }
            let Some(i) = xs.iter().position(|x| *x == pt.values[param].1) else {
                continue;
            };
            let st = ps.stats[metric];
            let Some(m) = st.mean else { continue };
            let (px, py) = (xpx(i) + dx, ypx(m));
            if let Some(sd) = st.sd {
                img.line([px, ypx(m - sd)], [px, ypx(m + sd)], col, 2);
                img.line([px - 4.0, ypx(m - sd)], [px + 4.0, ypx(m - sd)], col, 2);
                img.line([px - 4.0, ypx(m + sd)], [px + 4.0, ypx(m + sd)], col, 2);
            }
            for ddx in -3..=3 {
                for ddy in -3..=3 {
                    img.put(px as i64 + ddx, py as i64 + ddy, col);
                }
            }
            pts.push((i, [px, py]));
        }
        pts.sort_by_key(|p| p.0);
        for seg in pts.windows(2) {
            img.line(seg[0].1, seg[1].1, col, 1);
        }
    }
    img
}

fn series_label(pt: &Point, param: usize) -> String {
    pt.values
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != param)
        .map(|(_, (key, v))| format!("{}={v}", key.rsplit('.').next().unwrap_or(key)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The plots side by side: a row per metric, a column per parameter.
fn overview(panels: &[Vec<Image>]) -> Image {
    let (pw, ph) = panels
        .first()
        .and_then(|r| r.first())
        .map_or((1, 1), |i| (i.w, i.h));
    let cols = panels.iter().map(|r| r.len()).max().unwrap_or(1).max(1);
    let mut img = Image::new(pw * cols, ph * panels.len().max(1));
    for (r, row) in panels.iter().enumerate() {
        for (c, p) in row.iter().enumerate() {
            for y in 0..p.h {
                let src = &p.rgb[y * p.w * 3..(y + 1) * p.w * 3];
                let k = ((r * ph + y) * img.w + c * pw) * 3;
                img.rgb[k..k + p.w * 3].copy_from_slice(src);
            }
        }
    }
    img
}

/// FNV-1a hash of the sweep file, to tell timings of different files apart.
pub fn text_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{:08x}", h >> 32)
}

const TIMINGS_START: &str = "<!-- timings: rows kept by jobs count for this sweep file -->";
const TIMINGS_END: &str = "<!-- /timings -->";

/// The markdown report of a sweep: the file, the summary table, the
/// overview plot (`image`, relative to the report) and a table of wall
/// times by jobs count. Timing rows of `previous` (an earlier report) for
/// the same sweep file and another jobs count are kept; this invocation's
/// timing is added only if it ran every run itself.
pub fn markdown(
    sweep: &Sweep,
    report: &Report,
    command: &str,
    machine: &str,
    image: &str,
    previous: Option<&str>,
) -> String {
    let hash = text_hash(&sweep.text);
    let mut rows: Vec<(usize, String)> = Vec::new();
    if let Some(prev) = previous {
        if let (Some(a), Some(b)) = (prev.find(TIMINGS_START), prev.find(TIMINGS_END)) {
            for line in prev[a..b].lines().filter(|l| l.starts_with("| ")) {
                let cells: Vec<&str> = line.split('|').map(|c| c.trim()).collect();
                let jobs = cells.get(1).and_then(|j| j.parse::<usize>().ok());
                if let (Some(j), Some(true)) = (jobs, cells.get(7).map(|c| *c == hash)) {
                    rows.push((j, line.to_string()));
                }
            }
        }
    }
    let fresh = report.skipped == 0 && !report.interrupted;
    if fresh {
        rows.retain(|(j, _)| *j != report.jobs);
        rows.push((
            report.jobs,
            format!(
                "| {} | {} | {:.1} | {:.1} | {} | {} | {} |",
                report.jobs,
                report.total,
                report.wall_s,
                report.wall_s / report.total.max(1) as f64,
                report
                    .load_at_start
                    .map_or("?".into(), |l| format!("{l:.2}")),
                machine,
                hash
            ),
        ));
    }
    rows.sort_by_key(|r| r.0);
    let mut s = String::new();
    let title = Path::new(&sweep.origin)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("sweep");
    s.push_str(&format!("# Sweep: {title}\n\n"));
    s.push_str(&format!(
        "Generated by `{command}`; regenerate rather than edit. {}\n\n",
        sweep.file.description
    ));
    s.push_str(&format!(
        "{} points × {} seeds = {} runs, {} failed{}.\n\n",
        sweep.points.len(),
        sweep.seeds.len(),
        report.total,
        report.failed,
        if report.interrupted {
            " (interrupted: some runs unfinished)"
        } else {
            ""
        }
    ));
    s.push_str(&format!(
        "## The sweep file ({})\n\n```toml\n{}",
        sweep.origin, sweep.text
    ));
    if !sweep.text.ends_with('\n') {
        s.push('\n');
    }
    s.push_str("```\n\n## Results (summary.csv: mean ± sd over the seeds, n values)\n\n");
    let summary = summarise(sweep, &report.records);
    let mut head = vec!["point".to_string()];
    head.extend(sweep.keys.iter().map(|k| format!("`{k}`")));
    head.push("runs (failed)".into());
    head.extend(sweep.metrics.iter().map(|m| format!("`{m}`")));
    s.push_str(&format!("| {} |\n", head.join(" | ")));
    s.push_str(&format!("|{}\n", "---|".repeat(head.len())));
    let sig = |x: Option<f64>| {
        x.map_or("–".to_string(), |v| {
            format!("{:.4}", v)
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        })
    };
    for ps in &summary {
        let mut row = vec![ps.point.to_string()];
        row.extend(sweep.points[ps.point].values.iter().map(|(_, v)| v.clone()));
        row.push(format!("{} ({})", ps.finished, ps.failed));
        for st in &ps.stats {
            row.push(match (st.mean, st.sd) {
                (Some(m), Some(sd)) => format!("{} ± {} (n={})", sig(Some(m)), sig(Some(sd)), st.n),
                (Some(m), None) => format!("{} (n={})", sig(Some(m)), st.n),
                _ => "–".into(),
            });
        }
        s.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    s.push_str("\nMetrics:\n\n");
    for m in &sweep.metrics {
        if let Some((_, what)) = METRICS.iter().find(|(n, _)| n == m) {
            s.push_str(&format!("- `{m}`: {what}\n"));
        }
    }
    s.push_str(&format!(
        "\n## Plots\n\nEach metric against each swept parameter (mean ± sd over the seeds; one series per value of the other parameters); one PNG per pair in the sweep's `plots/`.\n\n![sweep plots]({image})\n\n"
    ));
    s.push_str("## Wall time\n\nThe whole sweep, by worker threads (`--jobs`); load average (1 min) when it started, the machine being shared.\n\n");
    s.push_str(TIMINGS_START);
    s.push_str("\n\n| jobs | runs | wall time (s) | s per run | load at start | machine | sweep file hash |\n|---|---|---|---|---|---|---|\n");
    for (_, r) in &rows {
        s.push_str(r);
        s.push('\n');
    }
    s.push('\n');
    s.push_str(TIMINGS_END);
    s.push('\n');
    if !fresh {
        s.push_str(&format!(
            "\nThis invocation reused {} finished runs (or was interrupted): its wall time, {:.1} s, is not a sweep timing and is not in the table.\n",
            report.skipped, report.wall_s
        ));
    }
    s
}
