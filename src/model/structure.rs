//! Lagrangian structures: closed elastic rings (cell bodies) and tethered
//! walls (paper §2, Eqs. 3–4; SPEC §4).
//!
//! Elastic parameters are given as **continuum moduli** and turned into point
//! constants with the reference point spacing `Δs`, so that refining the
//! Lagrangian mesh keeps the physics:
//!
//! * stretching, tension per unit strain `k_s` (dyn/cm) → segment spring
//!   `S_t = k_s/Δs` (dyn/cm²); segment force `S_t (|b| − L₀) b/|b|`, rest
//!   length `L₀ = r·Δsₘ` with the rest-length ratio `r` (`r = 0` gives
//!   zero-rest-length springs);
//! * bending, modulus `κ_b` (dyn·cm, `E = ½κ_b∫(κ − κ⁰)² ds`) → the
//!   rotation-invariant cross-product form
//!   `E = ½ S_b Σₘ (aₘ × bₘ − cₘ⁰)²`, `aₘ = Xₘ − Xₘ₋₁`, `bₘ = Xₘ₊₁ − Xₘ`,
//!   with `S_b = κ_b/Δs⁵` (dyn/cm⁴), since `a × b ≈ Δs³κ`;
//! * wall tethers, stiffness per unit length `κ_w` (dyn/cm³) → point tether
//!   `K = κ_w Δs` (dyn/cm²), force `K (anchor − X)`.
//!
//! Point forces are forces per unit depth (dyn/cm), the `f ds` of Eq. 3.
//! Positions are in cm and are **not** wrapped: a structure's points stay
//! contiguous in space, the delta kernel wraps indices (see [`crate::numerics::delta`]).

use serde::{Deserialize, Serialize};

/// Point constants of a ring, derived from continuum moduli.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RingConstants {
    /// Segment spring `S_t` (dyn/cm²).
    pub stretch: f64,
    /// Cross-product bending constant `S_b` (dyn/cm⁴).
    pub bend: f64,
}

impl RingConstants {
    /// `S_t = k_s/Δs`, `S_b = κ_b/Δs⁵` for moduli `k_s` (dyn/cm), `κ_b`
    /// (dyn·cm) and reference spacing `ds` (cm).
    pub fn from_moduli(stretch_modulus: f64, bending_modulus: f64, ds: f64) -> Self {
        RingConstants {
            stretch: stretch_modulus / ds,
            bend: bending_modulus / ds.powi(5),
        }
    }
}

/// A closed elastic ring of `N` points (an immersed cell body).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ring {
    /// Current point positions (cm), counter-clockwise.
    pub points: Vec<[f64; 2]>,
    /// Rest length of segment `m → m+1` (cm), already scaled by the ratio.
    pub rest_length: Vec<f64>,
    /// Reference cross product `aₘ × bₘ` at vertex `m` (cm²).
    pub rest_cross: Vec<f64>,
    /// Point constants.
    pub k: RingConstants,
}

/// Points per ring for the automatic choice: `N = round(15 R / h)`, the
/// paper's 12 points for R = 0.5 µm at h = 0.625 µm (spacing ≈ 0.42 h ≈ h/2),
/// giving 6, 12, 24, 48 points on the 64×32 … 512×256 grids.
pub fn auto_ring_points(radius: f64, h: f64) -> usize {
    ((15.0 * radius / h).round() as usize).max(3)
}

/// The regular `n`-gon of radius `r` about `c`, first point at angle `phase`.
pub fn circle_points(c: [f64; 2], r: f64, n: usize, phase: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|m| {
            let t = phase + 2.0 * std::f64::consts::PI * m as f64 / n as f64;
            [c[0] + r * t.cos(), c[1] + r * t.sin()]
        })
        .collect()
}

/// Chord of the regular `n`-gon of radius `r`: `2r sin(π/n)` (cm).
pub fn polygon_spacing(r: f64, n: usize) -> f64 {
    2.0 * r * (std::f64::consts::PI / n as f64).sin()
}

/// `a × b` (z component).
#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

