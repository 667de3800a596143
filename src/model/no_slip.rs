//! The channel's walls held by their no-slip condition
//! (`time.walls = "no-slip"`, with the semi-implicit integrator).
//!
//! Tethered walls (the paper's, SPEC §4) hold the fluid through stiff
//! springs to their anchors: the force a wall exerts is `K (X₀ − X)`, the
//! displacement the flow gave it in earlier steps. Explicitly that needs the
//! paper's Δt; the semi-implicit integrator relaxes the tethers against a
//! one-step mobility ([`super::implicit`]), and the wall then answers a
//! change of the flow a step late: after a flagellar sign flip the fluid
//! by the walls rings for about 0.3 ms, and a cell beside a wall feels the
//! wall's reaction to its own motion only through the next step's forces
//! (docs/NUMERICS.md, "Where the semi-implicit integrator is first order").
//!
//! Here the walls' points stay at their anchors and their force is the
//! Lagrange multiplier of the no-slip condition at those points, solved in
//! the step it acts (the immersed-boundary projection of Taira & Colonius,
//! J. Comput. Phys. 225, 2007, for walls that never move). The fluid step
//! is affine in the force: `uⁿ⁺¹ = u* + (Δt/ρ) E S Λ`, `u*` the step with
//! every other force, `E = P/(1 + νΔtλ)`. With `J` the interpolation at the
//! wall points,
//!
//! ```text
//! M Λ = −J u*,   M = (Δt/ρ) J E S,      then  uⁿ⁺¹ = u* + (Δt/ρ) E S Λ,
//! ```
//!
//! so that `J uⁿ⁺¹ = 0` to round-off, and every cell's `U = J_c uⁿ⁺¹`
//! carries the walls' reaction to the forces of this step.
//!
//! **The solve.** The walls must be straight, closed across the periodic
//! seam along x, with `p` points per grid spacing (`N = p·nx`, the
//! presets' `h/2` spacing gives `p = 2`). Shifting by one grid spacing then
//! maps the grid, the kernel and every wall onto themselves, so `M` is
//! block-circulant: blocks of `b = Σ 2pₖ` unknowns (every wall's `p` points
//! of one grid cell, both components), one per grid column. Its symbols
//! `M̂(m) = Σ_σ C(σ) e^{−2πimσ/nx}` are measured once at the start from `b`
//! fluid steps from rest (a unit force at each unknown of the first block),
//! exactly, not approximated: the same operator the run's fluid step
//! applies. Each step is then `b` transforms of length `nx` forward and
//! back and one `2b × 2b` real product per mode.
//!
//! `M` is symmetric positive semidefinite (`J` is `S`'s adjoint times the
//! cell area), but singular. The kernel is a tensor product and each wall
//! lies on one grid line's worth of y, so per Fourier mode a wall's `p`
//! points reach the grid through one profile per component: rank 2 a wall,
//! not `2p`. And opposite uniform normal forces on two walls are a pressure
//! gradient, which the projection removes. Each symbol is inverted on its
//! range (eigenvalues above [`RANGE_CUTOFF`] of the largest), which leaves
//! those forces out: they move no fluid, and the velocities they would act
//! on are zero for an incompressible flow (not with growth's sources,
//! whose net flux through a wall no wall force can cancel).
//!
//! **Cost.** One more fluid step from rest per step (its FFT pair) for the
//! field `(Δt/ρ)ESΛ`, one more interpolation at every point, and the mode
//! solve above (`O(b² nx)`).

// The linear algebra reads as its formulas, with indices.
#![allow(clippy::needless_range_loop)]

use super::structure::Wall;
use rustfft::num_complex::Complex64 as C64;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How the semi-implicit integrator holds the walls (scenario key
/// `time.walls`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Walls {
    /// Tethered to their anchors by stiff springs, relaxed against a
    /// one-step mobility ([`super::implicit`]): any wall geometry.
    #[default]
    Tethered,
    /// At their anchors, their force the no-slip condition's multiplier
    /// solved in the step (this module): straight walls along x.
    NoSlip,
}

