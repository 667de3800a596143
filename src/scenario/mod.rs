//! The scenario file (TOML) and the built-in presets.
//!
//! Every dimensional key carries its unit in its name (`dt_s`, `length_x_um`,
//! `viscosity_g_cm_s`, ...). Values are converted to CGS once, in
//! `Model::from_scenario`, and nowhere else. Unknown keys are rejected.
//! See `docs/SCENARIO.md` for every key, its unit, default and meaning.

use crate::model::implicit::Integrator;
use crate::numerics::delta::{DeltaKernel, Scheme};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod build;
pub mod memory;

pub use crate::numerics::units::UM;

/// Problems with a scenario: each names the key, the value and why.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file is not valid TOML or does not match the schema.
    #[error("{origin}: {message}")]
    Parse {
        /// File name or preset name.
        origin: String,
        /// The parser's message (with line and column, or the unknown key).
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("invalid value for `{key}` = {value}: {reason}")]
    Invalid {
        /// Dotted key, e.g. `time.dt_s`.
        key: String,
        /// The offending value as written.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// No such preset.
    #[error("unknown preset `{0}` (run `biofilm-ib presets` for the list)")]
    UnknownPreset(String),
    /// A `--set` override is malformed.
    #[error("bad override `{0}`: {1}")]
    Override(String, String),
    /// The scenario file cannot be read.
    #[error("cannot read {0}: {1}")]
    Io(String, std::io::Error),
}

fn invalid(key: &str, value: impl std::fmt::Display, reason: &str) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// The periodic box and its grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DomainSection {
    /// Box length along x (µm).
    pub length_x_um: f64,
    /// Box length along y (µm).
    pub length_y_um: f64,
    /// Grid nodes along x.
    pub nx: usize,
    /// Grid nodes along y.
    pub ny: usize,
}

impl Default for DomainSection {
    fn default() -> Self {
        DomainSection {
            length_x_um: 80.0,
            length_y_um: 40.0,
            nx: 128,
            ny: 64,
        }
    }
}

/// Time stepping and the run's length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeSection {
    /// Time step (s), or `"auto"`: chosen when the scenario is read from
    /// the integrator's remaining explicit limits and the advective CFL
    /// ([`Scenario::choose_dt`]), and written as the number it chose.
    #[serde(deserialize_with = "seconds_or_auto")]
    pub dt_s: f64,
    /// Simulated time at which the run ends (s).
    pub end_s: f64,
    /// Blow-up bound: the run stops when a speed exceeds `max_cfl · h/Δt`.
    pub max_cfl: f64,
    /// `"explicit"` (every force explicit, the paper's scheme) or
    /// `"semi-implicit"` (the walls' and rings' elastic forces implicit
    /// against a measured mobility, stable at much larger Δt; docs/NUMERICS.md,
    /// "The semi-implicit integrator").
    pub integrator: Integrator,
    /// With the semi-implicit integrator, `"tethered"` (the walls' tethers
    /// relaxed against a measured mobility; any wall) or `"no-slip"` (the
    /// walls' points held at their anchors by the no-slip condition's
    /// force, solved in the step; straight walls along x; docs/NUMERICS.md,
    /// "The walls held by their no-slip condition").
    pub walls: crate::model::no_slip::Walls,
    /// With the semi-implicit integrator, how each structure's velocity is
    /// solved for: `"rosenbrock"` (two solves with one factorisation,
    /// second order in the soft modes) or `"backward-euler"` (one solve;
    /// docs/NUMERICS.md, "Two stages: the Rosenbrock scheme"). Unset: the
    /// default of the walls ([`TimeSection::scheme`]); set with the explicit
    /// integrator: refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub implicit_scheme: Option<crate::model::implicit::ImplicitScheme>,
}

/// `time.dt_s`: a number of seconds, or `"auto"` (read as NaN until
/// [`Scenario::choose_dt`] replaces it).
fn seconds_or_auto<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum V {
        N(f64),
        S(String),
    }
    match V::deserialize(d)? {
        V::N(x) if x.is_nan() => Err(serde::de::Error::custom(
            "time.dt_s = nan: a time step in seconds, or \"auto\"",
        )),
        V::N(x) => Ok(x),
        V::S(s) if s == "auto" => Ok(f64::NAN),
        V::S(s) => Err(serde::de::Error::custom(format!(
            "time.dt_s = \"{s}\": a time step in seconds, or \"auto\""
        ))),
    }
}

/// The fraction of the tightest remaining explicit limit that
/// `time.dt_s = "auto"` takes: 1/3, which on the paper's Fig. 2 gives the
/// paper's Δt = 1.25 µs from the tethers' estimate of 3.75 µs (the explicit
/// run blows up at 2.5 µs: the estimates are optimistic by up to 1.5×).
pub const AUTO_DT_FRACTION: f64 = 1.0 / 3.0;

/// The same for the semi-implicit integrator, whose binding estimate is the
/// links': 1/5, Fig. 2's 2.5e-5 s (20×), which ran eight seeds to the end;
/// at 1/3 (4.17e-5 s) seed 2 blew up at 0.44 s (the links' explicit pull on
/// the rings' shapes; docs/NUMERICS.md).
pub const AUTO_DT_FRACTION_SEMI_IMPLICIT: f64 = 1.0 / 5.0;

/// At most this fraction of the flagellar period per step with swimming on
/// (`time.dt_s = "auto"`), so that the beat is resolved (100 steps a beat).
pub const AUTO_DT_PER_BEAT: f64 = 0.01;

impl Default for TimeSection {
    fn default() -> Self {
        TimeSection {
            dt_s: 1.25e-6,
            end_s: 0.01,
            max_cfl: 0.5,
            integrator: Integrator::Explicit,
            walls: crate::model::no_slip::Walls::Tethered,
            implicit_scheme: None,
        }
    }
}

/// The fluid and the background flow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSection {
    /// Density ρ (g/cm³).
    pub density_g_cm3: f64,
    /// Viscosity μ (g/(cm·s)).
    pub viscosity_g_cm_s: f64,
    /// Background body force G along x on the channel's fluid region (dyn/cm³).
    pub body_force_dyn_per_cm3: f64,
    /// A point inside the channel from which its fluid region is flood-filled
    /// (µm). Default: the centre of the box.
    pub channel_point_um: Option<[f64; 2]>,
    /// Discrete delta function of the grid: `"cosine"` (paper Eq. 14) or
    /// `"peskin4"`, support 4h.
    pub delta_kernel: DeltaKernel,
    /// How the immersed boundaries (walls, rings), the flagellar forces and
    /// the cells' uptake and sensing meet the grid: `"fixed-width"` (a
    /// regularised delta of support `delta_width_um`, the same on every
    /// grid fine enough for it) or `"grid-kernel"` (`delta_kernel`, support
    /// 4h, the paper's method, whose result changes with h).
    pub delta_spreading: Spreading,
    /// Support (diameter) of the fixed-width delta (µm); on a grid whose 4h
    /// is as wide or wider, the grid kernel is used (2.5 µm: 4h at 128×64).
    pub delta_width_um: f64,
    /// How forces are spread and velocities interpolated: `"standard"`
    /// (both components with the delta kernel, paper Eqs. 3–5) or
    /// `"divergence-free"` (each component with `delta_kernel` along one
    /// axis and its 2h box average along the other, so the interpolated
    /// velocity is exactly divergence-free and rings keep their area; with
    /// the grid kernel only).
    /// docs/NUMERICS.md, "Area conservation".
    pub scheme: Scheme,
    /// Explicit advection on (Navier–Stokes) or off (unsteady Stokes).
    pub advection: bool,
    /// Uniform initial velocity (µm/s).
    pub initial_velocity_um_s: [f64; 2],
}

