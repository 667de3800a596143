//! Growth studies (`model::growth`): the lone growing cell measured against
//! its Monod doubling time, and the biological clock's split measured
//! against itself (`biofilm-ib growth-study`, docs/GROWTH.md).

use crate::model::growth::GrowthShape;
use crate::model::Model;
use crate::numerics::units::UM;
use crate::scenario::{InitialCell, Scenario};

/// What [`single_cell`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct SingleCell {
    /// Doubling time of the ring's enclosed area before the first division,
    /// from a least-squares fit of ln A against biological time (h).
    pub doubling_h: f64,
    /// ln 2/μ at the cell's concentration (h).
    pub expected_h: f64,
    /// Biological time of the first division (h): the first biological step
    /// at which the biomass had reached the threshold.
    pub divided_at_h: f64,
    /// The biomass just before that step, over the threshold (< 1), and
    /// just after its growth (≥ 1): the division came at the threshold.
    pub threshold_before: f64,
    /// See [`SingleCell::threshold_before`].
    pub threshold_after: f64,
    /// Largest |A_d − B/2|/(B/2) of the two daughters after their first
    /// relaxation, B the parent's biomass at division.
    pub daughters_error: f64,
    /// Largest relative change of the inert neighbour's enclosed area over
    /// the first doubling.
    pub neighbour_drift: f64,
    /// Largest |Σ s hx hy| over the largest |s| hx hy of a node, over the
    /// run: the net fluid source in units of the round-off's scale.
    pub net_source: f64,
    /// Cells at the end.
    pub cells_end: usize,
}

