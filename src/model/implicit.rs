//! The semi-implicit integrator (`time.integrator = "semi-implicit"`):
//! the stiff forces — wall tethers and stretching, ring stretching and
//! bending, and the links in the cells' rigid motions — taken implicitly
//! against an approximate one-step mobility, so that the time step is no
//! longer capped by them (docs/NUMERICS.md, "The semi-implicit
//! integrator").
//!
//! The fluid step is the explicit scheme's: it receives `F(Xⁿ)` and gives
//! `uⁿ⁺¹`, interpolated to `U = J uⁿ⁺¹`. The points then move with `V`
//! instead of `U`: the velocity they would have if the fluid also felt the
//! increment of the stiff forces over the step, linearised at `Xⁿ`, with
//! the fluid's response to that increment taken from `M̃`, an approximation
//! of one fluid step's point mobility `M = (Δt/ρ) J E S`:
//!
//! ```text
//! V = U + M̃ (−Δt H V),   i.e.   (M̃⁻¹ + Δt H) V = M̃⁻¹ U,     Xⁿ⁺¹ = Xⁿ + Δt V
//! ```
//!
//! `H` is the elastic energy's Hessian at `Xⁿ` per structure: tethers
//! exactly (`K I`), stretching springs exactly but with the transverse part
//! of a compressed spring dropped (`S [ttᵀ + max(0, 1 − L₀/ℓ)(I − ttᵀ)]`),
//! ring bending by its Gauss–Newton part (`S_b ∇c ∇cᵀ`). All of these vanish
//! on rigid motions, so a cell is carried by the flow as in the explicit
//! scheme. The next step's `F(Xⁿ⁺¹)` gives the fluid the increment.
//!
//! **Stability.** For the linearised stiff forces a mode's amplification is
//! `1 − μ`, `μ` an eigenvalue of `(M̃⁻¹ + ΔtH)⁻¹ M̃⁻¹ Δt M H`, and
//! `μ < ‖M̃^{-1/2} M M̃^{-1/2}‖` on the range of `H`: the scheme is stable at
//! every Δt when `M ≤ 2M̃` there (and damps a stiff mode by `m/m̃` of its
//! way per step, all of it when `M̃ = M`). `M̃` below is taken structure by
//! structure: for one structure alone, its measured mobility times the
//! margin [`MODE_MARGIN`] keeps `μ < 4/3`; neighbours couple through `M`'s
//! off-diagonal blocks (`M ≤ 2 blockdiag(M)` for two structures, `k·` for
//! `k` moving together), so with many structures the margin is not a proof
//! but a measured choice (β = 1.1 for every structure blew up Fig. 2 at
//! 20×, 1.5 did not). The straight walls take β = 1 ([`WALL_MODE_MARGIN`]),
//! the bound for the channel's two walls alone. Soft modes
//! (`ΔtH M̃ ≪ 1`) move with `V = U + O(Δt)`: first order like the explicit
//! scheme, which it becomes as `Δt → 0`; equilibria are the explicit
//! scheme's exactly (`V = 0` needs `U = 0`).
//!
//! **Two stages** ([`ImplicitScheme`], `time.implicit_scheme`). The formula
//! above is backward Euler, `V = (I + Z)⁻¹U` with `Z = ΔtM̃H`. The default
//! with the tethered walls (backward Euler is the default with the no-slip
//! ones, `TimeSection::scheme`) solves twice with one factorisation,
//! `V = (I + γ²Z)(I + γZ)⁻²U` (a
//! Rosenbrock method's repeated stage), which damps stiff modes alike and
//! moves soft ones with the exact decay's second-order term, `γ` chosen
//! for each structure's margin β. The scheme stays first order overall (the
//! fluid sees `F(Xⁿ)` over the step); what the second stage removes is the
//! over-damping `(β − ½)α²` of each soft mode of rate `α = ΔtMH`.
//!
//! **The mobility `M̃`**, measured once at the start (fluid steps from rest
//! on a fluid of its own):
//!
//! - a straight, uniform, closed wall: mode by mode along it ([`Modes::wall`]);
//!   a channel's two such walls of one length and spacing together, with
//!   their coupling through the fluid, 4×4 per mode ([`WallPair`]);
//! - a ring of the scenario's point count: mode by mode in its radial and
//!   tangential frames ([`Modes::ring`]); near its rest shape with the rest
//!   Hessian (one 2×2 solve per Fourier mode), else with its own Hessian in
//!   a dense `2N × 2N` matrix ([`near_rest`], [`MODES_MAX_STRAIN`]);
//! - any other wall: the diagonal bound `(Δt/ρ)Dₖ`, `Dₖ = Σₓ wₖ(x) ρ(x)` the
//!   Gram row sum of the kernel weights (`J S ≤ diag(D)`, `E ≤ I`);
//! - any other ring: a scalar, its largest shape mobility ([`calibrate_ring`]).
//!
//! A single drag for a ring would have to be the most mobile shape mode's,
//! which over-damps the others by up to 10⁴ (a ring narrower than the kernel
//! changes its area only through the discrete divergence) and lets the
//! fluid through it: measured, +2.5 % flux past five attached cells at the
//! paper's Δt, against 0.3 % mode by mode.
//!
//! **The rings' area.** `V`'s correction `V − U` is taken to carry no
//! flux through its ring (the fluid is incompressible, and `U` carries the
//! kernel's leak), and after the move each ring is projected back onto the
//! area that the flux of `V` gives, removing the straight-line step's
//! `Δt²A(V)` ([`ImplicitWork::ring_areas`], [`ImplicitWork::keep_ring_areas`]).
//! A ring's area mode is then explicit, moved by the leak alone, and falls
//! outside the stability argument above: measured stable, not proven.
//!
//! **Links** couple the cells: after the structures, the cells' rigid
//! velocities take the links implicitly ([`ImplicitWork::link_correction`]);
//! a clump of cells linked many times over is otherwise the stiffest thing
//! in Fig. 2 (six to twelve links a cell), and blew up at 20×.
//!
//! Cost: no grid FFT beyond the explicit step's. One scalar spreading and
//! interpolation for `D` (only where the diagonal bound is used), per
//! structure an `O(N log N)` mode solve (transforms of its own length) or a
//! banded or small dense Cholesky, and a conjugate-gradient solve of three
//! unknowns per cell for the links.

// The linear algebra reads as its formulas, with indices.
#![allow(clippy::needless_range_loop)]

use crate::numerics::chain::{dot4, ChainMatrix, DenseBatch, Lane, NotPositive, LANES};
use crate::numerics::delta::{BlobWeights, KernelWeights};
use crate::numerics::grid::Grid;
use serde::{Deserialize, Serialize};

use super::structure::{Ring, Wall};

/// How the points are advanced (scenario key `time.integrator`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Every force explicit: `Xⁿ⁺¹ = Xⁿ + Δt U` (paper §3, step 6).
    #[default]
    Explicit,
    /// The walls' and rings' elastic forces and the links implicit against a
    /// measured one-step mobility (this module).
    SemiImplicit,
}

/// How the semi-implicit stage solves for `V` (scenario key
/// `time.implicit_scheme`). With `Z = ΔtM̃H` a structure's stiffness
/// against its modelled mobility, `V = R(Z)U`:
///
/// - backward Euler: `R(Z) = (I + Z)⁻¹`;
/// - Rosenbrock: `R(Z) = (I + γ²Z)(I + γZ)⁻²`, two solves with one
///   factorisation (ROS2's repeated stage, Verwer, Spee, Blom & Hundsdorfer,
///   SIAM J. Sci. Comput. 20, 1999), `γ = 1 + √(1 − 1/(2β))` for a
///   structure whose `M̃` is its measured mobility times β.
///
/// Both damp a stiff mode alike (`R(z) → 1/z`) and keep the stability
/// bound `M ≤ 2M̃` (`zR(z) < 1`). For a soft mode, against the true
/// one-step mobility `M = M̃/β`, a mode of rate `α = ΔtMH` is multiplied per
/// step by `1 − α + (β − ½)α²` with backward Euler and by `1 − α + ½α² +
/// O(α³)` — the exact decay's second-order term — with Rosenbrock.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ImplicitScheme {
    /// One solve of `(M̃⁻¹ + ΔtH)V = M̃⁻¹U`.
    BackwardEuler,
    /// Two solves with `(M̃⁻¹ + γΔtH)`: `W₁ = R₁U`, `W₂ = R₁W₁`,
    /// `V = γW₁ + (1 − γ)W₂` (`R₁ = (I + γZ)⁻¹`).
    #[default]
    Rosenbrock,
}

impl ImplicitScheme {
    /// The scenario file's name of the scheme.
    pub fn name(self) -> &'static str {
        match self {
            ImplicitScheme::BackwardEuler => "backward-euler",
            ImplicitScheme::Rosenbrock => "rosenbrock",
        }
    }

    /// `γ` of a structure whose modelled mobility is `margin` times its
    /// measured one (1 for backward Euler).
    pub fn gamma(self, margin: f64) -> f64 {
        match self {
            ImplicitScheme::BackwardEuler => 1.0,
            ImplicitScheme::Rosenbrock => 1.0 + (1.0 - 0.5 / margin).max(0.0).sqrt(),
        }
    }

    /// Solves in a structure: one stage for backward Euler, two for
    /// Rosenbrock.
    fn stages(self) -> usize {
        match self {
            ImplicitScheme::BackwardEuler => 1,
            ImplicitScheme::Rosenbrock => 2,
        }
    }
}

/// Workspace of the semi-implicit stage.
#[derive(Debug, Default)]
pub struct ImplicitWork {
    /// Spread point density `ρ(x)` (1/cm², grid order).
    density: Vec<f64>,
    /// `Dₖ` of every structure point (1/cm²).
    gram: Vec<f64>,
    /// The factored banded matrix of every structure solved by one.
    mats: Vec<ChainMatrix>,
    /// Each structure's first flat point, its point count, and how it is
    /// solved.
    ranges: Vec<(usize, usize, Kind, f64)>,
    /// Chain matrices in use this step.
    chains: usize,
    /// Δt of the prepared matrices (s).
    dt: f64,
    /// The drag `ζₖ` of every structure point (dyn·s/cm²).
    zeta: Vec<f64>,
    /// Right-hand side, then the solution (`2N`, `x` and `y` interleaved).
    rhs: Vec<f64>,
    /// The ring drag's calibration ([`RingMobility`]); `None`: not yet.
    pub ring: Option<RingMobility>,
    /// The solved velocities `V` of every structure point (cm/s).
    pub v: Vec<[f64; 2]>,
    /// The implicit force increment `−ΔtHV` of every structure point
    /// (dyn/cm): what the elastic forces change by over the step, to first
    /// order, which the next step's `F(Xⁿ⁺¹)` gives the fluid. Filled by
    /// [`ImplicitWork::solve`] when `want_increment` (diagnostics, tests),
    /// for the solve's `V` (before [`ImplicitWork::ring_areas`] and the
    /// links' correction).
    pub increment: Vec<[f64; 2]>,
    /// Compute `increment` too (off in a run: it costs two more transforms
    /// per mode-solved structure).
    pub want_increment: bool,
    /// How `V` is solved for ([`ImplicitScheme`]).
    pub scheme: ImplicitScheme,
    /// The walls are held at their anchors (`time.walls = "no-slip"`,
    /// [`super::no_slip`]): `V = 0` on them.
    pub fixed_walls: bool,
    /// The ring the modes were measured on: its point constants, rest
    /// length and rest cross product; a ring that differs (grown, a rod)
    /// is solved by its banded matrix.
    pub modes_ring: Option<(super::structure::RingConstants, f64, f64)>,
    /// Per wall, its mode-by-mode solve when it is straight, uniform and
    /// closed across the seam ([`Modes::wall`]); `None`: the diagonal drag.
    pub wall_modes: Vec<Option<Modes>>,
    /// Two consecutive walls with modes of one length (a channel's), solved
    /// together mode by mode with their measured coupling ([`WallPair`]);
    /// then their own entries of `wall_modes` give only their Hessians.
    pub wall_pair: Option<WallPair>,
    /// The mode-by-mode solve of the scenario's rings ([`Modes::ring`]),
    /// for every ring of its point count; `None`: the scalar drag.
    pub ring_modes: Option<Modes>,
    /// The rings' rigid mobility, for the links' implicit part; `None`:
    /// links explicit.
    pub rigid: Option<RigidMobility>,
    /// Link ends of the step ([`crate::model::links::ends`]).
    pub link_ends: Vec<(usize, usize, Option<usize>, usize)>,
    /// Per cell: centroid, rigid correction, right-hand side, CG vectors and
    /// the block-Jacobi preconditioner.
    rigid_work: RigidWork,
    /// The blocks of the rings' inverse mobility ([`Modes::inverse_blocks`]).
    pub ring_inverse: Vec<[f64; 4]>,
    /// The factored dense matrices of the rings away from rest, [`LANES`]
    /// to a batch (`batches[..nbatches]`), and each lane's first point.
    batches: Vec<DenseBatch>,
    batch_points: Vec<[usize; LANES]>,
    nbatches: usize,
    /// `B`, the rings' modes' inverse mobility, dense (row-major `2N × 2N`),
    /// built from `ring_inverse` at each step's first dense ring (576
    /// copies for N = 12; `ring_inverse` is public and may be replaced).
    ring_b: Vec<f64>,
    /// Scratch of a batch, lane by lane: a product's input in the frames,
    /// the right-hand sides, and the increment's `(W₁ − U) + (V − W₁)/γ`.
    batch_scratch: [Vec<[f64; LANES]>; 3],
    /// Per ring, the area it is to have after the step,
    /// `Aⁿ + ΔtΦ(Xⁿ; V)` ([`ImplicitWork::ring_areas`]) (cm²).
    area_target: Vec<f64>,
    /// Scratch of a ring's area gradient (at `Xⁿ`, then at `Xⁿ⁺¹`).
    area_grad: Vec<[f64; 2]>,
    /// Scratch of the rings' frames and their frame components.
    frames: Vec<[f64; 2]>,
    local: [Vec<[f64; 2]>; 3],
}

