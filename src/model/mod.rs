//! The model layer: the structures, microbes, links and substrate, the cell
//! and event types, and [`Model`] (state + workspace) with its time step,
//! the paper's §3 algorithm. It knows the numerics below it, nothing of the
//! scenario file or the run loop above (the model of a scenario is built in
//! `scenario::build`).
//!
//! [`Model::step`] is the paper's seven-step list (SPEC §2); the stages that
//! belong to later capabilities (links, substrate) join it there.
//! [`State`] holds everything a checkpoint needs (fields, points, cells,
//! clock); [`Workspace`] holds what can be rebuilt (FFT plans, force
//! buffers, kernel weights, timers).

pub mod cell;
pub mod growth;
pub mod implicit;
pub mod links;
pub mod microbe;
pub mod no_slip;
pub mod structure;
pub mod substrate;

pub use cell::{Cell, Event, EventKind};

use crate::numerics::delta::{
    self as ib, Blob, BlobWeights, DeltaKernel, KernelWeights, PairWeights, Scheme,
};
use crate::numerics::fluid::FluidSolver;
use crate::numerics::grid::Grid;
use crate::numerics::source::SourceFlow;
use crate::numerics::units::UM;
use links::{Link, LinkParams, LinkWorkspace};
use microbe::{LinearField, Motility, Purpose, SwimParams, TumbleParams};
use rand::Rng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};
use structure::{Ring, RingConstants, Wall};
use substrate::{Footprints, SubstrateParams, SubstrateSolver, WallSubstrate};

/// Grid nodes from which [`Model::auto_threads`] runs the fluid step on two
/// threads: 256×128. At 256×128 and 512×256 two threads measured faster
/// than one, at 128×64 not (docs/PERFORMANCE.md, "Threads").
pub const AUTO_THREADS_MIN_NODES: usize = 256 * 128;

pub use structure::auto_ring_points;

/// Physical and numerical parameters of a run, in CGS.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// The grid.
    pub grid: Grid,
    /// Time step (s).
    pub dt: f64,
    /// How the points are advanced: every force explicit, or the walls' and
    /// rings' elastic forces and the links implicit against a measured mobility.
    pub integrator: implicit::Integrator,
    /// With the semi-implicit integrator, how the walls are held: tethered,
    /// or at their anchors by the no-slip condition's force ([`no_slip`]).
    pub walls: no_slip::Walls,
    /// With the semi-implicit integrator, how `V` is solved for
    /// ([`implicit::ImplicitScheme`]).
    pub implicit_scheme: implicit::ImplicitScheme,
    /// Density (g/cm³).
    pub rho: f64,
    /// Viscosity (g/(cm·s)).
    pub mu: f64,
    /// Background body force along x on the channel region (dyn/cm³).
    pub body_force: f64,
    /// Discrete delta function.
    pub kernel: DeltaKernel,
    /// Vector kernels of the step (the same numbers with any).
    pub backend: crate::numerics::simd::Backend,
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
    /// How forces are spread and velocities interpolated: the paper's
    /// kernel for both components, or the divergence-free pair (with the
    /// grid kernel only; checked by the scenario).
    pub scheme: Scheme,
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
    /// Growth, division, EPS and detachment on the biological clock, if on.
    pub growth: Option<growth::GrowthParams>,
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
    /// Points drawn per attempt (the first clear one is used).
    pub draws: u32,
    /// Removal beyond this x (cm).
    pub remove_downstream: Option<f64>,
    /// Removal below this x (cm).
    pub remove_upstream: Option<f64>,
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
    /// Cells removed since the start (through the outflow or upstream, or
    /// detached from the biofilm).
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
    /// Biological steps taken; the biological time is `bio_steps · Δt_bio`.
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub bio_steps: u64,
    /// Biomass grown since the start (cm², as area).
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub biomass_grown: f64,
    /// Substrate consumed by growth since the start (cm², as `c·area`).
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub substrate_consumed: f64,
    /// Biomass of the cells that detached or left (cm²).
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub biomass_lost: f64,
    /// Biomass of the cells inserted by the inflow (cm²).
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub biomass_inserted: f64,
    /// Divisions since the start.
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub divisions: u64,
    /// The stream of random division planes (`None` without growth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub division_rng: Option<Pcg64>,
    /// The growing cells' source density `s` (1/s, grid order, zero sum)
    /// of the last source update: the projection's `D₀·u = s` (empty
    /// without growth).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub source: Vec<f64>,
}

fn is_zero_u64(x: &u64) -> bool {
    *x == 0
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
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
    /// The biological clock: growth, division, EPS, detachment, the
    /// substrate's relaxation, and the cells' sources.
    Growth,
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
    /// The semi-implicit integrator's velocities (step 6, with
    /// `time.integrator = "semi-implicit"`).
    Implicit,
    /// Moving the points (step 6).
    Move,
    /// Substrate advection, diffusion and uptake (step 7).
    Substrate,
    /// Writing outputs (in the run loop).
    Output,
}

impl Stage {
    /// Every stage, in step order.
    pub const ALL: [Stage; 12] = [
        Stage::Events,
        Stage::Growth,
        Stage::Elastic,
        Stage::Swim,
        Stage::Links,
        Stage::Spread,
        Stage::Fluid,
        Stage::Interpolate,
        Stage::Implicit,
        Stage::Move,
        Stage::Substrate,
        Stage::Output,
    ];

    /// Name used in `summary.json` and the benchmark tables.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Events => "events",
            Stage::Growth => "growth",
            Stage::Elastic => "elastic",
            Stage::Swim => "swim",
            Stage::Links => "links",
            Stage::Substrate => "substrate",
            Stage::Spread => "spread",
            Stage::Fluid => "fluid",
            Stage::Interpolate => "interpolate",
            Stage::Implicit => "implicit",
            Stage::Move => "move",
            Stage::Output => "output",
        }
    }
}

/// Accumulated wall time per stage.
#[derive(Clone, Debug, Default)]
pub struct StageTimers {
    /// Time per stage, indexed like [`Stage::ALL`].
    pub total: [Duration; 12],
}

impl StageTimers {
    /// Adds the time since `since` to `stage` and returns now.
    #[inline]
    pub fn lap(&mut self, stage: Stage, since: Instant) -> Instant {
        let now = Instant::now();
        self.total[stage as usize] += now - since;
        now
    }

