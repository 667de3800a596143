//! Adhesion links between cells and between cells and walls (paper §2
//! Eq. 10, §4.1; SPEC §5).
//!
//! A link is a zero-rest-length linear spring between two IB points,
//! `f = S_L (X₂ − X₁)` on the first end and `−f` on the second (minimum
//! image across the periodic seam). Every Δt_L the links are updated,
//! **break first, then form**:
//!
//! * a cell–cell link longer than CC_B, a cell–wall link longer than CW_B,
//!   breaks;
//! * a cell pair whose centroids are closer than CC_F and that holds fewer
//!   than N_cc links gets one new link; a cell whose centroid is closer than
//!   CW_F to a wall (its anchor polyline) and that holds fewer than N_cw links
//!   to it gets one new link. The new link joins the closest pair of IB points
//!   that carry no link yet (at most one link per IB point, wall points
//!   included); at most one new link per pair per update.
//!
//! **Link sites, fixed in µm.** The paper's "at most one link … from any
//! given immersed boundary point" makes the number of links a ring or a
//! stretch of wall can hold grow with its points, i.e. as 1/h: 12 per cell
//! at 128×64, 24 at 256×128. So a linked point also blocks the neighbours
//! of its body closer than a site spacing (`links.ring_site_spacing_um`,
//! `links.wall_site_spacing_um`: the paper's point spacings at 128×64,
//! 2π·0.5/12 ≈ 0.26 µm on a ring and 80/256 = 0.3125 µm on a wall), rounded
//! to whole point spacings: `k = round(s/Δs) − 1` neighbours each side.
//! At 128×64 `k = 0` and the rule is the paper's; at 256×128 a linked ring
//! point blocks one neighbour each side, so a cell still holds at most 12
//! links. A spacing of 0 gives one link per IB point on every grid.
//!
//! **Decision:** a link is formed only if that closest free pair is no farther
//! apart than the breaking distance. The paper notes that "the initial length
//! of most links is less than this breaking distance"; a link born longer
//! would break at the next update without ever holding, and re-form and break
//! again at every update (measured: ~30 spurious breaks per ms in the Fig. 2
//! layout), which would hide the breaks that loads cause.
//!
//! **Facing ends (a selectable reading, off in the presets).** With
//! `links.form_max_angle_deg` below 180 a link's ring end must face the other
//! body: the angle between `X − c` and the direction from the centroid `c` to
//! the other centroid (or the wall point) is at most θ. Measured on Fig. 2
//! at 90°, 45° and 30°: no significant fall in the strong-link breaks
//! (docs/REPRODUCTION_NOTES.md).
//!
//! Candidate cell pairs come from a uniform bin grid of centroids with bins
//! at least CC_F wide, so an update costs O(cells). Pairs, cells and walls
//! are visited in identity order, so the result does not depend on the
//! storage order.

use serde::{Deserialize, Serialize};

/// The far end of a link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Target {
    /// Point `point` of the cell with identity `cell`.
    Cell {
        /// Cell identity.
        cell: u64,
        /// Point index on its ring.
        point: u32,
    },
    /// Point `point` of wall number `wall`.
    Wall {
        /// Wall index.
        wall: u32,
        /// Point index on the wall.
        point: u32,
    },
}

/// A link from point `point` of cell `cell` to `target`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Link {
    /// Identity of the cell at the first end.
    pub cell: u64,
    /// Point index on that cell's ring.
    pub point: u32,
    /// The other end.
    pub target: Target,
}

impl Link {
    /// True for a cell–wall link.
    pub fn is_wall(&self) -> bool {
        matches!(self.target, Target::Wall { .. })
    }

    /// The first end as a target.
    pub fn first(&self) -> Target {
        Target::Cell {
            cell: self.cell,
            point: self.point,
        }
    }

    /// True if the link touches cell `id`.
    pub fn touches_cell(&self, id: u64) -> bool {
        self.cell == id || matches!(self.target, Target::Cell { cell, .. } if cell == id)
    }
}

