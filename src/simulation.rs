//! The model (state + workspace) and its time step, the paper's §3 algorithm.
//!
//! [`Model::step`] is the paper's seven-step list (SPEC §2); the stages that
//! belong to later capabilities (links, substrate) join it there.
//! [`State`] holds everything a checkpoint needs (fields, points, cells,
//! clock); [`Workspace`] holds what can be rebuilt (FFT plans, force
//! buffers, kernel weights, timers).

use crate::fluid::FluidSolver;
use crate::grid::Grid;
use crate::ib::{self, Blob, BlobWeights, DeltaKernel, KernelWeights};
use crate::links::{self, Link, LinkParams, LinkWorkspace};
use crate::microbe::{self, LinearField, Motility, Purpose, SwimParams, TumbleParams};
use crate::scenario::{Scenario, ScenarioError, UM};
use crate::structure::{self, polyline_points, Ring, RingConstants, Wall};
use crate::substrate::{Footprints, SubstrateParams, SubstrateSolver, WallSubstrate};
use rand::Rng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Grid nodes from which [`Model::auto_threads`] runs the fluid step on two
/// threads: 256×128. At 256×128 and 512×256 two threads measured faster
/// than one, at 128×64 not (docs/PERFORMANCE.md, "Threads").
pub const AUTO_THREADS_MIN_NODES: usize = 256 * 128;

pub use crate::structure::auto_ring_points;

/// Physical and numerical parameters of a run, in CGS.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// The grid.
    pub grid: Grid,
    /// Time step (s).
    pub dt: f64,
    /// Density (g/cm³).
    pub rho: f64,
    /// Viscosity (g/(cm·s)).
    pub mu: f64,
    /// Background body force along x on the channel region (dyn/cm³).
    pub body_force: f64,
    /// Discrete delta function.
    pub kernel: DeltaKernel,
    /// Advection on or off.
    pub advection: bool,
    /// Speed (cm/s) above which the run is declared blown up.
    pub speed_limit: f64,
    /// Cell radius (cm).
    pub cell_radius: f64,
    /// Points per cell ring.
    pub ring_points: usize,
    /// Ring point constants.
    pub ring_constants: RingConstants,
    /// Ring rest-length ratio.
    pub rest_length_ratio: f64,
    /// `(cos, sin)` of the reference angle `2πm/N` of each ring point, for
    /// the ring orientation.
    pub ring_basis: Vec<[f64; 2]>,
    /// Seed of the run's random streams.
    pub seed: u64,
    /// Swimming.
    pub swim: SwimParams,
    /// How every immersed-boundary point and flagellar force, and each
    /// cell's uptake and sensing, meet the grid: a blob of fixed physical
    /// width, or `None` for the grid's kernel (the paper's choice, and what
    /// a fixed width of at most 4h is).
    pub fixed_delta: Option<Blob>,
    /// Run and tumble, chemotaxis.
    pub tumble: TumbleParams,
    /// The prescribed field sensed by chemotactic cells, if any.
    pub signal: Option<LinearField>,
    /// Steps between sensing times.
    pub sensing_every: u64,
    /// Cells entering and leaving.
    pub inflow: Inflow,
    /// Linked cells become motile again when their last link breaks.
    pub remotile_after_unlink: bool,
    /// Chemotactic cells sense the substrate.
    pub senses_substrate: bool,
    /// Adhesion links.
    pub links: LinkParams,
    /// Steps between link updates (Δt_L).
    pub link_every: u64,
    /// The substrate, if solved.
    pub substrate: Option<SubstrateParams>,
    /// Each wall's substrate condition.
    pub wall_substrate: Vec<WallSubstrate>,
}

/// Insertion and removal of cells (SPEC §7), in CGS and steps.
#[derive(Clone, Debug, PartialEq)]
pub struct Inflow {
    /// Insert at all.
    pub enabled: bool,
    /// Steps between insertion attempts (Δt_C); removal is checked every step.
    pub every: u64,
    /// Insertion box, lower-left (cm).
    pub box_min: [f64; 2],
    /// Insertion box, upper-right (cm).
    pub box_max: [f64; 2],
    /// Minimum distance to every centroid (cm).
    pub min_spacing: f64,
    /// Removal beyond this x (cm).
    pub remove_downstream: Option<f64>,
    /// Removal below this x (cm).
    pub remove_upstream: Option<f64>,
}

/// Something that happened to a cell, for `events.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Step at which it happened.
    pub step: u64,
    /// What happened.
    pub kind: EventKind,
    /// The cell.
    pub cell: u64,
    /// A value: the tumble angle (rad), or 0.
    pub value: f64,
    /// Where (cm): the centroid.
    pub at: [f64; 2],
}

/// Kinds of [`Event`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A cell was inserted in the inflow box.
    Inserted,
    /// A cell left through the outflow zone.
    RemovedDownstream,
    /// A cell drifted upstream past the removal line.
    RemovedUpstream,
    /// A cell tumbled.
    Tumble,
    /// A cell–cell link formed (value: the other cell).
    CellCellLinkFormed,
    /// A cell–cell link broke (value: the other cell).
    CellCellLinkBroken,
    /// A cell–wall link formed (value: the wall).
    CellWallLinkFormed,
    /// A cell–wall link broke (value: the wall).
    CellWallLinkBroken,
}

impl EventKind {
    /// Name in `events.csv`.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Inserted => "inserted",
            EventKind::RemovedDownstream => "removed_downstream",
            EventKind::RemovedUpstream => "removed_upstream",
            EventKind::Tumble => "tumble",
            EventKind::CellCellLinkFormed => "cc_link_formed",
            EventKind::CellCellLinkBroken => "cc_link_broken",
            EventKind::CellWallLinkFormed => "cw_link_formed",
            EventKind::CellWallLinkBroken => "cw_link_broken",
        }
    }
}

/// A cell: an elastic ring plus its motility state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Unique, never reused identity.
    pub id: u64,
    /// The cell body.
    pub ring: Ring,
    /// Swimming and tumbling.
    pub motility: Motility,
    /// Adhesion links held by this cell (0 until links exist; a linked cell
    /// is nonmotile).
    pub n_links: u32,
}

impl Cell {
    /// Swimming direction (rad): the ring's orientation plus the axis angle.
    pub fn swim_direction(&self, basis: &[[f64; 2]]) -> f64 {
        self.ring.orientation_with(basis) + self.motility.axis
    }

    /// The linked/unlinked hook for adhesion: a cell that gains its first
    /// link stops swimming; one that loses its last becomes motile again
    /// only if `remotile` (and cells swim at all).
    pub fn set_links(&mut self, n: u32, remotile: bool, swimming: bool) {
        if n > 0 {
            self.motility.motile = false;
        } else if self.n_links > 0 && remotile && swimming {
            self.motility.motile = true;
        }
        self.n_links = n;
    }
}

/// Everything that evolves: what a checkpoint stores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Steps taken; the time is `step · Δt`.
    pub step: u64,
    /// Fluid velocity x component (cm/s), grid order `j·nx + i`.
    pub u: Vec<f64>,
    /// Fluid velocity y component (cm/s).
    pub v: Vec<f64>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Cells.
    pub cells: Vec<Cell>,
    /// The identity the next new cell gets.
    pub next_cell_id: u64,
    /// The insertion stream (places and directions), independent of the grid.
    pub insertion_rng: Pcg64,
    /// Cells inserted since the start.
    pub cells_inserted: u64,
    /// Cells removed since the start.
    pub cells_removed: u64,
    /// Adhesion links, sorted by (cell, point).
    pub links: Vec<Link>,
    /// Links formed since the start.
    pub links_formed: u64,
    /// Links broken since the start.
    pub links_broken: u64,
    /// Substrate concentration, grid order (empty without substrate; 0 off
    /// the channel region).
    pub c: Vec<f64>,
}

