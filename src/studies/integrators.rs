//! The explicit and the semi-implicit integrators side by side
//! (`biofilm-ib integrators`, docs/INTEGRATORS.md): the work of Fig. 2 in
//! FFT pairs per paper step, the two alternated block by block in one
//! process; the whole Fig. 2 run at 20× the paper's Δt; on finer grids
//! the largest Δt each survives and its wall time for 0.1 s; and the
//! accuracy at a large step on the small cases the issue names
//! ([`accuracy`]).

use crate::model::Model;
use crate::numerics::units::UM;
use crate::scenario::Scenario;
use crate::studies::bench::{effective_clock_ghz, fft_pair_us, CLOCK_CHAIN};
use std::time::Instant;

/// The paper's Δt (s).
pub const PAPER_DT: f64 = 1.25e-6;

/// Fig. 2 with `integrator` at `dt` on an `nx × ny` grid (the preset's
/// geometry and biology), ending at `end_s`.
pub fn fig2(
    nx: usize,
    ny: usize,
    integrator: &str,
    dt: f64,
    end_s: f64,
) -> Result<Scenario, String> {
    Scenario::load(
        "fig2-motile-strong",
        &[
            format!("domain.nx={nx}"),
            format!("domain.ny={ny}"),
            format!("time.dt_s={dt:e}"),
            format!("time.integrator=\"{integrator}\""),
            format!("time.end_s={end_s:e}"),
        ],
    )
    .map_err(|e| e.to_string())
}

fn model(sc: &Scenario) -> Result<Model, String> {
    Model::from_scenario(sc).map_err(|e| e.to_string())
}

/// One alternated comparison on Fig. 2 at 128×64.
#[derive(Clone, Debug)]
pub struct Alternated {
    /// Simulated time per block (s) and blocks.
    pub block_s: f64,
    /// Blocks of each integrator.
    pub blocks: usize,
    /// The semi-implicit Δt (s).
    pub dt: f64,
    /// Wall time of the explicit blocks (s).
    pub wall_explicit_s: f64,
    /// Wall time of the semi-implicit blocks (s).
    pub wall_semi_s: f64,
    /// Median over the blocks of µs per paper step over the FFT pair timed
    /// right after the block: the explicit integrator's FFT pairs per paper
    /// step.
    pub pairs_explicit: f64,
    /// The same for the semi-implicit integrator.
    pub pairs_semi: f64,
    /// Median FFT pair (µs).
    pub fft_pair_us: f64,
    /// Effective clock before and after (GHz).
    pub clock_ghz: (f64, f64),
    /// Flux (µm²/s) of the two at the end.
    pub flux_end: (f64, f64),
}

fn median(v: &mut [f64]) -> f64 {
    crate::studies::bench::median_min(v).0
}

/// Alternates `blocks` blocks of `block_s` simulated seconds of Fig. 2:
/// explicit at the paper's Δt, then semi-implicit at `dt`, each followed by
/// 40 FFT pairs of the grid, in one process on one thread.
pub fn alternated(dt: f64, block_s: f64, blocks: usize) -> Result<Alternated, String> {
    let end = block_s * blocks as f64;
    let mut ex = model(&fig2(128, 64, "explicit", PAPER_DT, end)?)?;
    let mut si = model(&fig2(128, 64, "semi-implicit", dt, end)?)?;
    let before = effective_clock_ghz(CLOCK_CHAIN);
    let (mut pe, mut ps, mut ffts) = (Vec::new(), Vec::new(), Vec::new());
    let (mut we, mut ws) = (0.0, 0.0);
    let paper_steps = (block_s / PAPER_DT).round();
    for b in 0..blocks {
        let t_end = block_s * (b + 1) as f64;
        for (m, wall, pairs) in [(&mut ex, &mut we, &mut pe), (&mut si, &mut ws, &mut ps)] {
            let t = Instant::now();
            while m.time() < t_end - 0.5 * m.params.dt {
                m.step().map_err(|e| e.to_string())?;
            }
            let s = t.elapsed().as_secs_f64();
            *wall += s;
            let (fft, _) = fft_pair_us(128, 64, 40);
            ffts.push(fft);
            pairs.push(s * 1e6 / paper_steps / fft);
        }
    }
    let after = effective_clock_ghz(CLOCK_CHAIN);
    Ok(Alternated {
        block_s,
        blocks,
        dt,
        wall_explicit_s: we,
        wall_semi_s: ws,
        pairs_explicit: median(&mut pe),
        pairs_semi: median(&mut ps),
        fft_pair_us: median(&mut ffts),
        clock_ghz: (before, after),
        flux_end: (ex.flow_rate() / 1e-8, si.flow_rate() / 1e-8),
    })
}

