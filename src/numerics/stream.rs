//! The stream function of the discretely divergence-free velocity: the
//! plain reference against which the divergence-free scheme's interpolation
//! ([`crate::numerics::delta::interpolate_divergence_free`]) is tested (the
//! scheme itself needs no stream function).
//!
//! The fluid step leaves `uⁿ⁺¹` with `D₀·u = 0` for the centred difference
//! `D₀` ([`crate::numerics::fluid`]). On the periodic grid such a field is,
//! apart from its mean and the modes `D₀` does not see, the discrete curl of
//! a stream function `ψ` (cm²/s):
//!
//! ```text
//! u = D₀ʸψ,   v = −D₀ˣψ,   ψ̂ = (i sₓ v̂ − i s_y û)/|s|² = ω̂/|s|²,   ω = D₀ˣv − D₀ʸu,
//! ```
//!
//! with `s` the symbol of `D₀` (`sin(2πk/n)/h`): one real forward and one
//! real inverse transform. The divergence-free scheme's velocity is the
//! continuous curl of `ψ` interpolated with the box-averaged kernel,
//! `U(X) = ∇⊥ Σᵢⱼ ψᵢⱼ φ̃(xᵢ − X) φ̃(yⱼ − Y) + ū` (Bao, Donev, Griffith,
//! McQueen & Peskin 2017, J. Comput. Phys. 347; [`crate::numerics::delta::PairWeights`]).
//!
//! Modes with `s = 0` other than the mean (`kx = nx/2` with `ky ∈ {0, ny/2}`
//! and `kx = 0, ky = ny/2` on even grids) are checkerboards that `ψ` cannot
//! represent; the tests use odd grids, which have none.

use crate::numerics::fft::Fft2;
use crate::numerics::fluid::centred_symbol;
use crate::numerics::grid::Grid;
use num_complex::Complex64;

/// Workspace of the stream function: the plan, the vorticity, the spectrum,
/// `1/|s|²` per mode and `ψ` itself, for one grid. No allocation after
/// [`StreamFunction::new`].
#[derive(Debug)]
pub struct StreamFunction {
    grid: Grid,
    fft: Fft2,
    /// `1/|s|²` per half-spectrum mode (`kx·ny + ky`, `kx ∈ [0, nx/2]`),
    /// zero where `s = 0`, divided by `nx·ny` (the transforms' scale).
    inv_s2: Vec<f64>,
    spec: Vec<Complex64>,
    omega: Vec<f64>,
    psi: Vec<f64>,
    mean: [f64; 2],
}

impl StreamFunction {
    /// Plans the stream function of velocities on `grid`.
    pub fn new(grid: Grid) -> Self {
        let fft = Fft2::new(grid.nx, grid.ny);
        let (nkx, ny) = (fft.nkx(), grid.ny);
        let scale = 1.0 / grid.len() as f64;
        let mut inv_s2 = vec![0.0; nkx * ny];
        for kx in 0..nkx {
            let sx = centred_symbol(kx, grid.nx, grid.hx);
            for ky in 0..ny {
                let sy = centred_symbol(ky, ny, grid.hy);
                let s2 = sx * sx + sy * sy;
                inv_s2[kx * ny + ky] = if s2 > 0.0 { scale / s2 } else { 0.0 };
            }
        }
        StreamFunction {
            spec: fft.make_spectrum(),
            fft,
            inv_s2,
            omega: vec![0.0; grid.len()],
            psi: vec![0.0; grid.len()],
            mean: [0.0; 2],
            grid,
        }
    }

    /// Computes `ψ` (cm²/s) and the mean velocity (cm/s) of `(u, v)` (cm/s,
    /// grid order): the vorticity pass, one forward and one inverse real
    /// transform.
    pub fn compute(&mut self, u: &[f64], v: &[f64]) {
        let g = &self.grid;
        let (nx, ny) = (g.nx, g.ny);
        assert!(
            u.len() == g.len() && v.len() == g.len(),
            "one value per node"
        );
        let (ax, ay) = (0.5 / g.hx, 0.5 / g.hy);
        let (mut su, mut sv) = (0.0, 0.0);
        for j in 0..ny {
            let (jp, jm) = ((j + 1) % ny * nx, (j + ny - 1) % ny * nx);
            let row = j * nx;
            for i in 0..nx {
                let (ip, im) = (
                    if i + 1 == nx { 0 } else { i + 1 },
                    if i == 0 { nx - 1 } else { i - 1 },
                );
                self.omega[row + i] =
                    ax * (v[row + ip] - v[row + im]) - ay * (u[jp + i] - u[jm + i]);
                su += u[row + i];
                sv += v[row + i];
            }
        }
        let n = g.len() as f64;
        self.mean = [su / n, sv / n];
        self.fft.forward(&self.omega, &mut self.spec);
        for (c, &k) in self.spec.iter_mut().zip(&self.inv_s2) {
            *c *= k;
        }
        self.fft.inverse(&mut self.spec, &mut self.psi);
    }

    /// `ψ` of the last [`StreamFunction::compute`] (cm²/s, grid order, zero mean).
    pub fn psi(&self) -> &[f64] {
        &self.psi
    }

    /// Mean velocity `(ū, v̄)` of the last [`StreamFunction::compute`] (cm/s).
    pub fn mean(&self) -> [f64; 2] {
        self.mean
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::fluid::FluidSolver;

    /// A projected random field is the discrete curl of its `ψ` plus its
    /// mean, except in the checkerboard modes `D₀` does not see (removed
    /// here by projecting a field without them: nx, ny odd).
    #[test]
    fn discrete_curl_of_psi_returns_the_projected_field() {
        for (nx, ny) in [(33, 17), (15, 21)] {
            let grid = Grid::new(nx, ny, 1.0, 1.3);
            let mut u: Vec<f64> = (0..grid.len())
                .map(|k| ((k * 7919) % 101) as f64 / 101.0)
                .collect();
            let mut v: Vec<f64> = (0..grid.len())
                .map(|k| ((k * 104729) % 97) as f64 / 97.0)
                .collect();
            let mut fluid = FluidSolver::new(grid, 1.0, 0.01, 1e-3);
            fluid.project(&mut u, &mut v);
            let mut sf = StreamFunction::new(grid);
            sf.compute(&u, &v);
            let (psi, mean) = (sf.psi(), sf.mean());
            let mut worst: f64 = 0.0;
            for j in 0..ny {
                for i in 0..nx {
                    let k = j * nx + i;
                    let dy = (psi[(j + 1) % ny * nx + i] - psi[(j + ny - 1) % ny * nx + i])
                        / (2.0 * grid.hy);
                    let dx = (psi[j * nx + (i + 1) % nx] - psi[j * nx + (i + nx - 1) % nx])
                        / (2.0 * grid.hx);
                    worst = worst
                        .max((u[k] - mean[0] - dy).abs())
                        .max((v[k] - mean[1] + dx).abs());
                }
            }
            assert!(worst < 1e-12, "{nx}×{ny}: curl ψ differs by {worst:e}");
        }
    }
}
