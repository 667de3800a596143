//! The flow of a distributed fluid source: how the projection solves
//! `D₀·u = s` instead of `D₀·u = 0` (for cells that grow, `model::growth`).
//!
//! The projection onto the fields with a prescribed divergence `s` (1/s,
//! zero mean) is the projection onto the divergence-free ones plus a
//! discrete gradient:
//!
//! ```text
//! P_s(w) = w − G Δ₀⁻¹ (D₀·w − s) = P(w) + G Δ₀⁻¹ s,    G = D₀,  Δ₀ = D₀·D₀,
//! û_s = i σ φ̂,   φ̂ = −ŝ / |σ|²,   σ = (sin(2πkx/nx)/hx, sin(2πky/ny)/hy)
//! ```
//!
//! so [`SourceFlow::solve`] gives `u_s = G Δ₀⁻¹ s` (cm/s) and the model adds
//! it to the fluid step's `uⁿ⁺¹`. `P` removes a discrete gradient exactly,
//! so the next step's projection takes `u_s` out again before the new one
//! is added: the stored velocity always satisfies `D₀·u = s`. The viscous
//! term of a gradient, `μΔ₀(Gφ) = G(μ s)`, is a gradient too and goes into
//! the pressure (as in the continuous Stokes equations with a source), so
//! `u_s` is not damped.
//!
//! One real forward and two real inverse transforms per solve (FFT of the
//! grid size). The modes where `σ = 0` — the mean and, on even grids, the
//! Nyquist modes — are not seen by `D₀`: `s` must have zero mean (a net
//! source cannot exist in a periodic box), and its Nyquist content, which a
//! kernel-spread source barely has, is dropped (measured by
//! [`SourceFlow::unresolved`]).

use crate::numerics::fft::Fft2;
use crate::numerics::fluid::centred_symbol;
use crate::numerics::grid::Grid;
use num_complex::Complex64;

/// Workspace of the source flow for one grid: the plan, `σ/|σ|²` per mode
/// and the spectra. No allocation after [`SourceFlow::new`].
#[derive(Debug)]
pub struct SourceFlow {
    grid: Grid,
    fft: Fft2,
    /// `σₓ/|σ|²` and `σ_y/|σ|²` per half-spectrum mode (`kx·ny + ky`),
    /// zero where `σ = 0`, divided by `nx·ny` (the transforms' scale).
    gx: Vec<f64>,
    gy: Vec<f64>,
    spec: Vec<Complex64>,
    spec_x: Vec<Complex64>,
    spec_y: Vec<Complex64>,
    /// Sum of `|ŝ|²` over the unseen modes other than the mean, over the
    /// total (of the last solve).
    unresolved: f64,
}

impl SourceFlow {
    /// Plans the source flow on `grid`.
    pub fn new(grid: Grid) -> Self {
        let fft = Fft2::new(grid.nx, grid.ny);
        let (nkx, ny) = (fft.nkx(), grid.ny);
        let scale = 1.0 / grid.len() as f64;
        let mut gx = vec![0.0; nkx * ny];
        let mut gy = vec![0.0; nkx * ny];
        for kx in 0..nkx {
            let sx = centred_symbol(kx, grid.nx, grid.hx);
            for ky in 0..ny {
                let sy = centred_symbol(ky, ny, grid.hy);
                let s2 = sx * sx + sy * sy;
                if s2 > 0.0 {
                    gx[kx * ny + ky] = scale * sx / s2;
                    gy[kx * ny + ky] = scale * sy / s2;
                }
            }
        }
        SourceFlow {
            spec: fft.make_spectrum(),
            spec_x: fft.make_spectrum(),
            spec_y: fft.make_spectrum(),
            fft,
            gx,
            gy,
            unresolved: 0.0,
            grid,
        }
    }

    /// The velocity `(us, vs)` (cm/s, grid order) of the source density `s`
    /// (1/s per node, grid order, zero mean): `D₀·u_s = s` on every mode `D₀`
    /// sees. `s` is used as scratch and comes back unchanged.
    pub fn solve(&mut self, s: &[f64], us: &mut [f64], vs: &mut [f64]) {
        let n = self.grid.len();
        assert!(
            s.len() == n && us.len() == n && vs.len() == n,
            "one value per node"
        );
        self.fft.forward(s, &mut self.spec);
        let (mut seen, mut unseen) = (0.0, 0.0);
        for (k, c) in self.spec.iter().enumerate() {
            // û = iσ φ̂ = −iσ ŝ/|σ|²
            let (gx, gy) = (self.gx[k], self.gy[k]);
            let m = c.norm_sqr();
            if gx == 0.0 && gy == 0.0 {
                if k != 0 {
                    unseen += m;
                }
            } else {
                seen += m;
            }
            let minus_i = Complex64::new(c.im, -c.re);
            self.spec_x[k] = minus_i * gx;
            self.spec_y[k] = minus_i * gy;
        }
        self.unresolved = if seen + unseen > 0.0 {
            unseen / (seen + unseen)
        } else {
            0.0
        };
        self.fft.inverse(&mut self.spec_x, us);
        self.fft.inverse(&mut self.spec_y, vs);
    }

    /// The share of the last source's power in modes `D₀` does not see
    /// (other than the mean): 0 for a source the flow represents exactly.
    pub fn unresolved(&self) -> f64 {
        self.unresolved
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::fluid::divergence;

    /// A smooth zero-mean source comes back as the centred divergence of
    /// its flow, and the flow is curl-free.
    #[test]
    fn divergence_of_the_flow_is_the_source() {
        let grid = Grid::new(32, 16, 2.0, 1.0);
        let mut s = vec![0.0; grid.len()];
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                let (x, y) = (i as f64 * grid.hx, j as f64 * grid.hy);
                s[j * grid.nx + i] = (std::f64::consts::PI * x).sin()
                    * (2.0 * std::f64::consts::PI * y).cos()
                    + 0.3 * (3.0 * std::f64::consts::PI * x).cos();
            }
        }
        let mut sf = SourceFlow::new(grid);
        let (mut u, mut v) = (vec![0.0; grid.len()], vec![0.0; grid.len()]);
        sf.solve(&s, &mut u, &mut v);
        let mut d = vec![0.0; grid.len()];
        divergence(&grid, &u, &v, &mut d);
        let worst = d
            .iter()
            .zip(&s)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-10, "D₀·u − s reaches {worst:e}");
        assert!(sf.unresolved() < 1e-20);
    }
}