    /// The time accumulated since `earlier` (a copy taken before).
    pub fn since(&self, earlier: &StageTimers) -> StageTimers {
        let mut d = self.clone();
        for (t, e) in d.total.iter_mut().zip(earlier.total.iter()) {
            *t = t.saturating_sub(*e);
        }
        d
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
    /// The divergence-free scheme's weights of every point, same order as
    /// `force` (empty with the standard scheme).
    pairs: Vec<PairWeights>,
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
    /// Sources and their flow of growing cells (`None`
    /// without growth).
    growth: Option<GrowthWork>,
    /// The semi-implicit integrator's drag and structure matrices.
    implicit: implicit::ImplicitWork,
    /// The walls' no-slip solve and its flow (`time.walls = "no-slip"`).
    no_slip: Option<NoSlipWork>,
    /// Per-stage wall time.
    pub timers: StageTimers,
}

/// Every wall's points (or anchors, as `of` picks), flat, walls in order:
/// the order of the walls' points in the step's flat arrays.
fn flat_wall_points(walls: &[Wall], of: impl Fn(&Wall) -> &Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    walls.iter().flat_map(|w| of(w).iter().copied()).collect()
}

/// The walls' no-slip stage's workspace (`time.walls = "no-slip"`).
#[derive(Debug)]
struct NoSlipWork {
    /// The walls' block-circulant mobility, inverted.
    solve: no_slip::NoSlip,
    /// The fluid of the multiplier's flow: from rest, advection off.
    fluid: FluidSolver,
    /// The flow `(Δt/ρ) E S Λ` (cm/s, grid order).
    u: Vec<f64>,
    v: Vec<f64>,
    /// `S Λ` (dyn/cm³).
    density: Vec<[f64; 2]>,
    /// The flow at every point (cm/s).
    vel: Vec<[f64; 2]>,
    /// The multiplier flow's pressure (dyn/cm², grid order), for
    /// [`Model::pressure`].
    pressure: Vec<f64>,
}

/// The growth stage's workspace: the source density and its flow, the
/// the sink's nodes, and per-cell scratch.
#[derive(Debug)]
struct GrowthWork {
    flow: SourceFlow,
    /// Source density `s` per node (1/s).
    s: Vec<f64>,
    /// The source flow `u_s = G Δ₀⁻¹ s` (cm/s, grid order).
    us: Vec<f64>,
    vs: Vec<f64>,
    /// `(us, vs)` packed per node, for the interpolation.
    packed: Vec<[f64; 2]>,
    /// The source flow interpolated to every structure point (cm/s).
    vel: Vec<[f64; 2]>,
    /// Some cell's source is on (else the flow is zero and skipped).
    active: bool,
    /// Nodes a cell's ring or kernel reaches (the sink avoids them).
    covered: Vec<bool>,
    conc: Vec<f64>,
    attached: Vec<bool>,
    rates: Vec<f64>,
    divisions: Vec<growth::Division>,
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

impl Model {
    /// Assembles a model from parameters, a state and the channel region,
    /// building the workspace.
    pub fn new(params: Params, state: State, region: Vec<bool>) -> Model {
        let grid = params.grid;
        let mut fluid =
            FluidSolver::with_backend(grid, params.rho, params.mu, params.dt, params.backend);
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
            pairs: Vec::new(),
            links: LinkWorkspace::default(),
            substrate: params.substrate.map(|p| {
                let edges = structure::blocked_edges(&grid, &state.walls);
                SubstrateSolver::new(grid, p, &region, &edges, &params.wall_substrate)
            }),
            centroid_weights: Vec::with_capacity(256),
            centroids: Vec::with_capacity(256),
            centroid_blob: BlobWeights::default(),
            blob_weights: BlobWeights::default(),
            growth: params.growth.map(|_| GrowthWork {
                flow: SourceFlow::new(grid),
                s: vec![0.0; grid.len()],
                us: vec![0.0; grid.len()],
                vs: vec![0.0; grid.len()],
                packed: vec![[0.0; 2]; grid.len()],
                vel: Vec::with_capacity(np * 4),
                active: false,
                covered: vec![false; grid.len()],
                conc: Vec::with_capacity(1024),
                attached: Vec::with_capacity(1024),
                rates: Vec::with_capacity(1024),
                divisions: Vec::new(),
            }),
            implicit: implicit::ImplicitWork::default(),
            no_slip: None,
            timers: StageTimers::default(),
        };
        let mut model = Model {
            params,
            state,
            region,
            work,
            events: Vec::with_capacity(1024),
        };
        model.source_flow_from_state();
        model.calibrate_semi_implicit();
        model
    }

