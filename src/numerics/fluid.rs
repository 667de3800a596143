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
//! The serial step works in L1-sized pieces: blocks of rows along x, strips
//! of columns along y. Where the CPU has AVX-512, `ny = 64` and `nx` is a
//! multiple of 8, the packed field's rows are padded (stride `nx + 4`) and
//! the columns are transformed in place, four at a time, with the mode
//! pairs projected along rows ([`Fft2::columns_strided`],
//! [`Fft2::rows_strided`]); the rows of `w` with advection are computed in
//! AVX-512 registers. All of these do `rustfft`'s and the scalar code's
//! operations in the same order, so the numbers are the same bit for bit
//! (tested against the whole-array reference step). [`FluidSolver::set_threads`] splits the same work
//! over a [`Pool`] of threads in three fork–join phases: rows (advection,
//! `w`, x transforms), columns (y transforms, projection, inverse y
//! transforms, in a column-major copy), rows again (copy back, inverse x
//! transforms, unpacking). Every row, column and mode gets the same
//! operations either way, so the threaded step gives the serial step's
//! numbers bit for bit (tested); it is faster from about 256×128 on.
//!
//! Units: CGS. `u, v` in cm/s, force density `F` in dyn/cm³, `ρ` in g/cm³,
//! `μ` in g/(cm·s), pressure in dyn/cm².

use crate::numerics::fft::Fft2;
use crate::numerics::grid::Grid;
use crate::numerics::pool::{Pool, MAX_THREADS};
use crate::numerics::simd::Backend;
use num_complex::Complex64;

/// The workspace of the fluid step: FFT plans, the packed field and its
/// strip buffers, the pressure's half spectrum and the precomputed mode
/// factors for one `(grid, ρ, μ, Δt)`.
#[derive(Debug)]
pub struct FluidSolver {
    grid: Grid,
    rho: f64,
    dt: f64,
    /// Advect momentum (Navier–Stokes) or not (unsteady Stokes).
    advect: bool,
    fft: Fft2,
    /// `w = u + i v` packed (row `j` from `j·stride`, node `(i, j)` at
    /// `j·stride + i`), transformed in place: along x (rows), then along y
    /// column strip by column strip, and back.
    z: Vec<Complex64>,
    /// Row stride of `z`: `nx`, or `nx + 4` for the in-place column
    /// transforms (a row length of a large power of two would put a
    /// column's 64 rows into a few cache sets).
    stride: usize,
    /// The serial step transforms columns in place in `z`
    /// ([`Fft2::columns_strided`]; `ny = 64`, `nx` a multiple of 8, AVX-512)
    /// instead of copying strips out and back.
    in_place: bool,
    /// A strip of columns of `z` and the strip of their mirror columns
    /// `nx − kx`, each column contiguous (`c·ny + j`); `strip_a` also takes
    /// the self-conjugate columns one at a time.
    strip_a: Vec<Complex64>,
    strip_b: Vec<Complex64>,
    /// The strips: first column and width, covering `kx ∈ [1, ⌈nx/2⌉)`.
    strips: Vec<(usize, usize)>,
    /// Rows per block of the x transforms (one block in L1).
    block_rows: usize,
    /// `(s·ŵ)/|s|²` of the last step (half spectrum, `kx ∈ [0, nx/2]`),
    /// for the pressure.
    spec_p: Vec<Complex64>,
    /// Scratch half spectrum for the pressure transform.
    spec_tmp: Vec<Complex64>,
    /// The per-mode factors of the projection and viscosity.
    modes: ModeTables,
    xp: Vec<usize>,
    xm: Vec<usize>,
    /// One row of `S(u)` (cm/s²), scratch of the advection pass.
    row_su: Vec<f64>,
    row_sv: Vec<f64>,
    /// The workspace of the threaded step; `None`: the serial step.
    par: Option<Parallel>,
}

