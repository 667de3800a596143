//! `biofilm-ib reproduce`: the paper's six experiments (§4.1–4.4, Figs. 2–7)
//! as full runs over several seeds, the measured outcomes beside the
//! paper's claims, and `docs/REPRODUCTION.md`.
//!
//! Each (experiment, seed) runs into `DIR/<preset>/seed<N>` exactly as
//! `biofilm-ib run <preset> --seed N` would (so a run made by hand in that
//! place is reused). A run counts as done when its `summary.json` says
//! `completed` and its `scenario.toml` is the scenario this command would
//! run; then only its measurements are (re)computed, from its files:
//! `diagnostics.csv`, and the final state in `checkpoint.json`.
//!
//! Measurements (all at the end of a run unless said otherwise):
//! * counts from the last `diagnostics.csv` row (cells introduced, in the
//!   channel, wall-linked, links formed and broken);
//! * `flux_end_ratio`: mean volume flux over the last 5 % of the run over
//!   the flux at the first output row after t = 0 (occlusion shows as a
//!   collapse of this ratio);
//! * cells linked to the upper / lower wall (from the final links), and
//!   cells whose centroid lies within 4 µm of each wall;
//! * substrate in the bulk (fluid nodes ≥ 5 µm from every wall) against the
//!   substrate within 2 µm of a wall;
//! * the expansion: wall-linked cells whose centroid lies within 5 µm of a
//!   corner of the walls (an interior polyline vertex; salient where more
//!   than half of a 2 µm disc about it is fluid, re-entrant otherwise),
//!   against the number expected if attachment were uniform along the walls
//!   (the fraction of the fluid nodes 0.5–2 µm from a wall — where a linked
//!   centroid sits — that lie within 5 µm of such corners).

use crate::model::Model;
use crate::run::output::OutputError;
use crate::scenario::{Scenario, ScenarioError, UM};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// One of the paper's experiments.
#[derive(Clone, Copy, Debug)]
pub struct Experiment {
    /// The preset.
    pub preset: &'static str,
    /// The paper's figure and section.
    pub figure: &'static str,
    /// What the paper reports.
    pub claim: &'static str,
    /// Picture times of the figure's panels (s).
    pub panels: &'static [f64],
}

/// The six experiments, in the paper's order.
pub const EXPERIMENTS: [Experiment; 6] = [
    Experiment {
        preset: "fig2-motile-strong",
        figure: "Fig. 2 (§4.1.1)",
        claim: "motile cells, strong links: ≈125 cells introduced, 64 in the channel at 1.24 s, no link breaks, the channel occluded",
        panels: &[0.0, 0.30, 0.61, 1.24],
    },
    Experiment {
        preset: "fig3-motile-weak",
        figure: "Fig. 3 (§4.1.2)",
        claim: "motile cells, weak links: links break and re-form many times, no occlusion",
        panels: &[0.0, 0.006, 0.025, 0.093, 0.303, 0.619],
    },
    Experiment {
        preset: "fig4-nonmotile-weak",
        figure: "Fig. 4 (§4.1.3)",
        claim: "nonmotile cells, weak links: far fewer wall-linked cells than the motile ones of Fig. 3",
        panels: &[0.0, 0.087, 0.149, 0.299, 0.547],
    },
    Experiment {
        preset: "fig5-chemotaxis-both-walls",
        figure: "Fig. 5 (§4.2)",
        claim: "chemotaxis, both walls saturated: a depleted bulk with boundary layers at the walls, cells accumulate at the walls",
        panels: &[0.41, 0.61, 0.92, 1.24],
    },
    Experiment {
        preset: "fig6-chemotaxis-upper-wall",
        figure: "Fig. 6 (§4.3)",
        claim: "chemotaxis, upper wall saturated, lower insulated: far more cells on the upper wall than on the lower",
        panels: &[0.05, 0.61, 1.23, 2.49],
    },
    Experiment {
        preset: "fig7-expansion",
        figure: "Fig. 7 (§4.4)",
        claim: "motile cells in an expansion: attachment at the corners of the expansion",
        panels: &[0.012, 2.49],
    },
];

/// Errors of the reproduction command.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// Bad input.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A run failed or its files could not be read.
    #[error("{0}")]
    Run(String),
    /// A run directory holds something other than this run (another
    /// scenario, e.g. a shortened run, or foreign files): never deleted.
    #[error("{0} holds files that are not a run of this scenario (a different --end-s, an edited preset, or other files): choose another --out or remove it")]
    Foreign(PathBuf),
}

/// How to run the reproduction.
#[derive(Clone, Debug)]
pub struct Options {
    /// Seeds of every experiment.
    pub seeds: Vec<u64>,
    /// Runs at a time.
    pub jobs: usize,
    /// Shorten every run to this end time (s) (for a quick look or a test);
    /// None: the paper's durations.
    pub end_s: Option<f64>,
    /// Only these presets (empty: all six).
    pub only: Vec<String>,
    /// `KEY=VALUE` settings applied to every experiment (as `run --set`),
    /// e.g. `fluid.scheme=divergence-free` to rerun them on another scheme.
    pub sets: Vec<String>,
    /// Set to stop: runs in flight are abandoned (their checkpoint is kept).
    pub stop: Arc<AtomicBool>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            seeds: vec![1, 2, 3, 4, 5],
            jobs: 1,
            end_s: None,
            only: Vec::new(),
            sets: Vec::new(),
            stop: Arc::default(),
        }
    }
}

/// The measurements of one finished run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The experiment's preset.
    pub preset: &'static str,
    /// Seed.
    pub seed: u64,
    /// Its output directory.
    pub dir: PathBuf,
    /// Wall-clock time of the run (s), from its `summary.json`.
    pub wall_s: f64,
    /// Simulated time (s).
    pub time_s: f64,
    /// Steps.
    pub steps: u64,
    /// The run's grid (`[nx, ny]`) and time step (s), from its scenario.
    pub grid: [usize; 2],
    /// See `grid`.
    pub dt_s: f64,
    /// Named measurements (see the module documentation).
    pub m: BTreeMap<&'static str, f64>,
    /// Over time, at the figure's panel times: `[t (s), cells in the
    /// channel, wall-linked cells, flux / flux at the start]` (NaN where the
    /// run has no output row within one interval of `t`).
    pub over_time: Vec<[f64; 4]>,
}

