//! Discrete delta functions, spreading and interpolation (paper Eqs. 3–5, 12, 14).
//!
//! `δ_h(x) = d(x)·d(y)` with `d(r) = φ(r/h)/h`. Two kernels, both of support
//! four mesh widths:
//!
//! * [`DeltaKernel::Cosine`] — the paper's Eq. 14: `φ(r) = ¼(1 + cos(πr/2))`
//!   for `|r| < 2`. Its four weights sum to one exactly for every offset.
//! * [`DeltaKernel::Peskin4`] — Peskin's standard four-point kernel,
//!   `φ(r) = (3 − 2|r| + √(1 + 4|r| − 4r²))/8` for `|r| ≤ 1` and
//!   `(5 − 2|r| − √(−7 + 12|r| − 4r²))/8` for `1 ≤ |r| ≤ 2`.
//!
//! For each Lagrangian point the weights are computed **once per step**
//! ([`KernelWeights::compute`]) and used both to spread forces
//! (`F(xᵢⱼ) = Σₗ fₗ δ_h(xᵢⱼ − Xₗ)`, dyn/cm³ from point forces in dyn/cm) and to
//! interpolate velocities (`U(Xₗ) = Σᵢⱼ u(xᵢⱼ) δ_h(xᵢⱼ − Xₗ) hx hy`). With the
//! same weights the two are adjoint: `Σᵢⱼ (S f)·u hx hy = Σₗ f·(J u)`.
//! Indices wrap periodically, so a point may sit anywhere (also outside
//! `[0, L)`).

use crate::numerics::grid::Grid;
use serde::{Deserialize, Serialize};

/// Choice of discrete delta function (scenario key `fluid.delta_kernel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DeltaKernel {
    /// The paper's cosine kernel, Eq. 14 (default).
    #[default]
    Cosine,
    /// Peskin's standard four-point kernel.
    Peskin4,
}

/// How forces are spread and velocities interpolated (scenario key
/// `fluid.scheme`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Both velocity components with `δ_h = φ⊗φ` (paper Eqs. 3–5), default.
    /// On the collocated grid the interpolated field has a divergence of
    /// order h, through which a closed ring leaks area (docs/NUMERICS.md,
    /// "Area conservation").
    #[default]
    Standard,
    /// The divergence-free pair ([`PairWeights`], [`spread_divergence_free`],
    /// [`interpolate_divergence_free`]): `u` with `φ̃⊗φ`, `v` with `φ⊗φ̃`,
    /// `φ̃` the grid kernel averaged over a box of 2h, so the interpolated
    /// velocity is exactly divergence-free in `X` and rings keep their area.
    DivergenceFree,
}

impl DeltaKernel {
    /// Every kernel, for tests and studies that go through them all.
    pub const ALL: [DeltaKernel; 2] = [DeltaKernel::Cosine, DeltaKernel::Peskin4];

    /// The one-dimensional kernel `φ(r)` in mesh units.
    #[inline]
    pub fn phi(self, r: f64) -> f64 {
        let a = r.abs();
        match self {
            DeltaKernel::Cosine => {
                if a < 2.0 {
                    0.25 * (1.0 + (std::f64::consts::FRAC_PI_2 * a).cos())
                } else {
                    0.0
                }
            }
            DeltaKernel::Peskin4 => {
                if a <= 1.0 {
                    (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).sqrt()) * 0.125
                } else if a < 2.0 {
                    (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).max(0.0).sqrt()) * 0.125
                } else {
                    0.0
                }
            }
        }
    }

    /// The four weights `φ(r − k)` for nodes `k = −1, 0, 1, 2` about the node
    /// at or below the point, `r ∈ [0, 1)` its offset in mesh units.
    #[inline]
    fn weights4(self, r: f64) -> [f64; 4] {
        match self {
            DeltaKernel::Cosine => {
                let (s, c) = sin_cos_quarter(r);
                cosine_weights(s, c)
            }
            DeltaKernel::Peskin4 => {
                // Closed form in terms of r ∈ [0,1) (Peskin 2002, Eq. 6.27).
                let q = (1.0 + 4.0 * r - 4.0 * r * r).sqrt();
                let w1 = (3.0 - 2.0 * r + q) * 0.125;
                let w2 = (1.0 + 2.0 * r + q) * 0.125;
                let w0 = 0.5 - w2;
                let w3 = 0.5 - w1;
                [w0, w1, w2, w3]
            }
        }
    }
}

/// The kernel weights of one Lagrangian point: the four wrapped node indices
/// along each axis and their weights `φ` (dimensionless, each set sums to 1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KernelWeights {
    /// Node indices `i` along x (already wrapped into `[0, nx)`).
    pub ix: [u32; 4],
    /// Node indices `j` along y (already wrapped into `[0, ny)`).
    pub jy: [u32; 4],
    /// Weights along x.
    pub wx: [f64; 4],
    /// Weights along y.
    pub wy: [f64; 4],
}