/// Centred-difference symbol `sin(2πk/n)/h`, exactly zero where it vanishes.
pub(crate) fn centred_symbol(k: usize, n: usize, h: f64) -> f64 {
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
        Self::with_backend(grid, rho, mu, dt, Backend::from_env())
    }

    /// [`FluidSolver::new`] with the vector kernels of `backend` (the same
    /// numbers, bit for bit, with any backend).
    pub fn with_backend(grid: Grid, rho: f64, mu: f64, dt: f64, backend: Backend) -> Self {
        let (nx, ny) = (grid.nx, grid.ny);
        let fft = Fft2::with_backend(nx, ny, backend);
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
        // Strips of up to 16 columns, fewer on tall grids (about 2048 modes,
        // 32 KB, per strip, one column at least): of 8, 16 and 32 columns,
        // 16 measured fastest at 128×64.
        let width = (2048 / ny).clamp(1, 16);
        let paired_end = nx.div_ceil(2);
        let strips: Vec<(usize, usize)> = (1..paired_end)
            .step_by(width)
            .map(|a| (a, width.min(paired_end - a)))
            .collect();
        let zero = Complex64::new(0.0, 0.0);
        let in_place = fft.has_strided_columns() && nx % 8 == 0;
        let stride = if in_place { nx + 4 } else { nx };
        // Row-major copies (`ky·nkx + kx`) of the mode tables for the
        // in-place path, which runs along rows.
        let row_major = |t: &[f64]| -> Vec<f64> {
            if !in_place {
                return Vec::new();
            }
            let mut r = vec![0.0; t.len()];
            for kx in 0..nkx {
                for ky in 0..ny {
                    r[ky * nkx + kx] = t[kx * ny + ky];
                }
            }
            r
        };
        let (inv_s2_rows, inv_denom_rows) = (row_major(&inv_s2), row_major(&inv_denom));
        FluidSolver {
            grid,
            rho,
            dt,
            advect: true,
            z: vec![zero; stride * ny],
            stride,
            in_place,
            strip_a: vec![zero; width * ny],
            strip_b: vec![zero; width * ny],
            strips,
            block_rows: (1024 / nx).clamp(1, ny),
            spec_p: fft.make_spectrum(),
            spec_tmp: fft.make_spectrum(),
            fft,
            modes: ModeTables {
                ny,
                nkx,
                norm: 1.0 / norm,
                sym_x,
                sym_y,
                inv_s2,
                inv_denom,
                inv_s2_rows,
                inv_denom_rows,
            },
            xp: (0..nx).map(|i| (i + 1) % nx).collect(),
            xm: (0..nx).map(|i| (i + nx - 1) % nx).collect(),
            row_su: vec![0.0; nx],
            row_sv: vec![0.0; nx],
            par: None,
        }
    }

    /// Runs the step on `threads` threads (1: the serial step, the
    /// default). The threaded step does the same transforms and the same
    /// arithmetic on every row, column and mode, so the results are bit for
    /// bit those of the serial step; it pays off on large grids only (see
    /// docs/PERFORMANCE.md). Allocates the per-thread workspace.
    pub fn set_threads(&mut self, threads: usize) {
        // The threaded step works on unpadded rows.
        let nx = self.grid.nx;
        let stride = if threads > 1 || !self.in_place {
            nx
        } else {
            nx + 4
        };
        if stride != self.stride {
            let zero = Complex64::new(0.0, 0.0);
            let mut z = vec![zero; stride * self.grid.ny];
            for (a, b) in z.chunks_mut(stride).zip(self.z.chunks(self.stride)) {
                a[..nx].copy_from_slice(&b[..nx]);
            }
            (self.z, self.stride) = (z, stride);
        }
        self.par = (threads > 1).then(|| Parallel::new(self, threads));
    }

    /// Threads of the step.
    pub fn threads(&self) -> usize {
        self.par.as_ref().map_or(1, |p| p.shares.len())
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
    /// transforms), projection and implicit viscosity per mode. The force
    /// density comes as `f[k] = (fx[k], fy[k])`, as the model spreads it.
    /// No allocation.
    pub fn step(&mut self, u: &mut [f64], v: &mut [f64], f: &[[f64; 2]]) {
        self.step_with(u, v, f);
    }

    /// [`FluidSolver::step`], and each node's force density, once read, is
    /// reset to `(g[k], 0)` (`g` the body force along x, dyn/cm³): the start
    /// of the next step's spreading, written while the row is in L1 instead
    /// of in a pass of its own. The same velocities bit for bit.
    pub fn step_refill(&mut self, u: &mut [f64], v: &mut [f64], f: &mut [[f64; 2]], g: &[f64]) {
        assert_eq!(f.len(), g.len(), "one body force per node");
        self.step_with(u, v, Refill { f, g });
    }

    fn step_with<R: ForceRows>(&mut self, u: &mut [f64], v: &mut [f64], f: R) {
        // Taken out for the step (it borrows the solver); a panic inside
        // leaves the solver serial, with its fields half done anyway.
        if let Some(mut par) = self.par.take() {
            par.step(self, u, v, Some(f), true);
            self.par = Some(par);
            return;
        }
        self.serial(u, v, Some(f), self.advect, true);
    }

    /// The serial step (`f` given, `diffuse`) or projection (`f = None`, no
    /// viscosity): `w` row by row, each block of rows transformed along x
    /// while in L1, then [`FluidSolver::transform`].
    fn serial<R: ForceRows>(
        &mut self,
        u: &mut [f64],
        v: &mut [f64],
        f: Option<R>,
        advect: bool,
        diffuse: bool,
    ) {
        let input = RowsInput {
            grid: &self.grid,
            xp: &self.xp,
            xm: &self.xm,
            u,
            v,
            dt: self.dt,
            dt_rho: self.dt / self.rho,
            block_rows: self.block_rows,
            stride: self.stride,
            advect,
        };
        let (su, sv) = (&mut self.row_su, &mut self.row_sv);
        let all = 0..self.grid.ny;
        w_rows(&input, all, &mut self.z, f, &mut self.fft, su, sv);
        self.transform(diffuse, u, v);
    }

    /// The velocity of the last [`FluidSolver::step`] or
    /// [`FluidSolver::project`] packed as `(u, v)` per node (cm/s): node
    /// `(i, j)` at `j·`[`FluidSolver::row_stride`]` + i`, the same numbers
    /// as the `u, v` it wrote (the entries past `nx` in a row are scratch).
    pub fn packed_velocity(&self) -> &[[f64; 2]] {
        complex_as_pairs(&self.z)
    }

    /// Row stride of [`FluidSolver::packed_velocity`]: `nx`, or a little
    /// more where the columns are transformed in place.
    pub fn row_stride(&self) -> usize {
        self.stride
    }

    /// Projects `(u, v)` onto the discretely divergence-free fields
    /// (`D₀·u = 0`) without any time stepping.
    pub fn project(&mut self, u: &mut [f64], v: &mut [f64]) {
        if let Some(mut par) = self.par.take() {
            par.step::<&[[f64; 2]]>(self, u, v, None, false);
            self.par = Some(par);
            return;
        }
        self.serial::<&[[f64; 2]]>(u, v, None, false, false);
    }

    /// From `z` transformed along x: the y transforms, projection (and
    /// viscosity) and inverse y transforms strip by strip, then the inverse x
    /// transforms block by block, unpacked into `(u, v)`. The same
    /// transforms, in the same order per row and column, as
    /// [`Fft2::forward_complex`] and [`Fft2::inverse_complex`].
    fn transform(&mut self, diffuse: bool, u: &mut [f64], v: &mut [f64]) {
        if self.stride != self.grid.nx {
            self.transform_in_place(diffuse, u, v);
            return;
        }
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        // The self-conjugate columns kx = 0 (and nx/2 for even nx).
        let selfs = [Some(0), (nx % 2 == 0).then_some(nx / 2)];
        for kx in selfs.into_iter().flatten() {
            let col = &mut self.strip_a[..ny];
            gather_columns(&self.z, nx, kx, col);
            self.fft.columns_complex(col, false);
            let dp = &mut self.spec_p[kx * ny..(kx + 1) * ny];
            self.modes.self_column(kx, col, dp, diffuse);
            self.fft.columns_complex(col, true);
            scatter_columns(col, nx, kx, &mut self.z);
        }
        // Column kx with column nx − kx: strip [a, a + w) with the mirror
        // strip [nx − a − w + 1, nx − a + 1), in which the partner of
        // column a + c is column w − 1 − c. The two never overlap.
        for &(a, w) in &self.strips {
            let m0 = nx + 1 - a - w;
            let (sa, sb) = (&mut self.strip_a[..w * ny], &mut self.strip_b[..w * ny]);
            gather_columns(&self.z, nx, a, sa);
            gather_columns(&self.z, nx, m0, sb);
            self.fft.columns_complex(sa, false);
            self.fft.columns_complex(sb, false);
            for c in 0..w {
                let kx = a + c;
                let ca = &mut sa[c * ny..(c + 1) * ny];
                let cb = &mut sb[(w - 1 - c) * ny..(w - c) * ny];
                let dp = &mut self.spec_p[kx * ny..(kx + 1) * ny];
                self.modes.column_pair(kx, ca, cb, dp, diffuse);
            }
            self.fft.columns_complex(sa, true);
            self.fft.columns_complex(sb, true);
            scatter_columns(sa, nx, a, &mut self.z);
            scatter_columns(sb, nx, m0, &mut self.z);
        }
        let block = self.block_rows * nx;
        for (b, zb) in self.z.chunks_mut(block).enumerate() {
            self.fft.rows_complex(zb, true);
            let o = b * block;
            let (ub, vb) = (&mut u[o..o + zb.len()], &mut v[o..o + zb.len()]);
            for (z, a) in zb.iter().zip(ub.iter_mut()) {
                *a = z.re;
            }
            for (z, c) in zb.iter().zip(vb.iter_mut()) {
                *c = z.im;
            }
        }
    }

    /// [`FluidSolver::transform`] with the columns transformed in place in
    /// the padded `z`, four at a time: the left groups `L_g = [4g, 4g + 4)`
    /// and the right groups `R_g = [nx − 4g − 4, nx − 4g)` go forward in
    /// step `g`; the modes of `L_g` are projected with their partners
    /// `nx − kx` (in `R_g`, and `R_{g−1}` for `kx = 4g`); `L_g` goes back at
    /// once and `R_{g−1}` in step `g`, the first step in which all its
    /// partners are projected. Three groups (12 KB) are live at a time.
    fn transform_in_place(&mut self, diffuse: bool, u: &mut [f64], v: &mut [f64]) {
        let (nx, ny, st) = (self.grid.nx, self.grid.ny, self.stride);
        let groups = nx / 8;
        let (z, fft, modes, dp) = (&mut self.z, &mut self.fft, &self.modes, &mut self.spec_p);
        let col = &mut self.strip_a[..ny];
        for g in 0..=groups {
            if g < groups {
                let l = 4 * g;
                fft.columns_strided(z, st, l, false);
                fft.columns_strided(z, st, nx - l - 4, false);
                modes.row_group(z, st, l, dp, diffuse);
                // The self-conjugate columns: 0 (in L_0) and nx/2 (the first
                // of the last right group).
                let selfs = [(g == 0).then_some(0), (g + 1 == groups).then_some(nx / 2)];
                for kx in selfs.into_iter().flatten() {
                    for (j, c) in col.iter_mut().enumerate() {
                        *c = z[j * st + kx];
                    }
                    modes.self_column(kx, col, &mut dp[kx * ny..(kx + 1) * ny], diffuse);
                    for (j, c) in col.iter().enumerate() {
                        z[j * st + kx] = *c;
                    }
                }
                fft.columns_strided(z, st, l, true);
            }
            if g > 0 {
                fft.columns_strided(z, st, nx - 4 * g, true);
            }
        }
        for j0 in (0..ny).step_by(4) {
            let rows = j0..(j0 + 4).min(ny);
            fft.rows_strided(z, st, rows.clone(), true);
            for j in rows {
                let zr = &z[j * st..j * st + nx];
                let (ur, vr) = (&mut u[j * nx..(j + 1) * nx], &mut v[j * nx..(j + 1) * nx]);
                for (z, a) in zr.iter().zip(ur.iter_mut()) {
                    *a = z.re;
                }
                for (z, c) in zr.iter().zip(vr.iter_mut()) {
                    *c = z.im;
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

/// What the first row phase reads: the velocity, its neighbour tables and
/// the step's constants.
struct RowsInput<'a> {
    grid: &'a Grid,
    xp: &'a [usize],
    xm: &'a [usize],
    u: &'a [f64],
    v: &'a [f64],
    dt: f64,
    dt_rho: f64,
    block_rows: usize,
    /// Row stride of `z` (`nx`: blocks of rows are transformed together;
    /// more: row by row).
    stride: usize,
    advect: bool,
}

/// The first row phase for the rows `rows` (whole blocks of rows; `z` and
/// `f` hold just those rows): `w = u + Δt(F/ρ − S(u))` with advection,
/// `u + ΔtF/ρ` without, `u` alone for a projection (`f = None`), packed as
/// `w_u + i w_v`, each block of rows transformed along x while in L1. The
/// serial step calls it for all rows, the threaded step for each share.
#[allow(clippy::too_many_arguments)]
fn w_rows<R: ForceRows>(
    inp: &RowsInput,
    rows: std::ops::Range<usize>,
    z: &mut [Complex64],
    f: Option<R>,
    fft: &mut Fft2,
    su: &mut [f64],
    sv: &mut [f64],
) {
    let (nx, ny, br, st) = (inp.grid.nx, inp.grid.ny, inp.block_rows, inp.stride);
    let (u, v, dt, dt_rho) = (inp.u, inp.v, inp.dt, inp.dt_rho);
    let j0 = rows.start;
    // Rows of z are transformed in blocks of `br` (4 in the padded z:
    // [`Fft2::rows_strided`] takes four rows at a time).
    let br = if st == nx { br } else { 4 };
    match f {
        Some(mut f) if inp.advect => {
            advection_rows(inp.grid, inp.xp, inp.xm, u, v, rows, su, sv, |j, su, sv| {
                let (h, o, oz) = (j * nx..(j + 1) * nx, (j - j0) * nx, (j - j0) * st);
                let zr = &mut z[oz..oz + nx];
                let (ur, vr) = (&u[h.clone()], &v[h]);
                let fr = f.get(o..o + nx);
                for i in 0..nx {
                    zr[i] = Complex64::new(
                        ur[i] + dt_rho * fr[i][0] - dt * su[i],
                        vr[i] + dt_rho * fr[i][1] - dt * sv[i],
                    );
                }
                f.done(o..o + nx);
                if (j + 1) % br == 0 || j + 1 == ny {
                    let first = j - j % br - j0;
                    fft.rows_strided(z, st, first..j + 1 - j0, false);
                }
            });
        }
        mut f => {
            let n_rows = rows.len();
            for r0 in (0..n_rows).step_by(br) {
                let nb = br.min(n_rows - r0);
                for r in r0..r0 + nb {
                    let (l, o) = (r * nx, (j0 + r) * nx);
                    let zr = &mut z[r * st..r * st + nx];
                    match &mut f {
                        Some(f) => {
                            let fr = f.get(l..l + nx);
                            for (k, zk) in zr.iter_mut().enumerate() {
                                let (fk, k) = (fr[k], o + k);
                                *zk = Complex64::new(u[k] + dt_rho * fk[0], v[k] + dt_rho * fk[1]);
                            }
                            f.done(l..l + nx);
                        }
                        None => {
                            for (k, zk) in zr.iter_mut().enumerate() {
                                *zk = Complex64::new(u[o + k], v[o + k]);
                            }
                        }
                    }
                }
                fft.rows_strided(z, st, r0..r0 + nb, false);
            }
        }
    }
}

/// The force density as the fluid step reads it, row by row: borrowed
/// ([`FluidSolver::step`]), or borrowed and reset to the body force once
/// read ([`FluidSolver::step_refill`]). Indices are local to the piece.
trait ForceRows: Send + Sized {
    /// Nodes `k` of the force density.
    fn get(&self, k: std::ops::Range<usize>) -> &[[f64; 2]];
    /// Nodes `k` have been read.
    fn done(&mut self, k: std::ops::Range<usize>);
    /// The first `n` nodes and the rest, for the threads' shares.
    fn split(self, n: usize) -> (Self, Self);
}

impl ForceRows for &[[f64; 2]] {
    #[inline(always)]
    fn get(&self, k: std::ops::Range<usize>) -> &[[f64; 2]] {
        &self[k]
    }
    #[inline(always)]
    fn done(&mut self, _: std::ops::Range<usize>) {}
    fn split(self, n: usize) -> (Self, Self) {
        self.split_at(n)
    }
}

/// The force density `f` and the body force `g` it is reset to once read.
struct Refill<'a> {
    f: &'a mut [[f64; 2]],
    g: &'a [f64],
}

impl ForceRows for Refill<'_> {
    #[inline(always)]
    fn get(&self, k: std::ops::Range<usize>) -> &[[f64; 2]] {
        &self.f[k]
    }
    #[inline(always)]
    fn done(&mut self, k: std::ops::Range<usize>) {
        for (x, &g) in self.f[k.clone()].iter_mut().zip(&self.g[k]) {
            *x = [g, 0.0];
        }
    }
    fn split(self, n: usize) -> (Self, Self) {
        let ((f0, f1), (g0, g1)) = (self.f.split_at_mut(n), self.g.split_at(n));
        (Refill { f: f0, g: g0 }, Refill { f: f1, g: g1 })
    }
}

/// One thread's share of the threaded step.
#[derive(Debug)]
struct Share {
    /// Rows `[j0, j1)` of the two row phases (whole blocks of rows).
    rows: (usize, usize),
    /// Takes the self-conjugate column 0 (the first share) and the Nyquist
    /// column `nx/2` of even grids (the last share).
    col0: bool,
    nyquist: bool,
    /// Its strips (indices into `FluidSolver::strips`).
    strips: std::ops::Range<usize>,
    /// Its region of `Parallel::zt` and its columns `kx` of the pressure's
    /// half spectrum.
    zt: (usize, usize),
    kx: (usize, usize),
    fft: Fft2,
    row_su: Vec<f64>,
    row_sv: Vec<f64>,
}

/// The workspace of the threaded step: each share of rows, then of columns,
/// goes to a thread of its own. The columns are copied whole into `zt`
/// (column-major, share after share) and transformed, projected and
/// transformed back there; the rows then copy them back. The same
/// transforms on the same rows and columns as the serial step.
#[derive(Debug)]
struct Parallel {
    pool: Pool,
    shares: Vec<Share>,
    zt: Vec<Complex64>,
    /// Offset of column `kx` in `zt`.
    col_off: Vec<usize>,
}

impl Parallel {
    fn new(s: &FluidSolver, threads: usize) -> Self {
        let threads = threads.min(MAX_THREADS);
        let (nx, ny) = (s.grid.nx, s.grid.ny);
        let br = s.block_rows;
        let blocks = ny.div_ceil(br);
        let n_strips = s.strips.len();
        let paired_end = nx.div_ceil(2);
        let nkx = nx / 2 + 1;
        let even = nx % 2 == 0;
        let mut col_off = vec![0; nx];
        let mut shares = Vec::with_capacity(threads);
        let mut off = 0;
        for t in 0..threads {
            let (b0, b1) = (t * blocks / threads, (t + 1) * blocks / threads);
            let strips = t * n_strips / threads..(t + 1) * n_strips / threads;
            let (col0, nyquist) = (t == 0, t + 1 == threads && even);
            let start = off;
            if col0 {
                col_off[0] = off;
                off += ny;
            }
            for &(a, w) in &s.strips[strips.clone()] {
                let m0 = nx + 1 - a - w;
                for c in 0..w {
                    col_off[a + c] = off + c * ny;
                    col_off[m0 + c] = off + (w + c) * ny;
                }
                off += 2 * w * ny;
            }
            if nyquist {
                col_off[nx / 2] = off;
                off += ny;
            }
            let k_lo = if t == 0 {
                0
            } else {
                s.strips.get(strips.start).map_or(paired_end, |st| st.0)
            };
            shares.push(Share {
                rows: ((b0 * br).min(ny), (b1 * br).min(ny)),
                col0,
                nyquist,
                strips,
                zt: (start, off),
                kx: (k_lo, 0),
                fft: s.fft.fork(),
                row_su: vec![0.0; nx],
                row_sv: vec![0.0; nx],
            });
        }
        // Each share's columns of the half spectrum end where the next begin.
        for t in 0..threads {
            shares[t].kx.1 = shares.get(t + 1).map_or(nkx, |n| n.kx.0);
        }
        debug_assert_eq!(off, nx * ny);
        Parallel {
            pool: Pool::new(threads),
            shares,
            zt: vec![Complex64::new(0.0, 0.0); nx * ny],
            col_off,
        }
    }

    /// The threaded [`FluidSolver::step`] (`f` given; `advect` as set) or
    /// [`FluidSolver::project`] (`f = None`, no viscosity).
    fn step<R: ForceRows>(
        &mut self,
        s: &mut FluidSolver,
        u: &mut [f64],
        v: &mut [f64],
        f: Option<R>,
        diffuse: bool,
    ) {
        let (nx, ny) = (s.grid.nx, s.grid.ny);
        let (grid, xp, xm) = (&s.grid, &s.xp[..], &s.xm[..]);
        let (dt, dt_rho, br, advect) = (s.dt, s.dt / s.rho, s.block_rows, s.advect);
        // Rows: w, transformed along x.
        {
            let (u, v) = (&*u, &*v);
            let input = RowsInput {
                grid,
                xp,
                xm,
                u,
                v,
                dt,
                dt_rho,
                block_rows: br,
                stride: nx,
                advect,
            };
            // `f` is this share's rows of the force density (local indices).
            let rows = |sh: &mut Share, z: &mut [Complex64], f: Option<R>| {
                let (su, sv) = (&mut sh.row_su, &mut sh.row_sv);
                w_rows(&input, sh.rows.0..sh.rows.1, z, f, &mut sh.fft, su, sv);
            };
            let len = |sh: &Share| (sh.rows.1 - sh.rows.0) * nx;
            fork_join(&mut self.pool, &mut self.shares, len, &mut s.z, f, &rows);
        }
        // Columns: transformed along y, projected, transformed back, in zt.
        {
            let (z, modes, strips) = (&s.z[..], &s.modes, &s.strips[..]);
            let cols = |sh: &mut Share, zt: &mut [Complex64], dp: &mut [Complex64]| {
                let k_lo = sh.kx.0;
                let mut o = 0;
                let single =
                    |fft: &mut Fft2, kx: usize, col: &mut [Complex64], dp: &mut [Complex64]| {
                        gather_columns(z, nx, kx, col);
                        fft.columns_complex(col, false);
                        let d = &mut dp[(kx - k_lo) * ny..(kx - k_lo + 1) * ny];
                        modes.self_column(kx, col, d, diffuse);
                        fft.columns_complex(col, true);
                    };
                if sh.col0 {
                    single(&mut sh.fft, 0, &mut zt[..ny], dp);
                    o += ny;
                }
                for &(a, w) in &strips[sh.strips.clone()] {
                    let m0 = nx + 1 - a - w;
                    let (sa, sb) = zt[o..o + 2 * w * ny].split_at_mut(w * ny);
                    gather_columns(z, nx, a, sa);
                    gather_columns(z, nx, m0, sb);
                    sh.fft.columns_complex(sa, false);
                    sh.fft.columns_complex(sb, false);
                    for c in 0..w {
                        let kx = a + c;
                        let ca = &mut sa[c * ny..(c + 1) * ny];
                        let cb = &mut sb[(w - 1 - c) * ny..(w - c) * ny];
                        let d = &mut dp[(kx - k_lo) * ny..(kx - k_lo + 1) * ny];
                        modes.column_pair(kx, ca, cb, d, diffuse);
                    }
                    sh.fft.columns_complex(sa, true);
                    sh.fft.columns_complex(sb, true);
                    o += 2 * w * ny;
                }
                if sh.nyquist {
                    single(&mut sh.fft, nx / 2, &mut zt[o..o + ny], dp);
                }
            };
            fork_join2(
                &mut self.pool,
                &mut self.shares,
                &mut self.zt,
                &mut s.spec_p,
                ny,
                &cols,
            );
        }
        // Rows: copied back from zt, transformed back along x, unpacked.
        {
            let (zt, col_off) = (&self.zt[..], &self.col_off[..]);
            let back = |sh: &mut Share, z: &mut [Complex64], uv: (&mut [f64], &mut [f64])| {
                let j0 = sh.rows.0;
                let (uc, vc) = uv;
                for (b, zb) in z.chunks_mut(br * nx).enumerate() {
                    let (jb, nb) = (j0 + b * br, zb.len() / nx);
                    for (kx, &off) in col_off.iter().enumerate() {
                        for (r, &x) in zt[off + jb..off + jb + nb].iter().enumerate() {
                            zb[r * nx + kx] = x;
                        }
                    }
                    sh.fft.rows_complex(zb, true);
                    let o = b * br * nx;
                    let (ub, vb) = (&mut uc[o..o + zb.len()], &mut vc[o..o + zb.len()]);
                    for (z, a) in zb.iter().zip(ub.iter_mut()) {
                        *a = z.re;
                    }
                    for (z, c) in zb.iter().zip(vb.iter_mut()) {
                        *c = z.im;
                    }
                }
            };
            fork_join3(&mut self.pool, &mut self.shares, nx, &mut s.z, u, v, &back);
        }
    }
}

/// Per-thread items of one phase, on the stack (no allocation per step).
type Items<T> = [Option<T>; MAX_THREADS];

/// Runs `work` on every share with its own piece of `z` and of the force
/// density `f` (consecutive pieces of `len(share)` elements), share `t` on
/// thread `t` of `pool` (one share per thread); returns when all are done.
fn fork_join<R: ForceRows, F>(
    pool: &mut Pool,
    shares: &mut [Share],
    len: impl Fn(&Share) -> usize,
    z: &mut [Complex64],
    f: Option<R>,
    work: &F,
) where
    F: Fn(&mut Share, &mut [Complex64], Option<R>) + Sync,
{
    type Item<'a, R> = (&'a mut Share, &'a mut [Complex64], Option<R>);
    let mut items: Items<Item<R>> = std::array::from_fn(|_| None);
    let (mut rest, mut rest_f) = (z, f);
    for (sh, item) in shares.iter_mut().zip(items.iter_mut()) {
        let n = len(sh);
        let (mine, r) = std::mem::take(&mut rest).split_at_mut(n);
        rest = r;
        let mine_f = rest_f.take().map(|f| {
            let (a, b) = f.split(n);
            rest_f = Some(b);
            a
        });
        *item = Some((sh, mine, mine_f));
    }
    pool.for_each(&mut items[..pool.threads()], &|item| {
        if let Some((sh, mine, f)) = item.take() {
            work(sh, mine, f);
        }
    });
}

/// [`fork_join`] over each share's region of `zt` and its columns of the
/// half spectrum `dp` (`ny` modes per column).
fn fork_join2<F>(
    pool: &mut Pool,
    shares: &mut [Share],
    zt: &mut [Complex64],
    dp: &mut [Complex64],
    ny: usize,
    work: &F,
) where
    F: Fn(&mut Share, &mut [Complex64], &mut [Complex64]) + Sync,
{
    type Item<'a> = (&'a mut Share, &'a mut [Complex64], &'a mut [Complex64]);
    let mut items: Items<Item> = std::array::from_fn(|_| None);
    let (mut rest, mut rest_dp) = (zt, dp);
    for (sh, item) in shares.iter_mut().zip(items.iter_mut()) {
        let (mine, r) = std::mem::take(&mut rest).split_at_mut(sh.zt.1 - sh.zt.0);
        rest = r;
        let (d, r) = std::mem::take(&mut rest_dp).split_at_mut((sh.kx.1 - sh.kx.0) * ny);
        rest_dp = r;
        *item = Some((sh, mine, d));
    }
    pool.for_each(&mut items[..pool.threads()], &|item| {
        if let Some((sh, mine, d)) = item.take() {
            work(sh, mine, d);
        }
    });
}

/// [`fork_join`] over each share's rows of `z`, `u` and `v`.
fn fork_join3<F>(
    pool: &mut Pool,
    shares: &mut [Share],
    nx: usize,
    z: &mut [Complex64],
    u: &mut [f64],
    v: &mut [f64],
    work: &F,
) where
    F: Fn(&mut Share, &mut [Complex64], (&mut [f64], &mut [f64])) + Sync,
{
    type Item<'a> = (
        &'a mut Share,
        &'a mut [Complex64],
        &'a mut [f64],
        &'a mut [f64],
    );
    let mut items: Items<Item> = std::array::from_fn(|_| None);
    let (mut rz, mut ru, mut rv) = (z, u, v);
    for (sh, item) in shares.iter_mut().zip(items.iter_mut()) {
        let n = (sh.rows.1 - sh.rows.0) * nx;
        let (mz, r) = std::mem::take(&mut rz).split_at_mut(n);
        rz = r;
        let (mu, r) = std::mem::take(&mut ru).split_at_mut(n);
        ru = r;
        let (mv, r) = std::mem::take(&mut rv).split_at_mut(n);
        rv = r;
        *item = Some((sh, mz, mu, mv));
    }
    pool.for_each(&mut items[..pool.threads()], &|item| {
        if let Some((sh, mz, mu, mv)) = item.take() {
            work(sh, mz, (mu, mv));
        }
    });
}