/// The growth-single-cell preset on an `nx × ny` grid with `shape`, with an
/// inert (non-growing) cell 12 µm along the wall, run for `hours` of
/// biological time, read after every relaxation; Δt within the model's
/// stability estimate.
pub fn single_cell(nx: usize, ny: usize, shape: GrowthShape, hours: f64) -> SingleCell {
    let mut sc = Scenario::load(
        "growth-single-cell",
        &[format!("domain.nx={nx}"), format!("domain.ny={ny}")],
    )
    .expect("preset is valid");
    sc.growth.shape = shape;
    sc.initial_cells.push(InitialCell {
        center_um: [32.0, 6.5],
        aspect: 1.0,
        angle_deg: 0.0,
        swim_direction_deg: None,
        grows: false,
    });
    // Δt at 80 % of the model's smallest stability estimate, capped at the
    // preset's and dividing the relaxation into whole steps: on finer grids
    // the ring's bending constant S_b = κ/Δs⁵ limits the explicit step (at
    // 128×64 the estimate is 6.0e-7 s and the preset's 1.25e-6 s blows up
    // before the first division)
    let limit = Model::from_scenario(&sc)
        .expect("valid")
        .stability_limits()
        .iter()
        .map(|l| l.1)
        .fold(f64::INFINITY, f64::min);
    // (a whole number of steps per source interval, which divides the
    // relaxation)
    let every = sc.growth.clock.source_interval_s;
    let dt = sc.time.dt_s.min(0.8 * limit);
    sc.time.dt_s = every / (every / dt).ceil();
    let bio_steps = (hours * 60.0 / sc.growth.clock.step_min).round() as u64;
    sc.time.end_s = bio_steps as f64 * sc.growth.clock.relax_s;
    sc.validate().expect("valid");
    let mut m = Model::from_scenario(&sc).expect("valid");
    let gp = m.params.growth.expect("growth on");
    let thr = m.state.cells[0].growth.threshold;
    let mu = gp.rate(gp.fixed_concentration.expect("fixed c"));
    let inert = m.state.cells[1].id;
    let area_of = |m: &Model, id: u64| {
        m.state
            .cells
            .iter()
            .find(|c| c.id == id)
            .map(|c| c.ring.area())
    };
    let a_inert0 = area_of(&m, inert).expect("inert cell");
    let first = m.state.cells[0].id;
    // (bio time h, ring area of the first cell) before any division
    let mut series = Vec::new();
    let (mut divided_at, mut before, mut after) = (None, 0.0, 0.0);
    let (mut daughters_error, mut drift, mut net): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut daughters_checked = false;
    let doubling = std::f64::consts::LN_2 / mu;
    let mut b_prev = gp.birth_biomass;
    for _ in 0..bio_steps {
        for _ in 0..gp.relax_steps {
            m.step().expect("stable");
        }
        let r = m.growth_report().expect("growth on");
        let t_h = r.bio_time_h;
        if r.peak_source_um2_s > 0.0 {
            net = net.max(r.net_source_um2_s.abs() / r.peak_source_um2_s);
        }
        if t_h * 3600.0 <= doubling * (1.0 + 1e-9) {
            if let Some(a) = area_of(&m, inert) {
                drift = drift.max((a - a_inert0).abs() / a_inert0);
            }
        }
        match (divided_at, area_of(&m, first)) {
            (None, Some(a)) => {
                series.push((t_h, a));
                b_prev = m
                    .state
                    .cells
                    .iter()
                    .find(|c| c.id == first)
                    .map_or(b_prev, |c| c.growth.biomass);
            }
            (None, None) => {
                divided_at = Some(t_h);
                before = b_prev / thr;
                let b_div = b_prev * (mu * gp.dt_bio).exp();
                after = b_div / thr;
                // the two newest cells are the daughters, relaxed once
                let ds: Vec<f64> = m
                    .state
                    .cells
                    .iter()
                    .filter(|c| c.growth.grows)
                    .map(|c| c.ring.area())
                    .collect();
                assert_eq!(ds.len(), 2, "one division into two daughters");
                for a in ds {
                    daughters_error = daughters_error.max((a - 0.5 * b_div).abs() / (0.5 * b_div));
                }
                daughters_checked = true;
            }
            _ => {}
        }
    }
    assert!(daughters_checked, "the cell divided within the run");
    // least squares of ln A against t (h)
    let n = series.len() as f64;
    let (st, sy) = series
        .iter()
        .fold((0.0, 0.0), |(a, b), &(t, y)| (a + t, b + y.ln()));
    let (mt, my) = (st / n, sy / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(t, a) in &series {
        sxy += (t - mt) * (a.ln() - my);
        sxx += (t - mt) * (t - mt);
    }
    let slope = sxy / sxx;
    SingleCell {
        doubling_h: std::f64::consts::LN_2 / slope,
        expected_h: doubling / 3600.0,
        divided_at_h: divided_at.unwrap_or(f64::NAN),
        threshold_before: before,
        threshold_after: after,
        daughters_error,
        neighbour_drift: drift,
        net_source: net,
        cells_end: m.state.cells.len(),
    }
}

/// Ring area (µm²) of every growing cell, for reports.
pub fn growing_areas_um2(m: &Model) -> Vec<f64> {
    m.state
        .cells
        .iter()
        .filter(|c| c.growth.grows)
        .map(|c| c.ring.area() / (UM * UM))
        .collect()
}

/// One run of the time-split study.
#[derive(Clone, Debug)]
pub struct SplitRun {
    /// Its name (and directory under the study's output).
    pub name: &'static str,
    /// What differs from the base.
    pub what: String,
    /// Δt_bio (min) and the relaxation (s).
    pub step_min: f64,
    /// See [`SplitRun::step_min`].
    pub relax_s: f64,
    /// The rows of its `growth.csv` (numbers, as written).
    pub rows: Vec<Vec<f64>>,
    /// Wall time of the run (s), from summary.json (the run's own, when it
    /// ran here; NaN if it was reused without one).
    pub wall_s: f64,
    /// Steps of the run.
    pub steps: u64,
    /// Y of its scenario.
    pub yield_coefficient: f64,
}

impl SplitRun {
    /// The row at biological time `h` (the last at or before it).
    pub fn at(&self, h: f64) -> Option<&Vec<f64>> {
        self.rows.iter().rev().find(|r| r[2] <= h + 1e-9)
    }
}

/// Columns of `growth.csv` read by the study.
pub mod col {
    /// Biological time (h).
    pub const BIO_H: usize = 2;
    /// Cells.
    pub const CELLS: usize = 3;
    /// Biomass (µm²).
    pub const BIOMASS: usize = 5;
    /// EPS (µm²).
    pub const EPS: usize = 6;
    /// Largest area lag.
    pub const LAG: usize = 8;
    /// Grown (µm²).
    pub const GROWN: usize = 9;
    /// Consumed (µm²).
    pub const CONSUMED: usize = 10;
    /// Lost (µm²).
    pub const LOST: usize = 11;
    /// Divisions.
    pub const DIVISIONS: usize = 12;
    /// Footprint (µm²).
    pub const FOOTPRINT: usize = 13;
    /// Flux (µm²/s).
    pub const FLUX: usize = 14;
    /// Speed through the colony (µm/s).
    pub const COLONY_SPEED: usize = 15;
    /// Net source (µm²/s).
    pub const NET: usize = 16;
    /// Peak source (µm²/s).
    pub const PEAK: usize = 17;
    /// Inserted biomass (µm²).
    pub const INSERTED: usize = 18;
}

/// Reads a `growth.csv` into rows of numbers.
pub fn read_growth_csv(path: &std::path::Path) -> std::io::Result<Vec<Vec<f64>>> {
    let text = std::fs::read_to_string(path)?;
    Ok(crate::run::output::growth_rows(&text))
}

/// The time-split study: `preset` as it is, with Δt_bio halved, with the
/// relaxation doubled (each to the same biological end), and beside them
/// the EPS preset and the paper's weak links (where links break and cells
/// detach); run (or reused) under `out` on `jobs` threads.
pub fn split_study(
    out: &std::path::Path,
    hours: Option<f64>,
    jobs: usize,
    stop: &std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<Vec<SplitRun>, crate::studies::reproduce::ReproduceError> {
    let base = Scenario::load("growth-channel", &[])?;
    let k = &base.growth.clock;
    let hours =
        hours.unwrap_or(base.end_step() as f64 * base.time.dt_s / k.relax_s * k.step_min / 60.0);
    let (step, relax) = (k.step_min, k.relax_s);
    let end = format!("growth.clock.end_h={hours}");
    let variants: Vec<(&'static str, &'static str, String, Vec<String>)> = vec![
        (
            "base",
            "growth-channel",
            "the preset".into(),
            vec![end.clone()],
        ),
        (
            "half-step",
            "growth-channel",
            format!("Δt_bio = {} min (half)", step / 2.0),
            vec![end.clone(), format!("growth.clock.step_min={}", step / 2.0)],
        ),
        (
            "double-relax",
            "growth-channel",
            format!("relaxation {} s (double)", relax * 2.0),
            vec![end.clone(), format!("growth.clock.relax_s={}", relax * 2.0)],
        ),
        (
            "eps",
            "growth-eps",
            "EPS on (growth-eps)".into(),
            vec![end.clone()],
        ),
        (
            "weak-links",
            "growth-channel",
            "the paper's weak links (10 dyn/cm²), 4× the flow".into(),
            vec![
                end.clone(),
                "links.stiffness_dyn_per_cm2=10.0".into(),
                format!(
                    "fluid.body_force_dyn_per_cm3={}",
                    4.0 * base.fluid.body_force_dyn_per_cm3
                ),
            ],
        ),
    ];
    let mut jobs_list = Vec::new();
    for (name, preset, what, sets) in variants {
        let sc = Scenario::load(preset, &sets)?;
        jobs_list.push((name, what, sc));
    }
    let queue = std::sync::Mutex::new(jobs_list);
    let results = std::sync::Mutex::new(Vec::new());
    let errors = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| loop {
                let job = {
                    let mut q = queue.lock().unwrap_or_else(|e| e.into_inner());
                    if q.is_empty() || stop.load(std::sync::atomic::Ordering::Relaxed) {
                        return;
                    }
                    q.remove(0)
                };
                let (name, what, sc) = job;
                let dir = out.join(name);
                let outcome = crate::studies::reproduce::ensure_run(&sc, &dir, stop);
                match outcome {
                    Ok(true) => {
                        let rows = read_growth_csv(&dir.join("growth.csv")).unwrap_or_default();
                        let summary: serde_json::Value =
                            std::fs::read_to_string(dir.join("summary.json"))
                                .ok()
                                .and_then(|t| serde_json::from_str(&t).ok())
                                .unwrap_or_default();
                        results
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .push(SplitRun {
                                name,
                                what,
                                step_min: sc.growth.clock.step_min,
                                relax_s: sc.growth.clock.relax_s,
                                rows,
                                wall_s: summary["wall_s"].as_f64().unwrap_or(f64::NAN),
                                steps: sc.end_step(),
                                yield_coefficient: sc.growth.yield_coefficient,
                            });
                    }
                    Ok(false) => {}
                    Err(e) => errors
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push(format!("{name}: {e}")),
                }
            });
        }
    });
    let errors = errors.into_inner().unwrap_or_else(|e| e.into_inner());
    if !errors.is_empty() {
        return Err(crate::studies::reproduce::ReproduceError::Run(
            errors.join("; "),
        ));
    }
    let mut runs = results.into_inner().unwrap_or_else(|e| e.into_inner());
    let order = ["base", "half-step", "double-relax", "eps", "weak-links"];
    runs.sort_by_key(|r| order.iter().position(|&n| n == r.name));
    Ok(runs)
}