/// The mobility of a lone ring's deformation, for rings solved by their
/// banded matrix (a point count other than the scenario's): the largest
/// eigenvalue `m_d` of one fluid step's point mobility `M` restricted to the
/// ring's shape changes (the rigid motions projected out), and the mean
/// `D_ref` of its points' `Dₖ`. A ring point's drag is then
/// `ζₖ = 1/(m_d · max(1, Dₖ/D_ref))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RingMobility {
    /// `m_d` (cm/s per dyn/cm).
    pub shape: f64,
    /// `D_ref` (1/cm²).
    pub gram: f64,
}

/// A lone ring's rigid-body mobility, for the links' implicit part: the
/// Galerkin projection `M_R = (RᵀR)⁻¹ RᵀMR (RᵀR)⁻¹` of one fluid step's
/// point mobility onto the ring's rigid motions `R` (translations, and the
/// rotation about the centroid), times [`MODE_MARGIN`]; held as `M_R⁻¹`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidMobility {
    /// `(β M_R)⁻¹`, row-major 3×3 (dyn/cm per cm/s; the rotation's row and
    /// column in dyn per rad/s).
    pub inv: [f64; 9],
}

/// [`RigidMobility`] of the ring with points `x` (three fluid steps).
pub fn calibrate_rigid(
    x: &[[f64; 2]],
    mut mobility: impl FnMut(&[[f64; 2]], &mut [[f64; 2]]),
) -> RigidMobility {
    let n = x.len();
    let c = super::structure::centroid(x);
    let modes: [Vec<[f64; 2]>; 3] = [
        vec![[1.0, 0.0]; n],
        vec![[0.0, 1.0]; n],
        x.iter().map(|p| [-(p[1] - c[1]), p[0] - c[0]]).collect(),
    ];
    let mut u = vec![[0.0; 2]; n];
    let mut rmr = [0.0; 9];
    for (j, mj) in modes.iter().enumerate() {
        mobility(mj, &mut u);
        for (i, mi) in modes.iter().enumerate() {
            rmr[i * 3 + j] = mi
                .iter()
                .zip(&u)
                .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
                .sum();
        }
    }
    let rr = [
        n as f64,
        n as f64,
        modes[2].iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum(),
    ];
    let mut m = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            m[i * 3 + j] = MODE_MARGIN * 0.5 * (rmr[i * 3 + j] + rmr[j * 3 + i]) / (rr[i] * rr[j]);
        }
    }
    RigidMobility { inv: inverse3(&m) }
}

/// `W + Ω r^⊥` of the rigid velocity `(W, Ω)` at lever `r`.
fn rigid_velocity(d: &[f64; 3], r: [f64; 2]) -> [f64; 2] {
    [d[0] - d[2] * r[1], d[1] + d[2] * r[0]]
}

/// Adds `c gᵀg` to a 3×3 block, `g = [I | r^⊥]` the rigid map at lever `r`.
fn add_block(m: &mut [f64; 9], r: [f64; 2], c: f64) {
    for (x, y) in m.iter_mut().zip(cross_block(r, r, c)) {
        *x += y;
    }
}

/// `c gₐᵀg_b`, `g = [I | r^⊥]` the rigid map at levers `ra`, `rb`.
fn cross_block(ra: [f64; 2], rb: [f64; 2], c: f64) -> [f64; 9] {
    [
        c,
        0.0,
        -c * rb[1],
        0.0,
        c,
        c * rb[0],
        -c * ra[1],
        c * ra[0],
        c * (ra[0] * rb[0] + ra[1] * rb[1]),
    ]
}

/// Inverse of a 3×3 matrix (row-major) by cofactors.
fn inverse3(m: &[f64; 9]) -> [f64; 9] {
    let [a, b, c, d, e, f, g, h, i] = *m;
    let co = [
        e * i - f * h,
        c * h - b * i,
        b * f - c * e,
        f * g - d * i,
        a * i - c * g,
        c * d - a * f,
        d * h - e * g,
        b * g - a * h,
        a * e - b * d,
    ];
    let det = a * co[0] + b * co[3] + c * co[6];
    co.map(|x| x / det)
}

/// Power iterations of [`calibrate_ring`].
const POWER_ITERATIONS: usize = 40;

/// [`RingMobility`] of the ring with points `x`, by power iteration on
/// `P M P` (`P` removes the translations and the rotation about the
/// centroid). `mobility(f, u)` applies one fluid step's `M`: spreads the
/// point forces `f` (dyn/cm) onto a fluid at rest, steps it, interpolates
/// the velocities `u` (cm/s) back. `gram` is the ring's mean `Dₖ`.
pub fn calibrate_ring(
    x: &[[f64; 2]],
    gram: f64,
    mut mobility: impl FnMut(&[[f64; 2]], &mut [[f64; 2]]),
) -> RingMobility {
    let n = x.len();
    let c = super::structure::centroid(x);
    let rot: Vec<[f64; 2]> = x.iter().map(|p| [-(p[1] - c[1]), p[0] - c[0]]).collect();
    let rot2: f64 = rot.iter().map(|r| r[0] * r[0] + r[1] * r[1]).sum();
    let project = |v: &mut [[f64; 2]]| {
        let (mx, my) = v.iter().fold((0.0, 0.0), |(a, b), q| (a + q[0], b + q[1]));
        let (mx, my) = (mx / n as f64, my / n as f64);
        for q in v.iter_mut() {
            q[0] -= mx;
            q[1] -= my;
        }
        if rot2 > 0.0 {
            let w: f64 = v
                .iter()
                .zip(&rot)
                .map(|(q, r)| q[0] * r[0] + q[1] * r[1])
                .sum::<f64>()
                / rot2;
            for (q, r) in v.iter_mut().zip(&rot) {
                q[0] -= w * r[0];
                q[1] -= w * r[1];
            }
        }
    };
    let norm = |v: &[[f64; 2]]| {
        v.iter()
            .map(|q| q[0] * q[0] + q[1] * q[1])
            .sum::<f64>()
            .sqrt()
    };
    // A start with every shape mode in it (fixed, so the result is too).
    let mut v: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let t = k as f64 * 2.399_963_229_728_653; // golden angle
            [
                t.cos() + 0.3 * (3.0 * t).sin(),
                t.sin() - 0.2 * (2.0 * t).cos(),
            ]
        })
        .collect();
    let mut u = vec![[0.0; 2]; n];
    let mut lambda = 0.0;
    project(&mut v);
    for _ in 0..POWER_ITERATIONS {
        let nv = norm(&v);
        if nv == 0.0 {
            break;
        }
        for q in v.iter_mut() {
            q[0] /= nv;
            q[1] /= nv;
        }
        mobility(&v, &mut u);
        project(&mut u);
        lambda = u
            .iter()
            .zip(&v)
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
            .sum::<f64>();
        std::mem::swap(&mut u, &mut v);
    }
    RingMobility {
        shape: lambda.max(f64::MIN_POSITIVE),
        gram,
    }
}

/// Margin of a structure's measured mobility: the drag uses `β M̂(θ)`.
/// The stability bound needs `β ≥ ½` for the structure alone and `β ≥ 1`
/// with one neighbour (`M ≤ 2 blockdiag(M)` for two blocks; `k` blocks
/// moving together need up to `k/2`); 1.5 is measured, not proven, for
/// Fig. 2's clumps (1.1 blew up two of three seeds at 20×), and a stiff mode
/// still relaxes by 1/β ≈ 2/3 of its way per step.
pub const MODE_MARGIN: f64 = 1.5;

/// Margin of a straight wall's measured modes ([`Modes::wall`]): 1, the
/// bound for two blocks. With `M̃` the true wall blocks, the channel's two
/// walls alone have `μ = 1 ± σ`, `σ < 1` the singular values of their
/// normalised coupling `M₁₁^{-1/2} M₁₂ M₂₂^{-1/2}` (`M` positive
/// definite), so `|1 − μ| < 1`: stable, and a lone wall's stiff mode
/// settles in one step. The measured `M̂` is averaged over two probe
/// points, so this holds only approximately. Against
/// [`MODE_MARGIN`] it takes about a quarter of the error out of a cell
/// near it (a cell 2 µm above the wall at 20×: +2.59 % too far in 0.02 s
/// against +3.37 %); the cells' own margin stays 1.5, and with them the
/// bound is measured (Fig. 2, 15 seeds at 20×), not proven.
pub const WALL_MODE_MARGIN: f64 = 1.0;

type C64 = num_complex::Complex64;

/// A planned transform of the modes' length.
type Plan = std::sync::Arc<dyn rustfft::Fft<f64>>;

/// A structure solved mode by mode: a chain of `n` points whose one-step
/// point mobility `M` and rest Hessian `H₀` are (nearly) circulant in the
/// point index, in a frame attached to each point — the fixed `(x, y)`
/// frame for a straight wall, the radial–tangential frame `(r̂ₖ, t̂ₖ)` about
/// the centroid for a ring. In Fourier modes `θ = 2πm/n` the system is one
/// 2×2 complex one per mode:
///
/// ```text
/// (I + Δt M̂(θ) Ĥ₀(θ)) V̂ = Û − M̂(θ) Ê,     Ê ← −Δt Ĥ₀(θ) V̂
/// ```
///
/// `M̂` is measured once, by one fluid step from rest under a unit force at
/// each probe point along each axis of its frame, averaged over the probes
/// (the kernel's weights depend a little on the sub-grid position), times
/// the margin ([`WALL_MODE_MARGIN`] for a wall, [`MODE_MARGIN`] for a
/// ring); `Ĥ₀` by differentiating the elastic forces at rest.
/// Every mode then gets its own drag: the few the fluid moves well (a
/// wall's long waves, a ring's strain), and the many it barely moves (a
/// ring narrower than the kernel changes its area or its high modes only
/// through the discrete divergence of the interpolated velocity), which a
/// single drag would have to treat as mobile as the most mobile one and so
/// relax tens of times too slowly, letting the fluid through the ring.
pub struct Modes {
    n: usize,
    /// β: `mobility` over the measured mobility.
    margin: f64,
    /// `β M̂(θ_m)` per mode, row-major 2×2 (cm/s per dyn/cm).
    mobility: Vec<[C64; 4]>,
    /// `Ĥ₀(θ_m)` per mode, row-major 2×2 (dyn/cm²).
    hessian: Vec<[C64; 4]>,
    fwd: std::sync::Arc<dyn rustfft::Fft<f64>>,
    inv: std::sync::Arc<dyn rustfft::Fft<f64>>,
    /// Scratch: the transforms of U's and E's components.
    buf: [Vec<C64>; 4],
    scratch: Vec<C64>,
}