/// The precomputed factors of the projection and implicit viscosity per
/// mode, and the projection of the columns of the packed spectrum.
#[derive(Debug)]
struct ModeTables {
    ny: usize,
    /// `nx/2 + 1`, the columns of the half spectrum.
    nkx: usize,
    /// `1/(nx·ny)`, the factor of the modes when there is no viscous step.
    norm: f64,
    /// `sin(2πkx/nx)/hx` for `kx ∈ [0, nx/2]`, exact zero at 0 and Nyquist.
    sym_x: Vec<f64>,
    /// `sin(2πky/ny)/hy` for `ky ∈ [0, ny)`, exact zero at 0 and Nyquist.
    sym_y: Vec<f64>,
    /// `1/|s|²` per mode of the half spectrum (`kx·ny + ky`), 0 where
    /// `s = 0` (those modes are not projected).
    inv_s2: Vec<f64>,
    /// `1 / ((1 + μΔtλ/ρ)·nx·ny)` per mode of the half spectrum.
    inv_denom: Vec<f64>,
    /// `inv_s2` and `inv_denom` row-major (`ky·nkx + kx`), for
    /// [`ModeTables::row_group`]; empty unless the columns are transformed
    /// in place.
    inv_s2_rows: Vec<f64>,
    inv_denom_rows: Vec<f64>,
}

