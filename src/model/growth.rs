//! Biofilm growth (the paper's "future work", §5): cells that grow on the
//! substrate they eat, divide, secrete EPS and detach, over biological time.
//!
//! **Growth.** Each cell carries a biomass `B`, stated as the area (cm²) it
//! fills at the cells' density, so that the ring's target area *is* `B`.
//! It grows at the Monod rate of the substrate at its centroid and eats
//! what it grows on (Monod 1949; as NUFEB and iDynoMiCS):
//!
//! ```text
//! μ = μ_max c / (K_s + c),   B(t + Δt_bio) = B(t) e^{μ Δt_bio},   consumed = ΔB / Y
//! ```
//!
//! `c` is dimensionless (1 = the saturated wall's value), the substrate is
//! counted as `c·area` (cm², as [`crate::model::substrate`] does), so the
//! yield `Y` is cm² of cells per cm² of saturated substrate.
//!
//! **Area.** An incompressible flow cannot let a closed IB ring grow, so the
//! cell is a fluid source (Rejniak 2007's IBCell; Chaste's immersed-boundary
//! cells): `s(x) = Σᵢ Qᵢ δ_h(x − X̄ᵢ) − q(x)` (1/s). The sink `q` takes,
//! on each grid row, that row's share of the sources back out of the
//! channel's fluid nodes of the row that no cell's footprint covers: the net
//! source is zero to round-off, no cell is drained by it, and the row
//! averages of `s` vanish, so the sources' flow has no net component
//! through the walls (the displaced fluid leaves along the channel, as out
//! of its periodic ends). The projection solves `D₀·u = s`
//! ([`crate::numerics::source`]). The strength follows the area the ring
//! still lacks, `Qᵢ = (Bᵢ + Eᵢ − Aᵢ) / (f τ)` with `τ` a fifth of the
//! relaxation and `f` ([`SOURCE_SHARE`]) the share of a kernel-spread source
//! a ring of the paper's size holds, so the ring's enclosed area `Aᵢ`
//! follows its biomass and EPS;
//! biomass; a ring under its target has no other way to grow. Rest lengths
//! (and the bending reference) are those of the target shape: the regular
//! polygon of area `B`, or for rods a stadium of the birth width and area
//! `B` along the cell's long axis; the point constants follow the ring's
//! spacing, so a grown cell has the same continuum moduli.
//!
//! **Division** at `B ≥ ratio × B_birth`: two rings of the parent's point
//! count, each with half the biomass, EPS and enclosed area, side by side
//! across a plane through the centroid, joined by a cell–cell link; the
//! parent's links pass to the daughter on their side.
//!
//! **EPS** (switchable): attached cells secrete EPS at `Y_eps·ΔB`, a
//! capsule of area `E` around the cell. It changes the flow by taking room
//! in it: the ring is grown to enclose `B + E`, so the biofilm thickens by
//! its matrix as real ones do (EPS is most of a biofilm's volume; NUFEB
//! gives EPS particles their own volume for the same reason). It binds: the
//! cell's links form and hold farther out by the capsule's thickness
//! `√((B+E)/π) − √(B/π)`. Division goes by the biomass alone; the daughters
//! share the EPS.
//!
//! **Detachment.** Links break by the existing rules; at each biological
//! step a cell no longer tied to any wall through links is counted as
//! detached biomass and removed (in the channel's flow it leaves within
//! 0.1 s, far below Δt_bio).

pub use crate::model::cell::Biomass;
use crate::model::cell::Cell;
use crate::model::links::{self, Link, Target};
use crate::model::structure::{self, Ring, RingConstants};
use crate::numerics::grid::Grid;
use rand::Rng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// The share of a source spread with the grid kernel at a ring's centroid
/// that falls inside a ring of about the kernel's half width (R ≈ 0.8h,
/// the paper's cells): the gain of the area feedback. Measured, not
/// derived: the ring's area rate per unit source is 0.3–0.5 there. A value
/// below the true share makes the feedback faster and its gain per source
/// update larger; the scenario keeps that gain below 2 (stable) for a share
/// up to 1 by refusing source updates rarer than a tenth of the relaxation.
pub const SOURCE_SHARE: f64 = 0.3;