impl Default for FluidSection {
    fn default() -> Self {
        FluidSection {
            density_g_cm3: 1.0,
            viscosity_g_cm_s: 0.01,
            body_force_dyn_per_cm3: 0.0,
            channel_point_um: None,
            delta_kernel: DeltaKernel::Cosine,
            delta_spreading: Spreading::FixedWidth,
            delta_width_um: DELTA_WIDTH_UM,
            scheme: Scheme::Standard,
            advection: true,
            initial_velocity_um_s: [0.0, 0.0],
        }
    }
}

/// Default stretching modulus of a cell ring (dyn/cm): `S_t = 1e5` dyn/cm²
/// at the paper's 12-point ring of radius 0.5 µm (Δs = 2R sin(π/12)).
pub const CELL_STRETCH_MODULUS: f64 = 2.588_190_451_025_207;
/// Default bending modulus of a cell ring (dyn·cm): `S_b = 1e14` dyn/cm⁴ at
/// the paper's 12-point ring (κ_b = S_b Δs⁵).
pub const CELL_BENDING_MODULUS: f64 = 1.161_398_211_346_143e-9;
/// Default wall tether stiffness per length (dyn/cm³): `K = 1e4` dyn/cm² per
/// point at the paper's spacing of 80 µm / 256.
pub const WALL_TETHER_MODULUS: f64 = 3.2e8;
/// Default wall stretching modulus (dyn/cm): `S = 1e5` dyn/cm² per segment
/// at the paper's spacing of 80 µm / 256.
pub const WALL_STRETCH_MODULUS: f64 = 3.125;

/// Mechanics of every cell ring.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CellsSection {
    /// Ring radius R (µm).
    pub radius_um: f64,
    /// Points per ring; 0 chooses the spacing ≈ h/2 of the grid
    /// (12 at 128×64 with R = 0.5 µm).
    pub points: usize,
    /// Stretching modulus k_s, tension per unit strain (dyn/cm).
    pub stretch_modulus_dyn_per_cm: f64,
    /// Bending modulus κ_b (dyn·cm).
    pub bending_modulus_dyn_cm: f64,
    /// Rest length of a segment as a fraction of its reference length
    /// (1 = the circle is stress-free, 0 = zero-rest-length springs).
    pub rest_length_ratio: f64,
}

impl Default for CellsSection {
    fn default() -> Self {
        CellsSection {
            radius_um: 0.5,
            points: 0,
            stretch_modulus_dyn_per_cm: CELL_STRETCH_MODULUS,
            bending_modulus_dyn_cm: CELL_BENDING_MODULUS,
            rest_length_ratio: 1.0,
        }
    }
}

/// Default flagellar force F_s (dyn/cm), calibrated so the lone swimmer at
/// the channel centre swims 70 µm/s at 128×64 (docs/VALIDATION.md).
pub const SWIM_FORCE: f64 = 2.383e-3;

/// What a chemotactic cell senses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Chemotaxis {
    /// No chemotaxis: the tumble rate is always Λ₀.
    #[default]
    None,
    /// A prescribed static linear field `c = prescribed_value + g·x` (tests).
    Prescribed,
    /// The substrate field (`[substrate]` must be enabled).
    Substrate,
}

/// Default link spring constant S_L (dyn/cm²) of the paper's strong links.
pub const LINK_STIFFNESS_STRONG: f64 = 100.0;

/// How the immersed boundaries, the flagellar forces and the cells' uptake
/// and sensing meet the grid (scenario key `fluid.delta_spreading`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Spreading {
    /// Over a fixed physical width (the matching `…_width_um` key), never
    /// narrower than the grid's kernel: the result does not change when the
    /// grid is refined (docs/NUMERICS.md, "Grid-independent swimming").
    #[default]
    FixedWidth,
    /// With the grid's own delta kernel, support 4h, as the paper did: the
    /// result changes with h.
    GridKernel,
}

/// Default support (µm) of the fixed-width delta: the grid kernel's 4h
/// at the paper's 128×64 (h = 0.625 µm), so the paper's runs are unchanged
/// on its grid.
pub const DELTA_WIDTH_UM: f64 = 2.5;

/// Default spacing (µm) of link sites on a ring: the paper's 12 points on
/// a ring of radius 0.5 µm, so its 128×64 runs are unchanged.
pub const RING_SITE_SPACING_UM: f64 = 0.26;

/// Default spacing (µm) of link sites along a wall: the paper's 256 points
/// on an 80 µm wall.
pub const WALL_SITE_SPACING_UM: f64 = 0.3125;

/// Adhesion links (SPEC §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinksSection {
    /// Cell–cell links form.
    pub cell_cell: bool,
    /// Cell–wall links form.
    pub cell_wall: bool,
    /// Point spring constant S_L of every link (dyn/cm²), the same at every
    /// resolution (see docs/VALIDATION.md for the reading of the paper's value).
    pub stiffness_dyn_per_cm2: f64,
    /// Δt_L: interval between link updates (s).
    pub interval_s: f64,
    /// CC_F: centroid distance below which two cells may link (µm).
    pub cell_cell_form_um: f64,
    /// CC_B: a cell–cell link longer than this breaks (µm).
    pub cell_cell_break_um: f64,
    /// CW_F: centroid–wall distance below which a cell may link to the wall (µm).
    pub cell_wall_form_um: f64,
    /// CW_B: a cell–wall link longer than this breaks (µm).
    pub cell_wall_break_um: f64,
    /// A link forms only if the two points it joins are at most this
    /// fraction of the break distance (CC_B or CW_B) apart; 1 lets a link be
    /// born at its breaking length (the paper's rule read literally).
    pub form_max_length_fraction: f64,
    /// A link's end on a ring must face the other body: the angle between
    /// the point's outward direction from its centroid and the direction to
    /// the other cell's centroid (or to the wall point) is at most this
    /// (degrees); 180 lets a link start from any free point (the paper's
    /// rule read literally).
    pub form_max_angle_deg: f64,
    /// Least arc length between two linked points of one ring (µm): a
    /// linked point blocks the ring's points closer than this, rounded to
    /// whole point spacings of the reference circle (2πR/N, R =
    /// `cells.radius_um`), so a cell holds as many links on the paper's
    /// grids, 12 at 12, 24 or 48 points (the default is the paper's
    /// 12-point ring spacing at 128×64, 2π·0.5/12 µm; 0: one
    /// link per IB point, the paper's rule read literally, whose number of
    /// sites grows as the grid is refined).
    pub ring_site_spacing_um: f64,
    /// The same along a wall, against its mean segment rest length (µm;
    /// the paper's 256-point spacing of its 80 µm walls at 128×64).
    pub wall_site_spacing_um: f64,
    /// N_cc: most links between two cells.
    pub max_cell_cell: u32,
    /// N_cw: most links between a cell and a wall.
    pub max_cell_wall: u32,
}

impl Default for LinksSection {
    fn default() -> Self {
        LinksSection {
            cell_cell: true,
            cell_wall: true,
            stiffness_dyn_per_cm2: LINK_STIFFNESS_STRONG,
            interval_s: 1.25e-4,
            cell_cell_form_um: 3.6,
            cell_cell_break_um: 2.6,
            cell_wall_form_um: 3.6,
            cell_wall_break_um: 3.1,
            form_max_length_fraction: 1.0,
            form_max_angle_deg: 180.0,
            ring_site_spacing_um: RING_SITE_SPACING_UM,
            wall_site_spacing_um: WALL_SITE_SPACING_UM,
            max_cell_cell: 3,
            max_cell_wall: 3,
        }
    }
}

