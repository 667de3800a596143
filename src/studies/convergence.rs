//! The paper's Appendix convergence study (Tables I and II; SPEC §8).
//!
//! One scenario (the `appendix-convergence` preset: nine motile cells with
//! run and tumble, strong links, inflow) is run on nested grids, by default
//! 64×32, 128×64, 256×128 and 512×256, with the coarse Δt = 1.25e-6 s on all
//! but the finest and Δt/2 there, as the paper. Ring points follow the grid
//! (6/12/24/48) and the random streams are keyed by purpose and identity, so
//! every grid sees the same insertion attempts.
//!
//! Velocity fields are compared at the times `t_k = k·M·Δt`, k = 1…K (the
//! paper: M = 1250, K = 8, so `t_k = k·1.5625e-3 s`, `t₈ = 0.0125 s`), cell
//! centroids at the end. With the finest grid's field `u_f` as the
//! reference, each coarser grid's relative error (paper Table I) is
//!
//! ```text
//! E_p(N) = ‖u_f − u_N‖_p / ‖u_f‖_p,
//! ‖w‖_1 = Σ_ij |w_ij| h_x h_y,   ‖w‖_2 = (Σ_ij |w_ij|² h_x h_y)^{1/2},
//! ```
//!
//! where `|w_ij|` is the Euclidean length of the velocity vector at node
//! (i, j) of the coarse grid N. The paper does not say how the fields of two
//! grids are brought together; here the fine field is **injected** on the
//! coarse nodes (the grids are collocated and nested, so coarse node (i, j)
//! is fine node (r i, r j), r = n_f/n_N): no interpolation or averaging
//! enters the error. Both norms run over the whole periodic box.
//!
//! Rows are labelled as the paper: A = the next-finest grid against the
//! finest, B the one below, C the coarsest; the ratios A/B and B/C are
//! ≈ 1/3 and 3/7 for first-order convergence (errors ∝ h − h_f with the
//! finest grid as the reference) and 0.2 and 0.24 for second order.
//!
//! Table II is the mean centroid error over the cells present on every grid
//! at the end, in cell diameters: `(1/(n D)) Σ_i |X_i^f − X_i^N|` (minimum
//! image), D = 2R.

use crate::model::auto_ring_points;
use crate::model::structure::polygon_spacing;
use crate::numerics::grid::Grid;
use crate::run::output::{write_atomic, OutputError};
use crate::run::{RunError, Simulation};
use crate::scenario::{Scenario, ScenarioError, UM};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Table I of the paper: rows A, B, C (L1), columns t₁ … t₈.
pub const PAPER_TABLE1: [[f64; 8]; 3] = [
    [0.095, 0.154, 0.044, 0.056, 0.076, 0.073, 0.080, 0.069],
    [0.190, 0.168, 0.143, 0.220, 0.167, 0.190, 0.140, 0.189],
    [0.332, 0.386, 0.346, 0.354, 0.315, 0.353, 0.346, 0.345],
];
/// Table I of the paper: the ratios A/B and B/C as printed.
pub const PAPER_TABLE1_RATIOS: [[f64; 8]; 2] = [
    [0.500, 0.321, 0.308, 0.255, 0.455, 0.384, 0.571, 0.365],
    [0.572, 0.435, 0.413, 0.621, 0.530, 0.538, 0.405, 0.548],
];
/// Table II of the paper: A, B, C (mean centroid error / D at t₈).
pub const PAPER_TABLE2: [f64; 3] = [0.183, 0.396, 0.596];
/// Table II's ratios as the paper's text gives them (A/B, B/C).
pub const PAPER_TABLE2_RATIOS: [f64; 2] = [0.462, 0.664];

/// What can go wrong in the study.
#[derive(Debug, thiserror::Error)]
pub enum ConvergenceError {
    /// Bad scenario or override.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A grid's run failed (blew up, or its outputs could not be written).
    #[error("the {grid} run failed: {source}")]
    Run {
        /// The grid, `NXxNY`.
        grid: String,
        /// Why.
        #[source]
        source: RunError,
    },
    /// Writing a table failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The options do not describe a study (e.g. grids not nested).
    #[error("invalid value for `{key}` = {value}: {reason}")]
    Invalid {
        /// The option.
        key: String,
        /// Its value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
}

fn invalid(key: &str, value: impl std::fmt::Display, reason: &str) -> ConvergenceError {
    ConvergenceError::Invalid {
        key: key.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// How the study is run.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Preset name or scenario file of every grid.
    pub scenario: String,
    /// Overrides applied on every grid (before the grid's own).
    pub sets: Vec<String>,
    /// Grids `[nx, ny]`, coarse to fine; the last is the reference. Each
    /// must refine the previous one by a whole factor in both directions.
    pub grids: Vec<[usize; 2]>,
    /// Steps of the coarse Δt between comparison times (the paper: 1250).
    pub interval_steps: u64,
    /// Number of comparison times (the paper: 8).
    pub snapshots: usize,
    /// The finest grid takes this many steps per coarse step (Δt divided by
    /// it; the paper: 2).
    pub finest_substeps: u64,
    /// If set, keep on every grid the ring point constants of a ring with
    /// this many points (`S_t = k_s/Δs_ref`, `S_b = κ_b/Δs_ref⁵` from the
    /// scenario's moduli), i.e. per grid the moduli `S_t Δs_N`, `S_b Δs_N⁵`:
    /// fixed point constants instead of fixed continuum moduli.
    pub fixed_point_constants: Option<usize>,
    /// Grids run at the same time (threads). With one at a time, the fluid
    /// step of grids from 256×128 on runs on two threads
    /// ([`crate::model::Model::auto_threads`]).
    pub threads: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            scenario: "appendix-convergence".into(),
            sets: Vec::new(),
            grids: vec![[64, 32], [128, 64], [256, 128], [512, 256]],
            interval_steps: 1250,
            snapshots: 8,
            finest_substeps: 2,
            fixed_point_constants: None,
            threads: 2,
        }
    }
}