/// The whole Fig. 2 run with the semi-implicit integrator.
#[derive(Clone, Debug)]
pub struct WholeRun {
    /// Δt (s).
    pub dt: f64,
    /// Steps taken.
    pub steps: u64,
    /// Wall time of the steps (s).
    pub wall_s: f64,
    /// µs per paper step over the median FFT pair timed every 1000 steps.
    pub pairs_per_paper_step: f64,
    /// Median FFT pair (µs).
    pub fft_pair_us: f64,
    /// Cells in the channel at the end.
    pub cells: usize,
    /// Flux at the end over the flux at 0.1 s.
    pub flux_ratio: f64,
    /// Clock (GHz) before and after.
    pub clock_ghz: (f64, f64),
    /// Mean and largest conjugate-gradient iterations of the links' solve
    /// per step.
    pub link_iterations: (f64, usize),
}

/// Fig. 2 to 1.24 s with the semi-implicit integrator at `dt` and `seed`,
/// timing 40 FFT pairs every 1000 steps (outside the steps' time).
pub fn whole_run(dt: f64, seed: u64) -> Result<WholeRun, String> {
    let mut sc = fig2(128, 64, "semi-implicit", dt, 1.24)?;
    sc.seed = seed;
    let mut m = model(&sc)?;
    let before = effective_clock_ghz(CLOCK_CHAIN);
    let (mut wall, mut ffts, mut q01) = (0.0, Vec::new(), f64::NAN);
    let (mut it_sum, mut it_max) = (0usize, 0usize);
    let end = sc.end_step();
    let t01 = (0.1 / dt).round() as u64;
    while m.state.step < end {
        let n = 1000.min(end - m.state.step);
        let t = Instant::now();
        for _ in 0..n {
            m.step().map_err(|e| e.to_string())?;
            let it = m.link_iterations();
            it_sum += it;
            it_max = it_max.max(it);
            if m.state.step == t01 {
                q01 = m.flow_rate();
            }
        }
        wall += t.elapsed().as_secs_f64();
        ffts.push(fft_pair_us(128, 64, 40).0);
    }
    let after = effective_clock_ghz(CLOCK_CHAIN);
    let fft = median(&mut ffts);
    Ok(WholeRun {
        dt,
        steps: end,
        wall_s: wall,
        pairs_per_paper_step: wall * 1e6 / (1.24 / PAPER_DT) / fft,
        fft_pair_us: fft,
        cells: m.state.cells.len(),
        flux_ratio: m.flow_rate() / q01,
        clock_ghz: (before, after),
        link_iterations: (it_sum as f64 / end as f64, it_max),
    })
}

/// Passive cells in the Fig. 2 channel, the measurement behind the
/// semi-implicit Fig. 2's weaker occlusion (docs/NUMERICS.md, "Where the
/// semi-implicit integrator is first order").
#[derive(Clone, Debug)]
pub struct NearWall {
    /// Heights of the cells' centres above the lower wall (µm).
    pub heights_um: Vec<f64>,
    /// The window over which the displacement is taken (s).
    pub window_s: (f64, f64),
    /// The explicit run at the paper's Δt first, then the semi-implicit ones.
    pub rows: Vec<NearWallRun>,
}