impl Ring {
    /// A ring whose reference (stress-free) shape is `reference` and whose
    /// current shape is `current` (same number of points, counter-clockwise).
    /// `rest_ratio` scales the reference segment lengths (0 = zero rest length).
    pub fn new(
        reference: &[[f64; 2]],
        current: Vec<[f64; 2]>,
        rest_ratio: f64,
        k: RingConstants,
    ) -> Self {
        let n = reference.len();
        assert_eq!(
            n,
            current.len(),
            "reference and current shapes differ in size"
        );
        let seg = |m: usize| sub(reference[(m + 1) % n], reference[m]);
        let rest_length = (0..n)
            .map(|m| {
                let b = seg(m);
                rest_ratio * (b[0] * b[0] + b[1] * b[1]).sqrt()
            })
            .collect();
        let rest_cross = (0..n)
            .map(|m| cross(seg((m + n - 1) % n), seg(m)))
            .collect();
        Ring {
            points: current,
            rest_length,
            rest_cross,
            k,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True for a ring without points (never built by this crate).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Centroid: the mean of the points (cm). Points are unwrapped, so this is
    /// the minimum-image centroid also for a ring straddling the seam.
    pub fn centroid(&self) -> [f64; 2] {
        centroid(&self.points)
    }

    /// Enclosed area by the shoelace formula (cm²), positive counter-clockwise
    /// ([`shoelace_area`]).
    pub fn area(&self) -> f64 {
        shoelace_area(&self.points)
    }

    /// Aspect ratio: the largest over the smallest distance of a point from
    /// the centroid (1 for a regular polygon; a/b for points on an ellipse
    /// of semi-axes a ≥ b that include its vertices).
    pub fn aspect_ratio(&self) -> f64 {
        let c = self.centroid();
        let (lo, hi) = self
            .points
            .iter()
            .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            });
        hi / lo
    }

    /// The ring's own orientation (rad): the phase of the first Fourier mode
    /// of the points about the centroid, `arg Σₘ (Xₘ − X̄) e^{−2πim/N}`.
    /// A rigid rotation by β of the reference circle gives β. `basis[m]`
    /// holds `(cos, sin)` of `2πm/N`.
    pub fn orientation_with(&self, basis: &[[f64; 2]]) -> f64 {
        let c = self.centroid();
        let (mut re, mut im) = (0.0, 0.0);
        for (p, b) in self.points.iter().zip(basis) {
            let (x, y) = (p[0] - c[0], p[1] - c[1]);
            // (x + iy)(cos − i sin)
            re += x * b[0] + y * b[1];
            im += y * b[0] - x * b[1];
        }
        im.atan2(re)
    }

    /// [`Ring::orientation_with`], computing the basis.
    pub fn orientation(&self) -> f64 {
        let n = self.points.len();
        let basis: Vec<[f64; 2]> = (0..n)
            .map(|m| {
                let t = std::f64::consts::TAU * m as f64 / n as f64;
                [t.cos(), t.sin()]
            })
            .collect();
        self.orientation_with(&basis)
    }

    /// Elastic point forces (dyn/cm) of stretching and bending, written into
    /// `out` (length `N`). The forces sum to zero and exert no net torque.
    pub fn elastic_forces(&self, out: &mut [[f64; 2]]) {
        let p = &self.points;
        let n = p.len();
        for f in out.iter_mut() {
            *f = [0.0, 0.0];
        }
        let (st, sb) = (self.k.stretch, self.k.bend);
        for m in 0..n {
            let mp = if m + 1 == n { 0 } else { m + 1 };
            let mm = if m == 0 { n - 1 } else { m - 1 };
            let b = sub(p[mp], p[m]);
            // stretching of segment m → m+1
            let len = (b[0] * b[0] + b[1] * b[1]).sqrt();
            if len > 0.0 {
                let t = st * (len - self.rest_length[m]) / len;
                out[m][0] += t * b[0];
                out[m][1] += t * b[1];
                out[mp][0] -= t * b[0];
                out[mp][1] -= t * b[1];
            }
            // bending at vertex m: f = −S_b (c − c⁰) ∂c/∂X
            let a = sub(p[m], p[mm]);
            let d = sb * (cross(a, b) - self.rest_cross[m]);
            out[mm][0] += d * b[1];
            out[mm][1] -= d * b[0];
            out[mp][0] += d * a[1];
            out[mp][1] -= d * a[0];
            out[m][0] -= d * (a[1] + b[1]);
            out[m][1] += d * (a[0] + b[0]);
        }
    }