impl State {
    /// All Lagrangian points in the flat order used by the workspace:
    /// walls first, then cells.
    pub fn points(&self) -> impl Iterator<Item = &[f64; 2]> {
        self.walls
            .iter()
            .flat_map(|w| w.points.iter())
            .chain(self.cells.iter().flat_map(|c| c.ring.points.iter()))
    }

    /// Number of Lagrangian points.
    pub fn n_points(&self) -> usize {
        self.walls.iter().map(Wall::len).sum::<usize>()
            + self.cells.iter().map(|c| c.ring.len()).sum::<usize>()
    }
}

/// Stages of a step, for the per-stage timers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Insertion, removal and sensing schedules.
    Events,
    /// Ring and wall elastic forces (step 1).
    Elastic,
    /// Swimming forces and tumbles (step 2).
    Swim,
    /// Link updates and link forces (step 3).
    Links,
    /// Kernel weights and spreading forces onto the body force (step 4).
    Spread,
    /// Navier–Stokes solve, and the force density reset to the body force
    /// as it is read (step 5).
    Fluid,
    /// Interpolation to the points (step 6).
    Interpolate,
    /// Moving the points (step 6).
    Move,
    /// Substrate advection, diffusion and uptake (step 7).
    Substrate,
    /// Writing outputs (in the run loop).
    Output,
}

impl Stage {
    /// Every stage, in step order.
    pub const ALL: [Stage; 10] = [
        Stage::Events,
        Stage::Elastic,
        Stage::Swim,
        Stage::Links,
        Stage::Spread,
        Stage::Fluid,
        Stage::Interpolate,
        Stage::Move,
        Stage::Substrate,
        Stage::Output,
    ];

    /// Name used in `summary.json` and the benchmark tables.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Events => "events",
            Stage::Elastic => "elastic",
            Stage::Swim => "swim",
            Stage::Links => "links",
            Stage::Substrate => "substrate",
            Stage::Spread => "spread",
            Stage::Fluid => "fluid",
            Stage::Interpolate => "interpolate",
            Stage::Move => "move",
            Stage::Output => "output",
        }
    }
}

/// Accumulated wall time per stage.
#[derive(Clone, Debug, Default)]
pub struct StageTimers {
    /// Time per stage, indexed like [`Stage::ALL`].
    pub total: [Duration; 10],
}

impl StageTimers {
    /// Adds the time since `since` to `stage` and returns now.
    #[inline]
    pub fn lap(&mut self, stage: Stage, since: Instant) -> Instant {
        let now = Instant::now();
        self.total[stage as usize] += now - since;
        now
    }

    /// Microseconds per step of each stage over `steps` steps.
    pub fn per_step_us(&self, steps: u64) -> Vec<(&'static str, f64)> {
        let n = steps.max(1) as f64;
        Stage::ALL
            .iter()
            .map(|s| (s.name(), self.total[*s as usize].as_secs_f64() * 1e6 / n))
            .collect()
    }
}

/// Rebuildable scratch of the step: FFT plans, buffers, kernel weights.
#[derive(Debug)]
pub struct Workspace {
    fluid: FluidSolver,
    /// Force density `(fx, fy)` per node (dyn/cm³, grid order).
    force_density: Vec<[f64; 2]>,
    /// `force_density` holds the body force alone: the last fluid step
    /// reset it as it read it, so the next spreading adds to it directly.
    density_is_body: bool,
    /// Background body force along x on each node (dyn/cm³): G on the
    /// channel region.
    body: Vec<f64>,
    /// Point forces: the structures' points, then two swimming points per
    /// motile cell (dyn/cm).
    force: Vec<[f64; 2]>,
    /// Positions of the swimming points (cm).
    swim_points: Vec<[f64; 2]>,
    /// Positions of the points of `force` (cm), gathered each step for the
    /// kernel weights (one contiguous pass instead of an iterator over the
    /// structures).
    positions: Vec<[f64; 2]>,
    /// Kernel weights, same order as `force`.
    weights: Vec<KernelWeights>,
    /// Interpolated velocity of the structures' points (cm/s).
    vel: Vec<[f64; 2]>,
    /// Neighbour search and point flags of the links.
    links: LinkWorkspace,
    /// The substrate solver, if any.
    substrate: Option<SubstrateSolver>,
    /// Kernel weights at the cell centroids (uptake, sensing), when the
    /// footprint is the grid kernel.
    centroid_weights: Vec<KernelWeights>,
    /// The cell centroids (cm).
    centroids: Vec<[f64; 2]>,
    /// Fixed-width delta weights at the cell centroids (uptake, sensing),
    /// when the cells use one.
    centroid_blob: BlobWeights,
    /// Fixed-width delta weights of every point (the structures', then the
    /// flagellar points), same order as `force`, when the cells use one.
    blob_weights: BlobWeights,
    /// Per-stage wall time.
    pub timers: StageTimers,
}

/// A run stopped because the solution blew up.
#[derive(Debug, Clone, thiserror::Error)]
#[error("the run blew up at step {step} (t = {time_s:.6e} s): {what}")]
pub struct BlowUp {
    /// Step at which it was detected.
    pub step: u64,
    /// Time (s).
    pub time_s: f64,
    /// What and where.
    pub what: String,
}

/// The model: parameters, state, channel region and workspace.
#[derive(Debug)]
pub struct Model {
    /// Parameters (CGS).
    pub params: Params,
    /// The evolving state.
    pub state: State,
    /// The channel's fluid region, one flag per node.
    pub region: Vec<bool>,
    /// Workspace (public for the benchmark's timers).
    pub work: Workspace,
    /// Events of the last step (cleared at the start of each step).
    pub events: Vec<Event>,
}

fn invalid(key: String, value: String, reason: String) -> ScenarioError {
    ScenarioError::Invalid { key, value, reason }
}

