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
//! of rows) and [`Fft2::columns_complex`] (a strip of columns), or in place
//! in a row-strided array with [`Fft2::rows_strided`] and
//! [`Fft2::columns_strided`] (AVX-512 kernels for lengths 128 and 64 that
//! copy `rustfft`'s arithmetic), all of which give the same numbers bit for
//! bit.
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
    /// The in-place four-column kernel, where it applies (see
    /// [`Fft2::has_strided_columns`]).
    #[cfg(target_arch = "x86_64")]
    col64: Option<Kernel4>,
}

/// Twiddles (forward, inverse) and scratch of a four-at-a-time kernel.
#[cfg(target_arch = "x86_64")]
#[derive(Debug)]
struct Kernel4 {
    tw: Box<[avx512::Twiddles; 2]>,
    scratch: Box<avx512::Scratch>,
}

impl std::fmt::Debug for Fft2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Fft2({}×{})", self.nx, self.ny)
    }
}

impl Fft2 {
    /// Plans the transforms for an `nx × ny` grid, with the default
    /// [`Backend`](crate::numerics::simd::Backend).
    pub fn new(nx: usize, ny: usize) -> Self {
        Self::with_backend(nx, ny, crate::numerics::simd::Backend::from_env())
    }

    /// Plans the transforms for an `nx × ny` grid; the 64-point columns and
    /// 128-point rows take their AVX-512 kernels where `backend` uses them.
    pub fn with_backend(nx: usize, ny: usize, backend: crate::numerics::simd::Backend) -> Self {
        use crate::numerics::simd::Kernel;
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
            #[cfg(target_arch = "x86_64")]
            col64: (ny == 64 && backend.uses(Kernel::InPlaceColumns64)).then(|| Kernel4 {
                tw: Box::new([
                    avx512::Twiddles::new(64, false),
                    avx512::Twiddles::new(64, true),
                ]),
                scratch: avx512::Scratch::new(),
            }),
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
            #[cfg(target_arch = "x86_64")]
            col64: self.col64.as_ref().map(|c| Kernel4 {
                tw: c.tw.clone(),
                scratch: avx512::Scratch::new(),
            }),
            ..*self
        }
    }

    /// Whether [`Fft2::columns_strided`] can be used: `ny = 64` on an
    /// x86-64 CPU with AVX-512 (and the AVX and FMA that `rustfft`'s own
    /// size-64 kernel needs).
    pub fn has_strided_columns(&self) -> bool {
        #[cfg(target_arch = "x86_64")]
        return self.col64.is_some();
        #[cfg(not(target_arch = "x86_64"))]
        false
    }

    /// Forward (or unnormalised inverse) transforms along y of the four
    /// columns `first .. first + 4` of `z`, whose row `j` starts at
    /// `j·stride`, in place: the same numbers bit for bit as
    /// [`Fft2::columns_complex`] on those columns copied out, without the
    /// copies. A row stride that is not a multiple of a large power of two
    /// (e.g. `nx + 4`) keeps the 64 rows from competing for a few cache sets.
    ///
    /// # Panics
    /// Unless [`Fft2::has_strided_columns`], or if the rows do not fit in `z`.
    pub fn columns_strided(
        &mut self,
        z: &mut [Complex64],
        stride: usize,
        first: usize,
        inverse: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(c) = &mut self.col64 {
            let tw = &c.tw[usize::from(inverse)];
            avx512::columns64(z, stride, first, tw, &mut c.scratch);
            return;
        }
        let _ = (z, stride, first, inverse);
        panic!("columns_strided needs ny = 64 and AVX-512 (has_strided_columns)");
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

    /// Forward (or unnormalised inverse) transforms along x of the rows
    /// `rows` of `z`, row `j` being `z[j·stride .. j·stride + nx]`, in
    /// place: the same numbers bit for bit as [`Fft2::rows_complex`] on each
    /// row, one by one (a four-row AVX-512 kernel for nx = 128 measured a
    /// gain of 0.4–4 % of a step, below the 3 % its 110 lines had to earn,
    /// and was dropped: docs/PERFORMANCE.md, "Vector kernels").
    pub fn rows_strided(
        &mut self,
        z: &mut [Complex64],
        stride: usize,
        rows: std::ops::Range<usize>,
        inverse: bool,
    ) {
        let nx = self.nx;
        let j = rows.start;
        if stride == nx && j < rows.end {
            // Contiguous rows: one call.
            self.rows_complex(&mut z[j * nx..rows.end * nx], inverse);
            return;
        }
        for j in j..rows.end {
            self.rows_complex(&mut z[j * stride..j * stride + nx], inverse);
        }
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

/// In-place transforms with AVX-512 registers holding four complex values
/// of four independent transforms, with the arithmetic of the AVX
/// butterflies `rustfft` plans for these lengths, operation for operation,
/// so the results are theirs bit for bit (tested against `rustfft`, both
/// directions):
///
/// * [`columns64`]: length 64 down four adjacent columns of a row-major
///   array (one row's four columns per register): no gather into
///   contiguous columns and back. `rustfft`'s size-64 butterfly is an 8 × 8
///   mixed radix: size-8 butterflies down the stride-8 sub-sequences,
///   twiddles `W₆₄^{k₁c}`, size-8 butterflies across.
///
/// Each size-8 butterfly is a 4 × 2 mixed radix, and a complex product
/// `a·w` is `fmaddsub(re a, w, im a · swap w)`: the same fused roundings.
/// Used only where the CPU has AVX-512 (and the AVX and FMA with which
/// `rustfft` picks those butterflies).
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use num_complex::Complex64;
    use std::arch::x86_64::*;

    /// `W_n^k = exp(∓2πik/n)` as `(re, im)` and `(im, re)` pairs, `k < n`,
    /// computed as `rustfft` computes its twiddles.
    #[derive(Debug, Clone)]
    pub struct Twiddles {
        inverse: bool,
        w: Vec<[f64; 2]>,
        w_swapped: Vec<[f64; 2]>,
    }

    fn twiddle_pair(k: usize, n: usize, inverse: bool) -> [f64; 2] {
        let angle = -2f64 * std::f64::consts::PI / n as f64 * k as f64;
        let (re, im) = (angle.cos(), angle.sin());
        [re, if inverse { -im } else { im }]
    }

    impl Twiddles {
        pub fn new(n: usize, inverse: bool) -> Self {
            let w: Vec<[f64; 2]> = (0..n).map(|k| twiddle_pair(k, n, inverse)).collect();
            let w_swapped = w.iter().map(|&[re, im]| [im, re]).collect();
            Twiddles {
                inverse,
                w,
                w_swapped,
            }
        }
    }

    /// Scratch of one transform of four: two 128-entry intermediates.
    #[derive(Debug, Clone)]
    #[repr(align(64))]
    pub struct Scratch([[f64; 8]; 256]);

    impl Scratch {
        pub fn new() -> Box<Self> {
            Box::new(Scratch([[0.0; 8]; 256]))
        }
    }

    /// Whether this CPU runs the kernels and `rustfft` would plan the
    /// butterflies they copy.
    pub fn available() -> bool {
        crate::numerics::simd::detected()
    }

    /// Multiplies by `∓i` (forward / inverse): negate one part, swap.
    #[inline(always)]
    unsafe fn rotate90(x: __m512d, inverse: bool) -> __m512d {
        let (a, b) = if inverse { (0.0, -0.0) } else { (-0.0, 0.0) };
        let m = _mm512_setr_pd(a, b, a, b, a, b, a, b);
        let x = _mm512_castsi512_pd(_mm512_xor_si512(
            _mm512_castpd_si512(x),
            _mm512_castpd_si512(m),
        ));
        _mm512_permute_pd(x, 0x55)
    }

    #[inline(always)]
    unsafe fn butterfly2(a: __m512d, b: __m512d) -> (__m512d, __m512d) {
        (_mm512_add_pd(a, b), _mm512_sub_pd(a, b))
    }

    #[inline(always)]
    unsafe fn butterfly4(r: [__m512d; 4], inverse: bool) -> [__m512d; 4] {
        let (m0, m2) = butterfly2(r[0], r[2]);
        let (m1, m3) = butterfly2(r[1], r[3]);
        let m3 = rotate90(m3, inverse);
        let (o0, o1) = butterfly2(m0, m1);
        let (o2, o3) = butterfly2(m2, m3);
        [o0, o2, o1, o3]
    }

    /// `(x + ∓i x)/√2` and `(∓i x − x)/√2`: the size-8 butterfly's twiddles
    /// `W₈¹` and `W₈³`.
    #[inline(always)]
    unsafe fn twiddle8_1(x: __m512d, inverse: bool) -> __m512d {
        let half_root2 = _mm512_set1_pd(0.5f64.sqrt());
        _mm512_mul_pd(half_root2, _mm512_add_pd(rotate90(x, inverse), x))
    }

    #[inline(always)]
    unsafe fn twiddle8_3(x: __m512d, inverse: bool) -> __m512d {
        let half_root2 = _mm512_set1_pd(0.5f64.sqrt());
        _mm512_mul_pd(half_root2, _mm512_sub_pd(rotate90(x, inverse), x))
    }

    #[inline(always)]
    unsafe fn butterfly8(r: [__m512d; 8], inverse: bool) -> [__m512d; 8] {
        let m0 = butterfly4([r[0], r[2], r[4], r[6]], inverse);
        let mut m1 = butterfly4([r[1], r[3], r[5], r[7]], inverse);
        m1[1] = twiddle8_1(m1[1], inverse);
        m1[2] = rotate90(m1[2], inverse);
        m1[3] = twiddle8_3(m1[3], inverse);
        let (o0, o1) = butterfly2(m0[0], m1[0]);
        let (o2, o3) = butterfly2(m0[1], m1[1]);
        let (o4, o5) = butterfly2(m0[2], m1[2]);
        let (o6, o7) = butterfly2(m0[3], m1[3]);
        [o0, o2, o4, o6, o1, o3, o5, o7]
    }

    /// `x · w` for the twiddle pair `w = (re, im)`, `ws = (im, re)`.
    #[inline(always)]
    unsafe fn twiddle(x: __m512d, w: &[f64; 2], ws: &[f64; 2]) -> __m512d {
        let b = |p: &[f64; 2]| {
            _mm512_castps_pd(_mm512_broadcast_f32x4(_mm_castpd_ps(_mm_loadu_pd(
                p.as_ptr(),
            ))))
        };
        let (re, im) = (_mm512_movedup_pd(x), _mm512_permute_pd(x, 0xFF));
        _mm512_fmaddsub_pd(re, b(w), _mm512_mul_pd(im, b(ws)))
    }

    /// Transforms (length 64) the columns `first .. first + 4` of the 64
    /// rows of `z` (row `j` starts at `j·stride`) in place.
    ///
    /// # Panics
    /// If the rows do not fit in `z`, or the CPU lacks the features of
    /// [`available`].
    pub fn columns64(
        z: &mut [Complex64],
        stride: usize,
        first: usize,
        tw: &Twiddles,
        scratch: &mut Scratch,
    ) {
        assert!(tw.w.len() == 64, "length-64 twiddles");
        let end = first
            .checked_add(4)
            .filter(|&e| e <= stride)
            .and_then(|e| stride.checked_mul(63)?.checked_add(e));
        assert!(end.is_some_and(|e| e <= z.len()), "64 rows of 4 columns");
        assert!(available(), "AVX-512 and FMA");
        // SAFETY: the features were checked; every row's four columns lie
        // inside `z` (asserted), and `scratch` is owned.
        unsafe { columns64_avx512(z, stride, first, tw, scratch) }
    }

    #[target_feature(enable = "avx512f,avx,fma")]
    unsafe fn columns64_avx512(
        z: &mut [Complex64],
        stride: usize,
        first: usize,
        tw: &Twiddles,
        scratch: &mut Scratch,
    ) {
        let p = z.as_mut_ptr().add(first).cast::<f64>();
        let row = |j: usize| p.add(2 * j * stride);
        let inverse = tw.inverse;
        let s = scratch.0.as_mut_ptr().cast::<f64>();
        // Size-8 butterflies down x[c + 8r] (r = 0..8) for each c, times
        // W^{k₁c}, into the scratch at (k₁, c).
        for c in 0..8 {
            let mut rows = [_mm512_setzero_pd(); 8];
            for (r, x) in rows.iter_mut().enumerate() {
                *x = _mm512_loadu_pd(row(c + 8 * r));
            }
            let mut mid = butterfly8(rows, inverse);
            for (k1, m) in mid.iter_mut().enumerate().skip(1) {
                *m = twiddle(*m, &tw.w[k1 * c], &tw.w_swapped[k1 * c]);
            }
            for (k1, m) in mid.iter().enumerate() {
                _mm512_store_pd(s.add(8 * (8 * k1 + c)), *m);
            }
        }
        // Size-8 butterflies across c for each k₁, into X[k₁ + 8k₂].
        for k1 in 0..8 {
            let mut cols = [_mm512_setzero_pd(); 8];
            for (c, x) in cols.iter_mut().enumerate() {
                *x = _mm512_load_pd(s.add(8 * (8 * k1 + c)));
            }
            let out = butterfly8(cols, inverse);
            for (k2, o) in out.iter().enumerate() {
                _mm512_storeu_pd(row(k1 + 8 * k2), *o);
            }
        }
    }
}
