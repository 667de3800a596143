//! A small two-dimensional real FFT: `realfft` along x, `rustfft` along y.
//!
//! The spectrum of an `nx × ny` real field (grid order `j·nx + i`) holds the
//! non-negative x wavenumbers `kx ∈ [0, nx/2]` and all y wavenumbers
//! `ky ∈ [0, ny)` (`ky > ny/2` are the negative ones). It is stored
//! **column-major in kx**: mode `(kx, ky)` is at `kx·ny + ky`, so that the
//! y transforms run over contiguous memory. Transforms are unnormalised:
//! `inverse(forward(f)) = nx·ny·f`.
//!
//! Two real fields that are always transformed together (the velocity
//! components) go through [`Fft2::forward_pair`] / [`Fft2::inverse_pair`],
//! which transform `u + i v` along x with one complex FFT per row and split
//! the result by Hermitian symmetry (`Û_k = (Z_k + Z̄_{−k})/2`,
//! `V̂_k = (Z_k − Z̄_{−k})/2i`): the same spectra, for 60 % of the cost of two
//! real transforms along x on this machine (see `docs/PERFORMANCE.md`).
//!
//! Plans and all scratch buffers are built once in [`Fft2::new`]; no
//! transform allocates.

use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// Planned forward/inverse 2D real FFT of a fixed size.
pub struct Fft2 {
    nx: usize,
    ny: usize,
    nkx: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fwd_x: Arc<dyn Fft<f64>>,
    inv_x: Arc<dyn Fft<f64>>,
    fwd_y: Arc<dyn Fft<f64>>,
    inv_y: Arc<dyn Fft<f64>>,
    /// Half spectra along x, row-major `j·nkx + kx` (two of them).
    rows_a: Vec<Complex64>,
    rows_b: Vec<Complex64>,
    /// Full complex rows `u + i v`, `j·nx + i`.
    packed: Vec<Complex64>,
    row: Vec<f64>,
    scratch: Vec<Complex64>,
}

impl std::fmt::Debug for Fft2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Fft2({}×{})", self.nx, self.ny)
    }
}

impl Fft2 {
    /// Plans the transforms for an `nx × ny` grid.
    pub fn new(nx: usize, ny: usize) -> Self {
        let mut rp = RealFftPlanner::<f64>::new();
        let r2c = rp.plan_fft_forward(nx);
        let c2r = rp.plan_fft_inverse(nx);
        let mut cp = FftPlanner::<f64>::new();
        let fwd_x = cp.plan_fft_forward(nx);
        let inv_x = cp.plan_fft_inverse(nx);
        let fwd_y = cp.plan_fft_forward(ny);
        let inv_y = cp.plan_fft_inverse(ny);
        let nkx = nx / 2 + 1;
        let scratch_len = [
            r2c.get_scratch_len(),
            c2r.get_scratch_len(),
            fwd_x.get_inplace_scratch_len(),
            inv_x.get_inplace_scratch_len(),
            fwd_y.get_inplace_scratch_len(),
            inv_y.get_inplace_scratch_len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0);
        Fft2 {
            nx,
            ny,
            nkx,
            r2c,
            c2r,
            fwd_x,
            inv_x,
            fwd_y,
            inv_y,
            rows_a: vec![ZERO; nkx * ny],
            rows_b: vec![ZERO; nkx * ny],
            packed: vec![ZERO; nx * ny],
            row: vec![0.0; nx],
            scratch: vec![ZERO; scratch_len],
        }
    }

    /// Number of non-negative x wavenumbers, `nx/2 + 1`.
    pub fn nkx(&self) -> usize {
        self.nkx
    }

    /// Length of a spectrum buffer, `(nx/2 + 1)·ny`.
    pub fn spectrum_len(&self) -> usize {
        self.nkx * self.ny
    }

    /// A zeroed spectrum buffer of the right length (allocates; call once).
    pub fn make_spectrum(&self) -> Vec<Complex64> {
        vec![ZERO; self.spectrum_len()]
    }

    /// Forward transform of one real field (grid order) into `spec`
    /// (layout `kx·ny + ky`).
    pub fn forward(&mut self, field: &[f64], spec: &mut [Complex64]) {
        let (nx, ny, nkx) = (self.nx, self.ny, self.nkx);
        assert_eq!(field.len(), nx * ny);
        assert_eq!(spec.len(), nkx * ny);
        for j in 0..ny {
            self.row.copy_from_slice(&field[j * nx..(j + 1) * nx]);
            self.r2c
                .process_with_scratch(
                    &mut self.row,
                    &mut self.rows_a[j * nkx..(j + 1) * nkx],
                    &mut self.scratch,
                )
                .expect("buffer sizes fixed at planning");
        }
        transpose::transpose(&self.rows_a, spec, nkx, ny);
        self.fwd_y.process_with_scratch(spec, &mut self.scratch);
    }