/// One run of [`near_wall`]: integrator, Δt (s), and per cell its
/// displacement along the channel over the window and its height above
/// the lower wall at the end (µm).
pub type NearWallRun = (String, f64, Vec<(f64, f64)>);

/// The lower wall of Fig. 2 (µm).
const LOWER_WALL_UM: f64 = 10.0;

/// Passive cells (no swimming, links or inflow) in Fig. 2's channel, one
/// per height in `heights_um` above the lower wall, 10 µm apart along it, carried by the flow from rest for
/// `window_s.1`: explicit at the paper's Δt, then semi-implicit at each
/// multiple in `factors`, then semi-implicit with no-slip walls
/// (`time.walls = "no-slip"`) at each multiple in `no_slip`.
pub fn near_wall(
    heights_um: &[f64],
    factors: &[f64],
    window_s: (f64, f64),
    no_slip: &[f64],
) -> Result<NearWall, String> {
    if !(0.0..window_s.1).contains(&window_s.0) {
        return Err(format!(
            "the window {window_s:?} s must start at or after 0 and before it ends"
        ));
    }
    let mut rows = Vec::new();
    let runs = std::iter::once(("explicit", "tethered", 1.0))
        .chain(factors.iter().map(|&f| ("semi-implicit", "tethered", f)))
        .chain(no_slip.iter().map(|&f| ("semi-implicit", "no-slip", f)));
    for (integrator, walls, f) in runs {
        let dt = f * PAPER_DT;
        let mut sc = Scenario::load(
            "fig2-motile-strong",
            &[
                format!("time.dt_s={dt:e}"),
                format!("time.integrator=\"{integrator}\""),
                format!("time.walls=\"{walls}\""),
                format!("time.end_s={:e}", window_s.1),
                "motility.swimming=false".into(),
                "inflow.enabled=false".into(),
                "links.cell_cell=false".into(),
                "links.cell_wall=false".into(),
            ],
        )
        .map_err(|e| e.to_string())?;
        sc.initial_cells = heights_um
            .iter()
            .enumerate()
            .map(|(i, &h)| {
                crate::studies::validation::cell_at(5.0 + 10.0 * i as f64, LOWER_WALL_UM + h)
            })
            .collect();
        sc.validate().map_err(|e| e.to_string())?;
        let mut m = model(&sc)?;
        let start = (window_s.0 / dt).round() as u64;
        let end = (window_s.1 / dt).round() as u64;
        let mut x0 = Vec::new();
        while m.state.step < end {
            if m.state.step == start {
                x0 = m
                    .state
                    .cells
                    .iter()
                    .map(|c| (c.id, c.ring.centroid()))
                    .collect();
            }
            m.step().map_err(|e| e.to_string())?;
        }
        let mut cells = Vec::new();
        for (id, a) in x0 {
            let c = m
                .state
                .cells
                .iter()
                .find(|c| c.id == id)
                .ok_or_else(|| format!("cell {id} left the channel before {} s", window_s.1))?;
            let b = c.ring.centroid();
            cells.push(((b[0] - a[0]) / UM, b[1] / UM - LOWER_WALL_UM));
        }
        let name = match walls {
            "no-slip" => format!("{integrator}, no-slip walls"),
            _ => integrator.to_string(),
        };
        rows.push((name, dt, cells));
    }
    Ok(NearWall {
        heights_um: heights_um.to_vec(),
        window_s,
        rows,
    })
}