impl RunResult {
    /// A measurement, NaN when absent.
    pub fn get(&self, k: &str) -> f64 {
        self.m.get(k).copied().unwrap_or(f64::NAN)
    }
}

/// The scenario of one (experiment, seed), as `run <preset> --seed N
/// [--end-s T] [--set K=V …]` builds it.
pub fn scenario_of(
    preset: &str,
    seed: u64,
    end_s: Option<f64>,
    extra: &[String],
) -> Result<Scenario, ScenarioError> {
    let mut sets = extra.to_vec();
    sets.push(format!("seed={seed}"));
    if let Some(t) = end_s {
        sets.push(format!("time.end_s={t:e}"));
    }
    Scenario::load(preset, &sets)
}

/// Builds every scenario `opts` would run, so that a bad setting is
/// refused before hours of runs rather than after.
pub fn check_settings(opts: &Options) -> Result<(), ScenarioError> {
    for e in EXPERIMENTS {
        if opts.only.is_empty() || opts.only.iter().any(|o| o == e.preset) {
            for &seed in &opts.seeds {
                scenario_of(e.preset, seed, opts.end_s, &opts.sets)?;
            }
        }
    }
    Ok(())
}

/// The line a report made with `sets` carries under its title.
pub fn settings_note(sets: &[String]) -> String {
    format!(
        "**Settings applied to every experiment:** {}. This report does not stand for the presets as they are.\n\n",
        sets.iter()
            .map(|s| format!("`{s}`"))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// Whether `dir` holds a completed run of `sc`.
fn is_done(dir: &Path, sc: &Scenario) -> bool {
    let ok_summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| {
            v["status"] == "completed" && v["final_step"].as_u64() == Some(sc.end_step())
        });
    let same = std::fs::read_to_string(dir.join("scenario.toml"))
        .ok()
        .and_then(|t| Scenario::from_toml(&t, "scenario.toml", &[]).ok())
        .is_some_and(|done| done.resolved() == sc.resolved());
    ok_summary && same && dir.join("checkpoint.json").exists()
}

/// Runs one (experiment, seed) into `dir` unless it is done; false if
/// stopped. A run of the same scenario that was interrupted continues from
/// its checkpoint (bit for bit, as `resume`); a directory holding anything
/// else is refused, never deleted.
pub(crate) fn ensure_run(
    sc: &Scenario,
    dir: &Path,
    stop: &Arc<AtomicBool>,
) -> Result<bool, ReproduceError> {
    if is_done(dir, sc) {
        return Ok(true);
    }
    let same_scenario = std::fs::read_to_string(dir.join("scenario.toml"))
        .ok()
        .and_then(|t| Scenario::from_toml(&t, "scenario.toml", &[]).ok())
        .is_some_and(|done| done.resolved() == sc.resolved());
    let empty = std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_none());
    let resumable = same_scenario && dir.join("checkpoint.json").exists();
    if !empty && !resumable {
        return Err(ReproduceError::Foreign(dir.to_path_buf()));
    }
    let mut sim = if resumable {
        tracing::info!("{}: continuing from its checkpoint", dir.display());
        crate::run::Simulation::resume(dir, &[])
    } else {
        std::fs::create_dir_all(dir).map_err(|e| OutputError {
            path: dir.to_path_buf(),
            source: e,
        })?;
        crate::run::Simulation::new(sc.clone(), Some(dir))
    }
    .map_err(|e| ReproduceError::Run(format!("{}: {e}", dir.display())))?;
    sim.stop = stop.clone();
    let s = sim
        .run_until(sc.end_step(), &mut |_| {})
        .map_err(|e| ReproduceError::Run(format!("{}: {e}", dir.display())))?;
    Ok(s.status == "completed")
}

/// The final model of a finished run, from its scenario and checkpoint.
pub fn final_model(dir: &Path) -> Result<(Scenario, Model), ReproduceError> {
    let read = |name: &str| {
        std::fs::read(dir.join(name))
            .map_err(|e| ReproduceError::Run(format!("{}: {e}", dir.join(name).display())))
    };
    let text = String::from_utf8_lossy(&read("scenario.toml")?).into_owned();
    let sc = Scenario::from_toml(&text, "scenario.toml", &[])?;
    let ck: crate::run::output::Checkpoint = serde_json::from_slice(&read("checkpoint.json")?)
        .map_err(|e| ReproduceError::Run(format!("{}/checkpoint.json: {e}", dir.display())))?;
    let mut model = Model::from_scenario(&sc)?;
    model.restore(ck.state);
    Ok((sc, model))
}

/// `diagnostics.csv` rows as numbers.
fn diagnostics(dir: &Path) -> Result<Vec<Vec<f64>>, ReproduceError> {
    let p = dir.join("diagnostics.csv");
    let text = std::fs::read_to_string(&p)
        .map_err(|e| ReproduceError::Run(format!("{}: {e}", p.display())))?;
    Ok(crate::run::output::diagnostics_rows(&text))
}

/// Column of `diagnostics.csv` in the row nearest to time `t`; NaN when no
/// row lies within one output interval `every` (s) of it.
fn at_time(rows: &[Vec<f64>], t: f64, every: f64, col: usize) -> f64 {
    rows.iter()
        .min_by(|a, b| (a[1] - t).abs().total_cmp(&(b[1] - t).abs()))
        .filter(|r| (r[1] - t).abs() <= every)
        .map_or(f64::NAN, |r| r[col])
}