/// `(sin(πr/2), cos(πr/2))` for `r ∈ [0, 1]`, by Taylor series about
/// `π/4` (|d| ≤ π/4, truncation below 5e-17): about four times cheaper than
/// the library's `sin_cos` and the same on every platform. Written as a
/// pure function of `r` so that loops over many offsets
/// ([`compute_weights`]) run it in SIMD lanes.
#[inline(always)]
pub fn sin_cos_quarter(r: f64) -> (f64, f64) {
    let d = (r - 0.5) * std::f64::consts::FRAC_PI_2;
    let d2 = d * d;
    // Horner from the highest order: t ← a + d²t.
    let horner = |c: &[f64]| c[1..].iter().fold(c[0], |t, &a| a + d2 * t);
    let (sd, cd) = (d * horner(&SIN_TAYLOR), horner(&COS_TAYLOR));
    let h = std::f64::consts::FRAC_1_SQRT_2;
    ((cd + sd) * h, (cd - sd) * h)
}

/// Taylor coefficients of `sin d / d` in `d²`, highest order (d¹⁴) first.
const SIN_TAYLOR: [f64; 8] = [
    -1.0 / 1_307_674_368_000.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 39_916_800.0,
    1.0 / 362_880.0,
    -1.0 / 5040.0,
    1.0 / 120.0,
    -1.0 / 6.0,
    1.0,
];

/// Taylor coefficients of `cos d` in `d²`, highest order (d¹⁶) first.
const COS_TAYLOR: [f64; 9] = [
    1.0 / 20_922_789_888_000.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 479_001_600.0,
    -1.0 / 3_628_800.0,
    1.0 / 40_320.0,
    -1.0 / 720.0,
    1.0 / 24.0,
    -0.5,
    1.0,
];

/// Node indices along one axis for the coordinate `x` (cm), mesh width
/// given as its inverse, and the offset `r ∈ [0, 1)` of `x` above the node
/// at or below it (mesh units).
#[inline(always)]
fn axis_nodes(x: f64, inv_h: f64, n: usize) -> ([u32; 4], f64) {
    let s = x * inv_h;
    // floor without a library call: truncate, then correct negative values
    let t = s as i64;
    let f = if (t as f64) > s { t - 1 } else { t };
    let r = s - f as f64;
    (axis_indices(f, n), r)
}

/// The four wrapped node indices `f − 1 … f + 2` (`f` the node at or below
/// the point), as in [`axis_nodes`].
#[inline(always)]
fn axis_indices(f: i64, n: usize) -> [u32; 4] {
    let mut base = f - 1;
    if base < 0 || base >= n as i64 {
        base = base.rem_euclid(n as i64);
    }
    let base = base as usize;
    if base + 3 < n {
        let b = base as u32;
        [b, b + 1, b + 2, b + 3]
    } else {
        let w = |k: usize| {
            (if base + k >= n {
                base + k - n
            } else {
                base + k
            }) as u32
        };
        [w(0), w(1), w(2), w(3)]
    }
}

/// The cosine kernel's four weights from `(sin(πr/2), cos(πr/2))`:
/// `cos(π(r+1)/2) = −sin`, `cos(πr/2)`, `cos(π(1−r)/2) = sin`,
/// `cos(π(2−r)/2) = −cos`.
#[inline(always)]
fn cosine_weights(s: f64, c: f64) -> [f64; 4] {
    [
        0.25 * (1.0 - s),
        0.25 * (1.0 + c),
        0.25 * (1.0 + s),
        0.25 * (1.0 - c),
    ]
}

impl KernelWeights {
    /// Weights of the point `p` (cm) on `grid`.
    #[inline]
    pub fn compute(kernel: DeltaKernel, grid: &Grid, p: [f64; 2]) -> Self {
        Self::compute_scaled(
            kernel,
            [1.0 / grid.hx, 1.0 / grid.hy],
            [grid.nx, grid.ny],
            p,
        )
    }

    /// [`KernelWeights::compute`] with the inverse mesh widths and node
    /// counts given, for loops over many points (no division per point).
    #[inline(always)]
    pub fn compute_scaled(
        kernel: DeltaKernel,
        inv_h: [f64; 2],
        n: [usize; 2],
        p: [f64; 2],
    ) -> Self {
        let (ix, rx) = axis_nodes(p[0], inv_h[0], n[0]);
        let (jy, ry) = axis_nodes(p[1], inv_h[1], n[1]);
        let (wx, wy) = (kernel.weights4(rx), kernel.weights4(ry));
        KernelWeights { ix, jy, wx, wy }
    }
}

/// Fills `weights[l]` for every point `points[l]` (as many as both give).
///
/// Points go in batches of eight: node indices and offsets first, then the
/// sixteen `sin/cos(πr/2)` of the cosine kernel in one loop that the
/// compiler vectorises, then the weights: the same numbers as
/// [`KernelWeights::compute`], point by point, at a third of the cost.
pub fn compute_weights(
    kernel: DeltaKernel,
    grid: &Grid,
    points: &[[f64; 2]],
    weights: &mut [KernelWeights],
) {
    compute_weights_then(kernel, grid, points, weights, |_, _| {});
}