    /// Elastic energy (dyn·cm/cm = dyn): `½S_tΣ(|b|−L₀)² + ½S_bΣ(a×b − c⁰)²`.
    pub fn elastic_energy(&self) -> f64 {
        let p = &self.points;
        let n = p.len();
        let mut e = 0.0;
        for m in 0..n {
            let b = sub(p[(m + 1) % n], p[m]);
            let a = sub(p[m], p[(m + n - 1) % n]);
            let l = (b[0] * b[0] + b[1] * b[1]).sqrt() - self.rest_length[m];
            let c = cross(a, b) - self.rest_cross[m];
            e += 0.5 * self.k.stretch * l * l + 0.5 * self.k.bend * c * c;
        }
        e
    }

    /// Shifts every point by `d` (cm).
    pub fn translate(&mut self, d: [f64; 2]) {
        for p in &mut self.points {
            p[0] += d[0];
            p[1] += d[1];
        }
    }
}

/// The shoelace formula `A = ½ Σₘ Xₘ × Xₘ₊₁` in absolute coordinates (cm²),
/// positive counter-clockwise: the cells' reported and grown areas, kept in
/// this form so that their numbers stay as they were; the semi-implicit area
/// steps take [`polygon_area`], about the first point.
pub fn shoelace_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    0.5 * (0..n)
        .map(|m| cross(points[m], points[(m + 1) % n]))
        .sum::<f64>()
}

/// The area a closed polygon encloses (cm²), positive counter-clockwise:
/// the shoelace formula `A = ½ Σₘ Xₘ × Xₘ₊₁`, taken about the first point
/// (the same quadratic form, since it is translation invariant, without
/// the cancellation of coordinates far from the origin). Of any closed
/// sequence of vectors, e.g. velocities: `A(V)`, the polygon's `Δt²`
/// area change when its points move along straight lines.
pub fn polygon_area(points: &[[f64; 2]]) -> f64 {
    let Some(&o) = points.first() else {
        return 0.0;
    };
    let n = points.len();
    0.5 * (0..n)
        .map(|m| cross(sub(points[m], o), sub(points[(m + 1) % n], o)))
        .sum::<f64>()
}

/// `∂A/∂Xₖ = ½ (Yₖ₊₁ − Yₖ₋₁, Xₖ₋₁ − Xₖ₊₁)` of [`polygon_area`] (cm): the
/// normal at point `k` (outward for a counter-clockwise polygon) times half
/// its chord.
#[inline]
pub fn area_gradient(points: &[[f64; 2]], k: usize) -> [f64; 2] {
    let n = points.len();
    let (a, b) = (points[(k + n - 1) % n], points[(k + 1) % n]);
    [0.5 * (b[1] - a[1]), 0.5 * (a[0] - b[0])]
}

/// `Φ = Σₖ ∂A/∂Xₖ · Vₖ` (cm²/s): the rate at which the polygon's area
/// changes as its points move with `v`, the flux of `v` out through it.
/// Moving the points by `ΔtV` changes the area by exactly
/// `ΔtΦ + Δt² A(V)` ([`polygon_area`] of `v`).
pub fn area_rate(points: &[[f64; 2]], v: &[[f64; 2]]) -> f64 {
    (0..points.len())
        .map(|k| {
            let g = area_gradient(points, k);
            g[0] * v[k][0] + g[1] * v[k][1]
        })
        .sum()
}

/// Mean of a set of points.
pub fn centroid(points: &[[f64; 2]]) -> [f64; 2] {
    let n = points.len().max(1) as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
    [sx / n, sy / n]
}

/// A wall: a polyline of points tethered to fixed anchors and joined by
/// stretching springs (paper Eq. 4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Current point positions (cm).
    pub points: Vec<[f64; 2]>,
    /// Fixed anchor of each point (cm).
    pub anchors: Vec<[f64; 2]>,
    /// Period offset closing the polyline across the periodic seam
    /// (last point joins `points[0] + offset`), or `None` for an open one.
    pub closing: Option<[f64; 2]>,
    /// Rest length of segment `m → m+1` (cm).
    pub rest_length: Vec<f64>,
    /// Point tether constant `K = κ_w Δs` (dyn/cm²).
    pub tether: f64,
    /// Segment spring `S = k_s/Δs` (dyn/cm²).
    pub stretch: f64,
}