/// The measurements of a finished run in `dir`.
pub fn measure(preset: &'static str, seed: u64, dir: &Path) -> Result<RunResult, ReproduceError> {
    let rows = diagnostics(dir)?;
    let (sc, model) = final_model(dir)?;
    let summary: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let last = rows.last().cloned().unwrap_or_else(|| vec![f64::NAN; 15]);
    let t_end = last[1];
    let (flux_ref, flux_end) = crate::run::output::flux_start_end(&rows);
    let mut m = BTreeMap::new();
    m.insert("cells_inserted", last[9]);
    m.insert("cells_removed", last[10]);
    m.insert("cells_end", last[2]);
    m.insert("wall_linked_end", last[4]);
    m.insert("links_formed", last[7]);
    m.insert("links_broken", last[8]);
    m.insert("flux_end_ratio", flux_end / flux_ref);
    m.insert("flux_ratio_at_0.619s", {
        let r: Vec<f64> = rows
            .iter()
            .filter(|r| (r[1] - 0.619).abs() <= 0.031)
            .map(|r| r[12])
            .collect();
        if r.is_empty() {
            f64::NAN
        } else {
            r.iter().sum::<f64>() / r.len() as f64 / flux_ref
        }
    });
    m.insert(
        "wall_linked_at_0.547s",
        at_time(&rows, 0.547, sc.output.interval_s, 4),
    );
    m.insert("max_cells", rows.iter().map(|r| r[2]).fold(0.0, f64::max));

    let grid = model.params.grid;
    let walls = &model.state.walls;
    let upper = sc.upper_walls();
    // Wall-linked cells per wall, and centroids near each wall.
    let (up, low) = model.wall_linked_by_side(&upper);
    let (mut near_up, mut near_low) = (0.0, 0.0);
    for c in &model.state.cells {
        let p = c.ring.centroid();
        for (w, &is_up) in walls.iter().zip(&upper) {
            if crate::model::structure::distance_to_wall(&grid, w, p) < 4.0 * UM {
                if is_up {
                    near_up += 1.0;
                } else {
                    near_low += 1.0;
                }
            }
        }
    }
    m.insert("cells_upper_wall", up as f64);
    m.insert("cells_lower_wall", low as f64);
    // The biofilm on each wall: attached directly or through a chain of links.
    let (bup, blow) = model.biofilm_by_side(&upper);
    m.insert("biofilm_upper_wall", bup as f64);
    m.insert("biofilm_lower_wall", blow as f64);
    // How long inserted cells swam before their first link, and how often
    // they tumbled meanwhile (chemotaxis needs tumbles to act).
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap_or_default();
    let cap = crate::run::output::capture_stats(&events, model.time());
    m.insert("inserted_captured", cap.captured as f64);
    m.insert("time_to_capture_s", cap.mean_time_to_capture_s);
    m.insert("free_time_s", cap.mean_free_s);
    m.insert("tumbles_per_cell", cap.tumbles_per_cell);
    m.insert("near_upper_wall", near_up);
    m.insert("near_lower_wall", near_low);
    let n_cells = model.state.cells.len() as f64;
    m.insert(
        "near_wall_fraction",
        (near_up + near_low) / n_cells.max(1.0),
    );

    // Substrate: bulk (≥ 5 µm from every wall) against near-wall (< 2 µm).
    if sc.substrate.enabled {
        let (mut bulk, mut nb, mut wall, mut nw) = (0.0, 0.0, 0.0, 0.0);
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                let k = j * grid.nx + i;
                if !model.region[k] {
                    continue;
                }
                let p = [i as f64 * grid.hx, j as f64 * grid.hy];
                let d = walls
                    .iter()
                    .map(|w| crate::model::structure::distance_to_wall(&grid, w, p))
                    .fold(f64::INFINITY, f64::min);
                if d >= 5.0 * UM {
                    bulk += model.state.c[k];
                    nb += 1.0;
                } else if d < 2.0 * UM {
                    wall += model.state.c[k];
                    nw += 1.0;
                }
            }
        }
        m.insert("substrate_bulk", bulk / nb);
        m.insert("substrate_wall", wall / nw);
    }

    // Corners: interior vertices of the wall polylines, salient (the fluid
    // wraps around them: more than half of a 2 µm disc about the vertex is
    // fluid region) or re-entrant (less than half).
    let corners: Vec<([f64; 2], bool)> = sc
        .walls
        .iter()
        .flat_map(|w| {
            let n = w.vertices_um.len();
            w.vertices_um[1..n.saturating_sub(1).max(1)]
                .iter()
                .map(|v| [v[0] * UM, v[1] * UM])
                .collect::<Vec<_>>()
        })
        .map(|q| {
            let (mut fluid, mut all) = (0usize, 0usize);
            for j in 0..grid.ny {
                for i in 0..grid.nx {
                    let d = grid.min_image(q, [i as f64 * grid.hx, j as f64 * grid.hy]);
                    if d[0] * d[0] + d[1] * d[1] < (2.0 * UM) * (2.0 * UM) {
                        all += 1;
                        fluid += usize::from(model.region[j * grid.nx + i]);
                    }
                }
            }
            (q, 2 * fluid > all)
        })
        .collect();
    if !corners.is_empty() {
        let near = |p: [f64; 2], salient: bool| {
            corners.iter().any(|&(q, s)| {
                let d = grid.min_image(q, p);
                s == salient && (d[0] * d[0] + d[1] * d[1]).sqrt() < 5.0 * UM
            })
        };
        let linked: Vec<[f64; 2]> = model
            .state
            .cells
            .iter()
            .filter(|c| {
                model.state.links.iter().any(|k| {
                    k.cell == c.id && matches!(k.target, crate::model::links::Target::Wall { .. })
                })
            })
            .map(|c| c.ring.centroid())
            .collect();
        // Where a wall-linked centroid can sit: fluid nodes 0.5–2 µm from a
        // wall (a cell radius off it), the baseline of uniform attachment.
        let mut wall_pts: Vec<[f64; 2]> = Vec::new();
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                if !model.region[j * grid.nx + i] {
                    continue;
                }
                let p = [i as f64 * grid.hx, j as f64 * grid.hy];
                let d = walls
                    .iter()
                    .map(|w| crate::model::structure::distance_to_wall(&grid, w, p))
                    .fold(f64::INFINITY, f64::min);
                if (0.5 * UM..=2.0 * UM).contains(&d) {
                    wall_pts.push(p);
                }
            }
        }
        for (salient, name, expected) in [
            (
                true,
                "wall_linked_at_salient_corners",
                "salient_expected_if_uniform",
            ),
            (
                false,
                "wall_linked_at_reentrant_corners",
                "reentrant_expected_if_uniform",
            ),
        ] {
            let at = linked.iter().filter(|&&p| near(p, salient)).count() as f64;
            let frac = wall_pts.iter().filter(|&&p| near(p, salient)).count() as f64
                / wall_pts.len().max(1) as f64;
            m.insert(name, at);
            m.insert(expected, frac * linked.len() as f64);
        }
    }
    // The cells' mean enclosed area against a newborn ring's (every cell is
    // born a regular N-gon of radius R): at the end and the largest
    // departure over the run, from diagnostics.csv.
    let (n, r) = (
        model.params.ring_points as f64,
        model.params.cell_radius / crate::scenario::UM,
    );
    let born = 0.5 * n * r * r * (std::f64::consts::TAU / n).sin();
    let drift: Vec<f64> = rows
        .iter()
        .filter_map(|row| row.get(16))
        .filter(|a| a.is_finite())
        .map(|a| a / born - 1.0)
        .collect();
    m.insert("area_drift_end", drift.last().copied().unwrap_or(f64::NAN));
    m.insert(
        "area_drift_worst",
        drift
            .iter()
            .copied()
            .max_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap_or(f64::NAN),
    );
    let panels = EXPERIMENTS
        .iter()
        .find(|e| e.preset == preset)
        .map_or(&[][..], |e| e.panels);
    let every = sc.output.interval_s;
    let over_time = panels
        .iter()
        .map(|&t| {
            [
                t,
                at_time(&rows, t, every, 2),
                at_time(&rows, t, every, 4),
                at_time(&rows, t, every, 12) / flux_ref,
            ]
        })
        .collect();
    Ok(RunResult {
        over_time,
        preset,
        seed,
        dir: dir.to_path_buf(),
        wall_s: summary["wall_s"].as_f64().unwrap_or(f64::NAN),
        time_s: t_end,
        steps: summary["final_step"].as_u64().unwrap_or(0),
        grid: [sc.domain.nx, sc.domain.ny],
        dt_s: sc.time.dt_s,
        m,
    })
}