    /// Inverse transform of `spec` (destroyed) into one real field,
    /// unnormalised.
    ///
    /// The imaginary parts of the self-conjugate x modes (kx = 0 and, for even
    /// nx, kx = nx/2) are dropped, which is exact for the spectrum of a real
    /// field and projects round-off otherwise.
    pub fn inverse(&mut self, spec: &mut [Complex64], field: &mut [f64]) {
        let (nx, ny, nkx) = (self.nx, self.ny, self.nkx);
        assert_eq!(field.len(), nx * ny);
        assert_eq!(spec.len(), nkx * ny);
        self.inv_y.process_with_scratch(spec, &mut self.scratch);
        transpose::transpose(spec, &mut self.rows_a, ny, nkx);
        for j in 0..ny {
            let r = &mut self.rows_a[j * nkx..(j + 1) * nkx];
            r[0].im = 0.0;
            if nx % 2 == 0 {
                r[nkx - 1].im = 0.0;
            }
            self.c2r
                .process_with_scratch(r, &mut self.row, &mut self.scratch)
                .expect("self-conjugate modes made real above");
            field[j * nx..(j + 1) * nx].copy_from_slice(&self.row);
        }
    }

    /// Forward transforms of two real fields at once (`u + i v` along x).
    /// Gives the same spectra as two calls of [`Fft2::forward`].
    pub fn forward_pair(
        &mut self,
        u: &[f64],
        v: &[f64],
        su: &mut [Complex64],
        sv: &mut [Complex64],
    ) {
        let (nx, ny, nkx) = (self.nx, self.ny, self.nkx);
        assert!(u.len() == nx * ny && v.len() == nx * ny);
        assert!(su.len() == nkx * ny && sv.len() == nkx * ny);
        for ((z, &a), &b) in self.packed.iter_mut().zip(u).zip(v) {
            *z = Complex64::new(a, b);
        }
        self.fwd_x
            .process_with_scratch(&mut self.packed, &mut self.scratch);
        for j in 0..ny {
            let z = &self.packed[j * nx..(j + 1) * nx];
            let ra = &mut self.rows_a[j * nkx..(j + 1) * nkx];
            let rb = &mut self.rows_b[j * nkx..(j + 1) * nkx];
            for k in 0..nkx {
                let zk = z[k];
                let zm = z[if k == 0 { 0 } else { nx - k }].conj();
                // Û = (Z_k + Z̄_{−k})/2,  V̂ = (Z_k − Z̄_{−k})/(2i)
                ra[k] = (zk + zm) * 0.5;
                let d = zk - zm;
                rb[k] = Complex64::new(0.5 * d.im, -0.5 * d.re);
            }
        }
        transpose::transpose(&self.rows_a, su, nkx, ny);
        transpose::transpose(&self.rows_b, sv, nkx, ny);
        self.fwd_y.process_with_scratch(su, &mut self.scratch);
        self.fwd_y.process_with_scratch(sv, &mut self.scratch);
    }

    /// Inverse transforms of two spectra (destroyed) at once, unnormalised;
    /// the same fields as two calls of [`Fft2::inverse`].
    pub fn inverse_pair(
        &mut self,
        su: &mut [Complex64],
        sv: &mut [Complex64],
        u: &mut [f64],
        v: &mut [f64],
    ) {
        let (nx, ny, nkx) = (self.nx, self.ny, self.nkx);
        assert!(u.len() == nx * ny && v.len() == nx * ny);
        assert!(su.len() == nkx * ny && sv.len() == nkx * ny);
        self.inv_y.process_with_scratch(su, &mut self.scratch);
        self.inv_y.process_with_scratch(sv, &mut self.scratch);
        transpose::transpose(su, &mut self.rows_a, ny, nkx);
        transpose::transpose(sv, &mut self.rows_b, ny, nkx);
        let nyq = (nx % 2 == 0).then_some(nkx - 1);
        for j in 0..ny {
            let ra = &mut self.rows_a[j * nkx..(j + 1) * nkx];
            let rb = &mut self.rows_b[j * nkx..(j + 1) * nkx];
            ra[0].im = 0.0;
            rb[0].im = 0.0;
            if let Some(q) = nyq {
                ra[q].im = 0.0;
                rb[q].im = 0.0;
            }
            let z = &mut self.packed[j * nx..(j + 1) * nx];
            for k in 0..nkx {
                // Z_k = Û_k + i V̂_k
                z[k] = Complex64::new(ra[k].re - rb[k].im, ra[k].im + rb[k].re);
            }
            for k in nkx..nx {
                // Z_k = conj(Û_{N−k}) + i conj(V̂_{N−k})
                let (a, b) = (ra[nx - k], rb[nx - k]);
                z[k] = Complex64::new(a.re + b.im, -a.im + b.re);
            }
        }
        self.inv_x
            .process_with_scratch(&mut self.packed, &mut self.scratch);
        for ((z, a), b) in self.packed.iter().zip(u.iter_mut()).zip(v.iter_mut()) {
            *a = z.re;
            *b = z.im;
        }
    }
}
