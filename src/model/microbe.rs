//! Microbes: two-point flagellar swimming, run-and-tumble, chemotaxis
//! (paper §2 Eqs. 5–7 and §3; SPEC §4).
//!
//! **Swimming** (Eqs. 5–7 as corrected in SPEC §4). In the cell frame —
//! origin at the centroid, x along the swimming direction `e`, y along
//! `n = ẑ × e` — the virtual flagellum lies behind the cell:
//!
//! ```text
//! x₁ = (−R − 3λ/8,  σα),   x₂ = (−R − 7λ/8, −σα),   σ = +1 in the first half period, −1 in the second,
//! f_j = −sign(y_j) F_s n                               (each force points toward the flagellar axis)
//! ```
//!
//! so the two forces are equal and opposite and a swimmer exerts no net
//! force. The swimming direction is the ring's own orientation plus a
//! per-cell axis angle, so the axis turns with the cell. Each cell starts at
//! its own random phase of the period τ.
//!
//! **Run and tumble.** A run ends when the accumulated hazard `∫λ_k dt`
//! reaches an Exp(1) draw (exact for a rate that changes at sensing times);
//! the tumble turns the axis by ±θ, θ on [0, π] with density
//! `½(1 + cos θ) sin θ` (mean 3π/8 = 67.5°), sign random. The inverse CDF is
//! `cos θ = 2√(1 − u) − 1`.
//!
//! **Chemotaxis** (SPEC §4 decision). At each sensing time the concentration
//! at the centroid is compared with the previous sensing time: an increase
//! sets `λ_k = Λ₁`, anything else `λ_k = Λ₀`.
//!
//! **Randomness** is keyed by purpose and identity ([`stream`]): a cell's
//! tumbles draw from its own stream, insertions from a stream of their own,
//! so runs are reproducible from the seed and independent of the grid.

use rand::Rng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Purposes of the random streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// A cell's initial direction, phase, run lengths and tumble angles.
    Cell = 1,
    /// The places and swimming directions of inserted cells.
    Insertion = 2,
    /// The planes of random divisions (growth).
    Division = 3,
    /// Each cell's division threshold (growth).
    DivisionThreshold = 4,
    /// The age of each cell present at the start (growth).
    InitialAge = 5,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random stream of `purpose` and identity `id` in a run seeded `seed`.
pub fn stream(seed: u64, purpose: Purpose, id: u64) -> Pcg64 {
    let a = splitmix(seed ^ splitmix(purpose as u64 ^ splitmix(id)));
    let b = splitmix(a ^ 0x5851_f42d_4c95_7f2d);
    Pcg64::new(
        ((a as u128) << 64) | b as u128,
        ((purpose as u128) << 64) | id as u128,
    )
}

/// Swimming parameters (CGS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwimParams {
    /// Whether cells swim at all.
    pub enabled: bool,
    /// Flagellar force F_s (dyn/cm).
    pub force: f64,
    /// Flagellar wavelength λ (cm).
    pub wavelength: f64,
    /// Flagellar amplitude α (cm).
    pub amplitude: f64,
    /// Flagellar period τ (s).
    pub period: f64,
    /// Cell radius R (cm).
    pub radius: f64,
}

/// Which tumble rate follows a sensed increase (scenario key
/// `motility.chemotaxis_response`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Response {
    /// An increase sets `λ = Λ₁`, anything else `Λ₀` (SPEC §4: the paper's
    /// §4.2 and biology; with Λ₁ < Λ₀ cells run longer up the gradient).
    #[default]
    IncreaseSetsRate1,
    /// An increase sets `λ = Λ₀`, anything else `Λ₁`: the paper's §3 as
    /// printed, kept for the study of the readings.
    IncreaseSetsRate0,
}

/// Run-and-tumble and chemotaxis parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TumbleParams {
    /// Λ₀: tumble rate without an increase (the only rate without chemotaxis), 1/s.
    pub rate0: f64,
    /// Λ₁: tumble rate after an increase, 1/s.
    pub rate1: f64,
    /// Chemotaxis on.
    pub chemotaxis: bool,
    /// Which rate follows a sensed increase.
    pub response: Response,
}