impl Model {
    /// Builds the model of a (validated) scenario.
    pub fn from_scenario(sc: &Scenario) -> Result<Model, ScenarioError> {
        sc.validate()?;
        match crate::memory::check(sc) {
            Err(why) => {
                return Err(invalid(
                    "domain.nx, domain.ny".into(),
                    format!("{}, {}", sc.domain.nx, sc.domain.ny),
                    why,
                ))
            }
            Ok(Some(warning)) => tracing::warn!("{warning}"),
            Ok(None) => {}
        }
        let d = &sc.domain;
        let grid = Grid::new(d.nx, d.ny, d.length_x_um * UM, d.length_y_um * UM);
        let h = grid.h();
        let dt = sc.time.dt_s;
        let radius = sc.cells.radius_um * UM;
        let ring_points = if sc.cells.points == 0 {
            auto_ring_points(radius, h)
        } else {
            sc.cells.points
        };
        let ds = structure::polygon_spacing(radius, ring_points);
        let ring_constants = RingConstants::from_moduli(
            sc.cells.stretch_modulus_dyn_per_cm,
            sc.cells.bending_modulus_dyn_cm,
            ds,
        );
        let footprint = match sc.fluid.delta_spreading {
            crate::scenario::Spreading::GridKernel => None,
            crate::scenario::Spreading::FixedWidth => {
                let kernel_um = 4.0 * grid.hx.max(grid.hy) / UM;
                let width_um = sc.fluid.delta_width_um;
                if width_um < kernel_um * (1.0 - 1e-9) {
                    tracing::warn!(
                        "fluid.delta_width_um = {width_um} µm is narrower than the grid kernel's 4h = {kernel_um} µm on this grid: the grid kernel is used, so swimming, the walls' no-slip, uptake and sensing differ from runs on grids fine enough for the width"
                    );
                }
                Blob::new(&grid, width_um * UM).map_err(|why| {
                    invalid("fluid.delta_width_um".into(), width_um.to_string(), why)
                })?
            }
        };
        let params = Params {
            grid,
            dt,
            rho: sc.fluid.density_g_cm3,
            mu: sc.fluid.viscosity_g_cm_s,
            body_force: sc.fluid.body_force_dyn_per_cm3,
            kernel: sc.fluid.delta_kernel,
            advection: sc.fluid.advection,
            speed_limit: sc.time.max_cfl * h / dt,
            cell_radius: radius,
            ring_points,
            ring_constants,
            rest_length_ratio: sc.cells.rest_length_ratio,
            ring_basis: (0..ring_points)
                .map(|m| {
                    let t = std::f64::consts::TAU * m as f64 / ring_points as f64;
                    [t.cos(), t.sin()]
                })
                .collect(),
            seed: sc.seed,
            swim: SwimParams {
                enabled: sc.motility.swimming,
                force: sc.motility.swim_force_dyn_per_cm,
                wavelength: sc.motility.flagellum_wavelength_um * UM,
                amplitude: sc.motility.flagellum_amplitude_um * UM,
                period: sc.motility.flagellar_period_s,
                radius,
            },
            fixed_delta: footprint,
            tumble: TumbleParams {
                rate0: sc.motility.tumble_rate_per_s,
                rate1: sc.motility.tumble_rate_increase_per_s,
                chemotaxis: sc.motility.chemotaxis != crate::scenario::Chemotaxis::None,
                response: sc.motility.chemotaxis_response,
            },
            signal: match sc.motility.chemotaxis {
                crate::scenario::Chemotaxis::None | crate::scenario::Chemotaxis::Substrate => None,
                crate::scenario::Chemotaxis::Prescribed => Some(LinearField {
                    c0: sc.motility.prescribed_value,
                    gradient: [
                        sc.motility.prescribed_gradient_per_um[0] / UM,
                        sc.motility.prescribed_gradient_per_um[1] / UM,
                    ],
                }),
            },
            sensing_every: ((sc.motility.sensing_interval_s / dt).round() as u64).max(1),
            inflow: Inflow {
                enabled: sc.inflow.enabled,
                every: ((sc.inflow.interval_s / dt).round() as u64).max(1),
                box_min: [sc.inflow.box_min_um[0] * UM, sc.inflow.box_min_um[1] * UM],
                box_max: [sc.inflow.box_max_um[0] * UM, sc.inflow.box_max_um[1] * UM],
                min_spacing: sc.inflow.min_spacing_um * UM,
                remove_downstream: sc.inflow.remove_downstream_x_um.map(|x| x * UM),
                remove_upstream: sc.inflow.remove_upstream_x_um.map(|x| x * UM),
            },
            remotile_after_unlink: sc.motility.remotile_after_unlink,
            senses_substrate: sc.motility.chemotaxis == crate::scenario::Chemotaxis::Substrate,
            links: LinkParams {
                cell_cell: sc.links.cell_cell,
                cell_wall: sc.links.cell_wall,
                stiffness: sc.links.stiffness_dyn_per_cm2,
                cc_form: sc.links.cell_cell_form_um * UM,
                cc_break: sc.links.cell_cell_break_um * UM,
                cw_form: sc.links.cell_wall_form_um * UM,
                cw_break: sc.links.cell_wall_break_um * UM,
                form_fraction: sc.links.form_max_length_fraction,
                max_cc: sc.links.max_cell_cell,
                max_cw: sc.links.max_cell_wall,
                cell_radius: radius,
            },
            link_every: ((sc.links.interval_s / dt).round() as u64).max(1),
            substrate: sc.substrate.enabled.then_some(SubstrateParams {
                diffusivity: sc.substrate.diffusivity_cm2_s,
                uptake: sc.substrate.uptake_cm2_s,
                wall_value: sc.substrate.wall_value,
            }),
            wall_substrate: sc.walls.iter().map(|w| w.substrate).collect(),
        };

        let mut walls = Vec::new();
        for w in &sc.walls {
            let verts: Vec<[f64; 2]> = w
                .vertices_um
                .iter()
                .map(|v| [v[0] * UM, v[1] * UM])
                .collect();
            let count = (w.points != 0).then_some(w.points);
            let (pts, closing) = polyline_points(&verts, 0.5 * h, count, [grid.lx, grid.ly]);
            walls.push(Wall::new(
                pts,
                closing,
                w.tether_modulus_dyn_per_cm3,
                w.stretch_modulus_dyn_per_cm,
            ));
        }

        let seed = sc
            .fluid
            .channel_point_um
            .map(|p| [p[0] * UM, p[1] * UM])
            .unwrap_or([0.5 * grid.lx, 0.5 * grid.ly]);
        let region = structure::channel_region(&grid, &walls, seed).ok_or_else(|| {
            invalid(
                "fluid.channel_point_um".into(),
                format!("[{}, {}]", seed[0] / UM, seed[1] / UM),
                "the point lies on a wall; choose one inside the channel".into(),
            )
        })?;

        let mut cells = Vec::new();
        for (k, ic) in sc.initial_cells.iter().enumerate() {
            let c = [ic.center_um[0] * UM, ic.center_um[1] * UM];
            for (wk, w) in walls.iter().enumerate() {
                let dist = structure::distance_to_wall(&grid, w, c);
                if dist <= radius {
                    return Err(invalid(
                        format!("initial_cells[{k}].center_um"),
                        format!("[{}, {}]", ic.center_um[0], ic.center_um[1]),
                        format!(
                            "the cell overlaps walls[{wk}] (centre {:.3} µm from it, radius {} µm)",
                            dist / UM,
                            radius / UM
                        ),
                    ));
                }
            }
            let mut rng = microbe::stream(params.seed, Purpose::Cell, k as u64);
            let direction = match ic.swim_direction_deg {
                Some(d) => d.to_radians(),
                None => rng.gen::<f64>() * std::f64::consts::TAU,
            };
            let ring = make_ring(&params, c, ic.aspect, ic.angle_deg.to_radians());
            let axis = direction - ring.orientation_with(&params.ring_basis);
            cells.push(Cell {
                id: k as u64,
                ring,
                motility: Motility::new(params.swim.enabled, axis, params.tumble.rate0, rng),
                n_links: 0,
            });
        }

        // Overlapping rings cannot be separated by the flow, and rings
        // within the capture distance link at the first link update.
        let mut close = Vec::new();
        for j in 0..cells.len() {
            for i in 0..j {
                let (a, b) = (&cells[i].ring, &cells[j].ring);
                let d = grid.min_image(a.centroid(), b.centroid());
                let reach = |r: &Ring| {
                    let c = r.centroid();
                    r.points
                        .iter()
                        .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
                        .fold(0.0, f64::max)
                };
                let shift = {
                    let (ca, cb) = (a.centroid(), b.centroid());
                    [ca[0] + d[0] - cb[0], ca[1] + d[1] - cb[1]]
                };
                let ic = |k: usize| {
                    let c = sc.initial_cells[k].center_um;
                    format!("[{}, {}]", c[0], c[1])
                };
                if d[0].hypot(d[1]) <= reach(a) + reach(b)
                    && structure::polygons_overlap(&a.points, &b.points, shift)
                {
                    return Err(invalid(
                        format!("initial_cells[{j}].center_um"),
                        ic(j),
                        format!(
                            "the cell's ring overlaps that of initial_cells[{i}] (centre {}, {:.3} µm apart); move one of them",
                            ic(i),
                            d[0].hypot(d[1]) / UM
                        ),
                    ));
                }
                let gap = structure::polygons_gap(&a.points, &b.points, shift);
                if sc.links.cell_cell && gap < params.links.cc_form {
                    close.push((i, j, gap));
                }
            }
        }
        if let Some(&(i, j, gap)) = close.first() {
            tracing::info!(
                "{} of initial cells within links.cell_cell_form_um = {} µm of each other (initial_cells[{i}] and [{j}]: {:.3} µm): they link at the first link update",
                crate::output::plural(close.len(), "pair"),
                sc.links.cell_cell_form_um,
                gap / UM
            );
        }

        let n = grid.len();
        let u0 = sc.fluid.initial_velocity_um_s;
        let state = State {
            step: 0,
            u: vec![u0[0] * UM; n],
            v: vec![u0[1] * UM; n],
            walls,
            next_cell_id: cells.len() as u64,
            cells,
            insertion_rng: microbe::stream(sc.seed, Purpose::Insertion, 0),
            cells_inserted: 0,
            cells_removed: 0,
            links: Vec::new(),
            links_formed: 0,
            links_broken: 0,
            c: if sc.substrate.enabled {
                region
                    .iter()
                    .map(|&r| if r { sc.substrate.initial } else { 0.0 })
                    .collect()
            } else {
                Vec::new()
            },
        };
        Ok(Model::new(params, state, region))
    }