/// The near-wall section of the report.
pub fn near_wall_markdown(n: &NearWall) -> String {
    let mut s = format!(
        "\n## Passive cells near a wall\n\n{} cells without swimming, links or inflow in Fig. 2's channel (128×64), their centres {} µm above the lower wall, carried by the flow from rest: the distance each travels along the channel from {} s to {} s and its height at the end, and the semi-implicit runs' differences from the explicit one. docs/NUMERICS.md, \"Where the semi-implicit integrator is first order\", says what they show.\n\n| integrator | Δt (s) |",
        n.heights_um.len(),
        n.heights_um.iter().map(|h| format!("{h}")).collect::<Vec<_>>().join(", "),
        n.window_s.0,
        n.window_s.1
    );
    for h in &n.heights_um {
        s.push_str(&format!(" {h} µm: travel (µm) | height at the end (µm) |"));
    }
    s.push_str("\n|---|---|");
    for _ in &n.heights_um {
        s.push_str("---|---|");
    }
    s.push('\n');
    let base = &n.rows[0].2;
    for (name, dt, cells) in &n.rows {
        s.push_str(&format!("| {name} | {dt:.3e} |"));
        for (c, b) in cells.iter().zip(base) {
            if name == "explicit" {
                s.push_str(&format!(" {:.4} | {:.4} |", c.0, c.1));
            } else {
                s.push_str(&format!(
                    " {:.4} ({:+.2} %) | {:.4} ({:+.4}) |",
                    c.0,
                    100.0 * (c.0 / b.0 - 1.0),
                    c.1,
                    c.1 - b.1
                ));
            }
        }
        s.push('\n');
    }
    s
}

/// `preset` with `sets`, with the explicit integrator at the preset's Δt,
/// or with the semi-implicit one at `dt` (s) when given.
fn case_scenario(preset: &str, sets: &[String], dt: Option<f64>) -> Result<Scenario, String> {
    let mut all = sets.to_vec();
    if let Some(dt) = dt {
        all.push(format!("time.dt_s={dt:e}"));
        all.push("time.integrator=\"semi-implicit\"".into());
    }
    Scenario::load(preset, &all).map_err(|e| e.to_string())
}

