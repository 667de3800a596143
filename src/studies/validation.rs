//! The validation cases of SPEC §10 as functions that measure and return
//! numbers; `biofilm-ib validate` runs them and writes `docs/VALIDATION.md`,
//! the tests in `tests/` call the same functions and assert on them.

use crate::model::Model;
use crate::numerics::delta::{self as ib, DeltaKernel, KernelWeights, Scheme};
use crate::numerics::fluid::{self, FluidSolver};
use crate::numerics::grid::Grid;
use crate::scenario::{InitialCell, Scenario, WallSpec, UM};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// A small deterministic random stream for validation inputs.
pub fn test_rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

/// Taylor–Green vortex on `[0, 2π)²`, `n × n` nodes: the relative max-norm
/// error of the velocity at `t = 1` against
/// `u = −cos x sin y e^{−2νt}`, `v = sin x cos y e^{−2νt}`, with ν = 0.1,
/// ρ = 1 and Δt = 0.1 h² (so the first-order time error is O(h²) too).
pub fn taylor_green_error(n: usize) -> f64 {
    let l = 2.0 * std::f64::consts::PI;
    let grid = Grid::new(n, n, l, l);
    let (rho, mu) = (1.0, 0.1);
    let h = grid.hx;
    let t_end = 1.0;
    let steps = (t_end / (0.1 * h * h)).ceil() as usize;
    let dt = t_end / steps as f64;
    let mut solver = FluidSolver::new(grid, rho, mu, dt);
    let mut u = vec![0.0; grid.len()];
    let mut v = vec![0.0; grid.len()];
    let exact = |t: f64, u: &mut [f64], v: &mut [f64]| {
        let d = (-2.0 * mu / rho * t).exp();
        for j in 0..n {
            for i in 0..n {
                let [x, y] = grid.node(i, j);
                u[grid.idx(i, j)] = -x.cos() * y.sin() * d;
                v[grid.idx(i, j)] = x.sin() * y.cos() * d;
            }
        }
    };
    exact(0.0, &mut u, &mut v);
    let zero = vec![[0.0; 2]; grid.len()];
    for _ in 0..steps {
        solver.step(&mut u, &mut v, &zero);
    }
    let mut ue = vec![0.0; grid.len()];
    let mut ve = vec![0.0; grid.len()];
    exact(t_end, &mut ue, &mut ve);
    let mut err: f64 = 0.0;
    let mut mag: f64 = 0.0;
    for k in 0..grid.len() {
        err = err.max((u[k] - ue[k]).abs()).max((v[k] - ve[k]).abs());
        mag = mag.max(ue[k].abs()).max(ve[k].abs());
    }
    err / mag
}