/// The substrate (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SubstrateSection {
    /// Solve for the substrate at all.
    pub enabled: bool,
    /// Diffusivity D (cm²/s).
    pub diffusivity_cm2_s: f64,
    /// Uptake constant a of R = a Σ δ_h(x − X̄ᵢ) (cm²/s; SPEC §6).
    pub uptake_cm2_s: f64,
    /// Initial concentration on the channel region.
    pub initial: f64,
    /// Concentration held by saturated walls.
    pub wall_value: f64,
}

impl Default for SubstrateSection {
    fn default() -> Self {
        SubstrateSection {
            enabled: false,
            diffusivity_cm2_s: 1e-5,
            uptake_cm2_s: 0.01,
            initial: 1.0,
            wall_value: 1.0,
        }
    }
}

/// Growth, division, EPS and detachment (`model::growth`; off by
/// default, when every cell keeps its size and the substrate's uptake is
/// the paper's `a·c`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GrowthSection {
    /// Cells grow, divide, secrete EPS (if `eps`) and detach.
    pub enabled: bool,
    /// μ_max of the Monod rate μ = μ_max c/(K_s + c) (1/h).
    pub mu_max_per_h: f64,
    /// K_s, in units of c (1 = the saturated wall's value).
    pub half_saturation: f64,
    /// Y: µm² of cells grown per µm² of saturated substrate (`c·area`)
    /// consumed. 2e-3 is a yield of 0.5 g/g with a saturating 1 g/l and a
    /// cell dry mass of 0.25 g/cm³.
    pub yield_coefficient: f64,
    /// A cell divides when its biomass reaches this multiple of a newborn's
    /// (the mean over cells).
    pub division_area_ratio: f64,
    /// Each cell's threshold lies uniformly within ± this fraction of the
    /// mean, drawn from its own stream (0: all at the mean).
    pub division_spread: f64,
    /// The cells present at t = 0 are of random age (biomass between half
    /// their threshold and it, uniform in log, as in a population growing
    /// steadily) instead of newborn: their divisions do not come in
    /// lockstep.
    pub random_initial_age: bool,
    /// `"across-long-axis"`, `"random"` or `"perpendicular-to-wall"`.
    pub division_plane: crate::model::growth::DivisionPlane,
    /// `"isotropic"` (the target is a circle) or `"rod"` (a stadium of the
    /// birth diameter's width, elongating).
    pub shape: crate::model::growth::GrowthShape,
    /// c at every cell instead of the substrate field (then no substrate
    /// is needed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed_concentration: Option<f64>,
    /// Cells no longer tied to a wall through links detach and are removed
    /// (their biomass is counted in growth.csv).
    pub detach: bool,
    /// Attached cells secrete EPS: a capsule that takes room in the flow
    /// (the ring encloses it) and binds (links reach across it).
    pub eps: bool,
    /// EPS area secreted per area of biomass grown (attached cells).
    pub eps_yield: f64,
    /// The biological clock.
    pub clock: BioClockSection,
}

impl Default for GrowthSection {
    fn default() -> Self {
        GrowthSection {
            enabled: false,
            mu_max_per_h: 1.0,
            half_saturation: 0.1,
            yield_coefficient: 2e-3,
            division_area_ratio: 2.0,
            division_spread: 0.0,
            random_initial_age: false,
            division_plane: Default::default(),
            shape: Default::default(),
            fixed_concentration: None,
            detach: true,
            eps: false,
            eps_yield: 1.0,
            clock: BioClockSection::default(),
        }
    }
}

impl GrowthSection {
    /// Off: what a scenario without a `[growth]` table has (not written).
    pub fn is_off(&self) -> bool {
        *self == GrowthSection::default()
    }
}

/// The split of time scales (`[growth.clock]`): a biological step of
/// minutes, then the flow, the cells and the links relaxed by the IB
/// solver for a short physical time; motility and insertion keep the fluid
/// clock; the substrate relaxes on its own after each biological step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BioClockSection {
    /// Δt_bio: biological time per biological step (min).
    pub step_min: f64,
    /// Physical time of the IB relaxation after each biological step (s);
    /// a whole number of time steps.
    pub relax_s: f64,
    /// Physical time the substrate is advanced after each biological step
    /// (s), in the relaxed flow with the new uptake rates.
    pub substrate_relax_s: f64,
    /// Physical time between updates of the cells' sources (s): whole
    /// steps, dividing the relaxation.
    pub source_interval_s: f64,
    /// End of the run in biological time (h); sets time.end_s (the number
    /// of relaxations) when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_h: Option<f64>,
}

impl Default for BioClockSection {
    fn default() -> Self {
        BioClockSection {
            step_min: 6.0,
            relax_s: 0.01,
            substrate_relax_s: 0.2,
            source_interval_s: 1.25e-4,
            end_h: None,
        }
    }
}

/// Swimming, run-and-tumble and chemotaxis of every cell (SPEC §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotilitySection {
    /// Cells swim and tumble (false: nonmotile cells).
    pub swimming: bool,
    /// Flagellar force F_s of each of the two point forces (dyn/cm).
    pub swim_force_dyn_per_cm: f64,
    /// Flagellar wavelength λ (µm).
    pub flagellum_wavelength_um: f64,
    /// Flagellar amplitude α (µm).
    pub flagellum_amplitude_um: f64,
    /// Flagellar period τ (s); the forces flip every τ/2.
    pub flagellar_period_s: f64,
    /// Λ₀: tumble rate without a sensed increase, and always without chemotaxis (1/s).
    pub tumble_rate_per_s: f64,
    /// Λ₁: tumble rate after a sensed increase (1/s).
    pub tumble_rate_increase_per_s: f64,
    /// What cells sense: `"none"`, `"prescribed"` or `"substrate"`.
    pub chemotaxis: Chemotaxis,
    /// Which tumble rate follows a sensed increase:
    /// `"increase-sets-rate1"` (λ = Λ₁ after an increase, the default: SPEC
    /// §4) or `"increase-sets-rate0"` (the paper's §3 as printed).
    pub chemotaxis_response: crate::model::microbe::Response,
    /// Interval between sensing times (s); default one flagellar period.
    pub sensing_interval_s: f64,
    /// Prescribed field: value at the origin.
    pub prescribed_value: f64,
    /// Prescribed field: gradient (per µm).
    pub prescribed_gradient_per_um: [f64; 2],
    /// A linked cell becomes motile again when its last link breaks.
    pub remotile_after_unlink: bool,
}

impl Default for MotilitySection {
    fn default() -> Self {
        MotilitySection {
            swimming: true,
            swim_force_dyn_per_cm: SWIM_FORCE,
            flagellum_wavelength_um: 2.0,
            flagellum_amplitude_um: 1.0,
            flagellar_period_s: 0.01,
            tumble_rate_per_s: 4.0,
            tumble_rate_increase_per_s: 4.0,
            chemotaxis: Chemotaxis::None,
            chemotaxis_response: crate::model::microbe::Response::IncreaseSetsRate1,
            sensing_interval_s: 0.01,
            prescribed_value: 0.0,
            prescribed_gradient_per_um: [0.0, 0.0],
            remotile_after_unlink: false,
        }
    }
}

/// Cells entering and leaving the channel (SPEC §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InflowSection {
    /// Insert cells at all.
    pub enabled: bool,
    /// Interval between insertion attempts Δt_C (s).
    pub interval_s: f64,
    /// Lower-left corner of the insertion box (µm).
    pub box_min_um: [f64; 2],
    /// Upper-right corner of the insertion box (µm).
    pub box_max_um: [f64; 2],
    /// A cell is inserted only this far from every centroid (µm).
    pub min_spacing_um: f64,
    /// Points drawn per insertion attempt: the first that is
    /// `min_spacing_um` clear of every centroid gets the cell (1: one draw,
    /// the paper's wording; more: an attempt fails only when the box is
    /// crowded, not because one draw fell near a cell).
    pub draws_per_attempt: u32,
    /// Remove a cell whose centroid passes this x (µm); none if absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remove_downstream_x_um: Option<f64>,
    /// Remove a cell whose centroid drifts below this x (µm); none if absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remove_upstream_x_um: Option<f64>,
}