/// Link rules and stiffness (CGS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkParams {
    /// Cell–cell links on.
    pub cell_cell: bool,
    /// Cell–wall links on.
    pub cell_wall: bool,
    /// Point spring constant S_L (dyn/cm²), the same at every resolution.
    pub stiffness: f64,
    /// CC_F: centroid distance below which a cell–cell link may form (cm).
    pub cc_form: f64,
    /// CC_B: cell–cell link length beyond which it breaks (cm).
    pub cc_break: f64,
    /// CW_F: centroid–wall distance below which a cell–wall link may form (cm).
    pub cw_form: f64,
    /// CW_B: cell–wall link length beyond which it breaks (cm).
    pub cw_break: f64,
    /// A new link forms only if its length is at most this fraction of the
    /// break distance (1: up to the break distance, the paper's rule).
    pub form_fraction: f64,
    /// A new link's end on a ring must face the other body: the angle
    /// between the point's outward direction `X − c` (c the centroid) and
    /// the direction from c to the other cell's centroid (cell–cell) or to
    /// the wall point (cell–wall) is at most θ; this field is cos θ
    /// (−1: any free point, the paper's rule).
    pub form_cos: f64,
    /// Least spacing of two linked points on one ring (cm), as arc length
    /// of the cell's reference circle: a linked point blocks its neighbours
    /// closer than this; 0: one link per IB point, whatever their spacing.
    pub ring_site: f64,
    /// The same along a wall (cm).
    pub wall_site: f64,
    /// N_cc: most links between two cells.
    pub max_cc: u32,
    /// N_cw: most links between a cell and a wall.
    pub max_cw: u32,
    /// Cell radius (cm): how far ring points reach from the centroid.
    pub cell_radius: f64,
    /// With growth: the farthest any ring point may reach from its
    /// centroid (cm), fixed for the run, so that the wall search does not
    /// depend on the cells' sizes when it is built (a resumed run builds
    /// it again); `None`: measured on the cells at the first update.
    pub fixed_reach: Option<f64>,
}

/// What an update did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateCounts {
    /// Links broken.
    pub broken: u32,
    /// Links formed.
    pub formed: u32,
}

/// Reusable buffers of the neighbour search (workspace).
#[derive(Clone, Debug, Default)]
pub struct LinkWorkspace {
    /// Cell indices per bin.
    pub bins: Vec<Vec<u32>>,
    /// Candidate pairs (cell indices, i < j).
    pub pairs: Vec<(u32, u32)>,
    /// Whether each IB point (flat order: walls, then cells) carries a link
    /// or lies within a link site's spacing of one.
    used: Vec<bool>,
    /// Neighbours a linked point blocks on each side, per wall, then per cell.
    wall_k: Vec<u32>,
    cell_k: Vec<u32>,
    /// First flat index of each wall's points, then of each cell's.
    wall_off: Vec<usize>,
    cell_off: Vec<usize>,
    /// Bins of each wall's anchor points, built once (anchors are fixed).
    wall_bins: Vec<WallBins>,
    /// Candidate wall points of one query, sorted.
    near: Vec<u32>,
    /// Index of the cell with identity `id` at `[id]` (`u32::MAX`: none),
    /// rebuilt with the offsets while identities stay below a few times the
    /// number of cells; empty otherwise (then a binary search).
    index_of_id: Vec<u32>,
}

/// A uniform bin grid of one wall's anchor points, bins at least `reach`
/// wide, so the points within `reach` of any position lie in its 3×3 bins.
#[derive(Clone, Debug, Default)]
struct WallBins {
    nbx: usize,
    nby: usize,
    bins: Vec<Vec<u32>>,
}

impl WallBins {
    fn new(grid: &Grid, wall: &Wall, reach: f64) -> Self {
        let nbx = ((grid.lx / reach).floor() as usize).clamp(1, 256);
        let nby = ((grid.ly / reach).floor() as usize).clamp(1, 256);
        let mut bins = vec![Vec::new(); nbx * nby];
        for (q, a) in wall.anchors.iter().enumerate() {
            let (bx, by) = bin(grid, *a, nbx, nby);
            bins[by * nbx + bx].push(q as u32);
        }
        WallBins { nbx, nby, bins }
    }

