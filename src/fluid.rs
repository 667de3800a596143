//! Incompressible Navier–Stokes on the periodic grid (paper Eqs. 1–2, §3 step 5).
//!
//! Peskin's first-order scheme (Peskin 2002, §8), as the paper uses:
//!
//! ```text
//! ρ [ (uⁿ⁺¹ − uⁿ)/Δt + S(uⁿ) ] = −D₀pⁿ⁺¹ + μ L uⁿ⁺¹ + Fⁿ,     D₀·uⁿ⁺¹ = 0,
//! S(u) = ½ [ (u·D₀)u + D₀·(u u) ]          (skew-symmetric, explicit)
//! ```
//!
//! with `D₀` the centred difference `(φᵢ₊₁ − φᵢ₋₁)/2h` and `L` the five-point
//! Laplacian; viscosity is implicit (backward Euler), so the viscous limit
//! `Δt < h²ρ/4μ` does not apply. In Fourier space with `w = uⁿ + Δt(F/ρ − S)`,
//!
//! ```text
//! ûⁿ⁺¹ = P(ŵ) / (1 + (μΔt/ρ)·λ(k)),   P(ŵ) = ŵ − s (s·ŵ)/|s|²,
//! s = (sin(2πkx/nx)/hx, sin(2πky/ny)/hy),   λ = 4sin²(πkx/nx)/hx² + 4sin²(πky/ny)/hy²
//! ```
//!
//! `i·s` is the symbol of `D₀`. Where `s` vanishes, at `kx ∈ {0, nx/2}` and
//! `ky ∈ {0, ny/2}` (the mean and the Nyquist modes of even grids), `D₀` does
//! not see the mode: the pressure cannot act and the mode is left unprojected,
//! which keeps `D₀·uⁿ⁺¹ = 0` exactly. The mean mode evolves by the net force
//! alone. Those symbols are set to exact zeros rather than `sin(π) ≈ 1e-16`.
//!
//! Units: CGS. `u, v` in cm/s, force density `F` in dyn/cm³, `ρ` in g/cm³,
//! `μ` in g/(cm·s), pressure in dyn/cm².

use crate::fft::Fft2;
use crate::grid::Grid;
use num_complex::Complex64;

/// The workspace of the fluid step: FFT plans, spectra, scratch and the
/// precomputed mode factors for one `(grid, ρ, μ, Δt)`.
#[derive(Debug)]
pub struct FluidSolver {
    grid: Grid,
    rho: f64,
    dt: f64,
    /// Advect momentum (Navier–Stokes) or not (unsteady Stokes).
    advect: bool,
    fft: Fft2,
    spec_u: Vec<Complex64>,
    spec_v: Vec<Complex64>,
    /// `(s·ŵ)/|s|²` of the last step, for the pressure.
    spec_p: Vec<Complex64>,
    wu: Vec<f64>,
    wv: Vec<f64>,
    /// `sin(2πkx/nx)/hx` for `kx ∈ [0, nx/2]`, exact zero at 0 and Nyquist.
    sym_x: Vec<f64>,
    /// `sin(2πky/ny)/hy` for `ky ∈ [0, ny)`, exact zero at 0 and Nyquist.
    sym_y: Vec<f64>,
    /// `1 / ((1 + μΔtλ/ρ)·nx·ny)` per mode, layout `kx·ny + ky`.
    inv_denom: Vec<f64>,
    xp: Vec<usize>,
    xm: Vec<usize>,
}

/// Centred-difference symbol `sin(2πk/n)/h`, exactly zero where it vanishes.
fn centred_symbol(k: usize, n: usize, h: f64) -> f64 {
    if k == 0 || 2 * k == n {
        0.0
    } else {
        (2.0 * std::f64::consts::PI * k as f64 / n as f64).sin() / h
    }
}

/// Eigenvalue of `−∂²` for the three-point Laplacian: `4 sin²(πk/n)/h²`.
fn laplacian_symbol(k: usize, n: usize, h: f64) -> f64 {
    let s = (std::f64::consts::PI * k as f64 / n as f64).sin();
    4.0 * s * s / (h * h)
}

