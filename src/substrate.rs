//! The substrate: advection, diffusion and uptake on the channel's fluid
//! region (paper Eqs. 13 and 15; SPEC §6).
//!
//! `c` lives on the grid nodes of the channel region. One step, after the
//! fluid and the points have moved (SPEC §2, step 7):
//!
//! ```text
//! c* = cᵏ + Δt [ D Σ_f (c_f − cᵏ)/h_f²  +  Σ_{f inflow} |u_f| (c_f − cᵏ)/h_f ]   (FTCS + first-order upwind)
//! cⁿ⁺¹ = c* / (1 + R Δt),   R(x) = a Σᵢ δ_h(x − X̄ᵢ)                         (implicit uptake)
//! ```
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

use crate::grid::Grid;
use crate::ib::KernelWeights;
use crate::structure::BlockedEdges;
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

/// The substrate's workspace: the region's nodes and faces, scratch.
#[derive(Debug)]
pub struct SubstrateSolver {
    grid: Grid,
    p: SubstrateParams,
    /// Region nodes.
    nodes: Vec<u32>,
    /// Faces of each region node: east, west, north, south.
    faces: Vec<[Face; 4]>,
    next: Vec<f64>,
    /// Uptake rate R (1/s), nonzero only under the centroids during a step.
    rate: Vec<f64>,
    in_region: Vec<bool>,
    /// Sub-steps used in the last step.
    pub substeps: u32,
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
        SubstrateSolver {
            grid,
            p,
            nodes,
            faces,
            next: vec![0.0; grid.len()],
            rate: vec![0.0; grid.len()],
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
        for &k in &self.nodes {
            umax = umax.max(u[k as usize].abs());
            vmax = vmax.max(v[k as usize].abs());
        }
        let d = self.p.diffusivity;
        let rate = 2.0 * d / (hx * hx) + 2.0 * d / (hy * hy) + umax / hx + vmax / hy;
        ((dt * rate / 0.9).ceil() as u32).max(1)
    }

    /// Advances `c` by `dt` in the flow `(u, v)` (cm/s) with uptake at the
    /// centroids whose kernel weights are `centroids`.
    pub fn step(
        &mut self,
        c: &mut [f64],
        u: &[f64],
        v: &[f64],
        centroids: &[KernelWeights],
        dt: f64,
    ) {
        let n = self.substeps_for(dt, u, v);
        if n != self.substeps {
            tracing::info!(
                "substrate: {n} sub-step(s) per fluid step (diffusion and advection limit of the explicit scheme)"
            );
            self.substeps = n;
        }
        let h = dt / n as f64;
        for _ in 0..n {
            self.advect_diffuse(c, u, v, h);
            for &k in &self.nodes {
                c[k as usize] = self.next[k as usize];
            }
        }
        self.uptake(c, centroids, dt);
    }

    fn advect_diffuse(&mut self, c: &[f64], u: &[f64], v: &[f64], dt: f64) -> &mut Self {
        let (hx, hy) = (self.grid.hx, self.grid.hy);
        let d = self.p.diffusivity;
        let (dx2, dy2) = (d / (hx * hx), d / (hy * hy));
        let (ihx, ihy) = (1.0 / hx, 1.0 / hy);
        let cw = self.p.wall_value;
        for (&k, f) in self.nodes.iter().zip(&self.faces) {
            let k = k as usize;
            let ck = c[k];
            let mut rhs = 0.0;
            if let [Face::Node(e), Face::Node(w), Face::Node(n), Face::Node(s)] = *f {
                // Interior node: the general loop below, unrolled (same arithmetic).
                let (e, w, n, s) = (e as usize, w as usize, n as usize, s as usize);
                let (ce, cwest, cn, cs) = (c[e], c[w], c[n], c[s]);
                rhs += dx2 * (ce - ck);
                let un = 0.5 * (u[k] + u[e]);
                if un < 0.0 {
                    rhs += -un * ihx * (ce - ck);
                }
                rhs += dx2 * (cwest - ck);
                let un = -0.5 * (u[k] + u[w]);
                if un < 0.0 {
                    rhs += -un * ihx * (cwest - ck);
                }
                rhs += dy2 * (cn - ck);
                let un = 0.5 * (v[k] + v[n]);
                if un < 0.0 {
                    rhs += -un * ihy * (cn - ck);
                }
                rhs += dy2 * (cs - ck);
                let un = -0.5 * (v[k] + v[s]);
                if un < 0.0 {
                    rhs += -un * ihy * (cs - ck);
                }
                self.next[k] = ck + dt * rhs;
                continue;
            }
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
                rhs += dc * (cf - ck);
                let un = sign * 0.5 * (vel[k] + vel[nb]); // outward normal velocity at the face
                if un < 0.0 {
                    rhs += -un * ih * (cf - ck);
                }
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

    /// The concentration at a point with kernel weights `w`, the kernel
    /// renormalised over the region's nodes (nodes outside carry no value).
    pub fn sense(&self, c: &[f64], region: &[bool], w: &KernelWeights) -> f64 {
        let nx = self.grid.nx;
        let (mut s, mut m) = (0.0, 0.0);
        for b in 0..4 {
            let row = w.jy[b] as usize * nx;
            for a in 0..4 {
                let k = row + w.ix[a] as usize;
                if region[k] {
                    let wt = w.wx[a] * w.wy[b];
                    s += wt * c[k];
                    m += wt;
                }
            }
        }
        if m > 0.0 {
            s / m
        } else {
            0.0
        }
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