    /// The points in the 3×3 bins around `p`, sorted, into `out`.
    fn near(&self, grid: &Grid, p: [f64; 2], out: &mut Vec<u32>) {
        out.clear();
        let (bx, by) = bin(grid, p, self.nbx, self.nby);
        let (xs, nxs) = neighbours(bx, self.nbx);
        let (ys, nys) = neighbours(by, self.nby);
        for &y in &ys[..nys] {
            for &x in &xs[..nxs] {
                out.extend_from_slice(&self.bins[y * self.nbx + x]);
            }
        }
        out.sort_unstable();
    }
}

fn bin(grid: &Grid, p: [f64; 2], nbx: usize, nby: usize) -> (usize, usize) {
    let w = grid.wrap(p);
    (
        ((w[0] / grid.lx * nbx as f64) as usize).min(nbx - 1),
        ((w[1] / grid.ly * nby as f64) as usize).min(nby - 1),
    )
}

impl LinkWorkspace {
    /// Rebuilds the flat offsets of walls and cells.
    fn offsets(&mut self, cells: &[Cell], walls: &[Wall]) {
        self.wall_off.clear();
        self.cell_off.clear();
        let mut o = 0;
        for w in walls {
            self.wall_off.push(o);
            o += w.len();
        }
        for c in cells {
            self.cell_off.push(o);
            o += c.ring.len();
        }
        self.index_of_id.clear();
        let max_id = cells.iter().map(|c| c.id).max().unwrap_or(0) as usize;
        if !cells.is_empty() && max_id < 16 * cells.len() + 1024 {
            self.index_of_id.resize(max_id + 1, u32::MAX);
            for (k, c) in cells.iter().enumerate() {
                self.index_of_id[c.id as usize] = k as u32;
            }
        }
    }

    /// Index of the cell with identity `id` (live; as [`cell_index`]),
    /// after [`LinkWorkspace::offsets`] on the same cells.
    fn cell_at(&self, cells: &[Cell], id: u64) -> usize {
        match self.index_of_id.get(id as usize) {
            Some(&k) if k != u32::MAX => k as usize,
            _ => cell_index(cells, id).expect("link to a live cell"),
        }
    }

    /// Rebuilds the offsets, each body's blocked neighbours and the
    /// used-point flags from the links.
    fn mark(&mut self, p: &LinkParams, cells: &[Cell], walls: &[Wall], links: &[Link]) {
        self.offsets(cells, walls);
        let o = self.cell_off.last().zip(cells.last()).map_or_else(
            || walls.iter().map(Wall::len).sum(),
            |(off, c)| off + c.ring.len(),
        );
        self.used.clear();
        self.used.resize(o, false);
        self.wall_k.clear();
        self.wall_k.extend(walls.iter().map(|w| {
            let n = w.rest_length.len().max(1) as f64;
            blocked_neighbours(p.wall_site, w.rest_length.iter().sum::<f64>() / n)
        }));
        self.cell_k.clear();
        self.cell_k.extend(cells.iter().map(|c| {
            let ds = std::f64::consts::TAU * p.cell_radius / c.ring.len().max(1) as f64;
            blocked_neighbours(p.ring_site, ds)
        }));
        for l in links {
            self.occupy(cells, walls, l.first());
            self.occupy(cells, walls, l.target);
        }
    }

    /// Marks the point `t` and the neighbours its link site blocks as used
    /// (after [`LinkWorkspace::mark`] on the same cells and walls).
    fn occupy(&mut self, cells: &[Cell], walls: &[Wall], t: Target) {
        let (off, n, k, closed, m) = match t {
            Target::Wall { wall, point } => {
                let w = wall as usize;
                let wl = &walls[w];
                (
                    self.wall_off[w],
                    wl.len(),
                    self.wall_k[w] as usize,
                    wl.closing.is_some(),
                    point as usize,
                )
            }
            Target::Cell { cell, point } => {
                let i = self.cell_at(cells, cell);
                (
                    self.cell_off[i],
                    cells[i].ring.len(),
                    self.cell_k[i] as usize,
                    true,
                    point as usize,
                )
            }
        };
        if closed {
            occupy_ring(&mut self.used[off..off + n], m, k);
        } else {
            self.used[off + m] = true;
            for j in 1..=k.min(n) {
                if m + j < n {
                    self.used[off + m + j] = true;
                }
                if m >= j {
                    self.used[off + m - j] = true;
                }
            }
        }
    }
}