impl std::fmt::Debug for Modes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Modes")
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

/// Circulant symbols `Σⱼ C(j) e^{−2πijm/n}` of 2×2 blocks given by
/// `column(p, d)`: the response (in the frame of each point) to a unit
/// force along axis `d` of point `p`'s frame, averaged over `probes`.
fn symbols(
    n: usize,
    probes: &[usize],
    fwd: &dyn rustfft::Fft<f64>,
    scratch: &mut [C64],
    mut column: impl FnMut(usize, usize, &mut [[f64; 2]]),
) -> Vec<[C64; 4]> {
    let mut sym = vec![[C64::new(0.0, 0.0); 4]; n];
    let mut out = vec![[0.0; 2]; n];
    let mut col = vec![C64::new(0.0, 0.0); n];
    let w = 1.0 / probes.len() as f64;
    for &p in probes {
        for d in 0..2 {
            column(p, d, &mut out);
            for comp in 0..2 {
                for (j, c) in col.iter_mut().enumerate() {
                    *c = C64::new(out[(j + p) % n][comp], 0.0);
                }
                fwd.process_with_scratch(&mut col, scratch);
                for (m, c) in col.iter().enumerate() {
                    sym[m][comp * 2 + d] += w * c;
                }
            }
        }
    }
    // Exactly Hermitian per mode (up to round-off and the sub-grid
    // dependence it already is).
    for m in sym.iter_mut() {
        let off = 0.5 * (m[1] + m[2].conj());
        *m = [
            C64::new(m[0].re, 0.0),
            off,
            off.conj(),
            C64::new(m[3].re, 0.0),
        ];
    }
    sym
}

impl Modes {
    /// Forward and inverse transforms of length `n`, and scratch for both.
    pub(super) fn plan(n: usize) -> (Plan, Plan, Vec<C64>) {
        let mut planner = rustfft::FftPlanner::new();
        let fwd = planner.plan_fft_forward(n);
        let inv = planner.plan_fft_inverse(n);
        let len = fwd
            .get_inplace_scratch_len()
            .max(inv.get_inplace_scratch_len());
        (fwd, inv, vec![C64::new(0.0, 0.0); len])
    }

    fn assemble(
        n: usize,
        margin: f64,
        mobility: Vec<[C64; 4]>,
        hessian: Vec<[C64; 4]>,
        fwd: std::sync::Arc<dyn rustfft::Fft<f64>>,
        inv: std::sync::Arc<dyn rustfft::Fft<f64>>,
        scratch: Vec<C64>,
    ) -> Modes {
        let mobility = mobility
            .into_iter()
            .map(|m| m.map(|c| margin * c))
            .collect();
        Modes {
            n,
            margin,
            mobility,
            hessian,
            fwd,
            inv,
            buf: std::array::from_fn(|_| vec![C64::new(0.0, 0.0); n]),
            scratch,
        }
    }

    /// The modes of `wall` if it is straight, uniform and closed (at least 8
    /// points, anchors equally spaced on a line, one rest length), with
    /// `probe(f, out)` the velocities (cm/s) of every wall point at its
    /// anchor under the point forces `f` (dyn/cm) after one fluid step from
    /// rest. Probes at points 0 and 1 (a spacing of h/2 puts every other
    /// point on a node).
    pub fn wall(wall: &Wall, mut probe: impl FnMut(&[[f64; 2]], &mut [[f64; 2]])) -> Option<Modes> {
        let n = wall.len();
        let offset = wall.closing?;
        if n < 8 {
            return None;
        }
        let a = &wall.anchors;
        let step = [offset[0] / n as f64, offset[1] / n as f64];
        let ds = (step[0] * step[0] + step[1] * step[1]).sqrt();
        let straight = a.iter().enumerate().all(|(j, p)| {
            let q = [a[0][0] + j as f64 * step[0], a[0][1] + j as f64 * step[1]];
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() <= 1e-6 * ds
        });
        let uniform = wall.rest_length.iter().all(|l| (l - ds).abs() <= 1e-6 * ds);
        if !straight || !uniform || ds == 0.0 {
            return None;
        }
        let t = [step[0] / ds, step[1] / ds];
        let (fwd, inv, mut scratch) = Self::plan(n);
        let mut f = vec![[0.0; 2]; n];
        let mobility = symbols(n, &[0, 1], fwd.as_ref(), &mut scratch, |p, d, out| {
            f.iter_mut().for_each(|x| *x = [0.0; 2]);
            f[p][d] = 1.0;
            probe(&f, out);
        });
        let hessian = (0..n)
            .map(|m| {
                let th = 2.0 * std::f64::consts::PI * m as f64 / n as f64;
                let s = 2.0 * wall.stretch * (1.0 - th.cos());
                let k = wall.tether;
                [
                    k + s * t[0] * t[0],
                    s * t[0] * t[1],
                    s * t[0] * t[1],
                    k + s * t[1] * t[1],
                ]
                .map(|x| C64::new(x, 0.0))
            })
            .collect();
        Some(Self::assemble(
            n,
            WALL_MODE_MARGIN,
            mobility,
            hessian,
            fwd,
            inv,
            scratch,
        ))
    }

    /// The modes of a ring of the scenario's cells: `ring` at its reference
    /// shape (a circle), `probe(f, out)` as for [`Modes::wall`] at the
    /// ring's points, every point a probe (in its radial–tangential frame).
    pub fn ring(ring: &Ring, mut probe: impl FnMut(&[[f64; 2]], &mut [[f64; 2]])) -> Modes {
        let n = ring.len();
        let frames = radial_frames(&ring.points);
        let (fwd, inv, mut scratch) = Self::plan(n);
        let to_frames = |v: &[[f64; 2]], out: &mut [[f64; 2]]| {
            for ((o, q), f) in out.iter_mut().zip(v).zip(&frames) {
                *o = [q[0] * f[0] + q[1] * f[1], -q[0] * f[1] + q[1] * f[0]];
            }
        };
        let mut f = vec![[0.0; 2]; n];
        let mut xy = vec![[0.0; 2]; n];
        let probes: Vec<usize> = (0..n).collect();
        let mobility = symbols(n, &probes, fwd.as_ref(), &mut scratch, |p, d, out| {
            f.iter_mut().for_each(|x| *x = [0.0; 2]);
            let e = frames[p];
            f[p] = if d == 0 { [e[0], e[1]] } else { [-e[1], e[0]] };
            probe(&f, &mut xy);
            to_frames(&xy, out);
        });
        // H₀ by central differences of the elastic forces at rest: the
        // force change under a unit displacement of one point, in frames.
        let eps = 1e-6 * structure_size(&ring.points);
        let (mut fp, mut fm) = (vec![[0.0; 2]; n], vec![[0.0; 2]; n]);
        let hessian = symbols(n, &probes, fwd.as_ref(), &mut scratch, |p, d, out| {
            let e = frames[p];
            let dir = if d == 0 { [e[0], e[1]] } else { [-e[1], e[0]] };
            let mut moved = ring.clone();
            moved.points[p][0] += eps * dir[0];
            moved.points[p][1] += eps * dir[1];
            moved.elastic_forces(&mut fp);
            let mut moved = ring.clone();
            moved.points[p][0] -= eps * dir[0];
            moved.points[p][1] -= eps * dir[1];
            moved.elastic_forces(&mut fm);
            for (x, (a, b)) in xy.iter_mut().zip(fp.iter().zip(&fm)) {
                // H e = −dF/dε
                *x = [-(a[0] - b[0]) / (2.0 * eps), -(a[1] - b[1]) / (2.0 * eps)];
            }
            to_frames(&xy, out);
        });
        Self::assemble(n, MODE_MARGIN, mobility, hessian, fwd, inv, scratch)
    }

    /// Points of the structure.
    pub fn len(&self) -> usize {
        self.n
    }

    /// The blocks `B(d)` (row-major 2×2, frames) of the circulant inverse of
    /// the mobility: `B(d) = (1/n) Σₘ M̂(θₘ)⁻¹ e^{2πimd/n}`.
    pub fn inverse_blocks(&self) -> Vec<[f64; 4]> {
        let n = self.n;
        let inv: Vec<[C64; 4]> = self
            .mobility
            .iter()
            .map(|c| {
                let det = c[0] * c[3] - c[1] * c[2];
                [c[3] / det, -c[1] / det, -c[2] / det, c[0] / det]
            })
            .collect();
        (0..n)
            .map(|d| {
                let mut b = [0.0; 4];
                for (m, ci) in inv.iter().enumerate() {
                    let th = 2.0 * std::f64::consts::PI * (m * d % n) as f64 / n as f64;
                    let e = C64::new(th.cos(), th.sin());
                    for q in 0..4 {
                        b[q] += (ci[q] * e).re / n as f64;
                    }
                }
                b
            })
            .collect()
    }

    /// True for no points (never built).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Solves the modes for `V` (`v`) from `U` (`u`), all in the
    /// structure's frames, by `scheme`; with `e`, also the force increment
    /// `−Δt H₀ V`.
    fn solve(
        &mut self,
        dt: f64,
        scheme: ImplicitScheme,
        u: &[[f64; 2]],
        v: &mut [[f64; 2]],
        e: Option<&mut [[f64; 2]]>,
    ) {
        let n = self.n;
        let g = scheme.gamma(self.margin);
        let two = scheme.stages() == 2;
        let [bx, by, ex, ey] = &mut self.buf;
        for j in 0..n {
            bx[j] = C64::new(u[j][0], 0.0);
            by[j] = C64::new(u[j][1], 0.0);
        }
        self.fwd.process_with_scratch(bx, &mut self.scratch);
        self.fwd.process_with_scratch(by, &mut self.scratch);
        let one = C64::new(1.0, 0.0);
        let gdt = g * dt;
        for m in 0..n {
            let c = &self.mobility[m];
            let h = &self.hessian[m];
            // A = I + γΔt Ĉ Ĥ
            let a00 = one + gdt * (c[0] * h[0] + c[1] * h[2]);
            let a01 = gdt * (c[0] * h[1] + c[1] * h[3]);
            let a10 = gdt * (c[2] * h[0] + c[3] * h[2]);
            let a11 = one + gdt * (c[2] * h[1] + c[3] * h[3]);
            let inv_det = one / (a00 * a11 - a01 * a10);
            let solve = |r0: C64, r1: C64| {
                (
                    (a11 * r0 - a01 * r1) * inv_det,
                    (a00 * r1 - a10 * r0) * inv_det,
                )
            };
            let (mut v0, mut v1) = solve(bx[m], by[m]);
            if two {
                // V = γW₁ + (1 − γ)W₂, W₂ = A⁻¹W₁
                let (w0, w1) = solve(v0, v1);
                v0 = g * v0 + (1.0 - g) * w0;
                v1 = g * v1 + (1.0 - g) * w1;
            }
            bx[m] = v0;
            by[m] = v1;
            // Ê = −Δt Ĥ V̂
            ex[m] = -dt * (h[0] * v0 + h[1] * v1);
            ey[m] = -dt * (h[2] * v0 + h[3] * v1);
        }
        self.inv.process_with_scratch(bx, &mut self.scratch);
        self.inv.process_with_scratch(by, &mut self.scratch);
        let inv_n = 1.0 / n as f64;
        for j in 0..n {
            v[j] = [bx[j].re * inv_n, by[j].re * inv_n];
        }
        if let Some(e) = e {
            self.inv.process_with_scratch(ex, &mut self.scratch);
            self.inv.process_with_scratch(ey, &mut self.scratch);
            for j in 0..n {
                e[j] = [ex[j].re * inv_n, ey[j].re * inv_n];
            }
        }
    }
}