/// Where the division plane lies (scenario key `growth.division_plane`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DivisionPlane {
    /// Across the cell's long axis (as rods divide): the daughters lie
    /// along it.
    #[default]
    AcrossLongAxis,
    /// A uniformly random direction (the run's division stream).
    Random,
    /// Perpendicular to the nearest wall: the daughters lie side by side
    /// along the wall (a spreading monolayer).
    PerpendicularToWall,
}

/// The target shape of a growing cell (scenario key `growth.shape`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum GrowthShape {
    /// A circle of area `B`.
    #[default]
    Isotropic,
    /// A stadium of the birth diameter's width and area `B` along the
    /// cell's long axis: the cell elongates.
    Rod,
}

/// EPS parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpsParams {
    /// EPS area secreted per area of biomass grown (attached cells only).
    pub yield_fraction: f64,
}

/// Growth parameters and the biological clock (CGS, steps).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GrowthParams {
    /// μ_max (1/s).
    pub mu_max: f64,
    /// K_s (units of c).
    pub half_saturation: f64,
    /// Y: cm² of cells per cm² of saturated substrate consumed.
    pub yield_coefficient: f64,
    /// A cell divides at this multiple of the birth biomass (the mean).
    pub division_ratio: f64,
    /// Each cell's own threshold is drawn uniformly within ± this fraction
    /// of the mean (0: every cell at the mean), so that a colony born
    /// together does not divide in lockstep.
    pub division_spread: f64,
    /// Birth biomass (cm²): the newborn ring's reference polygon area.
    pub birth_biomass: f64,
    /// Width of rod-shaped cells (cm): the birth diameter.
    pub rod_width: f64,
    /// The newborn ring's point spacing Δs₀ (cm) and point constants: a
    /// grown ring keeps the cells' continuum moduli, `S_t = k_s/Δs`,
    /// `S_b = κ_b/Δs⁵` at its own spacing.
    pub birth_spacing: f64,
    /// See [`GrowthParams::birth_spacing`].
    pub birth_constants: RingConstants,
    /// Division plane.
    pub plane: DivisionPlane,
    /// Target shape.
    pub shape: GrowthShape,
    /// `c` at every cell instead of the substrate field (`None`: the field).
    pub fixed_concentration: Option<f64>,
    /// EPS, if on.
    pub eps: Option<EpsParams>,
    /// Biological time per biological step Δt_bio (s).
    pub dt_bio: f64,
    /// IB steps of relaxation after each biological step.
    pub relax_steps: u64,
    /// Physical time the substrate is relaxed after each biological step (s).
    pub substrate_relax: f64,
    /// Steps between updates of the cells' sources (a divisor of
    /// `relax_steps`).
    pub source_every: u64,
    /// Cells no longer tied to a wall are counted detached and removed.
    pub detach: bool,
    /// Link sites on a ring (cm), as [`crate::model::links::LinkParams::ring_site`]:
    /// the daughters' inherited links keep them apart as a link update would.
    pub ring_site: f64,
}

impl GrowthParams {
    /// The division threshold of cell `id` (cm²): the mean
    /// `ratio × B_birth` times `1 + spread·(2U − 1)`, `U` the first draw of
    /// the cell's own division stream, so it depends on the seed and the
    /// cell alone.
    pub fn threshold(&self, seed: u64, id: u64) -> f64 {
        let mean = self.division_ratio * self.birth_biomass;
        if self.division_spread == 0.0 {
            return mean;
        }
        let mut rng = crate::model::microbe::stream(
            seed,
            crate::model::microbe::Purpose::DivisionThreshold,
            id,
        );
        mean * (1.0 + self.division_spread * (2.0 * rng.gen::<f64>() - 1.0))
    }

    /// The Monod rate μ(c) (1/s).
    pub fn rate(&self, c: f64) -> f64 {
        if c <= 0.0 {
            return 0.0;
        }
        self.mu_max * c / (self.half_saturation + c)
    }