/// Marks point `m` of a closed body (its flags `used`, one per point) and
/// the `k` neighbours on each side its link site blocks.
pub fn occupy_ring(used: &mut [bool], m: usize, k: usize) {
    let n = used.len();
    used[m] = true;
    for j in 1..=k.min(n / 2) {
        used[(m + j) % n] = true;
        used[(m + n - j) % n] = true;
    }
}

/// Neighbours on each side that a linked point blocks on a body whose
/// points are `ds` apart, for link sites `site` apart (same units):
/// `round(site/ds) − 1`, so that the linked points of one body are the
/// nearest whole number of point spacings to `site` apart; 0 for
/// `site = 0` (one link per IB point).
pub fn blocked_neighbours(site: f64, ds: f64) -> u32 {
    if site > 0.0 && ds > 0.0 {
        ((site / ds).round() as u32).saturating_sub(1)
    } else {
        0
    }
}

use crate::model::cell::{Cell, Event, EventKind};
use crate::model::structure::{segment_point_distance, Wall};
use crate::numerics::grid::Grid;

/// Index of the cell with identity `id` (cells are kept sorted by identity).
pub fn cell_index(cells: &[Cell], id: u64) -> Option<usize> {
    cells.binary_search_by_key(&id, |c| c.id).ok()
}

fn position(cells: &[Cell], walls: &[Wall], t: Target) -> [f64; 2] {
    match t {
        Target::Cell { cell, point } => {
            cells[cell_index(cells, cell).expect("link to a live cell")]
                .ring
                .points[point as usize]
        }
        Target::Wall { wall, point } => walls[wall as usize].points[point as usize],
    }
}

/// The link's vector `X₂ − X₁` (cm, minimum image).
pub fn link_vector(grid: &Grid, cells: &[Cell], walls: &[Wall], l: &Link) -> [f64; 2] {
    let a = position(
        cells,
        walls,
        Target::Cell {
            cell: l.cell,
            point: l.point,
        },
    );
    let b = position(cells, walls, l.target);
    grid.min_image(a, b)
}

/// Step 3: adds the link forces `S_L (X₂ − X₁)` on the first end and the
/// opposite on the second to the point forces `force` (flat order).
pub fn add_forces(
    p: &LinkParams,
    grid: &Grid,
    cells: &[Cell],
    walls: &[Wall],
    links: &[Link],
    ws: &mut LinkWorkspace,
    force: &mut [[f64; 2]],
) {
    if links.is_empty() {
        return;
    }
    ws.offsets(cells, walls);
    for l in links {
        // Each end's cell looked up once, for its position and its index.
        let ca = ws.cell_at(cells, l.cell);
        let xa = cells[ca].ring.points[l.point as usize];
        let a = ws.cell_off[ca] + l.point as usize;
        let (xb, b) = match l.target {
            Target::Cell { cell, point } => {
                let cb = ws.cell_at(cells, cell);
                (
                    cells[cb].ring.points[point as usize],
                    ws.cell_off[cb] + point as usize,
                )
            }
            Target::Wall { wall, point } => (
                walls[wall as usize].points[point as usize],
                ws.wall_off[wall as usize] + point as usize,
            ),
        };
        // As link_vector: X₂ − X₁, minimum image.
        let d = grid.min_image(xa, xb);
        let f = [p.stiffness * d[0], p.stiffness * d[1]];
        force[a][0] += f[0];
        force[a][1] += f[1];
        force[b][0] -= f[0];
        force[b][1] -= f[1];
    }
}

/// Every link's ends as flat point indices (walls' points first, then the
/// rings', as the force buffer): `(cell index of the first end, its flat
/// point, the cell index of the other end or `None` for a wall, its flat
/// point)`, into `out` (cleared).
pub fn ends(
    cells: &[Cell],
    walls: &[Wall],
    links: &[Link],
    ws: &mut LinkWorkspace,
    out: &mut Vec<(usize, usize, Option<usize>, usize)>,
) {
    out.clear();
    if links.is_empty() {
        return;
    }
    ws.offsets(cells, walls);
    for l in links {
        let ca = ws.cell_at(cells, l.cell);
        let a = ws.cell_off[ca] + l.point as usize;
        out.push(match l.target {
            Target::Cell { cell, point } => {
                let cb = ws.cell_at(cells, cell);
                (ca, a, Some(cb), ws.cell_off[cb] + point as usize)
            }
            Target::Wall { wall, point } => {
                (ca, a, None, ws.wall_off[wall as usize] + point as usize)
            }
        });
    }
}