/// Two straight walls of one length and spacing (a channel's), solved
/// together mode by mode: `(I + γΔt M̂ Ĥ) V̂ = Û` per mode `m`, with `M̂(θₘ)`
/// the measured 4×4 symbol of both walls' points (wall A's `x, y`, then wall
/// B's) and `Ĥ` block-diagonal, each wall's own rest Hessian.
///
/// Solved wall by wall ([`Modes::wall`]), each wall's `M̃` is measured with
/// the other wall absent, but the channel's long normal waves move both
/// walls as one: in Fig. 2's channel at 256×128, the normal mean mode's
/// symbol is `[[m, m], [m, m]]` (the fluid's uniform vertical velocity), and
/// mode 1's has a coupling of 0.61 of its diagonal. Each wall then answers
/// the other's share as well, and after a sudden change of the flow (a
/// flagellar flip) the walls ring for about ten steps. Together, `M̃` is
/// the walls' measured mobility (margin 1, [`WALL_MODE_MARGIN`]), so the
/// two walls alone settle a stiff mode in one step (docs/NUMERICS.md,
/// "Tried against row A").
pub struct WallPair {
    /// Points per wall.
    n: usize,
    /// The pair's first wall (the second is `first + 1`).
    pub first: usize,
    /// `β M̂(θₘ)` per mode `m ≤ n/2`, 4×4 (cm/s per dyn/cm).
    mobility: Vec<[[C64; 4]; 4]>,
    /// `Ĥ₀(θₘ)` per mode `m ≤ n/2`, block-diagonal 4×4 (dyn/cm²).
    hessian: Vec<[[C64; 4]; 4]>,
    fwd: Plan,
    inv: Plan,
    /// Scratch: per wall, the transform of `Uₓ + iU_y`, then of `Vₓ + iV_y`
    /// and of `Eₓ + iE_y`.
    buf: [Vec<C64>; 2],
    vbuf: [Vec<C64>; 2],
    ebuf: [Vec<C64>; 2],
    scratch: Vec<C64>,
    /// Per mode `m ≤ n/2`, the step's operators on `Û(θₘ)`: `P`, with
    /// `V̂ = PÛ` (one stage `A⁻¹`; two `γA⁻¹ + (1 − γ)A⁻²`, `A = I + γΔt M̂
    /// Ĥ`), and `Q = −Δt Ĥ P`, with `Ê = QÛ`; for `key`.
    ops: Vec<[[[C64; 4]; 4]; 2]>,
    /// `(Δt, γ, stages)` of `ops`; `None`: not built yet.
    key: Option<(f64, f64, usize)>,
}

/// A 4×4 complex matrix factored by Gaussian elimination with partial
/// pivoting: the row swapped in at each column, the multipliers below the
/// diagonal and `U` on and above it. [`WallPair`] solves it for the unit
/// vectors, once per `(Δt, γ, stages)`, to build its operators.
#[derive(Clone, Copy)]
struct Lu4 {
    piv: [usize; 4],
    m: [[C64; 4]; 4],
}

impl Lu4 {
    fn new(a: &[[C64; 4]; 4]) -> Lu4 {
        let mut m = *a;
        let mut piv = [0; 4];
        for c in 0..4 {
            let p = (c..4)
                .max_by(|&i, &j| m[i][c].norm().total_cmp(&m[j][c].norm()))
                .unwrap_or(c);
            piv[c] = p;
            m.swap(c, p);
            for r in c + 1..4 {
                let f = m[r][c] / m[c][c];
                let (top, rest) = m.split_at_mut(r);
                for (q, t) in rest[0][c + 1..].iter_mut().zip(&top[c][c + 1..]) {
                    *q -= f * t;
                }
                rest[0][c] = f;
            }
        }
        Lu4 { piv, m }
    }

    fn solve(&self, b: [C64; 4]) -> [C64; 4] {
        let (m, mut x) = (&self.m, b);
        // The rows as the factorisation left them (the multipliers moved
        // with their rows), then each column's updates in order: each entry
        // gets the same operations as in an elimination of `[A | b]`
        // (measured: Fig. 2 at 20× to 0.3 s equal, bit for bit, to solving
        // every step).
        for (c, &p) in self.piv.iter().enumerate() {
            x.swap(c, p);
        }
        for c in 0..4 {
            for r in c + 1..4 {
                let t = x[c];
                x[r] -= m[r][c] * t;
            }
        }
        let mut y = [C64::new(0.0, 0.0); 4];
        for r in (0..4).rev() {
            let mut s = x[r];
            for k in r + 1..4 {
                s -= m[r][k] * y[k];
            }
            y[r] = s / m[r][r];
        }
        y
    }
}

impl std::fmt::Debug for WallPair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WallPair")
            .field("n", &self.n)
            .field("first", &self.first)
            .finish()
    }
}

impl WallPair {
    /// Walls `first` and `first + 1` together, when both have modes
    /// (`modes`, from [`Modes::wall`]) and are of one length and spacing
    /// (the same closing offset); `probe(f, out)` as for [`Modes::wall`] at
    /// both walls' anchors (wall A's points, then wall B's), after one
    /// fluid step from rest. Probes at points 0 and 1 of each wall.
    pub fn new(
        first: usize,
        walls: (&Wall, &Wall),
        modes: (&Modes, &Modes),
        mut probe: impl FnMut(&[[f64; 2]], &mut [[f64; 2]]),
    ) -> Option<WallPair> {
        let n = walls.0.len();
        let (ca, cb) = (walls.0.closing?, walls.1.closing?);
        let same = (ca[0] - cb[0]).hypot(ca[1] - cb[1]) <= 1e-9 * ca[0].hypot(ca[1]);
        if walls.1.len() != n || modes.0.n != n || modes.1.n != n || !same {
            return None;
        }
        let (fwd, inv, mut scratch) = Modes::plan(n);
        let zero = C64::new(0.0, 0.0);
        // The symbol of the response of wall t's component c to a unit
        // force along d at wall s's point p, averaged over p = 0, 1.
        let mut sym = vec![[[zero; 4]; 4]; n];
        let mut f = vec![[0.0; 2]; 2 * n];
        let mut out = vec![[0.0; 2]; 2 * n];
        let mut col = vec![zero; n];
        for src in 0..2 {
            for p in [0, 1] {
                for d in 0..2 {
                    f.iter_mut().for_each(|x| *x = [0.0; 2]);
                    f[src * n + p][d] = 1.0;
                    probe(&f, &mut out);
                    for tgt in 0..2 {
                        for c in 0..2 {
                            for (j, x) in col.iter_mut().enumerate() {
                                *x = C64::new(out[tgt * n + (j + p) % n][c], 0.0);
                            }
                            fwd.process_with_scratch(&mut col, &mut scratch);
                            for (s, x) in sym.iter_mut().zip(&col) {
                                s[2 * tgt + c][2 * src + d] += 0.5 * x;
                            }
                        }
                    }
                }
            }
        }
        // Exactly Hermitian per mode, with the margin; the modes m ≤ n/2
        // (the others are their conjugates).
        let half = n / 2 + 1;
        let mobility = sym[..half]
            .iter()
            .map(|s| {
                std::array::from_fn(|r| {
                    std::array::from_fn(|c| WALL_MODE_MARGIN * 0.5 * (s[r][c] + s[c][r].conj()))
                })
            })
            .collect();
        let hessian = (0..half)
            .map(|m| {
                let mut h = [[zero; 4]; 4];
                for r in 0..2 {
                    for c in 0..2 {
                        h[r][c] = modes.0.hessian[m][2 * r + c];
                        h[2 + r][2 + c] = modes.1.hessian[m][2 * r + c];
                    }
                }
                h
            })
            .collect();
        Some(WallPair {
            n,
            first,
            mobility,
            hessian,
            fwd,
            inv,
            buf: std::array::from_fn(|_| vec![zero; n]),
            vbuf: std::array::from_fn(|_| vec![zero; n]),
            ebuf: std::array::from_fn(|_| vec![zero; n]),
            scratch,
            ops: vec![[[[zero; 4]; 4]; 2]; half],
            key: None,
        })
    }

    /// Builds [`WallPair::ops`] for `(Δt, γ)` and `stages`.
    fn build(&mut self, dt: f64, g: f64, stages: usize) {
        let (zero, one) = (C64::new(0.0, 0.0), C64::new(1.0, 0.0));
        let n = self.n;
        for (m, op) in self.ops.iter_mut().enumerate() {
            let (c, h) = (&self.mobility[m], &self.hessian[m]);
            let a: [[C64; 4]; 4] = std::array::from_fn(|r| {
                std::array::from_fn(|q| {
                    let s: C64 = (0..4).map(|k| c[r][k] * h[k][q]).sum();
                    let d = if r == q { one } else { zero };
                    d + g * dt * s
                })
            });
            let lu = Lu4::new(&a);
            let mut p = [[zero; 4]; 4];
            for q in 0..4 {
                let mut y = lu.solve(std::array::from_fn(|k| if k == q { one } else { zero }));
                if stages == 2 {
                    // V = γW₁ + (1 − γ)W₂, W₂ = A⁻¹W₁
                    let w = lu.solve(y);
                    y = std::array::from_fn(|k| g * y[k] + (1.0 - g) * w[k]);
                }
                for (r, x) in y.iter().enumerate() {
                    p[r][q] = *x;
                }
            }
            let mut e: [[C64; 4]; 4] = std::array::from_fn(|r| {
                std::array::from_fn(|q| -dt * (0..4).map(|k| h[r][k] * p[k][q]).sum::<C64>())
            });
            if (2 * m) % n == 0 {
                // θ = 0 and π: a real operator's symbol is real there.
                for x in p.iter_mut().chain(e.iter_mut()).flatten() {
                    x.im = 0.0;
                }
            }
            *op = [p, e];
        }
        self.key = Some((dt, g, stages));
    }

    /// Solves both walls for `V` (`v`, wall A's `n` points then wall B's)
    /// from `U` (`u`) by `scheme`; with `e`, also the increment `−Δt H₀ V`.
    ///
    /// Each wall's `x` and `y` go through one complex transform, of `Uₓ +
    /// iU_y`, and only the modes `m ≤ n/2` are solved: `U` is real, so
    /// `Ûₓ(θₘ) = (Ẑ(m) + Ẑ(n − m)*)/2`, `Û_y(θₘ) = (Ẑ(m) − Ẑ(n − m)*)/2i`,
    /// and mode `n − m` is mode `m`'s conjugate.
    fn solve(
        &mut self,
        dt: f64,
        scheme: ImplicitScheme,
        u: &[[f64; 2]],
        v: &mut [[f64; 2]],
        e: Option<&mut [[f64; 2]]>,
    ) {
        let n = self.n;
        let g = scheme.gamma(WALL_MODE_MARGIN);
        if self.key != Some((dt, g, scheme.stages())) {
            self.build(dt, g, scheme.stages());
        }
        for (w, b) in self.buf.iter_mut().enumerate() {
            for (x, q) in b.iter_mut().zip(&u[w * n..(w + 1) * n]) {
                *x = C64::new(q[0], q[1]);
            }
            self.fwd.process_with_scratch(b, &mut self.scratch);
        }
        let want = e.is_some();
        let (half, i) = (C64::new(0.5, 0.0), C64::new(0.0, 1.0));
        let mul = |a: &[[C64; 4]; 4], b: &[C64; 4]| -> [C64; 4] {
            std::array::from_fn(|r| {
                a[r][0] * b[0] + a[r][1] * b[1] + a[r][2] * b[2] + a[r][3] * b[3]
            })
        };
        for (m, [p, q]) in self.ops.iter().enumerate() {
            let mc = (n - m) % n;
            let mut b = [C64::new(0.0, 0.0); 4];
            for w in 0..2 {
                let (z, zc) = (self.buf[w][m], self.buf[w][mc].conj());
                b[2 * w] = half * (z + zc);
                b[2 * w + 1] = -i * half * (z - zc);
            }
            let y = mul(p, &b);
            for w in 0..2 {
                let (x, z) = (y[2 * w], y[2 * w + 1]);
                self.vbuf[w][m] = x + i * z;
                self.vbuf[w][mc] = x.conj() + i * z.conj();
            }
            if want {
                let y = mul(q, &b);
                for w in 0..2 {
                    let (x, z) = (y[2 * w], y[2 * w + 1]);
                    self.ebuf[w][m] = x + i * z;
                    self.ebuf[w][mc] = x.conj() + i * z.conj();
                }
            }
        }
        let inv_n = 1.0 / n as f64;
        for (w, b) in self.vbuf.iter_mut().enumerate() {
            self.inv.process_with_scratch(b, &mut self.scratch);
            for (q, x) in v[w * n..(w + 1) * n].iter_mut().zip(b.iter()) {
                *q = [x.re * inv_n, x.im * inv_n];
            }
        }
        if let Some(e) = e {
            for (w, b) in self.ebuf.iter_mut().enumerate() {
                self.inv.process_with_scratch(b, &mut self.scratch);
                for (q, x) in e[w * n..(w + 1) * n].iter_mut().zip(b.iter()) {
                    *q = [x.re * inv_n, x.im * inv_n];
                }
            }
        }
    }
}

