//! The substrate: advection, diffusion and uptake on the channel's fluid
//! region (paper Eqs. 13 and 15; SPEC §6).
//!
//! `c` lives on the grid nodes of the channel region. One step, after the
//! fluid and the points have moved (SPEC §2, step 7):
//!
//! ```text
//! c* = cᵏ + Δt [ D Σ_f (c_f − cᵏ)/h_f²  +  Σ_{f inflow} |u_f| (c_f − cᵏ)/h_f ]   (FTCS + first-order upwind)
//! cⁿ⁺¹ = c* / (1 + R Δt),   R(x) = a Σᵢ δ(x − X̄ᵢ)                           (implicit uptake)
//! ```
//!
//! `δ` is the cell's footprint ([`Footprints`]): by default a cosine bump of
//! fixed physical width about the centroid ([`crate::numerics::delta::Blob`]), so that the
//! peak rate `R` — and with it how much of `c` the implicit uptake removes
//! per step — does not grow as `1/h²` under refinement; or the paper's `δ_h`.
//!
//! over the four faces `f` of each node, `c_f` the neighbour's value;
//! `u_f = ½(u_k + u_nb)·n_f` is the face velocity (inflow where `u_f·n_f < 0`).
//! A face to a node outside the region crosses a wall: a **saturated** wall
//! supplies `c_f = c_wall` (Dirichlet), an **insulated** wall carries no
//! flux at all (Neumann). Periodic in x and y like the grid.
//!
//! Diffusion is in flux form (exactly conservative); advection is in the
//! upwind advective form, so every update is a convex combination of the
//! node, its neighbours and the wall value (under the step limit below):
//! `c` stays within `[0, max(c₀, c_wall)]`, and uptake only lowers it. Total
//! substrate is conserved to round-off whenever the face velocities are
//! discretely divergence-free on every node (`D₀·u = 0` holds exactly in the
//! interior; at a wall it needs no normal flow through the wall face).
//!
//! Stability of the explicit update needs
//! `Δt (2D/hx² + 2D/hy² + max|u|/hx + max|v|/hy) ≤ 1`; the step is split into
//! as many equal sub-steps as that takes (logged when the count changes).
//!
//! Units: `c` dimensionless (1 = saturation), `D` in cm²/s, `a` in cm²/s
//! (δ_h is per area, SPEC §6), velocities in cm/s.

use crate::model::structure::BlockedEdges;
use crate::numerics::delta::{BlobWeights, KernelWeights};
use crate::numerics::grid::Grid;
use serde::{Deserialize, Serialize};

/// The substrate condition of a wall (scenario key `walls[k].substrate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum WallSubstrate {
    /// No flux across the wall (∂c/∂n = 0).
    #[default]
    Insulated,
    /// The wall holds `c = c_wall` (Dirichlet).
    Saturated,
}

/// What lies across one face of a region node.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Face {
    /// Another region node (its flat index).
    Node(u32),
    /// A saturated wall; the grid node across (for the face velocity).
    Wall(u32),
    /// An insulated wall.
    Closed,
}

/// Parameters of the substrate (CGS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstrateParams {
    /// Diffusivity D (cm²/s).
    pub diffusivity: f64,
    /// Uptake constant a (cm²/s).
    pub uptake: f64,
    /// Value held by saturated walls.
    pub wall_value: f64,
}