/// `steps` steps of `m`.
fn advance(m: &mut Model, steps: u64) -> Result<(), String> {
    for _ in 0..steps {
        m.step().map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// [`case_scenario`]'s model, run to its end.
fn run_case(preset: &str, sets: &[String], dt: Option<f64>) -> Result<Model, String> {
    let sc = case_scenario(preset, sets, dt)?;
    let mut m = model(&sc)?;
    advance(&mut m, sc.end_step())?;
    Ok(m)
}

/// `channel-flow` to 4 ms (steady): the plane Poiseuille maximum (µm/s)
/// and the walls' largest displacement from their anchors (µm).
pub fn channel_u_max(sets: &[String], dt: Option<f64>) -> Result<(f64, f64), String> {
    let sets = [sets, &["time.end_s=0.004".to_string()]].concat();
    let m = run_case("channel-flow", &sets, dt)?;
    let (_, u_max) = crate::studies::validation::channel_profile(&m);
    let wall = m
        .state
        .walls
        .iter()
        .map(|w| w.max_displacement())
        .fold(0.0, f64::max);
    Ok((u_max / UM, wall / UM))
}

/// `lone-swimmer` over two flagellar periods: its mean velocity along and
/// across its direction (µm/s).
pub fn swimmer_velocity(sets: &[String], dt: Option<f64>) -> Result<(f64, f64), String> {
    let sc = case_scenario("lone-swimmer", sets, dt)?;
    let steps = (2.0 * sc.motility.flagellar_period_s / sc.time.dt_s).round() as u64;
    let mut m = model(&sc)?;
    let c0 = m.state.cells[0].ring.centroid();
    advance(&mut m, steps)?;
    let d = m
        .params
        .grid
        .min_image(c0, m.state.cells[0].ring.centroid());
    let t = m.time();
    Ok((d[0] / t / UM, d[1] / t / UM))
}

/// Fig. 2's channel with its first cells attached and held (no swimming,
/// no insertion) for 0.06 s: the flux past them (µm²/s) and the links.
pub fn held_cells_flux(sets: &[String], dt: Option<f64>) -> Result<(f64, usize), String> {
    let base = [
        "motility.swimming=false".to_string(),
        "inflow.enabled=false".to_string(),
        "time.end_s=0.06".to_string(),
    ];
    let m = run_case("fig2-motile-strong", &[&base[..], sets].concat(), dt)?;
    Ok((m.flow_rate() / (UM * UM), m.state.links.len()))
}

/// `ellipse-relaxation` to its end: the ring's relative area change and
/// its final aspect ratio.
pub fn ellipse_area_change(sets: &[String], dt: Option<f64>) -> Result<(f64, f64), String> {
    let sc = case_scenario("ellipse-relaxation", sets, dt)?;
    let mut m = model(&sc)?;
    let a0 = m.state.cells[0].ring.area();
    advance(&mut m, sc.end_step())?;
    let r = &m.state.cells[0].ring;
    Ok(((r.area() - a0) / a0, r.aspect_ratio()))
}

/// One row of [`accuracy`].
#[derive(Clone, Debug)]
pub struct AccuracyRow {
    /// The case and what is measured, with its unit.
    pub case: String,
    /// The explicit integrator's Δt (s) and value.
    pub explicit: (f64, f64),
    /// The semi-implicit integrator's Δt (s) and value.
    pub semi: (f64, f64),
}

/// The accuracy cases at a large step, explicit at each preset's
/// Δt against semi-implicit at a multiple of it: the channel flow's
/// steady maximum, the lone swimmer's speed, the flux past Fig. 2's first
/// cells held still, and the relaxing ellipse's area on the preset's 64²,
/// on 128² (at 10×: 20× is beyond its CFL bound) and with bending and
/// rest-length springs (a ring that relaxes slowly).
pub fn accuracy() -> Result<Vec<AccuracyRow>, String> {
    let none: &[String] = &[];
    let mut rows = Vec::new();
    let mut row = |case: &str, ex: (f64, f64), si: (f64, f64)| {
        rows.push(AccuracyRow {
            case: case.into(),
            explicit: ex,
            semi: si,
        });
    };
    let big = 20.0 * PAPER_DT;
    let ex_dt = |preset: &str, sets: &[String]| -> Result<f64, String> {
        Ok(Scenario::load(preset, sets)
            .map_err(|e| e.to_string())?
            .time
            .dt_s)
    };
    let dt = ex_dt("channel-flow", none)?;
    row(
        "channel flow, u_max at 4 ms (µm/s)",
        (dt, channel_u_max(none, None)?.0),
        (big, channel_u_max(none, Some(big))?.0),
    );
    let dt = ex_dt("lone-swimmer", none)?;
    row(
        "lone swimmer, velocity along x over 2 periods (µm/s)",
        (dt, swimmer_velocity(none, None)?.0),
        (big, swimmer_velocity(none, Some(big))?.0),
    );
    let dt = ex_dt("fig2-motile-strong", none)?;
    row(
        "Fig. 2's first cells held still, flux at 0.06 s (µm²/s)",
        (dt, held_cells_flux(none, None)?.0),
        (big, held_cells_flux(none, Some(big))?.0),
    );
    let slow = [
        "cells.bending_modulus_dyn_cm=1e-9".to_string(),
        "cells.rest_length_ratio=1.0".to_string(),
    ];
    let fine = ["domain.nx=128".to_string(), "domain.ny=128".to_string()];
    for (case, sets, times) in [
        ("ellipse, 64², area change ΔA/A", &[][..], 20.0),
        ("ellipse, 128², area change ΔA/A", &fine[..], 10.0),
        (
            "ellipse with bending and rest lengths, 64², ΔA/A",
            &slow[..],
            20.0,
        ),
    ] {
        let dt = ex_dt("ellipse-relaxation", sets)?;
        row(
            case,
            (dt, ellipse_area_change(sets, None)?.0),
            (times * dt, ellipse_area_change(sets, Some(times * dt))?.0),
        );
    }
    Ok(rows)
}

/// The [`accuracy`] section of the report.
pub fn accuracy_markdown(rows: &[AccuracyRow]) -> String {
    let mut s = String::from(
        "\n## Accuracy at a large step\n\nEach case explicit at its preset's Δt against semi-implicit at a multiple of it (docs/NUMERICS.md, \"The semi-implicit integrator\"; `tests/semi_implicit.rs` holds the bounds).\n\n| case | explicit: Δt (s) | value | semi-implicit: Δt (s) | × | value | semi / explicit − 1 |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {:.3e} | {:.6e} | {:.3e} | {:.0} | {:.6e} | {:+.2e} |\n",
            r.case,
            r.explicit.0,
            r.explicit.1,
            r.semi.0,
            r.semi.0 / r.explicit.0,
            r.semi.1,
            r.semi.1 / r.explicit.1 - 1.0
        ));
    }
    s
}