    /// Assembles a model from parameters, a state and the channel region,
    /// building the workspace.
    pub fn new(params: Params, state: State, region: Vec<bool>) -> Model {
        let grid = params.grid;
        let mut fluid = FluidSolver::new(grid, params.rho, params.mu, params.dt);
        fluid.set_advection(params.advection);
        let body = region
            .iter()
            .map(|&r| if r { params.body_force } else { 0.0 })
            .collect();
        let np = state.n_points();
        let work = Workspace {
            fluid,
            force_density: vec![[0.0; 2]; grid.len()],
            density_is_body: false,
            body,
            force: vec![[0.0; 2]; np],
            swim_points: Vec::new(),
            positions: Vec::new(),
            weights: vec![KernelWeights::default(); np],
            vel: vec![[0.0; 2]; np],
            links: LinkWorkspace::default(),
            substrate: params.substrate.map(|p| {
                let edges = structure::blocked_edges(&grid, &state.walls);
                SubstrateSolver::new(grid, p, &region, &edges, &params.wall_substrate)
            }),
            centroid_weights: Vec::with_capacity(256),
            centroids: Vec::with_capacity(256),
            centroid_blob: BlobWeights::default(),
            blob_weights: BlobWeights::default(),
            timers: StageTimers::default(),
        };
        Model {
            params,
            state,
            region,
            work,
            events: Vec::with_capacity(1024),
        }
    }

    /// The fluid-step threads worth using on `grid` with `cores` cores: 2
    /// from [`AUTO_THREADS_MIN_NODES`] grid nodes up, else 1 (measured by
    /// `biofilm-ib bench`, docs/PERFORMANCE.md: below, the serial step is
    /// as fast or faster).
    pub fn auto_threads(grid: &Grid, cores: usize) -> usize {
        if grid.len() >= AUTO_THREADS_MIN_NODES {
            cores.clamp(1, 2)
        } else {
            1
        }
    }

    /// Runs the fluid step on `threads` threads (1, the default: serial).
    /// Results do not depend on it, bit for bit; it pays off on large grids
    /// only ([`crate::fluid::FluidSolver::set_threads`]).
    pub fn set_threads(&mut self, threads: usize) {
        self.work.fluid.set_threads(threads);
    }

    /// Threads of the fluid step.
    pub fn threads(&self) -> usize {
        self.work.fluid.threads()
    }

    /// The force density on the grid, `(fx, fy)` per node (dyn/cm³, grid
    /// order). After [`Model::step`] it is the background body force alone:
    /// the fluid step resets it to that as it reads it, ready for the next
    /// step's spreading. [`Model::spread_only`] gives the density a step
    /// hands to the fluid.
    pub fn force_density(&self) -> &[[f64; 2]] {
        &self.work.force_density
    }

    /// Steps 1–4 of a step without the rest (no schedules, no fluid step,
    /// nothing moves): elastic, swimming and link forces spread onto the body
    /// force, returned as the fluid step would receive them at a step
    /// without scheduled events. For diagnostics and tests: it **changes the
    /// run** — the swimming stage advances every motile cell's tumble clock
    /// by Δt (and may draw a tumble from its random stream, whose event is
    /// not kept), so `spread_only()` then [`Model::step`] is not the run
    /// that `step()` alone would give.
    pub fn spread_only(&mut self) -> &[[f64; 2]] {
        self.fit_buffers();
        self.elastic_forces();
        self.swimming_forces();
        self.link_forces();
        self.spread_forces();
        &self.work.force_density
    }

    /// Rough explicit-coupling limits on Δt (s), one per mechanism, from
    /// `Δt < C μ/S` for a point stiffness S (dyn/cm²), with C calibrated on
    /// the paper's setup (SPEC §4–5: rings stable to ~10× their S_t at
    /// Δt = 1.25 µs, tethers to ~3×, links to ~μ/Δt), and the advective CFL
    /// `u Δt/h < 1/2` with u the channel's Poiseuille estimate. Estimates,
    /// not guarantees.
    pub fn stability_limits(&self) -> Vec<(&'static str, f64)> {
        let p = &self.params;
        let mu = p.mu;
        let mut out = Vec::new();
        if !self.state.cells.is_empty() || p.inflow.enabled {
            let ds = structure::polygon_spacing(p.cell_radius, p.ring_points);
            let bend = p.ring_constants.bend * ds * ds * 4.0;
            out.push((
                "ring stretching (cells.stretch_modulus_dyn_per_cm)",
                125.0 * mu / p.ring_constants.stretch.max(1e-300),
            ));
            out.push((
                "ring bending (cells.bending_modulus_dyn_cm)",
                125.0 * mu / bend.max(1e-300),
            ));
            if p.links.cell_cell || p.links.cell_wall {
                out.push((
                    "links (links.stiffness_dyn_per_cm2)",
                    1.25 * mu / p.links.stiffness.max(1e-300),
                ));
            }
        }
        // One limit per mechanism: the stiffest wall's.
        let walls = &self.state.walls;
        if !walls.is_empty() {
            let stiffest = |f: fn(&Wall) -> f64| walls.iter().map(f).fold(0.0, f64::max);
            out.push((
                "wall tethers (walls[].tether_modulus_dyn_per_cm3)",
                3.75 * mu / stiffest(|w| w.tether).max(1e-300),
            ));
            out.push((
                "wall stretching (walls[].stretch_modulus_dyn_per_cm)",
                125.0 * mu / stiffest(|w| w.stretch).max(1e-300),
            ));
        }
        let g = p.grid;
        let u = (p.body_force.abs() * (g.ly * 0.5).powi(2) / (8.0 * mu)).max(1e-300);
        out.push(("advection (fluid.body_force_dyn_per_cm3)", 0.5 * g.h() / u));
        out
    }