/// [`compute_weights`], handing each batch of finished weights (its first
/// point's index and the batch) to `then` while they are still in L1: the
/// step spreads each batch's forces at once.
pub fn compute_weights_then(
    kernel: DeltaKernel,
    grid: &Grid,
    points: &[[f64; 2]],
    weights: &mut [KernelWeights],
    mut then: impl FnMut(usize, &[KernelWeights]),
) {
    const B: usize = 8;
    let (inv, n) = ([1.0 / grid.hx, 1.0 / grid.hy], [grid.nx, grid.ny]);
    let mut points = points.iter();
    for (b, chunk) in weights.chunks_mut(B).enumerate() {
        // Coordinates in mesh units, x and y interleaved.
        let mut sc = [0.0f64; 2 * B];
        let mut m = 0;
        for (l, p) in chunk
            .iter()
            .zip(points.by_ref())
            .map(|(_, p)| p)
            .enumerate()
        {
            (sc[2 * l], sc[2 * l + 1]) = (p[0] * inv[0], p[1] * inv[1]);
            m += 1;
        }
        // floor and offset in SIMD lanes: the same numbers as axis_nodes
        // (for |x/h| < 2⁶³; beyond, a run has long stopped at the blow-up
        // check).
        let (mut fl, mut r) = ([0.0f64; 2 * B], [0.0f64; 2 * B]);
        for l in 0..2 * B {
            fl[l] = sc[l].floor();
            r[l] = sc[l] - fl[l];
        }
        for (k, w) in chunk[..m].iter_mut().enumerate() {
            w.ix = axis_indices(fl[2 * k] as i64, n[0]);
            w.jy = axis_indices(fl[2 * k + 1] as i64, n[1]);
        }
        match kernel {
            DeltaKernel::Cosine => {
                let (mut s, mut c) = ([0.0f64; 2 * B], [0.0f64; 2 * B]);
                for l in 0..2 * B {
                    (s[l], c[l]) = sin_cos_quarter(r[l]);
                }
                for (k, w) in chunk[..m].iter_mut().enumerate() {
                    w.wx = cosine_weights(s[2 * k], c[2 * k]);
                    w.wy = cosine_weights(s[2 * k + 1], c[2 * k + 1]);
                }
            }
            DeltaKernel::Peskin4 => {
                for (k, w) in chunk[..m].iter_mut().enumerate() {
                    w.wx = kernel.weights4(r[2 * k]);
                    w.wy = kernel.weights4(r[2 * k + 1]);
                }
            }
        }
        then(b * B, &chunk[..m]);
        if m < chunk.len() {
            return;
        }
    }
}

/// The weights of one point under the divergence-free scheme's pair of
/// kernels: the grid kernel `a = φ` on the four nodes `k = −1 … 2` about the
/// node at or below the point and its box average `φ̃ = φ * 𝟙_[−1,1]/2` on
/// the six nodes `k = −2 … 3` (mesh units),
///
/// ```text
/// φ̃(d) = ½ ∫_{d−1}^{d+1} φ(t) dt,   so   φ̃′(d) = (φ(d + 1) − φ(d − 1))/2 = (D₀φ)(d).
/// ```
///
/// `u` is spread and interpolated with `φ̃(x)φ(y)`, `v` with `φ(x)φ̃(y)`.
/// For every grid field with `D₀·u = 0` the interpolated velocity
/// `Uₓ = Σ u φ̃ φ`, `U_y = Σ v φ φ̃` then has, by summation by parts,
/// `∂Uₓ/∂X + ∂U_y/∂Y = Σ (D₀·u) φ φ = 0`: it is the curl of the stream
/// function interpolated with `φ̃ ⊗ φ̃` (Bao, Donev, Griffith, McQueen &
/// Peskin 2017), without computing the stream function. Both kernels'
/// weights sum to one and the pair's first moments are the grid kernel's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairWeights {
    /// Node indices along x, `f − 2 … f + 3` (wrapped).
    pub ix: [u32; 6],
    /// Node indices along y.
    pub jy: [u32; 6],
    /// `φ̃` along x, six nodes.
    pub wide_x: [f64; 6],
    /// `φ̃` along y.
    pub wide_y: [f64; 6],
    /// `φ` along x on the nodes `ix[1..5]`.
    pub narrow_x: [f64; 4],
    /// `φ` along y on the nodes `jy[1..5]`.
    pub narrow_y: [f64; 4],
}

impl DeltaKernel {
    /// `Φ(k − r)` for `k = −1 … 2`, `Φ(t) = ∫₀ᵗ φ` (odd, ±½ for |t| ≥ 2),
    /// `r ∈ [0, 1)`: in closed form for both kernels (the cosine kernel's
    /// from `sin, cos(πr/2)`; Peskin's with one `asin`, all four sharing the
    /// argument `(1 − 2r)/√2`).
    fn antiderivative4(self, r: f64) -> [f64; 4] {
        match self {
            DeltaKernel::Cosine => {
                let (s, c) = sin_cos_quarter(r);
                cosine_antiderivative4(r, s, c)
            }
            DeltaKernel::Peskin4 => {
                // ∫ √(2 − u²) du = (u/2)√(2 − u²) + asin(u/√2) =: F(u), odd;
                // Φ(t) = (3t − t²)/8 + (F(2t − 1) − F(−1))/16 on [0, 1],
                // Φ(1) + (5t − t² − 4)/8 − (F(2t − 3) − F(−1))/16 on [1, 2].
                let u = 1.0 - 2.0 * r;
                let fu = 0.5 * u * (2.0 - u * u).max(0.0).sqrt()
                    + (u * std::f64::consts::FRAC_1_SQRT_2)
                        .clamp(-1.0, 1.0)
                        .asin();
                let fm = -0.5 - std::f64::consts::FRAC_PI_4;
                let phi1 = 0.25 + (1.0 + std::f64::consts::FRAC_PI_2) / 16.0;
                let low = |t: f64, f: f64| (3.0 * t - t * t) / 8.0 + (f - fm) / 16.0;
                let high = |t: f64, f: f64| phi1 + (5.0 * t - t * t - 4.0) / 8.0 - (f - fm) / 16.0;
                [
                    -high(1.0 + r, -fu),
                    -low(r, -fu),
                    low(1.0 - r, fu),
                    high(2.0 - r, fu),
                ]
            }
        }
    }