    /// Time constant of the area feedback (s): a fifth of the relaxation.
    pub fn area_response(&self, dt: f64) -> f64 {
        0.2 * self.relax_steps as f64 * dt
    }
}

/// Polygon area of the regular `n`-gon of circumradius `r` (cm²).
pub fn polygon_area(r: f64, n: usize) -> f64 {
    0.5 * n as f64 * r * r * (std::f64::consts::TAU / n as f64).sin()
}

/// Circumradius of the regular `n`-gon of area `a` (cm).
pub fn polygon_radius(a: f64, n: usize) -> f64 {
    (2.0 * a / (n as f64 * (std::f64::consts::TAU / n as f64).sin())).sqrt()
}

/// The cell's long axis (rad): the principal direction of the points'
/// second moment about the centroid.
pub fn long_axis(ring: &Ring) -> f64 {
    let c = ring.centroid();
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in &ring.points {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
    }
    0.5 * (2.0 * sxy).atan2(sxx - syy)
}

/// The point of the stadium of width `w` and area `a` (axis along +x,
/// centred at the origin) in direction `theta` from its centre; a circle
/// where `a` is at most the disc of diameter `w`.
fn stadium_point(a: f64, w: f64, theta: f64) -> [f64; 2] {
    let r = 0.5 * w;
    let disc = std::f64::consts::PI * r * r;
    let (s, c) = theta.sin_cos();
    if a <= disc {
        let rr = (a / std::f64::consts::PI).sqrt();
        return [rr * c, rr * s];
    }
    let half = 0.5 * (a - disc) / w; // half the straight length
                                     // ray t(c, s) meets the flat side y = ±r or a cap about (±half, 0)
    if s.abs() > 1e-12 {
        let t = r / s.abs();
        if (t * c).abs() <= half {
            return [t * c, t * s];
        }
    }
    let cx = half * c.signum();
    // |t(c, s) − (cx, 0)| = r, the far root
    let b = cx * c;
    let t = b + (b * b - cx * cx + r * r).max(0.0).sqrt();
    [t * c, t * s]
}

/// The target (reference) shape of a cell of target area `b` (its biomass
/// and EPS): its rest lengths
/// and bending reference are set from it, about the ring's centroid and
/// along its long axis, each point at its current direction from the
/// centroid (so that the points keep their order and spacing).
pub fn set_target_shape(ring: &mut Ring, b: f64, rest_ratio: f64, p: &GrowthParams) {
    let n = ring.len();
    let reference: Vec<[f64; 2]> = match p.shape {
        GrowthShape::Isotropic => {
            let r = polygon_radius(b, n);
            let c = ring.centroid();
            let phase = (ring.points[0][1] - c[1]).atan2(ring.points[0][0] - c[0]);
            structure::circle_points([0.0, 0.0], r, n, phase)
        }
        GrowthShape::Rod => {
            let c = ring.centroid();
            let axis = long_axis(ring);
            let (sa, ca) = axis.sin_cos();
            let mut pts: Vec<[f64; 2]> = ring
                .points
                .iter()
                .map(|q| {
                    let th = (q[1] - c[1]).atan2(q[0] - c[0]) - axis;
                    let s = stadium_point(b, p.rod_width, th);
                    [ca * s[0] - sa * s[1], sa * s[0] + ca * s[1]]
                })
                .collect();
            // the polygon through these points has a little less than the
            // stadium's area: scale it to area b exactly
            let a = structure::shoelace_area(&pts);
            if a > 0.0 {
                let k = (b / a).sqrt();
                for q in &mut pts {
                    q[0] *= k;
                    q[1] *= k;
                }
            }
            pts
        }
    };
    // the same continuum moduli at the target's mean spacing: the point
    // constants of a ring of `n` points scale as 1/Δs and 1/Δs⁵, so a grown
    // ring does not stiffen (and the explicit step keeps its stability)
    let perimeter: f64 = (0..n)
        .map(|m| {
            let (a, q) = (reference[m], reference[(m + 1) % n]);
            (q[0] - a[0]).hypot(q[1] - a[1])
        })
        .sum();
    let ratio = p.birth_spacing / (perimeter / n as f64);
    let k0 = p.birth_constants;
    let k = RingConstants {
        stretch: k0.stretch * ratio,
        bend: k0.bend * ratio.powi(5),
    };
    let fresh = Ring::new(&reference, ring.points.clone(), rest_ratio, k);
    ring.rest_length = fresh.rest_length;
    ring.rest_cross = fresh.rest_cross;
    ring.k = k;
}

