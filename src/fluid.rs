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
    /// `w = u + i v` packed (grid order), then the new velocity.
    z: Vec<Complex64>,
    /// Full spectrum of `z`, layout `kx·ny + ky`, `kx ∈ [0, nx)`.
    spec: Vec<Complex64>,
    /// `(s·ŵ)/|s|²` of the last step (half spectrum, `kx ∈ [0, nx/2]`),
    /// for the pressure.
    spec_p: Vec<Complex64>,
    /// Scratch half spectrum for the pressure transform.
    spec_tmp: Vec<Complex64>,
    /// `sin(2πkx/nx)/hx` for `kx ∈ [0, nx/2]`, exact zero at 0 and Nyquist.
    sym_x: Vec<f64>,
    /// `sin(2πky/ny)/hy` for `ky ∈ [0, ny)`, exact zero at 0 and Nyquist.
    sym_y: Vec<f64>,
    /// `1/|s|²` per mode of the half spectrum (`kx·ny + ky`), 0 where
    /// `s = 0` (those modes are not projected).
    inv_s2: Vec<f64>,
    /// `1 / ((1 + μΔtλ/ρ)·nx·ny)` per mode of the half spectrum.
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
        let mut inv_s2 = vec![0.0; nkx * ny];
        for kx in 0..nkx {
            let lx = laplacian_symbol(kx, nx, grid.hx);
            for ky in 0..ny {
                let ly = laplacian_symbol(ky, ny, grid.hy);
                inv_denom[kx * ny + ky] = 1.0 / ((1.0 + nu_dt * (lx + ly)) * norm);
                let s2 = sym_x[kx] * sym_x[kx] + sym_y[ky] * sym_y[ky];
                inv_s2[kx * ny + ky] = if s2 > 0.0 { 1.0 / s2 } else { 0.0 };
            }
        }
        FluidSolver {
            grid,
            rho,
            dt,
            advect: true,
            z: vec![Complex64::new(0.0, 0.0); nx * ny],
            spec: vec![Complex64::new(0.0, 0.0); nx * ny],
            spec_p: fft.make_spectrum(),
            spec_tmp: fft.make_spectrum(),
            fft,
            sym_x,
            sym_y,
            inv_s2,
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
    /// (dyn/cm³): `w = u + Δt(F/ρ − S(u))` packed as `w_u + i w_v`, one
    /// forward and one inverse complex 2D FFT (the two pairs of real
    /// transforms), projection and implicit viscosity per mode. No allocation.
    pub fn step(&mut self, u: &mut [f64], v: &mut [f64], fx: &[f64], fy: &[f64]) {
        let dt = self.dt;
        let dt_rho = dt / self.rho;
        let z = &mut self.z;
        if self.advect {
            advection_with(&self.grid, &self.xp, &self.xm, u, v, |k, su, sv| {
                z[k] = Complex64::new(
                    u[k] + dt_rho * fx[k] - dt * su,
                    v[k] + dt_rho * fy[k] - dt * sv,
                );
            });
        } else {
            for k in 0..u.len() {
                z[k] = Complex64::new(u[k] + dt_rho * fx[k], v[k] + dt_rho * fy[k]);
            }
        }
        self.transform(true, u, v);
    }

    /// Projects `(u, v)` onto the discretely divergence-free fields
    /// (`D₀·u = 0`) without any time stepping.
    pub fn project(&mut self, u: &mut [f64], v: &mut [f64]) {
        for (z, (&a, &b)) in self.z.iter_mut().zip(u.iter().zip(v.iter())) {
            *z = Complex64::new(a, b);
        }
        self.transform(false, u, v);
    }

    /// Forward transform of `self.z`, projection (and viscosity), inverse,
    /// unpacked into `(u, v)`.
    fn transform(&mut self, diffuse: bool, u: &mut [f64], v: &mut [f64]) {
        self.fft.forward_complex(&mut self.z, &mut self.spec);
        self.project_and_diffuse(diffuse);
        self.fft.inverse_complex(&mut self.spec, &mut self.z);
        for ((z, a), b) in self.z.iter().zip(u.iter_mut()).zip(v.iter_mut()) {
            *a = z.re;
            *b = z.im;
        }
    }

    /// Per mode pair `(k, −k)` of the packed spectrum `Z = Û + i V̂`:
    /// `Û = (Z_k + Z̄_{−k})/2`, `V̂ = (Z_k − Z̄_{−k})/2i`, projected with
    /// `d = (s·ŵ)/|s|²` (where `s ≠ 0`), scaled by the viscous factor, and
    /// packed back (`Z_{−k} = conj(Û) + i conj(V̂)`). `d` of the half
    /// spectrum is kept for [`FluidSolver::pressure`].
    fn project_and_diffuse(&mut self, diffuse: bool) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let norm = 1.0 / (self.grid.len() as f64);
        let sym_y = &self.sym_y[..];
        for (kx, &sx) in self.sym_x.iter().enumerate() {
            let h = kx * ny..(kx + 1) * ny;
            let (inv_s2, inv_denom) = (&self.inv_s2[h.clone()], &self.inv_denom[h.clone()]);
            let dp = &mut self.spec_p[h];
            let mx = (nx - kx) % nx;
            let factor = |ky: usize| if diffuse { inv_denom[ky] } else { norm };
            if mx == kx {
                // Self-conjugate column (kx = 0, or the Nyquist column): the
                // pairs (ky, ny − ky) lie within it.
                let col = &mut self.spec[kx * ny..(kx + 1) * ny];
                for ky in 0..ny / 2 + 1 {
                    let my = (ny - ky) % ny;
                    let (a, b, d) =
                        mode_pair(col[ky], col[my], sx, sym_y[ky], inv_s2[ky], factor(ky));
                    col[ky] = a;
                    col[my] = b;
                    dp[ky] = d;
                    // d₋ₖ = (s₋ₖ·ŵ₋ₖ)/|s|² = −conj(dₖ): s is odd, ŵ Hermitian.
                    dp[my] = -d.conj();
                }
            } else {
                // Column kx pairs with column nx − kx (> kx): row ky with
                // row (ny − ky) mod ny.
                let (lo, hi) = self.spec.split_at_mut(mx * ny);
                let (ca, cb) = (&mut lo[kx * ny..(kx + 1) * ny], &mut hi[..ny]);
                let (a, b, d) = mode_pair(ca[0], cb[0], sx, sym_y[0], inv_s2[0], factor(0));
                (ca[0], cb[0], dp[0]) = (a, b, d);
                let pairs = ca[1..]
                    .iter_mut()
                    .zip(cb[1..].iter_mut().rev())
                    .zip(dp[1..].iter_mut())
                    .zip(sym_y[1..].iter().zip(&inv_s2[1..]))
                    .zip(&inv_denom[1..]);
                for ((((za, zb), dk), (&sy, &is2)), &fd) in pairs {
                    let f = if diffuse { fd } else { norm };
                    (*za, *zb, *dk) = mode_pair(*za, *zb, sx, sy, is2, f);
                }
            }
        }
    }

    /// The pressure of the last step (dyn/cm², zero mean) into `p`:
    /// the part the projection removed is `(Δt/ρ) i s p̂`, so
    /// `p̂ = −i (ρ/Δt) (s·ŵ)/|s|²`. One inverse FFT; call at output times only.
    pub fn pressure(&mut self, p: &mut [f64]) {
        let scale = self.rho / self.dt / self.grid.len() as f64;
        for (dst, d) in self.spec_tmp.iter_mut().zip(&self.spec_p) {
            *dst = Complex64::new(d.im, -d.re) * scale;
        }
        self.fft.inverse(&mut self.spec_tmp, p);
    }
}