/// Points along a polyline at spacing as close to `ds` as whole
/// subdivisions of each segment allow (`count`, if given, fixes the total
/// and spaces them uniformly in arclength). The polyline is closed across the
/// seam when its last vertex is its first shifted by `period` (returned).
pub fn polyline_points(
    vertices: &[[f64; 2]],
    ds: f64,
    count: Option<usize>,
    periods: [f64; 2],
) -> (Vec<[f64; 2]>, Option<[f64; 2]>) {
    let first = vertices[0];
    let last = vertices[vertices.len() - 1];
    let off = sub(last, first);
    let tol = 1e-9 * periods[0].max(periods[1]);
    let closing = [
        [periods[0], 0.0],
        [-periods[0], 0.0],
        [0.0, periods[1]],
        [0.0, -periods[1]],
    ]
    .into_iter()
    .find(|p| (off[0] - p[0]).abs() < tol && (off[1] - p[1]).abs() < tol);
    let seg_len: Vec<f64> = vertices
        .windows(2)
        .map(|w| {
            let d = sub(w[1], w[0]);
            (d[0] * d[0] + d[1] * d[1]).sqrt()
        })
        .collect();
    let total: f64 = seg_len.iter().sum();
    let mut pts = Vec::new();
    match count {
        Some(n) => {
            let intervals = if closing.is_some() {
                n
            } else {
                n.saturating_sub(1).max(1)
            };
            let step = total / intervals as f64;
            for k in 0..n {
                let mut s = k as f64 * step;
                let mut seg = 0;
                while seg + 1 < seg_len.len() && s > seg_len[seg] {
                    s -= seg_len[seg];
                    seg += 1;
                }
                let t = if seg_len[seg] > 0.0 {
                    s / seg_len[seg]
                } else {
                    0.0
                };
                let (a, b) = (vertices[seg], vertices[seg + 1]);
                pts.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        None => {
            for (w, &l) in vertices.windows(2).zip(&seg_len) {
                let n = ((l / ds).round() as usize).max(1);
                for k in 0..n {
                    let t = k as f64 / n as f64;
                    pts.push([
                        w[0][0] + t * (w[1][0] - w[0][0]),
                        w[0][1] + t * (w[1][1] - w[0][1]),
                    ]);
                }
            }
            if closing.is_none() {
                pts.push(last);
            }
        }
    }
    (pts, closing)
}

impl Wall {
    /// A wall at rest on its anchors `points`, with tether stiffness per
    /// length `tether_modulus` (dyn/cm³) and stretching modulus (dyn/cm).
    pub fn new(
        points: Vec<[f64; 2]>,
        closing: Option<[f64; 2]>,
        tether_modulus: f64,
        stretch_modulus: f64,
    ) -> Self {
        let n = points.len();
        let nseg = if closing.is_some() { n } else { n - 1 };
        let rest_length: Vec<f64> = (0..nseg)
            .map(|m| {
                let b = Self::segment_of(&points, closing, m);
                (b[0] * b[0] + b[1] * b[1]).sqrt()
            })
            .collect();
        let ds = rest_length.iter().sum::<f64>() / nseg.max(1) as f64;
        Wall {
            anchors: points.clone(),
            points,
            closing,
            rest_length,
            tether: tether_modulus * ds,
            stretch: stretch_modulus / ds,
        }
    }

    pub(crate) fn segment_of(p: &[[f64; 2]], closing: Option<[f64; 2]>, m: usize) -> [f64; 2] {
        let n = p.len();
        if m + 1 < n {
            sub(p[m + 1], p[m])
        } else {
            let o = closing.unwrap_or([0.0, 0.0]);
            [p[0][0] + o[0] - p[m][0], p[0][1] + o[1] - p[m][1]]
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True for a wall without points (never built by this crate).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Tether and stretching point forces (dyn/cm) written into `out`.
    pub fn elastic_forces(&self, out: &mut [[f64; 2]]) {
        let n = self.points.len();
        for ((f, p), a) in out.iter_mut().zip(&self.points).zip(&self.anchors) {
            *f = [self.tether * (a[0] - p[0]), self.tether * (a[1] - p[1])];
        }
        for (m, &l0) in self.rest_length.iter().enumerate() {
            let b = Self::segment_of(&self.points, self.closing, m);
            let len = (b[0] * b[0] + b[1] * b[1]).sqrt();
            if len > 0.0 {
                let t = self.stretch * (len - l0) / len;
                let mp = if m + 1 == n { 0 } else { m + 1 };
                out[m][0] += t * b[0];
                out[m][1] += t * b[1];
                out[mp][0] -= t * b[0];
                out[mp][1] -= t * b[1];
            }
        }
    }

    /// Anchor segment `m` (`anchors[m]` to the next anchor, the closing one
    /// for the last), if it exists.
    pub fn anchor_segment(&self, m: usize) -> Option<([f64; 2], [f64; 2])> {
        let n = self.anchors.len();
        if m >= self.rest_length.len() {
            return None;
        }
        let a = self.anchors[m];
        if m + 1 < n {
            Some((a, self.anchors[m + 1]))
        } else {
            let o = self.closing.unwrap_or([0.0, 0.0]);
            Some((a, [self.anchors[0][0] + o[0], self.anchors[0][1] + o[1]]))
        }
    }

    /// The anchor polyline's segments `(a, b)` (cm), closing one included.
    pub fn anchor_segments(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        let n = self.anchors.len();
        let nseg = self.rest_length.len();
        (0..nseg).map(move |m| {
            let a = self.anchors[m];
            if m + 1 < n {
                (a, self.anchors[m + 1])
            } else {
                let o = self.closing.unwrap_or([0.0, 0.0]);
                (a, [self.anchors[0][0] + o[0], self.anchors[0][1] + o[1]])
            }
        })
    }

    /// Largest displacement of a point from its anchor (cm).
    pub fn max_displacement(&self) -> f64 {
        self.points
            .iter()
            .zip(&self.anchors)
            .map(|(p, a)| ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2)).sqrt())
            .fold(0.0, f64::max)
    }
}

/// Distance from point `p` to the segment `ab`.
fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = sub(b, a);
    let ap = sub(p, a);
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// Distance between the closed segments `pq` and `ab` (0 when they cross).
pub fn segment_distance(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let o = |u: [f64; 2], v: [f64; 2], w: [f64; 2]| cross(sub(v, u), sub(w, u));
    let (d1, d2) = (o(a, b, p), o(a, b, q));
    let (d3, d4) = (o(p, q, a), o(p, q, b));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return 0.0;
    }
    point_segment_distance(p, a, b)
        .min(point_segment_distance(q, a, b))
        .min(point_segment_distance(a, p, q))
        .min(point_segment_distance(b, p, q))
}

/// Distance from `p` to the segment `ab`, taking the image of `p` nearest
/// the segment's midpoint (periodic box).
pub fn segment_point_distance(
    grid: &crate::numerics::grid::Grid,
    a: [f64; 2],
    b: [f64; 2],
    p: [f64; 2],
) -> f64 {
    let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
    let d = grid.min_image(mid, p);
    point_segment_distance([mid[0] + d[0], mid[1] + d[1]], a, b)
}

/// Distance from `p` to a wall's anchor polyline, minimum image in the box.
pub fn distance_to_wall(grid: &crate::numerics::grid::Grid, wall: &Wall, p: [f64; 2]) -> f64 {
    wall.anchor_segments()
        .map(|(a, b)| segment_point_distance(grid, a, b, p))
        .fold(f64::INFINITY, f64::min)
}

/// Grid edges that touch a wall's anchor polyline: for each node `k`,
/// `x[k]` is the edge to its +x neighbour and `y[k]` the edge to its +y
/// neighbour; each holds the index of the (first) wall touching it, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockedEdges {
    /// Edge `(i, j)–(i+1, j)`.
    pub x: Vec<Option<u16>>,
    /// Edge `(i, j)–(i, j+1)`.
    pub y: Vec<Option<u16>>,
}