/// One grid's run: its setup, the velocity at the comparison times and the
/// final centroids.
#[derive(Clone, Debug)]
pub struct GridRun {
    /// Grid nodes `[nx, ny]`.
    pub grid: [usize; 2],
    /// Time step (s).
    pub dt_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Points per ring.
    pub ring_points: usize,
    /// Points per wall.
    pub wall_points: Vec<usize>,
    /// Ring point constants used (S_t dyn/cm², S_b dyn/cm⁴).
    pub ring_constants: [f64; 2],
    /// The overrides that made this grid's scenario (after `Options::sets`).
    pub sets: Vec<String>,
    /// Times of the snapshots (s).
    pub times_s: Vec<f64>,
    /// Velocity `(u, v)` (cm/s, grid order `j·nx + i`) at each snapshot.
    pub velocity: Vec<(Vec<f64>, Vec<f64>)>,
    /// Final centroid of every cell in the box, by id (cm).
    pub centroids: BTreeMap<u64, [f64; 2]>,
    /// Centroid of every cell when it was first in the box (at t = 0 or
    /// just after its insertion), by id (cm).
    pub start_centroids: BTreeMap<u64, [f64; 2]>,
    /// Links formed and broken over the run.
    pub links_formed_broken: [u64; 2],
    /// Insertions `(time_s, id, x_um, y_um)` as written in `events.csv`.
    pub inserted: Vec<String>,
    /// Removals `(time_s, kind, id)` as written in `events.csv`.
    pub removed: Vec<String>,
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// Where the run's files are.
    pub dir: PathBuf,
}

fn grid_name(g: [usize; 2]) -> String {
    format!("{}x{}", g[0], g[1])
}

/// The overrides of one grid of the study: the grid, Δt, end time, output
/// interval (one row per comparison time) and, with fixed point constants,
/// the moduli that give them on this grid's ring.
fn grid_sets(
    opts: &Options,
    base: &Scenario,
    g: [usize; 2],
    finest: bool,
) -> Result<Vec<String>, ConvergenceError> {
    let sub = if finest { opts.finest_substeps } else { 1 };
    let dt = base.time.dt_s / sub as f64;
    let steps = opts.interval_steps * opts.snapshots as u64 * sub;
    let mut sets = vec![
        format!("domain.nx={}", g[0]),
        format!("domain.ny={}", g[1]),
        format!("time.dt_s={dt:e}"),
        format!("time.end_s={:e}", steps as f64 * dt),
        format!(
            "output.interval_s={:e}",
            (opts.interval_steps * sub) as f64 * dt
        ),
    ];
    if let Some(nref) = opts.fixed_point_constants {
        if nref < 3 {
            return Err(invalid(
                "--fixed-point-constants",
                nref,
                "a ring needs at least 3 points",
            ));
        }
        let d = &base.domain;
        let grid = Grid::new(g[0], g[1], d.length_x_um * UM, d.length_y_um * UM);
        let r = base.cells.radius_um * UM;
        let n = if base.cells.points == 0 {
            auto_ring_points(r, grid.h())
        } else {
            base.cells.points
        };
        let (ds_ref, ds) = (polygon_spacing(r, nref), polygon_spacing(r, n));
        let st = base.cells.stretch_modulus_dyn_per_cm / ds_ref;
        let sb = base.cells.bending_modulus_dyn_cm / ds_ref.powi(5);
        sets.push(format!("cells.stretch_modulus_dyn_per_cm={:e}", st * ds));
        sets.push(format!(
            "cells.bending_modulus_dyn_cm={:e}",
            sb * ds.powi(5)
        ));
    }
    Ok(sets)
}

/// One grid of the study: the grid, its own overrides, its scenario.
type GridPlan = ([usize; 2], Vec<String>, Scenario);

/// Checks the options and loads every grid's scenario (so bad input fails
/// before any run starts).
fn plan(opts: &Options) -> Result<Vec<GridPlan>, ConvergenceError> {
    if opts.grids.len() < 2 {
        return Err(invalid(
            "grids",
            format!("{:?}", opts.grids),
            "the study needs at least two grids (the last is the reference)",
        ));
    }
    for w in opts.grids.windows(2) {
        let (c, n) = (w[0], w[1]);
        if n[0] <= c[0] || n[0] % c[0] != 0 || n[1] % c[1] != 0 || n[0] / c[0] != n[1] / c[1] {
            return Err(invalid(
                "grids",
                format!("{} then {}", grid_name(c), grid_name(n)),
                "each grid must refine the previous one by the same whole factor (> 1) in x and y",
            ));
        }
    }
    if opts.interval_steps == 0 {
        return Err(invalid("--steps", 0, "must be at least 1"));
    }
    if opts.snapshots == 0 {
        return Err(invalid("--snapshots", 0, "must be at least 1"));
    }
    if opts.finest_substeps == 0 {
        return Err(invalid("finest_substeps", 0, "must be at least 1"));
    }
    let base = Scenario::load(&opts.scenario, &opts.sets)?;
    let mut out = Vec::new();
    for (k, &g) in opts.grids.iter().enumerate() {
        let finest = k + 1 == opts.grids.len();
        let own = grid_sets(opts, &base, g, finest)?;
        let mut sets = opts.sets.clone();
        sets.extend(own.iter().cloned());
        let sc = Scenario::load(&opts.scenario, &sets)?;
        out.push((g, own, sc));
    }
    Ok(out)
}

