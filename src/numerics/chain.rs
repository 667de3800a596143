//! Symmetric positive definite systems of chains: unknowns that couple only
//! to near neighbours along an open or a closed (cyclic) chain, as the
//! points of a wall or a ring do through their springs.
//!
//! The matrix `A` (size `n`) is banded with half-bandwidth `kd`, except, for
//! a closed chain, where the chain wraps: there the last `p` unknowns (the
//! *border*) also couple to the first ones. The solve is the bordered one
//! (Golub & Van Loan, *Matrix Computations*, §4.3 and §4.5):
//!
//! ```text
//! A = [ T  B ]   T (m×m, m = n − p) banded: T = L Lᵀ (band Cholesky)
//!     [ Bᵀ C ]   Z = T⁻¹B,  S = C − BᵀZ = L_S L_Sᵀ  (dense p×p Cholesky)
//!
//! A x = b:  y = T⁻¹b₁,  x₂ = S⁻¹(b₂ − Bᵀy),  x₁ = y − Z x₂
//! ```
//!
//! `O(n·kd² + n·kd·p + p³)` operations to factor, `O(n·(kd + p))` to solve,
//! no pivoting (SPD), and no allocation once the buffers fit the largest
//! chain seen. Tested against a dense Cholesky solve
//! (`tests/semi_implicit.rs`).

// The linear algebra reads as its formulas, with indices.
#![allow(clippy::needless_range_loop)]

/// A bordered band SPD matrix, its factors and scratch.
#[derive(Clone, Debug, Default)]
pub struct ChainMatrix {
    n: usize,
    kd: usize,
    p: usize,
    /// Lower band of `T`, row `i` at `i·(kd+1)`: entry `d` is `T[i][i−d]`;
    /// after [`ChainMatrix::factor`], of `L`.
    band: Vec<f64>,
    /// `B` (m×p), row-major: `B[i][j]` at `i·p + j`; after factoring, `Z`.
    border: Vec<f64>,
    /// `C` (p×p); after factoring, the Schur complement's Cholesky factor.
    corner: DenseSpd,
    /// Scratch of length p.
    tmp: Vec<f64>,
}

/// The matrix was not positive definite (a pivot ≤ 0 at this unknown).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositive(pub usize);

impl ChainMatrix {
    /// Zeroes a matrix of `n` unknowns, half-bandwidth `kd` and border `p`
    /// (`p = 0`: an open chain; `p ≤ n`).
    pub fn reset(&mut self, n: usize, kd: usize, p: usize) {
        assert!(p <= n, "border {p} larger than the chain {n}");
        let m = n - p;
        self.n = n;
        self.kd = kd;
        self.p = p;
        fit(&mut self.band, m * (kd + 1));
        fit(&mut self.border, m * p);
        self.corner.reset(p);
        fit(&mut self.tmp, p);
    }

