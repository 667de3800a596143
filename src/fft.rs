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
//! components) go through one complex 2D transform of `u + i v` (full
//! spectrum `kx ∈ [0, nx)`), split by Hermitian symmetry where the modes are
//! used: the same flops as two real transforms, and no split or merge
//! passes. [`Fft2::forward_complex`] / [`Fft2::inverse_complex`] do it over
//! the whole array (rows, transpose, columns); the fluid solver does the
//! same transforms in L1-sized pieces with [`Fft2::rows_complex`] (a block
//! of rows) and [`Fft2::columns_complex`] (a strip of columns), which give
//! the same numbers bit for bit.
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
    /// Half spectra along x, row-major `j·nkx + kx`.
    rows_a: Vec<Complex64>,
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
            row: vec![0.0; nx],
            scratch: vec![ZERO; scratch_len],
        }
    }

    /// A second handle on the same plans with its own scratch buffers, for
    /// another thread (allocates; call once per thread).
    pub fn fork(&self) -> Self {
        Fft2 {
            r2c: Arc::clone(&self.r2c),
            c2r: Arc::clone(&self.c2r),
            fwd_x: Arc::clone(&self.fwd_x),
            inv_x: Arc::clone(&self.inv_x),
            fwd_y: Arc::clone(&self.fwd_y),
            inv_y: Arc::clone(&self.inv_y),
            rows_a: vec![ZERO; self.rows_a.len()],
            row: vec![0.0; self.row.len()],
            scratch: vec![ZERO; self.scratch.len()],
            ..*self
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
        transpose_tiled(&self.rows_a, spec, nkx, ny);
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
        transpose_tiled(spec, &mut self.rows_a, ny, nkx);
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

    /// Forward 2D transform of a complex field `z` (grid order `j·nx + i`;
    /// destroyed) into `spec`, the full spectrum in layout `kx·ny + ky` with
    /// `kx ∈ [0, nx)`.
    ///
    /// For the velocity pair `z = u + i v` this is one complex transform
    /// instead of two real ones, and `Û, V̂` follow from
    /// `Z_k` and `Z_{−k}` by Hermitian symmetry (`Û_k = (Z_k + Z̄_{−k})/2`,
    /// `V̂_k = (Z_k − Z̄_{−k})/2i`).
    pub fn forward_complex(&mut self, z: &mut [Complex64], spec: &mut [Complex64]) {
        let (nx, ny) = (self.nx, self.ny);
        assert!(z.len() == nx * ny && spec.len() == nx * ny);
        self.fwd_x.process_with_scratch(z, &mut self.scratch);
        transpose_tiled(z, spec, nx, ny);
        self.fwd_y.process_with_scratch(spec, &mut self.scratch);
    }

    /// Forward (or, with `inverse`, unnormalised inverse) complex transforms
    /// along x of the consecutive rows of length `nx` in `rows`, in place:
    /// the first half of [`Fft2::forward_complex`] for a block of rows.
    pub fn rows_complex(&mut self, rows: &mut [Complex64], inverse: bool) {
        assert_eq!(rows.len() % self.nx, 0);
        let plan = if inverse { &self.inv_x } else { &self.fwd_x };
        plan.process_with_scratch(rows, &mut self.scratch);
    }

    /// Forward (or unnormalised inverse) complex transforms along y of the
    /// consecutive columns of length `ny` in `cols` (each column contiguous),
    /// in place: the second half of [`Fft2::forward_complex`] for a strip of
    /// columns.
    pub fn columns_complex(&mut self, cols: &mut [Complex64], inverse: bool) {
        assert_eq!(cols.len() % self.ny, 0);
        let plan = if inverse { &self.inv_y } else { &self.fwd_y };
        plan.process_with_scratch(cols, &mut self.scratch);
    }

    /// Inverse of [`Fft2::forward_complex`], unnormalised:
    /// `inverse_complex(forward_complex(z)) = nx·ny·z`. `spec` is destroyed.
    pub fn inverse_complex(&mut self, spec: &mut [Complex64], z: &mut [Complex64]) {
        let (nx, ny) = (self.nx, self.ny);
        assert!(z.len() == nx * ny && spec.len() == nx * ny);
        self.inv_y.process_with_scratch(spec, &mut self.scratch);
        transpose_tiled(spec, z, ny, nx);
        self.inv_x.process_with_scratch(z, &mut self.scratch);
    }
}

/// Out-of-place transpose of a `height × width` row-major matrix into the
/// `width × height` one (`output[c·height + r] = input[r·width + c]`), in
/// 8 × 8 tiles written column by column (each output run of eight is one
/// 128-byte stretch): measured 25 % faster than the `transpose` crate for
/// the 128 × 64 spectra here.
pub fn transpose_tiled(input: &[Complex64], output: &mut [Complex64], width: usize, height: usize) {
    assert!(input.len() == width * height && output.len() == width * height);
    const T: usize = 8;
    let (wt, ht) = (width - width % T, height - height % T);
    for r0 in (0..ht).step_by(T) {
        for c0 in (0..wt).step_by(T) {
            for c in 0..T {
                let o = (c0 + c) * height + r0;
                for (r, out) in output[o..o + T].iter_mut().enumerate() {
                    *out = input[(r0 + r) * width + c0 + c];
                }
            }
        }
    }
    // Ragged edges (sizes that are not multiples of the tile).
    for r in 0..height {
        let c_start = if r < ht { wt } else { 0 };
        for c in c_start..width {
            output[c * height + r] = input[r * width + c];
        }
    }
}