/// The EPS shell's thickness (cm) of a cell of biomass `b` and EPS `e`.
pub use crate::model::cell::eps_reach;

/// The biological step's growth of every growing cell at the concentration
/// `conc[k]` at its centroid: biomass, EPS (of `attached[k]` cells), and
/// the consumption rate `rates[k]` (cm²/s of substrate) the substrate's
/// relaxation takes up. Returns the substrate consumed (cm²) and the
/// biomass grown (cm²) over Δt_bio.
pub fn grow(
    p: &GrowthParams,
    cells: &mut [Cell],
    conc: &[f64],
    attached: &[bool],
    rates: &mut Vec<f64>,
) -> (f64, f64) {
    rates.clear();
    let (mut consumed, mut grown) = (0.0, 0.0);
    for (k, cell) in cells.iter_mut().enumerate() {
        let g = &mut cell.growth;
        if !g.grows {
            rates.push(0.0);
            continue;
        }
        let mu = p.rate(conc[k]);
        let b0 = g.biomass;
        let b1 = b0 * (mu * p.dt_bio).exp();
        let db = b1 - b0;
        g.biomass = b1;
        grown += db;
        consumed += db / p.yield_coefficient;
        if let Some(eps) = &p.eps {
            if attached[k] {
                g.eps += eps.yield_fraction * db;
            }
        }
        // the rate of uptake at the new biomass, for the substrate's relaxation
        rates.push(mu * b1 / p.yield_coefficient);
    }
    (consumed, grown)
}

/// A division that happened: parent and daughter identities, centroid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Division {
    /// The parent (no longer in the box).
    pub parent: u64,
    /// The two daughters.
    pub daughters: [u64; 2],
    /// Where (cm): the parent's centroid.
    pub at: [f64; 2],
}