/// Projects a random field on an `nx × ny` grid and returns
/// `max|D₀·u| · h / max|u|`, the divergence left relative to the field's
/// own difference scale.
pub fn projection_divergence(nx: usize, ny: usize, seed: u64) -> f64 {
    let grid = Grid::new(nx, ny, 1.0, ny as f64 / nx as f64 * 1.3);
    let mut rng = test_rng(seed);
    let mut u: Vec<f64> = (0..grid.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut v: Vec<f64> = (0..grid.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut solver = FluidSolver::new(grid, 1.0, 1.0, 1.0);
    solver.project(&mut u, &mut v);
    let mut div = vec![0.0; grid.len()];
    fluid::divergence(&grid, &u, &v, &mut div);
    let umax = u.iter().chain(&v).fold(0.0f64, |a, b| a.max(b.abs()));
    let dmax = div.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    dmax * grid.h() / umax
}

/// Spreading and interpolation of random forces at random points (some
/// outside the box, to exercise the wrap): returns the relative error of
/// total-force conservation and of the adjoint identity
/// `Σ (S f)·u hx hy = Σ f·(J u)`.
pub fn spread_interpolate_identities(kernel: DeltaKernel, seed: u64) -> (f64, f64) {
    let grid = Grid::new(24, 18, 3.0, 2.0);
    let mut rng = test_rng(seed);
    let np = 200;
    let pts: Vec<[f64; 2]> = (0..np)
        .map(|_| [rng.gen_range(-3.0..6.0), rng.gen_range(-2.0..4.0)])
        .collect();
    let f: Vec<[f64; 2]> = (0..np)
        .map(|_| [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)])
        .collect();
    let mut w = vec![KernelWeights::default(); np];
    ib::compute_weights(kernel, &grid, &pts, &mut w);
    let mut fd = vec![[0.0; 2]; grid.len()];
    ib::spread(&grid, &w, &f, &mut fd);
    let a = grid.cell_area();
    let total = [
        fd.iter().map(|g| g[0]).sum::<f64>() * a,
        fd.iter().map(|g| g[1]).sum::<f64>() * a,
    ];
    let want = f.iter().fold([0.0, 0.0], |s, g| [s[0] + g[0], s[1] + g[1]]);
    let scale = f.iter().map(|g| g[0].abs() + g[1].abs()).sum::<f64>();
    let cons = ((total[0] - want[0]).abs() + (total[1] - want[1]).abs()) / scale;
    let u: Vec<f64> = (0..grid.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let v: Vec<f64> = (0..grid.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let uv: Vec<[f64; 2]> = u.iter().zip(&v).map(|(&a, &b)| [a, b]).collect();
    let mut vel = vec![[0.0; 2]; np];
    ib::interpolate(&grid, &w, &uv, grid.nx, &mut vel);
    let lhs: f64 = (0..grid.len())
        .map(|k| fd[k][0] * u[k] + fd[k][1] * v[k])
        .sum::<f64>()
        * a;
    let rhs: f64 = f
        .iter()
        .zip(&vel)
        .map(|(g, q)| g[0] * q[0] + g[1] * q[1])
        .sum();
    let mag: f64 = f
        .iter()
        .zip(&vel)
        .map(|(g, q)| (g[0] * q[0]).abs() + (g[1] * q[1]).abs())
        .sum();
    (cons, (lhs - rhs).abs() / mag)
}

/// The paper's straight channel: walls at y = 10 and 30 µm in an
/// 80 × 40 µm box, body force `g` (dyn/cm³), no cells; the walls under
/// the grid kernel on every grid (a test of the IB method itself, whose
/// sharp-wall limit is plane Poiseuille flow).
pub fn channel_scenario(nx: usize, ny: usize, g: f64, end_s: f64) -> Scenario {
    let mut sc = Scenario::default();
    sc.fluid.delta_spreading = crate::scenario::Spreading::GridKernel;
    sc.domain.nx = nx;
    sc.domain.ny = ny;
    sc.time.end_s = end_s;
    sc.fluid.body_force_dyn_per_cm3 = g;
    sc.fluid.channel_point_um = Some([40.0, 20.0]);
    sc.output.interval_s = end_s;
    sc.motility.swimming = false;
    sc.walls = [10.0, 30.0]
        .iter()
        .map(|&y| WallSpec {
            vertices_um: vec![[0.0, y], [80.0, y]],
            points: 0,
            tether_modulus_dyn_per_cm3: crate::scenario::WALL_TETHER_MODULUS,
            stretch_modulus_dyn_per_cm: crate::scenario::WALL_STRETCH_MODULUS,
            substrate: Default::default(),
        })
        .collect();
    sc
}

/// Result of a Poiseuille run.
#[derive(Clone, Debug)]
pub struct Poiseuille {
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// Largest x velocity in the channel (µm/s).
    pub u_max_um_s: f64,
    /// `G H²/(8μ)` (µm/s).
    pub expected_um_s: f64,
    /// Relative L2 difference of the x-averaged profile inside the channel
    /// from the analytic parabola.
    pub profile_error: f64,
    /// Largest wall-point displacement from its anchor (µm).
    pub wall_displacement_um: f64,
    /// Relative change of u_max over the last 10 % of the run (steadiness).
    pub unsteadiness: f64,
}

/// Runs the empty channel to steady state and compares with plane Poiseuille
/// flow `u = G/(2μ) (y − 10 µm)(30 µm − y)`.
pub fn poiseuille(nx: usize, ny: usize, g: f64, end_s: f64) -> Poiseuille {
    poiseuille_run(channel_scenario(nx, ny, g, end_s))
}

/// [`poiseuille`] with the walls meeting the grid as `spreading` says
/// (the `channel-flow` preset's default is the fixed-width delta).
pub fn channel_flow(
    nx: usize,
    ny: usize,
    g: f64,
    end_s: f64,
    spreading: crate::scenario::Spreading,
) -> Poiseuille {
    let mut sc = channel_scenario(nx, ny, g, end_s);
    sc.fluid.delta_spreading = spreading;
    poiseuille_run(sc)
}

/// [`poiseuille`] with `scheme` ([`use_scheme`]).
pub fn poiseuille_scheme(nx: usize, ny: usize, g: f64, end_s: f64, scheme: Scheme) -> Poiseuille {
    let mut sc = channel_scenario(nx, ny, g, end_s);
    use_scheme(&mut sc, scheme);
    poiseuille_run(sc)
}

fn poiseuille_run(sc: Scenario) -> Poiseuille {
    let (nx, ny, g) = (sc.domain.nx, sc.domain.ny, sc.fluid.body_force_dyn_per_cm3);
    let mut model = Model::from_scenario(&sc).expect("valid channel scenario");
    let end = sc.end_step();
    let probe = end - end / 10;
    let mut u_probe = 0.0;
    for _ in 0..end {
        model.step().expect("Poiseuille run is stable");
        if model.state.step == probe {
            u_probe = channel_profile(&model).1;
        }
    }
    let (profile, u_max) = channel_profile(&model);
    let mu = sc.fluid.viscosity_g_cm_s;
    let (y0, y1) = (10.0 * UM, 30.0 * UM);
    let grid = model.params.grid;
    let (mut num, mut den) = (0.0, 0.0);
    for (j, &u) in profile.iter().enumerate() {
        let y = j as f64 * grid.hy;
        if y > y0 && y < y1 {
            let ue = g / (2.0 * mu) * (y - y0) * (y1 - y);
            num += (u - ue) * (u - ue);
            den += ue * ue;
        }
    }
    Poiseuille {
        nx,
        ny,
        u_max_um_s: u_max / UM,
        expected_um_s: g * (y1 - y0).powi(2) / (8.0 * mu) / UM,
        profile_error: (num / den).sqrt(),
        wall_displacement_um: model
            .state
            .walls
            .iter()
            .map(|w| w.max_displacement())
            .fold(0.0, f64::max)
            / UM,
        unsteadiness: ((u_max - u_probe) / u_max).abs(),
    }
}

/// The x-averaged u profile (cm/s, one value per row) and its maximum.
pub fn channel_profile(model: &Model) -> (Vec<f64>, f64) {
    let g = model.params.grid;
    let prof: Vec<f64> = (0..g.ny)
        .map(|j| model.state.u[j * g.nx..(j + 1) * g.nx].iter().sum::<f64>() / g.nx as f64)
        .collect();
    let m = prof.iter().cloned().fold(f64::MIN, f64::max);
    (prof, m)
}

/// A single cell of radius 0.5 µm placed in a scenario.
pub fn cell_at(x_um: f64, y_um: f64) -> InitialCell {
    InitialCell {
        center_um: [x_um, y_um],
        aspect: 1.0,
        angle_deg: 0.0,
        swim_direction_deg: None,
        grows: true,
    }
}

/// Result of the ring-at-rest case.
#[derive(Clone, Debug)]
pub struct AtRest {
    /// Largest displacement of a ring point (cm).
    pub max_displacement: f64,
    /// Largest fluid speed at the end (cm/s).
    pub max_speed: f64,
    /// Ring radius (cm).
    pub radius: f64,
}

/// A ring in its stress-free shape between the paper's walls, no body
/// force: nothing should move. Steps 400 times.
pub fn ring_at_rest(nx: usize, ny: usize) -> AtRest {
    ring_at_rest_with(nx, ny, Scheme::Standard)
}

/// Sets `fluid.scheme`, with the divergence-free scheme's footprint (the
/// grid kernel) when it is chosen.
pub fn use_scheme(sc: &mut Scenario, scheme: Scheme) {
    sc.fluid.scheme = scheme;
    if scheme == Scheme::DivergenceFree {
        sc.fluid.delta_spreading = crate::scenario::Spreading::GridKernel;
    }
}

/// [`ring_at_rest`] with `scheme` ([`use_scheme`]).
pub fn ring_at_rest_with(nx: usize, ny: usize, scheme: Scheme) -> AtRest {
    let mut sc = channel_scenario(nx, ny, 0.0, 400.0 * 1.25e-6);
    use_scheme(&mut sc, scheme);
    sc.initial_cells.push(cell_at(40.3, 20.2));
    sc.initial_cells.push(InitialCell {
        center_um: [20.0, 15.0],
        aspect: 1.0,
        angle_deg: 37.0,
        swim_direction_deg: None,
        grows: true,
    });
    let mut m = Model::from_scenario(&sc).expect("valid");
    let start: Vec<[f64; 2]> = m
        .state
        .cells
        .iter()
        .flat_map(|c| c.ring.points.clone())
        .collect();
    for _ in 0..sc.end_step() {
        m.step().expect("stable");
    }
    let end: Vec<[f64; 2]> = m
        .state
        .cells
        .iter()
        .flat_map(|c| c.ring.points.clone())
        .collect();
    let max_displacement = start
        .iter()
        .zip(&end)
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    AtRest {
        max_displacement,
        max_speed: m.max_fluid_speed().0,
        radius: m.params.cell_radius,
    }
}

/// Result of the uniform-flow case.
#[derive(Clone, Debug)]
pub struct Carried {
    /// |centroid displacement − U t| / |U t|.
    pub displacement_error: f64,
    /// Largest change of a point's position relative to the centroid (cm).
    pub shape_change: f64,
    /// Ring radius (cm).
    pub radius: f64,
}

/// A ring in a uniform flow U = (200, 100) µm/s in a periodic box without
/// walls: it must be carried at U without deforming (the mean mode is exact
/// and the kernel weights sum to one). 400 steps of 1.25 µs.
pub fn ring_in_uniform_flow(n: usize) -> Carried {
    ring_in_uniform_flow_with(n, Scheme::Standard)
}

/// [`ring_in_uniform_flow`] with `scheme` ([`use_scheme`]).
pub fn ring_in_uniform_flow_with(n: usize, scheme: Scheme) -> Carried {
    let mut sc = Scenario {
        domain: crate::scenario::DomainSection {
            length_x_um: 20.0,
            length_y_um: 20.0,
            nx: n,
            ny: n,
        },
        ..Default::default()
    };
    sc.fluid.initial_velocity_um_s = [200.0, 100.0];
    use_scheme(&mut sc, scheme);
    sc.motility.swimming = false;
    sc.time.end_s = 400.0 * sc.time.dt_s;
    sc.initial_cells.push(InitialCell {
        center_um: [9.7, 10.2],
        aspect: 1.0,
        angle_deg: 11.0,
        swim_direction_deg: None,
        grows: true,
    });
    let mut m = Model::from_scenario(&sc).expect("valid");
    let c0 = m.state.cells[0].ring.centroid();
    let rel0: Vec<[f64; 2]> = m.state.cells[0]
        .ring
        .points
        .iter()
        .map(|p| [p[0] - c0[0], p[1] - c0[1]])
        .collect();
    for _ in 0..sc.end_step() {
        m.step().expect("stable");
    }
    let t = m.time();
    let ring = &m.state.cells[0].ring;
    let c1 = ring.centroid();
    let want = [200.0 * UM * t, 100.0 * UM * t];
    let got = m.params.grid.min_image(c0, c1);
    let err =
        ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt() / (want[0].hypot(want[1]));
    let shape_change = ring
        .points
        .iter()
        .zip(&rel0)
        .map(|(p, r)| ((p[0] - c1[0] - r[0]).powi(2) + (p[1] - c1[1] - r[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    Carried {
        displacement_error: err,
        shape_change,
        radius: m.params.cell_radius,
    }
}

/// Result of the ellipse relaxation at one grid.
#[derive(Clone, Debug)]
pub struct Relaxation {
    /// Grid nodes per side.
    pub n: usize,
    /// Points on the ring.
    pub points: usize,
    /// Relative enclosed-area change over the run, (A_end − A₀)/A₀.
    pub area_change: f64,
    /// Largest over smallest distance of a point from the centroid, at the end.
    pub final_aspect: f64,
    /// The same at the start.
    pub initial_aspect: f64,
}

/// The `ellipse-relaxation` preset on an `n × n` grid.
pub fn ellipse_relaxation(n: usize) -> Relaxation {
    ellipse_relaxation_with(n, Scheme::Standard)
}

/// [`ellipse_relaxation`] with `scheme` ([`use_scheme`]).
pub fn ellipse_relaxation_with(n: usize, scheme: Scheme) -> Relaxation {
    let mut sc = Scenario::load(
        "ellipse-relaxation",
        &[format!("domain.nx={n}"), format!("domain.ny={n}")],
    )
    .expect("preset is valid");
    use_scheme(&mut sc, scheme);
    let mut m = Model::from_scenario(&sc).expect("valid");
    let aspect = |r: &crate::model::structure::Ring| r.aspect_ratio();
    let a0 = m.state.cells[0].ring.area();
    let initial_aspect = aspect(&m.state.cells[0].ring);
    for _ in 0..sc.end_step() {
        m.step().expect("stable");
    }
    let ring = &m.state.cells[0].ring;
    Relaxation {
        n,
        points: ring.len(),
        area_change: (ring.area() - a0) / a0,
        final_aspect: aspect(ring),
        initial_aspect,
    }
}

/// One row of `docs/VALIDATION.md`.
#[derive(Clone, Debug)]
pub struct CaseRow {
    /// Case name.
    pub case: String,
    /// Grid (and any other size).
    pub grid: String,
    /// What is expected, with the tolerance.
    pub expected: String,
    /// What was measured.
    pub measured: String,
    /// Within tolerance.
    pub pass: bool,
}

fn row(case: &str, grid: String, expected: String, measured: String, pass: bool) -> CaseRow {
    CaseRow {
        case: case.into(),
        grid,
        expected,
        measured,
        pass,
    }
}

/// The body force of the `channel-flow` preset (dyn/cm³).
pub fn preset_body_force() -> f64 {
    Scenario::load("channel-flow", &[])
        .expect("preset is valid")
        .fluid
        .body_force_dyn_per_cm3
}

/// A validation case: its name (for `validate --case` and the progress
/// line) and the function that runs it and returns its rows.
#[derive(Clone, Copy)]
pub struct Case {
    /// Name, e.g. "Poiseuille".
    pub name: &'static str,
    /// Runs the case.
    pub run: fn() -> Vec<CaseRow>,
}

/// Every fast validation case, in the order of docs/VALIDATION.md: the
/// registry that `validate` and `tests/validation_cases.rs` iterate.
pub const CASES: &[Case] = &[
    Case {
        name: "Taylor–Green decay",
        run: case_taylor_green_decay,
    },
    Case {
        name: "projection",
        run: case_projection,
    },
    Case {
        name: "spreading and interpolation",
        run: case_spreading_and_interpolation,
    },
    Case {
        name: "Poiseuille",
        run: case_poiseuille,
    },
    Case {
        name: "channel-flow calibration",
        run: case_channel_flow_calibration,
    },
    Case {
        name: "channel flow under refinement",
        run: case_channel_flow_under_refinement,
    },
    Case {
        name: "ring at rest",
        run: case_ring_at_rest,
    },
    Case {
        name: "ring in uniform flow",
        run: case_ring_in_uniform_flow,
    },
    Case {
        name: "ellipse relaxation",
        run: case_ellipse_relaxation,
    },
    Case {
        name: "growth: a lone cell",
        run: case_growth_lone_cell,
    },
    Case {
        name: "peer ellipse",
        run: case_peer_ellipse,
    },
    Case {
        name: "divergence-free scheme",
        run: case_divergence_free_scheme,
    },
    Case {
        name: "lone swimmer",
        run: case_lone_swimmer,
    },
    Case {
        name: "lone swimmer under refinement",
        run: case_lone_swimmer_under_refinement,
    },
    Case {
        name: "swimming forces",
        run: case_swimming_forces,
    },
    Case {
        name: "run-and-tumble statistics",
        run: case_run_and_tumble_statistics,
    },
    Case {
        name: "links",
        run: case_links,
    },
    Case {
        name: "substrate",
        run: case_substrate,
    },
];

/// Runs every fast validation case, calling `progress` with each case's
/// name before it starts.
pub fn run_all(progress: &mut dyn FnMut(&str)) -> Vec<CaseRow> {
    run_cases(CASES, progress)
}

/// Runs `cases` in turn, calling `progress` with each name first.
pub fn run_cases(cases: &[Case], progress: &mut dyn FnMut(&str)) -> Vec<CaseRow> {
    let mut rows = Vec::new();
    for c in cases {
        progress(c.name);
        rows.extend((c.run)());
    }
    rows
}

/// The validation case "Taylor–Green decay".
fn case_taylor_green_decay() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let ns = [16, 32, 64, 128];
    let errs: Vec<f64> = ns.iter().map(|&n| taylor_green_error(n)).collect();
    for k in 1..ns.len() {
        let ratio = errs[k - 1] / errs[k];
        rows.push(row(
            "Taylor–Green decay, error ratio per halving of h (Δt ∝ h²)",
            format!("{0}² → {1}²", ns[k - 1], ns[k]),
            "≥ 3.5 (second order: 4)".into(),
            format!(
                "{ratio:.3} (max-norm errors {:.3e} → {:.3e})",
                errs[k - 1],
                errs[k]
            ),
            ratio >= 3.5,
        ));
    }
    rows
}

/// The validation case "projection".
fn case_projection() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    for (nx, ny) in [(32, 16), (33, 17), (128, 64)] {
        let d = projection_divergence(nx, ny, 7);
        rows.push(row(
            "Projected random field: max|D₀·u|·h / max|u|",
            format!("{nx}×{ny}"),
            "≤ 1e-10".into(),
            format!("{d:.2e}"),
            d <= 1e-10,
        ));
    }
    rows
}

/// The validation case "spreading and interpolation".
fn case_spreading_and_interpolation() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    for kernel in DeltaKernel::ALL {
        let (cons, adj) = spread_interpolate_identities(kernel, 3);
        rows.push(row(
            &format!("Spreading conserves total force ({kernel:?} kernel), relative error"),
            "24×18, 200 points".into(),
            "≤ 1e-12".into(),
            format!("{cons:.2e}"),
            cons <= 1e-12,
        ));
        rows.push(row(
            &format!(
                "Spreading is the adjoint of interpolation ({kernel:?} kernel), relative error"
            ),
            "24×18, 200 points".into(),
            "≤ 1e-12".into(),
            format!("{adj:.2e}"),
            adj <= 1e-12,
        ));
    }
    rows
}

/// The validation case "Poiseuille".
fn case_poiseuille() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let grids = [(64, 32), (128, 64), (256, 128)];
    let pois: Vec<Poiseuille> = grids
        .iter()
        .map(|&(nx, ny)| poiseuille(nx, ny, 2000.0, 1.5e-3))
        .collect();
    for (k, p) in pois.iter().enumerate() {
        let e = (p.u_max_um_s - p.expected_um_s).abs() / p.expected_um_s;
        let falling = k == 0 || {
            let q = &pois[k - 1];
            e < (q.u_max_um_s - q.expected_um_s).abs() / q.expected_um_s
                && p.profile_error < q.profile_error
        };
        let within = if p.nx == 128 { e <= 0.05 } else { true };
        rows.push(row(
            "Poiseuille between tethered walls, G = 2000 dyn/cm³: u_max vs GH²/(8μ); profile L2 error",
            format!("{}×{}", p.nx, p.ny),
            format!(
                "{:.1} µm/s{}; errors falling with refinement",
                p.expected_um_s,
                if p.nx == 128 { ", within 5 %" } else { "" }
            ),
            format!(
                "{:.2} µm/s ({:+.2} %); profile error {:.2} %; steady to {:.1e}",
                p.u_max_um_s,
                100.0 * (p.u_max_um_s - p.expected_um_s) / p.expected_um_s,
                100.0 * p.profile_error,
                p.unsteadiness
            ),
            within && falling && p.unsteadiness < 1e-6,
        ));
    }
    rows
}

/// The validation case "channel-flow calibration".
fn case_channel_flow_calibration() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let g = preset_body_force();
    let cal = poiseuille(128, 64, g, 1.5e-3);
    let e = (cal.u_max_um_s - 1000.0).abs() / 1000.0;
    rows.push(row(
        &format!("channel-flow preset, G = {g} dyn/cm³: u_max (paper §4.1.1: ≈ 1000 µm/s)"),
        "128×64".into(),
        "1000 µm/s within 1 %".into(),
        format!("{:.2} µm/s", cal.u_max_um_s),
        e <= 0.01,
    ));
    rows
}

/// The validation case "channel flow under refinement".
fn case_channel_flow_under_refinement() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let g = preset_body_force();
    let cal_fixed = channel_flow(128, 64, g, 1.5e-3, crate::scenario::Spreading::FixedWidth);
    for (nx, ny) in [(256, 128), (512, 256)] {
        let p = channel_flow(nx, ny, g, 1.5e-3, crate::scenario::Spreading::FixedWidth);
        let d = p.u_max_um_s / cal_fixed.u_max_um_s - 1.0;
        rows.push(row(
            &format!("channel-flow preset (fixed-width delta, walls over 2.5 µm), G = {g} dyn/cm³: u_max against 128×64 ({:.2} µm/s)", cal_fixed.u_max_um_s),
            format!("{nx}×{ny}"),
            "within 1 % of 128×64".into(),
            format!("{:.2} µm/s ({:+.2} %)", p.u_max_um_s, 100.0 * d),
            d.abs() <= 0.01,
        ));
    }
    rows
}

/// The validation case "ring at rest".
fn case_ring_at_rest() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let r = ring_at_rest(128, 64);
    rows.push(row(
        "Ring at rest between walls stays at rest (400 steps): max point displacement / R",
        "128×64".into(),
        "≤ 1e-9".into(),
        format!(
            "{:.2e} (max fluid speed {:.2e} µm/s)",
            r.max_displacement / r.radius,
            r.max_speed / UM
        ),
        r.max_displacement / r.radius <= 1e-9,
    ));
    rows
}