/// `(cos φₖ, sin φₖ)` of each point's angle about the centroid: the radial
/// unit vector `r̂ₖ` (the tangential one is `t̂ₖ = (−sin φₖ, cos φₖ)`),
/// appended to `out`.
fn push_radial_frames(x: &[[f64; 2]], out: &mut Vec<[f64; 2]>) {
    let c = super::structure::centroid(x);
    out.extend(x.iter().map(|p| {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        let r = dx.hypot(dy);
        if r > 0.0 {
            [dx / r, dy / r]
        } else {
            [1.0, 0.0]
        }
    }));
}

/// `(cos φₖ, sin φₖ)` of each point of `x` about its centroid.
fn radial_frames(x: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v = Vec::with_capacity(x.len());
    push_radial_frames(x, &mut v);
    v
}

/// The ring has the point constants, rest lengths and rest cross products
/// the modes were measured with (to 1e-9).
fn like_calibration(
    ring: &Ring,
    reference: Option<(super::structure::RingConstants, f64, f64)>,
) -> bool {
    let Some((k, l0, c0)) = reference else {
        return false;
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(f64::MIN_POSITIVE);
    close(ring.k.stretch, k.stretch)
        && close(ring.k.bend, k.bend)
        && ring.rest_length.iter().all(|&l| close(l, l0))
        && ring.rest_cross.iter().all(|&c| close(c, c0))
}

/// Largest relative change of a segment's length or a vertex's cross
/// product from the reference, beyond which a ring is solved with its own
/// Hessian (in a dense matrix, the modes' inverse mobility its other term)
/// instead of the rest Hessian of the modes.
pub const MODES_MAX_STRAIN: f64 = 0.1;

/// The ring is within [`MODES_MAX_STRAIN`] of its reference shape.
fn near_rest(ring: &Ring) -> bool {
    let p = &ring.points;
    let n = p.len();
    (0..n).all(|m| {
        let mp = if m + 1 == n { 0 } else { m + 1 };
        let mm = if m == 0 { n - 1 } else { m - 1 };
        let b = [p[mp][0] - p[m][0], p[mp][1] - p[m][1]];
        let a = [p[m][0] - p[mm][0], p[m][1] - p[mm][1]];
        let l0 = ring.rest_length[m];
        let c0 = ring.rest_cross[m];
        let len_ok = l0 <= 0.0 || (b[0].hypot(b[1]) / l0 - 1.0).abs() <= MODES_MAX_STRAIN;
        let cross_ok =
            c0 == 0.0 || ((a[0] * b[1] - a[1] * b[0]) / c0 - 1.0).abs() <= MODES_MAX_STRAIN;
        len_ok && cross_ok
    })
}

fn structure_size(x: &[[f64; 2]]) -> f64 {
    let c = super::structure::centroid(x);
    x.iter()
        .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
        .fold(0.0, f64::max)
        .max(1e-12)
}

#[derive(Debug, Default)]
struct RigidWork {
    centroid: Vec<[f64; 2]>,
    lens: Vec<usize>,
    positions: Vec<[f64; 2]>,
    // The CG's vectors.
    x: Soa3,
    r: Soa3,
    z: Soa3,
    p: Soa3,
    q: Soa3,
    /// The inverses of the diagonal blocks (the preconditioner).
    pre: Soa9,
    /// The matrix's diagonal blocks, one per cell, row-major (assembly).
    diag9: Vec<[f64; 9]>,
    /// The same blocks by entry.
    diag: Soa9,
    /// Its off-diagonal blocks, row-major: (row cell, column cell ≥ row
    /// cell, block), one per linked pair after merging.
    off: Vec<(usize, usize, [f64; 9])>,
    /// The step's links, with their levers.
    ends: Vec<LinkEnd>,
    /// CG iterations of the last step.
    iterations: usize,
}

/// The cells' 3-vectors `(W_x, W_y, Ω)` by component, each over the
/// cells, so that the loops over cells vectorise.
type Soa3 = [Vec<f64>; 3];

/// The cells' 3×3 blocks by entry (row-major index), each over the cells.
type Soa9 = [Vec<f64>; 9];

/// Zeroes `v` for `n` cells.
fn soa_zero<const K: usize>(v: &mut [Vec<f64>; K], n: usize) {
    for c in v.iter_mut() {
        c.clear();
        c.resize(n, 0.0);
    }
}

/// `out = m v`, cell by cell.
fn soa_mul(m: &Soa9, v: &Soa3, out: &mut Soa3) {
    let n = v[0].len();
    let (v0, v1, v2) = (&v[0][..n], &v[1][..n], &v[2][..n]);
    for (r, o) in out.iter_mut().enumerate() {
        let (a, b, c) = (&m[3 * r][..n], &m[3 * r + 1][..n], &m[3 * r + 2][..n]);
        let o = &mut o[..n];
        for i in 0..n {
            o[i] = a[i] * v0[i] + b[i] * v1[i] + c[i] * v2[i];
        }
    }
}

/// `Σ aᵢ·bᵢ` over the cells.
fn soa_dot(a: &Soa3, b: &Soa3) -> f64 {
    (0..3).map(|c| dot4(&a[c], &b[c])).sum()
}

/// Cell `i`'s 3-vector.
fn soa_get(v: &Soa3, i: usize) -> [f64; 3] {
    [v[0][i], v[1][i], v[2][i]]
}

/// Adds `sign · (f, r × f)` to cell `i`'s generalised force.
fn soa_add_wrench(out: &mut Soa3, i: usize, r: [f64; 2], f: [f64; 2], sign: f64) {
    out[0][i] += sign * f[0];
    out[1][i] += sign * f[1];
    out[2][i] += sign * (r[0] * f[1] - r[1] * f[0]);
}

/// Blocks by entry from `blocks`, one per cell.
fn soa_blocks(blocks: impl Iterator<Item = [f64; 9]>, out: &mut Soa9) {
    out.iter_mut().for_each(Vec::clear);
    for m in blocks {
        for (o, v) in out.iter_mut().zip(m) {
            o.push(v);
        }
    }
}

/// One link of the links' rigid solve: flat point `a` of cell `ca` at
/// lever `ra` from its centroid, to flat point `b`, of cell `end_b.0` at
/// lever `end_b.1` (`None`: a wall point, held still).
#[derive(Clone, Copy, Debug)]
struct LinkEnd {
    a: usize,
    ca: usize,
    ra: [f64; 2],
    b: usize,
    end_b: Option<(usize, [f64; 2])>,
}

/// Most CG iterations of the links' rigid solve.
const RIGID_MAX_ITERATIONS: usize = 200;

/// How one structure is solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Its banded matrix (the next of `mats`).
    Chain,
    /// Wall `i`'s modes.
    Wall(usize),
    /// Both walls of [`ImplicitWork::wall_pair`], one range.
    WallPair,
    /// The rings' modes (a ring near its rest shape).
    Ring,
    /// The rings' mode-by-mode mobility with the ring's own Hessian, in a
    /// dense matrix (a ring away from its rest shape), in a lane of one of
    /// the `batches` (`batch_points` says which).
    RingDense,
    /// Held where it is (a no-slip wall: `V = 0`).
    Fixed,
}