impl Default for InflowSection {
    fn default() -> Self {
        InflowSection {
            enabled: false,
            interval_s: 0.01,
            box_min_um: [1.25, 12.0],
            box_max_um: [5.0, 28.0],
            min_spacing_um: 2.5,
            draws_per_attempt: 1,
            remove_downstream_x_um: None,
            remove_upstream_x_um: None,
        }
    }
}

/// A cell placed at the start of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialCell {
    /// Centre (µm).
    pub center_um: [f64; 2],
    /// Initial shape: an ellipse of this axis ratio with the ring's area
    /// (1 = the stress-free circle). The reference shape stays the circle.
    #[serde(default = "one")]
    pub aspect: f64,
    /// Direction of the ellipse's long axis and of the ring's first point,
    /// i.e. the ring's orientation (degrees from +x).
    #[serde(default)]
    pub angle_deg: f64,
    /// Initial swimming direction (degrees from +x); random if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swim_direction_deg: Option<f64>,
    /// With growth on: this cell grows (false: an inert cell of fixed
    /// size, e.g. a neighbour whose area is watched).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub grows: bool,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

fn one() -> f64 {
    1.0
}

/// A wall: a polyline tethered to its initial position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Polyline vertices (µm). A polyline whose last vertex is its first
    /// shifted by a box period is closed across the periodic seam.
    pub vertices_um: Vec<[f64; 2]>,
    /// Number of points; 0 chooses the spacing ≈ h/2 of the grid.
    #[serde(default)]
    pub points: usize,
    /// Tether stiffness per unit length κ_w (dyn/cm³).
    #[serde(default = "wall_tether")]
    pub tether_modulus_dyn_per_cm3: f64,
    /// Stretching modulus along the wall (dyn/cm).
    #[serde(default = "wall_stretch")]
    pub stretch_modulus_dyn_per_cm: f64,
    /// Substrate condition: `"insulated"` (no flux) or `"saturated"` (c held at `substrate.wall_value`).
    #[serde(default)]
    pub substrate: crate::model::substrate::WallSubstrate,
}

fn wall_tether() -> f64 {
    WALL_TETHER_MODULUS
}
fn wall_stretch() -> f64 {
    WALL_STRETCH_MODULUS
}

/// What is written, and how often.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// Interval between rows of `diagnostics.csv` and `cells.csv` (s).
    pub interval_s: f64,
    /// Interval between checkpoints (s); a checkpoint is also written at the
    /// end of a run and when it is interrupted. None: only then.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint_interval_s: Option<f64>,
    /// Interval between ParaView frames in `vtk/` (s); none if absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vtk_interval_s: Option<f64>,
    /// Interval between pictures in `frames/` (s); none if absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub png_interval_s: Option<f64>,
    /// Explicit picture times (s), e.g. a paper figure's panels; each is
    /// drawn at the step nearest to it (beside any `png_interval_s`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub png_times_s: Vec<f64>,
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            interval_s: 1e-3,
            checkpoint_interval_s: None,
            vtk_interval_s: None,
            png_interval_s: None,
            png_times_s: Vec::new(),
        }
    }
}

/// A whole scenario, as read from TOML.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// One line saying what the scenario is.
    pub description: String,
    /// Seed of every random stream of the run.
    pub seed: u64,
    /// The box and grid.
    pub domain: DomainSection,
    /// Time stepping.
    pub time: TimeSection,
    /// Fluid and background flow.
    pub fluid: FluidSection,
    /// Cell mechanics.
    pub cells: CellsSection,
    /// Swimming, tumbling and chemotaxis.
    pub motility: MotilitySection,
    /// Cells entering and leaving.
    pub inflow: InflowSection,
    /// Adhesion links.
    pub links: LinksSection,
    /// The substrate.
    pub substrate: SubstrateSection,
    /// Growth, division, EPS and detachment over biological time.
    #[serde(skip_serializing_if = "GrowthSection::is_off")]
    pub growth: GrowthSection,
    /// Cells present at t = 0.
    pub initial_cells: Vec<InitialCell>,
    /// Walls.
    pub walls: Vec<WallSpec>,
    /// Output schedule.
    pub output: OutputSection,
}

/// A built-in preset: its name and its commented TOML file.
pub struct Preset {
    /// Name used on the command line.
    pub name: &'static str,
    /// The TOML text (also in `presets/NAME.toml`).
    pub toml: &'static str,
}

/// The built-in presets, in the order `biofilm-ib presets` lists them.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "channel-flow",
        toml: include_str!("../../presets/channel-flow.toml"),
    },
    Preset {
        name: "ellipse-relaxation",
        toml: include_str!("../../presets/ellipse-relaxation.toml"),
    },
    Preset {
        name: "lone-swimmer",
        toml: include_str!("../../presets/lone-swimmer.toml"),
    },
    Preset {
        name: "fig2-motile-strong",
        toml: include_str!("../../presets/fig2-motile-strong.toml"),
    },
    Preset {
        name: "fig3-motile-weak",
        toml: include_str!("../../presets/fig3-motile-weak.toml"),
    },
    Preset {
        name: "fig4-nonmotile-weak",
        toml: include_str!("../../presets/fig4-nonmotile-weak.toml"),
    },
    Preset {
        name: "fig5-chemotaxis-both-walls",
        toml: include_str!("../../presets/fig5-chemotaxis-both-walls.toml"),
    },
    Preset {
        name: "fig6-chemotaxis-upper-wall",
        toml: include_str!("../../presets/fig6-chemotaxis-upper-wall.toml"),
    },
    Preset {
        name: "fig7-expansion",
        toml: include_str!("../../presets/fig7-expansion.toml"),
    },
    Preset {
        name: "peer-ellipse",
        toml: include_str!("../../presets/peer-ellipse.toml"),
    },
    Preset {
        name: "growth-single-cell",
        toml: include_str!("../../presets/growth-single-cell.toml"),
    },
    Preset {
        name: "growth-channel",
        toml: include_str!("../../presets/growth-channel.toml"),
    },
    Preset {
        name: "growth-eps",
        toml: include_str!("../../presets/growth-eps.toml"),
    },
    Preset {
        name: "appendix-convergence",
        toml: include_str!("../../presets/appendix-convergence.toml"),
    },
];

/// The preset called `name`.
pub fn preset(name: &str) -> Result<&'static Preset, ScenarioError> {
    PRESETS
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| ScenarioError::UnknownPreset(name.to_string()))
}

/// Parses a `--set` value as TOML, falling back to a bare string.
fn parse_override_value(text: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut t) => t.remove("v").expect("key v was just written"),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

/// Every dotted key of a scenario (`domain.nx`, `links.stiffness_dyn_per_cm2`,
/// …), from the defaults and the sections of the presets' array entries.
fn dotted_keys() -> Vec<String> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => walk(&key, sub, out),
                toml::Value::Array(a) => {
                    for sub in a.iter().filter_map(|x| x.as_table()) {
                        walk(&key, sub, out);
                    }
                    out.push(key);
                }
                _ => out.push(key),
            }
        }
    }
    let mut out = Vec::new();
    if let Ok(t) = Scenario::default().to_toml().parse::<toml::Table>() {
        walk("", &t, &mut out);
    }
    out.sort();
    out.dedup();
    out
}