/// The validation case "growth: a lone cell" (issue 20): the ring's area
/// doubles in ln 2/μ, the cell divides at its threshold into two halves,
/// an inert neighbour keeps its area, the net source is zero, on two grids
/// and for a rod.
fn case_growth_lone_cell() -> Vec<CaseRow> {
    use crate::model::growth::GrowthShape;
    let mut rows = Vec::new();
    for (nx, ny, shape, name) in [
        (64, 32, GrowthShape::Isotropic, "isotropic"),
        (128, 64, GrowthShape::Isotropic, "isotropic"),
        (64, 32, GrowthShape::Rod, "rod"),
    ] {
        let c = crate::studies::growth::single_cell(nx, ny, shape, 0.6);
        let err = (c.doubling_h - c.expected_h).abs() / c.expected_h;
        rows.push(row(
            "A lone attached cell at c = 1 (growth-single-cell): doubling time of its ring's area against ln 2/μ; daughters against half the parent; an inert neighbour's area over a doubling; net fluid source",
            format!("{nx}×{ny}, {name}"),
            "≤ 2 %; ≤ 2 %; ≤ 0.5 %; ≤ 1e-11 of the peak".into(),
            format!(
                "{:.4} h vs {:.4} h ({:+.2} %); {:.3} %; {:.3} %; {:.1e}",
                c.doubling_h,
                c.expected_h,
                100.0 * (c.doubling_h / c.expected_h - 1.0),
                100.0 * c.daughters_error,
                100.0 * c.neighbour_drift,
                c.net_source
            ),
            err <= 0.02
                && c.daughters_error <= 0.02
                && c.neighbour_drift <= 0.005
                && c.net_source <= 1e-11
                && c.threshold_before < 1.0
                && c.threshold_after >= 1.0,
        ));
    }
    rows
}

/// The validation case "ring in uniform flow".
fn case_ring_in_uniform_flow() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let c = ring_in_uniform_flow(64);
    rows.push(row(
        "Ring carried by a uniform flow (400 steps): centroid error / (U t); shape change / R",
        "64×64".into(),
        "both ≤ 1e-9".into(),
        format!(
            "{:.2e}; {:.2e}",
            c.displacement_error,
            c.shape_change / c.radius
        ),
        c.displacement_error <= 1e-9 && c.shape_change / c.radius <= 1e-9,
    ));
    rows
}