/// Where the cells take up (and sense) substrate, one entry per centroid.
#[derive(Clone, Copy, Debug)]
pub enum Footprints<'a> {
    /// The grid kernel δ_h at each centroid (the paper's Eq. 15): its weights.
    Kernel(&'a [KernelWeights]),
    /// A fixed-width blob about each centroid: their weights, one entry per
    /// centroid.
    Blob(&'a BlobWeights),
}

/// `Σ w c / Σ w` over the region's nodes among those `nodes` visits with
/// their weights `(k, w)` (0 when none is in the region).
fn region_mean(c: &[f64], region: &[bool], nodes: impl FnOnce(&mut dyn FnMut(usize, f64))) -> f64 {
    let (mut s, mut m) = (0.0, 0.0);
    nodes(&mut |k, w| {
        if region[k] {
            s += w * c[k];
            m += w;
        }
    });
    if m > 0.0 {
        s / m
    } else {
        0.0
    }
}

/// The substrate's workspace: the region's nodes and faces, scratch.
#[derive(Debug)]
pub struct SubstrateSolver {
    grid: Grid,
    p: SubstrateParams,
    /// Region nodes.
    nodes: Vec<u32>,
    /// Faces of each region node: east, west, north, south.
    faces: Vec<[Face; 4]>,
    /// Runs `(first node, length)` of consecutive region nodes whose four
    /// neighbours are region nodes without wrapping (`k ± 1`, `k ± nx`):
    /// updated by a branch-free loop over slices.
    runs: Vec<(u32, u32)>,
    /// The other region nodes (indices into `nodes` and `faces`).
    others: Vec<u32>,
    next: Vec<f64>,
    /// Uptake rate R (1/s), nonzero only under the centroids during a step.
    rate: Vec<f64>,
    /// The region nodes under some cell's footprint in [`SubstrateSolver::relax`].
    touched: Vec<usize>,
    in_region: Vec<bool>,
    /// Sub-steps used in the last step.
    pub substeps: u32,
}

/// One face's terms added to `rhs`, in this order: diffusion
/// `rhs + dc (c_f − c_k)`, then upwind advection `+ (−u_n)(1/h)(c_f − c_k)`
/// where the face is an inflow (`u_n < 0`, `u_n` the outward normal
/// velocity) or else `+ (−0.0)`, an exact no-op (x + (−0) = x for every x,
/// ±0 included): the same sum as skipping the term, without a branch.
#[inline(always)]
fn add_face(rhs: f64, dc: f64, ih: f64, un: f64, cf: f64, ck: f64) -> f64 {
    let rhs = rhs + dc * (cf - ck);
    rhs + if un < 0.0 { -un * ih * (cf - ck) } else { -0.0 }
}

impl SubstrateSolver {
    /// Builds the stencil of the `region` (one flag per node) whose blocked
    /// edges are `edges`, with each wall's condition in `conditions`.
    pub fn new(
        grid: Grid,
        p: SubstrateParams,
        region: &[bool],
        edges: &BlockedEdges,
        conditions: &[WallSubstrate],
    ) -> Self {
        let (nx, ny) = (grid.nx, grid.ny);
        let mut nodes = Vec::new();
        let mut faces = Vec::new();
        let cond =
            |e: Option<u16>| e.map(|w| conditions.get(w as usize).copied().unwrap_or_default());
        for k in 0..grid.len() {
            if !region[k] {
                continue;
            }
            let (i, j) = (k % nx, k / nx);
            let e = grid.idx((i + 1) % nx, j);
            let w = grid.idx((i + nx - 1) % nx, j);
            let n = grid.idx(i, (j + 1) % ny);
            let s = grid.idx(i, (j + ny - 1) % ny);
            // A wall on the edge decides, even between two region nodes (a
            // baffle with the region on both sides).
            let face = |nb: usize, edge: Option<u16>| match cond(edge) {
                Some(WallSubstrate::Saturated) => Face::Wall(nb as u32),
                Some(WallSubstrate::Insulated) => Face::Closed,
                None if region[nb] => Face::Node(nb as u32),
                None => Face::Closed,
            };
            nodes.push(k as u32);
            faces.push([
                face(e, edges.x[k]),
                face(w, edges.x[w]),
                face(n, edges.y[k]),
                face(s, edges.y[s]),
            ]);
        }
        let (mut runs, mut others) = (Vec::<(u32, u32)>::new(), Vec::new());
        for (t, (&k, f)) in nodes.iter().zip(&faces).enumerate() {
            let k = k as usize;
            let (i, j) = (k % nx, k / nx);
            let plain = i >= 1 && i + 1 < nx && j >= 1 && j + 1 < ny && {
                let nb = |m: usize| Face::Node(m as u32);
                *f == [nb(k + 1), nb(k - 1), nb(k + nx), nb(k - nx)]
            };
            match runs.last_mut() {
                _ if !plain => others.push(t as u32),
                Some((k0, len)) if (*k0 + *len) as usize == k => *len += 1,
                _ => runs.push((k as u32, 1)),
            }
        }
        SubstrateSolver {
            grid,
            p,
            nodes,
            faces,
            runs,
            others,
            next: vec![0.0; grid.len()],
            rate: vec![0.0; grid.len()],
            touched: Vec::with_capacity(1024),
            in_region: region.to_vec(),
            substeps: 1,
        }
    }

    /// Region nodes.
    pub fn nodes(&self) -> &[u32] {
        &self.nodes
    }

    /// Sub-steps needed for a step `dt` with the fluid `(u, v)`.
    pub fn substeps_for(&self, dt: f64, u: &[f64], v: &[f64]) -> u32 {
        let (hx, hy) = (self.grid.hx, self.grid.hy);
        let (mut umax, mut vmax) = (0.0f64, 0.0f64);
        // (max is exact and order-free: runs first, then the other nodes)
        for &(k0, len) in &self.runs {
            let r = k0 as usize..(k0 + len) as usize;
            umax = u[r.clone()].iter().fold(umax, |m, x| m.max(x.abs()));
            vmax = v[r].iter().fold(vmax, |m, x| m.max(x.abs()));
        }
        for &t in &self.others {
            let k = self.nodes[t as usize] as usize;
            umax = umax.max(u[k].abs());
            vmax = vmax.max(v[k].abs());
        }
        let d = self.p.diffusivity;
        let rate = 2.0 * d / (hx * hx) + 2.0 * d / (hy * hy) + umax / hx + vmax / hy;
        ((dt * rate / 0.9).ceil() as u32).max(1)
    }

    /// Advances `c` by `dt` in the flow `(u, v)` (cm/s) with uptake under
    /// the cells' footprints `centroids`.
    pub fn step(&mut self, c: &mut [f64], u: &[f64], v: &[f64], centroids: Footprints, dt: f64) {
        let n = self.substeps_for(dt, u, v);
        if n != self.substeps {
            tracing::info!(
                "substrate: {n} sub-step(s) per fluid step (diffusion and advection limit of the explicit scheme)"
            );
            self.substeps = n;
        }
        let h = dt / n as f64;
        for _ in 0..n {
            self.substep(c, u, v, h);
        }
        match centroids {
            Footprints::Kernel(w) => self.uptake(c, w, dt),
            Footprints::Blob(w) => self.uptake_blob(c, w, dt),
        }
    }

    /// Advances `c` by `duration` (s) in the fixed flow `(u, v)` with each
    /// cell taking up substrate at a prescribed rate `rates[q]` (cm² of
    /// `c·area` per second, growth's Monod uptake `μB/Y`) under its
    /// footprint: explicit sub-steps at the scheme's limit, each followed by
    /// `c ← max(0, c − h R)`, `R = Σ_q rates[q] δ(x − X̄_q)`. The substrate
    /// on the biological clock (`model::growth`): relaxed towards the
    /// quasi-steady field of the current uptake.
    pub fn relax(
        &mut self,
        c: &mut [f64],
        u: &[f64],
        v: &[f64],
        centroids: Footprints,
        rates: &[f64],
        duration: f64,
    ) {
        let n = self.substeps_for(duration, u, v);
        let h = duration / n as f64;
        let nx = self.grid.nx;
        let inv_area = 1.0 / self.grid.cell_area();
        let mut touched = std::mem::take(&mut self.touched);
        touched.clear();
        {
            let rate = &mut self.rate;
            let mut add = |k: usize, r: f64| {
                if rate[k] == 0.0 {
                    touched.push(k);
                }
                rate[k] += r;
            };
            match centroids {
                Footprints::Kernel(ws) => {
                    for (w, &q) in ws.iter().zip(rates) {
                        for b in 0..4 {
                            let row = w.jy[b] as usize * nx;
                            for a in 0..4 {
                                add(row + w.ix[a] as usize, q * inv_area * w.wy[b] * w.wx[a]);
                            }
                        }
                    }
                }
                Footprints::Blob(w) => {
                    for (k, &q) in rates.iter().enumerate().take(w.len()) {
                        w.nodes(k, nx, |node, wt| add(node, q * inv_area * wt));
                    }
                }
            }
        }
        touched.retain(|&k| self.in_region[k]);
        for _ in 0..n {
            self.substep(c, u, v, h);
            for &k in &touched {
                c[k] = (c[k] - h * self.rate[k]).max(0.0);
            }
        }
        // (nodes outside the region were given a rate too: clear them all)
        for r in self.rate.iter_mut() {
            *r = 0.0;
        }
        self.touched = touched;
    }

    /// One explicit advection–diffusion sub-step of `h` (s) into `c`.
    fn substep(&mut self, c: &mut [f64], u: &[f64], v: &[f64], h: f64) {
        self.advect_diffuse(c, u, v, h);
        for &(k0, len) in &self.runs {
            let r = k0 as usize..(k0 + len) as usize;
            c[r.clone()].copy_from_slice(&self.next[r]);
        }
        for &t in &self.others {
            let k = self.nodes[t as usize] as usize;
            c[k] = self.next[k];
        }
    }

    fn advect_diffuse(&mut self, c: &[f64], u: &[f64], v: &[f64], dt: f64) -> &mut Self {
        let (hx, hy) = (self.grid.hx, self.grid.hy);
        let d = self.p.diffusivity;
        let (dx2, dy2) = (d / (hx * hx), d / (hy * hy));
        let (ihx, ihy) = (1.0 / hx, 1.0 / hy);
        let cw = self.p.wall_value;
        let nx = self.grid.nx;
        // Runs of plain interior nodes: the general loop below with its four
        // faces written out (the same operations, in the same order), over
        // slices, without a branch: it vectorises.
        for &(k0, len) in &self.runs {
            let (k0, len) = (k0 as usize, len as usize);
            fn window(f: &[f64], o: usize, len: usize) -> &[f64] {
                &f[o..o + len]
            }
            let at = |f, o| window(f, o, len);
            let (cc, ce, cwe, cn, cs) = (
                at(c, k0),
                at(c, k0 + 1),
                at(c, k0 - 1),
                at(c, k0 + nx),
                at(c, k0 - nx),
            );
            let (uc, ue, uw) = (at(u, k0), at(u, k0 + 1), at(u, k0 - 1));
            let (vc, vn, vs) = (at(v, k0), at(v, k0 + nx), at(v, k0 - nx));
            let out = &mut self.next[k0..k0 + len];
            for i in 0..len {
                let ck = cc[i];
                let mut rhs = add_face(0.0, dx2, ihx, 0.5 * (uc[i] + ue[i]), ce[i], ck);
                rhs = add_face(rhs, dx2, ihx, -0.5 * (uc[i] + uw[i]), cwe[i], ck);
                rhs = add_face(rhs, dy2, ihy, 0.5 * (vc[i] + vn[i]), cn[i], ck);
                rhs = add_face(rhs, dy2, ihy, -0.5 * (vc[i] + vs[i]), cs[i], ck);
                out[i] = ck + dt * rhs;
            }
        }
        for &t in &self.others {
            let (k, f) = (self.nodes[t as usize], &self.faces[t as usize]);
            let k = k as usize;
            let ck = c[k];
            let mut rhs = 0.0;
            // (face, diffusion coefficient, 1/h, velocity component, outward sign)
            for (face, dc, ih, vel, sign) in [
                (f[0], dx2, ihx, u, 1.0),
                (f[1], dx2, ihx, u, -1.0),
                (f[2], dy2, ihy, v, 1.0),
                (f[3], dy2, ihy, v, -1.0),
            ] {
                let (cf, nb) = match face {
                    Face::Node(nb) => (c[nb as usize], nb as usize),
                    Face::Wall(nb) => (cw, nb as usize),
                    Face::Closed => continue,
                };
                let un = sign * 0.5 * (vel[k] + vel[nb]); // outward normal velocity at the face
                rhs = add_face(rhs, dc, ih, un, cf, ck);
            }
            self.next[k] = ck + dt * rhs;
        }
        self
    }

    /// Applies the implicit uptake on the nodes under the centroids' kernels
    /// only (R = 0 elsewhere, where it would divide by one); the rate field
    /// is left zeroed for the next step.
    fn uptake(&mut self, c: &mut [f64], centroids: &[KernelWeights], dt: f64) {
        if self.p.uptake == 0.0 || centroids.is_empty() {
            return;
        }
        let nx = self.grid.nx;
        let inv_area = self.p.uptake * (1.0 / self.grid.cell_area());
        for w in centroids {
            for b in 0..4 {
                let row = w.jy[b] as usize * nx;
                for a in 0..4 {
                    self.rate[row + w.ix[a] as usize] += inv_area * w.wy[b] * w.wx[a];
                }
            }
        }
        for w in centroids {
            for b in 0..4 {
                let row = w.jy[b] as usize * nx;
                for a in 0..4 {
                    let k = row + w.ix[a] as usize;
                    let r = self.rate[k];
                    if r != 0.0 {
                        if self.in_region[k] {
                            c[k] /= 1.0 + r * dt;
                        }
                        self.rate[k] = 0.0;
                    }
                }
            }
        }
    }

    /// [`SubstrateSolver::uptake`] under a blob about each centroid (their
    /// weights `w`): the rate `R = a Σᵢ d_W d_W /(hx hy)` accumulated, then
    /// `c ← c/(1 + RΔt)` on the region nodes it covers, and the rate zeroed.
    fn uptake_blob(&mut self, c: &mut [f64], w: &BlobWeights, dt: f64) {
        if self.p.uptake == 0.0 || w.is_empty() {
            return;
        }
        let nx = self.grid.nx;
        let a = self.p.uptake * (1.0 / self.grid.cell_area());
        let rate = &mut self.rate;
        for q in 0..w.len() {
            w.nodes(q, nx, |k, wt| rate[k] += a * wt);
        }
        let in_region = &self.in_region;
        for q in 0..w.len() {
            w.nodes(q, nx, |k, _| {
                let r = rate[k];
                if r != 0.0 {
                    if in_region[k] {
                        c[k] /= 1.0 + r * dt;
                    }
                    rate[k] = 0.0;
                }
            });
        }
    }

    /// The concentration sensed under the blob of centroid `q` (weights
    /// `w`), renormalised over the region's nodes as in
    /// [`SubstrateSolver::sense`].
    pub fn sense_blob(&self, c: &[f64], region: &[bool], w: &BlobWeights, q: usize) -> f64 {
        region_mean(c, region, |f| w.nodes(q, self.grid.nx, f))
    }

    /// The concentration at a point with kernel weights `w`, the kernel
    /// renormalised over the region's nodes (nodes outside carry no value).
    pub fn sense(&self, c: &[f64], region: &[bool], w: &KernelWeights) -> f64 {
        let nx = self.grid.nx;
        region_mean(c, region, |f| {
            for b in 0..4 {
                let row = w.jy[b] as usize * nx;
                for a in 0..4 {
                    f(row + w.ix[a] as usize, w.wx[a] * w.wy[b]);
                }
            }
        })
    }

    /// Total substrate `Σ c hx hy` over the region (cm²).
    pub fn total(&self, c: &[f64]) -> f64 {
        self.nodes.iter().map(|&k| c[k as usize]).sum::<f64>() * self.grid.cell_area()
    }

    /// Mean and minimum of `c` over the region.
    pub fn mean_min(&self, c: &[f64]) -> (f64, f64) {
        let n = self.nodes.len().max(1) as f64;
        let (s, m) = self.nodes.iter().fold((0.0, f64::INFINITY), |(s, m), &k| {
            (s + c[k as usize], m.min(c[k as usize]))
        });
        (s / n, if m.is_finite() { m } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The runs of plain interior nodes give the per-node update's numbers
    /// bit for bit: the same solver with every node on the general path
    /// must agree, on a region with saturated and insulated walls, a baffle
    /// and the periodic seams, for flows of both signs.
    #[test]
    fn runs_of_interior_nodes_match_the_per_node_update_bit_for_bit() {
        let (nx, ny) = (24, 14);
        let grid = Grid::new(nx, ny, 24e-4, 14e-4);
        // The region: rows 2..=11, with a hole; periodic in x.
        let region: Vec<bool> = (0..nx * ny)
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                (2..=11).contains(&j) && !(i == 9 && j == 6)
            })
            .collect();
        let mut edges = BlockedEdges {
            x: vec![None; nx * ny],
            y: vec![None; nx * ny],
        };
        for i in 0..nx {
            edges.y[nx + i] = Some(0); // below row 2: saturated wall 0
            edges.y[11 * nx + i] = Some(1); // above row 11: insulated wall 1
        }
        edges.x[4 * nx + 15] = Some(1); // a baffle between two region nodes
        let p = SubstrateParams {
            diffusivity: 1e-5,
            uptake: 0.0,
            wall_value: 1.0,
        };
        let cond = [WallSubstrate::Saturated, WallSubstrate::Insulated];
        let mut fast = SubstrateSolver::new(grid, p, &region, &edges, &cond);
        let mut plain = SubstrateSolver::new(grid, p, &region, &edges, &cond);
        assert!(!fast.runs.is_empty() && !fast.others.is_empty());
        let covered: usize =
            fast.runs.iter().map(|r| r.1 as usize).sum::<usize>() + fast.others.len();
        assert_eq!(covered, fast.nodes.len());
        plain.runs.clear();
        plain.others = (0..plain.nodes.len() as u32).collect();
        let f = |k: usize, a: f64| (k as f64 * a).sin();
        let c: Vec<f64> = (0..nx * ny).map(|k| 0.5 + 0.5 * f(k, 0.71)).collect();
        let u: Vec<f64> = (0..nx * ny).map(|k| 0.1 * f(k, 0.37)).collect();
        let v: Vec<f64> = (0..nx * ny).map(|k| 0.1 * f(k, 1.13)).collect();
        fast.advect_diffuse(&c, &u, &v, 1e-6);
        plain.advect_diffuse(&c, &u, &v, 1e-6);
        for &k in &fast.nodes {
            let k = k as usize;
            assert_eq!(fast.next[k].to_bits(), plain.next[k].to_bits(), "node {k}");
        }
        assert_eq!(
            fast.substeps_for(1e-3, &u, &v),
            plain.substeps_for(1e-3, &u, &v)
        );
    }
}