/// Adds "did you mean …?" to an unknown-field message: the valid key
/// nearest to the unknown one (Levenshtein distance).
fn with_suggestion(message: &str) -> String {
    let Some(rest) = message.split("unknown field `").nth(1) else {
        return message.to_string();
    };
    let Some((bad, tail)) = rest.split_once('`') else {
        return message.to_string();
    };
    // A key given without its section (`nx` for `domain.nx`): name the
    // dotted keys that end in it.
    let full: Vec<String> = dotted_keys()
        .into_iter()
        .filter(|k| k.rsplit('.').next() == Some(bad) && k.contains('.'))
        .collect();
    if !full.is_empty() {
        return format!(
            "{message}\ndid you mean {}?",
            full.iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(" or ")
        );
    }
    let valid: Vec<&str> = tail.split('`').skip(1).step_by(2).collect();
    match valid.iter().min_by_key(|v| strsim::levenshtein(bad, v)) {
        Some(best) => format!("{message}\ndid you mean `{best}`?"),
        None => message.to_string(),
    }
}

/// Applies `section.key=value` overrides to a parsed TOML table.
pub fn apply_overrides(table: &mut toml::Table, sets: &[String]) -> Result<(), ScenarioError> {
    for s in sets {
        let (path, value) = s
            .split_once('=')
            .ok_or_else(|| ScenarioError::Override(s.clone(), "expected KEY=VALUE".into()))?;
        let parts: Vec<&str> = path.trim().split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(ScenarioError::Override(
                s.clone(),
                "empty key component".into(),
            ));
        }
        let mut t = &mut *table;
        for p in &parts[..parts.len() - 1] {
            let entry = t
                .entry(p.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = entry.as_table_mut().ok_or_else(|| {
                ScenarioError::Override(s.clone(), format!("`{p}` is not a section"))
            })?;
        }
        t.insert(
            parts[parts.len() - 1].to_string(),
            parse_override_value(value.trim()),
        );
    }
    Ok(())
}

/// `v` is a positive finite number, else the error naming `key`.
fn positive(key: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must be a positive finite number"))
    }
}

/// `v` is a finite number ≥ 0, else the error naming `key`.
fn non_negative(key: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(key, v, "must be a finite number ≥ 0"))
    }
}

impl DomainSection {
    /// The box and grid: positive sizes, 4 to 16384 nodes per axis.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let d = self;
        positive("domain.length_x_um", d.length_x_um)?;
        positive("domain.length_y_um", d.length_y_um)?;
        for (key, n) in [("domain.nx", d.nx), ("domain.ny", d.ny)] {
            if n < 4 {
                return Err(invalid(
                    key,
                    n,
                    "the grid needs at least 4 nodes (the kernel's support)",
                ));
            }
            if n > 1 << 14 {
                return Err(invalid(key, n, "more than 16384 nodes along one axis"));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// Growth's rates, yields and clock; growth needs a concentration (the
    /// substrate field or a fixed value).
    fn validate_growth(&self) -> Result<(), ScenarioError> {
        let g = &self.growth;
        if !g.enabled {
            return Ok(());
        }
        non_negative("growth.mu_max_per_h", g.mu_max_per_h)?;
        non_negative("growth.half_saturation", g.half_saturation)?;
        positive("growth.yield_coefficient", g.yield_coefficient)?;
        if !(g.division_area_ratio.is_finite() && g.division_area_ratio > 1.0) {
            return Err(invalid(
                "growth.division_area_ratio",
                g.division_area_ratio,
                "a cell must grow before it divides: give a ratio above 1 (2 = at twice the birth area)",
            ));
        }
        if !(g.division_spread.is_finite() && (0.0..0.5).contains(&g.division_spread)) {
            return Err(invalid(
                "growth.division_spread",
                g.division_spread,
                "must lie in [0, 0.5): a fraction of the mean threshold",
            ));
        }
        if g.division_area_ratio * (1.0 - g.division_spread) <= 1.0 {
            return Err(invalid(
                "growth.division_spread",
                g.division_spread,
                &format!(
                    "a cell could divide below its birth size: the lowest threshold, division_area_ratio × (1 − spread) = {}, must exceed 1",
                    g.division_area_ratio * (1.0 - g.division_spread)
                ),
            ));
        }
        let grow_per_step = (g.mu_max_per_h / 60.0 * g.clock.step_min).exp();
        if grow_per_step >= g.division_area_ratio * (1.0 - g.division_spread) {
            return Err(invalid(
                "growth.clock.step_min",
                g.clock.step_min,
                &format!(
                    "a cell would grow {grow_per_step:.3}× in one biological step at μ_max = {} /h, past its division threshold: take a shorter step",
                    g.mu_max_per_h
                ),
            ));
        }
        if let Some(c) = g.fixed_concentration {
            non_negative("growth.fixed_concentration", c)?;
        } else if !self.substrate.enabled {
            return Err(invalid(
                "growth.fixed_concentration",
                "(none)",
                "growing cells need a concentration: set substrate.enabled = true or give growth.fixed_concentration",
            ));
        }
        non_negative("growth.eps_yield", g.eps_yield)?;
        let k = &g.clock;
        positive("growth.clock.step_min", k.step_min)?;
        positive("growth.clock.relax_s", k.relax_s)?;
        non_negative("growth.clock.substrate_relax_s", k.substrate_relax_s)?;
        positive("growth.clock.source_interval_s", k.source_interval_s)?;
        let dt = self.time.dt_s;
        if k.relax_s < 10.0 * dt {
            return Err(invalid(
                "growth.clock.relax_s",
                k.relax_s,
                &format!("the relaxation must last at least 10 time steps (time.dt_s = {dt} s)"),
            ));
        }
        let whole = |x: f64| (x / dt - (x / dt).round()).abs() <= 1e-6 * (x / dt).max(1.0);
        if !whole(k.relax_s) {
            return Err(invalid(
                "growth.clock.relax_s",
                k.relax_s,
                &format!("must be a whole number of time steps (time.dt_s = {dt} s)"),
            ));
        }
        if k.source_interval_s > 0.1 * k.relax_s {
            return Err(invalid(
                "growth.clock.source_interval_s",
                k.source_interval_s,
                &format!(
                    "the sources must be updated at least 10 times per relaxation (growth.clock.relax_s = {} s), or the area feedback can overshoot",
                    k.relax_s
                ),
            ));
        }
        let (r, q) = (
            (k.relax_s / dt).round() as u64,
            (k.source_interval_s / dt).round().max(1.0) as u64,
        );
        if !whole(k.source_interval_s) || !r.is_multiple_of(q) {
            return Err(invalid(
                "growth.clock.source_interval_s",
                k.source_interval_s,
                &format!(
                    "must be a whole number of time steps dividing the relaxation (growth.clock.relax_s = {} s, time.dt_s = {dt} s), so that every relaxation starts with fresh sources",
                    k.relax_s
                ),
            ));
        }
        if k.substrate_relax_s > 10.0 {
            return Err(invalid(
                "growth.clock.substrate_relax_s",
                k.substrate_relax_s,
                "at most 10 s: the explicit substrate takes about 10⁴ sub-steps per second at the paper's grid, every biological step",
            ));
        }
        if let Some(h) = k.end_h {
            positive("growth.clock.end_h", h)?;
        }
        if g.detach && !self.walls.is_empty() && !self.links.cell_wall {
            return Err(invalid(
                "growth.detach",
                "true",
                "with links.cell_wall = false no cell is ever tied to a wall, so every cell would detach at the second biological step: turn links.cell_wall on or set growth.detach = false",
            ));
        }
        Ok(())
    }

    /// `growth.clock.end_h` turned into `time.end_s`: one relaxation per
    /// biological step, as many steps as reach the end (rounded up). The
    /// key is cleared, so the written scenario holds the end time alone.
    fn resolve_biological_end(&mut self) {
        let k = &mut self.growth.clock;
        let usable = k.step_min.is_finite() && k.step_min > 0.0 && k.relax_s.is_finite();
        // an unusable end_h stays for validate() to refuse with its key
        let good = k.end_h.is_some_and(|h| h.is_finite() && h > 0.0);
        if let (true, true, true, Some(h)) = (self.growth.enabled, usable, good, k.end_h) {
            let steps = (h * 60.0 / k.step_min - 1e-9).ceil().max(1.0);
            self.time.end_s = steps * k.relax_s;
            k.end_h = None;
        }
    }
}

impl TimeSection {
    /// The semi-implicit step's form: `implicit_scheme` when set; unset,
    /// Rosenbrock with the tethered walls and backward Euler with the
    /// no-slip walls, the form that reproduces Fig. 2 more closely with
    /// each (15–20 seeds at 20×; docs/NUMERICS.md, "Two stages: the
    /// Rosenbrock scheme" and "The walls held by their no-slip condition").
    pub fn scheme(&self) -> crate::model::implicit::ImplicitScheme {
        use crate::model::implicit::ImplicitScheme;
        use crate::model::no_slip::Walls;
        self.implicit_scheme.unwrap_or(match self.walls {
            Walls::Tethered => ImplicitScheme::Rosenbrock,
            Walls::NoSlip => ImplicitScheme::BackwardEuler,
        })
    }

    /// Positive Δt, end time and CFL cap; at least one step.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let t = self;
        positive("time.dt_s", t.dt_s)?;
        positive("time.end_s", t.end_s)?;
        positive("time.max_cfl", t.max_cfl)?;
        if (t.end_s / t.dt_s).round().max(0.0) as u64 == 0 {
            return Err(invalid(
                "time.end_s",
                t.end_s,
                &format!(
                    "shorter than one time step (time.dt_s = {}): the run would take no step",
                    t.dt_s
                ),
            ));
        }
        Ok(())
    }
}

impl MotilitySection {
    /// Non-negative forces, rates and lengths; finite prescribed field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let m = self;
        non_negative("motility.swim_force_dyn_per_cm", m.swim_force_dyn_per_cm)?;
        non_negative(
            "motility.flagellum_wavelength_um",
            m.flagellum_wavelength_um,
        )?;
        non_negative("motility.flagellum_amplitude_um", m.flagellum_amplitude_um)?;
        positive("motility.flagellar_period_s", m.flagellar_period_s)?;
        non_negative("motility.tumble_rate_per_s", m.tumble_rate_per_s)?;
        non_negative(
            "motility.tumble_rate_increase_per_s",
            m.tumble_rate_increase_per_s,
        )?;
        positive("motility.sensing_interval_s", m.sensing_interval_s)?;
        if !m.prescribed_value.is_finite()
            || m.prescribed_gradient_per_um.iter().any(|g| !g.is_finite())
        {
            return Err(invalid(
                "motility.prescribed_gradient_per_um",
                format!("{:?}", m.prescribed_gradient_per_um),
                "must be finite",
            ));
        }
        Ok(())
    }
}