/// Where the structure weights come from.
pub enum Weights<'a> {
    /// The grid kernel's weights of every point.
    Kernel(&'a [KernelWeights]),
    /// The fixed-width delta's weights (points `0..n`).
    Blob(&'a BlobWeights),
}

/// A structure whose matrix was not positive definite: never for a finite
/// configuration (the matrix is `ζ I` plus a positive semidefinite part),
/// so a sign of NaN positions.
#[derive(Clone, Debug)]
pub struct Singular {
    /// Flat index of the first point of the structure.
    pub first_point: usize,
}

impl ImplicitWork {
    /// `Dₖ = Σₓ wₖ(x) ρ(x)` for the `np` structure points (grid order,
    /// `nx` nodes a row).
    pub fn gram_rows(&mut self, grid: &Grid, weights: Weights, np: usize) -> &[f64] {
        let nodes = grid.len();
        self.density.clear();
        self.density.resize(nodes, 0.0);
        self.gram.clear();
        self.gram.resize(np, 0.0);
        let inv_area = 1.0 / grid.cell_area();
        match weights {
            Weights::Kernel(w) => {
                let w = &w[..np];
                self.rhs.clear();
                self.rhs.resize(np, 1.0);
                crate::numerics::delta::spread_scalar(grid, w, &self.rhs, &mut self.density);
                for (g, wk) in self.gram.iter_mut().zip(w) {
                    *g = crate::numerics::delta::interpolate_scalar(grid, wk, &self.density);
                }
            }
            Weights::Blob(b) => {
                let nx = grid.nx;
                for q in 0..np {
                    b.nodes(q, nx, |k, w| self.density[k] += w * inv_area);
                }
                for (q, g) in self.gram.iter_mut().enumerate() {
                    let mut s = 0.0;
                    b.nodes(q, nx, |k, w| s += w * self.density[k]);
                    *g = s;
                }
            }
        }
        &self.gram
    }

    /// Builds and factors, structure by structure at the positions `Xⁿ`,
    /// the matrices `ζ + ΔtH` of the `np` structure points (walls' points
    /// first, then the rings', flat), with the drag `ζ` of every point.
    #[allow(clippy::too_many_arguments)]
    pub fn prepare<'r>(
        &mut self,
        grid: &Grid,
        rho: f64,
        dt: f64,
        weights: Weights,
        walls: &[Wall],
        rings: impl Iterator<Item = &'r Ring> + Clone,
        np: usize,
    ) -> Result<(), Singular> {
        // The Gram rows only where a diagonal or scalar drag needs them.
        let modes_n = self.ring_modes.as_ref().map(Modes::len);
        let need_gram = (0..walls.len())
            .any(|i| !self.fixed_walls && !self.wall_modes.get(i).is_some_and(|m| m.is_some()))
            || rings
                .clone()
                .any(|r| Some(r.len()) != modes_n || !like_calibration(r, self.modes_ring));
        if need_gram {
            self.gram_rows(grid, weights, np);
        }
        self.zeta.clear();
        self.ranges.clear();
        self.chains = 0;
        self.nbatches = 0;
        self.ring_b.clear();
        let scale = rho / dt;
        let wall_gamma = self.scheme.gamma(WALL_MODE_MARGIN);
        let ring_gamma = self.scheme.gamma(MODE_MARGIN);
        let mut o = 0;
        let pair = self.wall_pair.as_ref().and_then(|p| {
            let fits = |i: usize| walls.get(i).is_some_and(|w| w.len() == p.n);
            (fits(p.first) && fits(p.first + 1)).then_some(p.first)
        });
        for (i, wall) in walls.iter().enumerate() {
            let n = wall.len();
            if !self.fixed_walls && pair == Some(i) {
                // Walls i and i + 1 as one range of 2n points.
                self.zeta.extend(std::iter::repeat_n(0.0, 2 * n));
                self.ranges.push((o, 2 * n, Kind::WallPair, wall_gamma));
            } else if !self.fixed_walls && pair.is_some_and(|f| f + 1 == i) {
                // In the pair's range.
            } else if self.fixed_walls {
                self.zeta.extend(std::iter::repeat_n(0.0, n));
                self.ranges.push((o, n, Kind::Fixed, 1.0));
            } else if self.wall_modes.get(i).is_some_and(|m| m.is_some()) {
                self.zeta.extend(std::iter::repeat_n(0.0, n));
                self.ranges.push((o, n, Kind::Wall(i), wall_gamma));
            } else {
                self.start(n, 1, wall.closing.is_some(), scale, None, o, wall_gamma);
                self.assemble_wall(wall, wall_gamma * dt);
                self.finish(o)?;
            }
            o += n;
        }
        let ring_mobility = self.ring;
        let mut first_fail = None;
        self.frames.clear();
        self.frames.resize(o, [1.0, 0.0]);
        for ring in rings {
            let n = ring.len();
            let modes = self.ring_modes.as_ref().is_some_and(|m| m.len() == n)
                && like_calibration(ring, self.modes_ring);
            if modes && near_rest(ring) {
                self.zeta.extend(std::iter::repeat_n(0.0, n));
                push_radial_frames(&ring.points, &mut self.frames);
                self.ranges.push((o, n, Kind::Ring, ring_gamma));
            } else if modes {
                // In the points' frames (x = R x'): B + γΔt RᵀHR, with B the
                // modes' inverse mobility, the same for every ring, and H
                // banded, so only its blocks turn.
                self.zeta.extend(std::iter::repeat_n(0.0, n));
                let f0 = self.frames.len();
                push_radial_frames(&ring.points, &mut self.frames);
                let frames = &self.frames[f0..];
                if self.ring_b.len() != 4 * n * n {
                    dense_inverse_mobility(&self.ring_inverse[..n], &mut self.ring_b);
                }
                // Into the last batch if it has room, else a new one; its
                // lanes start as B.
                let b = self.nbatches;
                if b == 0 || !self.batches[b - 1].fits(2 * n) {
                    if self.batches.len() <= b {
                        self.batches.push(DenseBatch::default());
                        self.batch_points.push([0; LANES]);
                    }
                    self.batches[b].reset_to(2 * n, &self.ring_b);
                    self.nbatches += 1;
                }
                let b = self.nbatches - 1;
                let (l, mut lane) = self.batches[b].next_lane();
                ring_hessian(&mut lane, ring, ring_gamma * dt, Some(frames));
                self.batch_points[b][l] = o;
                self.ranges.push((o, n, Kind::RingDense, ring_gamma));
            } else {
                self.frames.extend(std::iter::repeat_n([1.0, 0.0], n));
                self.start(n, 2, true, scale, ring_mobility, o, ring_gamma);
                ring_hessian(self.current(), ring, ring_gamma * dt, None);
                if let Err(e) = self.finish(o) {
                    // The first ring's that fails, dense or banded.
                    first_fail.get_or_insert(e.first_point);
                }
            }
            o += n;
        }
        debug_assert_eq!(o, np);
        for (batch, points) in self.batches[..self.nbatches]
            .iter_mut()
            .zip(&self.batch_points)
        {
            if let Err((l, _)) = batch.factor() {
                let p = first_fail.get_or_insert(points[l]);
                *p = (*p).min(points[l]);
            }
        }
        if let Some(first_point) = first_fail {
            return Err(Singular { first_point });
        }
        self.dt = dt;
        Ok(())
    }

    /// Solves every structure for `V` (into `self.v`) given the fluid's
    /// point velocities `u`; with [`ImplicitWork::want_increment`], also the
    /// implicit force increment `−ΔtHV` (dyn/cm, into `self.increment`),
    /// what the elastic forces change by over the step to first order (the
    /// next step's `F(Xⁿ⁺¹)` gives it to the fluid).
    pub fn solve(&mut self, u: &[[f64; 2]]) {
        let np = u.len();
        self.v.resize(np, [0.0; 2]);
        self.increment.clear();
        self.increment.resize(np, [0.0; 2]);
        let want = self.want_increment;
        let (v, increment) = (&mut self.v, &mut self.increment);
        let mut chain = 0;
        let two = self.scheme.stages() == 2;
        for &(o, n, kind, g) in &self.ranges {
            let r = o..o + n;
            if kind == Kind::Fixed {
                // Held at the anchors (the no-slip walls): no motion, no
                // increment.
                v[r].iter_mut().for_each(|x| *x = [0.0; 2]);
            } else if kind == Kind::WallPair {
                let wp = self.wall_pair.as_mut().expect("a pair of walls");
                let e = want.then(|| &mut increment[r.clone()]);
                wp.solve(self.dt, self.scheme, &u[r.clone()], &mut v[r.clone()], e);
            } else if let Kind::Wall(i) = kind {
                let wm = self.wall_modes[i].as_mut().expect("a wall with modes");
                let e = want.then(|| &mut increment[r.clone()]);
                wm.solve(self.dt, self.scheme, &u[r.clone()], &mut v[r.clone()], e);
            } else if kind == Kind::RingDense {
                // Solved batch by batch below.
            } else if kind == Kind::Ring {
                // Into each point's radial–tangential frame and back.
                let modes = self.ring_modes.as_mut().expect("ring modes");
                let [lu, lv, le] = &mut self.local;
                let frames = &self.frames[r.clone()];
                lu.clear();
                lu.extend(
                    u[r.clone()]
                        .iter()
                        .zip(frames)
                        .map(|(q, f)| into_frame(*q, *f)),
                );
                lv.resize(n, [0.0; 2]);
                le.resize(n, [0.0; 2]);
                modes.solve(self.dt, self.scheme, lu, lv, want.then_some(&mut le[..]));
                for (k, f) in r.clone().zip(frames) {
                    v[k] = out_of_frame(lv[k - o], *f);
                    if want {
                        increment[k] = out_of_frame(le[k - o], *f);
                    }
                }
            } else {
                let m = &mut self.mats[chain];
                chain += 1;
                drag_solve(m, &self.zeta[r.clone()], &u[r.clone()], &mut self.rhs);
                for k in r.clone() {
                    let j = 2 * (k - o);
                    v[k] = [self.rhs[j], self.rhs[j + 1]];
                    // −ΔtHW₁ = ζ(W₁ − U)/γ
                    let z = self.zeta[k] / g;
                    increment[k] = [z * (v[k][0] - u[k][0]), z * (v[k][1] - u[k][1])];
                }
                if two {
                    drag_solve(m, &self.zeta[r.clone()], &v[r.clone()], &mut self.rhs);
                    for k in r.clone() {
                        let j = 2 * (k - o);
                        let w2 = [self.rhs[j], self.rhs[j + 1]];
                        // −ΔtHV = γ(−ΔtHW₁) + (1 − γ)(−ΔtHW₂),
                        // −ΔtHW₂ = ζ(W₂ − W₁)/γ
                        let z = self.zeta[k] / g;
                        for c in 0..2 {
                            let e2 = z * (w2[c] - v[k][c]);
                            increment[k][c] = g * increment[k][c] + (1.0 - g) * e2;
                            v[k][c] = g * v[k][c] + (1.0 - g) * w2[c];
                        }
                    }
                }
            }
        }
        self.solve_dense(u);
    }

    /// [`ImplicitWork::solve`] for the rings in dense batches: `rhs = B RᵀU`;
    /// `W₁ = R A⁻¹ rhs` (`A = B + γΔtRᵀHR`, in the points' frames); with two
    /// stages `W₂ = R A⁻¹ B RᵀW₁` and `V = γW₁ + (1 − γ)W₂`.
    fn solve_dense(&mut self, u: &[[f64; 2]]) {
        let want = self.want_increment;
        let two = self.scheme.stages() == 2;
        let g = self.scheme.gamma(MODE_MARGIN);
        let (v, increment) = (&mut self.v, &mut self.increment);
        let [local, rhs, diff] = &mut self.batch_scratch;
        let (frames, blocks) = (&self.frames[..], &self.ring_inverse[..]);
        for (batch, points) in self.batches[..self.nbatches].iter().zip(&self.batch_points) {
            let n = batch.n() / 2;
            let points = &points[..batch.len()];
            dense_stage(batch, points, (frames, blocks), u, local, rhs);
            for (l, &o) in points.iter().enumerate() {
                for k in 0..n {
                    v[o + k] = [rhs[2 * k][l], rhs[2 * k + 1][l]];
                }
            }
            if two {
                dense_stage(batch, points, (frames, blocks), v, local, rhs);
            }
            // −ΔtHW₁ = B(W₁ − U)/γ, −ΔtHW₂ = B(W₂ − W₁)/γ, so
            // −ΔtHV = B[(W₁ − U) + (V − W₁)/γ] (B(V − U) for one stage).
            diff.clear();
            diff.resize(2 * n, [0.0; LANES]);
            for (l, &o) in points.iter().enumerate() {
                for k in 0..n {
                    for c in 0..2 {
                        let w1 = v[o + k][c];
                        if want {
                            diff[2 * k + c][l] = w1 - u[o + k][c];
                        }
                        if two {
                            v[o + k][c] = g * w1 + (1.0 - g) * rhs[2 * k + c][l];
                            if want {
                                diff[2 * k + c][l] += (v[o + k][c] - w1) / g;
                            }
                        }
                    }
                }
            }
            if want {
                let d = &diff[..];
                let x = |l: usize, k: usize| [d[2 * k][l], d[2 * k + 1][l]];
                b_in_frames(points, n, (frames, blocks), x, local, rhs);
                for (l, &o) in points.iter().enumerate() {
                    for k in 0..n {
                        let y = [rhs[2 * k][l], rhs[2 * k + 1][l]];
                        increment[o + k] = out_of_frame(y, frames[o + k]);
                    }
                }
            }
        }
    }

    /// The rings' areas over the step, after [`ImplicitWork::solve`] and
    /// [`ImplicitWork::link_correction`], from the fluid's point velocities
    /// `u` (`U`) and the rings at `Xⁿ` (`first` the flat index of the
    /// first ring point).
    ///
    /// **The correction carries no flux.** `V = U + C`, `C = −M̃ΔtHV` the
    /// fluid's response to the force increment as `M̃` models it. The
    /// fluid is incompressible: its response to any force passes through a
    /// ring only by the kernel's leak, and `U` already carries that leak
    /// for the forces at `Xⁿ`. `M̃` lets more through: it is taken in the
    /// frames about the centroid, which stop being the ring's normals once
    /// it deforms (an ellipse of axis ratio 1.5 at Δt = 2e-5 s:
    /// `ΔtΦ(C)/A = −2.6e-3` in the first step, against `ΔtΦ(U)/A = 4e-5`).
    /// So `C`'s flux `Φ(C) = Σₖ ∂A/∂Xₖ·Cₖ` is removed along the area
    /// gradient `g = ∂A/∂X`:
    ///
    /// ```text
    /// V ← V − (Φ(C) / |g|²) g,     so that   Φ(V) = Φ(U).
    /// ```
    ///
    /// Rigid motions (the links' part) carry no flux and are kept.
    ///
    /// **The target area.** Moving the points by `ΔtV` changes the area by
    /// exactly `ΔtΦ(V) + Δt²A(V)` (the area is quadratic in the points);
    /// the second term is the straight-line step's, not the flow's, and
    /// sums to first order in Δt over a relaxation. Each ring's area after
    /// the step is to be `Aⁿ + ΔtΦ(V)` ([`ImplicitWork::keep_ring_areas`]).
    pub fn ring_areas<'r>(
        &mut self,
        dt: f64,
        u: &[[f64; 2]],
        rings: impl Iterator<Item = &'r Ring>,
        first: usize,
    ) {
        self.area_target.clear();
        let mut o = first;
        for ring in rings {
            let x = &ring.points;
            let n = x.len();
            let v = &mut self.v[o..o + n];
            self.area_grad.clear();
            self.area_grad
                .extend((0..n).map(|k| super::structure::area_gradient(x, k)));
            let g = &self.area_grad;
            let dot = |a: &[f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
            let (mut flux, mut gg) = (0.0, 0.0);
            for k in 0..n {
                flux += dot(&g[k], [v[k][0] - u[o + k][0], v[k][1] - u[o + k][1]]);
                gg += dot(&g[k], g[k]);
            }
            if gg > 0.0 {
                let a = flux / gg;
                for (q, gk) in v.iter_mut().zip(g) {
                    q[0] -= a * gk[0];
                    q[1] -= a * gk[1];
                }
            }
            // Φ(V) (`structure::area_rate`), with the gradient at hand.
            let rate: f64 = g.iter().zip(v.iter()).map(|(gk, q)| dot(gk, *q)).sum();
            self.area_target
                .push(super::structure::polygon_area(x) + dt * rate);
            o += n;
        }
    }

    /// After the points have moved to `Y = Xⁿ + ΔtV`: each ring onto the
    /// area [`ImplicitWork::ring_areas`] set, along its area gradient at
    /// `Y` — the projection method for an invariant (Hairer, Lubich &
    /// Wanner, *Geometric Numerical Integration*, §IV.4), here for the
    /// area the flow itself allows:
    ///
    /// ```text
    /// Xⁿ⁺¹ = Y + β g(Y),   A(Y) + β|g|² + β²A(g) = Aⁿ + ΔtΦ(V),
    /// ```
    ///
    /// the root of smaller size (`β = O(Δt²)`). The points move by
    /// `O(Δt²|V|²/R)`; the area changes only by the flux of `V`.
    pub fn keep_ring_areas<'r>(&mut self, rings: impl Iterator<Item = &'r mut Ring>) {
        for (ring, &target) in rings.zip(&self.area_target) {
            let y = &mut ring.points;
            let n = y.len();
            if n < 3 {
                continue;
            }
            self.area_grad.clear();
            self.area_grad
                .extend((0..n).map(|k| super::structure::area_gradient(y, k)));
            let g = &self.area_grad;
            let r = super::structure::polygon_area(y) - target;
            let gg: f64 = g.iter().map(|q| q[0] * q[0] + q[1] * q[1]).sum();
            if gg <= 0.0 {
                continue;
            }
            let ag = super::structure::polygon_area(g);
            let disc = gg * gg - 4.0 * ag * r;
            let beta = if disc >= 0.0 {
                -2.0 * r / (gg + disc.sqrt())
            } else {
                -r / gg
            };
            for (p, q) in y.iter_mut().zip(g) {
                p[0] += beta * q[0];
                p[1] += beta * q[1];
            }
        }
    }

    /// The links' implicit part, in the cells' rigid motions: with `V⁰`
    /// the solved velocities (`self.v`), adds `R δ` to every ring's points,
    /// where the rigid velocities `δ = (W, Ω)` of all cells solve
    ///
    /// ```text
    /// (M_R⁻¹ + γΔt Rᵀ K_L R) δ = −γΔt Rᵀ K_L V⁰
    /// ```
    ///
    /// (`γ = 1` for backward Euler; Rosenbrock's second pass solves the same
    /// from `W₁ = V⁰ + Rδ₁` and adds `(1 − γ)Rδ₂`), `K_L` the links' Hessian
    /// (`k (eₐ − e_b)(eₐ − e_b)ᵀ` per link, zero
    /// rest length; a wall end holds still). A cell held by many links is
    /// stiffer than one link by as many times, and a clump of cells linked
    /// to each other moves in these rigid modes, which the fluid moves
    /// easily; the links' force on the rings' shapes stays explicit (the
    /// shapes are barely mobile). The matrix is assembled once a step in
    /// 3×3 blocks, a diagonal one per cell and an off-diagonal one per
    /// linked pair of cells (`−γΔtk Σ gₐᵀg_b` over the pair's links,
    /// `g = [I | r^⊥]` the rigid map at a link end's lever), and solved by
    /// conjugate gradients with the diagonal blocks as preconditioner, to
    /// 1e-10 of the right-hand side. `rings` are the cells' rings in order,
    /// `first` the flat index of the first ring point.
    pub fn link_correction<'r>(
        &mut self,
        dt: f64,
        k: f64,
        rings: impl Iterator<Item = &'r Ring> + Clone,
        first: usize,
    ) {
        self.rigid_work.iterations = 0;
        let Some(rigid) = self.rigid else { return };
        if self.link_ends.is_empty() || k <= 0.0 {
            return;
        }
        let w = &mut self.rigid_work;
        w.centroid.clear();
        w.centroid.extend(rings.clone().map(|r| r.centroid()));
        w.lens.clear();
        w.lens.extend(rings.clone().map(|r| r.len()));
        w.positions.clear();
        w.positions
            .extend(rings.flat_map(|r| r.points.iter().copied()));
        let nc = w.centroid.len();
        let g = self.scheme.gamma(MODE_MARGIN);
        let dk = g * dt * k;
        // The link ends' levers, and the matrix's blocks.
        let lever = |flat: usize, c: usize| {
            let p = w.positions[flat - first];
            [p[0] - w.centroid[c][0], p[1] - w.centroid[c][1]]
        };
        w.diag9.clear();
        w.diag9.resize(nc, rigid.inv);
        w.ends.clear();
        w.off.clear();
        for &(ca, a, cb, b) in &self.link_ends {
            let ra = lever(a, ca);
            add_block(&mut w.diag9[ca], ra, dk);
            let end_b = cb.map(|cb| {
                let rb = lever(b, cb);
                add_block(&mut w.diag9[cb], rb, dk);
                // The block of row min(ca, cb), column max(ca, cb).
                let ((i, ri), (j, rj)) = if ca <= cb {
                    ((ca, ra), (cb, rb))
                } else {
                    ((cb, rb), (ca, ra))
                };
                w.off.push((i, j, cross_block(ri, rj, -dk)));
                (cb, rb)
            });
            w.ends.push(LinkEnd {
                a,
                ca,
                ra,
                b,
                end_b,
            });
        }
        w.off.sort_unstable_by_key(|e| (e.0, e.1));
        w.off.dedup_by(|later, kept| {
            let same = later.0 == kept.0 && later.1 == kept.1;
            if same {
                for (x, y) in kept.2.iter_mut().zip(&later.2) {
                    *x += y;
                }
            }
            same
        });
        soa_blocks(w.diag9.iter().copied(), &mut w.diag);
        soa_blocks(w.diag9.iter().map(inverse3), &mut w.pre);
        // q = A p from the blocks.
        let apply = |diag: &Soa9, off: &[(usize, usize, [f64; 9])], p: &Soa3, q: &mut Soa3| {
            soa_mul(diag, p, q);
            for &(i, j, m) in off {
                let (pi, pj) = (soa_get(p, i), soa_get(p, j));
                for r in 0..3 {
                    q[r][i] += m[3 * r] * pj[0] + m[3 * r + 1] * pj[1] + m[3 * r + 2] * pj[2];
                    q[r][j] += m[r] * pi[0] + m[3 + r] * pi[1] + m[6 + r] * pi[2];
                }
            }
        };
        // One pass for backward Euler; two for Rosenbrock, the second from
        // W₁ = V⁰ + Rδ₁, adding (1 − γ)Rδ₂.
        w.iterations = 0;
        for pass in 0..self.scheme.stages() {
            let v0 = &self.v;
            for b in [&mut w.x, &mut w.r, &mut w.z, &mut w.p, &mut w.q] {
                soa_zero(b, nc);
            }
            // Right-hand side −γΔt Rᵀ K_L V.
            for e in &w.ends {
                let vb = v0[e.b];
                let d0 = [v0[e.a][0] - vb[0], v0[e.a][1] - vb[1]];
                let f = [-dk * d0[0], -dk * d0[1]];
                soa_add_wrench(&mut w.r, e.ca, e.ra, f, 1.0);
                if let Some((cb, rb)) = e.end_b {
                    soa_add_wrench(&mut w.r, cb, rb, f, -1.0);
                }
            }
            let b2 = soa_dot(&w.r, &w.r);
            if b2 == 0.0 {
                break;
            }
            soa_mul(&w.pre, &w.r, &mut w.z);
            for (p, z) in w.p.iter_mut().zip(&w.z) {
                p.copy_from_slice(z);
            }
            let mut rz = soa_dot(&w.r, &w.z);
            for _ in 0..RIGID_MAX_ITERATIONS {
                apply(&w.diag, &w.off, &w.p, &mut w.q);
                let alpha = rz / soa_dot(&w.p, &w.q);
                for c in 0..3 {
                    let (x, r) = (&mut w.x[c][..nc], &mut w.r[c][..nc]);
                    let (p, q) = (&w.p[c][..nc], &w.q[c][..nc]);
                    for i in 0..nc {
                        x[i] += alpha * p[i];
                        r[i] -= alpha * q[i];
                    }
                }
                w.iterations += 1;
                if soa_dot(&w.r, &w.r) <= 1e-20 * b2 {
                    break;
                }
                soa_mul(&w.pre, &w.r, &mut w.z);
                let rz_new = soa_dot(&w.r, &w.z);
                let beta = rz_new / rz;
                rz = rz_new;
                for (p, z) in w.p.iter_mut().zip(&w.z) {
                    for (p, z) in p.iter_mut().zip(z) {
                        *p = z + beta * *p;
                    }
                }
            }
            // V += sRδ on every ring point (s = 1, then 1 − γ).
            let scale = if pass == 0 { 1.0 } else { 1.0 - g };
            let mut o = first;
            for (c, &n) in w.lens.iter().enumerate() {
                let x = soa_get(&w.x, c);
                for k in o..o + n {
                    let r = [
                        w.positions[k - first][0] - w.centroid[c][0],
                        w.positions[k - first][1] - w.centroid[c][1],
                    ];
                    let dv = rigid_velocity(&x, r);
                    self.v[k][0] += scale * dv[0];
                    self.v[k][1] += scale * dv[1];
                }
                o += n;
            }
        }
    }

    /// CG iterations of the last links' rigid solve (both stages' with
    /// Rosenbrock).
    pub fn rigid_iterations(&self) -> usize {
        self.rigid_work.iterations
    }

    /// Starts structure `self.ranges.len()`: `n` points from flat index `o`,
    /// `ζₖ` on both diagonal entries. `ring`: the ring drag's calibration,
    /// for a ring; `None` for a wall (`ζₖ = ρ/(Δt Dₖ)`, `scale = ρ/Δt`);
    /// `gamma` its scheme's `γ` ([`ImplicitScheme::gamma`]).
    #[allow(clippy::too_many_arguments)]
    fn start(
        &mut self,
        n: usize,
        reach: usize,
        closed: bool,
        scale: f64,
        ring: Option<RingMobility>,
        o: usize,
        gamma: f64,
    ) {
        let s = self.chains;
        if self.mats.len() <= s {
            self.mats.push(ChainMatrix::default());
        }
        self.chains += 1;
        let border = if closed { (2 * reach).min(2 * n) } else { 0 };
        let m = &mut self.mats[s];
        m.reset(2 * n, 2 * reach + 1, border);
        for k in 0..n {
            let d = self.gram[o + k].max(f64::MIN_POSITIVE);
            let zeta = match ring {
                None => scale / d,
                Some(r) => 1.0 / (MODE_MARGIN * r.shape * (d / r.gram).max(1.0)),
            };
            m.add(2 * k, 2 * k, zeta);
            m.add(2 * k + 1, 2 * k + 1, zeta);
            self.zeta.push(zeta);
        }
        self.ranges.push((o, n, Kind::Chain, gamma));
    }

    fn finish(&mut self, o: usize) -> Result<(), Singular> {
        let s = self.chains - 1;
        self.mats[s]
            .factor()
            .map_err(|NotPositive(_)| Singular { first_point: o })
    }

    fn current(&mut self) -> &mut ChainMatrix {
        let s = self.chains - 1;
        &mut self.mats[s]
    }

    /// A wall: tethers `K I`, and each segment's spring between its two
    /// points (the closing one across the seam).
    fn assemble_wall(&mut self, wall: &Wall, dt: f64) {
        let n = wall.len();
        let matrix = self.current();
        for k in 0..n {
            matrix.add(2 * k, 2 * k, dt * wall.tether);
            matrix.add(2 * k + 1, 2 * k + 1, dt * wall.tether);
        }
        for (m, &l0) in wall.rest_length.iter().enumerate() {
            let b = Wall::segment_of(&wall.points, wall.closing, m);
            let mp = if m + 1 == n { 0 } else { m + 1 };
            add_spring(
                matrix,
                (m, mp),
                ([1.0, 0.0], [1.0, 0.0]),
                b,
                l0,
                dt * wall.stretch,
            );
        }
    }
}