/// The validation case "ellipse relaxation".
fn case_ellipse_relaxation() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let rel: Vec<Relaxation> = [32, 64, 128]
        .iter()
        .map(|&n| ellipse_relaxation(n))
        .collect();
    for (k, r) in rel.iter().enumerate() {
        let falling = k == 0 || r.area_change.abs() < rel[k - 1].area_change.abs();
        rows.push(row(
            "Ellipse relaxation (aspect 1.5 → circle, 0.5 ms): |ΔA/A| and final aspect",
            format!("{0}×{0}, {1} ring points", r.n, r.points),
            "aspect ≤ 1.02; |ΔA/A| ≤ 1 % and falling with refinement (a soft ring over 0.5 ms: not the peer's case, for which see the next rows)"
                .into(),
            format!(
                "|ΔA/A| = {:.3} %; aspect {:.3} → {:.4}",
                100.0 * r.area_change.abs(),
                r.initial_aspect,
                r.final_aspect
            ),
            r.final_aspect <= 1.02 && r.area_change.abs() <= 0.01 && falling,
        ));
    }
    for (r, s) in [32, 64, 128]
        .iter()
        .map(|&n| ellipse_relaxation_with(n, Scheme::DivergenceFree))
        .zip(&rel)
    {
        rows.push(row(
            "Ellipse relaxation (the same), divergence-free scheme: |ΔA/A| and final aspect, beside the standard scheme's",
            format!("{0}×{0}, {1} ring points", r.n, r.points),
            "aspect ≤ 1.02 and within 1 % of the standard scheme's; |ΔA/A| ≤ 0.1 % and below the standard scheme's".into(),
            format!(
                "|ΔA/A| = {:.4} % (standard {:.3} %); aspect {:.3} → {:.4} (standard {:.4})",
                100.0 * r.area_change.abs(),
                100.0 * s.area_change.abs(),
                r.initial_aspect,
                r.final_aspect,
                s.final_aspect
            ),
            r.final_aspect <= 1.02
                && (r.final_aspect / s.final_aspect - 1.0).abs() <= 0.01
                && r.area_change.abs() <= 0.001
                && r.area_change.abs() < s.area_change.abs(),
        ));
    }
    rows
}

/// The `peer-ellipse` preset run to its end (t = 1.45 s).
#[derive(Clone, Debug)]
pub struct PeerEllipse {
    /// Grid nodes per side.
    pub n: usize,
    /// `(A_end − A₀)/A₀`.
    pub area_change: f64,
    /// Largest `|A(t) − A₀|/A₀` over the run.
    pub worst_area_change: f64,
    /// Aspect ratio at the end.
    pub final_aspect: f64,
    /// The aspect ratio's local maxima `(t s, aspect)`, every step
    /// sampled: the relaxation's envelope and period.
    pub peaks: Vec<(f64, f64)>,
}

/// The `peer-ellipse` preset (the pyIB2d comparison of issue 19) on an
/// `n × n` grid with 2n ring points, with `scheme` and time step `dt_s`
/// (the preset's 2.5e-4 s when `None`).
pub fn peer_ellipse(n: usize, scheme: Scheme, dt_s: Option<f64>) -> PeerEllipse {
    let mut sets = vec![
        format!("domain.nx={n}"),
        format!("domain.ny={n}"),
        format!("cells.points={}", 2 * n),
    ];
    if let Some(dt) = dt_s {
        sets.push(format!("time.dt_s={dt}"));
    }
    let mut sc = Scenario::load("peer-ellipse", &sets).expect("preset is valid");
    use_scheme(&mut sc, scheme);
    let mut m = Model::from_scenario(&sc).expect("valid");
    let a0 = m.state.cells[0].ring.area();
    let mut worst: f64 = 0.0;
    let (mut peaks, mut prev) = (Vec::new(), [f64::NAN; 2]);
    for _ in 0..sc.end_step() {
        m.step().expect("the peer's ellipse is stable");
        let ring = &m.state.cells[0].ring;
        worst = worst.max((ring.area() / a0 - 1.0).abs());
        let ar = ring.aspect_ratio();
        // prev[1] a local maximum: above both neighbours
        if prev[1] > prev[0] && prev[1] >= ar {
            peaks.push(((m.state.step - 1) as f64 * sc.time.dt_s, prev[1]));
        }
        prev = [prev[1], ar];
    }
    let ring = &m.state.cells[0].ring;
    PeerEllipse {
        n,
        area_change: ring.area() / a0 - 1.0,
        worst_area_change: worst,
        final_aspect: ring.aspect_ratio(),
        peaks,
    }
}

/// The validation case "peer ellipse": the pyIB2d comparison's ellipse
/// with the paper's collocated scheme, beside the peer's published area
/// loss on the same grids. A measurement: it passes when the loss falls
/// under refinement (the divergence-free scheme's rows follow).
fn case_peer_ellipse() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let peer = [(32, 25.3), (64, 17.8), (128, 11.5)];
    let mut last = f64::INFINITY;
    for (n, peer_loss) in peer {
        let r = peer_ellipse(n, Scheme::Standard, None);
        let falling = r.area_change.abs() < last;
        last = r.area_change.abs();
        rows.push(row(
            "Peer ellipse (pyIB2d's case: unit box, Peskin 4-point, 0.4 × 0.2, t = 1.45 s), standard scheme: ΔA/A",
            format!("{n}×{n}, {} ring points", 2 * n),
            format!("|ΔA/A| falling with refinement (pyIB2d: −{peer_loss} %)"),
            format!(
                "ΔA/A = {:+.2} %; final aspect {:.3}",
                100.0 * r.area_change,
                r.final_aspect
            ),
            falling,
        ));
    }
    rows
}

/// The interpolation of the Taylor–Green field `u = −cos x sin y`,
/// `v = sin x cos y` on `[0, 2π)²` (`n × n` nodes; exactly `D₀`-divergence-free
/// when sampled) at 256 random points with `scheme` and Peskin's
/// four-point kernel: `(max |U − u(X)| / max |u|, max |∇·U| h / max |u|)`,
/// the divergence by centred differences of `U` over ±1e-4 h.
pub fn interpolated_taylor_green(n: usize, scheme: Scheme, kernel: DeltaKernel) -> (f64, f64) {
    let l = 2.0 * std::f64::consts::PI;
    let grid = Grid::new(n, n, l, l);
    let mut uv = vec![[0.0; 2]; grid.len()];
    for j in 0..n {
        for i in 0..n {
            let [x, y] = grid.node(i, j);
            uv[j * n + i] = [-x.cos() * y.sin(), x.sin() * y.cos()];
        }
    }
    let at = |p: [f64; 2]| -> [f64; 2] {
        let w = [KernelWeights::compute(kernel, &grid, p)];
        let mut vel = [[0.0; 2]];
        match scheme {
            Scheme::Standard => ib::interpolate(&grid, &w, &uv, n, &mut vel),
            Scheme::DivergenceFree => {
                let pair = [ib::PairWeights::compute(kernel, &grid, p)];
                ib::interpolate_divergence_free(&grid, &pair, &uv, n, &mut vel);
            }
        }
        vel[0]
    };
    let mut rng = test_rng(19);
    let (mut err, mut div): (f64, f64) = (0.0, 0.0);
    let e = 1e-4 * grid.hx;
    for _ in 0..256 {
        let p = [rng.gen_range(0.0..l), rng.gen_range(0.0..l)];
        let u = at(p);
        let exact = [-p[0].cos() * p[1].sin(), p[0].sin() * p[1].cos()];
        err = err.max((u[0] - exact[0]).hypot(u[1] - exact[1]));
        let d = (at([p[0] + e, p[1]])[0] - at([p[0] - e, p[1]])[0] + at([p[0], p[1] + e])[1]
            - at([p[0], p[1] - e])[1])
            / (2.0 * e);
        div = div.max(d.abs() * grid.hx);
    }
    (err, div)
}