impl LinksSection {
    /// Non-negative stiffness and distances; the formation fraction in (0, 1].
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let l = self;
        non_negative("links.stiffness_dyn_per_cm2", l.stiffness_dyn_per_cm2)?;
        positive("links.interval_s", l.interval_s)?;
        non_negative("links.cell_cell_form_um", l.cell_cell_form_um)?;
        non_negative("links.cell_cell_break_um", l.cell_cell_break_um)?;
        non_negative("links.cell_wall_form_um", l.cell_wall_form_um)?;
        non_negative("links.cell_wall_break_um", l.cell_wall_break_um)?;
        non_negative("links.ring_site_spacing_um", l.ring_site_spacing_um)?;
        non_negative("links.wall_site_spacing_um", l.wall_site_spacing_um)?;
        if !(l.form_max_length_fraction > 0.0 && l.form_max_length_fraction <= 1.0) {
            return Err(invalid(
                "links.form_max_length_fraction",
                l.form_max_length_fraction,
                "must be in (0, 1]: a link longer than its break distance would break at once",
            ));
        }
        if !(l.form_max_angle_deg > 0.0 && l.form_max_angle_deg <= 180.0) {
            return Err(invalid(
                "links.form_max_angle_deg",
                l.form_max_angle_deg,
                "must be in (0, 180] degrees: 180 accepts every free point, 0 none",
            ));
        }
        Ok(())
    }
}

impl SubstrateSection {
    /// Non-negative diffusivity, uptake and values.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let sb = self;
        non_negative("substrate.diffusivity_cm2_s", sb.diffusivity_cm2_s)?;
        non_negative("substrate.uptake_cm2_s", sb.uptake_cm2_s)?;
        non_negative("substrate.initial", sb.initial)?;
        non_negative("substrate.wall_value", sb.wall_value)?;
        Ok(())
    }
}

impl OutputSection {
    /// Positive intervals; picture times finite and ≥ 0.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("output.interval_s", self.interval_s)?;
        if let Some(c) = self.checkpoint_interval_s {
            positive("output.checkpoint_interval_s", c)?;
        }
        if let Some(c) = self.vtk_interval_s {
            positive("output.vtk_interval_s", c)?;
        }
        if let Some(c) = self.png_interval_s {
            positive("output.png_interval_s", c)?;
        }
        for (k, &t) in self.png_times_s.iter().enumerate() {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid(
                    &format!("output.png_times_s[{k}]"),
                    t,
                    "a picture time must be a finite time ≥ 0 s",
                ));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// Parses TOML text, applying `--set` overrides first; `origin` names the
    /// source in messages.
    pub fn from_toml(text: &str, origin: &str, sets: &[String]) -> Result<Self, ScenarioError> {
        let parse_err = |origin: String| {
            move |e: toml::de::Error| ScenarioError::Parse {
                origin,
                message: with_suggestion(e.to_string().trim_end()),
            }
        };
        let sc: Scenario = if sets.is_empty() {
            // Straight from the text, so messages carry line and column.
            toml::from_str(text).map_err(parse_err(origin.to_string()))?
        } else {
            let mut table: toml::Table = text.parse().map_err(parse_err(origin.to_string()))?;
            apply_overrides(&mut table, sets)?;
            table.try_into().map_err(parse_err(format!(
                "{origin} (with --set {})",
                sets.join(" ")
            )))?
        };
        let mut sc = sc;
        sc.resolve_biological_end();
        let auto = sc.time.dt_s.is_nan();
        if auto {
            // Provisional, for the checks and the limits; replaced below.
            sc.time.dt_s = TimeSection::default().dt_s;
        }
        sc.validate()?;
        if auto {
            sc.choose_dt()?;
            let dt = sc.time.dt_s;
            sc.validate().map_err(|e| {
                invalid(
                    "time.dt_s",
                    "auto",
                    &format!("chose {dt:e} s, with which the scenario does not hold: {e}; give time.dt_s in seconds"),
                )
            })?;
        }
        Ok(sc)
    }