fn dist2(grid: &Grid, a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = grid.min_image(a, b);
    d[0] * d[0] + d[1] * d[1]
}

/// One update at step `step`: break, then form (SPEC §5). Cell link counts
/// and the linked ⇒ nonmotile rule are applied; events are appended.
#[allow(clippy::too_many_arguments)]
pub fn update(
    p: &LinkParams,
    grid: &Grid,
    cells: &mut [Cell],
    walls: &[Wall],
    links: &mut Vec<Link>,
    ws: &mut LinkWorkspace,
    motility: (bool, bool),
    step: u64,
    events: &mut Vec<Event>,
) -> UpdateCounts {
    let mut counts = UpdateCounts::default();
    // Break first.
    let mut k = 0;
    while k < links.len() {
        let l = links[k];
        let d = link_vector(grid, cells, walls, &l);
        let len = d[0].hypot(d[1]);
        let limit = match l.target {
            Target::Wall { .. } => p.cw_break + reach_of(cells, l.cell),
            Target::Cell { cell, .. } => {
                p.cc_break + reach_of(cells, l.cell) + reach_of(cells, cell)
            }
        };
        if len > limit {
            links.swap_remove(k);
            counts.broken += 1;
            let (kind, other) = match l.target {
                Target::Cell { cell, .. } => (EventKind::CellCellLinkBroken, cell as f64),
                Target::Wall { wall, .. } => (EventKind::CellWallLinkBroken, wall as f64),
            };
            let at = cells[cell_index(cells, l.cell).expect("live")]
                .ring
                .centroid();
            events.push(Event {
                step,
                kind,
                cell: l.cell,
                value: other,
                at,
            });
        } else {
            k += 1;
        }
    }
    // Keep the list in a canonical order (swap_remove reorders it).
    links.sort_unstable_by_key(|l| (l.cell, l.point));
    ws.mark(p, cells, walls, links);

    // Form cell–cell links.
    if p.cell_cell && p.cc_form > 0.0 && p.max_cc > 0 {
        let widest = cells.iter().map(reach).fold(0.0, f64::max);
        candidate_pairs(grid, cells, p.cc_form + 2.0 * widest, ws);
        // taken out while links form (and put back), so the loop can mark
        // the workspace's used points
        let pairs = std::mem::take(&mut ws.pairs);
        for &(i, j) in &pairs {
            let (i, j) = (i as usize, j as usize);
            let (a, b) = (cells[i].id, cells[j].id);
            let extra = reach(&cells[i]) + reach(&cells[j]);
            if extra > 0.0 || widest > 0.0 {
                // the pair list was built for the widest reach: keep the
                // pairs within this pair's own
                let d = dist2(grid, cells[i].ring.centroid(), cells[j].ring.centroid());
                if d >= (p.cc_form + extra).powi(2) {
                    continue;
                }
            }
            let n = links
                .iter()
                .filter(|l| l.touches_cell(a) && l.touches_cell(b) && !l.is_wall())
                .count() as u32;
            if n >= p.max_cc {
                continue;
            }
            let (oa, ob) = (ws.cell_off[i], ws.cell_off[j]);
            let others = cells[j]
                .ring
                .points
                .iter()
                .enumerate()
                .map(|(q, x)| (q, *x));
            let (ca, cb) = (cells[i].ring.centroid(), cells[j].ring.centroid());
            let facing = |xa: [f64; 2], xb: [f64; 2]| {
                faces(grid, ca, xa, cb, p.form_cos) && faces(grid, cb, xb, ca, p.form_cos)
            };
            let best = closest_free_pair(
                grid,
                &cells[i].ring.points,
                oa,
                others,
                ob,
                &ws.used,
                facing,
            );
            if let Some((_, pi, qi)) =
                best.filter(|b| b.0 <= (p.form_fraction * (p.cc_break + extra)).powi(2))
            {
                let l = Link {
                    cell: a,
                    point: pi,
                    target: Target::Cell { cell: b, point: qi },
                };
                ws.occupy(cells, walls, l.first());
                ws.occupy(cells, walls, l.target);
                links.push(l);
                counts.formed += 1;
                events.push(Event {
                    step,
                    kind: EventKind::CellCellLinkFormed,
                    cell: a,
                    value: b as f64,
                    at: cells[i].ring.centroid(),
                });
            }
        }
        ws.pairs = pairs;
    }

    // Form cell–wall links.
    if p.cell_wall && p.cw_form > 0.0 && p.max_cw > 0 {
        if ws.wall_bins.len() != walls.len() {
            // every wall point within CW_F (segments) or CW_B of a ring point
            // (cells stay within a few radii of their centroid) is in reach
            let measured = || {
                cells
                    .iter()
                    .map(|c| {
                        let m = c.ring.centroid();
                        c.ring
                            .points
                            .iter()
                            .map(|q| dist2(grid, m, *q).sqrt())
                            .fold(0.0, f64::max)
                    })
                    .fold(p.cell_radius, f64::max)
            };
            let radius = p.fixed_reach.unwrap_or_else(measured);
            ws.wall_bins = walls
                .iter()
                .map(|w| {
                    let seg = w.rest_length.iter().cloned().fold(0.0, f64::max);
                    WallBins::new(grid, w, p.cw_form.max(p.cw_break + 4.0 * radius) + seg)
                })
                .collect();
        }
        for (i, cell) in cells.iter().enumerate() {
            let c = cell.ring.centroid();
            let id = cell.id;
            for (w, wall) in walls.iter().enumerate() {
                ws.wall_bins[w].near(grid, c, &mut ws.near);
                let mut dist = f64::INFINITY;
                for &q in &ws.near {
                    let q = q as usize;
                    for m in [
                        q.checked_sub(1)
                            .unwrap_or(wall.rest_length.len().saturating_sub(1)),
                        q,
                    ] {
                        if let Some((a, b)) = wall.anchor_segment(m) {
                            dist = dist.min(segment_point_distance(grid, a, b, c));
                        }
                    }
                }
                let extra = reach(cell);
                if dist >= p.cw_form + extra {
                    continue;
                }
                let wt = w as u32;
                let n = links
                    .iter()
                    .filter(|l| {
                        l.cell == id && matches!(l.target, Target::Wall { wall, .. } if wall == wt)
                    })
                    .count() as u32;
                if n >= p.max_cw {
                    continue;
                }

                let (oa, ow) = (ws.cell_off[i], ws.wall_off[w]);
                let others = ws
                    .near
                    .iter()
                    .map(|&q| (q as usize, wall.points[q as usize]));
                let facing = |xa: [f64; 2], xw: [f64; 2]| faces(grid, c, xa, xw, p.form_cos);
                let best = closest_free_pair(
                    grid,
                    &cells[i].ring.points,
                    oa,
                    others,
                    ow,
                    &ws.used,
                    facing,
                );
                if let Some((_, pi, qi)) =
                    best.filter(|b| b.0 <= (p.form_fraction * (p.cw_break + extra)).powi(2))
                {
                    let l = Link {
                        cell: id,
                        point: pi,
                        target: Target::Wall {
                            wall: wt,
                            point: qi,
                        },
                    };
                    ws.occupy(cells, walls, l.first());
                    ws.occupy(cells, walls, l.target);
                    links.push(l);
                    counts.formed += 1;
                    events.push(Event {
                        step,
                        kind: EventKind::CellWallLinkFormed,
                        cell: id,
                        value: w as f64,
                        at: c,
                    });
                }
            }
        }
    }
    links.sort_unstable_by_key(|l| (l.cell, l.point));

    // Link counts and the linked ⇒ nonmotile rule.
    let (swimming, remotile) = motility;
    for cell in cells.iter_mut() {
        let n = links.iter().filter(|l| l.touches_cell(cell.id)).count() as u32;
        cell.set_links(n, remotile, swimming);
    }
    counts
}