/// A symmetric matrix being assembled: `add(i, j, v)` adds `v` at
/// `(i, j)` and `(j, i)` (once on the diagonal).
trait Symmetric {
    fn add(&mut self, i: usize, j: usize, v: f64);
}

impl Symmetric for ChainMatrix {
    fn add(&mut self, i: usize, j: usize, v: f64) {
        ChainMatrix::add(self, i, j, v);
    }
}

impl Symmetric for Lane<'_> {
    fn add(&mut self, i: usize, j: usize, v: f64) {
        Lane::add(self, i, j, v);
    }
}

/// `Δt H` of a ring: each segment's spring, and the Gauss–Newton part of
/// each vertex's bending, `S_b ∇c ∇cᵀ` over its three points; with
/// `frames`, `Δt RᵀHR` in the points' frames (`R` block-diagonal, point
/// `k`'s block `[[c, −s], [s, c]]` of `frames[k] = (c, s)`).
fn ring_hessian(matrix: &mut impl Symmetric, ring: &Ring, dt: f64, frames: Option<&[[f64; 2]]>) {
    let p = &ring.points;
    let n = p.len();
    let sb = dt * ring.k.bend;
    let frame = |k: usize| frames.map_or([1.0, 0.0], |f| f[k]);
    for m in 0..n {
        let mp = if m + 1 == n { 0 } else { m + 1 };
        let mm = if m == 0 { n - 1 } else { m - 1 };
        let b = [p[mp][0] - p[m][0], p[mp][1] - p[m][1]];
        let ends = (frame(m), frame(mp));
        add_spring(
            matrix,
            (m, mp),
            ends,
            b,
            ring.rest_length[m],
            dt * ring.k.stretch,
        );
        if sb > 0.0 {
            let a = [p[m][0] - p[mm][0], p[m][1] - p[mm][1]];
            // ∇c of c = a × b at vertex m (as Ring::elastic_forces), each
            // point's part turned by Rᵀ.
            let turn = |k: usize, g: [f64; 2]| {
                let f = frame(k);
                [f[0] * g[0] + f[1] * g[1], -f[1] * g[0] + f[0] * g[1]]
            };
            let (gm, g0, gp) = (
                turn(mm, [-b[1], b[0]]),
                turn(m, [a[1] + b[1], -(a[0] + b[0])]),
                turn(mp, [-a[1], a[0]]),
            );
            let g = [
                (2 * mm, gm[0]),
                (2 * mm + 1, gm[1]),
                (2 * m, g0[0]),
                (2 * m + 1, g0[1]),
                (2 * mp, gp[0]),
                (2 * mp + 1, gp[1]),
            ];
            for (x, &(i, gi)) in g.iter().enumerate() {
                for &(j, gj) in &g[..=x] {
                    matrix.add(i, j, sb * gi * gj);
                }
            }
        }
    }
}