    /// The pressure of the last step (dyn/cm², zero mean, grid order).
    pub fn pressure(&mut self, p: &mut [f64]) {
        self.work.fluid.pressure(p);
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.state.step as f64 * self.params.dt
    }

    /// Makes the point buffers fit the current number of points and
    /// swimmers (allocates only when cells were added beyond the capacity).
    fn fit_buffers(&mut self) {
        let np = self.state.n_points();
        let ns = if self.params.swim.enabled {
            2 * self
                .state
                .cells
                .iter()
                .filter(|c| c.motility.motile)
                .count()
        } else {
            0
        };
        let w = &mut self.work;
        w.force.resize(np + ns, [0.0; 2]);
        w.weights.resize(np + ns, KernelWeights::default());
        w.positions.resize(np + ns, [0.0; 2]);
        w.swim_points.resize(ns, [0.0; 2]);
        w.vel.resize(np, [0.0; 2]);
    }

    /// Advances the model by one time step Δt (paper §3, SPEC §2).
    ///
    /// [`Model::events`] then holds what happened during this step.
    pub fn step(&mut self) -> Result<(), BlowUp> {
        let t0 = Instant::now();
        self.events.clear();
        // Schedules at t = nΔt: insertion and removal every Δt_C, sensing.
        self.scheduled_events();
        self.fit_buffers();
        let t1 = self.work.timers.lap(Stage::Events, t0);
        // 1. Elastic forces of every ring and wall.
        self.elastic_forces();
        let t2 = self.work.timers.lap(Stage::Elastic, t1);
        // 2. Swimming forces of every motile cell (tumbles by their own clock).
        self.swimming_forces();
        let t2 = self.work.timers.lap(Stage::Swim, t2);
        // 3. Link forces (links are updated every Δt_L among the schedules).
        self.link_forces();
        let t3 = self.work.timers.lap(Stage::Links, t2);
        // 4. Spread all forces onto the background body force (put in place
        // by the last fluid step, or here on the first step).
        self.spread_forces();
        let t4 = self.work.timers.lap(Stage::Spread, t3);
        // 5. Solve Navier–Stokes for uⁿ⁺¹ (the force density is reset to
        // the body force as it is read, for the next step).
        let w = &mut self.work;
        let (u, v) = (&mut self.state.u, &mut self.state.v);
        w.fluid.step_refill(u, v, &mut w.force_density, &w.body);
        w.density_is_body = true;
        let t5 = w.timers.lap(Stage::Fluid, t4);
        // 6. Interpolate uⁿ⁺¹ to every point (weights of Xⁿ) and move it.
        self.interpolate_velocity();
        let t6 = self.work.timers.lap(Stage::Interpolate, t5);
        self.move_points()?;
        let t7 = self.work.timers.lap(Stage::Move, t6);
        // 7. Substrate: advect–diffuse with uⁿ⁺¹, uptake at the new centroids.
        self.update_substrate();
        self.work.timers.lap(Stage::Substrate, t7);
        self.state.step += 1;
        Ok(())
    }

    /// One link update now (break, then form; SPEC §5), as the schedule does
    /// every Δt_L; events go to [`Model::events`].
    pub fn update_links(&mut self) -> links::UpdateCounts {
        let counts = links::update(
            &self.params.links,
            &self.params.grid,
            &mut self.state.cells,
            &self.state.walls,
            &mut self.state.links,
            &mut self.work.links,
            (self.params.swim.enabled, self.params.remotile_after_unlink),
            self.state.step,
            &mut self.events,
        );
        self.state.links_formed += counts.formed as u64;
        self.state.links_broken += counts.broken as u64;
        counts
    }

    /// Every cell's footprint, into the workspace, once per use: its
    /// centroid and the weights there, of the grid kernel or of the
    /// fixed-width delta.
    fn centroid_weights(&mut self) {
        let w = &mut self.work;
        w.centroids.clear();
        w.centroids
            .extend(self.state.cells.iter().map(|c| c.ring.centroid()));
        match &self.params.fixed_delta {
            None => {
                w.centroid_weights.clear();
                for &c in &w.centroids {
                    w.centroid_weights.push(KernelWeights::compute(
                        self.params.kernel,
                        &self.params.grid,
                        c,
                    ));
                }
            }
            Some(blob) => {
                w.centroid_blob.fit(blob, w.centroids.len());
                blob.compute(&w.centroids, 0, &mut w.centroid_blob);
            }
        }
    }

    /// Step 7 (SPEC §6).
    fn update_substrate(&mut self) {
        if self.work.substrate.is_none() {
            return;
        }
        self.centroid_weights();
        let w = &mut self.work;
        let footprints = match &self.params.fixed_delta {
            None => Footprints::Kernel(&w.centroid_weights),
            Some(_) => Footprints::Blob(&w.centroid_blob),
        };
        if let Some(sub) = &mut w.substrate {
            sub.step(
                &mut self.state.c,
                &self.state.u,
                &self.state.v,
                footprints,
                self.params.dt,
            );
        }
    }

    /// Mean and minimum substrate over the channel region (0, 0 without).
    pub fn substrate_stats(&self) -> (f64, f64) {
        match &self.work.substrate {
            Some(s) => s.mean_min(&self.state.c),
            None => (0.0, 0.0),
        }
    }

    /// Total substrate over the region (cm²); 0 without substrate.
    pub fn substrate_total(&self) -> f64 {
        self.work
            .substrate
            .as_ref()
            .map_or(0.0, |s| s.total(&self.state.c))
    }

    /// Removal (every step), insertion every Δt_C (SPEC §7), sensing at each
    /// sensing time (SPEC §4).
    fn scheduled_events(&mut self) {
        let step = self.state.step;
        // Removal is checked every step, not only every Δt_C as SPEC §2 lists
        // it: at 1000 µm/s a cell crosses the 6.25 µm of the two removal
        // zones and the periodic seam in well under Δt_C (8000 steps).
        self.remove_cells();
        if step > 0 && step.is_multiple_of(self.params.inflow.every) && self.params.inflow.enabled {
            self.try_insert_cell();
        }
        if step.is_multiple_of(self.params.link_every) {
            self.update_links();
        }
        if step.is_multiple_of(self.params.sensing_every) {
            let tp = self.params.tumble;
            let signal = self.params.signal;
            if self.params.senses_substrate {
                self.centroid_weights();
            }
            let w = &mut self.work;
            for (k, cell) in self.state.cells.iter_mut().enumerate() {
                let c = match (signal, &w.substrate, &self.params.fixed_delta) {
                    (Some(f), _, _) => f.at(cell.ring.centroid()),
                    (None, Some(sub), None) if self.params.senses_substrate => {
                        sub.sense(&self.state.c, &self.region, &w.centroid_weights[k])
                    }
                    (None, Some(sub), Some(_)) if self.params.senses_substrate => {
                        sub.sense_blob(&self.state.c, &self.region, &w.centroid_blob, k)
                    }
                    _ => 0.0,
                };
                if cell.motility.motile {
                    cell.motility.sense(c, &tp);
                }
            }
        }
    }