/// Divides every cell whose biomass has reached the threshold (see the
/// module text). Daughters get new identities from `next_id`, are appended
/// (identities stay sorted), inherit the parent's motility state with a
/// stream of their own (`stream(id)`) and its links on their side, and are
/// joined by a cell–cell link. `walls` orients the plane
/// [`DivisionPlane::PerpendicularToWall`]; `rng` draws random planes.
#[allow(clippy::too_many_arguments)]
pub fn divide(
    p: &GrowthParams,
    grid: &Grid,
    rest_ratio: f64,
    cells: &mut Vec<Cell>,
    walls: &[structure::Wall],
    links_: &mut Vec<Link>,
    next_id: &mut u64,
    rng: &mut Pcg64,
    stream: &dyn Fn(u64) -> Pcg64,
    seed: u64,
    out: &mut Vec<Division>,
) {
    let mut k = 0;
    while k < cells.len() {
        let g = &cells[k].growth;
        if !(g.grows && g.biomass >= g.threshold) {
            k += 1;
            continue;
        }
        let parent = cells.remove(k);
        let c = parent.ring.centroid();
        let n = parent.ring.len();
        // the direction joining the daughters
        let axis = match p.plane {
            DivisionPlane::AcrossLongAxis => long_axis(&parent.ring),
            DivisionPlane::Random => rng.gen::<f64>() * std::f64::consts::PI,
            DivisionPlane::PerpendicularToWall => {
                // along the nearest wall's segment
                let mut best = (f64::INFINITY, 0.0);
                for w in walls {
                    for (a, b) in w.anchor_segments() {
                        let d = structure::segment_point_distance(grid, a, b, c);
                        if d < best.0 {
                            best = (d, (b[1] - a[1]).atan2(b[0] - a[0]));
                        }
                    }
                }
                best.1
            }
        };
        let e = [axis.cos(), axis.sin()];
        let area = parent.ring.area();
        let half_area = 0.5 * area;
        let half_b = 0.5 * parent.growth.biomass;
        let half_target = 0.5 * parent.growth.target_area();
        let ids = [*next_id, *next_id + 1];
        *next_id += 2;
        let mut daughters = Vec::with_capacity(2);
        for (side, id) in [1.0f64, -1.0].into_iter().zip(ids) {
            let points = match p.shape {
                GrowthShape::Isotropic => {
                    let r = polygon_radius(half_area, n);
                    let d = 1.05 * r;
                    let cd = [c[0] + side * d * e[0], c[1] + side * d * e[1]];
                    structure::circle_points(cd, r, n, axis)
                }
                GrowthShape::Rod => {
                    // half the parent's length along its axis
                    let mut pts: Vec<[f64; 2]> = (0..n)
                        .map(|m| {
                            let th = std::f64::consts::TAU * m as f64 / n as f64;
                            stadium_point(half_area, p.rod_width, th)
                        })
                        .collect();
                    let a = structure::shoelace_area(&pts);
                    let kk = (half_area / a).sqrt();
                    let ext = pts.iter().map(|q| q[0].abs()).fold(0.0, f64::max) * kk;
                    let d = 1.05 * ext;
                    for q in &mut pts {
                        let (x, y) = (q[0] * kk, q[1] * kk);
                        *q = [
                            c[0] + side * d * e[0] + e[0] * x - e[1] * y,
                            c[1] + side * d * e[1] + e[1] * x + e[0] * y,
                        ];
                    }
                    pts
                }
            };
            let mut ring = Ring::new(&points, points.clone(), rest_ratio, parent.ring.k);
            let mut growth = parent.growth;
            growth.biomass = half_b;
            growth.eps = 0.5 * parent.growth.eps;
            growth.source = 0.0;
            growth.threshold = p.threshold(seed, id);
            set_target_shape(&mut ring, half_target, rest_ratio, p);
            let mut motility = parent.motility.clone();
            motility.rng = stream(id);
            daughters.push(Cell {
                id,
                ring,
                motility,
                n_links: 0,
                growth,
            });
        }
        // the parent's links go to the daughter on their side, at its
        // nearest free point: outside the sites of the links it already
        // took, or (if they cover the ring) the nearest without a link
        let sites = crate::model::links::blocked_neighbours(
            p.ring_site,
            std::f64::consts::TAU * 0.5 * p.rod_width / n as f64,
        ) as usize;
        let mut used: Vec<Vec<bool>> = vec![vec![false; n]; 2];
        let mut linked: Vec<Vec<bool>> = vec![vec![false; n]; 2];
        let pick = |x: [f64; 2], d: &Cell, used: &mut Vec<bool>, linked: &mut Vec<bool>| -> u32 {
            let nearest = |taken: &[bool]| {
                let mut best = (f64::INFINITY, 0usize);
                for (m, q) in d.ring.points.iter().enumerate() {
                    let v = grid.min_image(x, *q);
                    let dd = v[0] * v[0] + v[1] * v[1];
                    if !taken[m] && dd < best.0 {
                        best = (dd, m);
                    }
                }
                best
            };
            let mut best = nearest(used);
            if !best.0.is_finite() {
                best = nearest(linked);
            }
            let m = best.1;
            linked[m] = true;
            crate::model::links::occupy_ring(used, m, sites);
            m as u32
        };
        let side_of = |x: [f64; 2]| -> usize {
            let v = grid.min_image(c, x);
            usize::from(v[0] * e[0] + v[1] * e[1] < 0.0)
        };
        for l in links_.iter_mut() {
            if l.cell == parent.id {
                let x = parent.ring.points[l.point as usize];
                let s = side_of(x);
                l.point = pick(x, &daughters[s], &mut used[s], &mut linked[s]);
                l.cell = ids[s];
            }
            if let Target::Cell { cell, point } = l.target {
                if cell == parent.id {
                    let x = parent.ring.points[point as usize];
                    let s = side_of(x);
                    l.target = Target::Cell {
                        cell: ids[s],
                        point: pick(x, &daughters[s], &mut used[s], &mut linked[s]),
                    };
                }
            }
        }
        // the daughters' own link, between their closest free points
        let mut best = (f64::INFINITY, 0usize, 0usize);
        for (a, xa) in daughters[0].ring.points.iter().enumerate() {
            for (b, xb) in daughters[1].ring.points.iter().enumerate() {
                let v = grid.min_image(*xa, *xb);
                let dd = v[0] * v[0] + v[1] * v[1];
                if !used[0][a] && !used[1][b] && dd < best.0 {
                    best = (dd, a, b);
                }
            }
        }
        if best.0.is_finite() {
            links_.push(Link {
                cell: ids[0],
                point: best.1 as u32,
                target: Target::Cell {
                    cell: ids[1],
                    point: best.2 as u32,
                },
            });
        }
        out.push(Division {
            parent: parent.id,
            daughters: ids,
            at: c,
        });
        cells.extend(daughters);
    }
    links_.sort_unstable_by_key(|l| (l.cell, l.point));
}