/// Eigenvalues of a mode's mobility below this fraction of the largest of
/// all modes are left out of the inverse (the pressure-like null space, and
/// modes the kernel does not resolve, whose velocity is round-off).
pub const RANGE_CUTOFF: f64 = 1e-10;

/// The walls' no-slip solve: the block-circulant inverse of their one-step
/// mobility (see the module).
pub struct NoSlip {
    /// Grid columns: the circulant's length.
    nx: usize,
    /// Unknowns per block (`Σ 2pₖ`).
    b: usize,
    /// Per wall: its first flat point, its points per grid spacing, and the
    /// index step of one grid spacing (`+p` along `+x`, `−p` along `−x`).
    layout: Vec<(usize, usize, isize)>,
    /// Wall points in all.
    np: usize,
    /// Per channel `c` (an unknown of the block: wall, point in the column,
    /// component), its component; and per `(c, column s)`, at `c·nx + s`,
    /// the flat wall point it reads and writes (built once).
    component: Vec<usize>,
    gather: Vec<usize>,
    /// Per mode, the `2b × 2b` real form of `−M̂(m)⁺`, row-major.
    inverse: Vec<f64>,
    /// Modes' eigenvalues left out, over all modes.
    dropped: usize,
    fwd: Arc<dyn rustfft::Fft<f64>>,
    inv: Arc<dyn rustfft::Fft<f64>>,
    /// `b` channels of `nx` values, channel-major.
    buf: Vec<C64>,
    scratch: Vec<C64>,
    /// One mode's real right-hand side and solution (`2b` each).
    xy: Vec<f64>,
    /// The force `Λ` of every wall point of the last solve (dyn/cm).
    pub force: Vec<[f64; 2]>,
}

impl std::fmt::Debug for NoSlip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NoSlip")
            .field("nx", &self.nx)
            .field("b", &self.b)
            .field("dropped", &self.dropped)
            .finish_non_exhaustive()
    }
}

impl NoSlip {
    /// Per wall, `(first flat point, points per grid spacing, index step)`
    /// if every wall is straight, closed across the seam along x and has a
    /// whole number of points per grid spacing `lx/nx`; else why not.
    pub fn layout(
        walls: &[Wall],
        nx: usize,
        lx: f64,
    ) -> Result<Vec<(usize, usize, isize)>, String> {
        if walls.is_empty() {
            return Err("the scenario has no walls".into());
        }
        let mut out = Vec::with_capacity(walls.len());
        let mut first = 0;
        for (k, w) in walls.iter().enumerate() {
            let n = w.len();
            let why = |s: &str| format!("wall {k} ({n} points) {s}");
            let off = w
                .closing
                .ok_or_else(|| why("is not closed across the periodic seam"))?;
            if off[1] != 0.0 || (off[0].abs() - lx).abs() > 1e-9 * lx {
                return Err(why(
                    "is not closed along x (it must run across the channel's length)",
                ));
            }
            if n % nx != 0 || n == 0 {
                return Err(why(&format!(
                    "does not have a whole number of points per grid spacing ({n} points on {nx} columns)"
                )));
            }
            let p = n / nx;
            let a = &w.anchors;
            let ds = off[0] / n as f64;
            let straight = a.iter().enumerate().all(|(j, q)| {
                (q[1] - a[0][1]).abs() <= 1e-9 * lx
                    && (q[0] - (a[0][0] + j as f64 * ds)).abs() <= 1e-6 * ds.abs()
            });
            if !straight {
                return Err(why("is not straight and uniformly spaced along x"));
            }
            let step = if off[0] > 0.0 {
                p as isize
            } else {
                -(p as isize)
            };
            out.push((first, p, step));
            first += n;
        }
        Ok(out)
    }

    /// The flat wall point of unknown `(wall k, grid column s, point j)`.
    fn point(&self, k: usize, s: usize, j: usize) -> usize {
        let (first, p, step) = self.layout[k];
        let n = (p * self.nx) as isize;
        let i = (step * s as isize + j as isize).rem_euclid(n);
        first + i as usize
    }