/// The `inserted` and `removed_*` rows of a run's `events.csv`, without the
/// step (the steps differ where Δt does): `time_s,id,x_um,y_um` and
/// `time_s,kind,id`.
fn cell_events(dir: &Path) -> Result<(Vec<String>, Vec<String>), OutputError> {
    let path = dir.join("events.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| OutputError { path, source: e })?;
    let (mut ins, mut rem) = (Vec::new(), Vec::new());
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 7 {
            continue;
        }
        match f[2] {
            "inserted" => ins.push(format!("{},{},{},{}", f[1], f[3], f[5], f[6])),
            k if k.starts_with("removed") => rem.push(format!("{},{},{}", f[1], k, f[3])),
            _ => {}
        }
    }
    Ok((ins, rem))
}

/// Runs one grid, recording the snapshots and the final centroids.
fn run_grid(
    g: [usize; 2],
    own: Vec<String>,
    sc: Scenario,
    every: u64,
    dir: &Path,
    fluid_threads: usize,
) -> Result<GridRun, ConvergenceError> {
    let name = grid_name(g);
    let fail = |source: RunError| match source {
        RunError::Scenario(e) => ConvergenceError::Scenario(e),
        source => ConvergenceError::Run {
            grid: name.clone(),
            source,
        },
    };
    let end = sc.end_step();
    let mut sim = Simulation::new(sc, Some(dir)).map_err(fail)?;
    sim.model.set_threads(fluid_threads);
    let dt = sim.model.params.dt;
    for (what, limit) in sim.model.stability_limits() {
        if dt > limit {
            tracing::warn!(
                "{name}: Δt = {dt:e} s exceeds the stability estimate {limit:.3e} s of the {what}"
            );
        }
    }
    let mut times = Vec::new();
    let mut velocity = Vec::new();
    let mut first_seen: BTreeMap<u64, [f64; 2]> = sim
        .model
        .state
        .cells
        .iter()
        .map(|c| (c.id, c.ring.centroid()))
        .collect();
    let start = Instant::now();
    sim.run_until(end, &mut |m| {
        for c in &m.state.cells {
            first_seen.entry(c.id).or_insert_with(|| c.ring.centroid());
        }
        let s = m.state.step;
        if s % every == 0 {
            times.push(s as f64 * dt);
            velocity.push((m.state.u.clone(), m.state.v.clone()));
            tracing::info!(
                "{name}: t_{} = {:.5e} s reached (step {s}/{end}, {} cells), {:.0} s",
                velocity.len(),
                s as f64 * dt,
                m.state.cells.len(),
                start.elapsed().as_secs_f64()
            );
        }
    })
    .map_err(fail)?;
    let wall_s = start.elapsed().as_secs_f64();
    let m = &sim.model;
    let (inserted, removed) = cell_events(dir)?;
    Ok(GridRun {
        grid: g,
        dt_s: dt,
        steps: m.state.step,
        ring_points: m.params.ring_points,
        wall_points: m.state.walls.iter().map(|w| w.len()).collect(),
        ring_constants: [
            m.params.ring_constants.stretch,
            m.params.ring_constants.bend,
        ],
        sets: own,
        times_s: times,
        velocity,
        centroids: m
            .state
            .cells
            .iter()
            .map(|c| (c.id, c.ring.centroid()))
            .collect(),
        start_centroids: first_seen,
        links_formed_broken: [m.state.links_formed, m.state.links_broken],
        inserted,
        removed,
        wall_s,
        dir: dir.to_path_buf(),
    })
}