/// One row of the refinement table.
#[derive(Clone, Debug)]
pub struct Refinement {
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// Integrator.
    pub integrator: &'static str,
    /// The multiples of the paper's Δt tried, and whether each ran the
    /// survival test.
    pub tried: Vec<(f64, bool)>,
    /// The largest surviving Δt (s), if any.
    pub dt: Option<f64>,
    /// Wall time to simulate 0.1 s at it (s).
    pub wall_01_s: Option<f64>,
    /// Clock (GHz) after the timed run.
    pub clock_ghz: f64,
}

/// The largest multiple of the paper's Δt in `ladder` (tried from the
/// largest down) with which Fig. 2 on `nx × ny` runs `survive_s` simulated
/// seconds, and the wall time to simulate `timed_s` at it (on the threads
/// `run` would use).
pub fn refinement(
    nx: usize,
    ny: usize,
    integrator: &'static str,
    ladder: &[f64],
    survive_s: f64,
    timed_s: f64,
) -> Result<Refinement, String> {
    let mut tried = Vec::new();
    let mut best = None;
    let mut ladder = ladder.to_vec();
    ladder.sort_by(|a, b| b.total_cmp(a));
    for &k in &ladder {
        let dt = k * PAPER_DT;
        let mut m = model(&fig2(nx, ny, integrator, dt, survive_s)?)?;
        m.set_threads(Model::auto_threads(&m.params.grid, 2));
        let n = (survive_s / dt).round() as u64;
        let ok = (0..n).all(|_| m.step().is_ok());
        tried.push((k, ok));
        if ok {
            best = Some(dt);
            break;
        }
    }
    let wall = match best {
        Some(dt) => {
            let mut m = model(&fig2(nx, ny, integrator, dt, timed_s)?)?;
            m.set_threads(Model::auto_threads(&m.params.grid, 2));
            let n = (timed_s / dt).round() as u64;
            let t = Instant::now();
            for _ in 0..n {
                if m.step().is_err() {
                    break;
                }
            }
            Some(t.elapsed().as_secs_f64())
        }
        None => None,
    };
    Ok(Refinement {
        nx,
        ny,
        integrator,
        tried,
        dt: best,
        wall_01_s: wall,
        clock_ghz: effective_clock_ghz(CLOCK_CHAIN),
    })
}