    /// `time.dt_s = "auto"`: the step from the limits that still bind with
    /// `time.integrator` ([`crate::model::Model::stability_limits`]: for the
    /// semi-implicit integrator the links and the advective CFL; for the
    /// explicit one every elastic force too), times [`AUTO_DT_FRACTION`]
    /// ([`AUTO_DT_FRACTION_SEMI_IMPLICIT`]),
    /// at most [`AUTO_DT_PER_BEAT`] of the flagellar period when cells swim,
    /// then lowered so that the link interval (else the insertion interval)
    /// is a whole number of steps. Logs the choice and its bound.
    pub fn choose_dt(&mut self) -> Result<(), ScenarioError> {
        let mut probe = self.clone();
        probe.time.integrator = Integrator::Explicit; // no calibration needed
        let model = crate::model::Model::from_scenario(&probe)?;
        let mut limits = model.stability_limits_for(self.time.integrator);
        let fraction = match self.time.integrator {
            Integrator::Explicit => AUTO_DT_FRACTION,
            Integrator::SemiImplicit => AUTO_DT_FRACTION_SEMI_IMPLICIT,
        };
        for l in limits.iter_mut() {
            l.1 *= fraction;
        }
        let swims =
            self.motility.swimming && (!self.initial_cells.is_empty() || self.inflow.enabled);
        if swims {
            limits.push((
                "flagellar beat (motility.flagellar_period_s / 100)",
                AUTO_DT_PER_BEAT * self.motility.flagellar_period_s,
            ));
        }
        // An estimate of 1e100 s or more comes from a zero rate (no flow, no
        // stiffness): no limit at all.
        limits.retain(|l| l.1.is_finite() && l.1 < 1e100);
        let Some((what, bound)) = limits.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1)) else {
            return Err(invalid(
                "time.dt_s",
                "auto",
                "no limit that stays explicit binds in this scenario (no flow, no links, no swimming cells): give time.dt_s in seconds",
            ));
        };
        let links_on = self.links.cell_cell || self.links.cell_wall;
        let clock = if self.growth.enabled {
            // It divides the relaxation (validated): both are whole steps.
            Some((
                "growth.clock.source_interval_s",
                self.growth.clock.source_interval_s,
            ))
        } else if links_on {
            Some(("links.interval_s", self.links.interval_s))
        } else if self.inflow.enabled {
            Some(("inflow.interval_s", self.inflow.interval_s))
        } else {
            None
        };
        let dt = match clock {
            Some((_, t)) if t > 0.0 => t / (t / bound - 1e-9).ceil().max(1.0),
            _ => bound,
        };
        tracing::info!(
            "time.dt_s = \"auto\" (time.integrator = \"{}\"): {dt:.4e} s, {:.1}× the paper's 1.25e-6 s; bound: {} at {:.4e} s ({} of its estimate){}",
            match self.time.integrator {
                Integrator::Explicit => "explicit",
                Integrator::SemiImplicit => "semi-implicit",
            },
            dt / 1.25e-6,
            what,
            bound,
            if what.starts_with("flagellar") {
                "all".to_string()
            } else {
                format!("1/{:.0}", 1.0 / fraction)
            },
            clock.map_or(String::new(), |(k, t)| format!(", then {} steps per {k} = {t} s", (t / dt).round()))
        );
        self.time.dt_s = dt;
        Ok(())
    }

    /// Loads a preset by name or, if the argument names a `.toml` file or an
    /// existing path, the file.
    pub fn load(name_or_path: &str, sets: &[String]) -> Result<Self, ScenarioError> {
        let path = Path::new(name_or_path);
        if name_or_path.ends_with(".toml") || path.exists() {
            let text = std::fs::read_to_string(path)
                .map_err(|e| ScenarioError::Io(name_or_path.to_string(), e))?;
            if text.parse::<toml::Table>().is_ok_and(|t| t.is_empty()) {
                return Err(ScenarioError::Parse {
                    origin: name_or_path.to_string(),
                    message: "the file sets no key, so every value would be a default: write the keys of the scenario (e.g. start from `biofilm-ib show fig2-motile-strong`), or at least a `description`, to run the defaults on purpose".into(),
                });
            }
            Scenario::from_toml(&text, name_or_path, sets)
        } else {
            let p = preset(name_or_path)?;
            Scenario::from_toml(p.toml, &format!("preset {}", p.name), sets)
        }
    }

    /// The scenario as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("scenario serialises")
    }

    /// Checks every value's range; the first problem is returned.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.seed > i64::MAX as u64 {
            return Err(invalid(
                "seed",
                self.seed,
                "must be at most 9223372036854775807 (a TOML integer)",
            ));
        }
        self.domain.validate()?;
        let d = &self.domain;
        self.time.validate()?;
        let f = &self.fluid;
        positive("fluid.density_g_cm3", f.density_g_cm3)?;
        positive("fluid.viscosity_g_cm_s", f.viscosity_g_cm_s)?;
        if !f.body_force_dyn_per_cm3.is_finite() {
            return Err(invalid(
                "fluid.body_force_dyn_per_cm3",
                f.body_force_dyn_per_cm3,
                "must be finite",
            ));
        }
        if f.initial_velocity_um_s.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                "fluid.initial_velocity_um_s",
                format!("{:?}", f.initial_velocity_um_s),
                "must be finite",
            ));
        }
        if let Some(p) = f.channel_point_um {
            self.inside_box("fluid.channel_point_um", p)?;
        }
        let c = &self.cells;
        positive("cells.radius_um", c.radius_um)?;
        non_negative(
            "cells.stretch_modulus_dyn_per_cm",
            c.stretch_modulus_dyn_per_cm,
        )?;
        non_negative("cells.bending_modulus_dyn_cm", c.bending_modulus_dyn_cm)?;
        non_negative("cells.rest_length_ratio", c.rest_length_ratio)?;
        positive("fluid.delta_width_um", self.fluid.delta_width_um)?;
        if self.fluid.delta_spreading == Spreading::FixedWidth {
            self.delta_width("fluid.delta_width_um", self.fluid.delta_width_um)?;
        }
        if self.fluid.scheme == Scheme::DivergenceFree {
            self.divergence_free_scheme()?;
            if self.time.integrator == Integrator::SemiImplicit {
                return Err(invalid(
                    "time.integrator",
                    "semi-implicit",
                    "has no divergence-free form yet (its drag is built from the standard kernel's weights): set fluid.scheme = \"standard\" or time.integrator = \"explicit\"",
                ));
            }
        }
        if self.time.walls == crate::model::no_slip::Walls::NoSlip
            && self.time.integrator != Integrator::SemiImplicit
        {
            return Err(invalid(
                "time.walls",
                "no-slip",
                "holds the walls within the semi-implicit integrator's step: set time.integrator = \"semi-implicit\", or time.walls = \"tethered\"",
            ));
        }
        if let Some(s) = self.time.implicit_scheme {
            if self.time.integrator != Integrator::SemiImplicit {
                return Err(invalid(
                    "time.implicit_scheme",
                    s.name(),
                    "is how the semi-implicit integrator solves its step: set time.integrator = \"semi-implicit\", or leave time.implicit_scheme out",
                ));
            }
        }
        if c.points != 0 && c.points < 3 {
            return Err(invalid(
                "cells.points",
                c.points,
                "a ring needs at least 3 points (or 0 for automatic)",
            ));
        }
        if 2.0 * c.radius_um >= d.length_x_um.min(d.length_y_um) {
            return Err(invalid(
                "cells.radius_um",
                c.radius_um,
                "the cell does not fit in the box",
            ));
        }
        for (k, cell) in self.initial_cells.iter().enumerate() {
            let key = format!("initial_cells[{k}].center_um");
            self.inside_box(&key, cell.center_um)?;
            positive(&format!("initial_cells[{k}].aspect"), cell.aspect)?;
            if !cell.angle_deg.is_finite() {
                return Err(invalid(
                    &format!("initial_cells[{k}].angle_deg"),
                    cell.angle_deg,
                    "must be finite",
                ));
            }
        }
        for (k, w) in self.walls.iter().enumerate() {
            let key = format!("walls[{k}].vertices_um");
            if w.vertices_um.len() < 2 {
                return Err(invalid(
                    &key,
                    format!("{:?}", w.vertices_um),
                    "a wall needs at least 2 vertices",
                ));
            }
            for v in &w.vertices_um {
                let inside =
                    v[0] >= 0.0 && v[0] <= d.length_x_um && v[1] >= 0.0 && v[1] <= d.length_y_um;
                if !inside || !v[0].is_finite() || !v[1].is_finite() {
                    return Err(invalid(
                        &key,
                        format!("[{}, {}]", v[0], v[1]),
                        &format!(
                            "vertex outside the box [0, {}] × [0, {}] µm",
                            d.length_x_um, d.length_y_um
                        ),
                    ));
                }
            }
            let length: f64 = w
                .vertices_um
                .windows(2)
                .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]))
                .sum();
            if length <= 0.0 {
                return Err(invalid(
                    &key,
                    format!("{:?}", w.vertices_um),
                    "the polyline has zero length",
                ));
            }
            non_negative(
                &format!("walls[{k}].tether_modulus_dyn_per_cm3"),
                w.tether_modulus_dyn_per_cm3,
            )?;
            non_negative(
                &format!("walls[{k}].stretch_modulus_dyn_per_cm"),
                w.stretch_modulus_dyn_per_cm,
            )?;
            if w.points == 1 {
                return Err(invalid(
                    &format!("walls[{k}].points"),
                    1,
                    "a wall needs at least 2 points (or 0 for automatic)",
                ));
            }
        }
        self.motility.validate()?;
        let f = &self.inflow;
        positive("inflow.interval_s", f.interval_s)?;
        non_negative("inflow.min_spacing_um", f.min_spacing_um)?;
        if !(1..=1000).contains(&f.draws_per_attempt) {
            return Err(invalid(
                "inflow.draws_per_attempt",
                f.draws_per_attempt.to_string(),
                "must be 1 to 1000 (points drawn per insertion attempt)",
            ));
        }
        if f.enabled {
            self.inside_box("inflow.box_min_um", f.box_min_um)?;
            self.inside_box("inflow.box_max_um", f.box_max_um)?;
            if f.box_max_um[0] < f.box_min_um[0] || f.box_max_um[1] < f.box_min_um[1] {
                return Err(invalid(
                    "inflow.box_max_um",
                    format!("{:?}", f.box_max_um),
                    "must not be below inflow.box_min_um",
                ));
            }
        }
        for (key, v) in [
            ("inflow.remove_downstream_x_um", f.remove_downstream_x_um),
            ("inflow.remove_upstream_x_um", f.remove_upstream_x_um),
        ] {
            if let Some(x) = v {
                if !x.is_finite() {
                    return Err(invalid(key, x, "must be finite"));
                }
            }
        }
        for (k, cell) in self.initial_cells.iter().enumerate() {
            if let Some(d) = cell.swim_direction_deg {
                if !d.is_finite() {
                    return Err(invalid(
                        &format!("initial_cells[{k}].swim_direction_deg"),
                        d,
                        "must be finite",
                    ));
                }
            }
        }
        self.links.validate()?;
        self.substrate.validate()?;
        self.validate_growth()?;
        let sb = &self.substrate;
        if self.motility.chemotaxis == Chemotaxis::Substrate && !sb.enabled {
            return Err(invalid(
                "motility.chemotaxis",
                "\"substrate\"",
                "needs substrate.enabled = true",
            ));
        }
        self.output.validate()?;
        Ok(())
    }

    /// The scenario as a run writes it to `scenario.toml`: defaults that
    /// depend on other keys filled in (the channel point: the box centre;
    /// the ring points: the automatic count on this grid, the same ring).
    /// A wall's automatic `points = 0` stays: an explicit count spaces the
    /// points along a polyline differently.
    pub fn resolved(&self) -> Scenario {
        let mut r = self.clone();
        if r.cells.points == 0 {
            let d = &r.domain;
            let grid = crate::numerics::grid::Grid::new(
                d.nx,
                d.ny,
                d.length_x_um * UM,
                d.length_y_um * UM,
            );
            r.cells.points =
                crate::model::structure::auto_ring_points(r.cells.radius_um * UM, grid.h());
        }
        if r.fluid.channel_point_um.is_none() {
            r.fluid.channel_point_um =
                Some([0.5 * r.domain.length_x_um, 0.5 * r.domain.length_y_um]);
        }
        r
    }

    /// For each wall, whether it lies above the channel point (by the mean y
    /// of its vertices): the "upper" and "lower" walls of the reports.
    pub fn upper_walls(&self) -> Vec<bool> {
        let cy = self
            .fluid
            .channel_point_um
            .map_or(0.5 * self.domain.length_y_um, |p| p[1]);
        self.walls
            .iter()
            .map(|w| {
                w.vertices_um.iter().map(|v| v[1]).sum::<f64>() / w.vertices_um.len() as f64 > cy
            })
            .collect()
    }

    /// The steps of `output.png_times_s` (nearest step to each time),
    /// sorted and without repeats.
    pub fn png_steps(&self) -> Vec<u64> {
        let mut v: Vec<u64> = self
            .output
            .png_times_s
            .iter()
            .map(|t| (t / self.time.dt_s).round() as u64)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// `fluid.scheme = "divergence-free"` has no fixed-width form: every
    /// point's footprint must be the grid kernel.
    fn divergence_free_scheme(&self) -> Result<(), ScenarioError> {
        let f = &self.fluid;
        let d = &self.domain;
        // The fixed-width delta is active when wider than 4h along either
        // axis (Blob::new): refuse then.
        let four_h = 4.0 * (d.length_x_um / d.nx as f64).min(d.length_y_um / d.ny as f64);
        if f.delta_spreading == Spreading::FixedWidth && f.delta_width_um > four_h * (1.0 + 1e-9) {
            return Err(invalid(
                "fluid.scheme",
                "divergence-free",
                &format!(
                    "works with the grid kernel only, and on this grid the fixed-width delta (fluid.delta_width_um = {} µm) is wider than 4h = {four_h} µm: set fluid.delta_spreading = \"grid-kernel\"",
                    f.delta_width_um
                ),
            ));
        }
        Ok(())
    }

    /// The fixed-width delta's support (µm, already checked positive and finite): within
    /// the box and within what [`crate::numerics::delta::Blob`] covers on this grid.
    fn delta_width(&self, key: &str, width_um: f64) -> Result<(), ScenarioError> {
        let d = &self.domain;
        if width_um >= 0.5 * d.length_x_um.min(d.length_y_um) {
            return Err(invalid(
                key,
                width_um,
                "must be below half the box's shorter side",
            ));
        }
        let grid =
            crate::numerics::grid::Grid::new(d.nx, d.ny, d.length_x_um * UM, d.length_y_um * UM);
        crate::numerics::delta::Blob::new(&grid, width_um * UM)
            .map(|_| ())
            .map_err(|why| invalid(key, width_um, &format!("on this grid the blob {why}")))
    }

    fn inside_box(&self, key: &str, p: [f64; 2]) -> Result<(), ScenarioError> {
        let d = &self.domain;
        if p[0].is_finite()
            && p[1].is_finite()
            && p[0] >= 0.0
            && p[0] < d.length_x_um
            && p[1] >= 0.0
            && p[1] < d.length_y_um
        {
            Ok(())
        } else {
            Err(invalid(
                key,
                format!("[{}, {}]", p[0], p[1]),
                &format!(
                    "outside the box [0, {}) × [0, {}) µm",
                    d.length_x_um, d.length_y_um
                ),
            ))
        }
    }

    /// Number of time steps to reach `time.end_s`.
    pub fn end_step(&self) -> u64 {
        (self.time.end_s / self.time.dt_s).round().max(0.0) as u64
    }
}