impl ModeTables {
    /// Per mode pair `(k, −k)` of the packed spectrum `Z = Û + i V̂`:
    /// `Û = (Z_k + Z̄_{−k})/2`, `V̂ = (Z_k − Z̄_{−k})/2i`, projected with
    /// `d = (s·ŵ)/|s|²` (where `s ≠ 0`), scaled by the viscous factor (or
    /// by `1/(nx·ny)` alone without `diffuse`), and packed back
    /// (`Z_{−k} = conj(Û) + i conj(V̂)`); `d` goes to `dp` for
    /// [`FluidSolver::pressure`].
    ///
    /// This one: the self-conjugate column `kx` (0, or the Nyquist column
    /// of even `nx`), whose pairs `(ky, ny − ky)` lie within it.
    fn self_column(&self, kx: usize, col: &mut [Complex64], dp: &mut [Complex64], diffuse: bool) {
        let ny = self.ny;
        let h = kx * ny..(kx + 1) * ny;
        let (inv_s2, inv_denom) = (&self.inv_s2[h.clone()], &self.inv_denom[h]);
        let factor = |ky: usize| if diffuse { inv_denom[ky] } else { self.norm };
        let (sx, sym_y) = (self.sym_x[kx], &self.sym_y[..]);
        for ky in 0..ny / 2 + 1 {
            let my = (ny - ky) % ny;
            let (a, b, d) = mode_pair(col[ky], col[my], sx, sym_y[ky], inv_s2[ky], factor(ky));
            col[ky] = a;
            col[my] = b;
            dp[ky] = d;
            // d₋ₖ = (s₋ₖ·ŵ₋ₖ)/|s|² = −conj(dₖ): s is odd, ŵ Hermitian.
            dp[my] = -d.conj();
        }
    }