/// The report (docs/INTEGRATORS.md).
pub fn markdown(
    alt: &Alternated,
    whole: &[WholeRun],
    rows: &[Refinement],
    timed_s: f64,
    survive_s: f64,
) -> String {
    let mut s = String::new();
    s.push_str("# The explicit and the semi-implicit integrators\n\n");
    s.push_str("Generated by `biofilm-ib integrators --doc`; do not edit by hand. The scheme is in docs/NUMERICS.md, \"The semi-implicit integrator\". One process, one thread unless said; the machine is shared, so times are given with the FFT pair measured beside them and the effective clock (`bench::effective_clock_ghz`).\n\n");
    s.push_str(&format!(
        "## Fig. 2, alternated\n\n`fig2-motile-strong` at 128×64, seed 1: {} blocks of {} s of simulated time, each integrator in turn from the same start, each block followed by 40 FFT pairs (median {:.1} µs). Clock {:.2} → {:.2} GHz.\n\n| integrator | Δt (s) | steps per block | wall s (all blocks) | FFT pairs per paper step (median block) | flux at the end (µm²/s) |\n|---|---|---|---|---|---|\n| explicit | {:.3e} | {} | {:.2} | {:.3} | {:.4e} |\n| semi-implicit | {:.3e} | {} | {:.2} | {:.3} | {:.4e} |\n\nWall-time ratio explicit / semi-implicit: **{:.1}×**.\n\n",
        alt.blocks,
        alt.block_s,
        alt.fft_pair_us,
        alt.clock_ghz.0,
        alt.clock_ghz.1,
        PAPER_DT,
        (alt.block_s / PAPER_DT).round(),
        alt.wall_explicit_s,
        alt.pairs_explicit,
        alt.flux_end.0,
        alt.dt,
        (alt.block_s / alt.dt).round(),
        alt.wall_semi_s,
        alt.pairs_semi,
        alt.flux_end.1,
        alt.wall_explicit_s / alt.wall_semi_s,
    ));
    s.push_str("## The whole Fig. 2 run, semi-implicit\n\nTo 1.24 s (the paper's 992,000 steps), 40 FFT pairs timed every 1000 steps outside the steps' time; FFT pairs per paper step = wall time of the steps / 992,000 / median FFT pair.\n\n| seed | Δt (s) | steps | wall s | median FFT pair µs | FFT pairs per paper step | links' CG iterations per step, mean / most | cells at the end | flux end / flux at 0.1 s | clock GHz |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (i, w) in whole.iter().enumerate() {
        s.push_str(&format!(
            "| {} | {:.3e} | {} | {:.2} | {:.1} | **{:.3}** | {:.1} / {} | {} | {:.3} | {:.2} → {:.2} |\n",
            i + 1,
            w.dt,
            w.steps,
            w.wall_s,
            w.fft_pair_us,
            w.pairs_per_paper_step,
            w.link_iterations.0,
            w.link_iterations.1,
            w.cells,
            w.flux_ratio,
            w.clock_ghz.0,
            w.clock_ghz.1
        ));
    }
    s.push_str(&format!(
        "\n## Finer grids\n\nThe largest Δt (a multiple of the paper's, tried from the largest down) with which Fig. 2 runs {survive_s} s, and the wall time of {timed_s} s of simulated time at it, ×{:.0} to give 0.1 s (threads as `run` chooses: 2 from 256×128). A survival test this short finds the stiff forces' limit (they blow up within ten steps); the cells' clumps form later (docs/NUMERICS.md).\n\n| grid | integrator | tried (× paper Δt: ran?) | largest Δt (s) | × paper | wall s per 0.1 s simulated | clock GHz |\n|---|---|---|---|---|---|---|\n",
        0.1 / timed_s
    ));
    for r in rows {
        let tried: Vec<String> = r
            .tried
            .iter()
            .map(|(k, ok)| format!("{k}: {}", if *ok { "yes" } else { "no" }))
            .collect();
        s.push_str(&format!(
            "| {}×{} | {} | {} | {} | {} | {} | {:.2} |\n",
            r.nx,
            r.ny,
            r.integrator,
            tried.join(", "),
            r.dt.map_or("none".into(), |d| format!("{d:.3e}")),
            r.dt.map_or("—".into(), |d| format!("{:.0}", d / PAPER_DT)),
            r.wall_01_s
                .map_or("—".into(), |w| format!("{:.1}", w * 0.1 / timed_s)),
            r.clock_ghz
        ));
    }
    s
}

/// Table I with the semi-implicit integrator: the Appendix's relative L1
/// velocity errors of each coarse grid against the **explicit** finest grid
/// (512×256 at Δt/2), for the explicit coarse runs at the paper's Δt and the
/// semi-implicit ones at `times` × it.
#[derive(Clone, Debug)]
pub struct TableOne {
    /// Comparison times (s).
    pub times_s: Vec<f64>,
    /// Per coarse grid: `(grid, explicit L1 per time, semi-implicit L1 per time)`.
    pub rows: Vec<([usize; 2], Vec<f64>, Vec<f64>)>,
    /// The semi-implicit Δt (s).
    pub dt: f64,
    /// Wall time of the whole study (s).
    pub wall_s: f64,
}

/// A velocity field `(u, v)` (cm/s, grid order).
type Field = (Vec<f64>, Vec<f64>);