/// How far a cell's EPS widens its links' reach (cm): the thickness of
/// its EPS shell (`model::growth`), 0 without EPS.
fn reach(c: &Cell) -> f64 {
    if c.growth.eps > 0.0 {
        crate::model::cell::eps_reach(c.growth.biomass, c.growth.eps)
    } else {
        0.0
    }
}

fn reach_of(cells: &[Cell], id: u64) -> f64 {
    cell_index(cells, id).map_or(0.0, |k| reach(&cells[k]))
}

/// Whether point `x` of a body with centroid `c` faces `toward`: the angle
/// between `x − c` and `toward − c` (minimum image) has cosine at least
/// `cos` (−1 accepts every point).
fn faces(grid: &Grid, c: [f64; 2], x: [f64; 2], toward: [f64; 2], cos: f64) -> bool {
    if cos <= -1.0 {
        return true;
    }
    let u = grid.min_image(c, x);
    let v = grid.min_image(c, toward);
    let (uu, vv) = (u[0] * u[0] + u[1] * u[1], v[0] * v[0] + v[1] * v[1]);
    // u·v ≥ cos θ |u||v|
    u[0] * v[0] + u[1] * v[1] >= cos * (uu * vv).sqrt()
}

/// The closest pair of points carrying no link, one from `a` (flat offset
/// `oa`), one from `b` (index and position, flat offset `ob`), among the
/// pairs `ok` accepts, as `(squared distance, index in a, index in b)`;
/// ties go to the first found.
fn closest_free_pair(
    grid: &Grid,
    a: &[[f64; 2]],
    oa: usize,
    b: impl Iterator<Item = (usize, [f64; 2])> + Clone,
    ob: usize,
    used: &[bool],
    ok: impl Fn([f64; 2], [f64; 2]) -> bool,
) -> Option<(f64, u32, u32)> {
    let mut best: Option<(f64, u32, u32)> = None;
    for (pi, xa) in a.iter().enumerate() {
        if used[oa + pi] {
            continue;
        }
        for (qi, xb) in b.clone() {
            let d = dist2(grid, *xa, xb);
            if !used[ob + qi] && best.is_none_or(|b| d < b.0) && ok(*xa, xb) {
                best = Some((d, pi as u32, qi as u32));
            }
        }
    }
    best
}