    /// As [`ModeTables::self_column`], for column `kx ∈ [1, ⌈nx/2⌉)` in
    /// `ca` and its partner `nx − kx` in `cb`: row `ky` pairs with row
    /// `(ny − ky) mod ny`.
    fn column_pair(
        &self,
        kx: usize,
        ca: &mut [Complex64],
        cb: &mut [Complex64],
        dp: &mut [Complex64],
        diffuse: bool,
    ) {
        let ny = self.ny;
        let (ca, cb, dp) = (&mut ca[..ny], &mut cb[..ny], &mut dp[..ny]);
        let h = kx * ny..(kx + 1) * ny;
        let (inv_s2, inv_denom) = (&self.inv_s2[h.clone()], &self.inv_denom[h]);
        let norm = self.norm;
        let factor = |ky: usize| if diffuse { inv_denom[ky] } else { norm };
        let (sx, sym_y) = (self.sym_x[kx], &self.sym_y[..]);
        let (a, b, d) = mode_pair(ca[0], cb[0], sx, sym_y[0], inv_s2[0], factor(0));
        (ca[0], cb[0], dp[0]) = (a, b, d);
        // Rows 1.. of column kx against rows ny−1.. (reversed) of column
        // nx − kx, four modes at a time.
        let mut ky = 1;
        while ky + LANES <= ny {
            let fk: [f64; LANES] = if diffuse {
                inv_denom[ky..ky + LANES].try_into().expect("LANES")
            } else {
                [norm; LANES]
            };
            let mb = ny + 1 - ky - LANES; // lowest row of the partner block
            let (za, zb) = (&mut ca[ky..ky + LANES], &mut cb[mb..mb + LANES]);
            mode_block(
                za.try_into().expect("LANES"),
                zb.try_into().expect("LANES"),
                (&mut dp[ky..ky + LANES]).try_into().expect("LANES"),
                sx,
                sym_y[ky..ky + LANES].try_into().expect("LANES"),
                inv_s2[ky..ky + LANES].try_into().expect("LANES"),
                fk,
            );
            ky += LANES;
        }
        for ky in ky..ny {
            let my = ny - ky;
            (ca[ky], cb[my], dp[ky]) =
                mode_pair(ca[ky], cb[my], sx, sym_y[ky], inv_s2[ky], factor(ky));
        }
    }
}

