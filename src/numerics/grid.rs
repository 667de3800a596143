//! The uniform, doubly periodic, collocated Eulerian grid (paper §3).
//!
//! Node `(i, j)` sits at `x = i·hx`, `y = j·hy` (cm) for `i ∈ [0, nx)`,
//! `j ∈ [0, ny)`; the box is `[0, Lx) × [0, Ly)` and wraps in both
//! directions. Every Eulerian field is a flat `Vec<f64>` of length `nx·ny`
//! in **row-major order with x fastest**: the value at node `(i, j)` is at
//! index `j·nx + i` (see [`Grid::idx`]).

use serde::{Deserialize, Serialize};

/// Geometry of the periodic box and its grid. Lengths in cm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Box length along x (cm).
    pub lx: f64,
    /// Box length along y (cm).
    pub ly: f64,
    /// Mesh width along x, `lx / nx` (cm).
    pub hx: f64,
    /// Mesh width along y, `ly / ny` (cm).
    pub hy: f64,
}

impl Grid {
    /// A grid of `nx × ny` nodes on a periodic box `lx × ly` (cm).
    pub fn new(nx: usize, ny: usize, lx: f64, ly: f64) -> Self {
        Grid {
            nx,
            ny,
            lx,
            ly,
            hx: lx / nx as f64,
            hy: ly / ny as f64,
        }
    }

    /// Number of nodes, `nx·ny`.
    #[inline]
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Always false for a constructed grid (kept for clippy's `len` rule).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of node `(i, j)`: `j·nx + i`.
    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }

    /// Position (cm) of node `(i, j)`.
    #[inline]
    pub fn node(&self, i: usize, j: usize) -> [f64; 2] {
        [i as f64 * self.hx, j as f64 * self.hy]
    }

    /// The smaller mesh width, `min(hx, hy)` (cm): the `h` of the paper.
    #[inline]
    pub fn h(&self) -> f64 {
        self.hx.min(self.hy)
    }

    /// Cell area `hx·hy` (cm²): the quadrature weight of one node.
    #[inline]
    pub fn cell_area(&self) -> f64 {
        self.hx * self.hy
    }

    /// Wraps a position into the box `[0, lx) × [0, ly)`.
    #[inline]
    pub fn wrap(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0].rem_euclid(self.lx), p[1].rem_euclid(self.ly)]
    }

    /// Minimum-image separation `b − a` in the periodic box (cm).
    #[inline]
    pub fn min_image(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        let mut dx = b[0] - a[0];
        let mut dy = b[1] - a[1];
        dx -= self.lx * (dx / self.lx).round();
        dy -= self.ly * (dy / self.ly).round();
        [dx, dy]
    }
}