/// The edges blocked by walls: an edge is blocked if it comes within
/// `1e-6 h` of a wall's anchor polyline (so a node on a wall is cut off).
pub fn blocked_edges(grid: &crate::numerics::grid::Grid, walls: &[Wall]) -> BlockedEdges {
    let (nx, ny) = (grid.nx, grid.ny);
    let eps = 1e-6 * grid.h();
    let mut x = vec![None; nx * ny];
    let mut y = vec![None; nx * ny];
    for (wi, wall) in walls.iter().enumerate() {
        let id = Some(wi as u16);
        for (a, b) in wall.anchor_segments() {
            let i0 = (a[0].min(b[0]) / grid.hx).floor() as i64 - 1;
            let i1 = (a[0].max(b[0]) / grid.hx).ceil() as i64 + 1;
            let j0 = (a[1].min(b[1]) / grid.hy).floor() as i64 - 1;
            let j1 = (a[1].max(b[1]) / grid.hy).ceil() as i64 + 1;
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let p = [i as f64 * grid.hx, j as f64 * grid.hy];
                    let k =
                        (j.rem_euclid(ny as i64) as usize) * nx + i.rem_euclid(nx as i64) as usize;
                    if x[k].is_none() && segment_distance(p, [p[0] + grid.hx, p[1]], a, b) < eps {
                        x[k] = id;
                    }
                    if y[k].is_none() && segment_distance(p, [p[0], p[1] + grid.hy], a, b) < eps {
                        y[k] = id;
                    }
                }
            }
        }
    }
    BlockedEdges { x, y }
}