/// The validation case "divergence-free scheme": `fluid.scheme =
/// "divergence-free"` (Peskin's four-point kernel, grid kernel) on the
/// peer's ellipse beside the standard scheme with the same kernel, and on
/// the cases the standard scheme passes.
fn case_divergence_free_scheme() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let (std_s, div_s) = (Scheme::Standard, Scheme::DivergenceFree);
    // Interpolation of an exactly divergence-free field.
    type Pair = (f64, f64);
    let tg: Vec<(usize, Pair, Pair)> = [16, 32, 64]
        .iter()
        .map(|&n| {
            let k = DeltaKernel::Cosine;
            let (a, b) = (
                interpolated_taylor_green(n, std_s, k),
                interpolated_taylor_green(n, div_s, k),
            );
            (n, a, b)
        })
        .collect();
    for k in 0..tg.len() {
        let (n, st, dv) = tg[k];
        let ratio = (k > 0).then(|| tg[k - 1].2 .0 / dv.0);
        rows.push(row(
            "Taylor–Green field interpolated at 256 random points (cosine kernel): divergence-free scheme's max error and max |∇·U|·h, beside the standard scheme's",
            format!("{n}²"),
            "|∇·U|·h ≤ 1e-9 (exactly divergence-free; the standard scheme's ∇·U does not vanish under refinement); error falling at least linearly".into(),
            format!(
                "error {:.2e}{}, |∇·U|·h {:.1e}; standard: error {:.2e}, |∇·U|·h {:.1e}",
                dv.0,
                ratio.map_or(String::new(), |r| format!(" (÷{r:.2} per halving)")),
                dv.1,
                st.0,
                st.1
            ),
            dv.1 <= 1e-9 && ratio.is_none_or(|r| r >= 1.8),
        ));
    }
    // The peer's ellipse with both schemes.
    let std_runs: Vec<PeerEllipse> = [64, 128]
        .iter()
        .map(|&n| peer_ellipse(n, std_s, None))
        .collect();
    let div_runs: Vec<PeerEllipse> = [32, 64, 128]
        .iter()
        .map(|&n| peer_ellipse(n, div_s, None))
        .collect();
    for r in &div_runs {
        let std_r = std_runs.iter().find(|s| s.n == r.n);
        let target = r.n >= 64;
        rows.push(row(
            "Peer ellipse (pyIB2d's case), divergence-free scheme: ΔA/A at t = 1.45 s and the largest |ΔA/A| on the way",
            format!("{0}×{0}, {1} ring points", r.n, 2 * r.n),
            if target {
                "|ΔA/A| ≤ 1 % (pyIB2d: 17.8 % at 64², 11.5 % at 128²)".into()
            } else {
                "reported".into()
            },
            format!(
                "ΔA/A = {:+.3} % (largest {:.3} %){}",
                100.0 * r.area_change,
                100.0 * r.worst_area_change,
                std_r.map_or(String::new(), |s| format!(
                    "; standard scheme {:+.2} %",
                    100.0 * s.area_change
                ))
            ),
            !target || r.worst_area_change <= 0.01,
        ));
    }
    // What is left is the forward Euler step's O(Δt) error: refine Δt with h
    // (64² at the preset's 2.5e-4 s is the run above).
    let mut scaled = vec![div_runs[1].clone()];
    scaled.extend(
        [(128, 1.25e-4), (256, 6.25e-5)]
            .iter()
            .map(|&(n, dt)| peer_ellipse(n, div_s, Some(dt))),
    );
    for k in 1..scaled.len() {
        let (a, b) = (&scaled[k - 1], &scaled[k]);
        let ratio = a.worst_area_change / b.worst_area_change;
        rows.push(row(
            "Peer ellipse, divergence-free scheme, Δt ∝ h (2.5e-4 s at 64²): largest |ΔA/A|, ratio per halving of h and Δt",
            format!("{0}² → {1}²", a.n, b.n),
            "ratio ≥ 1.6 (the remaining loss is the O(Δt) error of the explicit step)".into(),
            format!(
                "{:.3} % → {:.3} % (÷{ratio:.2})",
                100.0 * a.worst_area_change,
                100.0 * b.worst_area_change
            ),
            ratio >= 1.6,
        ));
    }
    // The aspect ratio's relaxation, scheme against scheme.
    for (s, d) in std_runs.iter().zip(div_runs.iter().filter(|d| d.n >= 64)) {
        let k = s.peaks.len().min(d.peaks.len()).min(3);
        if k < 3 {
            rows.push(row(
                "Peer ellipse: the aspect ratio's first three maxima and their spacing, divergence-free against standard scheme",
                format!("{0}×{0}", s.n),
                "maxima and spacing within 2 %".into(),
                format!("only {k} maxima found"),
                false,
            ));
            continue;
        }
        let worst = (0..k)
            .map(|i| (d.peaks[i].1 / s.peaks[i].1 - 1.0).abs())
            .fold(0.0, f64::max);
        let period = |p: &[(f64, f64)]| (p[k - 1].0 - p[0].0) / (k - 1) as f64;
        let (ps, pd) = (period(&s.peaks), period(&d.peaks));
        let fmt = |p: &[(f64, f64)]| {
            p[..k]
                .iter()
                .map(|(t, a)| format!("{a:.3} at {t:.3} s"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        rows.push(row(
            "Peer ellipse: the aspect ratio's first three maxima and their spacing, divergence-free against standard scheme",
            format!("{0}×{0}", s.n),
            "maxima and spacing within 2 %".into(),
            format!(
                "divergence-free {}; standard {}; spacing {pd:.4} s vs {ps:.4} s",
                fmt(&d.peaks),
                fmt(&s.peaks)
            ),
            worst <= 0.02 && (pd / ps - 1.0).abs() <= 0.02,
        ));
    }
    // The cases the standard scheme passes.
    let g = 2000.0;
    let (ps, pd) = (
        poiseuille_scheme(128, 64, g, 1.5e-3, std_s),
        poiseuille_scheme(128, 64, g, 1.5e-3, div_s),
    );
    let e = |p: &Poiseuille| (p.u_max_um_s - p.expected_um_s) / p.expected_um_s;
    rows.push(row(
        "Poiseuille between tethered walls, G = 2000 dyn/cm³, divergence-free scheme: u_max vs GH²/(8μ)",
        "128×64".into(),
        format!("{:.1} µm/s within 5 %, steady", pd.expected_um_s),
        format!(
            "{:.2} µm/s ({:+.2} %), profile error {:.2} %; standard scheme: {:+.2} %",
            pd.u_max_um_s,
            100.0 * e(&pd),
            100.0 * pd.profile_error,
            100.0 * e(&ps)
        ),
        e(&pd).abs() <= 0.05 && pd.unsteadiness < 1e-6,
    ));
    let r = ring_at_rest_with(128, 64, div_s);
    rows.push(row(
        "Ring at rest between walls, divergence-free scheme (400 steps): max point displacement / R",
        "128×64".into(),
        "≤ 1e-9".into(),
        format!("{:.2e}", r.max_displacement / r.radius),
        r.max_displacement / r.radius <= 1e-9,
    ));
    let c = ring_in_uniform_flow_with(64, div_s);
    rows.push(row(
        "Ring carried by a uniform flow, divergence-free scheme (400 steps): centroid error / (U t); shape change / R",
        "64×64".into(),
        "both ≤ 1e-9".into(),
        format!("{:.2e}; {:.2e}", c.displacement_error, c.shape_change / c.radius),
        c.displacement_error <= 1e-9 && c.shape_change / c.radius <= 1e-9,
    ));
    // The lone swimmer, against the standard scheme on the same grid (both
    // with the grid kernel): the cell (R = 0.8h at 128×64) is narrower than
    // the pair's six-node footprint, so the speeds differ where the cell is
    // under-resolved and meet under refinement.
    let mut gaps = Vec::new();
    for (nx, ny) in [(128, 64), (256, 128)] {
        let grid_kernel = crate::scenario::Spreading::GridKernel;
        let (ls, ld) = (
            lone_swimmer_with(nx, ny, 2, grid_kernel),
            lone_swimmer_scheme(nx, ny, 2, div_s),
        );
        let gap = ld.speed_um_s / ls.speed_um_s - 1.0;
        let closing = gaps.last().is_none_or(|&g: &f64| gap.abs() < g.abs());
        gaps.push(gap);
        rows.push(row(
            "Lone swimmer, divergence-free scheme (grid kernel, F_s unchanged): net speed along its axis over 2 whole periods, against the standard scheme on the same grid",
            format!("{nx}×{ny}"),
            "within 20 % of the standard scheme, the gap closing under refinement; lateral < 10 % of the speed".into(),
            format!(
                "{:.2} µm/s along, {:+.2} across; standard scheme {:.2} µm/s ({:+.1} %)",
                ld.speed_um_s,
                ld.lateral_um_s,
                ls.speed_um_s,
                100.0 * gap
            ),
            gap.abs() <= 0.2 && closing && ld.lateral_um_s.abs() < 0.1 * ld.speed_um_s,
        ));
    }
    rows
}

/// The validation case "lone swimmer".
fn case_lone_swimmer() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let ls = lone_swimmer(128, 64, 2);
    rows.push(row(
        &format!("Lone swimmer at the channel centre, no flow, no tumbling, F_s = {:.4e} dyn/cm: net speed along its axis over 2 whole periods", ls.swim_force),
        "128×64".into(),
        "70 µm/s ± 10 %; lateral < 10 % of it".into(),
        format!("{:.2} µm/s along, {:+.2} µm/s across", ls.speed_um_s, ls.lateral_um_s),
        (ls.speed_um_s - 70.0).abs() <= 7.0 && ls.lateral_um_s.abs() < 0.1 * ls.speed_um_s,
    ));
    rows
}

/// The validation case "lone swimmer under refinement".
fn case_lone_swimmer_under_refinement() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let width = crate::scenario::DELTA_WIDTH_UM;
    let mut fixed = Vec::new();
    for (nx, ny) in [(64, 32), (128, 64), (256, 128), (512, 256)] {
        let four_h = 4.0 * 80.0 / nx as f64;
        let ls = lone_swimmer(nx, ny, 2);
        let measured = format!(
            "{:.2} µm/s along, {:+.2} µm/s across",
            ls.speed_um_s, ls.lateral_um_s
        );
        if four_h > width * (1.0 + 1e-9) {
            // The width is below this grid's kernel: the grid kernel is used
            // (the cell, R = 0.5 µm, is unresolved at h = 1.25 µm), which is
            // the grid-kernel run bit for bit.
            let paper = lone_swimmer_with(nx, ny, 2, crate::scenario::Spreading::GridKernel);
            rows.push(row(
                &format!("Lone swimmer under refinement, fixed-width delta ({width} µm): 4h = {four_h} µm is wider than the delta, so the grid kernel is used (a warning is logged) and 70 µm/s is not expected"),
                format!("{nx}×{ny}"),
                "the grid-kernel run bit for bit".into(),
                format!("{measured}; grid kernel {:.2} µm/s", paper.speed_um_s),
                paper.speed_um_s.to_bits() == ls.speed_um_s.to_bits(),
            ));
            continue;
        }
        let ok = (ls.speed_um_s - 70.0).abs() <= 7.0 && ls.lateral_um_s.abs() < 0.1 * ls.speed_um_s;
        fixed.push((nx, ls.speed_um_s));
        rows.push(row(
            &format!("Lone swimmer under refinement, fixed-width delta ({width} µm, the default): net speed over 2 periods, F_s unchanged"),
            format!("{nx}×{ny}"),
            "70 µm/s ± 10 %; lateral < 10 % of it".into(),
            measured,
            ok,
        ));
    }
    let paper = lone_swimmer_with(256, 128, 2, crate::scenario::Spreading::GridKernel);
    let fixed256 = fixed.iter().find(|f| f.0 == 256).map_or(f64::NAN, |f| f.1);
    rows.push(row(
        "Lone swimmer with the paper's grid-kernel spreading (fluid.delta_spreading = \"grid-kernel\"): the speed changes with h, as the paper's method does",
        "256×128".into(),
        "differs from the fixed-width speed by > 10 %".into(),
        format!(
            "{:.2} µm/s along ({:+.1} % against the fixed-width {:.2})",
            paper.speed_um_s,
            100.0 * (paper.speed_um_s / fixed256 - 1.0),
            fixed256
        ),
        (paper.speed_um_s / fixed256 - 1.0).abs() > 0.1,
    ));
    rows
}