/// Each cell's attachment to a wall, directly or through a chain of
/// cell–cell links (`out[k]` for `cells[k]`).
pub fn tied_to_walls(cells: &[Cell], links_: &[Link], out: &mut Vec<bool>) {
    out.clear();
    out.resize(cells.len(), false);
    let index = |id: u64| links::cell_index(cells, id);
    let mut queue = Vec::new();
    for l in links_ {
        if l.is_wall() {
            if let Some(a) = index(l.cell) {
                if !out[a] {
                    out[a] = true;
                    queue.push(a);
                }
            }
        }
    }
    while let Some(a) = queue.pop() {
        let id = cells[a].id;
        for l in links_ {
            let other = match l.target {
                Target::Cell { cell, .. } if l.cell == id => cell,
                Target::Cell { cell, .. } if cell == id => l.cell,
                _ => continue,
            };
            if let Some(b) = index(other) {
                if !out[b] {
                    out[b] = true;
                    queue.push(b);
                }
            }
        }
    }
}

/// The colony's numbers at one moment (a row of `growth.csv`), in µm and h.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GrowthReport {
    /// Biological time (h).
    pub bio_time_h: f64,
    /// Cells in the box.
    pub n_cells: usize,
    /// Cells tied to a wall through links.
    pub n_tied: usize,
    /// Total biomass of the cells in the box (µm²).
    pub biomass_um2: f64,
    /// Total EPS carried (µm²).
    pub eps_um2: f64,
    /// Total area enclosed by the growing cells' rings (µm²).
    pub ring_area_um2: f64,
    /// Largest |A − B|/B over the growing cells (the area feedback's lag).
    pub max_area_error: f64,
    /// Biomass grown since the start (µm²).
    pub grown_um2: f64,
    /// Substrate consumed since the start (µm² of `c·area`).
    pub consumed_um2: f64,
    /// Biomass that detached or left (µm²).
    pub lost_um2: f64,
    /// Biomass of the cells the inflow inserted (µm²).
    pub inserted_um2: f64,
    /// Divisions since the start.
    pub divisions: u64,
    /// The colony's footprint: the area within 1 µm of a cell's centroid
    /// (µm², on a 0.25 µm raster).
    pub footprint_um2: f64,
    /// Mean fluid speed at the grid nodes within 1 µm of a cell's centroid
    /// (µm/s): the flow through the colony (NaN without cells).
    pub colony_speed_um_s: f64,
    /// Net fluid source over the box, `Σ s hx hy` (µm²/s): zero to round-off.
    pub net_source_um2_s: f64,
    /// Largest |s| hx hy of a node (µm²/s), the scale of the round-off.
    pub peak_source_um2_s: f64,
}