    /// The box-averaged kernel `φ̃(k − r)` for `k = −2 … 3` ([`PairWeights`]),
    /// `(Φ(k − r + 1) − Φ(k − r − 1))/2`; sums to one.
    pub fn wide_weights6(self, r: f64) -> [f64; 6] {
        wide_from_antiderivative(self.antiderivative4(r))
    }

    /// [`DeltaKernel::wide_weights6`] and [`DeltaKernel`]'s four weights at
    /// `r` together (the cosine kernel's share one `sin, cos(πr/2)`).
    #[inline]
    fn pair_axis(self, r: f64) -> ([f64; 6], [f64; 4]) {
        match self {
            DeltaKernel::Cosine => {
                let (s, c) = sin_cos_quarter(r);
                let wide = wide_from_antiderivative(cosine_antiderivative4(r, s, c));
                (wide, cosine_weights(s, c))
            }
            DeltaKernel::Peskin4 => (self.wide_weights6(r), self.weights4(r)),
        }
    }
}

/// The cosine kernel's `Φ(k − r)`, `k = −1 … 2`, from `s, c = sin, cos(πr/2)`:
/// `Φ(t) = (t + (2/π) sin(πt/2))/4`.
#[inline]
fn cosine_antiderivative4(r: f64, s: f64, c: f64) -> [f64; 4] {
    let b = std::f64::consts::FRAC_2_PI;
    [
        0.25 * (-1.0 - r - b * c),
        0.25 * (-r - b * s),
        0.25 * (1.0 - r + b * c),
        0.25 * (2.0 - r + b * s),
    ]
}

/// `φ̃(k − r) = (Φ(k − r + 1) − Φ(k − r − 1))/2` for `k = −2 … 3` from
/// `Φ(k − r)`, `k = −1 … 2` (±½ beyond).
#[inline]
fn wide_from_antiderivative([p1, p0, q1, q2]: [f64; 4]) -> [f64; 6] {
    // Φ(k − r) for k = −3 … 4
    let p = [-0.5, -0.5, p1, p0, q1, q2, 0.5, 0.5];
    std::array::from_fn(|m| 0.5 * (p[m + 2] - p[m]))
}

/// The six wrapped node indices `f − 2 … f + 3`.
#[inline]
fn axis_indices6(f: i64, n: usize) -> [u32; 6] {
    // One wrap of the first node (a division only when it is outside the
    // grid), then the others by a compare each.
    let mut base = f - 2;
    if base < 0 || base >= n as i64 {
        base = base.rem_euclid(n as i64);
    }
    let mut i = base as usize;
    std::array::from_fn(|_| {
        let k = i as u32;
        i += 1;
        if i >= n {
            i -= n;
        }
        k
    })
}

impl PairWeights {
    /// The pair weights of the point `p` (cm) on `grid` with `kernel` as `φ`.
    pub fn compute(kernel: DeltaKernel, grid: &Grid, p: [f64; 2]) -> Self {
        let (inv, n) = ([1.0 / grid.hx, 1.0 / grid.hy], [grid.nx, grid.ny]);
        let axis = |x: f64, a: usize| {
            let s = x * inv[a];
            // floor without a library call, as axis_nodes
            let t = s as i64;
            let f = if (t as f64) > s { t - 1 } else { t };
            (axis_indices6(f, n[a]), s - f as f64)
        };
        let ((ix, rx), (jy, ry)) = (axis(p[0], 0), axis(p[1], 1));
        let ((wide_x, narrow_x), (wide_y, narrow_y)) = (kernel.pair_axis(rx), kernel.pair_axis(ry));
        PairWeights {
            ix,
            jy,
            wide_x,
            wide_y,
            narrow_x,
            narrow_y,
        }
    }
}

/// [`PairWeights::compute`] for every point.
pub fn pair_weights(
    kernel: DeltaKernel,
    grid: &Grid,
    points: &[[f64; 2]],
    out: &mut [PairWeights],
) {
    for (p, w) in points.iter().zip(out.iter_mut()) {
        *w = PairWeights::compute(kernel, grid, *p);
    }
}