    /// Removes cells whose centroid is in the outflow zone or upstream of
    /// the removal line; their links go with them.
    fn remove_cells(&mut self) {
        let (down, up) = (
            self.params.inflow.remove_downstream,
            self.params.inflow.remove_upstream,
        );
        if down.is_none() && up.is_none() {
            return;
        }
        let step = self.state.step;
        let mut k = 0;
        while k < self.state.cells.len() {
            let c = self.state.cells[k].ring.centroid();
            let kind = if down.is_some_and(|x| c[0] > x) {
                Some(EventKind::RemovedDownstream)
            } else if up.is_some_and(|x| c[0] < x) {
                Some(EventKind::RemovedUpstream)
            } else {
                None
            };
            match kind {
                Some(kind) => {
                    let cell = self.state.cells.remove(k);
                    self.state.cells_removed += 1;
                    // its links go with it; partners may become free
                    let before = self.state.links.len();
                    self.state.links.retain(|l| !l.touches_cell(cell.id));
                    if self.state.links.len() != before {
                        let (swim, remotile) =
                            (self.params.swim.enabled, self.params.remotile_after_unlink);
                        for other in &mut self.state.cells {
                            let n = self
                                .state
                                .links
                                .iter()
                                .filter(|l| l.touches_cell(other.id))
                                .count() as u32;
                            other.set_links(n, remotile, swim);
                        }
                    }
                    self.events.push(Event {
                        step,
                        kind,
                        cell: cell.id,
                        value: 0.0,
                        at: c,
                    });
                }
                None => k += 1,
            }
        }
    }

    /// One insertion attempt: a point drawn uniformly in the inflow box gets
    /// a new cell with a random swimming direction if it is at least
    /// `min_spacing` from every centroid. Three draws per attempt, accepted or
    /// not, so the stream is the same on every grid.
    fn try_insert_cell(&mut self) {
        let f = &self.params.inflow;
        let rng = &mut self.state.insertion_rng;
        let x = f.box_min[0] + rng.gen::<f64>() * (f.box_max[0] - f.box_min[0]);
        let y = f.box_min[1] + rng.gen::<f64>() * (f.box_max[1] - f.box_min[1]);
        let direction = rng.gen::<f64>() * std::f64::consts::TAU;
        let p = [x, y];
        let grid = self.params.grid;
        let clear = self.state.cells.iter().all(|c| {
            let d = grid.min_image(c.ring.centroid(), p);
            d[0].hypot(d[1]) >= f.min_spacing
        });
        if !clear {
            return;
        }
        let id = self.state.next_cell_id;
        self.state.next_cell_id += 1;
        let ring = make_ring(&self.params, p, 1.0, direction);
        let axis = direction - ring.orientation_with(&self.params.ring_basis);
        let rng = microbe::stream(self.params.seed, Purpose::Cell, id);
        self.state.cells.push(Cell {
            id,
            ring,
            motility: Motility::new(
                self.params.swim.enabled,
                axis,
                self.params.tumble.rate0,
                rng,
            ),
            n_links: 0,
        });
        self.state.cells_inserted += 1;
        self.events.push(Event {
            step: self.state.step,
            kind: EventKind::Inserted,
            cell: id,
            value: direction,
            at: p,
        });
    }

    /// Step 2: the two flagellar point forces of every motile cell, after
    /// advancing its run-and-tumble clock.
    fn swimming_forces(&mut self) {
        if !self.params.swim.enabled {
            return;
        }
        let t = self.time();
        let dt = self.params.dt;
        let np = self.work.vel.len();
        let mut s = 0;
        for cell in &mut self.state.cells {
            if !cell.motility.motile {
                continue;
            }
            if let Some(angle) = cell.motility.advance(dt) {
                self.events.push(Event {
                    step: self.state.step,
                    kind: EventKind::Tumble,
                    cell: cell.id,
                    value: angle,
                    at: cell.ring.centroid(),
                });
            }
            let c = cell.ring.centroid();
            let theta = cell.swim_direction(&self.params.ring_basis);
            for (x, f) in microbe::swim_forces(&self.params.swim, c, theta, t, cell.motility.phase)
            {
                self.work.swim_points[s] = x;
                self.work.force[np + s] = f;
                s += 1;
            }
        }
    }

    /// Step 1: ring stretching + bending, wall tethers + stretching.
    fn elastic_forces(&mut self) {
        let mut o = 0;
        for wall in &self.state.walls {
            let n = wall.len();
            wall.elastic_forces(&mut self.work.force[o..o + n]);
            o += n;
        }
        for cell in &self.state.cells {
            let n = cell.ring.len();
            cell.ring.elastic_forces(&mut self.work.force[o..o + n]);
            o += n;
        }
    }

    /// Step 3: link forces onto the point forces.
    fn link_forces(&mut self) {
        let w = &mut self.work;
        links::add_forces(
            &self.params.links,
            &self.params.grid,
            &self.state.cells,
            &self.state.walls,
            &self.state.links,
            &mut w.links,
            &mut w.force,
        );
    }

    /// Step 4: kernel weights of every point (once per step), spreading, and
    /// the body force G on the channel region (already in place when the
    /// last fluid step reset the density to it).
    fn spread_forces(&mut self) {
        let grid = &self.params.grid;
        let w = &mut self.work;
        if !w.density_is_body {
            for (f, &g) in w.force_density.iter_mut().zip(&w.body) {
                *f = [g, 0.0];
            }
        }
        w.density_is_body = false;
        let walls = self.state.walls.iter().map(|w| &w.points[..]);
        let cells = self.state.cells.iter().map(|c| &c.ring.points[..]);
        let all = walls.chain(cells).chain([&w.swim_points[..]]);
        match &self.params.fixed_delta {
            // Every point under the grid kernel: its weights, computed once
            // and kept for the interpolation, spread batch by batch.
            None => {
                let mut o = 0;
                for pts in all {
                    w.positions[o..o + pts.len()].copy_from_slice(pts);
                    o += pts.len();
                }
                let (forces, density) = (&w.force, &mut w.force_density);
                ib::compute_weights_then(
                    self.params.kernel,
                    grid,
                    &w.positions[..o],
                    &mut w.weights,
                    |first, batch| {
                        let f = &forces[first..first + batch.len()];
                        ib::spread(grid, batch, f, density);
                    },
                );
            }
            // Every point under the fixed-width delta: its weights, computed
            // once and kept for the interpolation, then the spreading.
            Some(blob) => {
                w.blob_weights.fit(blob, w.force.len());
                let mut o = 0;
                for pts in all {
                    blob.compute(pts, o, &mut w.blob_weights);
                    o += pts.len();
                }
                let inv_area = 1.0 / grid.cell_area();
                w.blob_weights
                    .spread(0, &w.force[..o], &mut w.force_density, inv_area);
            }
        }
    }

    /// Step 6, first half: the velocity `U = J uⁿ⁺¹` of every structure
    /// point, with the kernel weights of `Xⁿ` or under the fixed-width
    /// footprint at `Xⁿ`.
    fn interpolate_velocity(&mut self) {
        let w = &mut self.work;
        let uv = w.fluid.packed_velocity();
        let stride = w.fluid.row_stride();
        match &self.params.fixed_delta {
            None => {
                let np = w.vel.len();
                ib::interpolate(&self.params.grid, &w.weights[..np], uv, stride, &mut w.vel);
            }
            Some(_) => w.blob_weights.interpolate(0, uv, stride, &mut w.vel),
        }
    }