/// Mean of `speed(node)` over the grid nodes within `r` of any of
/// `centres` (NaN if none).
pub fn mean_near(grid: &Grid, centres: &[[f64; 2]], r: f64, speed: impl Fn(usize) -> f64) -> f64 {
    let mut hit = vec![false; grid.len()];
    let (rx, ry) = ((r / grid.hx).ceil() as i64, (r / grid.hy).ceil() as i64);
    for c in centres {
        let c = grid.wrap(*c);
        let (ci, cj) = (
            (c[0] / grid.hx).round() as i64,
            (c[1] / grid.hy).round() as i64,
        );
        for j in cj - ry..=cj + ry {
            for i in ci - rx..=ci + rx {
                let (x, y) = (i as f64 * grid.hx, j as f64 * grid.hy);
                if (x - c[0]).hypot(y - c[1]) <= r {
                    let (a, b) = (
                        i.rem_euclid(grid.nx as i64) as usize,
                        j.rem_euclid(grid.ny as i64) as usize,
                    );
                    hit[b * grid.nx + a] = true;
                }
            }
        }
    }
    let (n, sum) = hit
        .iter()
        .enumerate()
        .filter(|(_, &h)| h)
        .fold((0usize, 0.0), |(n, s), (k, _)| (n + 1, s + speed(k)));
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Area (cm²) of the union of discs of radius `r` about `centres`, on a
/// raster of spacing `d` over the periodic box `grid`.
pub fn footprint(grid: &Grid, centres: &[[f64; 2]], r: f64, d: f64) -> f64 {
    let (nx, ny) = (
        (grid.lx / d).round().max(1.0) as usize,
        (grid.ly / d).round().max(1.0) as usize,
    );
    let (dx, dy) = (grid.lx / nx as f64, grid.ly / ny as f64);
    let mut hit = vec![false; nx * ny];
    let (rx, ry) = ((r / dx).ceil() as i64, (r / dy).ceil() as i64);
    for c in centres {
        let c = grid.wrap(*c);
        let (ci, cj) = ((c[0] / dx).floor() as i64, (c[1] / dy).floor() as i64);
        for j in cj - ry..=cj + ry {
            for i in ci - rx..=ci + rx {
                let (x, y) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dy);
                if (x - c[0]).hypot(y - c[1]) <= r {
                    let (a, b) = (i.rem_euclid(nx as i64), j.rem_euclid(ny as i64));
                    hit[b as usize * nx + a as usize] = true;
                }
            }
        }
    }
    hit.iter().filter(|&&h| h).count() as f64 * dx * dy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_radius_inverts_polygon_area() {
        for n in [6, 12, 48] {
            let a = polygon_area(0.7, n);
            assert!((polygon_radius(a, n) - 0.7).abs() < 1e-14);
        }
    }

    #[test]
    fn stadium_points_lie_on_the_stadium() {
        let (a, w) = (3.0, 1.0);
        let half = 0.5 * (a - std::f64::consts::PI * 0.25) / w;
        for k in 0..64 {
            let th = k as f64 * 0.1;
            let q = stadium_point(a, w, th);
            let on_flat = (q[1].abs() - 0.5).abs() < 1e-12 && q[0].abs() <= half + 1e-12;
            let on_cap =
                ((q[0].abs() - half).hypot(q[1]) - 0.5).abs() < 1e-12 && q[0].abs() >= half;
            assert!(on_flat || on_cap, "{th}: {q:?}");
            // the direction is kept
            assert!((q[1].atan2(q[0]) - th.sin().atan2(th.cos())).abs() < 1e-9);
        }
    }

    #[test]
    fn monod_rate() {
        let p = GrowthParams {
            mu_max: 2.0,
            half_saturation: 0.5,
            yield_coefficient: 1.0,
            division_ratio: 2.0,
            division_spread: 0.0,
            birth_biomass: 1.0,
            rod_width: 1.0,
            birth_spacing: 1.0,
            birth_constants: RingConstants {
                stretch: 1.0,
                bend: 1.0,
            },
            plane: DivisionPlane::Random,
            shape: GrowthShape::Isotropic,
            fixed_concentration: None,
            eps: None,
            dt_bio: 1.0,
            relax_steps: 10,
            substrate_relax: 0.0,
            source_every: 1,
            detach: false,
            ring_site: 0.0,
        };
        assert_eq!(p.rate(0.5), 1.0);
        assert_eq!(p.rate(-1.0), 0.0);
        assert!((p.rate(1e9) - 2.0).abs() < 1e-8);
    }
}