    /// Unknowns.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True for a matrix without unknowns.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// `A[i][j] += v` and `A[j][i] += v` (once for `i == j`). Entries of the
    /// interior farther apart than `kd` are a caller's error (debug panic,
    /// ignored in release).
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        let m = self.n - self.p;
        if i < m {
            let d = i - j;
            debug_assert!(
                d <= self.kd,
                "entry ({i}, {j}) outside the band {}",
                self.kd
            );
            if d <= self.kd {
                self.band[i * (self.kd + 1) + d] += v;
            }
        } else if j < m {
            self.border[j * self.p + (i - m)] += v;
        } else {
            self.corner.add(i - m, j - m, v);
        }
    }

    /// Factors in place; afterwards only [`ChainMatrix::solve`] may be
    /// called until the next [`ChainMatrix::reset`].
    pub fn factor(&mut self) -> Result<(), NotPositive> {
        let (n, kd, p) = (self.n, self.kd, self.p);
        let m = n - p;
        let w = kd + 1;
        // T = L Lᵀ, row by row.
        for i in 0..m {
            let j0 = i.saturating_sub(kd);
            for j in j0..=i {
                let mut s = self.band[i * w + (i - j)];
                for k in j0.max(j.saturating_sub(kd))..j {
                    s -= self.band[i * w + (i - k)] * self.band[j * w + (j - k)];
                }
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return Err(NotPositive(i));
                    }
                    self.band[i * w] = s.sqrt();
                } else {
                    self.band[i * w + (i - j)] = s / self.band[j * w];
                }
            }
        }
        if p == 0 {
            return Ok(());
        }
        // Y = L⁻¹B, column by column, in place in the border.
        for c in 0..p {
            for i in 0..m {
                let mut s = self.border[i * p + c];
                for k in i.saturating_sub(kd)..i {
                    s -= self.band[i * w + (i - k)] * self.border[k * p + c];
                }
                self.border[i * p + c] = s / self.band[i * w];
            }
        }
        // S = C − YᵀY with Y = L⁻¹B (BᵀT⁻¹B = YᵀY).
        for a in 0..p {
            for b in 0..=a {
                let mut s = 0.0;
                for i in 0..m {
                    s += self.border[i * p + a] * self.border[i * p + b];
                }
                self.corner.add(a, b, -s);
            }
        }
        // back: Lᵀ Z = Y, so the border holds Z = T⁻¹B.
        for c in 0..p {
            for i in (0..m).rev() {
                let mut s = self.border[i * p + c];
                for k in i + 1..(i + kd + 1).min(m) {
                    s -= self.band[k * w + (k - i)] * self.border[k * p + c];
                }
                self.border[i * p + c] = s / self.band[i * w];
            }
        }
        // S = L_S L_Sᵀ.
        self.corner
            .factor()
            .map_err(|NotPositive(a)| NotPositive(m + a))?;
        Ok(())
    }

    /// Solves `A x = b` in place (`b` of length `n`), after
    /// [`ChainMatrix::factor`].
    pub fn solve(&mut self, b: &mut [f64]) {
        let (n, kd, p) = (self.n, self.kd, self.p);
        let m = n - p;
        let w = kd + 1;
        let (b1, b2) = b[..n].split_at_mut(m);
        // r = b₂ − Zᵀb₁ (= b₂ − BᵀT⁻¹b₁), from the original b₁.
        for (c, r) in self.tmp.iter_mut().enumerate() {
            let mut s = b2[c];
            for (i, x) in b1.iter().enumerate() {
                s -= self.border[i * p + c] * x;
            }
            *r = s;
        }
        // y = T⁻¹b₁
        for i in 0..m {
            let mut s = b1[i];
            for k in i.saturating_sub(kd)..i {
                s -= self.band[i * w + (i - k)] * b1[k];
            }
            b1[i] = s / self.band[i * w];
        }
        for i in (0..m).rev() {
            let mut s = b1[i];
            for k in i + 1..(i + kd + 1).min(m) {
                s -= self.band[k * w + (k - i)] * b1[k];
            }
            b1[i] = s / self.band[i * w];
        }
        if p == 0 {
            return;
        }
        // x₂ = S⁻¹r
        b2.copy_from_slice(&self.tmp);
        self.corner.solve(b2);
        // x₁ = y − Z x₂
        for (i, x) in b1.iter_mut().enumerate() {
            let z = &self.border[i * p..i * p + p];
            *x -= z.iter().zip(b2.iter()).map(|(z, x2)| z * x2).sum::<f64>();
        }
    }
}

fn fit(v: &mut Vec<f64>, len: usize) {
    v.clear();
    v.resize(len, 0.0);
}

/// A small dense symmetric positive definite matrix (a ring's `2N`
/// unknowns), its Cholesky factor and solve; no allocation once it fits.
#[derive(Clone, Debug, Default)]
pub struct DenseSpd {
    n: usize,
    /// Row-major `n × n`; the lower triangle holds `L` after factoring.
    a: Vec<f64>,
}