    /// Measures the walls' symbols: `probe(f, out)` gives the velocities
    /// (cm/s) at every wall point (flat, walls in order, at their anchors)
    /// after one fluid step from rest under the point forces `f` (dyn/cm).
    pub fn calibrate(
        walls: &[Wall],
        nx: usize,
        lx: f64,
        mut probe: impl FnMut(&[[f64; 2]], &mut [[f64; 2]]),
    ) -> Result<NoSlip, String> {
        let layout = Self::layout(walls, nx, lx)?;
        let np: usize = walls.iter().map(|w| w.len()).sum();
        let b: usize = layout.iter().map(|l| 2 * l.1).sum();
        let (fwd, inv, scratch) = super::implicit::Modes::plan(nx);
        let mut me = NoSlip {
            nx,
            b,
            layout,
            np,
            component: Vec::new(),
            gather: Vec::new(),
            inverse: Vec::new(),
            dropped: 0,
            fwd,
            inv,
            buf: vec![C64::new(0.0, 0.0); b * nx],
            scratch,
            xy: vec![0.0; 4 * b],
            force: vec![[0.0; 2]; np],
        };
        // The unknowns of a block: (wall, point in the column, component).
        let unknowns: Vec<(usize, usize, usize)> = (0..me.layout.len())
            .flat_map(|k| (0..me.layout[k].1).flat_map(move |j| [(k, j, 0), (k, j, 1)]))
            .collect();
        me.component = unknowns.iter().map(|u| u.2).collect();
        me.gather = unknowns
            .iter()
            .flat_map(|&(k, j, _)| (0..nx).map(move |s| (k, s, j)))
            .map(|(k, s, j)| me.point(k, s, j))
            .collect();
        // sym[m][r * b + c]: response at unknown r to a unit force at c.
        let mut sym = vec![C64::new(0.0, 0.0); nx * b * b];
        let mut f = vec![[0.0; 2]; np];
        let mut out = vec![[0.0; 2]; np];
        let mut col = vec![C64::new(0.0, 0.0); nx];
        for (c, &(k, j, d)) in unknowns.iter().enumerate() {
            f.iter_mut().for_each(|x| *x = [0.0; 2]);
            f[me.point(k, 0, j)][d] = 1.0;
            probe(&f, &mut out);
            for (r, &(k2, j2, d2)) in unknowns.iter().enumerate() {
                for (s, x) in col.iter_mut().enumerate() {
                    *x = C64::new(out[me.point(k2, s, j2)][d2], 0.0);
                }
                me.fwd.process_with_scratch(&mut col, &mut me.scratch);
                for (m, x) in col.iter().enumerate() {
                    sym[m * b * b + r * b + c] = *x;
                }
            }
        }
        // Hermitian per mode (it is, up to round-off), in real form, and
        // inverted on its range.
        let n2 = 2 * b;
        let mut real = vec![0.0; nx * n2 * n2];
        for m in 0..nx {
            let s = &sym[m * b * b..(m + 1) * b * b];
            let r = &mut real[m * n2 * n2..(m + 1) * n2 * n2];
            for i in 0..b {
                for j in 0..b {
                    let z = 0.5 * (s[i * b + j] + s[j * b + i].conj());
                    // [[A, −B], [B, A]] for Ĉ = A + iB
                    r[i * n2 + j] = z.re;
                    r[(i + b) * n2 + (j + b)] = z.re;
                    r[i * n2 + (j + b)] = -z.im;
                    r[(i + b) * n2 + j] = z.im;
                }
            }
        }
        let mut eig = Vec::with_capacity(nx);
        let mut largest: f64 = 0.0;
        for m in 0..nx {
            let (vals, vecs) = jacobi_eigen(&real[m * n2 * n2..(m + 1) * n2 * n2], n2);
            largest = vals.iter().fold(largest, |a, &v| a.max(v));
            eig.push((vals, vecs));
        }
        if largest.is_nan() || largest <= 0.0 {
            return Err("the walls' measured mobility is zero".into());
        }
        let cut = RANGE_CUTOFF * largest;
        me.inverse = vec![0.0; nx * n2 * n2];
        for (m, (vals, vecs)) in eig.iter().enumerate() {
            let inv = &mut me.inverse[m * n2 * n2..(m + 1) * n2 * n2];
            for (q, &lam) in vals.iter().enumerate() {
                if lam <= cut {
                    me.dropped += 1;
                    continue;
                }
                let w = -1.0 / lam;
                for i in 0..n2 {
                    let vi = vecs[i * n2 + q] * w;
                    for j in 0..n2 {
                        inv[i * n2 + j] += vi * vecs[j * n2 + q];
                    }
                }
            }
        }
        Ok(me)
    }