    /// With the semi-implicit integrator, the mobilities it solves with,
    /// measured by fluid steps from rest on a fluid of its own (the run's is
    /// not touched), on each wall at its anchors ([`implicit::Modes::wall`],
    /// 4 steps a straight wall; with `time.walls = "no-slip"` instead the
    /// walls together, [`no_slip::NoSlip::calibrate`], 8 steps for the
    /// channel's two) and on a lone ring of the scenario's cells at
    /// the box centre ([`implicit::Modes::ring`], 2N steps;
    /// [`implicit::calibrate_rigid`], 3; [`implicit::calibrate_ring`], 40),
    /// so that the result depends on the parameters alone and a resumed run
    /// gets the same numbers bit for bit. Once, at the start.
    fn calibrate_semi_implicit(&mut self) {
        if self.params.integrator != implicit::Integrator::SemiImplicit {
            return;
        }
        self.work.implicit.scheme = self.params.implicit_scheme;
        let p = &self.params;
        let grid = p.grid;
        let ring = make_ring(p, [0.5 * grid.lx, 0.5 * grid.ly], 1.0, 0.0);
        let x = &ring.points;
        let n = x.len();
        let mut fluid = FluidSolver::with_backend(grid, p.rho, p.mu, p.dt, p.backend);
        fluid.set_advection(false);
        let mut kernel = Vec::new();
        let mut blob = BlobWeights::default();
        let weigh =
            |x: &[[f64; 2]], kernel: &mut Vec<KernelWeights>, blob: &mut BlobWeights| match &p
                .fixed_delta
            {
                None => {
                    kernel.resize(x.len(), KernelWeights::default());
                    ib::compute_weights(p.kernel, &grid, x, kernel);
                }
                Some(b) => {
                    blob.fit(b, x.len());
                    b.compute(x, 0, blob);
                }
            };
        let (mut u, mut v) = (vec![0.0; grid.len()], vec![0.0; grid.len()]);
        let mut density = vec![[0.0; 2]; grid.len()];
        let inv_area = 1.0 / grid.cell_area();
        // One fluid step from rest under the point forces f at the weighed
        // points, interpolated back to them.
        let mut mobility =
            |kernel: &[KernelWeights], blob: &BlobWeights, f: &[[f64; 2]], out: &mut [[f64; 2]]| {
                u.fill(0.0);
                v.fill(0.0);
                density.fill([0.0; 2]);
                match &p.fixed_delta {
                    None => ib::spread(&grid, kernel, f, &mut density),
                    Some(_) => blob.spread(0, f, &mut density, inv_area),
                }
                fluid.step(&mut u, &mut v, &density);
                let (uv, stride) = (fluid.packed_velocity(), fluid.row_stride());
                match &p.fixed_delta {
                    None => ib::interpolate(&grid, kernel, uv, stride, out),
                    Some(_) => blob.interpolate(0, uv, stride, out),
                }
            };
        if p.walls == no_slip::Walls::NoSlip {
            let anchors = flat_wall_points(&self.state.walls, |w| &w.anchors);
            weigh(&anchors, &mut kernel, &mut blob);
            let solve =
                no_slip::NoSlip::calibrate(&self.state.walls, grid.nx, grid.lx, |f, out| {
                    mobility(&kernel, &blob, f, out)
                })
                .expect(
                    "time.walls = \"no-slip\": the walls were checked when the model was built",
                );
            tracing::debug!(
                "no-slip walls: {} unknowns a grid column, {} eigenvalues left out",
                solve.block(),
                solve.dropped()
            );
            let mut fluid = FluidSolver::with_backend(grid, p.rho, p.mu, p.dt, p.backend);
            fluid.set_advection(false);
            self.work.no_slip = Some(NoSlipWork {
                solve,
                fluid,
                u: vec![0.0; grid.len()],
                v: vec![0.0; grid.len()],
                density: vec![[0.0; 2]; grid.len()],
                vel: Vec::new(),
                pressure: vec![0.0; grid.len()],
            });
            self.work.implicit.fixed_walls = true;
        }
        let mut wall_modes = Vec::with_capacity(self.state.walls.len());
        // (no-slip walls are held, not relaxed: no modes to measure)
        let relaxed = if p.walls == no_slip::Walls::NoSlip {
            &[][..]
        } else {
            &self.state.walls[..]
        };
        for wall in relaxed {
            weigh(&wall.anchors, &mut kernel, &mut blob);
            let modes = implicit::Modes::wall(wall, |f, out| mobility(&kernel, &blob, f, out));
            wall_modes.push(modes);
        }
        // A channel's two straight walls, solved together with their
        // coupling (implicit::WallPair).
        let mut wall_pair = None;
        if let ([a, b, ..], [Some(ma), Some(mb), ..]) = (relaxed, &wall_modes[..]) {
            let both: Vec<[f64; 2]> = a.anchors.iter().chain(&b.anchors).copied().collect();
            weigh(&both, &mut kernel, &mut blob);
            wall_pair = implicit::WallPair::new(0, (a, b), (ma, mb), |f, out| {
                mobility(&kernel, &blob, f, out)
            });
        }
        weigh(x, &mut kernel, &mut blob);
        let weights = match &p.fixed_delta {
            None => implicit::Weights::Kernel(&kernel),
            Some(_) => implicit::Weights::Blob(&blob),
        };
        let mut scratch = implicit::ImplicitWork::default();
        let gram = scratch.gram_rows(&grid, weights, n);
        let gram = gram.iter().sum::<f64>() / n as f64;
        let calibration =
            implicit::calibrate_ring(x, gram, |f, out| mobility(&kernel, &blob, f, out));
        self.work.implicit.wall_modes = wall_modes;
        self.work.implicit.wall_pair = wall_pair;
        self.work.implicit.rigid = Some(implicit::calibrate_rigid(x, |f, out| {
            mobility(&kernel, &blob, f, out)
        }));
        let ring_modes = implicit::Modes::ring(&ring, |f, out| mobility(&kernel, &blob, f, out));
        self.work.implicit.ring_inverse = ring_modes.inverse_blocks();
        self.work.implicit.modes_ring = Some((ring.k, ring.rest_length[0], ring.rest_cross[0]));
        self.work.implicit.ring_modes = Some(ring_modes);
        tracing::debug!(
            "semi-implicit ring drag: shape mobility {:.4e} cm/s per dyn/cm, D_ref {:.4e} /cm²",
            calibration.shape,
            calibration.gram
        );
        self.work.implicit.ring = Some(calibration);
    }