impl DenseSpd {
    /// Zeroes an `n × n` matrix.
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        fit(&mut self.a, n * n);
    }

    /// `A[i][j] += v` and `A[j][i] += v` (once for `i == j`).
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let n = self.n;
        self.a[i * n + j] += v;
        if i != j {
            self.a[j * n + i] += v;
        }
    }

    /// `A[i][j] += v` alone (the caller adds the mirror entry itself).
    #[inline]
    pub fn add_one(&mut self, i: usize, j: usize, v: f64) {
        self.a[i * self.n + j] += v;
    }

    /// `y = A x` (before factoring).
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        for (i, yi) in y[..n].iter_mut().enumerate() {
            *yi = self.a[i * n..(i + 1) * n]
                .iter()
                .zip(x)
                .map(|(a, b)| a * b)
                .sum();
        }
    }

    /// The entries, row-major `n × n`, to fill before factoring (the
    /// caller keeps the matrix symmetric).
    pub fn entries_mut(&mut self) -> &mut [f64] {
        &mut self.a
    }

    /// Cholesky `A = LLᵀ` in place, column by column (left-looking): column
    /// `j` of `L` below the diagonal is `Lᵢⱼ = (Aᵢⱼ − Lᵢ,..ⱼ·Lⱼ,..ⱼ)/Lⱼⱼ`,
    /// each a dot product of two contiguous row prefixes (Golub & Van Loan,
    /// §4.2.5), summed four at a time. Only the lower triangle is read;
    /// it holds `L` after.
    pub fn factor(&mut self) -> Result<(), NotPositive> {
        let n = self.n;
        for j in 0..n {
            let (head, rest) = self.a[..n * n].split_at_mut((j + 1) * n);
            let rj = &mut head[j * n..];
            let d = rj[j] - dot4(&rj[..j], &rj[..j]);
            if d.is_nan() || d <= 0.0 {
                return Err(NotPositive(j));
            }
            let d = d.sqrt();
            rj[j] = d;
            let inv = 1.0 / d;
            let rj = &rj[..j];
            for row in rest.chunks_exact_mut(n) {
                row[j] = (row[j] - dot4(&row[..j], rj)) * inv;
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place after [`DenseSpd::factor`]: `Ly = b` by
    /// row dot products, then `Lᵀx = y` by rows of `L` swept backward.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        for (i, row) in self.a.chunks_exact(n).enumerate().take(n) {
            b[i] = (b[i] - dot4(&row[..i], &b[..i])) / row[i];
        }
        for (i, row) in self.a.chunks_exact(n).enumerate().take(n).rev() {
            let x = b[i] / row[i];
            b[i] = x;
            for (y, l) in b[..i].iter_mut().zip(&row[..i]) {
                *y -= l * x;
            }
        }
    }
}

/// Matrices a [`DenseBatch`] holds side by side.
pub const LANES: usize = 4;

/// Up to [`LANES`] dense SPD matrices of one size `n`, stored entry by entry
/// side by side (`a[i·n + j][l]` is matrix `l`'s `Aᵢⱼ`), so that one pass of
/// [`DenseSpd::factor`]'s and [`DenseSpd::solve`]'s loops does the same
/// operation for every lane at once (it vectorises across the lanes). Each
/// lane gets exactly [`DenseSpd`]'s operations in the same order, so its
/// factor and solution are those of [`DenseSpd`] bit for bit
/// (`dense_batch_is_dense_spd_lane_by_lane`); a lane without a matrix holds
/// the base matrix the lanes share ([`DenseBatch::reset_to`]), and solves to
/// zero for a zero right-hand side.
#[derive(Clone, Debug, Default)]
pub struct DenseBatch {
    n: usize,
    used: usize,
    a: Vec<[f64; LANES]>,
}

impl DenseBatch {
    /// Empties the batch for matrices of size `n`, every lane holding
    /// `base` (row-major `n × n`, symmetric positive definite), the part
    /// the matrices share.
    pub fn reset_to(&mut self, n: usize, base: &[f64]) {
        self.n = n;
        self.used = 0;
        self.a.clear();
        self.a.extend(base[..n * n].iter().map(|&v| [v; LANES]));
    }

    /// The matrices' size.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Lanes in use.
    pub fn len(&self) -> usize {
        self.used
    }

    /// No lane in use.
    pub fn is_empty(&self) -> bool {
        self.used == 0
    }

    /// Whether another matrix of size `n` fits.
    pub fn fits(&self, n: usize) -> bool {
        self.n == n && self.used < LANES
    }