/// Runs (or reuses) every (experiment, seed) with `opts.jobs` at a time and
/// measures them. `progress(done, total, what)` after each run.
pub fn run(
    out: &Path,
    opts: &Options,
    progress: &(dyn Fn(usize, usize, &str) + Sync),
) -> Result<Vec<RunResult>, ReproduceError> {
    let exps: Vec<&Experiment> = EXPERIMENTS
        .iter()
        .filter(|e| opts.only.is_empty() || opts.only.iter().any(|o| o == e.preset))
        .collect();
    for o in &opts.only {
        if !EXPERIMENTS.iter().any(|e| e.preset == o) {
            return Err(ScenarioError::UnknownPreset(o.clone()).into());
        }
    }
    let mut jobs = Vec::new();
    for e in &exps {
        for &s in &opts.seeds {
            let sc = scenario_of(e.preset, s, opts.end_s, &opts.sets)?;
            jobs.push((e.preset, s, sc));
        }
    }
    // Longest runs first, so that the workers finish together.
    jobs.sort_by_key(|j| std::cmp::Reverse(j.2.end_step()));
    let total = jobs.len();
    let queue = Mutex::new(jobs.into_iter().collect::<Vec<_>>());
    let results = Mutex::new(Vec::new());
    let errors = Mutex::new(Vec::new());
    let done = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1) {
            scope.spawn(|| loop {
                if opts.stop.load(Ordering::Relaxed) {
                    return;
                }
                let job = {
                    let mut q = queue.lock().unwrap_or_else(|e| e.into_inner());
                    if q.is_empty() {
                        return;
                    }
                    q.remove(0)
                };
                let (preset, seed, sc) = job;
                let dir = out.join(preset).join(format!("seed{seed}"));
                let outcome = ensure_run(&sc, &dir, &opts.stop).and_then(|finished| {
                    if finished {
                        measure(preset, seed, &dir).map(Some)
                    } else {
                        Ok(None)
                    }
                });
                match outcome {
                    Ok(Some(r)) => results.lock().unwrap_or_else(|e| e.into_inner()).push(r),
                    Ok(None) => {}
                    Err(e) => errors
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push(e.to_string()),
                }
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(n, total, &format!("{preset} seed {seed}"));
            });
        }
    });
    let errors = errors.into_inner().unwrap_or_else(|e| e.into_inner());
    if !errors.is_empty() {
        return Err(ReproduceError::Run(errors.join("; ")));
    }
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    let order = |p: &str| EXPERIMENTS.iter().position(|e| e.preset == p).unwrap_or(0);
    results.sort_by_key(|r| (order(r.preset), r.seed));
    Ok(results)
}

/// Mean and sample standard deviation.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n.max(1.0);
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}

fn fmt(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if (x == x.round() && x.abs() < 1e6) || x.abs() >= 100.0 {
        format!("{x:.0}")
    } else if 2.0 * x == (2.0 * x).round() && x.abs() >= 1.0 {
        // a median of an even count of whole numbers
        format!("{x:.1}")
    } else if x.abs() >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

/// The metrics shown for each experiment.
fn shown(preset: &str) -> &'static [(&'static str, &'static str)] {
    const COMMON: [(&str, &str); 6] = [
        ("cells_inserted", "introduced"),
        ("cells_end", "in channel"),
        ("wall_linked_end", "wall-linked"),
        ("links_formed", "links formed"),
        ("links_broken", "links broken"),
        ("flux_end_ratio", "flux end / start"),
    ];
    match preset {
        "fig4-nonmotile-weak" | "fig3-motile-weak" => &[
            ("cells_inserted", "introduced"),
            ("cells_end", "in channel"),
            ("wall_linked_end", "wall-linked"),
            ("wall_linked_at_0.547s", "wall-linked at 0.547 s"),
            ("links_formed", "links formed"),
            ("links_broken", "links broken"),
            ("flux_end_ratio", "flux end / start"),
        ],
        "fig5-chemotaxis-both-walls" => &[
            ("cells_inserted", "introduced"),
            ("cells_end", "in channel"),
            ("wall_linked_end", "wall-linked"),
            ("near_wall_fraction", "centroids ≤ 4 µm from a wall"),
            ("substrate_bulk", "c bulk"),
            ("substrate_wall", "c ≤ 2 µm from walls"),
            ("flux_end_ratio", "flux end / start"),
        ],
        "fig6-chemotaxis-upper-wall" => &[
            ("cells_inserted", "introduced"),
            ("cells_end", "in channel"),
            ("biofilm_upper_wall", "biofilm on upper wall"),
            ("biofilm_lower_wall", "biofilm on lower wall"),
            ("cells_upper_wall", "linked to upper wall"),
            ("cells_lower_wall", "linked to lower wall"),
            ("time_to_capture_s", "s free before a link"),
            ("tumbles_per_cell", "tumbles per cell"),
            ("near_upper_wall", "≤ 4 µm from upper"),
            ("near_lower_wall", "≤ 4 µm from lower"),
            ("substrate_bulk", "c bulk"),
        ],
        "fig7-expansion" => &[
            ("cells_inserted", "introduced"),
            ("cells_end", "in channel"),
            ("wall_linked_end", "wall-linked"),
            (
                "wall_linked_at_salient_corners",
                "wall-linked ≤ 5 µm from a salient corner",
            ),
            ("salient_expected_if_uniform", "expected if uniform"),
            (
                "wall_linked_at_reentrant_corners",
                "≤ 5 µm from a re-entrant corner",
            ),
            ("reentrant_expected_if_uniform", "expected if uniform"),
            ("flux_end_ratio", "flux end / start"),
        ],
        "fig2-motile-strong" => &[
            ("cells_inserted", "introduced"),
            ("cells_end", "in channel"),
            ("wall_linked_end", "wall-linked"),
            ("links_formed", "links formed"),
            ("links_broken", "links broken"),
            ("flux_ratio_at_0.619s", "flux at 0.619 s / start"),
            ("flux_end_ratio", "flux end / start"),
        ],
        _ => &COMMON,
    }
}