/// Runs every grid of the study (`opts.threads` at a time, the finest
/// first), each into `out/NXxNY/` with the usual run files.
pub fn run_study(opts: &Options, out: &Path) -> Result<Study, ConvergenceError> {
    let plans = plan(opts)?;
    let start = Instant::now();
    let n = plans.len();
    let mut queue: Vec<(usize, GridPlan)> = plans.into_iter().enumerate().collect();
    // pop() takes from the end: put the finest (slowest) last so it starts first.
    queue.sort_by_key(|(k, _)| *k);
    let queue = std::sync::Mutex::new(queue);
    let interval = opts.interval_steps;
    let sub = opts.finest_substeps;
    let results: Vec<(usize, Result<GridRun, ConvergenceError>)> = std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::channel();
        for _ in 0..opts.threads.max(1) {
            let tx = tx.clone();
            let queue = &queue;
            s.spawn(move || loop {
                let next = queue.lock().map(|mut q| q.pop()).unwrap_or(None);
                let Some((k, (g, own, sc))) = next else {
                    break;
                };
                let every = if k + 1 == n { interval * sub } else { interval };
                let dir = out.join(grid_name(g));
                tracing::info!(
                    "{}: starting, Δt = {:e} s, {} steps",
                    grid_name(g),
                    sc.time.dt_s,
                    sc.end_step()
                );
                // One grid at a time: the large grids' fluid step on the
                // spare core (the same numbers either way).
                let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
                let fluid_threads = if opts.threads.max(1) == 1 {
                    crate::model::Model::auto_threads(&Grid::new(g[0], g[1], 1.0, 1.0), cores)
                } else {
                    1
                };
                let r = run_grid(g, own, sc, every, &dir, fluid_threads);
                if let Ok(r) = &r {
                    tracing::info!(
                        "{}: done in {:.1} s ({:.0} µs/step)",
                        grid_name(g),
                        r.wall_s,
                        r.wall_s * 1e6 / r.steps.max(1) as f64
                    );
                }
                if tx.send((k, r)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        rx.iter().collect()
    });
    let mut results = results;
    results.sort_by_key(|(k, _)| *k);
    let mut runs = Vec::new();
    for (_, r) in results {
        runs.push(r?);
    }
    let base = Scenario::load(&opts.scenario, &opts.sets)?;
    Ok(Study {
        options: opts.clone(),
        seed: base.seed,
        cell_diameter_um: 2.0 * base.cells.radius_um,
        box_um: [base.domain.length_x_um, base.domain.length_y_um],
        runs,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The runs of a study and what is needed to report them.
#[derive(Clone, Debug)]
pub struct Study {
    /// The options it ran with.
    pub options: Options,
    /// The scenario's seed.
    pub seed: u64,
    /// Cell diameter D (µm).
    pub cell_diameter_um: f64,
    /// The periodic box (µm), for minimum images.
    pub box_um: [f64; 2],
    /// One run per grid, coarse to fine.
    pub runs: Vec<GridRun>,
    /// Wall-clock seconds of the whole study.
    pub wall_s: f64,
}

/// Relative errors `(L1, L2)` of the coarse field against the fine one
/// injected on the coarse nodes (see the module documentation).
pub fn relative_errors(
    coarse: [usize; 2],
    (uc, vc): (&[f64], &[f64]),
    fine: [usize; 2],
    (uf, vf): (&[f64], &[f64]),
) -> (f64, f64) {
    let r = fine[0] / coarse[0];
    let (mut e1, mut n1, mut e2, mut n2) = (0.0, 0.0, 0.0, 0.0);
    for j in 0..coarse[1] {
        for i in 0..coarse[0] {
            let kc = j * coarse[0] + i;
            let kf = (r * j) * fine[0] + r * i;
            let (du, dv) = (uf[kf] - uc[kc], vf[kf] - vc[kc]);
            let d2 = du * du + dv * dv;
            let f2 = uf[kf] * uf[kf] + vf[kf] * vf[kf];
            e1 += d2.sqrt();
            n1 += f2.sqrt();
            e2 += d2;
            n2 += f2;
        }
    }
    // h_x h_y is common to numerator and denominator.
    (e1 / n1, (e2 / n2).sqrt())
}

/// Table I: for each coarser grid (coarse to fine) and comparison time, the
/// relative L1 and L2 velocity errors against the finest grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Table1 {
    /// Comparison times (s).
    pub times_s: Vec<f64>,
    /// `l1[g][k]`: grid g (coarse to fine, the finest excluded), time k.
    pub l1: Vec<Vec<f64>>,
    /// `l2[g][k]`, as `l1`.
    pub l2: Vec<Vec<f64>>,
}

/// Table II: the mean centroid error at the end, in cell diameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Table2 {
    /// The cells present on every grid at the end.
    pub ids: Vec<u64>,
    /// `per_cell[g][c]`: the error of cell `ids[c]` on grid g (in D).
    pub per_cell: Vec<Vec<f64>>,
    /// `mean[g]`: `(1/(nD)) Σ_c |X_c^f − X_c^g|`.
    pub mean: Vec<f64>,
}

impl Study {
    /// Table I from the runs.
    pub fn table1(&self) -> Table1 {
        let f = self.runs.last().expect("at least two grids");
        let mut t = Table1 {
            times_s: f.times_s.clone(),
            l1: Vec::new(),
            l2: Vec::new(),
        };
        for c in &self.runs[..self.runs.len() - 1] {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for (vc, vf) in c.velocity.iter().zip(&f.velocity) {
                let (e1, e2) = relative_errors(c.grid, (&vc.0, &vc.1), f.grid, (&vf.0, &vf.1));
                a.push(e1);
                b.push(e2);
            }
            t.l1.push(a);
            t.l2.push(b);
        }
        t
    }

    /// Table II from the runs.
    pub fn table2(&self) -> Table2 {
        let f = self.runs.last().expect("at least two grids");
        let ids: Vec<u64> = f
            .centroids
            .keys()
            .copied()
            .filter(|id| self.runs.iter().all(|r| r.centroids.contains_key(id)))
            .collect();
        let d = Grid::new(
            f.grid[0],
            f.grid[1],
            self.box_um[0] * UM,
            self.box_um[1] * UM,
        );
        let dia = self.cell_diameter_um * UM;
        let mut per_cell = Vec::new();
        let mut mean = Vec::new();
        for c in &self.runs[..self.runs.len() - 1] {
            let e: Vec<f64> = ids
                .iter()
                .map(|id| {
                    let m = d.min_image(f.centroids[id], c.centroids[id]);
                    m[0].hypot(m[1]) / dia
                })
                .collect();
            mean.push(e.iter().sum::<f64>() / e.len().max(1) as f64);
            per_cell.push(e);
        }
        Table2 {
            ids,
            per_cell,
            mean,
        }
    }

    /// Whether every grid saw the same insertions (time, id, place).
    pub fn insertions_identical(&self) -> bool {
        self.runs.windows(2).all(|w| w[0].inserted == w[1].inserted)
    }

    /// The paper's row letter of coarser grid `g` (coarse to fine): the
    /// next-finest is A, then B, C, …
    pub fn letter(&self, g: usize) -> char {
        let from_fine = self.runs.len() - 2 - g;
        (b'A' + from_fine as u8) as char
    }
}

/// Ratio of consecutive rows, finer over coarser (A/B, B/C, …): `rows` is
/// coarse to fine, the result is ordered A/B, B/C, …
fn ratios(rows: &[Vec<f64>]) -> Vec<(usize, Vec<f64>)> {
    let n = rows.len();
    (0..n.saturating_sub(1))
        .rev()
        .map(|g| {
            let (fine, coarse) = (&rows[g + 1], &rows[g]);
            (g, fine.iter().zip(coarse).map(|(a, b)| a / b).collect())
        })
        .collect()
}

/// `table1.csv`: long format `source,row,norm,k,time_s,value`, measured rows
/// (A, B, C, A/B, B/C for L1 and L2) then the paper's (L1).
pub fn table1_csv(study: &Study, t: &Table1) -> String {
    let mut s = String::from("source,row,norm,k,time_s,value\n");
    let n = t.l1.len();
    for (norm, rows) in [("L1", &t.l1), ("L2", &t.l2)] {
        for g in (0..n).rev() {
            for (k, v) in rows[g].iter().enumerate() {
                s.push_str(&format!(
                    "measured,{},{norm},{},{:e},{v:.6e}\n",
                    study.letter(g),
                    k + 1,
                    t.times_s[k]
                ));
            }
        }
        for (g, r) in ratios(rows) {
            for (k, v) in r.iter().enumerate() {
                s.push_str(&format!(
                    "measured,{}/{},{norm},{},{:e},{v:.6e}\n",
                    study.letter(g + 1),
                    study.letter(g),
                    k + 1,
                    t.times_s[k]
                ));
            }
        }
    }
    let paper_t = |k: usize| (k + 1) as f64 * 1.5625e-3;
    for (row, vals) in ["A", "B", "C"].iter().zip(PAPER_TABLE1.iter()) {
        for (k, v) in vals.iter().enumerate() {
            s.push_str(&format!("paper,{row},L1,{},{:e},{v}\n", k + 1, paper_t(k)));
        }
    }
    for (row, vals) in ["A/B", "B/C"].iter().zip(PAPER_TABLE1_RATIOS.iter()) {
        for (k, v) in vals.iter().enumerate() {
            s.push_str(&format!("paper,{row},L1,{},{:e},{v}\n", k + 1, paper_t(k)));
        }
    }
    s
}

/// `table2.csv`: `source,row,compared,n_cells,value`.
pub fn table2_csv(study: &Study, t: &Table2) -> String {
    let mut s = String::from("source,row,compared,n_cells,value\n");
    let f = grid_name(study.runs.last().expect("grids").grid);
    let n = t.mean.len();
    for g in (0..n).rev() {
        s.push_str(&format!(
            "measured,{},{} vs {f},{},{:.6e}\n",
            study.letter(g),
            grid_name(study.runs[g].grid),
            t.ids.len(),
            t.mean[g]
        ));
    }
    for g in (0..n.saturating_sub(1)).rev() {
        s.push_str(&format!(
            "measured,{}/{},,{},{:.6e}\n",
            study.letter(g + 1),
            study.letter(g),
            t.ids.len(),
            t.mean[g + 1] / t.mean[g]
        ));
    }
    for (row, (v, c)) in ["A", "B", "C"]
        .iter()
        .zip(PAPER_TABLE2.iter().zip(["256x128", "128x64", "64x32"]))
    {
        s.push_str(&format!("paper,{row},{c} vs 512x256,9,{v}\n"));
    }
    for (row, v) in ["A/B", "B/C"].iter().zip(PAPER_TABLE2_RATIOS) {
        s.push_str(&format!("paper,{row},,9,{v}\n"));
    }
    s
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn fmt_row(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.3}"))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// `convergence.md` (and `docs/CONVERGENCE.md`): the setup, Tables I and II
/// beside the paper's, the events, and the differences explained.
pub fn markdown(study: &Study, t1: &Table1, t2: &Table2, machine: &str) -> String {
    let runs = &study.runs;
    let fine = runs.last().expect("grids");
    let o = &study.options;
    let paper_layout = runs.len() == 4 && o.snapshots == 8 && o.interval_steps == 1250;
    let mut s = String::new();
    s.push_str("# Convergence study (the paper's Appendix, Tables I and II)\n\n");
    s.push_str(&format!(
        "Generated by `biofilm-ib convergence --out DIR --doc` from the `{}` scenario, seed {}{}; {} comparison times every {} steps of the coarse Δt; {} grids run {} at a time; wall time {:.0} s on {}.\n\n",
        o.scenario,
        study.seed,
        if o.sets.is_empty() {
            String::new()
        } else {
            format!(" with `--set {}`", o.sets.join(" --set "))
        },
        o.snapshots,
        o.interval_steps,
        runs.len(),
        o.threads,
        study.wall_s,
        machine
    ));
    if let Some(n) = o.fixed_point_constants {
        s.push_str(&format!("**Variant: fixed point constants** — every grid keeps the ring point constants of a {n}-point ring (the continuum moduli change with the grid).\n\n"));
    }
    s.push_str("| grid | h (µm) | Δt (s) | steps | ring points | wall points | S_t (dyn/cm²) | S_b (dyn/cm⁴) | cells at the end | links formed / broken | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        s.push_str(&format!(
            "| {}×{} | {:.4} | {:e} | {} | {} | {} | {:.3e} | {:.3e} | {} | {} / {} | {:.1} |\n",
            r.grid[0],
            r.grid[1],
            study.box_um[0] / r.grid[0] as f64,
            r.dt_s,
            r.steps,
            r.ring_points,
            r.wall_points
                .iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            r.ring_constants[0],
            r.ring_constants[1],
            r.centroids.len(),
            r.links_formed_broken[0],
            r.links_formed_broken[1],
            r.wall_s
        ));
    }
    s.push_str(&format!(
        "\nThe finest grid, {}×{}, is the reference. Rows as the paper: {} against it. Fields are compared on the coarse grid's nodes, where the nested collocated grids share nodes (the fine field injected, no interpolation); the norms are over the whole periodic box with the Euclidean length of the velocity vector at each node: `E_p = ‖u_f − u_N‖_p / ‖u_f‖_p`.\n\n",
        fine.grid[0],
        fine.grid[1],
        (0..runs.len() - 1)
            .rev()
            .map(|g| format!("{} = {}×{}", study.letter(g), runs[g].grid[0], runs[g].grid[1]))
            .collect::<Vec<_>>()
            .join(", ")
    ));

    // Table I
    let n = t1.l1.len();
    let header = |s: &mut String, first: &str| {
        s.push_str(&format!("| {first} |"));
        for k in 0..t1.times_s.len() {
            s.push_str(&format!(" t{} |", k + 1));
        }
        s.push_str(" mean |\n|---|");
        for _ in 0..=t1.times_s.len() {
            s.push_str("---|");
        }
        s.push('\n');
    };
    s.push_str("## Table I — relative velocity errors against the finest grid\n\n");
    s.push_str(&format!(
        "Times t_k = {}: {} s.\n\nL1 (the paper's Table I beside ours):\n\n",
        if paper_layout {
            "k·1.5625e-3 s"
        } else {
            "k·M·Δt"
        },
        t1.times_s
            .iter()
            .map(|t| format!("{t:.5e}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    header(&mut s, "row");
    let paper_ok = paper_layout;
    for g in (0..n).rev() {
        let l = study.letter(g);
        s.push_str(&format!(
            "| {l} ours ({}×{}) | {} | {:.3} |\n",
            runs[g].grid[0],
            runs[g].grid[1],
            fmt_row(&t1.l1[g]),
            mean(&t1.l1[g])
        ));
        let pi = (b'A'..=b'C').position(|c| c as char == l);
        if let (true, Some(pi)) = (paper_ok, pi) {
            s.push_str(&format!(
                "| {l} paper | {} | {:.3} |\n",
                fmt_row(&PAPER_TABLE1[pi]),
                mean(&PAPER_TABLE1[pi])
            ));
        }
    }
    for (i, (g, r)) in ratios(&t1.l1).into_iter().enumerate() {
        let l = format!("{}/{}", study.letter(g + 1), study.letter(g));
        s.push_str(&format!(
            "| **{l} ours** | {} | **{:.3}** |\n",
            fmt_row(&r),
            mean(&r)
        ));
        if paper_ok && i < 2 {
            s.push_str(&format!(
                "| {l} paper | {} | {:.3} |\n",
                fmt_row(&PAPER_TABLE1_RATIOS[i]),
                mean(&PAPER_TABLE1_RATIOS[i])
            ));
        }
    }
    s.push_str("\nL2 (the paper: \"similar results (not shown)\"):\n\n");
    header(&mut s, "row");
    for g in (0..n).rev() {
        s.push_str(&format!(
            "| {} ({}×{}) | {} | {:.3} |\n",
            study.letter(g),
            runs[g].grid[0],
            runs[g].grid[1],
            fmt_row(&t1.l2[g]),
            mean(&t1.l2[g])
        ));
    }
    for (g, r) in ratios(&t1.l2) {
        s.push_str(&format!(
            "| **{}/{}** | {} | **{:.3}** |\n",
            study.letter(g + 1),
            study.letter(g),
            fmt_row(&r),
            mean(&r)
        ));
    }
    s.push_str("\nWith the finest grid as the reference, errors ∝ h − h_f give A/B = 1/3 ≈ 0.333 and B/C = 3/7 ≈ 0.429 for first order, 0.2 and 0.24 for second order.\n\n");

    // Table II
    s.push_str(&format!(
        "## Table II — cell centroids at the end (t = {:.5e} s)\n\nMean centroid error over the {} cells present on every grid (ids {}), in cell diameters D = {} µm: `(1/(nD)) Σ_i |X_i^f − X_i^N|`.\n\n| row | ours | paper |\n|---|---|---|\n",
        t1.times_s.last().copied().unwrap_or(0.0),
        t2.ids.len(),
        t2.ids
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        study.cell_diameter_um
    ));
    for g in (0..n).rev() {
        let l = study.letter(g);
        let pi = (b'A'..=b'C').position(|c| c as char == l);
        s.push_str(&format!(
            "| {l} ({}×{} vs {}×{}) | {:.3} | {} |\n",
            runs[g].grid[0],
            runs[g].grid[1],
            fine.grid[0],
            fine.grid[1],
            t2.mean[g],
            match (paper_ok, pi) {
                (true, Some(p)) => format!("{:.3}", PAPER_TABLE2[p]),
                _ => "–".into(),
            }
        ));
    }
    for (i, g) in (0..n.saturating_sub(1)).rev().enumerate() {
        let l = format!("{}/{}", study.letter(g + 1), study.letter(g));
        s.push_str(&format!(
            "| **{l}** | **{:.3}** | {} |\n",
            t2.mean[g + 1] / t2.mean[g],
            if paper_ok && i < 2 {
                format!("{:.3}", PAPER_TABLE2_RATIOS[i])
            } else {
                "–".into()
            }
        ));
    }
    s.push_str(
        "\nPer cell (error in D; the reference centroid in µm):\n\n| id | reference x, y (µm) |",
    );
    for g in (0..n).rev() {
        s.push_str(&format!(" {} |", study.letter(g)));
    }
    s.push_str("\n|---|---|");
    for _ in 0..n {
        s.push_str("---|");
    }
    s.push('\n');
    for (c, id) in t2.ids.iter().enumerate() {
        let x = fine.centroids[id];
        s.push_str(&format!("| {id} | {:.2}, {:.2} |", x[0] / UM, x[1] / UM));
        for g in (0..n).rev() {
            s.push_str(&format!(" {:.3} |", t2.per_cell[g][c]));
        }
        s.push('\n');
    }

    // Events
    s.push_str("\n## Insertions and removals on every grid\n\n");
    s.push_str(&format!(
        "Insertion events (time, id, place, from each run's `events.csv`) identical on every grid: **{}**.\n\n",
        if study.insertions_identical() { "yes" } else { "no" }
    ));
    for r in runs {
        s.push_str(&format!(
            "- {}×{}: inserted {}; removed {}\n",
            r.grid[0],
            r.grid[1],
            if r.inserted.is_empty() {
                "none".to_string()
            } else {
                r.inserted
                    .iter()
                    .map(|e| format!("`{e}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            },
            if r.removed.is_empty() {
                "none".to_string()
            } else {
                r.removed
                    .iter()
                    .map(|e| format!("`{e}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        ));
    }
    s.push_str("\n(insertions as `time_s,id,x_um,y_um`, removals as `time_s,kind,id`.)\n");
    s.push_str(&differences(study, t1, t2, paper_layout));
    s
}

/// The "differences explained" section: what is measured here against the
/// paper, with the figures that explain it.
fn differences(study: &Study, t1: &Table1, t2: &Table2, paper_layout: bool) -> String {
    let runs = &study.runs;
    let n = t1.l1.len();
    let mut s = String::from("\n## Differences from the paper, explained\n\n");
    // Convergence rates.
    let r1 = ratios(&t1.l1);
    let r2 = ratios(&t2.mean.iter().map(|&m| vec![m]).collect::<Vec<_>>());
    let means: Vec<String> = r1
        .iter()
        .map(|(g, r)| {
            format!(
                "{}/{} = {:.3}",
                study.letter(g + 1),
                study.letter(*g),
                mean(r)
            )
        })
        .collect();
    s.push_str(&format!(
        "- **Convergence.** Our mean L1 ratios over the comparison times are {} (first order: 1/3 and 3/7; second order: 0.2 and 0.24){}. Every coarser grid is farther from the reference than the next finer one at {} of {} times (L1).",
        means.join(", "),
        if paper_layout {
            "; the paper's are A/B = 0.395 and B/C = 0.508 on average (0.26–0.57 and 0.41–0.62)"
        } else {
            ""
        },
        (0..t1.times_s.len())
            .filter(|&k| (1..n).all(|g| t1.l1[g][k] < t1.l1[g - 1][k]))
            .count(),
        t1.times_s.len()
    ));
    if !r2.is_empty() {
        s.push_str(&format!(
            " Table II's ratios are {}{}.\n",
            r2.iter()
                .map(|(g, r)| format!("{}/{} = {:.3}", study.letter(g + 1), study.letter(*g), r[0]))
                .collect::<Vec<_>>()
                .join(", "),
            if paper_layout {
                " (the paper: 0.462 and 0.664)"
            } else {
                ""
            }
        ));
    } else {
        s.push('\n');
    }
    if paper_layout {
        let ours: Vec<f64> = (0..n).rev().map(|g| mean(&t1.l1[g])).collect();
        let paper: Vec<f64> = PAPER_TABLE1.iter().map(|r| mean(r)).collect();
        s.push_str(&format!(
            "- **Size of the errors.** Mean L1 errors A, B, C: ours {:.3}, {:.3}, {:.3}; the paper's {:.3}, {:.3}, {:.3}. Table II: ours {:.3}, {:.3}, {:.3}; the paper's 0.183, 0.396, 0.596. The numbers are not expected to agree: the paper's initial positions, swimming directions, phases and tumble times are not published (we use SPEC §8's layout and our seeded streams), so the two studies follow different realisations of the same random process, and the all-or-nothing link decisions make the centroid errors depend on which cells link on which grid.\n",
            ours[0], ours[1], ours[2], paper[0], paper[1], paper[2],
            t2.mean[n - 1], t2.mean[n.saturating_sub(2)], t2.mean[0]
        ));
    }
    // Centroid errors against the distance travelled.
    let f = runs.last().expect("grids");
    if !t2.ids.is_empty() {
        let dia = study.cell_diameter_um;
        let travelled: Vec<f64> = t2
            .ids
            .iter()
            .map(|id| {
                let (a, b) = (f.start_centroids[id], f.centroids[id]);
                (b[0] - a[0]).hypot(b[1] - a[1]) / UM
            })
            .collect();
        let total: f64 = travelled.iter().sum();
        s.push_str(&format!(
            "- **Centroid errors and the distance travelled.** On the reference grid the cells moved {:.1} µm on average (from {:.1} to {:.1} µm). The summed centroid error over the summed distance travelled, `Σ|X^f − X^N| / Σ|X^f(end) − X^f(start)|`, is {}, against the mean L1 velocity errors {} of Table I: a centroid error is the velocity error integrated along the cell's path. Cells carried far by the bulk flow dominate Table II; a layout with more cells linked to the walls early (not published for the paper) gives smaller centroid errors in D for the same velocity errors.",
            total / travelled.len() as f64,
            travelled.iter().copied().fold(f64::INFINITY, f64::min),
            travelled.iter().copied().fold(0.0, f64::max),
            (0..n)
                .rev()
                .map(|g| format!(
                    "{} {:.3}",
                    study.letter(g),
                    t2.per_cell[g].iter().sum::<f64>() * dia / total.max(1e-300)
                ))
                .collect::<Vec<_>>()
                .join(", "),
            (0..n)
                .rev()
                .map(|g| format!("{} {:.3}", study.letter(g), mean(&t1.l1[g])))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        let (fc, fd) =
            travelled
                .iter()
                .enumerate()
                .fold((0, 0.0), |b, (c, &d)| if d > b.1 { (c, d) } else { b });
        s.push_str(&format!(
            " The cell carried farthest is cell {} ({:.1} µm); largest single-cell errors —",
            t2.ids[fc], fd
        ));
        for g in (0..n).rev() {
            let (c, e) = t2.per_cell[g]
                .iter()
                .enumerate()
                .fold((0, 0.0), |b, (c, &e)| if e > b.1 { (c, e) } else { b });
            let rest = (t2.per_cell[g].iter().sum::<f64>() - e)
                / (t2.ids.len().saturating_sub(1)).max(1) as f64;
            s.push_str(&format!(
                " {}: cell {} ({:.3} D; the others {:.3} D on average).",
                study.letter(g),
                t2.ids[c],
                e,
                rest
            ));
        }
        s.push('\n');
    }
    // Links.
    s.push_str(&format!(
        "- **Links.** Links formed (broken) by the end: {}. A link that forms on one grid and not on another (or at another update) stops a cell on one grid and lets it swim on the other, an O(1) difference that no refinement removes gradually.",
        runs.iter()
            .map(|r| format!(
                "{}×{} {} ({})",
                r.grid[0], r.grid[1], r.links_formed_broken[0], r.links_formed_broken[1]
            ))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    s.push('\n');
    // Stiffness.
    let c = &runs[0];
    s.push_str(&format!(
        "- **Cell stiffness.** {} Ring point constants here: S_t = {:.3e} → {:.3e} dyn/cm², S_b = {:.3e} → {:.3e} dyn/cm⁴ from {}×{} to {}×{}. The paper gives one set of constants and does not say how they change with the grid.\n",
        match study.options.fixed_point_constants {
            Some(nref) => format!("Variant: the point constants of a {nref}-point ring are kept on every grid, so the continuum moduli (k_s = S_t Δs, κ_b = S_b Δs⁵) change with the grid and the grids do not discretise the same continuum problem."),
            None => "The continuum moduli are the same on every grid, so the point constants scale as Δs⁻¹ (stretching) and Δs⁻⁵ (bending). With the library's default bending modulus (S_b = 1e14 at 12 points) the 48-point rings of 512×256 blow up at step 15 with Δt = 6.25e-7 s; the `appendix-convergence` preset therefore uses a quarter of it on every grid (S_b = 2.5e13 at 12 points), which runs (a half also runs; the decision and its measurements are in docs/NUMERICS.md).".to_string(),
        },
        c.ring_constants[0], f.ring_constants[0], c.ring_constants[1], f.ring_constants[1],
        c.grid[0], c.grid[1], f.grid[0], f.grid[1]
    ));
    s.push_str("- **How fields are compared.** The paper does not say how a coarse field is compared with the fine one; we compare at the coarse nodes, which the nested collocated grids share (injection of the fine field). Averaging the fine field over each coarse cell (restriction) would smooth it first, and interpolating the coarse field to the fine grid would add interpolation error; either would change the numbers somewhat (not measured here). Fig. 8 of the paper draws every field on the 64×32 grid.\n");
    s.push_str("- **Time step.** As the paper, Δt is the same on the three coarse grids and halved on the finest, so every coarse grid's difference from the reference contains the same time-discretisation part (Δt against Δt/2): a floor common to A, B and C that pulls the ratios towards 1 where it matters.\n");
    s
}

/// A section comparing `study` with `other`, the same study run another
/// way (`what`, e.g. the paper's method, set by `sets`): per row of the
/// coarse grids, the mean L1 velocity error over the comparison times
/// (Table I) and the centroid error (Table II), both beside the paper's.
pub fn comparison_markdown(study: &Study, other: &Study, what: &str, sets: &str) -> String {
    let (a1, a2) = (study.table1(), study.table2());
    let (b1, b2) = (other.table1(), other.table2());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let n = study.runs.len() - 1;
    let paper_ok = n == 3 && other.runs.len() == study.runs.len();
    let mut s = format!(
        "## Beside it: {what}\n\nThe same study with `--set {sets}` (its own tables in `grid-kernel/convergence.md` of the output directory; wall time {:.0} s). Mean L1 velocity error over the {} comparison times (Table I) and the mean centroid error at the end in D (Table II), each against its own finest grid:\n\n| row | Table I, this study | Table I, {what} | Table I, paper | Table II, this study | Table II, {what} | Table II, paper |\n|---|---|---|---|---|---|---|\n",
        other.wall_s,
        a1.times_s.len()
    );
    for g in (0..n).rev() {
        let l = study.letter(g);
        let pi = (b'A'..=b'C').position(|c| c as char == l);
        let paper = |t: &[f64]| match (paper_ok, pi) {
            (true, Some(p)) => format!("{:.3}", t[p]),
            _ => "–".into(),
        };
        let paper1: Vec<f64> = PAPER_TABLE1
            .iter()
            .map(|row| row.iter().sum::<f64>() / row.len() as f64)
            .collect();
        s.push_str(&format!(
            "| {l} ({}×{}) | {:.3} | {} | {} | {:.3} | {} | {} |\n",
            study.runs[g].grid[0],
            study.runs[g].grid[1],
            mean(&a1.l1[g]),
            b1.l1
                .get(g)
                .map_or("–".into(), |r| format!("{:.3}", mean(r))),
            paper(&paper1),
            a2.mean[g],
            b2.mean.get(g).map_or("–".into(), |m| format!("{m:.3}")),
            paper(&PAPER_TABLE2),
        ));
    }
    s
}

/// Writes `table1.csv`, `table2.csv` and `convergence.md` into `out`
/// (atomically) and returns the markdown.
pub fn write_tables(study: &Study, out: &Path, machine: &str) -> Result<String, OutputError> {
    let (t1, t2) = (study.table1(), study.table2());
    std::fs::create_dir_all(out).map_err(|e| OutputError {
        path: out.to_path_buf(),
        source: e,
    })?;
    write_atomic(&out.join("table1.csv"), table1_csv(study, &t1).as_bytes())?;
    write_atomic(&out.join("table2.csv"), table2_csv(study, &t2).as_bytes())?;
    let md = markdown(study, &t1, &t2, machine);
    write_atomic(&out.join("convergence.md"), md.as_bytes())?;
    Ok(md)
}