/// Cell pairs (indices, i < j, sorted) whose centroids are closer than
/// `range`, from a uniform bin grid with bins at least `range` wide.
pub fn candidate_pairs(grid: &Grid, cells: &[Cell], range: f64, ws: &mut LinkWorkspace) {
    ws.pairs.clear();
    // bins at least `range` wide, at most 256 per axis (wider bins stay correct)
    let nbx = ((grid.lx / range).floor() as usize).clamp(1, 256);
    let nby = ((grid.ly / range).floor() as usize).clamp(1, 256);
    let nb = nbx * nby;
    if ws.bins.len() != nb {
        ws.bins.resize(nb, Vec::new());
    }
    for b in &mut ws.bins {
        b.clear();
    }
    let bin_of = |c: [f64; 2]| {
        let w = grid.wrap(c);
        let bx = ((w[0] / grid.lx * nbx as f64) as usize).min(nbx - 1);
        let by = ((w[1] / grid.ly * nby as f64) as usize).min(nby - 1);
        (bx, by)
    };
    for (i, c) in cells.iter().enumerate() {
        let (bx, by) = bin_of(c.ring.centroid());
        ws.bins[by * nbx + bx].push(i as u32);
    }
    let r2 = range * range;
    for (i, c) in cells.iter().enumerate() {
        let ci = c.ring.centroid();
        let (bx, by) = bin_of(ci);
        // neighbouring bins, each once even on tiny bin grids
        let (xs, nxs) = neighbours(bx, nbx);
        let (ys, nys) = neighbours(by, nby);
        for &y in &ys[..nys] {
            for &x in &xs[..nxs] {
                for &j in &ws.bins[y * nbx + x] {
                    if (j as usize) > i && dist2(grid, ci, cells[j as usize].ring.centroid()) < r2 {
                        ws.pairs.push((i as u32, j));
                    }
                }
            }
        }
    }
    ws.pairs.sort_unstable();
}

/// The bins `b − 1, b, b + 1` (periodic), each once: `(bins, count)`.
fn neighbours(b: usize, n: usize) -> ([usize; 3], usize) {
    match n {
        1 => ([0, 0, 0], 1),
        2 => ([0, 1, 0], 2),
        _ => ([(b + n - 1) % n, b, (b + 1) % n], 3),
    }
}