/// The divergence-free scheme's spreading, the adjoint of
/// [`interpolate_divergence_free`]: adds `fₓ = Σₗ Fₓ φ̃(x)φ(y)/(hx hy)` and
/// `f_y = Σₗ F_y φ(x)φ̃(y)/(hx hy)` (dyn/cm³ from dyn/cm), so that
/// `Σᵢⱼ f·u hx hy = Σₗ F·U` and the coupling keeps the standard scheme's
/// energy balance.
pub fn spread_divergence_free(
    grid: &Grid,
    weights: &[PairWeights],
    forces: &[[f64; 2]],
    f: &mut [[f64; 2]],
) {
    let nx = grid.nx;
    let inv_area = 1.0 / grid.cell_area();
    for (w, force) in weights.iter().zip(forces) {
        let (fx, fy) = (force[0] * inv_area, force[1] * inv_area);
        for b in 0..6 {
            let row = w.jy[b] as usize * nx;
            if (1..5).contains(&b) {
                let g = fx * w.narrow_y[b - 1];
                for a in 0..6 {
                    f[row + w.ix[a] as usize][0] += g * w.wide_x[a];
                }
            }
            let g = fy * w.wide_y[b];
            for a in 1..5 {
                f[row + w.ix[a] as usize][1] += g * w.narrow_x[a - 1];
            }
        }
    }
}

/// The divergence-free interpolation ([`PairWeights`]): from the packed
/// grid velocity `uv` (row stride `row_stride`, as [`interpolate`] reads
/// it), `Uₓ = Σᵢⱼ u φ̃(xᵢ − X)φ(yⱼ − Y)`, `U_y = Σᵢⱼ v φ(xᵢ − X)φ̃(yⱼ − Y)`
/// (cm/s).
pub fn interpolate_divergence_free(
    grid: &Grid,
    weights: &[PairWeights],
    uv: &[[f64; 2]],
    row_stride: usize,
    vel: &mut [[f64; 2]],
) {
    assert!(row_stride >= grid.nx && uv.len() >= (grid.ny - 1) * row_stride + grid.nx);
    for (w, out) in weights.iter().zip(vel.iter_mut()) {
        let mut s = [0.0; 2];
        for b in 0..6 {
            let row = &uv[w.jy[b] as usize * row_stride..];
            if (1..5).contains(&b) {
                let mut r = 0.0;
                for a in 0..6 {
                    r += row[w.ix[a] as usize][0] * w.wide_x[a];
                }
                s[0] += r * w.narrow_y[b - 1];
            }
            let mut r = 0.0;
            for a in 1..5 {
                r += row[w.ix[a] as usize][1] * w.narrow_x[a - 1];
            }
            s[1] += r * w.wide_y[b];
        }
        *out = s;
    }
}

/// Spreads point forces `forces[l]` (dyn/cm) onto the force density
/// `f[k] = (fx[k], fy[k])` (dyn/cm³, grid order), **adding** to what is
/// there. The two components sit side by side, so one cache line holds both
/// for four nodes.
pub fn spread(grid: &Grid, weights: &[KernelWeights], forces: &[[f64; 2]], f: &mut [[f64; 2]]) {
    let nx = grid.nx;
    let inv_area = 1.0 / grid.cell_area();
    for (w, p) in weights.iter().zip(forces) {
        let (gx, gy) = (p[0] * inv_area, p[1] * inv_area);
        let i0 = w.ix[0] as usize;
        let contiguous = w.ix[3] as usize == i0 + 3;
        for b in 0..4 {
            let row = w.jy[b] as usize * nx;
            let (ax, ay) = (gx * w.wy[b], gy * w.wy[b]);
            if contiguous {
                let r = &mut f[row + i0..row + i0 + 4];
                for (node, &wa) in r.iter_mut().zip(&w.wx) {
                    node[0] += ax * wa;
                    node[1] += ay * wa;
                }
            } else {
                for (&i, &wa) in w.ix.iter().zip(&w.wx) {
                    let node = &mut f[row + i as usize];
                    node[0] += ax * wa;
                    node[1] += ay * wa;
                }
            }
        }
    }
}

/// Spreads a scalar point source `q[l]` onto the field `c`, adding
/// `q δ_h` (units of `q` per cm²).
pub fn spread_scalar(grid: &Grid, weights: &[KernelWeights], q: &[f64], c: &mut [f64]) {
    let nx = grid.nx;
    let inv_area = 1.0 / grid.cell_area();
    for (w, &s) in weights.iter().zip(q) {
        let g = s * inv_area;
        for b in 0..4 {
            let row = w.jy[b] as usize * nx;
            let a_b = g * w.wy[b];
            for a in 0..4 {
                c[row + w.ix[a] as usize] += a_b * w.wx[a];
            }
        }
    }
}

/// Interpolates the grid velocity `uv[j·row_stride + i] = (u, v)` at node
/// `(i, j)` (as the fluid solver leaves it; `row_stride = nx` for grid
/// order) to every point:
/// `vel[l] = Σᵢⱼ u(xᵢⱼ) φφ` (cm/s), rows summed first, then the x nodes.
pub fn interpolate(
    grid: &Grid,
    weights: &[KernelWeights],
    uv: &[[f64; 2]],
    row_stride: usize,
    vel: &mut [[f64; 2]],
) {
    assert!(row_stride >= grid.nx && uv.len() >= (grid.ny - 1) * row_stride + grid.nx);
    let nx = row_stride;
    for (w, out) in weights.iter().zip(vel.iter_mut()) {
        *out = interpolate_point(nx, w, uv);
    }
}