    /// Takes the next lane, to fill through [`Lane`] before factoring; it
    /// holds the base, as every lane does after [`DenseBatch::reset_to`].
    pub fn next_lane(&mut self) -> (usize, Lane<'_>) {
        let (n, l) = (self.n, self.used);
        assert!(l < LANES, "a full batch");
        self.used += 1;
        let a = &mut self.a[..n * n];
        (l, Lane { n, l, a })
    }

    /// [`DenseSpd::factor`] of every lane; `Err((lane, NotPositive))` names
    /// the lowest lane whose matrix is not positive definite (a lane that
    /// fails is carried on with a unit pivot, so that the others finish).
    pub fn factor(&mut self) -> Result<(), (usize, NotPositive)> {
        let n = self.n;
        let mut failed = [None; LANES];
        for j in 0..n {
            let (head, rest) = self.a[..n * n].split_at_mut((j + 1) * n);
            let rj = &mut head[j * n..];
            let s = dot4_lanes(&rj[..j], &rj[..j]);
            let mut inv = [0.0; LANES];
            for l in 0..LANES {
                let mut d = rj[j][l] - s[l];
                if d.is_nan() || d <= 0.0 {
                    failed[l].get_or_insert(j);
                    d = 1.0;
                }
                let d = d.sqrt();
                rj[j][l] = d;
                inv[l] = 1.0 / d;
            }
            let rj = &rj[..j];
            for row in rest.chunks_exact_mut(n) {
                let s = dot4_lanes(&row[..j], rj);
                for l in 0..LANES {
                    row[j][l] = (row[j][l] - s[l]) * inv[l];
                }
            }
        }
        match failed
            .iter()
            .enumerate()
            .find_map(|(l, f)| f.map(|j| (l, j)))
        {
            Some((l, j)) => Err((l, NotPositive(j))),
            None => Ok(()),
        }
    }

    /// [`DenseSpd::solve`] of every lane, in place: `b[i][l]` is lane `l`'s
    /// `bᵢ`.
    pub fn solve(&self, b: &mut [[f64; LANES]]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        for (i, row) in self.a.chunks_exact(n).enumerate().take(n) {
            let s = dot4_lanes(&row[..i], &b[..i]);
            for l in 0..LANES {
                b[i][l] = (b[i][l] - s[l]) / row[i][l];
            }
        }
        for (i, row) in self.a.chunks_exact(n).enumerate().take(n).rev() {
            let mut x = [0.0; LANES];
            for l in 0..LANES {
                x[l] = b[i][l] / row[i][l];
            }
            b[i] = x;
            for (y, r) in b[..i].iter_mut().zip(&row[..i]) {
                for l in 0..LANES {
                    y[l] -= r[l] * x[l];
                }
            }
        }
    }
}

/// One lane of a [`DenseBatch`] ([`DenseBatch::next_lane`]), to fill.
pub struct Lane<'a> {
    n: usize,
    l: usize,
    a: &'a mut [[f64; LANES]],
}

impl Lane<'_> {
    /// `A[i][j] += v` and `A[j][i] += v` (once for `i == j`), as
    /// [`DenseSpd::add`].
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let (n, l) = (self.n, self.l);
        self.a[i * n + j][l] += v;
        if i != j {
            self.a[j * n + i][l] += v;
        }
    }
}

/// [`dot4`] of each lane.
#[inline]
fn dot4_lanes(a: &[[f64; LANES]], b: &[[f64; LANES]]) -> [f64; LANES] {
    let mut s = [[0.0; LANES]; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let mut tail = [0.0; LANES];
    for (x, y) in a4.remainder().iter().zip(b4.remainder()) {
        for l in 0..LANES {
            tail[l] += x[l] * y[l];
        }
    }
    for (x, y) in a4.zip(b4) {
        for c in 0..4 {
            for l in 0..LANES {
                s[c][l] += x[c][l] * y[c][l];
            }
        }
    }
    std::array::from_fn(|l| (s[0][l] + s[1][l]) + (s[2][l] + s[3][l]) + tail[l])
}

/// `Σ aₖbₖ` in four running sums (so that it vectorises).
pub fn dot4(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a4
        .remainder()
        .iter()
        .zip(b4.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in a4.zip(b4) {
        for c in 0..4 {
            s[c] += x[c] * y[c];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}