    /// Unknowns per grid column (`Σ 2pₖ`).
    pub fn block(&self) -> usize {
        self.b
    }

    /// Eigenvalues of the complex symbols left out of the inverse, over all
    /// modes (the null space and the modes below [`RANGE_CUTOFF`]).
    pub fn dropped(&self) -> usize {
        // each complex eigenvalue is counted twice in the real form
        self.dropped / 2
    }

    /// The wall points' force `Λ` (into [`NoSlip::force`], dyn/cm) that
    /// cancels the velocities `u` (cm/s) of the flat wall points after one
    /// fluid step: `M Λ = −u` on `M`'s range.
    pub fn solve(&mut self, u: &[[f64; 2]]) {
        assert_eq!(u.len(), self.np, "one velocity per wall point");
        let (nx, b) = (self.nx, self.b);
        for (c, &d) in self.component.iter().enumerate() {
            let ch = &mut self.buf[c * nx..(c + 1) * nx];
            for (x, &q) in ch.iter_mut().zip(&self.gather[c * nx..]) {
                *x = C64::new(u[q][d], 0.0);
            }
            self.fwd.process_with_scratch(ch, &mut self.scratch);
        }
        let n2 = 2 * b;
        let (x, y) = self.xy.split_at_mut(n2);
        for m in 0..nx {
            for c in 0..b {
                let z = self.buf[c * nx + m];
                x[c] = z.re;
                x[c + b] = z.im;
            }
            let inv = &self.inverse[m * n2 * n2..(m + 1) * n2 * n2];
            for i in 0..n2 {
                y[i] = inv[i * n2..(i + 1) * n2]
                    .iter()
                    .zip(x.iter())
                    .map(|(a, b)| a * b)
                    .sum();
            }
            for c in 0..b {
                self.buf[c * nx + m] = C64::new(y[c], y[c + b]);
            }
        }
        let scale = 1.0 / nx as f64;
        for (c, &d) in self.component.iter().enumerate() {
            let ch = &mut self.buf[c * nx..(c + 1) * nx];
            self.inv.process_with_scratch(ch, &mut self.scratch);
            for (x, &q) in ch.iter().zip(&self.gather[c * nx..]) {
                self.force[q][d] = scale * x.re;
            }
        }
    }
}

/// Eigenvalues and eigenvectors (columns of the row-major `n × n` result)
/// of the symmetric `a` by cyclic Jacobi rotations (Golub & Van Loan,
/// *Matrix Computations*, §8.5), to round-off.
fn jacobi_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let norm: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum::<f64>()
            .sqrt();
        if off <= 1e-15 * norm {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let vkp = v[k * n + p];
                    let vkq = v[k * n + q];
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let (vals, v) = jacobi_eigen(&a, 3);
        // A v_q = λ_q v_q for every column.
        for q in 0..3 {
            for i in 0..3 {
                let av: f64 = (0..3).map(|j| a[i * 3 + j] * v[j * 3 + q]).sum();
                assert!(
                    (av - vals[q] * v[i * 3 + q]).abs() < 1e-12,
                    "{av} {}",
                    vals[q]
                );
            }
        }
        let trace: f64 = vals.iter().sum();
        assert!((trace - 8.0).abs() < 1e-12);
    }
}