impl FluidSolver {
    /// Plans the solver for `grid`, density `rho` (g/cm³), viscosity `mu`
    /// (g/(cm·s)) and time step `dt` (s).
    pub fn new(grid: Grid, rho: f64, mu: f64, dt: f64) -> Self {
        let (nx, ny) = (grid.nx, grid.ny);
        let fft = Fft2::new(nx, ny);
        let nkx = fft.nkx();
        let sym_x: Vec<f64> = (0..nkx).map(|k| centred_symbol(k, nx, grid.hx)).collect();
        let sym_y: Vec<f64> = (0..ny).map(|k| centred_symbol(k, ny, grid.hy)).collect();
        let nu_dt = mu * dt / rho;
        let norm = (nx * ny) as f64;
        let mut inv_denom = vec![0.0; nkx * ny];
        for kx in 0..nkx {
            let lx = laplacian_symbol(kx, nx, grid.hx);
            for ky in 0..ny {
                let ly = laplacian_symbol(ky, ny, grid.hy);
                inv_denom[kx * ny + ky] = 1.0 / ((1.0 + nu_dt * (lx + ly)) * norm);
            }
        }
        FluidSolver {
            grid,
            rho,
            dt,
            advect: true,
            spec_u: fft.make_spectrum(),
            spec_v: fft.make_spectrum(),
            spec_p: fft.make_spectrum(),
            fft,
            wu: vec![0.0; nx * ny],
            wv: vec![0.0; nx * ny],
            sym_x,
            sym_y,
            inv_denom,
            xp: (0..nx).map(|i| (i + 1) % nx).collect(),
            xm: (0..nx).map(|i| (i + nx - 1) % nx).collect(),
        }
    }

    /// Switches the explicit advection term on (default) or off (Stokes).
    pub fn set_advection(&mut self, on: bool) {
        self.advect = on;
    }

    /// The grid this solver was planned for.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Advances `(u, v)` (cm/s) one step under the force density `(fx, fy)`
    /// (dyn/cm³). Two forward and two inverse 2D FFTs; no allocation.
    pub fn step(&mut self, u: &mut [f64], v: &mut [f64], fx: &[f64], fy: &[f64]) {
        let dt = self.dt;
        let dt_rho = dt / self.rho;
        if self.advect {
            advection(
                &self.grid,
                &self.xp,
                &self.xm,
                u,
                v,
                &mut self.wu,
                &mut self.wv,
            );
            for k in 0..u.len() {
                self.wu[k] = u[k] + dt_rho * fx[k] - dt * self.wu[k];
                self.wv[k] = v[k] + dt_rho * fy[k] - dt * self.wv[k];
            }
        } else {
            for k in 0..u.len() {
                self.wu[k] = u[k] + dt_rho * fx[k];
                self.wv[k] = v[k] + dt_rho * fy[k];
            }
        }
        self.fft
            .forward_pair(&self.wu, &self.wv, &mut self.spec_u, &mut self.spec_v);
        self.project_and_diffuse(true);
        self.fft
            .inverse_pair(&mut self.spec_u, &mut self.spec_v, u, v);
    }

    /// Projects `(u, v)` onto the discretely divergence-free fields
    /// (`D₀·u = 0`) without any time stepping.
    pub fn project(&mut self, u: &mut [f64], v: &mut [f64]) {
        self.fft
            .forward_pair(u, v, &mut self.spec_u, &mut self.spec_v);
        self.project_and_diffuse(false);
        self.fft
            .inverse_pair(&mut self.spec_u, &mut self.spec_v, u, v);
    }

    fn project_and_diffuse(&mut self, diffuse: bool) {
        let ny = self.grid.ny;
        let norm = 1.0 / (self.grid.len() as f64);
        for (kx, &sx) in self.sym_x.iter().enumerate() {
            let base = kx * ny;
            for (ky, &sy) in self.sym_y.iter().enumerate() {
                let m = base + ky;
                let mut a = self.spec_u[m];
                let mut b = self.spec_v[m];
                let s2 = sx * sx + sy * sy;
                let mut d = Complex64::new(0.0, 0.0);
                if s2 > 0.0 {
                    d = (a * sx + b * sy) / s2;
                    a -= d * sx;
                    b -= d * sy;
                }
                self.spec_p[m] = d;
                let f = if diffuse { self.inv_denom[m] } else { norm };
                self.spec_u[m] = a * f;
                self.spec_v[m] = b * f;
            }
        }
    }