/// The validation case "swimming forces".
fn case_swimming_forces() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let sp = crate::model::microbe::SwimParams {
        enabled: true,
        force: 2.4e-3,
        wavelength: 2e-4,
        amplitude: 1e-4,
        period: 0.01,
        radius: 0.5e-4,
    };
    let mut worst: f64 = 0.0;
    let mut rng = test_rng(5);
    for _ in 0..1000 {
        let f = crate::model::microbe::swim_forces(
            &sp,
            [rng.gen(), rng.gen()],
            rng.gen_range(0.0..7.0),
            rng.gen_range(0.0..1.0),
            rng.gen(),
        );
        worst = worst
            .max((f[0].1[0] + f[1].1[0]).abs())
            .max((f[0].1[1] + f[1].1[1]).abs());
    }
    rows.push(row(
        "Swimming forces of a cell sum to zero (1000 random poses and times)",
        "–".into(),
        "exactly 0".into(),
        format!("max |f₁ + f₂| = {worst:e} dyn/cm"),
        worst == 0.0,
    ));
    rows
}

/// The validation case "run-and-tumble statistics".
fn case_run_and_tumble_statistics() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let n_runs = 20_000;
    let mrt = mean_run_time(4.0, n_runs, 1e-4, 9);
    let se = 0.25 / (n_runs as f64).sqrt();
    rows.push(row(
        "Mean run time at λ = 4/s (20 000 runs, Δt = 1e-4 s)",
        "–".into(),
        format!("1/λ = 0.25 s ± 4 s.e. ({:.4} s)", 4.0 * se),
        format!("{mrt:.4} s"),
        (mrt - 0.25).abs() <= 4.0 * se + 1e-4,
    ));
    let (ma, se_a) = mean_tumble_angle(400_000, 0);
    rows.push(row(
        "Mean tumble angle, density ½(1 + cos θ) sin θ (400 000 draws)",
        "–".into(),
        format!("67.5° ± 4 s.e. ({:.2}°)", 4.0 * se_a),
        format!("{ma:.2}°"),
        (ma - 67.5).abs() <= 4.0 * se_a,
    ));
    let (up, se_up) = chemotactic_drift(400, 70.0, 4.0, 0.1, 0.01, 5.0, 1e-3, 21);
    rows.push(row(
        "Chemotaxis in c = y, Λ₀ = 4, Λ₁ = 0.1 (400 kinematic swimmers at 70 µm/s, 5 s): mean displacement up the gradient",
        "–".into(),
        "> 4 s.e. above 0".into(),
        format!("{up:.1} µm (s.e. {se_up:.1} µm)"),
        up > 4.0 * se_up,
    ));
    let (flat, se_flat) = chemotactic_drift(400, 70.0, 4.0, 4.0, 0.01, 5.0, 1e-3, 21);
    rows.push(row(
        "Chemotaxis in c = y, Λ₀ = Λ₁ = 4 (control): mean displacement",
        "–".into(),
        "within 4 s.e. of 0".into(),
        format!("{flat:.1} µm (s.e. {se_flat:.1} µm)"),
        flat.abs() <= 4.0 * se_flat,
    ));
    rows
}

/// The validation case "links".
fn case_links() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let (inside, outside, short, long, per_pair, per_point) = link_rules();
    rows.push(row(
        "Cell–cell link formation: centroids 3.55 µm apart (< CC_F = 3.6) / 3.65 µm apart",
        "32×32 box".into(),
        "1 link / 0 links".into(),
        format!("{inside} / {outside}"),
        inside == 1 && outside == 0,
    ));
    rows.push(row(
        "Cell–cell link breaking: link stretched to 2.55 µm (< CC_B = 2.6) / 2.65 µm",
        "32×32 box".into(),
        "0 broken / 1 broken".into(),
        format!("{short} / {long}"),
        short == 0 && long == 1,
    ));
    rows.push(row(
        "Three close cells after 8 updates: most links per pair / per IB point",
        "32×32 box".into(),
        "N_cc = 3 / 1".into(),
        format!("{per_pair} / {per_point}"),
        per_pair == 3 && per_point == 1,
    ));
    // Link sites under refinement (docs/NUMERICS.md): the paper's one link
    // per IB point lets a finer ring hold more links.
    let grids = [32usize, 64, 128];
    let sites: Vec<usize> = grids.iter().map(|&n| crowded_links(n, false)).collect();
    let points: Vec<usize> = grids.iter().map(|&n| crowded_links(n, true)).collect();
    rows.push(row(
        "A cell with six neighbours 1.2 µm away (20 updates): links it holds, link sites 0.26 µm apart (the default) / one link per IB point",
        "20 µm box, 32² → 64² → 128² (12, 24, 48 ring points)".into(),
        "sites: 12 at 32², 8–12 finer; one per point: 12 at 32², more finer".into(),
        format!(
            "{} / {}",
            sites.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" → "),
            points.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" → ")
        ),
        sites[0] == 12
            && sites[1..].iter().all(|n| (8..=12).contains(n))
            && points[0] == 12
            && points[1..].iter().all(|&n| n > 12),
    ));
    rows
}

/// Links held by a cell with six neighbours 1.2 µm away after 20 link
/// updates ([`crowded_cell`]), with the default link sites or
/// (`per_point`) one link per IB point.
pub fn crowded_links(n: usize, per_point: bool) -> usize {
    let extra: &[&str] = if per_point {
        &["links.ring_site_spacing_um=0.0"]
    } else {
        &[]
    };
    let m = crowded_cell(n, extra);
    let id = m.state.cells[0].id;
    m.state.links.iter().filter(|l| l.touches_cell(id)).count()
}

/// A quiet periodic 20 µm box of `n`² nodes (no walls, flow or swimming)
/// with a cell at its centre and six around it 1.2 µm away (each pair may
/// link N_cc = 3 times, so the centre wants 18 links), `extra` keys set,
/// after 20 link updates.
pub fn crowded_cell(n: usize, extra: &[&str]) -> Model {
    let mut cells = vec!["{center_um=[10.0, 10.0]}".to_string()];
    for k in 0..6 {
        let t = std::f64::consts::TAU * k as f64 / 6.0 + 0.1;
        cells.push(format!(
            "{{center_um=[{}, {}]}}",
            10.0 + 1.2 * t.cos(),
            10.0 + 1.2 * t.sin()
        ));
    }
    let mut sets = vec![
        "domain.length_x_um=20.0".to_string(),
        "domain.length_y_um=20.0".into(),
        format!("domain.nx={n}"),
        format!("domain.ny={n}"),
        "motility.swimming=false".into(),
        format!("initial_cells=[{}]", cells.join(", ")),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let mut m = Model::from_scenario(&Scenario::from_toml("", "link sites", &sets).expect("valid"))
        .expect("valid");
    for _ in 0..20 {
        m.update_links();
    }
    m
}

/// The validation case "substrate".
fn case_substrate() -> Vec<CaseRow> {
    let mut rows = Vec::new();
    let e1 = substrate_diffusion_error(32);
    let e2 = substrate_diffusion_error(64);
    rows.push(row(
        "Substrate diffusion between saturated walls from c = 0, t = 0.01 s: max error vs the series solution",
        "16×32 → 16×64".into(),
        "falling, ≤ 5e-3 at 16×64".into(),
        format!("{e1:.2e} → {e2:.2e}"),
        e2 < e1 && e2 <= 5e-3,
    ));
    let dm = substrate_conservation();
    rows.push(row(
        "Substrate with insulated walls, no uptake, blob in channel flow (2000 steps): relative change of the total",
        "64×32".into(),
        "≤ 1e-12 (round-off)".into(),
        format!("{dm:.2e}"),
        dm.abs() <= 1e-12,
    ));
    rows
}

/// `docs/VALIDATION.md` from the rows.
pub fn markdown(rows: &[CaseRow], header: &str) -> String {
    let mut s = String::new();
    s.push_str("# Validation\n\n");
    s.push_str("Generated by `biofilm-ib validate --doc`; do not edit by hand.\n\n");
    s.push_str(header);
    s.push_str("\n\n| case | grid | expected | measured | pass |\n|---|---|---|---|---|\n");
    let esc = |t: &str| t.replace('|', "\\|");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            esc(&r.case),
            esc(&r.grid),
            esc(&r.expected),
            esc(&r.measured),
            if r.pass { "yes" } else { "**NO**" }
        ));
    }
    s
}

/// Result of the lone-swimmer case.
#[derive(Clone, Debug)]
pub struct LoneSwimmer {
    /// Net speed along the initial swimming axis over whole periods (µm/s).
    pub speed_um_s: f64,
    /// Net speed across it (µm/s).
    pub lateral_um_s: f64,
    /// Periods averaged over.
    pub periods: u32,
    /// Flagellar force used (dyn/cm).
    pub swim_force: f64,
}

/// The `lone-swimmer` preset on an `nx × ny` grid: net velocity over
/// `periods` whole flagellar periods from t = 0.
pub fn lone_swimmer(nx: usize, ny: usize, periods: u32) -> LoneSwimmer {
    lone_swimmer_with(nx, ny, periods, crate::scenario::Spreading::FixedWidth)
}

/// [`lone_swimmer`] with the flagellar forces, the ring and the walls
/// meeting the grid as `spreading` says.
pub fn lone_swimmer_with(
    nx: usize,
    ny: usize,
    periods: u32,
    spreading: crate::scenario::Spreading,
) -> LoneSwimmer {
    let mut sc = Scenario::load(
        "lone-swimmer",
        &[format!("domain.nx={nx}"), format!("domain.ny={ny}")],
    )
    .expect("preset is valid");
    sc.fluid.delta_spreading = spreading;
    lone_swimmer_run(sc, periods)
}