/// The two swimming point forces of a cell: positions (cm) and forces (dyn/cm).
///
/// `c` is the centroid, `theta` the swimming direction (rad), `t` the time
/// and `phase` the cell's phase offset as a fraction of the period.
pub fn swim_forces(
    p: &SwimParams,
    c: [f64; 2],
    theta: f64,
    t: f64,
    phase: f64,
) -> [([f64; 2], [f64; 2]); 2] {
    let (s, co) = theta.sin_cos();
    let e = [co, s];
    let n = [-s, co];
    let half = ((t / p.period + phase) * 2.0).floor() as i64;
    let sigma = if half.rem_euclid(2) == 0 { 1.0 } else { -1.0 };
    let point = |along: f64, across: f64| {
        [
            c[0] + along * e[0] + across * n[0],
            c[1] + along * e[1] + across * n[1],
        ]
    };
    let x1 = point(-p.radius - 0.375 * p.wavelength, sigma * p.amplitude);
    let x2 = point(-p.radius - 0.875 * p.wavelength, -sigma * p.amplitude);
    // f_j = −sign(y_j) F_s n
    let f1 = [-sigma * p.force * n[0], -sigma * p.force * n[1]];
    let f2 = [sigma * p.force * n[0], sigma * p.force * n[1]];
    [(x1, f1), (x2, f2)]
}

/// Draws a tumble angle: ±θ with θ ~ ½(1 + cos θ) sin θ on [0, π].
pub fn tumble_angle(rng: &mut Pcg64) -> f64 {
    let u: f64 = rng.gen();
    let theta = (2.0 * (1.0 - u).sqrt() - 1.0).clamp(-1.0, 1.0).acos();
    if rng.gen::<bool>() {
        theta
    } else {
        -theta
    }
}

/// Draws an Exp(1) variate.
fn exp1(rng: &mut Pcg64) -> f64 {
    let u: f64 = rng.gen();
    -(1.0 - u).ln()
}

/// The motility state of one cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Motility {
    /// Swims and tumbles (false for nonmotile or linked cells).
    pub motile: bool,
    /// Swimming axis relative to the ring's orientation (rad).
    pub axis: f64,
    /// Phase offset, a fraction of the flagellar period in [0, 1).
    pub phase: f64,
    /// Current tumble rate λ_k (1/s).
    pub rate: f64,
    /// Hazard accumulated in the current run.
    pub hazard: f64,
    /// Exp(1) draw at which the current run ends.
    pub threshold: f64,
    /// Concentration at the last sensing time (`None` before the first).
    pub last_signal: Option<f64>,
    /// Tumbles so far.
    pub tumbles: u64,
    /// The cell's own random stream.
    pub rng: Pcg64,
}

impl Motility {
    /// A fresh motility state with its stream; draws the phase and the first
    /// run's threshold.
    pub fn new(motile: bool, axis: f64, rate: f64, mut rng: Pcg64) -> Self {
        let phase = rng.gen::<f64>();
        let threshold = exp1(&mut rng);
        Motility {
            motile,
            axis,
            phase,
            rate,
            hazard: 0.0,
            threshold,
            last_signal: None,
            tumbles: 0,
            rng,
        }
    }

    /// Advances the run clock by `dt`; on a tumble turns the axis and starts
    /// a new run, returning the (signed) tumble angle.
    pub fn advance(&mut self, dt: f64) -> Option<f64> {
        if !self.motile {
            return None;
        }
        self.hazard += self.rate * dt;
        if self.hazard < self.threshold {
            return None;
        }
        let a = tumble_angle(&mut self.rng);
        self.axis = (self.axis + a).rem_euclid(std::f64::consts::TAU);
        self.hazard = 0.0;
        self.threshold = exp1(&mut self.rng);
        self.tumbles += 1;
        Some(a)
    }

    /// A sensing time: compares the concentration `c` at the centroid with
    /// the previous one and sets the tumble rate (SPEC §4).
    pub fn sense(&mut self, c: f64, p: &TumbleParams) {
        if p.chemotaxis {
            let increase = self.last_signal.is_some_and(|prev| c > prev);
            let rate1 = increase == (p.response == Response::IncreaseSetsRate1);
            self.rate = if rate1 { p.rate1 } else { p.rate0 };
        } else {
            self.rate = p.rate0;
        }
        self.last_signal = Some(c);
    }
}

/// A concentration field a test can prescribe before the substrate exists:
/// `c(x) = c₀ + g·x` (x in cm, g per cm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearField {
    /// Value at the origin.
    pub c0: f64,
    /// Gradient (1/cm).
    pub gradient: [f64; 2],
}

impl LinearField {
    /// The value at `x` (cm).
    pub fn at(&self, x: [f64; 2]) -> f64 {
        self.c0 + self.gradient[0] * x[0] + self.gradient[1] * x[1]
    }
}