impl ModeTables {
    /// The mode pairs of the columns `kx ∈ [l, l + 4)` (`l` a multiple of
    /// 4 below `nx/2`) of the row-major spectrum `z` (row stride `st`) with
    /// their partners `nx − kx`, four modes of a row at a time with
    /// [`mode_block`], the same arithmetic per mode as
    /// [`ModeTables::column_pair`]; the self-conjugate column 0 (in the
    /// group `l = 0`) is left to [`ModeTables::self_column`]. `d` goes to
    /// `dp` (layout `kx·ny + ky`).
    fn row_group(
        &self,
        z: &mut [Complex64],
        st: usize,
        l: usize,
        dp: &mut [Complex64],
        diffuse: bool,
    ) {
        let (ny, nkx) = (self.ny, self.nkx);
        let nx = 2 * (nkx - 1);
        let sx: [f64; LANES] = self.sym_x[l..l + LANES].try_into().expect("LANES");
        #[cfg(target_arch = "x86_64")]
        if l > 0 {
            assert!(l + LANES <= nx / 2 && (ny - 1) * st + nx - l < z.len());
            let rows_len = (ny - 1) * nkx + l + LANES;
            assert!(
                dp.len() >= (l + LANES) * ny
                    && self.inv_s2_rows.len() >= rows_len
                    && self.inv_denom_rows.len() >= rows_len
                    && self.sym_y.len() >= ny
                    && crate::numerics::simd::detected()
            );
            assert!(ny % 2 == 0, "rows go in pairs");
            let denom = diffuse.then_some(&self.inv_denom_rows[..]);
            // SAFETY: this path runs only where `Fft2::has_strided_columns`
            // found AVX-512; the indices are bounded as asserted.
            unsafe { self.row_group_avx512(z, st, l, dp, denom) };
            return;
        }
        // The in-place path runs only on AVX-512 CPUs: here l = 0, the
        // group holding the self-conjugate column 0, mode by mode.
        assert_eq!(l, 0, "row groups beyond the first need AVX-512");
        for ky in 0..ny {
            let my = (ny - ky) % ny;
            let t = ky * nkx + l..ky * nkx + l + LANES;
            let fk: [f64; LANES] = if diffuse {
                self.inv_denom_rows[t.clone()].try_into().expect("LANES")
            } else {
                [self.norm; LANES]
            };
            let inv_s2: [f64; LANES] = self.inv_s2_rows[t].try_into().expect("LANES");
            let sy = self.sym_y[ky];
            // Row ky of the group and the partners' row my, reversed:
            // column nx − l − 3 + m pairs with column l + 3 − m.
            let (a, b) = (ky * st + l, my * st + nx - l - 3);
            let (za, zb) = if a < b {
                let (x, y) = z.split_at_mut(b);
                (&mut x[a..a + LANES], &mut y[..LANES])
            } else {
                let (x, y) = z.split_at_mut(a);
                (&mut y[..LANES], &mut x[b..b + LANES])
            };
            // Lane 0 is column 0, whose partner is itself.
            for c in 1..LANES {
                let (p, q, d) = mode_pair(za[c], zb[LANES - 1 - c], sx[c], sy, inv_s2[c], fk[c]);
                (za[c], zb[LANES - 1 - c], dp[c * ny + ky]) = (p, q, d);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
impl ModeTables {
    /// [`ModeTables::row_group`] for `l > 0`, two rows `ky, ky + 1` of the
    /// group per AVX-512 register ([`mode_block2_avx512`]), without index
    /// checks.
    ///
    /// # Safety
    /// AVX-512F; `ny` even; `z` holds rows `ky·st + [l, l + 4)` and
    /// `ky·st + [nx − l − 3, nx − l + 1)` for all `ky < ny`, `dp` the columns
    /// `< l + 4`, and the row-major tables the modes `(l .. l + 4, ky)`.
    #[target_feature(enable = "avx512f")]
    unsafe fn row_group_avx512(
        &self,
        z: &mut [Complex64],
        st: usize,
        l: usize,
        dp: &mut [Complex64],
        denom: Option<&[f64]>,
    ) {
        let (ny, nkx) = (self.ny, self.nkx);
        let nx = 2 * (nkx - 1);
        let pz = z.as_mut_ptr();
        let sx = self.sym_x.as_ptr().add(l);
        let norm = [self.norm; LANES];
        let pd = dp.as_mut_ptr();
        for ky in (0..ny).step_by(2) {
            // Row ky pairs with (ny − ky) mod ny, row ky + 1 with ny − ky − 1.
            let my = if ky == 0 { 0 } else { ny - ky };
            let t = ky * nkx + l;
            let (f0, f1) = match denom {
                Some(dn) => (dn.as_ptr().add(t), dn.as_ptr().add(t + nkx)),
                None => (norm.as_ptr(), norm.as_ptr()),
            };
            let s2 = self.inv_s2_rows.as_ptr();
            mode_block2_avx512(
                [pz.add(ky * st + l), pz.add((ky + 1) * st + l)],
                [
                    pz.add(my * st + nx - l - 3),
                    pz.add((ny - ky - 1) * st + nx - l - 3),
                ],
                pd.add(l * ny + ky),
                ny,
                sx,
                [
                    *self.sym_y.get_unchecked(ky),
                    *self.sym_y.get_unchecked(ky + 1),
                ],
                [s2.add(t), s2.add(t + nkx)],
                [f0, f1],
            );
        }
    }
}

/// Copies the columns `first ..` of the row-major `z` (rows of `nx`) into
/// `cols`, column after column (`c·ny + j`; `cols.len()/ny` columns), four
/// rows at a time so that each column gets a 64-byte run.
fn gather_columns(z: &[Complex64], nx: usize, first: usize, cols: &mut [Complex64]) {
    let ny = z.len() / nx;
    let w = cols.len() / ny;
    let mut j = 0;
    while j + 4 <= ny {
        let r = |k: usize| &z[(j + k) * nx + first..][..w];
        let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
        for c in 0..w {
            let o = &mut cols[c * ny + j..][..4];
            o.copy_from_slice(&[r0[c], r1[c], r2[c], r3[c]]);
        }
        j += 4;
    }
    for j in j..ny {
        for (c, &x) in z[j * nx + first..][..w].iter().enumerate() {
            cols[c * ny + j] = x;
        }
    }
}

/// The inverse of [`gather_columns`]: writes `cols` back into `z`.
fn scatter_columns(cols: &[Complex64], nx: usize, first: usize, z: &mut [Complex64]) {
    let ny = z.len() / nx;
    let w = cols.len() / ny;
    let mut j = 0;
    while j + 4 <= ny {
        let rows = &mut z[j * nx..(j + 4) * nx];
        let (r0, rest) = rows.split_at_mut(nx);
        let (r1, rest) = rest.split_at_mut(nx);
        let (r2, r3) = rest.split_at_mut(nx);
        let (r0, r1) = (&mut r0[first..first + w], &mut r1[first..first + w]);
        let (r2, r3) = (&mut r2[first..first + w], &mut r3[first..first + w]);
        for c in 0..w {
            let x = &cols[c * ny + j..][..4];
            (r0[c], r1[c], r2[c], r3[c]) = (x[0], x[1], x[2], x[3]);
        }
        j += 4;
    }
    for j in j..ny {
        for (c, x) in z[j * nx + first..][..w].iter_mut().enumerate() {
            *x = cols[c * ny + j];
        }
    }
}

/// `Complex64` is `#[repr(C)] { re, im }` (num-complex guarantees the
/// layout), so a slice of them is a slice of `[re, im]` pairs.
fn complex_as_pairs(z: &[Complex64]) -> &[[f64; 2]] {
    // SAFETY: same size, alignment and field order; the lifetime is kept.
    unsafe { std::slice::from_raw_parts(z.as_ptr().cast::<[f64; 2]>(), z.len()) }
}

/// Modes per block of [`mode_block`].
const LANES: usize = 4;

/// [`mode_pair`] for `LANES` modes at once, written lane by lane on
/// separate real and imaginary parts so that the compiler keeps them in SIMD
/// registers: `za[l]` is `Z_k` of row `ky + l` and pairs with `zb[LANES−1−l]`
/// (the rows `ny − ky − l` of the mirrored column, stored upwards). The
/// arithmetic is that of [`mode_pair`], operation for operation, so the
/// results are bit for bit the same.
#[inline(always)]
fn mode_block(
    za: &mut [Complex64; LANES],
    zb: &mut [Complex64; LANES],
    dk: &mut [Complex64; LANES],
    sx: f64,
    sy: [f64; LANES],
    inv_s2: [f64; LANES],
    f: [f64; LANES],
) {
    let mut o = [[0.0f64; LANES]; 6];
    for l in 0..LANES {
        let (a, b) = (za[l], zb[LANES - 1 - l]);
        let (uhr, uhi) = (0.5 * (a.re + b.re), 0.5 * (a.im - b.im));
        let (vhr, vhi) = (0.5 * (a.im + b.im), -0.5 * (a.re - b.re));
        let dr = (uhr * sx + vhr * sy[l]) * inv_s2[l];
        let di = (uhi * sx + vhi * sy[l]) * inv_s2[l];
        let (uhr, uhi) = ((uhr - dr * sx) * f[l], (uhi - di * sx) * f[l]);
        let (vhr, vhi) = ((vhr - dr * sy[l]) * f[l], (vhi - di * sy[l]) * f[l]);
        o[0][l] = uhr - vhi;
        o[1][l] = uhi + vhr;
        o[2][l] = uhr + vhi;
        o[3][l] = vhr - uhi;
        o[4][l] = dr;
        o[5][l] = di;
    }
    for l in 0..LANES {
        za[l] = Complex64::new(o[0][l], o[1][l]);
        zb[LANES - 1 - l] = Complex64::new(o[2][l], o[3][l]);
        dk[l] = Complex64::new(o[4][l], o[5][l]);
    }
}

/// [`mode_block`] for four modes of each of two rows (`sx` per lane, one
/// `sy` per row) in one AVX-512 register per quantity: the same operations
/// (no fused ones) in the same order per mode, so the same numbers bit for
/// bit; the compiler does not vectorise the row-wise gather of real and
/// imaginary parts by itself. `za[r]` heads the four modes of row r, which
/// pair with the four of `zb[r]` in reverse; `d` of mode (c, r) goes to
/// `dk[c·ny + r]` (the two rows of a column side by side).
///
/// # Safety
/// The CPU must have AVX-512F; the pointers head four modes (tables: four
/// values), `dk` the columns `c < 4` at stride `ny`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
#[allow(clippy::too_many_arguments)]
unsafe fn mode_block2_avx512(
    za: [*mut Complex64; 2],
    zb: [*mut Complex64; 2],
    dk: *mut Complex64,
    ny: usize,
    sx: *const f64,
    sy: [f64; 2],
    inv_s2: [*const f64; 2],
    f: [*const f64; 2],
) {
    use std::arch::x86_64::*;
    // Lane r·4 + c holds mode c of row r.
    let idx = |i: [i64; 8]| _mm512_setr_epi64(i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7]);
    let (a0, a1) = (_mm512_loadu_pd(za[0].cast()), _mm512_loadu_pd(za[1].cast()));
    let (b0, b1) = (_mm512_loadu_pd(zb[0].cast()), _mm512_loadu_pd(zb[1].cast()));
    let ar = _mm512_permutex2var_pd(a0, idx([0, 2, 4, 6, 8, 10, 12, 14]), a1);
    let ai = _mm512_permutex2var_pd(a0, idx([1, 3, 5, 7, 9, 11, 13, 15]), a1);
    let br = _mm512_permutex2var_pd(b0, idx([6, 4, 2, 0, 14, 12, 10, 8]), b1);
    let bi = _mm512_permutex2var_pd(b0, idx([7, 5, 3, 1, 15, 13, 11, 9]), b1);
    let halves = |p: [*const f64; 2]| {
        _mm512_insertf64x4::<1>(
            _mm512_castpd256_pd512(_mm256_loadu_pd(p[0])),
            _mm256_loadu_pd(p[1]),
        )
    };
    let (half, mhalf) = (_mm512_set1_pd(0.5), _mm512_set1_pd(-0.5));
    let sx = halves([sx, sx]);
    let sy = _mm512_insertf64x4::<1>(_mm512_set1_pd(sy[0]), _mm256_set1_pd(sy[1]));
    let (inv_s2, f) = (halves(inv_s2), halves(f));
    let uhr = _mm512_mul_pd(half, _mm512_add_pd(ar, br));
    let uhi = _mm512_mul_pd(half, _mm512_sub_pd(ai, bi));
    let vhr = _mm512_mul_pd(half, _mm512_add_pd(ai, bi));
    let vhi = _mm512_mul_pd(mhalf, _mm512_sub_pd(ar, br));
    let dr = _mm512_mul_pd(
        _mm512_add_pd(_mm512_mul_pd(uhr, sx), _mm512_mul_pd(vhr, sy)),
        inv_s2,
    );
    let di = _mm512_mul_pd(
        _mm512_add_pd(_mm512_mul_pd(uhi, sx), _mm512_mul_pd(vhi, sy)),
        inv_s2,
    );
    let uhr = _mm512_mul_pd(_mm512_sub_pd(uhr, _mm512_mul_pd(dr, sx)), f);
    let uhi = _mm512_mul_pd(_mm512_sub_pd(uhi, _mm512_mul_pd(di, sx)), f);
    let vhr = _mm512_mul_pd(_mm512_sub_pd(vhr, _mm512_mul_pd(dr, sy)), f);
    let vhi = _mm512_mul_pd(_mm512_sub_pd(vhi, _mm512_mul_pd(di, sy)), f);
    let (oar, oai) = (_mm512_sub_pd(uhr, vhi), _mm512_add_pd(uhi, vhr));
    let (obr, obi) = (_mm512_add_pd(uhr, vhi), _mm512_sub_pd(vhr, uhi));
    // Back to (re, im) pairs, the partners' modes in reverse.
    let pairs = |re: __m512d, im: __m512d, i: [i64; 8]| _mm512_permutex2var_pd(re, idx(i), im);
    _mm512_storeu_pd(za[0].cast(), pairs(oar, oai, [0, 8, 1, 9, 2, 10, 3, 11]));
    _mm512_storeu_pd(za[1].cast(), pairs(oar, oai, [4, 12, 5, 13, 6, 14, 7, 15]));
    _mm512_storeu_pd(zb[0].cast(), pairs(obr, obi, [3, 11, 2, 10, 1, 9, 0, 8]));
    _mm512_storeu_pd(zb[1].cast(), pairs(obr, obi, [7, 15, 6, 14, 5, 13, 4, 12]));
    // d of column c, rows ky and ky + 1: (dr, di) of lanes c and 4 + c.
    let d01 = pairs(dr, di, [0, 8, 4, 12, 1, 9, 5, 13]);
    let d23 = pairs(dr, di, [2, 10, 6, 14, 3, 11, 7, 15]);
    let pd = dk.cast::<f64>();
    _mm256_storeu_pd(pd, _mm512_castpd512_pd256(d01));
    _mm256_storeu_pd(pd.add(2 * ny), _mm512_extractf64x4_pd::<1>(d01));
    _mm256_storeu_pd(pd.add(4 * ny), _mm512_castpd512_pd256(d23));
    _mm256_storeu_pd(pd.add(6 * ny), _mm512_extractf64x4_pd::<1>(d23));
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
/// (cm/s²) of the velocity `(u, v)`, written into `(su, sv)` (allocates two
/// row buffers; the fluid step uses its own).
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
    let nx = grid.nx;
    let (mut ru, mut rv) = (vec![0.0; nx], vec![0.0; nx]);
    advection_rows(
        grid,
        xp,
        xm,
        u,
        v,
        0..grid.ny,
        &mut ru,
        &mut rv,
        |j, a, b| {
            su[j * nx..(j + 1) * nx].copy_from_slice(a);
            sv[j * nx..(j + 1) * nx].copy_from_slice(b);
        },
    );
}

/// [`advection`] one row at a time, for the rows `rows`: `S_u, S_v` of row
/// `j` into `su, sv` (length `nx`), then `emit(j, su, sv)`, so the fluid step writes `w` from
/// the row while it is in L1, in a loop over contiguous slices that the
/// compiler vectorises.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn advection_rows(
    grid: &Grid,
    xp: &[usize],
    xm: &[usize],
    u: &[f64],
    v: &[f64],
    rows: std::ops::Range<usize>,
    su: &mut [f64],
    sv: &mut [f64],
    mut emit: impl FnMut(usize, &[f64], &[f64]),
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
    let (su, sv) = (&mut su[..nx], &mut sv[..nx]);
    for j in rows {
        let r = j * nx;
        let rn = ((j + 1) % ny) * nx;
        let rs = ((j + ny - 1) % ny) * nx;
        let (uc, un, us) = (&u[r..r + nx], &u[rn..rn + nx], &u[rs..rs + nx]);
        let (vc, vn, vs) = (&v[r..r + nx], &v[rn..rn + nx], &v[rs..rs + nx]);
        for i in [0, nx - 1] {
            let (e, w) = (xp[i], xm[i]);
            (su[i], sv[i]) = point(
                cx, cy, uc[i], vc[i], uc[e], uc[w], un[i], us[i], vc[e], vc[w], vn[i], vs[i],
            );
        }
        // Interior: the east and west neighbours as shifted slices.
        let m = nx - 2;
        let (ue, uw, uk) = (&uc[2..], &uc[..m], &uc[1..nx - 1]);
        let (ve, vw, vk) = (&vc[2..], &vc[..m], &vc[1..nx - 1]);
        let (un, us, vn, vs) = (
            &un[1..nx - 1],
            &us[1..nx - 1],
            &vn[1..nx - 1],
            &vs[1..nx - 1],
        );
        let (sui, svi) = (&mut su[1..nx - 1], &mut sv[1..nx - 1]);
        for i in 0..m {
            (sui[i], svi[i]) = point(
                cx, cy, uk[i], vk[i], ue[i], uw[i], un[i], us[i], ve[i], vw[i], vn[i], vs[i],
            );
        }
        emit(j, su, sv);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The fluid step the plain way: `w` over the whole grid, the whole-array
    /// complex 2D FFT of [`Fft2::forward_complex`], the projection mode pair
    /// by mode pair with [`mode_pair`] alone (no four-mode blocks),
    /// [`Fft2::inverse_complex`]. The solver's strip-by-strip step must give
    /// the same numbers bit for bit, on even and odd grids.
    fn reference_step(
        s: &mut FluidSolver,
        u: &mut [f64],
        v: &mut [f64],
        f: Option<(&[f64], &[f64])>,
        advect: bool,
    ) {
        let (nx, ny) = (s.grid.nx, s.grid.ny);
        let (dt, dt_rho) = (s.dt, s.dt / s.rho);
        let (mut su, mut sv) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
        if advect {
            advection(&s.grid, &s.xp, &s.xm, u, v, &mut su, &mut sv);
        }
        let mut z: Vec<Complex64> = (0..nx * ny)
            .map(|k| match f {
                None => Complex64::new(u[k], v[k]),
                Some((fx, fy)) if advect => Complex64::new(
                    u[k] + dt_rho * fx[k] - dt * su[k],
                    v[k] + dt_rho * fy[k] - dt * sv[k],
                ),
                Some((fx, fy)) => Complex64::new(u[k] + dt_rho * fx[k], v[k] + dt_rho * fy[k]),
            })
            .collect();
        let mut spec = vec![Complex64::new(0.0, 0.0); nx * ny];
        s.fft.forward_complex(&mut z, &mut spec);
        let m = &s.modes;
        for kx in 0..nx / 2 + 1 {
            let mx = (nx - kx) % nx;
            for ky in 0..ny {
                let my = (ny - ky) % ny;
                if (mx, my) < (kx, ky) || (mx == kx && my < ky) {
                    continue; // visited as the partner
                }
                let i = kx * ny + ky;
                let factor = if f.is_some() { m.inv_denom[i] } else { m.norm };
                let (a, b, _) = mode_pair(
                    spec[i],
                    spec[mx * ny + my],
                    m.sym_x[kx],
                    m.sym_y[ky],
                    m.inv_s2[i],
                    factor,
                );
                spec[i] = a;
                spec[mx * ny + my] = b;
            }
        }
        s.fft.inverse_complex(&mut spec, &mut z);
        for k in 0..nx * ny {
            (u[k], v[k]) = (z[k].re, z[k].im);
        }
    }

    /// The packed velocity at grid index `k = j·nx + i`.
    fn packed_at(s: &FluidSolver, k: usize) -> [f64; 2] {
        let nx = s.grid.nx;
        s.packed_velocity()[(k / nx) * s.row_stride() + k % nx]
    }

    /// Smooth but irregular velocity and force fields for the bit-for-bit
    /// tests: `(u, v, (fx, fy))`.
    fn test_fields(nx: usize, ny: usize) -> (Vec<f64>, Vec<f64>, Vec<[f64; 2]>) {
        let f = |k: usize, c: f64| ((k as f64) * c).sin();
        let u0 = (0..nx * ny).map(|k| 100.0 * f(k, 0.37)).collect();
        let v0 = (0..nx * ny).map(|k| 100.0 * f(k, 0.11)).collect();
        let fp = (0..nx * ny)
            .map(|k| [1e3 * f(k, 0.05), 1e3 * f(k, 0.07)])
            .collect();
        (u0, v0, fp)
    }

    #[test]
    fn refilling_step_gives_the_same_velocity_and_leaves_the_body_force() {
        for (nx, ny) in [(128, 64), (9, 5), (16, 3)] {
            let grid = Grid::new(nx, ny, 80e-4, 40e-4);
            let (u0, v0, fp) = test_fields(nx, ny);
            let g: Vec<f64> = (0..nx * ny).map(|k| 7.0 * (k as f64 * 0.3).sin()).collect();
            for (advect, threads) in [(true, 1), (false, 1), (true, 3), (false, 2)] {
                let mut a = FluidSolver::new(grid, 1.0, 0.01, 1.25e-6);
                let mut b = FluidSolver::new(grid, 1.0, 0.01, 1.25e-6);
                a.set_advection(advect);
                b.set_advection(advect);
                b.set_threads(threads);
                let (mut ua, mut va, mut ub, mut vb) =
                    (u0.clone(), v0.clone(), u0.clone(), v0.clone());
                a.step(&mut ua, &mut va, &fp);
                let mut fb = fp.clone();
                b.step_refill(&mut ub, &mut vb, &mut fb, &g);
                let at = format!("{nx}×{ny}, advection {advect}, {threads} threads");
                assert!(
                    ua.iter().zip(&ub).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "u {at}"
                );
                assert!(
                    va.iter().zip(&vb).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "v {at}"
                );
                assert!(
                    fb.iter().zip(&g).all(|(x, &g)| *x == [g, 0.0]),
                    "refill {at}"
                );
            }
        }
    }

    #[test]
    fn threaded_step_equals_serial_step_bit_for_bit() {
        // Even, odd, short, tall and tiny grids, so that shares may hold no
        // strip at all; two to five threads.
        let grids = [
            (128, 64),
            (9, 5),
            (30, 18),
            (8, 4),
            (7, 6),
            (16, 3),
            (40, 200),
            (2, 8),
            (16, 64),
        ];
        for (nx, ny) in grids {
            let grid = Grid::new(nx, ny, 80e-4, 40e-4);
            let (u0, v0, fp) = test_fields(nx, ny);
            for threads in 2..=5 {
                // Navier–Stokes (0), Stokes (1), projection (2).
                for case in 0..3 {
                    let mut a = FluidSolver::new(grid, 1.0, 0.01, 1.25e-6);
                    let mut b = FluidSolver::new(grid, 1.0, 0.01, 1.25e-6);
                    a.set_advection(case == 0);
                    b.set_advection(case == 0);
                    b.set_threads(threads);
                    assert_eq!(b.threads(), threads);
                    let (mut ua, mut va, mut ub, mut vb) =
                        (u0.clone(), v0.clone(), u0.clone(), v0.clone());
                    let (mut pa, mut pb) = (vec![0.0; nx * ny], vec![0.0; nx * ny]);
                    for _ in 0..3 {
                        if case == 2 {
                            a.project(&mut ua, &mut va);
                            b.project(&mut ub, &mut vb);
                        } else {
                            a.step(&mut ua, &mut va, &fp);
                            b.step(&mut ub, &mut vb, &fp);
                        }
                    }
                    a.pressure(&mut pa);
                    b.pressure(&mut pb);
                    for k in 0..nx * ny {
                        let at = format!("{nx}×{ny}, {threads} threads, case {case}, at {k}");
                        assert_eq!(ua[k].to_bits(), ub[k].to_bits(), "u {at}");
                        assert_eq!(va[k].to_bits(), vb[k].to_bits(), "v {at}");
                        assert_eq!(pa[k].to_bits(), pb[k].to_bits(), "p {at}");
                        let (p, q) = (packed_at(&a, k), packed_at(&b, k));
                        assert_eq!(
                            (p[0].to_bits(), p[1].to_bits()),
                            (q[0].to_bits(), q[1].to_bits())
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn strip_step_equals_whole_array_step_bit_for_bit() {
        // 128×64, 1024×64, 64×64 and 8×64 take the in-place column
        // transforms where the CPU has AVX-512; 12×64 (nx not a multiple
        // of 8) and the others copy strips out.
        let grids = [
            (128, 64),
            (1024, 64),
            (64, 64),
            (8, 64),
            (12, 64),
            (10, 6),
            (11, 5),
            (13, 4),
            (64, 32),
            (9, 5),
            (30, 18),
            (8, 4),
            (7, 6),
            (16, 3),
            (40, 200),
        ];
        for (nx, ny) in grids {
            let grid = Grid::new(nx, ny, 80e-4, 40e-4);
            let (u0, v0, fp) = test_fields(nx, ny);
            let (fx, fy): (Vec<f64>, Vec<f64>) = fp.iter().map(|p| (p[0], p[1])).unzip();
            // Navier–Stokes (0), Stokes (1), projection (2).
            for case in 0..3 {
                let mut a = FluidSolver::new(grid, 1.0, 0.01, 1.25e-6);
                let mut b = FluidSolver::new(grid, 1.0, 0.01, 1.25e-6);
                let in_place = ny == 64 && nx % 8 == 0 && a.fft.has_strided_columns();
                assert_eq!(a.row_stride(), if in_place { nx + 4 } else { nx });
                a.set_advection(case == 0);
                let (mut ua, mut va, mut ub, mut vb) =
                    (u0.clone(), v0.clone(), u0.clone(), v0.clone());
                for _ in 0..3 {
                    if case == 2 {
                        a.project(&mut ua, &mut va);
                    } else {
                        a.step(&mut ua, &mut va, &fp);
                    }
                    let forces = (case != 2).then_some((&fx[..], &fy[..]));
                    reference_step(&mut b, &mut ub, &mut vb, forces, case == 0);
                }
                for k in 0..nx * ny {
                    let at = format!("{nx}×{ny} case {case} at {k}");
                    assert_eq!(ua[k].to_bits(), ub[k].to_bits(), "u {at}");
                    assert_eq!(va[k].to_bits(), vb[k].to_bits(), "v {at}");
                    let p = packed_at(&a, k);
                    assert_eq!(
                        (p[0].to_bits(), p[1].to_bits()),
                        (ua[k].to_bits(), va[k].to_bits())
                    );
                }
            }
        }
    }
}
