//! The cell and event types: a cell is an elastic ring with its motility
//! state and link count; an event is something that happened to a cell, for
//! `events.csv`. Their own file, so that links and the model's stages share
//! them without importing the run loop.

use crate::model::microbe::Motility;
use crate::model::structure::Ring;
use serde::{Deserialize, Serialize};

/// The per-cell growth state (`model::growth`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Biomass {
    /// Biomass as the area it fills (cm²): the ring's target area.
    pub biomass: f64,
    /// EPS secreted and carried (cm²).
    pub eps: f64,
    /// Grows at all (a cell of an initial list may be inert).
    pub grows: bool,
    /// Current source strength Q (cm²/s).
    pub source: f64,
    /// The biomass at which this cell divides (cm²).
    pub threshold: f64,
}

impl Biomass {
    /// The area the ring is grown to (cm²): the biomass and the EPS
    /// capsule around it.
    pub fn target_area(&self) -> f64 {
        self.biomass + self.eps
    }

    /// The state of a cell of a run without growth.
    pub fn is_default(&self) -> bool {
        *self == Biomass::default()
    }
}

impl Default for Biomass {
    fn default() -> Self {
        Biomass {
            biomass: 0.0,
            eps: 0.0,
            grows: true,
            source: 0.0,
            threshold: 0.0,
        }
    }
}

/// The EPS shell's thickness (cm) of a cell of biomass `b` and EPS `e`:
/// how far EPS widens the reach of its links (`model::growth`).
pub fn eps_reach(b: f64, e: f64) -> f64 {
    ((b + e.max(0.0)) / std::f64::consts::PI).sqrt() - (b.max(0.0) / std::f64::consts::PI).sqrt()
}

/// Something that happened to a cell, for `events.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Step at which it happened.
    pub step: u64,
    /// What happened.
    pub kind: EventKind,
    /// The cell.
    pub cell: u64,
    /// A value: the tumble angle (rad), or 0.
    pub value: f64,
    /// Where (cm): the centroid.
    pub at: [f64; 2],
}

/// Kinds of [`Event`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A cell was inserted in the inflow box.
    Inserted,
    /// A cell left through the outflow zone.
    RemovedDownstream,
    /// A cell drifted upstream past the removal line.
    RemovedUpstream,
    /// A cell tumbled.
    Tumble,
    /// A cell–cell link formed (value: the other cell).
    CellCellLinkFormed,
    /// A cell–cell link broke (value: the other cell).
    CellCellLinkBroken,
    /// A cell–wall link formed (value: the wall).
    CellWallLinkFormed,
    /// A cell–wall link broke (value: the wall).
    CellWallLinkBroken,
    /// A cell divided (cell: the parent; value: a daughter; one row per
    /// daughter; at: the parent's centroid).
    Divided,
    /// A cell no longer tied to a wall left the biofilm (value: its
    /// biomass, µm²).
    Detached,
}

impl EventKind {
    /// Name in `events.csv`.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Inserted => "inserted",
            EventKind::RemovedDownstream => "removed_downstream",
            EventKind::RemovedUpstream => "removed_upstream",
            EventKind::Tumble => "tumble",
            EventKind::CellCellLinkFormed => "cc_link_formed",
            EventKind::CellCellLinkBroken => "cc_link_broken",
            EventKind::CellWallLinkFormed => "cw_link_formed",
            EventKind::CellWallLinkBroken => "cw_link_broken",
            EventKind::Divided => "divided",
            EventKind::Detached => "detached",
        }
    }
}

/// A cell: an elastic ring plus its motility state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Unique, never reused identity.
    pub id: u64,
    /// The cell body.
    pub ring: Ring,
    /// Swimming and tumbling.
    pub motility: Motility,
    /// Adhesion links held by this cell (0 until links exist; a linked cell
    /// is nonmotile).
    pub n_links: u32,
    /// Biomass, EPS and source strength (used only when growth is on; not
    /// written while it holds the defaults, so checkpoints without growth
    /// are as before).
    #[serde(default, skip_serializing_if = "Biomass::is_default")]
    pub growth: Biomass,
}

impl Cell {
    /// Swimming direction (rad): the ring's orientation plus the axis angle.
    pub fn swim_direction(&self, basis: &[[f64; 2]]) -> f64 {
        self.ring.orientation_with(basis) + self.motility.axis
    }

    /// The linked/unlinked hook for adhesion: a cell that gains its first
    /// link stops swimming; one that loses its last becomes motile again
    /// only if `remotile` (and cells swim at all).
    pub fn set_links(&mut self, n: u32, remotile: bool, swimming: bool) {
        if n > 0 {
            self.motility.motile = false;
        } else if self.n_links > 0 && remotile && swimming {
            self.motility.motile = true;
        }
        self.n_links = n;
    }
}