/// One point of [`interpolate`] (row stride `nx`; any indices, wrapped or
/// not, bounds-checked).
#[inline]
#[allow(clippy::needless_range_loop)] // a indexes the row, the sums and the weights alike
fn interpolate_point(nx: usize, w: &KernelWeights, uv: &[[f64; 2]]) -> [f64; 2] {
    let i0 = w.ix[0] as usize;
    // c[a] = (Σ_b φ_b u[j_b, i_a], Σ_b φ_b v[j_b, i_a])
    let mut c = [[0.0; 2]; 4];
    if w.ix[3] as usize == i0 + 3 {
        for b in 0..4 {
            let row = &uv[w.jy[b] as usize * nx + i0..][..4];
            for a in 0..4 {
                c[a][0] += row[a][0] * w.wy[b];
                c[a][1] += row[a][1] * w.wy[b];
            }
        }
    } else {
        for b in 0..4 {
            let row = w.jy[b] as usize * nx;
            for a in 0..4 {
                let k = row + w.ix[a] as usize;
                c[a][0] += uv[k][0] * w.wy[b];
                c[a][1] += uv[k][1] * w.wy[b];
            }
        }
    }
    let mut s = [0.0; 2];
    for a in 0..4 {
        s[0] += c[a][0] * w.wx[a];
        s[1] += c[a][1] * w.wx[a];
    }
    s
}