/// [`lone_swimmer`] with `scheme` ([`use_scheme`]).
pub fn lone_swimmer_scheme(nx: usize, ny: usize, periods: u32, scheme: Scheme) -> LoneSwimmer {
    let mut sc = Scenario::load(
        "lone-swimmer",
        &[format!("domain.nx={nx}"), format!("domain.ny={ny}")],
    )
    .expect("preset is valid");
    use_scheme(&mut sc, scheme);
    lone_swimmer_run(sc, periods)
}

fn lone_swimmer_run(sc: Scenario, periods: u32) -> LoneSwimmer {
    let mut m = Model::from_scenario(&sc).expect("valid");
    let steps = (periods as f64 * sc.motility.flagellar_period_s / sc.time.dt_s).round() as u64;
    let c0 = m.state.cells[0].ring.centroid();
    for _ in 0..steps {
        m.step().expect("stable");
    }
    let c1 = m.state.cells[0].ring.centroid();
    let d = m.params.grid.min_image(c0, c1);
    let t = m.time();
    // swim_direction_deg = 0 in the preset: the axis is +x
    LoneSwimmer {
        speed_um_s: d[0] / t / UM,
        lateral_um_s: d[1] / t / UM,
        periods,
        swim_force: m.params.swim.force,
    }
}

/// Statistics of runs: mean run length (s) of a cell tumbling at a fixed
/// rate, from `n` runs advanced with step `dt`.
pub fn mean_run_time(rate: f64, n: usize, dt: f64, seed: u64) -> f64 {
    let mut m = crate::model::microbe::Motility::new(
        true,
        0.0,
        rate,
        crate::model::microbe::stream(seed, crate::model::microbe::Purpose::Cell, 0),
    );
    let (mut t, mut last, mut total, mut count) = (0.0, 0.0, 0.0, 0usize);
    while count < n {
        t += dt;
        if m.advance(dt).is_some() {
            total += t - last;
            last = t;
            count += 1;
        }
    }
    total / n as f64
}

/// Mean |tumble angle| (degrees) and its standard error over `n` draws.
pub fn mean_tumble_angle(n: usize, seed: u64) -> (f64, f64) {
    let mut rng = crate::model::microbe::stream(seed, crate::model::microbe::Purpose::Cell, 1);
    let draws: Vec<f64> = (0..n)
        .map(|_| {
            crate::model::microbe::tumble_angle(&mut rng)
                .abs()
                .to_degrees()
        })
        .collect();
    mean_and_se(&draws)
}

fn mean_and_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Run-and-tumble chemotaxis in a fixed linear field `c = y`, kinematically:
/// `n` cells swim at `speed` (µm/s) along their axis, sense every
/// `sensing` s with rates Λ₀ = `rate0`, Λ₁ = `rate1`, for `t_end` s with step
/// `dt`. Returns the mean displacement up the gradient (µm) and its standard
/// error. This isolates the decision rule of SPEC §4 from the fluid.
#[allow(clippy::too_many_arguments)]
pub fn chemotactic_drift(
    n: usize,
    speed: f64,
    rate0: f64,
    rate1: f64,
    sensing: f64,
    t_end: f64,
    dt: f64,
    seed: u64,
) -> (f64, f64) {
    let tp = crate::model::microbe::TumbleParams {
        rate0,
        rate1,
        chemotaxis: true,
        response: Default::default(),
    };
    let steps = (t_end / dt).round() as u64;
    let every = crate::numerics::units::steps_every(sensing, dt);
    let disp: Vec<f64> = (0..n as u64)
        .map(|id| {
            let mut rng =
                crate::model::microbe::stream(seed, crate::model::microbe::Purpose::Cell, id);
            let axis = rng.gen::<f64>() * std::f64::consts::TAU;
            let mut m = crate::model::microbe::Motility::new(true, axis, rate0, rng);
            let mut y = 0.0;
            for s in 0..steps {
                if s % every == 0 {
                    m.sense(y, &tp);
                }
                m.advance(dt);
                y += speed * m.axis.sin() * dt;
            }
            y
        })
        .collect();
    mean_and_se(&disp)
}

/// One run of a study: its label, what was set, and what was measured.
#[derive(Clone, Debug)]
pub struct StudyRun {
    /// Label.
    pub label: String,
    /// Preset.
    pub preset: String,
    /// Overrides.
    pub sets: Vec<String>,
    /// Final diagnostics.
    pub last: crate::run::output::Diagnostics,
    /// Mean volume flux over the last 5 % of the run relative to the flux at
    /// 5 ms (occlusion shows as a collapse towards 0).
    pub end_flux_ratio: f64,
    /// Mean substrate within 5 µm of the channel centre line, at the end.
    pub bulk_substrate: f64,
    /// Mean substrate within 2 µm of the walls, at the end.
    pub wall_substrate: f64,
    /// Wall-clock seconds of the run (0 if reused).
    pub wall_s: f64,
    /// Distinct cells that formed a wall link at some time.
    pub cells_ever_wall_linked: usize,
}

/// Runs a preset with overrides to its end, writing outputs into `dir`, and
/// measures the study figures from the files and the final state. A finished
/// run already in `dir` (summary `completed` at the same step) is reused.
pub fn study_run(
    label: &str,
    preset: &str,
    sets: &[String],
    dir: &std::path::Path,
) -> Result<StudyRun, crate::run::RunError> {
    let sc = Scenario::load(preset, sets)?;
    let end = sc.end_step();
    let finished = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v["status"] == "completed" && v["final_step"] == end)
        && dir.join("checkpoint.json").exists();
    let t0 = std::time::Instant::now();
    let sim = if finished {
        crate::run::Simulation::resume(dir, &[])?
    } else {
        let mut sim = crate::run::Simulation::new(sc, Some(dir))?;
        sim.run_until(end, &mut |_| {})?;
        sim
    };
    let wall_s = if finished {
        0.0
    } else {
        t0.elapsed().as_secs_f64()
    };
    // diagnostics: the flux column over time
    let diag = std::fs::read_to_string(dir.join("diagnostics.csv")).map_err(|e| {
        crate::run::output::OutputError {
            path: dir.join("diagnostics.csv"),
            source: e,
        }
    })?;
    let rows = crate::run::output::diagnostics_rows(&diag);
    let flux_at = rows
        .iter()
        .find(|r| r[1] >= 5e-3)
        .map_or(f64::NAN, |r| r[12]);
    let (_, end_flux) = crate::run::output::flux_start_end(&rows);
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap_or_default();
    let ever: std::collections::BTreeSet<&str> = events
        .lines()
        .filter(|l| l.contains(",cw_link_formed,"))
        .filter_map(|l| l.split(',').nth(3))
        .collect();
    let speed = sim.model.check_fluid()?;
    let last = crate::run::output::Diagnostics::of(&sim.model, speed);
    let m = &sim.model;
    let g = m.params.grid;
    let (mut bulk, mut nb, mut wall, mut nw) = (0.0, 0, 0.0, 0);
    if !m.state.c.is_empty() {
        for (k, (&c, &r)) in m.state.c.iter().zip(&m.region).enumerate() {
            if !r {
                continue;
            }
            let y = (k / g.nx) as f64 * g.hy / UM;
            if (y - 20.0).abs() < 5.0 {
                bulk += c;
                nb += 1;
            }
            if !(12.0..=28.0).contains(&y) {
                wall += c;
                nw += 1;
            }
        }
    }
    Ok(StudyRun {
        label: label.into(),
        preset: preset.into(),
        sets: sets.to_vec(),
        last,
        end_flux_ratio: end_flux / flux_at,
        bulk_substrate: if nb > 0 { bulk / nb as f64 } else { 0.0 },
        wall_substrate: if nw > 0 { wall / nw as f64 } else { 0.0 },
        wall_s,
        cells_ever_wall_linked: ever.len(),
    })
}

/// The link-stiffness study of SPEC §5: the paper's strong and weak cases
/// under both readings of S_L, plus the saturated-walls chemotaxis case for
/// the substrate contrast; `end_s` shortens every run. Runs two at a time.
pub fn link_stiffness_study(
    out: &std::path::Path,
    end_s: Option<f64>,
) -> Result<Vec<StudyRun>, crate::run::RunError> {
    let end = |v: Vec<String>| {
        let mut v = v;
        if let Some(t) = end_s {
            v.push(format!("time.end_s={t:e}"));
        }
        v
    };
    let cases: Vec<(String, String, Vec<String>)> = vec![
        (
            "strong, reading (b): S_L = 100".into(),
            "fig2-motile-strong".into(),
            end(vec!["links.stiffness_dyn_per_cm2=100.0".into()]),
        ),
        (
            "weak, reading (b): S_L = 10".into(),
            "fig3-motile-weak".into(),
            end(vec!["links.stiffness_dyn_per_cm2=10.0".into()]),
        ),
        (
            "strong, reading (a): S_L = 2588".into(),
            "fig2-motile-strong".into(),
            end(vec!["links.stiffness_dyn_per_cm2=2588.0".into()]),
        ),
        (
            "weak, reading (a): S_L = 258.8".into(),
            "fig3-motile-weak".into(),
            end(vec!["links.stiffness_dyn_per_cm2=258.8".into()]),
        ),
        (
            "chemotaxis, saturated walls".into(),
            "fig5-chemotaxis-both-walls".into(),
            end(vec![]),
        ),
    ];
    let queue = std::sync::Mutex::new(cases.iter().enumerate().collect::<Vec<_>>());
    let results: Vec<Result<StudyRun, crate::run::RunError>> = std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::channel();
        for _ in 0..2 {
            let tx = tx.clone();
            let queue = &queue;
            s.spawn(move || loop {
                let next = queue.lock().expect("queue").pop();
                let Some((i, (label, preset, sets))) = next else {
                    break;
                };
                let dir = out.join(format!("run{i}"));
                let _ = tx.send((i, study_run(label, preset, sets, &dir)));
            });
        }
        drop(tx);
        let mut got: Vec<_> = rx.iter().collect();
        got.sort_by_key(|(i, _)| *i);
        got.into_iter().map(|(_, r)| r).collect()
    });
    results.into_iter().collect()
}