    /// Step 6: `Xⁿ⁺¹ = Xⁿ + Δt U`, with the blow-up check on `U`.
    fn move_points(&mut self) -> Result<(), BlowUp> {
        let dt = self.params.dt;
        let limit2 = self.params.speed_limit * self.params.speed_limit;
        let vel = &self.work.vel;
        // A NaN or a speed beyond the bound anywhere (one branch-free pass
        // that vectorises; the first such point is looked for only then).
        let beyond = |v: &[f64; 2]| {
            let s2 = v[0] * v[0] + v[1] * v[1];
            s2.is_nan() | (s2 > limit2)
        };
        let blown = vel.iter().fold(false, |b, v| b | beyond(v));
        let mut o = 0;
        let structures = self
            .state
            .walls
            .iter_mut()
            .map(|w| &mut w.points)
            .chain(self.state.cells.iter_mut().map(|c| &mut c.ring.points));
        for pts in structures {
            for (p, v) in pts.iter_mut().zip(&vel[o..]) {
                p[0] += dt * v[0];
                p[1] += dt * v[1];
            }
            o += pts.len();
        }
        if blown {
            // The points have moved: the state is that of step n+1.
            self.state.step += 1;
            let k = vel.iter().position(beyond).unwrap_or(0);
            let v = vel[k];
            let p = self.state.points().nth(k).copied().unwrap_or([f64::NAN; 2]);
            return Err(BlowUp {
                step: self.state.step,
                time_s: self.state.step as f64 * dt,
                what: format!(
                    "Lagrangian point {k} ({}) at ({:.3}, {:.3}) µm moves at {:.4e} µm/s, beyond the bound {:.4e} µm/s (time.max_cfl · h/Δt)",
                    self.describe_point(k),
                    p[0] / UM,
                    p[1] / UM,
                    (v[0] * v[0] + v[1] * v[1]).sqrt() / UM,
                    self.params.speed_limit / UM
                ),
            });
        }
        // Keep each cell's centroid in the box (shift whole rings by a period).
        let grid = self.params.grid;
        for cell in &mut self.state.cells {
            let c = cell.ring.centroid();
            let w = grid.wrap(c);
            if w != c {
                cell.ring.translate([w[0] - c[0], w[1] - c[1]]);
            }
        }
        Ok(())
    }

    /// Cells holding a link to a wall marked `true` in `side`, and cells
    /// holding one to a wall marked `false` (a cell linked to both counts in
    /// both); `side` as [`Scenario::upper_walls`].
    pub fn wall_linked_by_side(&self, side: &[bool]) -> (usize, usize) {
        let (mut yes, mut no) = (0, 0);
        for c in &self.state.cells {
            let (mut y, mut n) = (false, false);
            for l in self.state.links.iter().filter(|l| l.cell == c.id) {
                if let links::Target::Wall { wall, .. } = l.target {
                    if side.get(wall as usize).copied().unwrap_or(false) {
                        y = true;
                    } else {
                        n = true;
                    }
                }
            }
            yes += usize::from(y);
            no += usize::from(n);
        }
        (yes, no)
    }

    /// The biofilm on each side: cells attached to a wall marked `true` in
    /// `side` directly or through a chain of cell–cell links, and the same
    /// for the walls marked `false` (a cluster bridging both counts in
    /// both); `side` as [`Scenario::upper_walls`]. The paper's "number of
    /// cells in the biofilm on the upper wall" (§4.3).
    pub fn biofilm_by_side(&self, side: &[bool]) -> (usize, usize) {
        let cells = &self.state.cells;
        let index: std::collections::HashMap<u64, usize> =
            cells.iter().enumerate().map(|(k, c)| (c.id, k)).collect();
        let mut neighbours = vec![Vec::new(); cells.len()];
        // reached[k][s]: cell k is attached to a wall of side s (0 true, 1 false)
        let mut reached = vec![[false; 2]; cells.len()];
        let mut queue = Vec::new();
        for l in &self.state.links {
            let Some(&a) = index.get(&l.cell) else {
                continue;
            };
            match l.target {
                links::Target::Cell { cell, .. } => {
                    if let Some(&b) = index.get(&cell) {
                        neighbours[a].push(b);
                        neighbours[b].push(a);
                    }
                }
                links::Target::Wall { wall, .. } => {
                    let s = usize::from(!side.get(wall as usize).copied().unwrap_or(false));
                    if !reached[a][s] {
                        reached[a][s] = true;
                        queue.push((a, s));
                    }
                }
            }
        }
        while let Some((a, s)) = queue.pop() {
            for &b in &neighbours[a] {
                if !reached[b][s] {
                    reached[b][s] = true;
                    queue.push((b, s));
                }
            }
        }
        let count = |s: usize| reached.iter().filter(|r| r[s]).count();
        (count(0), count(1))
    }

    /// Which structure the flat point index `k` belongs to.
    pub fn describe_point(&self, mut k: usize) -> String {
        for (i, w) in self.state.walls.iter().enumerate() {
            if k < w.len() {
                return format!("wall {i}, point {k}");
            }
            k -= w.len();
        }
        for c in &self.state.cells {
            if k < c.ring.len() {
                return format!("cell {}, point {k}", c.id);
            }
            k -= c.ring.len();
        }
        "unknown".into()
    }

    /// Largest fluid speed on the grid (cm/s) and its node; NaN if any value
    /// is not finite.
    pub fn max_fluid_speed(&self) -> (f64, usize) {
        let mut best = (0.0f64, 0usize);
        for (k, (u, v)) in self.state.u.iter().zip(&self.state.v).enumerate() {
            let s2 = u * u + v * v;
            if !s2.is_finite() {
                return (f64::NAN, k);
            }
            if s2 > best.0 {
                best = (s2, k);
            }
        }
        (best.0.sqrt(), best.1)
    }

    /// Checks the whole fluid field against the speed bound.
    pub fn check_fluid(&self) -> Result<f64, BlowUp> {
        let (s, k) = self.max_fluid_speed();
        if s.is_nan() || s > self.params.speed_limit {
            let g = &self.params.grid;
            let (i, j) = (k % g.nx, k / g.nx);
            let p = g.node(i, j);
            return Err(BlowUp {
                step: self.state.step,
                time_s: self.time(),
                what: format!(
                    "fluid speed {:.4e} µm/s at node ({i}, {j}) = ({:.3}, {:.3}) µm, beyond the bound {:.4e} µm/s",
                    s / UM,
                    p[0] / UM,
                    p[1] / UM,
                    self.params.speed_limit / UM
                ),
            });
        }
        Ok(s)
    }

    /// Volume flux through the channel (cm²/s): `∫u dy` over the fluid region,
    /// averaged over x.
    pub fn flow_rate(&self) -> f64 {
        let g = &self.params.grid;
        let s: f64 = self
            .state
            .u
            .iter()
            .zip(&self.region)
            .filter(|(_, &r)| r)
            .map(|(u, _)| *u)
            .sum();
        s * g.hy / g.nx as f64
    }
}