    /// The pressure of the last step (dyn/cm², zero mean) into `p`:
    /// the part the projection removed is `(Δt/ρ) i s p̂`, so
    /// `p̂ = −i (ρ/Δt) (s·ŵ)/|s|²`. One inverse FFT; call at output times only.
    pub fn pressure(&mut self, p: &mut [f64]) {
        let scale = self.rho / self.dt / self.grid.len() as f64;
        for (dst, d) in self.spec_u.iter_mut().zip(&self.spec_p) {
            *dst = Complex64::new(d.im, -d.re) * scale;
        }
        self.fft.inverse(&mut self.spec_u, p);
    }
}

/// The skew-symmetric advection term `S(u) = ½[(u·D₀)u + D₀·(uu)]`
/// (cm/s²) of the velocity `(u, v)`, written into `(su, sv)`.
///
/// `xp[i] = (i+1) mod nx`, `xm[i] = (i−1) mod nx`.
pub fn advection(
    grid: &Grid,
    xp: &[usize],
    xm: &[usize],
    u: &[f64],
    v: &[f64],
    su: &mut [f64],
    sv: &mut [f64],
) {
    let (nx, ny) = (grid.nx, grid.ny);
    let cx = 0.25 / grid.hx; // ½ · 1/(2h)
    let cy = 0.25 / grid.hy;
    // ½[u D0x u + v D0y u + D0x(uu) + D0y(vu)],  ½[u D0x v + v D0y v + D0x(uv) + D0y(vv)]
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn point(
        cx: f64,
        cy: f64,
        uk: f64,
        vk: f64,
        ue: f64,
        uw: f64,
        un: f64,
        us: f64,
        ve: f64,
        vw: f64,
        vn: f64,
        vs: f64,
    ) -> (f64, f64) {
        (
            cx * (uk * (ue - uw) + (ue * ue - uw * uw))
                + cy * (vk * (un - us) + (vn * un - vs * us)),
            cx * (uk * (ve - vw) + (ue * ve - uw * vw))
                + cy * (vk * (vn - vs) + (vn * vn - vs * vs)),
        )
    }
    for j in 0..ny {
        let r = j * nx;
        let rn = ((j + 1) % ny) * nx;
        let rs = ((j + ny - 1) % ny) * nx;
        let (uc, un, us) = (&u[r..r + nx], &u[rn..rn + nx], &u[rs..rs + nx]);
        let (vc, vn, vs) = (&v[r..r + nx], &v[rn..rn + nx], &v[rs..rs + nx]);
        let (ou, ov) = (&mut su[r..r + nx], &mut sv[r..r + nx]);
        for i in [0, nx - 1] {
            let (e, w) = (xp[i], xm[i]);
            (ou[i], ov[i]) = point(
                cx, cy, uc[i], vc[i], uc[e], uc[w], un[i], us[i], vc[e], vc[w], vn[i], vs[i],
            );
        }
        for i in 1..nx - 1 {
            (ou[i], ov[i]) = point(
                cx,
                cy,
                uc[i],
                vc[i],
                uc[i + 1],
                uc[i - 1],
                un[i],
                us[i],
                vc[i + 1],
                vc[i - 1],
                vn[i],
                vs[i],
            );
        }
    }
}

/// Centred-difference divergence `D₀·u` (1/s) into `out`.
pub fn divergence(grid: &Grid, u: &[f64], v: &[f64], out: &mut [f64]) {
    let (nx, ny) = (grid.nx, grid.ny);
    let (cx, cy) = (0.5 / grid.hx, 0.5 / grid.hy);
    for j in 0..ny {
        let r = j * nx;
        let rn = ((j + 1) % ny) * nx;
        let rs = ((j + ny - 1) % ny) * nx;
        for i in 0..nx {
            let e = r + (i + 1) % nx;
            let w = r + (i + nx - 1) % nx;
            out[r + i] = cx * (u[e] - u[w]) + cy * (v[rn + i] - v[rs + i]);
        }
    }
}

/// Index helpers for [`advection`]: `(xp, xm)` neighbour tables along x.
pub fn neighbour_tables(nx: usize) -> (Vec<usize>, Vec<usize>) {
    (
        (0..nx).map(|i| (i + 1) % nx).collect(),
        (0..nx).map(|i| (i + nx - 1) % nx).collect(),
    )
}