/// The channel's fluid region: the grid nodes connected to `seed` (cm)
/// through grid edges that do not touch any wall's anchor polyline
/// (periodic in both directions). Nodes on a wall belong to no region.
///
/// Returns one flag per node (grid order `j·nx + i`), or `None` if `seed`'s
/// nearest node lies on a wall.
pub fn channel_region(
    grid: &crate::numerics::grid::Grid,
    walls: &[Wall],
    seed: [f64; 2],
) -> Option<Vec<bool>> {
    let (nx, ny) = (grid.nx, grid.ny);
    let edges = blocked_edges(grid, walls);
    let (bx, by) = (&edges.x, &edges.y);
    let si = ((seed[0] / grid.hx).round() as i64).rem_euclid(nx as i64) as usize;
    let sj = ((seed[1] / grid.hy).round() as i64).rem_euclid(ny as i64) as usize;
    let s = grid.idx(si, sj);
    // A node on a wall has all its edges blocked.
    let wl = if si == 0 { nx - 1 } else { si - 1 };
    let sl = if sj == 0 { ny - 1 } else { sj - 1 };
    if bx[s].is_some()
        && by[s].is_some()
        && bx[grid.idx(wl, sj)].is_some()
        && by[grid.idx(si, sl)].is_some()
    {
        return None;
    }
    let mut inside = vec![false; nx * ny];
    let mut stack = vec![s];
    inside[s] = true;
    while let Some(k) = stack.pop() {
        let (i, j) = (k % nx, k / nx);
        let e = grid.idx((i + 1) % nx, j);
        let w = grid.idx((i + nx - 1) % nx, j);
        let n = grid.idx(i, (j + 1) % ny);
        let so = grid.idx(i, (j + ny - 1) % ny);
        for (next, open) in [
            (e, bx[k].is_none()),
            (w, bx[w].is_none()),
            (n, by[k].is_none()),
            (so, by[so].is_none()),
        ] {
            if open && !inside[next] {
                inside[next] = true;
                stack.push(next);
            }
        }
    }
    Some(inside)
}

/// Whether two closed polygons overlap: a vertex of one lies inside the
/// other, or two edges cross. `b` is shifted by `shift` (cm) first (the
/// periodic image nearest `a`).
pub fn polygons_overlap(a: &[[f64; 2]], b: &[[f64; 2]], shift: [f64; 2]) -> bool {
    let b: Vec<[f64; 2]> = b
        .iter()
        .map(|p| [p[0] + shift[0], p[1] + shift[1]])
        .collect();
    let inside = |p: [f64; 2], poly: &[[f64; 2]]| {
        let mut odd = false;
        let n = poly.len();
        for i in 0..n {
            let (q, r) = (poly[i], poly[(i + 1) % n]);
            if (q[1] > p[1]) != (r[1] > p[1])
                && p[0] < q[0] + (p[1] - q[1]) * (r[0] - q[0]) / (r[1] - q[1])
            {
                odd = !odd;
            }
        }
        odd
    };
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    };
    let edges_cross = |p1, p2, q1, q2| {
        let d1 = cross(q1, q2, p1);
        let d2 = cross(q1, q2, p2);
        let d3 = cross(p1, p2, q1);
        let d4 = cross(p1, p2, q2);
        d1 * d2 < 0.0 && d3 * d4 < 0.0
    };
    if a.iter().any(|&p| inside(p, &b)) || b.iter().any(|&p| inside(p, a)) {
        return true;
    }
    let (na, nb) = (a.len(), b.len());
    (0..na).any(|i| (0..nb).any(|j| edges_cross(a[i], a[(i + 1) % na], b[j], b[(j + 1) % nb])))
}

/// The smallest distance between the points of two polygons (cm), `b`
/// shifted by `shift`.
pub fn polygons_gap(a: &[[f64; 2]], b: &[[f64; 2]], shift: [f64; 2]) -> f64 {
    a.iter()
        .flat_map(|p| {
            b.iter().map(move |q| {
                let (dx, dy) = (q[0] + shift[0] - p[0], q[1] + shift[1] - p[1]);
                dx.hypot(dy)
            })
        })
        .fold(f64::INFINITY, f64::min)
}