/// The velocity fields of `appendix-convergence` on `grid` with
/// `integrator` at `dt`, at `times` (each a whole number of steps).
fn fields_at(
    grid: [usize; 2],
    integrator: &str,
    dt: f64,
    times: &[f64],
) -> Result<Vec<Field>, String> {
    let end = *times.last().expect("times");
    let sc = Scenario::load(
        "appendix-convergence",
        &[
            format!("domain.nx={}", grid[0]),
            format!("domain.ny={}", grid[1]),
            format!("time.dt_s={dt:e}"),
            format!("time.integrator=\"{integrator}\""),
            format!("time.end_s={end:e}"),
        ],
    )
    .map_err(|e| e.to_string())?;
    let mut m = model(&sc)?;
    m.set_threads(Model::auto_threads(&m.params.grid, 2));
    let mut out = Vec::new();
    for &t in times {
        let n = (t / dt).round() as u64;
        while m.state.step < n {
            m.step().map_err(|e| e.to_string())?;
        }
        out.push((m.state.u.clone(), m.state.v.clone()));
    }
    Ok(out)
}

/// [`TableOne`]: `snapshots` times `interval_s` apart; the semi-implicit Δt
/// must divide `interval_s`.
pub fn table_one(times: f64, interval_s: f64, snapshots: usize) -> Result<TableOne, String> {
    let t0 = Instant::now();
    let ts: Vec<f64> = (1..=snapshots).map(|k| k as f64 * interval_s).collect();
    let finest = [512, 256];
    let reference = fields_at(finest, "explicit", 0.5 * PAPER_DT, &ts)?;
    let dt = times * PAPER_DT;
    let mut rows = Vec::new();
    for g in [[256, 128], [128, 64], [64, 32]] {
        let err = |fields: &[Field]| -> Vec<f64> {
            fields
                .iter()
                .zip(&reference)
                .map(|((u, v), (uf, vf))| {
                    crate::studies::convergence::relative_errors(g, (u, v), finest, (uf, vf)).0
                })
                .collect()
        };
        let ex = err(&fields_at(g, "explicit", PAPER_DT, &ts)?);
        let si = err(&fields_at(g, "semi-implicit", dt, &ts)?);
        rows.push((g, ex, si));
    }
    Ok(TableOne {
        times_s: ts,
        rows,
        dt,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The [`TableOne`] section of the report.
pub fn table_one_markdown(t: &TableOne) -> String {
    let mut s = format!(
        "\n## Table I against the explicit finest grid\n\nThe Appendix's `appendix-convergence` scenario, seed 1: relative L1 velocity errors (`E₁ = ‖u_f − u_N‖₁/‖u_f‖₁` on the coarse nodes, as docs/CONVERGENCE.md) against the **explicit** 512×256 run at Δt = 6.25e-7 s, of the explicit coarse runs at 1.25e-6 s and the semi-implicit ones at {:.3e} s ({:.0}×), at {} times {:.4e} s apart; wall time {:.0} s.\n\n| grid | integrator |",
        t.dt,
        t.dt / PAPER_DT,
        t.times_s.len(),
        t.times_s[0],
        t.wall_s
    );
    for k in 0..t.times_s.len() {
        s.push_str(&format!(" t{} |", k + 1));
    }
    s.push_str(" mean | semi / explicit |\n|---|---|");
    for _ in 0..t.times_s.len() + 2 {
        s.push_str("---|");
    }
    s.push('\n');
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    for (g, ex, si) in &t.rows {
        for (name, e) in [("explicit", ex), ("semi-implicit", si)] {
            s.push_str(&format!("| {}×{} | {name} |", g[0], g[1]));
            for x in e.iter() {
                s.push_str(&format!(" {x:.3} |"));
            }
            let r = if name == "explicit" {
                String::new()
            } else {
                format!("**{:.2}**", mean(si) / mean(ex))
            };
            s.push_str(&format!(" {:.3} | {r} |\n", mean(e)));
        }
    }
    s
}