/// Interpolates a scalar field to one point with the weights `w`.
#[inline]
pub fn interpolate_scalar(grid: &Grid, w: &KernelWeights, c: &[f64]) -> f64 {
    let nx = grid.nx;
    let mut s = 0.0;
    for b in 0..4 {
        let row = w.jy[b] as usize * nx;
        let mut r = 0.0;
        for a in 0..4 {
            r += c[row + w.ix[a] as usize] * w.wx[a];
        }
        s += r * w.wy[b];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batched weights (eight points at a time, AVX-512 where the CPU
    /// has it) against the point-by-point ones, bit for bit, for points
    /// inside the grid, near and beyond its edges, NaN, and a short last
    /// batch.
    #[test]
    fn batched_weights_equal_point_by_point_weights_bit_for_bit() {
        let grid = Grid::new(32, 16, 80e-4, 40e-4);
        let mut points: Vec<[f64; 2]> = (0..397)
            .map(|k| {
                let t = k as f64;
                [
                    (t * 0.731).sin() * 0.35e-2 + 0.4e-2,
                    (t * 0.277).cos() * 0.17e-2 + 0.2e-2,
                ]
            })
            .collect();
        // Edges: below one mesh width, exactly on nodes, beyond the box.
        points[5] = [0.0, 0.0];
        points[40] = [2.4e-4, 1.0e-4];
        points[77] = [80e-4, 40e-4];
        points[78] = [-1e-4, 41e-4];
        points[200] = [f64::NAN, 1e-3];
        for kernel in DeltaKernel::ALL {
            let mut w = vec![KernelWeights::default(); points.len() + 3];
            compute_weights(kernel, &grid, &points, &mut w);
            for (k, p) in points.iter().enumerate() {
                let want = KernelWeights::compute(kernel, &grid, *p);
                let bits = |w: &KernelWeights| {
                    (w.ix, w.jy, w.wx.map(f64::to_bits), w.wy.map(f64::to_bits))
                };
                assert_eq!(bits(&w[k]), bits(&want), "{kernel:?}, point {k} at {p:?}");
            }
        }
    }

    /// Indices outside the grid (the fields are public) stop with a panic,
    /// on the vector path as on the portable one, never read out of bounds.
    #[test]
    #[should_panic(expected = "out of range for slice")]
    fn interpolation_with_indices_outside_the_grid_panics() {
        let grid = Grid::new(8, 4, 8.0, 4.0);
        let w = KernelWeights {
            ix: [0, 1, 2, 3],
            jy: [0, 1, 2, 100_000_000],
            wx: [0.25; 4],
            wy: [0.25; 4],
        };
        let uv = vec![[1.0, 1.0]; 32];
        let mut vel = [[0.0; 2]];
        interpolate(&grid, &[w], &uv, 8, &mut vel);
    }

    /// The vectorised interpolation against the node-by-node one
    /// ([`interpolate_point`]), bit for bit, for points all over a grid
    /// (wrapping at both edges) and a padded row stride.
    #[test]
    fn interpolation_equals_the_node_by_node_sums_bit_for_bit() {
        let grid = Grid::new(32, 16, 80e-4, 40e-4);
        for stride in [32, 36] {
            let uv: Vec<[f64; 2]> = (0..stride * 16)
                .map(|k| {
                    let x = k as f64;
                    [
                        (x * 0.37).sin() * 1e3,
                        (x * 0.11).cos() * 10f64.powf((x * 0.3).sin() * 4.0),
                    ]
                })
                .collect();
            let points: Vec<[f64; 2]> = (0..400)
                .map(|k| {
                    let t = k as f64;
                    [
                        (t * 0.731).sin().abs() * 80e-4,
                        (t * 0.277).cos().abs() * 40e-4,
                    ]
                })
                .collect();
            for kernel in DeltaKernel::ALL {
                let w: Vec<KernelWeights> = points
                    .iter()
                    .map(|&p| KernelWeights::compute(kernel, &grid, p))
                    .collect();
                let mut vel = vec![[0.0; 2]; w.len()];
                interpolate(&grid, &w, &uv, stride, &mut vel);
                let wrapped = w.iter().filter(|w| w.ix[3] != w.ix[0] + 3).count();
                assert!(wrapped > 0 && wrapped < w.len(), "both paths taken");
                for (k, (w, v)) in w.iter().zip(&vel).enumerate() {
                    let want = interpolate_point(stride, w, &uv);
                    assert_eq!(
                        (v[0].to_bits(), v[1].to_bits()),
                        (want[0].to_bits(), want[1].to_bits()),
                        "point {k}, stride {stride}"
                    );
                }
            }
        }
    }
}

/// Most nodes a [`Blob`] covers along one axis: a support of up to 127 mesh
/// widths (a 2.5 µm blob on grids up to 4064 nodes across 80 µm).
pub const BLOB_MAX_NODES: usize = 128;

/// A regularised delta of fixed **physical** support, for forces and
/// sources whose spread is part of the model rather than of the grid (the
/// flagellar point forces, a cell's uptake and sensing footprint): along
/// each axis
///
/// ```text
/// d_W(r) = (1 + cos(π r / W)) / Σᵢ (1 + cos(π (xᵢ − X) / W)),   |r| < W,
/// ```
///
/// `W` the half-width (cm), the sum over the nodes `xᵢ` inside the support,
/// so the weights sum to one exactly on every grid (a spread force is
/// conserved to round-off) and, when `2W/h` is a whole number, equal the
/// continuous bump `(1 + cos(πr/W))/(2W)` sampled at the nodes. `W` is
/// never below the grid kernel's half-width `2h`: a blob asked narrower
/// than the grid's kernel is the grid's kernel ([`Blob::new`] says so by
/// returning `None`, and callers then use [`KernelWeights`] unchanged, so a
/// run on a grid where the width equals `4h` is bit for bit the grid-kernel
/// run). At `W = 2h` the bump is the paper's cosine kernel, Eq. 14.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    /// Half-width W along x and y (cm), each at least 2h.
    half_width: [f64; 2],
    /// Mesh widths (cm).
    h: [f64; 2],
    /// Node counts.
    n: [usize; 2],
    /// `(cos θ, sin θ)` of the phase step `θ = π h / W` between nodes.
    rot: [[f64; 2]; 2],
}

/// [`Blob`] weights of many points, computed once per step
/// ([`Blob::compute`]) for the spreading and the interpolation: per point
/// the first wrapped node along x and y and the node counts, and the
/// weights (at most `stride` per axis).
#[derive(Clone, Debug, Default)]
pub struct BlobWeights {
    start: Vec<[u32; 4]>,
    wx: Vec<f64>,
    wy: Vec<f64>,
    stride: [usize; 2],
    /// Grid nodes along x and y (for the wrap).
    n: [u32; 2],
}

impl BlobWeights {
    /// Points held.
    pub fn len(&self) -> usize {
        self.start.len()
    }

    /// True when no point is held.
    pub fn is_empty(&self) -> bool {
        self.start.is_empty()
    }

    /// Room for `points` points of `blob` (allocates only when it grows).
    pub fn fit(&mut self, blob: &Blob, points: usize) {
        let stride = blob.max_nodes();
        self.stride = stride;
        self.n = [blob.n[0] as u32, blob.n[1] as u32];
        self.start.resize(points, [0; 4]);
        self.wx.resize(points * stride[0], 0.0);
        self.wy.resize(points * stride[1], 0.0);
    }

    /// Point `q`'s nodes along `axis` (0: x, 1: y): the wrapped index of the
    /// first (the others follow it, wrapping at the grid's end) and their
    /// weights, which sum to one.
    pub fn axis(&self, q: usize, axis: usize) -> (u32, &[f64]) {
        let start = self.start[q];
        let w = if axis == 0 { &self.wx } else { &self.wy };
        let len = start[2 + axis] as usize;
        (start[axis], &w[q * self.stride[axis]..][..len])
    }

    /// Calls `f(k, w)` for every node `k` (row stride `stride`) under point
    /// `q`, with its weight `w = d_W(y) d_W(x)`; the weights sum to one.
    #[inline(always)]
    pub fn nodes(&self, q: usize, stride: usize, mut f: impl FnMut(usize, f64)) {
        let [i0, j0, lx, ly] = self.start[q];
        let wx = &self.wx[q * self.stride[0]..][..lx as usize];
        let wy = &self.wy[q * self.stride[1]..][..ly as usize];
        let mut j = j0;
        for &b in wy {
            let row = j as usize * stride;
            let mut i = i0;
            for &a in wx {
                f(row + i as usize, b * a);
                i += 1;
                if i == self.n[0] {
                    i = 0;
                }
            }
            j += 1;
            if j == self.n[1] {
                j = 0;
            }
        }
    }

    /// Spreads `forces[l]` (dyn/cm) of the points `at + l` onto `density`
    /// (dyn/cm³, grid order, `nx` nodes a row), adding:
    /// `F(xᵢⱼ) = Σₗ fₗ d_W(xᵢ − Xₗ) d_W(yⱼ − Yₗ) · inv_area`, `inv_area = 1/(hx hy)`.
    pub fn spread(&self, at: usize, forces: &[[f64; 2]], density: &mut [[f64; 2]], inv_area: f64) {
        let nx = self.n[0] as usize;
        for (l, f) in forces.iter().enumerate() {
            let g = [f[0] * inv_area, f[1] * inv_area];
            self.nodes(at + l, nx, |k, w| {
                density[k][0] += g[0] * w;
                density[k][1] += g[1] * w;
            });
        }
    }

    /// Interpolates the packed velocity `uv` (row stride `stride`, as
    /// [`interpolate`] reads it) to the points `at + l`, into `vel[l]`:
    /// `U(Xₗ) = Σᵢⱼ u(xᵢⱼ) d_W(xᵢ − Xₗ) d_W(yⱼ − Yₗ)`, the adjoint of
    /// [`BlobWeights::spread`].
    pub fn interpolate(&self, at: usize, uv: &[[f64; 2]], stride: usize, vel: &mut [[f64; 2]]) {
        for (l, out) in vel.iter_mut().enumerate() {
            let mut s = [0.0; 2];
            self.nodes(at + l, stride, |k, w| {
                s[0] += uv[k][0] * w;
                s[1] += uv[k][1] * w;
            });
            *out = s;
        }
    }
}

impl Blob {
    /// A blob of full support `width` (cm, the bump's diameter 2W) on
    /// `grid`; `None` when that is no wider than the grid kernel's `4h` along
    /// both axes (the grid kernel is then the model's footprint), and an
    /// error naming the node count when it needs more than
    /// [`BLOB_MAX_NODES`] along an axis.
    pub fn new(grid: &Grid, width: f64) -> Result<Option<Blob>, String> {
        let h = [grid.hx, grid.hy];
        // 4h within round-off counts as the grid kernel (2.5 µm at 128×64)
        if width <= 4.0 * h[0] * (1.0 + 1e-9) && width <= 4.0 * h[1] * (1.0 + 1e-9) {
            return Ok(None);
        }
        let half_width = [0.5 * width.max(4.0 * h[0]), 0.5 * width.max(4.0 * h[1])];
        let n = [grid.nx, grid.ny];
        let rot = [0, 1].map(|a| {
            let (s, c) = (std::f64::consts::PI * h[a] / half_width[a]).sin_cos();
            [c, s]
        });
        let blob = Blob {
            half_width,
            h,
            n,
            rot,
        };
        for (a, nodes) in blob.max_nodes().into_iter().enumerate() {
            if nodes > BLOB_MAX_NODES.min(n[a]) {
                return Err(format!(
                    "covers {nodes} nodes along {}, more than the {} supported",
                    ["x", "y"][a],
                    BLOB_MAX_NODES.min(n[a])
                ));
            }
        }
        Ok(Some(blob))
    }

    /// Half-widths W along x and y (cm).
    pub fn half_width(&self) -> [f64; 2] {
        self.half_width
    }

    /// Most nodes the support covers along x and y.
    pub fn max_nodes(&self) -> [usize; 2] {
        [0, 1].map(|a| (2.0 * self.half_width[a] / self.h[a]).floor() as usize + 1)
    }

    /// The weights of the nodes strictly inside the support about `x` (cm)
    /// along `axis`, into `w`; returns the wrapped index of the first node
    /// and the count (the nodes follow it, wrapping at the grid's end).
    fn axis_weights(&self, x: f64, axis: usize, w: &mut [f64]) -> (u32, usize) {
        let (hw, h, n) = (self.half_width[axis], self.h[axis], self.n[axis] as i64);
        let first = ((x - hw) / h).floor() as i64 + 1;
        let last = ((x + hw) / h).ceil() as i64 - 1;
        let count = ((last - first + 1).max(0) as usize).min(w.len());
        // cos(π rᵢ/W) node by node by rotating the phase by θ = πh/W (one
        // sin_cos per axis and point; the recurrence's round-off, ~1e-16 per
        // node, stays far below the normalisation's own)
        let (s0, c0) = (std::f64::consts::PI * (first as f64 * h - x) / hw).sin_cos();
        let (mut c, mut s) = (c0, s0);
        let [rc, rs] = self.rot[axis];
        let mut sum = 0.0;
        for wm in &mut w[..count] {
            let v = 1.0 + c;
            *wm = v;
            sum += v;
            (c, s) = (c * rc - s * rs, s * rc + c * rs);
        }
        let inv = 1.0 / sum;
        for wm in &mut w[..count] {
            *wm *= inv;
        }
        (first.rem_euclid(n) as u32, count)
    }

    /// The weights of every point of `points` (cm), into `out` from entry
    /// `at` on (`out` sized by [`BlobWeights::fit`]): computed once per step
    /// and used to spread and to interpolate, as the grid kernel's are.
    pub fn compute(&self, points: &[[f64; 2]], at: usize, out: &mut BlobWeights) {
        let [mx, my] = out.stride;
        for (l, p) in points.iter().enumerate() {
            let q = at + l;
            let (i0, lx) = self.axis_weights(p[0], 0, &mut out.wx[q * mx..(q + 1) * mx]);
            let (j0, ly) = self.axis_weights(p[1], 1, &mut out.wy[q * my..(q + 1) * my]);
            out.start[q] = [i0, j0, lx as u32, ly as u32];
        }
    }
}