/// One mode pair of the packed velocity spectrum: from `Z_k = za`,
/// `Z_{−k} = zb` returns the projected, viscously scaled `(Z_k, Z_{−k})`
/// and `d = (s·ŵ)/|s|²` (`inv_s2 = 1/|s|²`, or 0 where `s = 0`).
#[inline(always)]
fn mode_pair(
    za: Complex64,
    zb: Complex64,
    sx: f64,
    sy: f64,
    inv_s2: f64,
    f: f64,
) -> (Complex64, Complex64, Complex64) {
    // Û = (Z_k + Z̄_{−k})/2,  V̂ = (Z_k − Z̄_{−k})/(2i)
    let uh = Complex64::new(0.5 * (za.re + zb.re), 0.5 * (za.im - zb.im));
    let vh = Complex64::new(0.5 * (za.im + zb.im), -0.5 * (za.re - zb.re));
    let d = (uh * sx + vh * sy) * inv_s2;
    let (uh, vh) = ((uh - d * sx) * f, (vh - d * sy) * f);
    (
        Complex64::new(uh.re - vh.im, uh.im + vh.re),
        Complex64::new(uh.re + vh.im, vh.re - uh.im),
        d,
    )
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
    advection_with(grid, xp, xm, u, v, |k, a, b| {
        su[k] = a;
        sv[k] = b;
    });
}

/// [`advection`] handing `(k, S_u, S_v)` of every node `k` to `emit`, so the
/// fluid step writes `w` in the same pass.
#[inline(always)]
fn advection_with(
    grid: &Grid,
    xp: &[usize],
    xm: &[usize],
    u: &[f64],
    v: &[f64],
    mut emit: impl FnMut(usize, f64, f64),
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
        for i in [0, nx - 1] {
            let (e, w) = (xp[i], xm[i]);
            let (a, b) = point(
                cx, cy, uc[i], vc[i], uc[e], uc[w], un[i], us[i], vc[e], vc[w], vn[i], vs[i],
            );
            emit(r + i, a, b);
        }
        for i in 1..nx - 1 {
            let (a, b) = point(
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
            emit(r + i, a, b);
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