/// One verdict: a claim, the numbers behind it and whether they hold.
#[derive(Clone, Debug)]
pub struct Check {
    /// The paper's finding.
    pub finding: String,
    /// What we measured.
    pub measured: String,
    /// Whether it holds in every seed.
    pub holds: bool,
}

fn values<'a>(results: &'a [RunResult], preset: &str, k: &'a str) -> Vec<f64> {
    results
        .iter()
        .filter(|r| r.preset == preset)
        .map(|r| r.get(k))
        .collect()
}

fn list(v: &[f64]) -> String {
    v.iter().map(|&x| fmt(x)).collect::<Vec<_>>().join(", ")
}

/// The paper's qualitative findings checked seed by seed.
pub fn checks(results: &[RunResult]) -> Vec<Check> {
    let mut out = Vec::new();
    let f2 = values(results, "fig2-motile-strong", "flux_end_ratio");
    let f3 = values(results, "fig3-motile-weak", "flux_end_ratio");
    if !f2.is_empty() && !f3.is_empty() {
        let b2 = values(results, "fig2-motile-strong", "links_broken");
        let b3 = values(results, "fig3-motile-weak", "links_broken");
        out.push(Check {
            finding: "strong links occlude the channel; weak links do not (flux over the last 5 % of the run against its start: below 0.1 counts as occluded)".into(),
            measured: format!(
                "flux end/start: strong {}, weak {}",
                list(&f2),
                list(&f3)
            ),
            holds: f2.iter().all(|&x| x < 0.1) && f3.iter().all(|&x| x > 0.1),
        });
        let n2 = values(results, "fig2-motile-strong", "links_formed");
        let n3 = values(results, "fig3-motile-weak", "links_formed");
        out.push(Check {
            finding: "strong links never break; weak links break and re-form many times".into(),
            measured: format!(
                "links broken / formed: strong {}, weak {}",
                b2.iter()
                    .zip(&n2)
                    .map(|(b, n)| format!("{} / {}", fmt(*b), fmt(*n)))
                    .collect::<Vec<_>>()
                    .join(", "),
                b3.iter()
                    .zip(&n3)
                    .map(|(b, n)| format!("{} / {}", fmt(*b), fmt(*n)))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            holds: b2.iter().all(|&x| x == 0.0) && b3.iter().all(|&x| x > 0.0),
        });
    }
    let w3 = values(results, "fig3-motile-weak", "wall_linked_at_0.547s");
    let w4 = values(results, "fig4-nonmotile-weak", "wall_linked_at_0.547s");
    if !w3.is_empty() && !w4.is_empty() {
        let (m3, m4) = (mean_sd(&w3).0, mean_sd(&w4).0);
        out.push(Check {
            finding: "motile cells form more wall links than nonmotile ones (Fig. 3 against Fig. 4, both weak links)".into(),
            measured: format!(
                "wall-linked cells at 0.547 s, seed by seed: motile {} (mean {}), nonmotile {} (mean {})",
                list(&w3),
                fmt(m3),
                list(&w4),
                fmt(m4)
            ),
            holds: w3.len() == w4.len() && w3.iter().zip(&w4).all(|(a, b)| a > b),
        });
    }
    let b = values(results, "fig5-chemotaxis-both-walls", "substrate_bulk");
    let w = values(results, "fig5-chemotaxis-both-walls", "substrate_wall");
    if !b.is_empty() {
        let nf5 = values(results, "fig5-chemotaxis-both-walls", "near_wall_fraction");
        let nf2 = values(results, "fig2-motile-strong", "near_wall_fraction");
        out.push(Check {
            finding: "chemotaxis with saturated walls: a depleted bulk (c < 0.5), boundary layers at the walls, more cells at the walls than without chemotaxis (Fig. 2)".into(),
            measured: format!(
                "mean c in the bulk {} against {} within 2 µm of the walls; centroids within 4 µm of a wall: {} of the cells (Fig. 2, no chemotaxis: {})",
                list(&b),
                list(&w),
                list(&nf5),
                list(&nf2)
            ),
            holds: b.iter().zip(&w).all(|(x, y)| x < y)
                && b.iter().all(|&x| x < 0.5)
                && (nf2.len() != nf5.len() || nf5.iter().zip(&nf2).all(|(a, c)| a > c)),
        });
    }
    let u = values(results, "fig6-chemotaxis-upper-wall", "biofilm_upper_wall");
    let l = values(results, "fig6-chemotaxis-upper-wall", "biofilm_lower_wall");
    if !u.is_empty() {
        let du = values(results, "fig6-chemotaxis-upper-wall", "cells_upper_wall");
        let dl = values(results, "fig6-chemotaxis-upper-wall", "cells_lower_wall");
        let nu = values(results, "fig6-chemotaxis-upper-wall", "near_upper_wall");
        let nl = values(results, "fig6-chemotaxis-upper-wall", "near_lower_wall");
        let tc = values(results, "fig6-chemotaxis-upper-wall", "time_to_capture_s");
        let tpc = values(results, "fig6-chemotaxis-upper-wall", "tumbles_per_cell");
        out.push(Check {
            finding: "a saturated upper wall collects more cells than the insulated lower one (the biofilm on a wall: cells attached to it directly or through a chain of links)".into(),
            measured: format!(
                "biofilm on the upper wall {} against the lower {}; linked to the wall directly: upper {} against lower {}; centroids within 4 µm: upper {} against lower {}; inserted cells swam {} s before their first link, with {} tumbles each",
                list(&u),
                list(&l),
                list(&du),
                list(&dl),
                list(&nu),
                list(&nl),
                list(&tc),
                list(&tpc)
            ),
            holds: u.iter().zip(&l).all(|(a, b)| a > b),
        });
    }
    let c = values(results, "fig7-expansion", "wall_linked_at_salient_corners");
    let e = values(results, "fig7-expansion", "salient_expected_if_uniform");
    if !c.is_empty() {
        let rc = values(
            results,
            "fig7-expansion",
            "wall_linked_at_reentrant_corners",
        );
        let re = values(results, "fig7-expansion", "reentrant_expected_if_uniform");
        out.push(Check {
            finding: "the expansion collects cells at its corners".into(),
            measured: format!(
                "wall-linked cells within 5 µm of the salient corners (where the channel opens and closes) {} against {} expected if attachment were uniform along the walls; at the re-entrant corners of the recess {} against {}",
                list(&c),
                list(&e),
                list(&rc),
                list(&re)
            ),
            holds: c.iter().zip(&e).all(|(a, b)| a > b),
        });
    }
    out
}

/// Draws the diagnostics of run `r` into `pics/<preset>-diagnostics.png`
/// and returns its path relative to `doc_dir` (None if it cannot).
fn diagnostics_picture(
    r: &RunResult,
    e: &Experiment,
    pics: &Path,
    doc_dir: &Path,
) -> Option<String> {
    let csv = std::fs::read_to_string(r.dir.join("diagnostics.csv")).ok()?;
    let path = pics.join(format!("{}-diagnostics.png", e.preset));
    std::fs::create_dir_all(pics).ok()?;
    crate::run::render::diagnostics_plot(&csv)
        .save_png(&path)
        .ok()?;
    Some(
        path.strip_prefix(doc_dir)
            .unwrap_or(&path)
            .display()
            .to_string(),
    )
}

/// Copies the first seed's panel pictures into `pics` (for the report) and
/// returns their paths relative to the report's directory.
fn panel_pictures(
    results: &[RunResult],
    e: &Experiment,
    pics: &Path,
    doc_dir: &Path,
) -> Vec<(f64, String)> {
    let Some(r) = results.iter().find(|r| r.preset == e.preset) else {
        return Vec::new();
    };
    let Ok(sc) = Scenario::from_toml(
        &std::fs::read_to_string(r.dir.join("scenario.toml")).unwrap_or_default(),
        "scenario.toml",
        &[],
    ) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for &t in e.panels {
        let step = (t / sc.time.dt_s).round() as u64;
        let src = r
            .dir
            .join("frames")
            .join(crate::run::output::frame_file_name(step, sc.time.dt_s));
        if !src.exists() {
            continue;
        }
        let name = format!("{}-t{t:.3}.png", e.preset);
        let dst = pics.join(&name);
        if std::fs::create_dir_all(pics).is_ok() && std::fs::copy(&src, &dst).is_ok() {
            let rel = dst
                .strip_prefix(doc_dir)
                .map(|p| p.display().to_string())
                .unwrap_or_else(|_| dst.display().to_string());
            out.push((t, rel));
        }
    }
    out
}

/// The grids and time steps the runs used, as "128×64, Δt = 1.25e-6 s"
/// (each distinct pair once, in the order first met): what `--set` gave
/// them, not what the presets say.
fn grids_and_steps(results: &[RunResult]) -> String {
    let mut seen: Vec<String> = Vec::new();
    for r in results {
        let g = format!("{}×{}, Δt = {:e} s", r.grid[0], r.grid[1], r.dt_s);
        if !seen.contains(&g) {
            seen.push(g);
        }
    }
    if seen.is_empty() {
        "no runs".into()
    } else {
        seen.join("; ")
    }
}

/// `docs/REPRODUCTION.md`: every experiment's measurements per seed beside
/// the paper's claim, the checks, pictures of the first seed at the paper's
/// panel times (copied into `pics`), wall-clock times, and the convergence
/// tables (`convergence_md`, the text of docs/CONVERGENCE.md, if present)
/// and the hand-written discussion (`discussion_md`,
/// docs/REPRODUCTION_NOTES.md, if present).
pub fn markdown(
    results: &[RunResult],
    machine: &str,
    shortened_to: Option<f64>,
    pics: Option<(&Path, &Path)>,
    convergence_md: Option<&str>,
    discussion_md: Option<&str>,
) -> String {
    let mut s = String::from(
        "# Reproduction of Dillon, Fauci, Fogelson & Gaver (1996)\n\nGenerated by `biofilm-ib reproduce --out DIR --doc` (runs reused when complete); do not edit by hand.\n\n",
    );
    let seeds: Vec<u64> = {
        let mut v: Vec<u64> = results.iter().map(|r| r.seed).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    s.push_str(&format!(
        "Machine: {machine}. Every experiment runs its preset ({}, {}) with seeds {}; each run is one thread. Measurements are defined in `src/studies/reproduce.rs`.\n\n",
        grids_and_steps(results),
        match shortened_to {
            Some(t) => format!("**shortened to {t} s**, so the findings below do not stand for the paper's runs"),
            None => "the paper's durations".into(),
        },
        seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", ")
    ));
    s.push_str("## The paper's findings, seed by seed\n\n| finding (paper) | measured | holds in every seed |\n|---|---|---|\n");
    for c in checks(results) {
        s.push_str(&format!(
            "| {} | {} | {} |\n",
            c.finding,
            c.measured,
            if c.holds { "yes" } else { "**no**" }
        ));
    }
    s.push_str("\n## Wall-clock time\n\nThe paper reports 29 hours for the Fig. 2 run (992,000 steps).\n\n| experiment | simulated s | steps | wall s per run (mean ± sd over seeds) | µs per step |\n|---|---|---|---|---|\n");
    for e in &EXPERIMENTS {
        let rs: Vec<&RunResult> = results.iter().filter(|r| r.preset == e.preset).collect();
        if rs.is_empty() {
            continue;
        }
        let w: Vec<f64> = rs.iter().map(|r| r.wall_s).collect();
        let (m, sd) = mean_sd(&w);
        s.push_str(&format!(
            "| {} {} | {:.3} | {} | {:.0} ± {:.0} | {:.0} |\n",
            e.figure,
            e.preset,
            rs[0].time_s,
            rs[0].steps,
            m,
            sd,
            m * 1e6 / rs[0].steps.max(1) as f64
        ));
    }
    for e in &EXPERIMENTS {
        let rs: Vec<&RunResult> = results.iter().filter(|r| r.preset == e.preset).collect();
        if rs.is_empty() {
            continue;
        }
        s.push_str(&format!(
            "\n## {} — `{}`\n\nThe paper: {}.\n\n| seed |",
            e.figure, e.preset, e.claim
        ));
        let cols = shown(e.preset);
        for (_, label) in cols {
            s.push_str(&format!(" {label} |"));
        }
        s.push_str("\n|---|");
        for _ in cols {
            s.push_str("---|");
        }
        s.push('\n');
        for r in &rs {
            s.push_str(&format!("| {} |", r.seed));
            for (k, _) in cols {
                s.push_str(&format!(" {} |", fmt(r.get(k))));
            }
            s.push('\n');
        }
        s.push_str("| mean ± sd |");
        for (k, _) in cols {
            let v: Vec<f64> = rs.iter().map(|r| r.get(k)).collect();
            let (m, sd) = mean_sd(&v);
            s.push_str(&format!(" {} ± {} |", fmt(m), fmt(sd)));
        }
        s.push('\n');
        s.push_str("\nOver time, at the paper's panel times (cells in the channel / wall-linked / flux over its start):\n\n| seed |");
        for &t in e.panels {
            s.push_str(&format!(" t = {t} s |"));
        }
        s.push_str("\n|---|");
        for _ in e.panels {
            s.push_str("---|");
        }
        s.push('\n');
        for r in &rs {
            s.push_str(&format!("| {} |", r.seed));
            for v in &r.over_time {
                s.push_str(&format!(" {} / {} / {} |", fmt(v[1]), fmt(v[2]), fmt(v[3])));
            }
            s.push('\n');
        }
        if let Some((pics, doc_dir)) = pics {
            if let Some(rel) = diagnostics_picture(rs[0], e, pics, doc_dir) {
                s.push_str(&format!(
                    "\nSeed {} over the whole run (diagnostics.csv): ![diagnostics]({rel})\n",
                    rs[0].seed
                ));
            }
            let p = panel_pictures(results, e, pics, doc_dir);
            if !p.is_empty() {
                s.push_str(&format!(
                    "\nSeed {} at the paper's panel times:\n\n|",
                    rs[0].seed
                ));
                for (t, _) in &p {
                    s.push_str(&format!(" t = {t} s |"));
                }
                s.push_str("\n|");
                for _ in &p {
                    s.push_str("---|");
                }
                s.push_str("\n|");
                for (t, path) in &p {
                    s.push_str(&format!(" ![t = {t} s]({path}) |"));
                }
                s.push('\n');
            }
        }
    }
    if let Some(d) = discussion_md {
        s.push_str("\n## Discussion\n\nWritten by hand in docs/REPRODUCTION_NOTES.md (the numbers above are generated; this reads them):\n\n");
        s.push_str(d.trim_start_matches(|c: char| c == '#' || c.is_whitespace()));
        if !d.ends_with('\n') {
            s.push('\n');
        }
    }
    if let Some(c) = convergence_md {
        s.push_str("\n## Appendix: convergence study (Tables I and II)\n\nFrom `biofilm-ib convergence` (docs/CONVERGENCE.md), included here:\n\n");
        for line in c.lines() {
            // Demote the included document's headings by one level.
            if line.starts_with('#') {
                s.push('#');
            }
            s.push_str(line);
            s.push('\n');
        }
    }
    s
}

/// The experiments of the gallery (docs/GALLERY.md): Figs. 2, 5 and 7.
pub const GALLERY: [&str; 3] = [
    "fig2-motile-strong",
    "fig5-chemotaxis-both-walls",
    "fig7-expansion",
];

/// `docs/GALLERY.md`: for Figs. 2, 5 and 7, the first seed's frames at the
/// paper's panel times and its diagnostics, the pictures copied into `pics`
/// and linked relative to `doc_dir`.
pub fn gallery_markdown(
    results: &[RunResult],
    command: &str,
    machine: &str,
    pics: &Path,
    doc_dir: &Path,
) -> String {
    let mut s = format!(
        "# Gallery\n\nGenerated by `{command}`; do not edit by hand. The frames and diagnostics a run draws itself (`output.png_times_s`, and `biofilm-ib render DIR`), for seed 1 of the paper's Figs. 2, 5 and 7 at the paper's panel times, on {machine}.\n\nIn every frame: the box in µm; the substrate (Fig. 5: both walls saturated) or, without substrate, the fluid speed as a colour map with its colour bar; velocity arrows on a 4 µm lattice, scaled against the arrow above the plot; walls black, cells blue, links red; the time in the corner. The diagnostics: cells, links, the volume flux, the substrate and the cells' shape against time.\n"
    );
    for name in GALLERY {
        let Some(e) = EXPERIMENTS.iter().find(|e| e.preset == name) else {
            continue;
        };
        let Some(r) = results.iter().find(|r| r.preset == name) else {
            continue;
        };
        s.push_str(&format!(
            "\n## {} — `{}`\n\nThe paper: {}.\n",
            e.figure, e.preset, e.claim
        ));
        for (t, rel) in panel_pictures(results, e, pics, doc_dir) {
            s.push_str(&format!(
                "\n**t = {t} s**\n\n![{} at t = {t} s]({rel})\n",
                e.preset
            ));
        }
        if let Some(rel) = diagnostics_picture(r, e, pics, doc_dir) {
            s.push_str(&format!(
                "\n**Diagnostics over the run (seed {}, {} s simulated)**\n\n![{} diagnostics]({rel})\n",
                r.seed,
                crate::run::output::format_time(r.time_s, 1e-6),
                e.preset
            ));
        }
    }
    s
}

/// The outcomes of each experiment's runs, as counted in "Seed by seed",
/// summarised over the seeds of each setting: median and range, and the
/// rank-sum permutation p-value of the two settings
/// ([`crate::studies::stats::rank_sum_p`]).
fn outcomes_over_seeds(base: &[RunResult], other: &[RunResult]) -> String {
    use crate::studies::stats::{median, rank_sum_p};
    const OUTCOMES: [(&str, &str); 6] = [
        ("cells_inserted", "cells introduced"),
        ("cells_end", "cells at the end"),
        ("wall_linked_end", "wall-linked at the end"),
        ("links_formed", "links formed"),
        ("links_broken", "links broken"),
        ("flux_end_ratio", "flux end / start"),
    ];
    let mut s = String::from(
        "\n## Outcomes over the seeds\n\nEach outcome of \"Seed by seed\" over the seeds of each setting: median (smallest – largest), and `p`, the two-sided permutation p-value of the Mann–Whitney rank sum (exact up to 20,000 relabellings of the pooled runs, else 20,000 drawn with a fixed seed). A small `p` (below 0.05, say) means the seeds tell the two settings apart. A large one means the difference is within the seed-to-seed spread, at this many seeds; it does not show that the settings agree.\n\n| experiment | outcome | base | versus | p |\n|---|---|---|---|---|\n",
    );
    // Of the seeds' finite values.
    let summary = |v: &[f64]| {
        if v.is_empty() {
            return "–".to_string();
        }
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        format!("{} ({} – {})", fmt(median(v)), fmt(lo), fmt(hi))
    };
    let finite = |v: Vec<f64>| -> Vec<f64> { v.into_iter().filter(|x| !x.is_nan()).collect() };
    for e in EXPERIMENTS {
        if !base.iter().chain(other).any(|r| r.preset == e.preset) {
            continue;
        }
        for (key, name) in OUTCOMES {
            let (a, b) = (
                finite(values(base, e.preset, key)),
                finite(values(other, e.preset, key)),
            );
            if a.is_empty() && b.is_empty() {
                continue;
            }
            let p = match rank_sum_p(&a, &b) {
                None => "–".to_string(),
                Some(p) if p < 1e-3 => "< 0.001".to_string(),
                Some(p) => format!("{p:.3}"),
            };
            s.push_str(&format!(
                "| {} | {name} | {} | {} | {p} |\n",
                e.preset,
                summary(&a),
                summary(&b)
            ));
        }
    }
    s
}

/// The report of `reproduce --versus KEY=VALUE`: the paper's findings
/// checked on the base runs and on the runs with the settings `versus`,
/// side by side, and the cells' mean enclosed-area drift in each
/// experiment under both.
pub fn versus_markdown(
    base: &[RunResult],
    other: &[RunResult],
    base_sets: &[String],
    versus: &[String],
    machine: &str,
    shortened_to: Option<f64>,
) -> String {
    let label = |sets: &[String]| {
        if sets.is_empty() {
            "the presets as they are".to_string()
        } else {
            sets.iter()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let seeds = |r: &[RunResult]| {
        let mut v: Vec<u64> = r.iter().map(|r| r.seed).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    let mut s = format!(
        "# The paper's findings under two settings\n\nGenerated by `biofilm-ib reproduce --out DIR --versus {} --doc PATH` (runs reused when complete; DIR/base and DIR/versus); do not edit by hand.\n\n- **Base**: {} ({} seeds).\n- **Versus**: {} ({} seeds).\n- Machine: {machine}.\n",
        versus.join(" --versus "),
        label(base_sets),
        seeds(base),
        label(&[base_sets, versus].concat()),
        seeds(other),
    );
    if let Some(t) = shortened_to {
        s.push_str(&format!(
            "- Every run shortened to {t} s: the verdicts do not stand for the paper's durations.\n"
        ));
    }
    s.push_str("\n## Findings\n\n");
    let (a, b) = (checks(base), checks(other));
    if a.is_empty() {
        s.push_str("None of the paper's findings can be checked on these experiments alone: each that involves them compares them with an experiment not run here. See \"Outcomes over the seeds\".\n");
    } else {
        s.push_str(
            "| finding | base | holds | versus | holds | moved |\n|---|---|---|---|---|---|\n",
        );
    }
    for ca in &a {
        let cb = b.iter().find(|c| c.finding == ca.finding);
        let yes = |h: bool| if h { "yes" } else { "**no**" };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            ca.finding,
            ca.measured,
            yes(ca.holds),
            cb.map_or("–".into(), |c| c.measured.clone()),
            cb.map_or("–", |c| yes(c.holds)),
            match cb {
                Some(c) if c.holds != ca.holds => "**yes**",
                Some(_) => "no",
                None => "–",
            }
        ));
    }
    s.push_str(&outcomes_over_seeds(base, other));
    s.push_str("\n## The cells' mean enclosed area\n\nThe mean enclosed area of the cells in the channel against a newborn ring's (a regular N-gon of radius R; `mean_cell_area_um2` of diagnostics.csv), at the end of the run and its largest departure during it, seed by seed.\n\n| experiment | base: end | base: largest | versus: end | versus: largest |\n|---|---|---|---|---|\n");
    let pct = |v: Vec<f64>| {
        v.iter()
            .map(|x| format!("{:+.2} %", 100.0 * x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for e in EXPERIMENTS {
        if !base.iter().chain(other).any(|r| r.preset == e.preset) {
            continue;
        }
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            e.preset,
            pct(values(base, e.preset, "area_drift_end")),
            pct(values(base, e.preset, "area_drift_worst")),
            pct(values(other, e.preset, "area_drift_end")),
            pct(values(other, e.preset, "area_drift_worst")),
        ));
    }
    s.push_str("\n## Seed by seed\n\n| experiment | seed | base: cells in / end, wall-linked, links broken / formed, flux end/start | versus: the same |\n|---|---|---|---|\n");
    let row = |r: Option<&RunResult>| {
        r.map_or("–".to_string(), |r| {
            format!(
                "{} / {}, {}, {} / {}, {}",
                fmt(r.get("cells_inserted")),
                fmt(r.get("cells_end")),
                fmt(r.get("wall_linked_end")),
                fmt(r.get("links_broken")),
                fmt(r.get("links_formed")),
                fmt(r.get("flux_end_ratio"))
            )
        })
    };
    for e in EXPERIMENTS {
        let mut seeds: Vec<u64> = base
            .iter()
            .chain(other)
            .filter(|r| r.preset == e.preset)
            .map(|r| r.seed)
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        for seed in seeds {
            let find = |v: &'_ [RunResult]| {
                v.iter()
                    .find(|r| r.preset == e.preset && r.seed == seed)
                    .cloned()
            };
            s.push_str(&format!(
                "| {} | {seed} | {} | {} |\n",
                e.preset,
                row(find(base).as_ref()),
                row(find(other).as_ref())
            ));
        }
    }
    s
}