/// `docs/LINK_STIFFNESS.md` from the study.
pub fn link_study_markdown(runs: &[StudyRun]) -> String {
    let mut s = String::from("## Link stiffness and substrate contrast (measured)\n\nGenerated by `biofilm-ib study --out DIR --doc`; seed 1, 128×64, Δt = 1.25e-6 s.\n\n| case | preset | t (s) | cells | inserted | wall-linked (end / ever) | cc / cw links | formed | broken | flux at the end / at 5 ms | bulk c | wall c | wall s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        let l = &r.last;
        s.push_str(&format!(
            "| {} | {} | {:.3} | {} | {} | {} / {} | {} / {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.0} |\n",
            r.label, r.preset, l.time_s, l.n_cells, l.cells_inserted, l.n_wall_linked, r.cells_ever_wall_linked, l.n_cc_links, l.n_cw_links, l.links_formed, l.links_broken, r.end_flux_ratio, r.bulk_substrate, r.wall_substrate, r.wall_s
        ));
    }
    s.push_str("\nThe paper (§4.1.1–4.1.2): strong links never break and the channel occludes; weak links break and re-form many times and do not occlude. Verdict per reading (strong: 0 broken and the flux over the last 5 % of the run below 10 % of its value at 5 ms; weak: at least 5 broken, flux above 10 %):\n\n");
    for (reading, strong, weak) in [
        ("(b) 1e-6 × the paper's S_L", 0, 1),
        ("(a) per-length × rest spacing", 2, 3),
    ] {
        if let (Some(a), Some(b)) = (runs.get(strong), runs.get(weak)) {
            let ok_strong = a.last.links_broken == 0 && a.end_flux_ratio < 0.1;
            let ok_weak = b.last.links_broken >= 5 && b.end_flux_ratio >= 0.1;
            s.push_str(&format!(
                "- reading {reading}: strong {} broken, end flux ratio {:.3} → {}; weak {} broken, end flux ratio {:.3} → {}. **{}**\n",
                a.last.links_broken,
                a.end_flux_ratio,
                if ok_strong { "as the paper" } else { "not as the paper" },
                b.last.links_broken,
                b.end_flux_ratio,
                if ok_weak { "as the paper" } else { "not as the paper" },
                if ok_strong && ok_weak { "reproduces the paper" } else { "does not reproduce the paper" }
            ));
        }
    }
    if let Some(c) = runs.get(4) {
        s.push_str(&format!(
            "\nSaturated-walls chemotaxis (§4.2): mean substrate {:.3} in the bulk (|y − 20 µm| < 5 µm) against {:.3} within 2 µm of the walls at t = {:.3} s (the paper: a depleted bulk with boundary layers at the walls).\n",
            c.bulk_substrate, c.wall_substrate, c.last.time_s
        ));
    }
    s
}

/// The straight channel's substrate solver without cells: walls at y = 10
/// and 30 µm with the given conditions, diffusivity `d` (cm²/s).
pub fn channel_substrate(
    nx: usize,
    ny: usize,
    conditions: [crate::model::substrate::WallSubstrate; 2],
    d: f64,
) -> (Grid, Vec<bool>, crate::model::substrate::SubstrateSolver) {
    use crate::model::structure::{blocked_edges, channel_region, polyline_points, Wall};
    let g = Grid::new(nx, ny, 80e-4, 40e-4);
    let walls: Vec<Wall> = [10e-4, 30e-4]
        .iter()
        .map(|&y| {
            let (p, c) = polyline_points(&[[0.0, y], [80e-4, y]], g.h() / 2.0, None, [g.lx, g.ly]);
            Wall::new(p, c, 3.2e8, 3.125)
        })
        .collect();
    let region = channel_region(&g, &walls, [40e-4, 20e-4]).expect("seed inside");
    let edges = blocked_edges(&g, &walls);
    let p = crate::model::substrate::SubstrateParams {
        diffusivity: d,
        uptake: 0.0,
        wall_value: 1.0,
    };
    let s = crate::model::substrate::SubstrateSolver::new(g, p, &region, &edges, &conditions);
    (g, region, s)
}

/// Diffusion from c = 0 between two saturated walls (c = 1), D = 1e-5 cm²/s,
/// at t = 0.01 s: the max error against the series solution
/// `1 − Σ_odd (4/nπ) sin(nπη) e^{−n²π²Dt/H²}` on an `16 × ny` grid.
pub fn substrate_diffusion_error(ny: usize) -> f64 {
    use crate::model::substrate::WallSubstrate;
    let d = 1e-5;
    let (g, region, mut s) = channel_substrate(16, ny, [WallSubstrate::Saturated; 2], d);
    let mut c = vec![0.0; g.len()];
    let zero = vec![0.0; g.len()];
    let (dt, t) = (1e-5f64, 0.01f64);
    for _ in 0..(t / dt).round() as usize {
        s.step(
            &mut c,
            &zero,
            &zero,
            crate::model::substrate::Footprints::Kernel(&[]),
            dt,
        );
    }
    let h = 20e-4;
    let mut err: f64 = 0.0;
    for j in 0..g.ny {
        let k = g.idx(3, j);
        if !region[k] {
            continue;
        }
        let eta = (j as f64 * g.hy - 10e-4) / h;
        let mut exact = 1.0;
        for n in (1..400).step_by(2) {
            let a = n as f64 * std::f64::consts::PI;
            exact -= 4.0 / a * (a * eta).sin() * (-(a / h).powi(2) * d * t).exp();
        }
        err = err.max((c[k] - exact).abs());
    }
    err
}

/// A blob in the channel's Poiseuille flow (1000 µm/s, no flow through the
/// insulated walls), 2000 steps: relative change of the total substrate.
pub fn substrate_conservation() -> f64 {
    use crate::model::substrate::WallSubstrate;
    let (g, region, mut s) = channel_substrate(64, 32, [WallSubstrate::Insulated; 2], 1e-5);
    let mut c = vec![0.0; g.len()];
    let (mut u, v) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    for k in 0..g.len() {
        let [x, y] = g.node(k % g.nx, k / g.nx);
        if region[k] {
            c[k] = (-((x - 20e-4).powi(2) + (y - 15e-4).powi(2)) / (3e-4f64).powi(2)).exp();
            u[k] = 0.1 * (y - 10e-4) * (30e-4 - y) / (10e-4f64).powi(2);
        }
    }
    let m0 = s.total(&c);
    for _ in 0..2000 {
        s.step(
            &mut c,
            &u,
            &v,
            crate::model::substrate::Footprints::Kernel(&[]),
            1.25e-6,
        );
    }
    (s.total(&c) - m0) / m0
}

/// Link rules in a quiet periodic box (no flow, no swimming): returns
/// (links formed at centroid distance 3.55 µm, at 3.65 µm, links broken when
/// a 1-link pair's link is stretched to 2.55 µm, and to 2.65 µm, the most
/// links per pair and per point after eight updates of a close triple).
pub fn link_rules() -> (usize, usize, u32, u32, usize, usize) {
    let make = |centres: &[[f64; 2]], max_cc: u32| {
        let cells: Vec<String> = centres
            .iter()
            .map(|c| format!("{{center_um=[{}, {}]}}", c[0], c[1]))
            .collect();
        let sets = vec![
            "domain.length_x_um=20.0".to_string(),
            "domain.length_y_um=20.0".into(),
            "domain.nx=32".into(),
            "domain.ny=32".into(),
            "motility.swimming=false".into(),
            format!("links.max_cell_cell={max_cc}"),
            format!("initial_cells=[{}]", cells.join(", ")),
        ];
        Model::from_scenario(&Scenario::from_toml("", "link rules", &sets).expect("valid"))
            .expect("valid")
    };
    let update = |m: &mut Model| m.update_links();
    let mut near = make(&[[10.0, 10.0], [13.55, 10.0]], 3);
    update(&mut near);
    let mut far = make(&[[10.0, 10.0], [13.65, 10.0]], 3);
    update(&mut far);
    let mut pair = make(&[[10.0, 10.0], [12.0, 10.0]], 1);
    update(&mut pair);
    pair.state.cells[1].ring.translate([1.55e-4, 0.0]);
    let b1 = update(&mut pair).broken;
    pair.state.cells[1].ring.translate([0.1e-4, 0.0]);
    let b2 = update(&mut pair).broken;
    let mut triple = make(&[[10.0, 10.0], [11.2, 10.0], [10.6, 11.1]], 3);
    for _ in 0..8 {
        update(&mut triple);
    }
    let ids: Vec<u64> = triple.state.cells.iter().map(|c| c.id).collect();
    let mut per_pair = 0;
    for (x, &a) in ids.iter().enumerate() {
        for &b in &ids[x + 1..] {
            per_pair = per_pair.max(
                triple
                    .state
                    .links
                    .iter()
                    .filter(|l| l.touches_cell(a) && l.touches_cell(b))
                    .count(),
            );
        }
    }
    let mut ends = std::collections::BTreeMap::new();
    for l in &triple.state.links {
        *ends.entry((l.cell, l.point)).or_insert(0usize) += 1;
        if let crate::model::links::Target::Cell { cell, point } = l.target {
            *ends.entry((cell, point)).or_insert(0) += 1;
        }
    }
    let per_point = ends.values().copied().max().unwrap_or(0);
    (
        near.state.links.len(),
        far.state.links.len(),
        b1,
        b2,
        per_pair,
        per_point,
    )
}