/// A ring of the model's mechanics centred at `c` (cm), initially an
/// area-preserving ellipse of axis ratio `aspect` whose long axis points
/// along `angle` (rad); its stress-free reference is the circle.
pub fn make_ring(params: &Params, c: [f64; 2], aspect: f64, angle: f64) -> Ring {
    let r = params.cell_radius;
    let n = params.ring_points;
    let reference = structure::circle_points(c, r, n, angle);
    let (a, b) = (r * aspect.sqrt(), r / aspect.sqrt());
    let (sa, ca) = angle.sin_cos();
    let current = (0..n)
        .map(|m| {
            let t = 2.0 * std::f64::consts::PI * m as f64 / n as f64;
            let (x, y) = (a * t.cos(), b * t.sin());
            [c[0] + ca * x - sa * y, c[1] + sa * x + ca * y]
        })
        .collect();
    Ring::new(
        &reference,
        current,
        params.rest_length_ratio,
        params.ring_constants,
    )
}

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
    Output(#[from] crate::output::OutputError),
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
    pub last: crate::output::Diagnostics,
    /// Microseconds per step of each stage.
    pub stage_us_per_step: std::collections::BTreeMap<String, f64>,
    /// Threads of the fluid step (1: serial; the results are the same).
    pub fluid_threads: usize,
}

/// Steps between pictures (`output.png_interval_s`) and the steps of the
/// explicit picture times (`output.png_times_s`); warns about times past
/// the end of the run.
fn picture_schedule(scenario: &Scenario) -> (Option<u64>, Vec<u64>) {
    let dt = scenario.time.dt_s;
    let every = scenario
        .output
        .png_interval_s
        .map(|c| ((c / dt).round() as u64).max(1));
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
    (every, scenario.png_steps())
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
    outputs: Option<crate::output::Outputs>,
    output_every: u64,
    checkpoint_every: Option<u64>,
    vtk: Option<(u64, crate::output::VtkWriter)>,
    png_every: Option<u64>,
    /// Steps of the explicit picture times (`output.png_times_s`), sorted.
    png_steps: Vec<u64>,
    last: crate::output::Diagnostics,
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
        let output_every =
            ((scenario.output.interval_s / scenario.time.dt_s).round() as u64).max(1);
        let resolved = scenario.resolved();
        let outputs = match out_dir {
            Some(d) => Some(crate::output::Outputs::create(
                d,
                &resolved_toml(&model, &resolved),
            )?),
            None => None,
        };
        let checkpoint_every = scenario
            .output
            .checkpoint_interval_s
            .map(|c| ((c / scenario.time.dt_s).round() as u64).max(1));
        let vtk = match (out_dir, scenario.output.vtk_interval_s) {
            (Some(d), Some(i)) => Some((
                ((i / scenario.time.dt_s).round() as u64).max(1),
                crate::output::VtkWriter::new(d, None)?,
            )),
            _ => None,
        };
        let (png_every, png_steps) = picture_schedule(&scenario);
        Ok(Simulation {
            model,
            scenario: resolved,
            outputs,
            output_every,
            checkpoint_every,
            vtk,
            png_every,
            png_steps,
            last: Default::default(),
            stop: Default::default(),
        })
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
        let ck: crate::output::Checkpoint =
            serde_json::from_slice(&bytes).map_err(|e| ScenarioError::Parse {
                origin: ck_path.display().to_string(),
                message: e.to_string(),
            })?;
        let mut model = Model::from_scenario(&scenario)?;
        let st = &ck.state;
        let consistent = ck.format == crate::output::CHECKPOINT_FORMAT
            && st.u.len() == model.state.u.len()
            && st.v.len() == model.state.v.len()
            && st.c.len() == model.state.c.len()
            && st.walls.len() == model.state.walls.len()
            && st
                .walls
                .iter()
                .zip(&model.state.walls)
                .all(|(a, b)| a.len() == b.len())
            && st
                .cells
                .iter()
                .all(|c| c.ring.len() == model.params.ring_points)
            && st.cells.windows(2).all(|w| w[0].id < w[1].id)
            && st.links.iter().all(|l| {
                let ok_a = links::cell_index(&st.cells, l.cell)
                    .is_some_and(|i| (l.point as usize) < st.cells[i].ring.len());
                let ok_b = match l.target {
                    links::Target::Cell { cell, point } => links::cell_index(&st.cells, cell)
                        .is_some_and(|i| (point as usize) < st.cells[i].ring.len()),
                    links::Target::Wall { wall, point } => st
                        .walls
                        .get(wall as usize)
                        .is_some_and(|w| (point as usize) < w.len()),
                };
                ok_a && ok_b
            });
        if !consistent {
            return Err(ScenarioError::Parse {
                origin: ck_path.display().to_string(),
                message: "the checkpoint does not match the scenario (grid, walls, ring points, substrate or links differ, or the format)".into(),
            }
            .into());
        }
        if scenario.end_step() <= ck.state.step {
            let dt = scenario.time.dt_s;
            return Err(RunError::NothingToResume {
                step: ck.state.step,
                time_s: crate::output::format_time(ck.state.step as f64 * dt, dt),
                end_s: crate::output::format_time(scenario.time.end_s, dt),
            });
        }
        model.state = ck.state;
        let output_every =
            ((scenario.output.interval_s / scenario.time.dt_s).round() as u64).max(1);
        let checkpoint_every = scenario
            .output
            .checkpoint_interval_s
            .map(|c| ((c / scenario.time.dt_s).round() as u64).max(1));
        if !sets.is_empty() {
            crate::output::write_atomic(&path, scenario.to_toml().as_bytes())?;
        }
        let outputs = Some(crate::output::Outputs::reopen(
            dir,
            model.state.step,
            output_every,
        )?);
        let vtk = match scenario.output.vtk_interval_s {
            Some(i) => Some((
                ((i / scenario.time.dt_s).round() as u64).max(1),
                crate::output::VtkWriter::new(dir, Some(model.state.step))?,
            )),
            None => None,
        };
        let (png_every, png_steps) = picture_schedule(&scenario);
        Ok(Simulation {
            model,
            scenario,
            outputs,
            output_every,
            checkpoint_every,
            vtk,
            png_every,
            png_steps,
            last: Default::default(),
            stop: Default::default(),
        })
    }

    /// Steps between output rows.
    pub fn output_every(&self) -> u64 {
        self.output_every
    }

    fn record(&mut self) -> Result<(), RunError> {
        let t = Instant::now();
        let speed = self.model.check_fluid()?;
        self.last = crate::output::Diagnostics::of(&self.model, speed);
        if let Some(o) = &mut self.outputs {
            o.record(&self.model, &self.last)?;
        }
        self.model.work.timers.lap(Stage::Output, t);
        Ok(())
    }

    /// A ParaView frame and a picture if due at this step.
    fn vtk_frame(&mut self) -> Result<(), RunError> {
        let t = Instant::now();
        if let Some((every, w)) = &mut self.vtk {
            if self.model.state.step.is_multiple_of(*every) {
                w.frame(&mut self.model)?;
            }
        }
        if let Some(o) = &self.outputs {
            let step = self.model.state.step;
            let due = self.png_every.is_some_and(|e| step.is_multiple_of(e))
                || self.png_steps.binary_search(&step).is_ok();
            if due {
                let dir = o.dir().join("frames");
                std::fs::create_dir_all(&dir).map_err(|e| crate::output::OutputError {
                    path: dir.clone(),
                    source: e,
                })?;
                let path = dir.join(crate::output::frame_file_name(
                    self.model.state.step,
                    self.model.params.dt,
                ));
                crate::render::Frame::of(&self.model)
                    .draw()
                    .save_png(&path)
                    .map_err(|e| crate::output::OutputError { path, source: e })?;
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
            if self.model.state.step.is_multiple_of(self.output_every)
                || self.model.state.step == end_step
            {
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
                if interrupted
                    || self
                        .checkpoint_every
                        .is_some_and(|c| step.is_multiple_of(c))
                {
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