/// Relative difference `a/b − 1`.
fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}

/// The study's report: the lone cell on two grids and as a rod
/// ([`single_cell`]), the split runs' colony at half time and at the end
/// against the base, the EPS run beside it, mass balance and net source.
pub fn split_markdown(runs: &[SplitRun], cells: &[(String, SingleCell)], clock_ghz: f64) -> String {
    let mut s = String::new();
    s.push_str("# Growth: the lone cell, and the biological clock's split\n\n");
    s.push_str("Written by `biofilm-ib growth-study --out DIR --doc`; the mechanism is in docs/NUMERICS.md, \"Growth\".\n\n");
    s.push_str("## A lone attached cell at c = 1 (growth-single-cell, with an inert neighbour 12 µm away)\n\n");
    s.push_str("| case | doubling of the ring's area (h) | ln 2/μ (h) | error | divided at (h) | biomass/threshold before → after that step | daughters vs half the parent | inert neighbour's area drift | net source / peak |\n|---|---|---|---|---|---|---|---|---|\n");
    for (name, c) in cells {
        s.push_str(&format!(
            "| {name} | {:.4} | {:.4} | {:+.2} % | {:.2} | {:.4} → {:.4} | {:.3} % | {:.3} % | {:.1e} |\n",
            c.doubling_h,
            c.expected_h,
            100.0 * rel(c.doubling_h, c.expected_h),
            c.divided_at_h,
            c.threshold_before,
            c.threshold_after,
            100.0 * c.daughters_error,
            100.0 * c.neighbour_drift,
            c.net_source
        ));
    }
    s.push_str("\nThe division comes at the first biological step whose growth reaches the threshold: it is resolved to Δt_bio, the biomass is not (exponential growth is the same for the parent or its two halves).\n\n");
    let Some(base) = runs.iter().find(|r| r.name == "base") else {
        return s;
    };
    let end_h = base.rows.last().map_or(0.0, |r| r[col::BIO_H]);
    s.push_str(&format!(
        "## growth-channel over {end_h} h of biological time, and the split of time scales\n\n"
    ));
    s.push_str("Each run goes to the same biological time. Cells and footprint (the area within 1 µm of a cell's centroid) at half time and at the end, against the base run:\n\n");
    s.push_str("| run | Δt_bio (min) | relaxation (s) | steps | cells, half time | cells, end | vs base | footprint, end (µm²) | vs base | flux start → half time → end (µm²/s) | speed through the colony, end (µm/s) | detached (µm²) | divisions | wall (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let half = 0.5 * end_h;
    let b_end = base.rows.last().cloned().unwrap_or_default();
    for r in runs {
        let (Some(e), Some(hf)) = (r.rows.last(), r.at(half)) else {
            continue;
        };
        let first_flux = r.rows.get(1).map_or(f64::NAN, |x| x[col::FLUX]);
        s.push_str(&format!(
            "| {} ({}) | {} | {} | {} | {} | {} | {:+.1} % | {:.1} | {:+.1} % | {:.0} → {:.0} → {:.0} | {:.2} | {:.3} | {} | {:.0} |\n",
            r.name,
            r.what,
            r.step_min,
            r.relax_s,
            r.steps,
            hf[col::CELLS],
            e[col::CELLS],
            100.0 * rel(e[col::CELLS], b_end[col::CELLS]),
            e[col::FOOTPRINT],
            100.0 * rel(e[col::FOOTPRINT], b_end[col::FOOTPRINT]),
            first_flux,
            hf[col::FLUX],
            e[col::FLUX],
            e[col::COLONY_SPEED],
            e[col::LOST],
            e[col::DIVISIONS],
            r.wall_s
        ));
    }
    s.push_str(&format!(
        "\nWall times: each run on one core, two runs at a time; effective clock {clock_ghz:.2} GHz when the report was written.\n\n"
    ));
    s.push_str("## Mass balance and the net fluid source (every run, over its whole length)\n\n");
    s.push_str("Biomass produced is the cells' biomass at the end minus at the start plus what detached or left minus what the inflow brought (growth.csv), against Y × the substrate consumed (growth.csv: what growth took, ΔB/Y per cell and step, taken up from the field during the substrate's relaxation). This checks the bookkeeping through division, detachment and outflow; it is not a measure of the field's own depletion. The net source is Σ s hx hy over the box against the largest node's |s| hx hy.\n\n| run | biomass produced (µm²) | Y × consumed (µm²) | difference | largest net source / peak |\n|---|---|---|---|---|\n");
    for r in runs {
        let (Some(a), Some(e)) = (r.rows.first(), r.rows.last()) else {
            continue;
        };
        let produced = e[col::BIOMASS] - a[col::BIOMASS] + e[col::LOST] - e[col::INSERTED];
        let y = r.yield_coefficient;
        let net = r
            .rows
            .iter()
            .filter(|x| x[col::PEAK] > 0.0)
            .map(|x| x[col::NET].abs() / x[col::PEAK])
            .fold(0.0, f64::max);
        s.push_str(&format!(
            "| {} | {:.4} | {:.4} | {:+.2e} | {:.1e} |\n",
            r.name,
            produced,
            y * e[col::CONSUMED],
            rel(produced, y * e[col::CONSUMED]),
            net
        ));
    }
    s
}