    /// Puts `state` (e.g. a checkpoint's) in place of the model's and
    /// rebuilds what the workspace derives from it (the growing cells'
    /// source flow), so that the next step is the one the run that saved
    /// it would have taken, bit for bit.
    pub fn restore(&mut self, state: State) {
        self.state = state;
        // No-slip walls stand on their anchors, where their mobility was
        // measured (a tethered run resumed with time.walls = "no-slip"
        // leaves them where the tethers held them).
        if self.work.no_slip.is_some() {
            for w in &mut self.state.walls {
                w.points.clone_from(&w.anchors);
            }
        }
        self.work.density_is_body = false;
        self.source_flow_from_state();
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
    /// only ([`crate::numerics::fluid::FluidSolver::set_threads`]).
    pub fn set_threads(&mut self, threads: usize) {
        self.work.fluid.set_threads(threads);
        if let Some(ns) = self.work.no_slip.as_mut() {
            ns.fluid.set_threads(threads);
        }
    }

    /// Runs the step on the vector kernels of `backend` from now on (the
    /// same numbers bit for bit; `tests/simd_paths.rs`). Rebuilds the fluid
    /// solver's plans and scratch, which hold nothing between steps.
    pub fn set_backend(&mut self, backend: crate::numerics::simd::Backend) {
        let p = &self.params;
        let threads = self.threads();
        let mut fluid = FluidSolver::with_backend(p.grid, p.rho, p.mu, p.dt, backend);
        fluid.set_advection(p.advection);
        fluid.set_threads(threads);
        self.work.fluid = fluid;
        if let Some(ns) = self.work.no_slip.as_mut() {
            let mut f = FluidSolver::with_backend(p.grid, p.rho, p.mu, p.dt, backend);
            f.set_advection(false);
            f.set_threads(threads);
            ns.fluid = f;
        }
        self.params.backend = backend;
    }

    /// Conjugate-gradient iterations of the last step's links solve
    /// (semi-implicit integrator; 0 without links or with the explicit one).
    pub fn link_iterations(&self) -> usize {
        self.work.implicit.rigid_iterations()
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
        self.stability_limits_for(self.params.integrator)
    }

    /// [`Model::stability_limits`] of the mechanisms that stay explicit
    /// under `integrator`: with the semi-implicit one, the walls' and rings'
    /// elastic forces are implicit ([`implicit`]) and drop out.
    pub fn stability_limits_for(
        &self,
        integrator: implicit::Integrator,
    ) -> Vec<(&'static str, f64)> {
        let semi = integrator == implicit::Integrator::SemiImplicit;
        self.explicit_limits()
            .into_iter()
            .filter(|&(_, _, stiff)| !(semi && stiff))
            .map(|(what, limit, _)| (what, limit))
            .collect()
    }

    /// Every mechanism's explicit limit, and whether it is one of the stiff
    /// elastic forces the semi-implicit integrator takes implicitly (the
    /// rings' and the walls'; not the links, whose pull on the rings'
    /// shapes stays explicit, nor advection).
    fn explicit_limits(&self) -> Vec<(&'static str, f64, bool)> {
        let p = &self.params;
        let mu = p.mu;
        let mut out = Vec::new();
        if !self.state.cells.is_empty() || p.inflow.enabled {
            let ds = structure::polygon_spacing(p.cell_radius, p.ring_points);
            let bend = p.ring_constants.bend * ds * ds * 4.0;
            out.push((
                "ring stretching (cells.stretch_modulus_dyn_per_cm)",
                125.0 * mu / p.ring_constants.stretch.max(1e-300),
                true,
            ));
            out.push((
                "ring bending (cells.bending_modulus_dyn_cm)",
                125.0 * mu / bend.max(1e-300),
                true,
            ));
            if p.links.cell_cell || p.links.cell_wall {
                out.push((
                    "links (links.stiffness_dyn_per_cm2)",
                    1.25 * mu / p.links.stiffness.max(1e-300),
                    false,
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
                true,
            ));
            out.push((
                "wall stretching (walls[].stretch_modulus_dyn_per_cm)",
                125.0 * mu / stiffest(|w| w.stretch).max(1e-300),
                true,
            ));
        }
        let g = p.grid;
        let u = (p.body_force.abs() * (g.ly * 0.5).powi(2) / (8.0 * mu)).max(1e-300);
        out.push((
            "advection (fluid.body_force_dyn_per_cm3)",
            0.5 * g.h() / u,
            false,
        ));
        out
    }

    /// The pressure of the last step (dyn/cm², zero mean, grid order), with
    /// no-slip walls the multiplier's flow's included.
    pub fn pressure(&mut self, p: &mut [f64]) {
        self.work.fluid.pressure(p);
        if let Some(ns) = self.work.no_slip.as_mut() {
            ns.fluid.pressure(&mut ns.pressure);
            p.iter_mut().zip(&ns.pressure).for_each(|(a, b)| *a += b);
        }
    }

    /// The largest speed of the fluid `uⁿ` at the walls' points (cm/s),
    /// interpolated with the scenario's kernel: the walls' slip. Tethered
    /// walls slip by what their tethers let through; no-slip walls by
    /// round-off ([`no_slip`]).
    pub fn wall_slip(&self) -> f64 {
        let p = &self.params;
        let grid = p.grid;
        let x = flat_wall_points(&self.state.walls, |w| &w.points);
        let uv: Vec<[f64; 2]> = self
            .state
            .u
            .iter()
            .zip(&self.state.v)
            .map(|(&a, &b)| [a, b])
            .collect();
        let mut out = vec![[0.0; 2]; x.len()];
        match &p.fixed_delta {
            None => {
                let mut kernel = vec![KernelWeights::default(); x.len()];
                ib::compute_weights(p.kernel, &grid, &x, &mut kernel);
                ib::interpolate(&grid, &kernel, &uv, grid.nx, &mut out);
            }
            Some(b) => {
                let mut blob = BlobWeights::default();
                blob.fit(b, x.len());
                b.compute(&x, 0, &mut blob);
                blob.interpolate(0, &uv, grid.nx, &mut out);
            }
        }
        out.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max)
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
        if self.params.scheme == Scheme::DivergenceFree {
            w.pairs.resize(np, PairWeights::default());
        }
    }

    /// Advances the model by one time step Δt (paper §3, SPEC §2).
    ///
    /// [`Model::events`] then holds what happened during this step.
    pub fn step(&mut self) -> Result<(), BlowUp> {
        let t0 = Instant::now();
        self.events.clear();
        // Schedules at t = nΔt: insertion and removal every Δt_C, sensing.
        self.scheduled_events();
        let t1 = self.work.timers.lap(Stage::Events, t0);
        // The biological clock (growth on): every relaxation, a biological
        // step Δt_bio (detachment, growth, EPS, division, the substrate's
        // relaxation); every few steps, the cells' sources.
        self.biological_clock();
        self.fit_buffers();
        let t1 = self.work.timers.lap(Stage::Growth, t1);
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
        // (growth) the sources' flow: D₀·uⁿ⁺¹ = s (numerics::source)
        self.add_source_flow();
        let t5 = self.work.timers.lap(Stage::Fluid, t4);
        // 6. Interpolate uⁿ⁺¹ to every point (weights of Xⁿ) and move it.
        self.interpolate_velocity();
        self.interpolate_source_flow();
        let t6 = self.work.timers.lap(Stage::Interpolate, t5);
        // (semi-implicit, no-slip walls) the walls' force Λ that cancels
        // their velocity, M Λ = −J_w uⁿ⁺¹; its flow added to uⁿ⁺¹ and to U.
        self.hold_walls();
        // (semi-implicit) the points' velocities with the walls' and rings'
        // elastic forces and the links implicit: (M̃⁻¹ + ΔtH)V = M̃⁻¹U.
        self.semi_implicit_velocity()?;
        let t6 = self.work.timers.lap(Stage::Implicit, t6);
        self.move_points()?;
        // (semi-implicit) each ring onto Aⁿ + ΔtΦ(V): its area changes by the
        // flux of V only, not by the straight-line step's Δt²A(V).
        self.keep_ring_areas();
        let t7 = self.work.timers.lap(Stage::Move, t6);
        // 7. Substrate: advect–diffuse with uⁿ⁺¹, uptake at the new centroids
        // (with growth, on the biological clock instead).
        if self.params.growth.is_none() {
            self.update_substrate();
        }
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
        let dt = self.params.dt;
        self.advance_substrate(|sub, c, u, v, footprints| sub.step(c, u, v, footprints, dt));
    }

    /// Hands the substrate solver, the fields and the cells' footprints
    /// (computed now, at the current centroids) to `advance`; nothing
    /// without substrate.
    fn advance_substrate(
        &mut self,
        advance: impl FnOnce(&mut SubstrateSolver, &mut [f64], &[f64], &[f64], Footprints),
    ) {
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
            advance(
                sub,
                &mut self.state.c,
                &self.state.u,
                &self.state.v,
                footprints,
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
                    self.state.biomass_lost += cell.growth.biomass;
                    // its links go with it; partners may become free
                    let before = self.state.links.len();
                    self.state.links.retain(|l| !l.touches_cell(cell.id));
                    if self.state.links.len() != before {
                        self.recount_links();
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
    /// `min_spacing` from every centroid; up to `draws` points are drawn,
    /// the first clear one taken. Three draws of the stream per point,
    /// accepted or not, so the stream is the same on every grid.
    fn try_insert_cell(&mut self) {
        let f = &self.params.inflow;
        let rng = &mut self.state.insertion_rng;
        let grid = self.params.grid;
        let mut chosen = None;
        for _ in 0..f.draws {
            let x = f.box_min[0] + rng.gen::<f64>() * (f.box_max[0] - f.box_min[0]);
            let y = f.box_min[1] + rng.gen::<f64>() * (f.box_max[1] - f.box_min[1]);
            let direction = rng.gen::<f64>() * std::f64::consts::TAU;
            let p = [x, y];
            let clear = self.state.cells.iter().all(|c| {
                let d = grid.min_image(c.ring.centroid(), p);
                d[0].hypot(d[1]) >= f.min_spacing
            });
            if clear {
                chosen = Some((p, direction));
                break;
            }
        }
        let Some((p, direction)) = chosen else {
            return;
        };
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
            // with growth, a newborn's biomass and its own threshold
            growth: match &self.params.growth {
                Some(g) => growth::Biomass {
                    biomass: g.birth_biomass,
                    threshold: g.threshold(self.params.seed, id),
                    ..Default::default()
                },
                None => Default::default(),
            },
        });
        self.state.cells_inserted += 1;
        if let Some(g) = &self.params.growth {
            self.state.biomass_inserted += g.birth_biomass;
        }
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

    /// The biological clock (growth on): a biological step at every
    /// relaxation's start, the cells' sources every
    /// `source_every` steps.
    fn biological_clock(&mut self) {
        let Some(gp) = self.params.growth else {
            return;
        };
        let step = self.state.step;
        if step.is_multiple_of(gp.relax_steps) {
            self.biology_step(&gp);
        }
        if step.is_multiple_of(gp.source_every) {
            self.update_sources(&gp);
        }
    }

    /// The concentration at each cell's centroid: the scenario's fixed
    /// value, or the substrate field under the cell's footprint.
    fn concentrations(&mut self, gp: &growth::GrowthParams, out: &mut Vec<f64>) {
        out.clear();
        if let Some(c) = gp.fixed_concentration {
            out.resize(self.state.cells.len(), c);
            return;
        }
        self.centroid_weights();
        let w = &self.work;
        let Some(sub) = &w.substrate else {
            out.resize(self.state.cells.len(), 0.0);
            return;
        };
        for k in 0..self.state.cells.len() {
            out.push(match &self.params.fixed_delta {
                None => sub.sense(&self.state.c, &self.region, &w.centroid_weights[k]),
                Some(_) => sub.sense_blob(&self.state.c, &self.region, &w.centroid_blob, k),
            });
        }
    }

    /// One biological step Δt_bio (`model::growth`): detachment of the
    /// cells no longer tied to a wall, Monod growth and uptake, EPS,
    /// division, the target shapes, then the substrate relaxed for its own
    /// time with the new uptake rates.
    fn biology_step(&mut self, gp: &growth::GrowthParams) {
        let mut gw = self.work.growth.take().expect("growth workspace");
        let step = self.state.step;
        let grid = self.params.grid;
        // Detachment: what the last relaxation's links no longer tie to a wall.
        if gp.detach && !self.state.walls.is_empty() && self.state.bio_steps > 0 {
            growth::tied_to_walls(&self.state.cells, &self.state.links, &mut gw.attached);
            let mut k = 0;
            let mut gone = 0;
            while k < self.state.cells.len() {
                if gw.attached[k + gone] {
                    k += 1;
                    continue;
                }
                let cell = self.state.cells.remove(k);
                gone += 1;
                self.state.cells_removed += 1;
                self.state.biomass_lost += cell.growth.biomass;
                self.state.links.retain(|l| !l.touches_cell(cell.id));
                self.events.push(Event {
                    step,
                    kind: EventKind::Detached,
                    cell: cell.id,
                    value: cell.growth.biomass / (UM * UM),
                    at: cell.ring.centroid(),
                });
            }
            if gone > 0 {
                self.recount_links();
            }
        }
        // Growth at the centroid's concentration; EPS from attached cells.
        let mut conc = std::mem::take(&mut gw.conc);
        self.concentrations(gp, &mut conc);
        if self.state.walls.is_empty() {
            gw.attached.clear();
            gw.attached
                .extend(self.state.cells.iter().map(|c| c.n_links > 0));
        } else {
            growth::tied_to_walls(&self.state.cells, &self.state.links, &mut gw.attached);
        }
        let (consumed, grown) = growth::grow(
            gp,
            &mut self.state.cells,
            &conc,
            &gw.attached,
            &mut gw.rates,
        );
        gw.conc = conc;
        self.state.substrate_consumed += consumed;
        self.state.biomass_grown += grown;
        // Division.
        gw.divisions.clear();
        let seed = self.params.seed;
        let stream = move |id: u64| microbe::stream(seed, Purpose::Cell, id);
        let rng = self
            .state
            .division_rng
            .get_or_insert_with(|| microbe::stream(seed, Purpose::Division, 0));
        growth::divide(
            gp,
            &grid,
            self.params.rest_length_ratio,
            &mut self.state.cells,
            &self.state.walls,
            &mut self.state.links,
            &mut self.state.next_cell_id,
            rng,
            &stream,
            seed,
            &mut gw.divisions,
        );
        if !gw.divisions.is_empty() {
            self.state.divisions += gw.divisions.len() as u64;
            for d in &gw.divisions {
                for daughter in d.daughters {
                    self.events.push(Event {
                        step,
                        kind: EventKind::Divided,
                        cell: d.parent,
                        value: daughter as f64,
                        at: d.at,
                    });
                }
            }
            self.recount_links();
            // the uptake rates follow the cells: recomputed after division
            let mut conc = std::mem::take(&mut gw.conc);
            self.concentrations(gp, &mut conc);
            gw.rates.clear();
            gw.rates
                .extend(self.state.cells.iter().zip(&conc).map(|(c, &x)| {
                    if c.growth.grows {
                        gp.rate(x) * c.growth.biomass / gp.yield_coefficient
                    } else {
                        0.0
                    }
                }));
            gw.conc = conc;
        }
        // The target shapes of the new biomass.
        let ratio = self.params.rest_length_ratio;
        for cell in &mut self.state.cells {
            if cell.growth.grows {
                growth::set_target_shape(&mut cell.ring, cell.growth.target_area(), ratio, gp);
            }
        }
        // The substrate on its own clock, in the relaxed flow.
        if gp.fixed_concentration.is_none() && gp.substrate_relax > 0.0 {
            let (rates, time) = (&gw.rates, gp.substrate_relax);
            self.advance_substrate(|sub, c, u, v, footprints| {
                sub.relax(c, u, v, footprints, rates, time)
            });
        }
        self.state.bio_steps += 1;
        self.work.growth = Some(gw);
    }

    /// Every cell's link count and the linked ⇒ nonmotile rule, after cells
    /// or links changed outside the link update.
    fn recount_links(&mut self) {
        let (swim, remotile) = (self.params.swim.enabled, self.params.remotile_after_unlink);
        for k in 0..self.state.cells.len() {
            let id = self.state.cells[k].id;
            let n = self
                .state
                .links
                .iter()
                .filter(|l| l.touches_cell(id))
                .count() as u32;
            self.state.cells[k].set_links(n, remotile, swim);
        }
    }

    /// The growing cells' sources `Qᵢ = (Bᵢ + Eᵢ − Aᵢ)/(f τ)` spread at
    /// their centroids, the uniform sink over the channel region that makes
    /// the net source zero, and their flow.
    fn update_sources(&mut self, gp: &growth::GrowthParams) {
        let tau = gp.area_response(self.params.dt);
        self.centroid_weights();
        let grid = self.params.grid;
        let inv_area = 1.0 / grid.cell_area();
        let nx = grid.nx;
        let mut gw = self.work.growth.take().expect("growth workspace");
        let w = &self.work;
        let source = &mut self.state.source;
        source.clear();
        source.resize(grid.len(), 0.0);
        let mut any = false;
        // each cell's footprint: weights of nodes (dimensionless, sum 1)
        let footprint = |k: usize, f: &mut dyn FnMut(usize, f64)| match &self.params.fixed_delta {
            None => {
                let kw = &w.centroid_weights[k];
                for b in 0..4 {
                    let row = kw.jy[b] as usize * nx;
                    for a in 0..4 {
                        f(row + kw.ix[a] as usize, kw.wx[a] * kw.wy[b]);
                    }
                }
            }
            Some(_) => w.centroid_blob.nodes(k, nx, &mut *f),
        };
        for (k, cell) in self.state.cells.iter_mut().enumerate() {
            if !cell.growth.grows {
                cell.growth.source = 0.0;
                continue;
            }
            let q = (cell.growth.target_area() - cell.ring.area()) / (growth::SOURCE_SHARE * tau);
            cell.growth.source = q;
            if q != 0.0 {
                any = true;
                footprint(k, &mut |n, wt| source[n] += q * wt * inv_area);
            }
        }
        if any {
            // The sink, row by row (model::growth): the nodes a cell's ring
            // and kernel reach are left alone.
            let covered = &mut gw.covered;
            covered.clear();
            covered.resize(grid.len(), false);
            let (hx, hy) = (grid.hx, grid.hy);
            for cell in &self.state.cells {
                let c = grid.wrap(cell.ring.centroid());
                let reach =
                    (cell.growth.target_area().max(cell.ring.area()) / std::f64::consts::PI).sqrt()
                        * 1.5
                        + 2.0 * hx.max(hy);
                let (ri, rj) = ((reach / hx).ceil() as i64, (reach / hy).ceil() as i64);
                let (ci, cj) = ((c[0] / hx).round() as i64, (c[1] / hy).round() as i64);
                for j in cj - rj..=cj + rj {
                    for i in ci - ri..=ci + ri {
                        let (x, y) = (i as f64 * hx - c[0], j as f64 * hy - c[1]);
                        if x.hypot(y) <= reach {
                            let a = i.rem_euclid(grid.nx as i64) as usize;
                            let b = j.rem_euclid(grid.ny as i64) as usize;
                            covered[b * nx + a] = true;
                        }
                    }
                }
            }
            let region = &self.region;
            for j in 0..grid.ny {
                let row = j * nx..(j + 1) * nx;
                let net: f64 = source[row.clone()].iter().sum();
                if net == 0.0 {
                    continue;
                }
                // open fluid nodes of the row, else its fluid nodes, else all
                let open = |k: &usize| region[*k] && !covered[*k];
                let n_open = row.clone().filter(open).count();
                let n_fluid = row.clone().filter(|k| region[*k]).count();
                let (pick, n): (&dyn Fn(&usize) -> bool, usize) = if n_open > 0 {
                    (&open, n_open)
                } else if n_fluid > 0 {
                    (&|k: &usize| region[*k], n_fluid)
                } else {
                    (&|_: &usize| true, nx)
                };
                let sink = net / n as f64;
                for k in row.filter(pick) {
                    source[k] -= sink;
                }
            }
        }
        self.work.growth = Some(gw);
        self.source_flow_from_state();
    }

    /// The source flow of `state.source` into the workspace (also after a
    /// resume: the checkpoint holds the source, so the flow is the one the
    /// uninterrupted run had, bit for bit).
    fn source_flow_from_state(&mut self) {
        let Some(gw) = self.work.growth.as_mut() else {
            return;
        };
        let s = &self.state.source;
        gw.active = s.len() == gw.s.len() && s.iter().any(|&x| x != 0.0);
        if gw.active {
            gw.s.copy_from_slice(s);
            gw.flow.solve(&gw.s, &mut gw.us, &mut gw.vs);
            for ((p, &a), &b) in gw.packed.iter_mut().zip(&gw.us).zip(&gw.vs) {
                *p = [a, b];
            }
        }
    }

    /// Adds the sources' flow to `uⁿ⁺¹`, so that `D₀·uⁿ⁺¹ = s`.
    fn add_source_flow(&mut self) {
        let Some(gw) = self.work.growth.as_ref().filter(|g| g.active) else {
            return;
        };
        for (u, &a) in self.state.u.iter_mut().zip(&gw.us) {
            *u += a;
        }
        for (v, &b) in self.state.v.iter_mut().zip(&gw.vs) {
            *v += b;
        }
    }

    /// Adds the sources' flow, interpolated by the step's scheme with the
    /// same weights, to the points' velocity.
    fn interpolate_source_flow(&mut self) {
        let w = &mut self.work;
        let Some(gw) = w.growth.as_mut().filter(|g| g.active) else {
            return;
        };
        let np = w.vel.len();
        gw.vel.resize(np, [0.0; 2]);
        let grid = &self.params.grid;
        let stride = grid.nx;
        match (self.params.scheme, &self.params.fixed_delta) {
            (Scheme::DivergenceFree, _) => ib::interpolate_divergence_free(
                grid,
                &w.pairs[..np],
                &gw.packed,
                stride,
                &mut gw.vel,
            ),
            (Scheme::Standard, None) => {
                ib::interpolate(grid, &w.weights[..np], &gw.packed, stride, &mut gw.vel)
            }
            (Scheme::Standard, Some(_)) => {
                w.blob_weights
                    .interpolate(0, &gw.packed, stride, &mut gw.vel)
            }
        }
        for (v, s) in w.vel.iter_mut().zip(&gw.vel) {
            v[0] += s[0];
            v[1] += s[1];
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

    /// The force density starts from the body force G on the channel region
    /// (already in place when the last fluid step reset it as it read it).
    fn start_density(&mut self) {
        let w = &mut self.work;
        if !w.density_is_body {
            for (f, &g) in w.force_density.iter_mut().zip(&w.body) {
                *f = [g, 0.0];
            }
        }
        w.density_is_body = false;
    }

    /// Copies every point (the walls', the rings', the flagellar points) into
    /// the workspace's `positions`, in the order of `force`; returns how many.
    fn gather_positions(state: &State, w: &mut Workspace) -> usize {
        let walls = state.walls.iter().map(|w| &w.points[..]);
        let cells = state.cells.iter().map(|c| &c.ring.points[..]);
        let mut o = 0;
        for pts in walls.chain(cells).chain([&w.swim_points[..]]) {
            w.positions[o..o + pts.len()].copy_from_slice(pts);
            o += pts.len();
        }
        o
    }

    /// Step 4: every point's force onto the grid, on top of the body force,
    /// by the scenario's scheme.
    fn spread_forces(&mut self) {
        match self.params.scheme {
            Scheme::Standard => self.spread_standard(),
            Scheme::DivergenceFree => self.spread_divergence_free(),
        }
    }

    /// Kernel weights of every point (once per step), spreading, and the
    /// body force G on the channel region (already in place when the last
    /// fluid step reset the density to it).
    fn spread_standard(&mut self) {
        self.start_density();
        let grid = &self.params.grid;
        match &self.params.fixed_delta {
            // Every point under the grid kernel: its weights, computed once
            // and kept for the interpolation, spread batch by batch.
            None => {
                let w = &mut self.work;
                let o = Self::gather_positions(&self.state, w);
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
                let w = &mut self.work;
                let walls = self.state.walls.iter().map(|w| &w.points[..]);
                let cells = self.state.cells.iter().map(|c| &c.ring.points[..]);
                w.blob_weights.fit(blob, w.force.len());
                let mut o = 0;
                for pts in walls.chain(cells).chain([&w.swim_points[..]]) {
                    blob.compute(pts, o, &mut w.blob_weights);
                    o += pts.len();
                }
                let inv_area = 1.0 / grid.cell_area();
                w.blob_weights
                    .spread(0, &w.force[..o], &mut w.force_density, inv_area);
            }
        }
    }

    /// The divergence-free scheme: the pair weights of every structure
    /// point (kept for the interpolation) and the adjoint spreading
    /// ([`ib::spread_divergence_free`]); the flagellar forces with the grid
    /// kernel.
    fn spread_divergence_free(&mut self) {
        self.start_density();
        let grid = &self.params.grid;
        let w = &mut self.work;
        let o = Self::gather_positions(&self.state, w);
        // The points that move with the fluid: the pair, so that the
        // interpolation is the spreading's adjoint.
        let np = w.vel.len();
        ib::pair_weights(self.params.kernel, grid, &w.positions[..np], &mut w.pairs);
        ib::spread_divergence_free(grid, &w.pairs, &w.force[..np], &mut w.force_density);
        // The flagellar forces, prescribed and never moved: the grid
        // kernel, as the standard scheme spreads them (F_s keeps its
        // calibration).
        let (swim, weights) = (&w.positions[np..o], &mut w.weights[np..o]);
        ib::compute_weights(self.params.kernel, grid, swim, weights);
        ib::spread(grid, weights, &w.force[np..o], &mut w.force_density);
    }

    /// Step 6, first half: the velocity of every structure point, by the
    /// scenario's scheme.
    fn interpolate_velocity(&mut self) {
        match self.params.scheme {
            Scheme::Standard => self.interpolate_standard(),
            Scheme::DivergenceFree => self.interpolate_divergence_free(),
        }
    }

    /// `U = J uⁿ⁺¹` (paper Eq. 5) with the kernel weights of `Xⁿ` or under
    /// the fixed-width footprint at `Xⁿ`.
    fn interpolate_standard(&mut self) {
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

    /// `U = J_div uⁿ⁺¹` ([`ib::interpolate_divergence_free`]) with the
    /// weights of `Xⁿ`: a velocity field of `X` that is exactly
    /// divergence-free, so rings keep their area up to the time step's and
    /// the polygon's errors.
    fn interpolate_divergence_free(&mut self) {
        let w = &mut self.work;
        let (uv, stride) = (w.fluid.packed_velocity(), w.fluid.row_stride());
        let np = w.vel.len();
        let pairs = &w.pairs[..np];
        ib::interpolate_divergence_free(&self.params.grid, pairs, uv, stride, &mut w.vel);
    }

    /// With `time.walls = "no-slip"`: the walls' force `Λ` of
    /// `M Λ = −J_w uⁿ⁺¹` ([`no_slip`]), its flow `(Δt/ρ) E S Λ` (one fluid
    /// step from rest) added to `uⁿ⁺¹` and, interpolated with this step's
    /// weights, to every point's `U`: the walls' points then have `U = 0` to
    /// round-off; nothing otherwise.
    fn hold_walls(&mut self) {
        let w = &mut self.work;
        let Some(ns) = w.no_slip.as_mut() else {
            return;
        };
        let grid = &self.params.grid;
        let nw: usize = self.state.walls.iter().map(|w| w.len()).sum();
        ns.solve.solve(&w.vel[..nw]);
        ns.density.fill([0.0; 2]);
        let inv_area = 1.0 / grid.cell_area();
        match &self.params.fixed_delta {
            None => ib::spread(grid, &w.weights[..nw], &ns.solve.force, &mut ns.density),
            Some(_) => w
                .blob_weights
                .spread(0, &ns.solve.force, &mut ns.density, inv_area),
        }
        ns.u.fill(0.0);
        ns.v.fill(0.0);
        ns.fluid.step(&mut ns.u, &mut ns.v, &ns.density);
        let np = w.vel.len();
        ns.vel.resize(np, [0.0; 2]);
        let (uv, stride) = (ns.fluid.packed_velocity(), ns.fluid.row_stride());
        match &self.params.fixed_delta {
            None => ib::interpolate(grid, &w.weights[..np], uv, stride, &mut ns.vel),
            Some(_) => w.blob_weights.interpolate(0, uv, stride, &mut ns.vel),
        }
        for (v, s) in w.vel.iter_mut().zip(&ns.vel) {
            v[0] += s[0];
            v[1] += s[1];
        }
        for (u, &a) in self.state.u.iter_mut().zip(&ns.u) {
            *u += a;
        }
        for (v, &b) in self.state.v.iter_mut().zip(&ns.v) {
            *v += b;
        }
    }

    /// With `time.integrator = "semi-implicit"`, replaces `U` by the
    /// velocities `V` of `(M̃⁻¹ + ΔtH)V = M̃⁻¹U` ([`implicit`]); nothing with the
    /// explicit integrator.
    fn semi_implicit_velocity(&mut self) -> Result<(), BlowUp> {
        if self.params.integrator != implicit::Integrator::SemiImplicit {
            return Ok(());
        }
        let p = &self.params;
        let w = &mut self.work;
        let weights = match &p.fixed_delta {
            None => implicit::Weights::Kernel(&w.weights),
            Some(_) => implicit::Weights::Blob(&w.blob_weights),
        };
        let rings = self.state.cells.iter().map(|c| &c.ring);
        let np = w.vel.len();
        let prepared =
            w.implicit
                .prepare(&p.grid, p.rho, p.dt, weights, &self.state.walls, rings, np);
        if let Err(e) = prepared {
            return Err(BlowUp {
                step: self.state.step,
                time_s: self.state.step as f64 * p.dt,
                what: format!(
                    "the semi-implicit matrix of the structure from Lagrangian point {} ({}) is not positive definite (NaN positions?)",
                    e.first_point,
                    self.describe_point(e.first_point)
                ),
            });
        }
        let si = &mut w.implicit;
        si.solve(&w.vel);
        // The links' implicit part, in the cells' rigid motions.
        let nw: usize = self.state.walls.iter().map(|w| w.len()).sum();
        links::ends(
            &self.state.cells,
            &self.state.walls,
            &self.state.links,
            &mut w.links,
            &mut si.link_ends,
        );
        let rings = self.state.cells.iter().map(|c| &c.ring);
        si.link_correction(p.dt, p.links.stiffness, rings, nw);
        // The rings' area: the correction's flux removed, the target set.
        let rings = self.state.cells.iter().map(|c| &c.ring);
        si.ring_areas(p.dt, &w.vel, rings, nw);
        w.vel.copy_from_slice(&si.v);
        Ok(())
    }

    /// With `time.integrator = "semi-implicit"`, each ring onto the area
    /// the flux of its `V` gives ([`implicit::ImplicitWork::keep_ring_areas`]);
    /// nothing with the explicit integrator.
    fn keep_ring_areas(&mut self) {
        if self.params.integrator != implicit::Integrator::SemiImplicit {
            return;
        }
        let rings = self.state.cells.iter_mut().map(|c| &mut c.ring);
        self.work.implicit.keep_ring_areas(rings);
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

    /// The colony's numbers now (`None` without growth): biomass, EPS,
    /// the areas' lag behind the biomass, what was grown, consumed and
    /// lost, the footprint, and the net fluid source.
    pub fn growth_report(&self) -> Option<growth::GrowthReport> {
        let gp = self.params.growth?;
        let um2 = UM * UM;
        let cells = &self.state.cells;
        let mut tied = Vec::new();
        growth::tied_to_walls(cells, &self.state.links, &mut tied);
        let (mut ring, mut err) = (0.0, 0.0f64);
        for c in cells.iter().filter(|c| c.growth.grows) {
            let a = c.ring.area();
            ring += a;
            err = err.max((a - c.growth.target_area()).abs() / c.growth.target_area());
        }
        let centres: Vec<[f64; 2]> = cells.iter().map(|c| c.ring.centroid()).collect();
        let g = &self.params.grid;
        let cell = g.cell_area();
        let s = &self.state.source;
        Some(growth::GrowthReport {
            bio_time_h: self.state.bio_steps as f64 * gp.dt_bio / 3600.0,
            n_cells: cells.len(),
            n_tied: tied.iter().filter(|&&t| t).count(),
            biomass_um2: cells.iter().map(|c| c.growth.biomass).sum::<f64>() / um2,
            eps_um2: cells.iter().map(|c| c.growth.eps).sum::<f64>() / um2,
            ring_area_um2: ring / um2,
            max_area_error: err,
            grown_um2: self.state.biomass_grown / um2,
            consumed_um2: self.state.substrate_consumed / um2,
            lost_um2: self.state.biomass_lost / um2,
            inserted_um2: self.state.biomass_inserted / um2,
            divisions: self.state.divisions,
            footprint_um2: growth::footprint(g, &centres, 1.0 * UM, 0.25 * UM) / um2,
            colony_speed_um_s: growth::mean_near(g, &centres, 1.0 * UM, |k| {
                self.state.u[k].hypot(self.state.v[k])
            }) / UM,
            net_source_um2_s: s.iter().sum::<f64>() * cell / um2,
            peak_source_um2_s: s.iter().fold(0.0f64, |m, x| m.max(x.abs())) * cell / um2,
        })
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