/// One stage of a structure solved by its banded matrix `m` (factored
/// `ζ + γΔtH`): `rhs ← m⁻¹ ζx`, interleaved (x and y of each point).
fn drag_solve(m: &mut ChainMatrix, zeta: &[f64], x: &[[f64; 2]], rhs: &mut Vec<f64>) {
    rhs.clear();
    for (z, q) in zeta.iter().zip(x) {
        rhs.push(z * q[0]);
        rhs.push(z * q[1]);
    }
    m.solve(rhs);
}

/// The circulant `blocks` (`B(j − k)`, 2×2 row-major, `N` of them) as a
/// dense row-major `2N × 2N` matrix, into `out`.
fn dense_inverse_mobility(blocks: &[[f64; 4]], out: &mut Vec<f64>) {
    let n = blocks.len();
    out.clear();
    out.resize(4 * n * n, 0.0);
    for (j, rows) in out.chunks_exact_mut(4 * n).enumerate() {
        let (r0, r1) = rows.split_at_mut(2 * n);
        // B(j − k) for k = 0, 1, …
        let bs = blocks[..=j]
            .iter()
            .rev()
            .chain(blocks[j + 1..].iter().rev());
        for ((b, e0), e1) in bs.zip(r0.chunks_exact_mut(2)).zip(r1.chunks_exact_mut(2)) {
            e0.copy_from_slice(&b[..2]);
            e1.copy_from_slice(&b[2..]);
        }
    }
}

/// One stage of a batch of rings solved by their dense matrices (factored
/// `B + γΔtRᵀHR` in the points' frames, `B` the modes' inverse mobility):
/// for each lane's ring (first point `points[l]`), `rhs ← R A⁻¹ B Rᵀx`,
/// lane by lane, interleaved (`rhs[2k + c][l]`); `local` is scratch.
fn dense_stage(
    batch: &DenseBatch,
    points: &[usize],
    (frames, blocks): (&[[f64; 2]], &[[f64; 4]]),
    x: &[[f64; 2]],
    local: &mut Vec<[f64; LANES]>,
    rhs: &mut Vec<[f64; LANES]>,
) {
    let n = batch.n() / 2;
    b_in_frames(
        points,
        n,
        (frames, blocks),
        |l, k| x[points[l] + k],
        local,
        rhs,
    );
    batch.solve(rhs);
    for (l, &o) in points.iter().enumerate() {
        for (k, f) in frames[o..o + n].iter().enumerate() {
            let y = out_of_frame([rhs[2 * k][l], rhs[2 * k + 1][l]], *f);
            rhs[2 * k][l] = y[0];
            rhs[2 * k + 1][l] = y[1];
        }
    }
}

/// `out ← B Rᵀx` for each lane's ring of `n` points (first point
/// `points[l]`), lane by lane, interleaved (`out[2k + c][l]`): `x(l, k)` is
/// lane `l`'s vector at point `k` (along x and y), `R` its points' `frames`,
/// `B` the circulant `blocks` (`B(j − k)`); lanes past `points` get zero.
/// Each lane gets the operations of one ring's product in the same order.
fn b_in_frames(
    points: &[usize],
    n: usize,
    (frames, blocks): (&[[f64; 2]], &[[f64; 4]]),
    x: impl Fn(usize, usize) -> [f64; 2],
    local: &mut Vec<[f64; LANES]>,
    out: &mut Vec<[f64; LANES]>,
) {
    local.clear();
    local.resize(2 * n, [0.0; LANES]);
    for (l, &o) in points.iter().enumerate() {
        for k in 0..n {
            let q = into_frame(x(l, k), frames[o + k]);
            local[2 * k][l] = q[0];
            local[2 * k + 1][l] = q[1];
        }
    }
    out.clear();
    out.resize(2 * n, [0.0; LANES]);
    for j in 0..n {
        let mut z = [[0.0; LANES]; 2];
        // B(j − k) for k = 0, 1, …: blocks j, j − 1, …, 0, n − 1, …, j + 1.
        let bs = blocks[..=j]
            .iter()
            .rev()
            .chain(blocks[j + 1..n].iter().rev());
        for (b, y) in bs.zip(local.chunks_exact(2)) {
            for l in 0..LANES {
                z[0][l] += b[0] * y[0][l] + b[1] * y[1][l];
                z[1][l] += b[2] * y[0][l] + b[3] * y[1][l];
            }
        }
        out[2 * j] = z[0];
        out[2 * j + 1] = z[1];
    }
}

/// `Rᵀq`, `R = [[c, −s], [s, c]]` of the frame `f = (c, s)`.
fn into_frame(q: [f64; 2], f: [f64; 2]) -> [f64; 2] {
    [q[0] * f[0] + q[1] * f[1], -q[0] * f[1] + q[1] * f[0]]
}

/// `Rq`.
fn out_of_frame(q: [f64; 2], f: [f64; 2]) -> [f64; 2] {
    [q[0] * f[0] - q[1] * f[1], q[0] * f[1] + q[1] * f[0]]
}

/// Adds `k [ttᵀ + max(0, 1 − L₀/ℓ)(I − ttᵀ)]` (the spring's Hessian,
/// its transverse part dropped when compressed) between points `a` and `b`
/// (`+K` on the two diagonal blocks, `−K` off them) for the segment
/// `d = X_b − X_a` of rest length `l0`.
fn add_spring(
    m: &mut impl Symmetric,
    (a, b): (usize, usize),
    (fa, fb): ([f64; 2], [f64; 2]),
    d: [f64; 2],
    l0: f64,
    k: f64,
) {
    if k <= 0.0 {
        return;
    }
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let (t, q) = if len > 0.0 {
        ([d[0] / len, d[1] / len], (1.0 - l0 / len).max(0.0))
    } else {
        ([1.0, 0.0], 1.0)
    };
    let kk = [
        [
            k * (t[0] * t[0] + q * (1.0 - t[0] * t[0])),
            k * (1.0 - q) * t[0] * t[1],
        ],
        [
            k * (1.0 - q) * t[0] * t[1],
            k * (t[1] * t[1] + q * (1.0 - t[1] * t[1])),
        ],
    ];
    let (kaa, kbb, kba) = (
        turn_block(fa, &kk, fa),
        turn_block(fb, &kk, fb),
        turn_block(fb, &kk, fa),
    );
    for r in 0..2 {
        for c in 0..2 {
            // add() mirrors (i, j) to (j, i): give each symmetric pair once.
            if c <= r {
                m.add(2 * a + r, 2 * a + c, kaa[r][c]);
                m.add(2 * b + r, 2 * b + c, kbb[r][c]);
            }
            m.add(2 * b + r, 2 * a + c, -kba[r][c]);
        }
    }
}

/// `R_lᵀ K R_r` of the frames `fl = (c, s)`, `fr` (`R = [[c, −s], [s, c]]`).
fn turn_block(fl: [f64; 2], k: &[[f64; 2]; 2], fr: [f64; 2]) -> [[f64; 2]; 2] {
    // K R_r
    let kr = [
        [
            k[0][0] * fr[0] + k[0][1] * fr[1],
            -k[0][0] * fr[1] + k[0][1] * fr[0],
        ],
        [
            k[1][0] * fr[0] + k[1][1] * fr[1],
            -k[1][0] * fr[1] + k[1][1] * fr[0],
        ],
    ];
    // R_lᵀ (K R_r), R_lᵀ = [[c, s], [−s, c]]
    [
        [
            fl[0] * kr[0][0] + fl[1] * kr[1][0],
            fl[0] * kr[0][1] + fl[1] * kr[1][1],
        ],
        [
            -fl[1] * kr[0][0] + fl[0] * kr[1][0],
            -fl[1] * kr[0][1] + fl[0] * kr[1][1],
        ],
    ]
}
