//! The model of a scenario: [`Model::from_scenario`] turns the file's
//! continuum quantities (µm, s, dyn/cm², …) into the model's parameters and
//! initial state in CGS, refusing what cannot run (memory, overlapping
//! cells, a channel point on a wall) before anything large is allocated.

use super::{Scenario, ScenarioError};
use crate::model::links::LinkParams;
use crate::model::microbe::{self, LinearField, Motility, Purpose, SwimParams, TumbleParams};
use crate::model::structure::{self, polyline_points, Ring, RingConstants, Wall};
use crate::model::substrate::SubstrateParams;
use crate::model::{auto_ring_points, make_ring, Cell, Inflow, Model, Params, State};
use crate::numerics::delta::Blob;
use crate::numerics::grid::Grid;
use crate::numerics::units::{steps_every, UM};
use rand::Rng;

fn invalid(key: String, value: String, reason: String) -> ScenarioError {
    ScenarioError::Invalid { key, value, reason }
}

impl Model {
    /// Builds the model of a (validated) scenario.
    pub fn from_scenario(sc: &Scenario) -> Result<Model, ScenarioError> {
        sc.validate()?;
        match crate::scenario::memory::check(sc) {
            Err(why) => {
                return Err(invalid(
                    "domain.nx, domain.ny".into(),
                    format!("{}, {}", sc.domain.nx, sc.domain.ny),
                    why,
                ))
            }
            Ok(Some(warning)) => tracing::warn!("{warning}"),
            Ok(None) => {}
        }
        let d = &sc.domain;
        let grid = Grid::new(d.nx, d.ny, d.length_x_um * UM, d.length_y_um * UM);
        let h = grid.h();
        let dt = sc.time.dt_s;
        let radius = sc.cells.radius_um * UM;
        let ring_points = if sc.cells.points == 0 {
            auto_ring_points(radius, h)
        } else {
            sc.cells.points
        };
        let ds = structure::polygon_spacing(radius, ring_points);
        let ring_constants = RingConstants::from_moduli(
            sc.cells.stretch_modulus_dyn_per_cm,
            sc.cells.bending_modulus_dyn_cm,
            ds,
        );
        let footprint = match sc.fluid.delta_spreading {
            crate::scenario::Spreading::GridKernel => None,
            crate::scenario::Spreading::FixedWidth => {
                let kernel_um = 4.0 * grid.hx.max(grid.hy) / UM;
                let width_um = sc.fluid.delta_width_um;
                if width_um < kernel_um * (1.0 - 1e-9) {
                    tracing::warn!(
                        "fluid.delta_width_um = {width_um} µm is narrower than the grid kernel's 4h = {kernel_um} µm on this grid: the grid kernel is used, so swimming, the walls' no-slip, uptake and sensing differ from runs on grids fine enough for the width"
                    );
                }
                Blob::new(&grid, width_um * UM).map_err(|why| {
                    invalid("fluid.delta_width_um".into(), width_um.to_string(), why)
                })?
            }
        };
        let growth = sc.growth.enabled.then(|| {
            let g = &sc.growth;
            crate::model::growth::GrowthParams {
                mu_max: g.mu_max_per_h / 3600.0,
                half_saturation: g.half_saturation,
                yield_coefficient: g.yield_coefficient,
                division_ratio: g.division_area_ratio,
                division_spread: g.division_spread,
                birth_biomass: crate::model::growth::polygon_area(radius, ring_points),
                rod_width: 2.0 * radius,
                birth_spacing: ds,
                birth_constants: ring_constants,
                plane: g.division_plane,
                shape: g.shape,
                fixed_concentration: g.fixed_concentration,
                eps: g.eps.then_some(crate::model::growth::EpsParams {
                    yield_fraction: g.eps_yield,
                }),
                dt_bio: g.clock.step_min * 60.0,
                relax_steps: steps_every(g.clock.relax_s, dt),
                substrate_relax: g.clock.substrate_relax_s,
                source_every: steps_every(g.clock.source_interval_s, dt),
                detach: g.detach,
                ring_site: sc.links.ring_site_spacing_um * UM,
            }
        });
        let params = Params {
            grid,
            dt,
            integrator: sc.time.integrator,
            walls: sc.time.walls,
            implicit_scheme: sc.time.scheme(),
            rho: sc.fluid.density_g_cm3,
            mu: sc.fluid.viscosity_g_cm_s,
            body_force: sc.fluid.body_force_dyn_per_cm3,
            kernel: sc.fluid.delta_kernel,
            backend: crate::numerics::simd::Backend::from_env(),
            advection: sc.fluid.advection,
            speed_limit: sc.time.max_cfl * h / dt,
            cell_radius: radius,
            ring_points,
            ring_constants,
            rest_length_ratio: sc.cells.rest_length_ratio,
            ring_basis: (0..ring_points)
                .map(|m| {
                    let t = std::f64::consts::TAU * m as f64 / ring_points as f64;
                    [t.cos(), t.sin()]
                })
                .collect(),
            seed: sc.seed,
            swim: SwimParams {
                enabled: sc.motility.swimming,
                force: sc.motility.swim_force_dyn_per_cm,
                wavelength: sc.motility.flagellum_wavelength_um * UM,
                amplitude: sc.motility.flagellum_amplitude_um * UM,
                period: sc.motility.flagellar_period_s,
                radius,
            },
            fixed_delta: footprint,
            scheme: sc.fluid.scheme,
            tumble: TumbleParams {
                rate0: sc.motility.tumble_rate_per_s,
                rate1: sc.motility.tumble_rate_increase_per_s,
                chemotaxis: sc.motility.chemotaxis != crate::scenario::Chemotaxis::None,
                response: sc.motility.chemotaxis_response,
            },
            signal: match sc.motility.chemotaxis {
                crate::scenario::Chemotaxis::None | crate::scenario::Chemotaxis::Substrate => None,
                crate::scenario::Chemotaxis::Prescribed => Some(LinearField {
                    c0: sc.motility.prescribed_value,
                    gradient: [
                        sc.motility.prescribed_gradient_per_um[0] / UM,
                        sc.motility.prescribed_gradient_per_um[1] / UM,
                    ],
                }),
            },
            sensing_every: steps_every(sc.motility.sensing_interval_s, dt),
            inflow: Inflow {
                enabled: sc.inflow.enabled,
                every: steps_every(sc.inflow.interval_s, dt),
                box_min: [sc.inflow.box_min_um[0] * UM, sc.inflow.box_min_um[1] * UM],
                box_max: [sc.inflow.box_max_um[0] * UM, sc.inflow.box_max_um[1] * UM],
                min_spacing: sc.inflow.min_spacing_um * UM,
                draws: sc.inflow.draws_per_attempt,
                remove_downstream: sc.inflow.remove_downstream_x_um.map(|x| x * UM),
                remove_upstream: sc.inflow.remove_upstream_x_um.map(|x| x * UM),
            },
            remotile_after_unlink: sc.motility.remotile_after_unlink,
            senses_substrate: sc.motility.chemotaxis == crate::scenario::Chemotaxis::Substrate,
            links: LinkParams {
                cell_cell: sc.links.cell_cell,
                cell_wall: sc.links.cell_wall,
                stiffness: sc.links.stiffness_dyn_per_cm2,
                cc_form: sc.links.cell_cell_form_um * UM,
                cc_break: sc.links.cell_cell_break_um * UM,
                cw_form: sc.links.cell_wall_form_um * UM,
                cw_break: sc.links.cell_wall_break_um * UM,
                form_fraction: sc.links.form_max_length_fraction,
                form_cos: if sc.links.form_max_angle_deg >= 180.0 {
                    -1.0
                } else {
                    sc.links.form_max_angle_deg.to_radians().cos()
                },
                ring_site: sc.links.ring_site_spacing_um * UM,
                wall_site: sc.links.wall_site_spacing_um * UM,
                max_cc: sc.links.max_cell_cell,
                max_cw: sc.links.max_cell_wall,
                cell_radius: radius,
                // the largest a growing cell gets (its capsule included),
                // with room for its deformation
                fixed_reach: sc.growth.enabled.then(|| {
                    let g = &sc.growth;
                    let eps = if g.eps { 1.0 + g.eps_yield } else { 1.0 };
                    1.5 * radius * (g.division_area_ratio * (1.0 + g.division_spread) * eps).sqrt()
                }),
            },
            link_every: steps_every(sc.links.interval_s, dt),
            substrate: sc.substrate.enabled.then_some(SubstrateParams {
                diffusivity: sc.substrate.diffusivity_cm2_s,
                uptake: sc.substrate.uptake_cm2_s,
                wall_value: sc.substrate.wall_value,
            }),
            wall_substrate: sc.walls.iter().map(|w| w.substrate).collect(),
            growth,
        };

        let mut walls = Vec::new();
        for w in &sc.walls {
            let verts: Vec<[f64; 2]> = w
                .vertices_um
                .iter()
                .map(|v| [v[0] * UM, v[1] * UM])
                .collect();
            let count = (w.points != 0).then_some(w.points);
            let (pts, closing) = polyline_points(&verts, 0.5 * h, count, [grid.lx, grid.ly]);
            walls.push(Wall::new(
                pts,
                closing,
                w.tether_modulus_dyn_per_cm3,
                w.stretch_modulus_dyn_per_cm,
            ));
        }

        if params.walls == crate::model::no_slip::Walls::NoSlip {
            crate::model::no_slip::NoSlip::layout(&walls, grid.nx, grid.lx).map_err(|why| {
                invalid(
                    "time.walls".into(),
                    "\"no-slip\"".into(),
                    format!("{why}; hold such walls with time.walls = \"tethered\""),
                )
            })?;
        }

        let seed = sc
            .fluid
            .channel_point_um
            .map(|p| [p[0] * UM, p[1] * UM])
            .unwrap_or([0.5 * grid.lx, 0.5 * grid.ly]);
        let region = structure::channel_region(&grid, &walls, seed).ok_or_else(|| {
            invalid(
                "fluid.channel_point_um".into(),
                format!("[{}, {}]", seed[0] / UM, seed[1] / UM),
                "the point lies on a wall; choose one inside the channel".into(),
            )
        })?;

        let mut cells = Vec::new();
        for (k, ic) in sc.initial_cells.iter().enumerate() {
            let c = [ic.center_um[0] * UM, ic.center_um[1] * UM];
            for (wk, w) in walls.iter().enumerate() {
                let dist = structure::distance_to_wall(&grid, w, c);
                if dist <= radius {
                    return Err(invalid(
                        format!("initial_cells[{k}].center_um"),
                        format!("[{}, {}]", ic.center_um[0], ic.center_um[1]),
                        format!(
                            "the cell overlaps walls[{wk}] (centre {:.3} µm from it, radius {} µm)",
                            dist / UM,
                            radius / UM
                        ),
                    ));
                }
            }
            let mut rng = microbe::stream(params.seed, Purpose::Cell, k as u64);
            let direction = match ic.swim_direction_deg {
                Some(d) => d.to_radians(),
                None => rng.gen::<f64>() * std::f64::consts::TAU,
            };
            let mut ring = make_ring(&params, c, ic.aspect, ic.angle_deg.to_radians());
            let mut biomass = params.growth.map_or(0.0, |g| g.birth_biomass);
            let threshold = params
                .growth
                .map_or(0.0, |g| g.threshold(params.seed, k as u64));
            if let (Some(g), true) = (&params.growth, sc.growth.random_initial_age && ic.grows) {
                // B = (threshold/2)·2^U: the age distribution of steady growth
                let u = microbe::stream(params.seed, Purpose::InitialAge, k as u64).gen::<f64>();
                biomass = (0.5 * threshold * 2f64.powf(u)).max(g.birth_biomass);
                let scale = (biomass / ring.area()).sqrt();
                let m = ring.centroid();
                for p in &mut ring.points {
                    *p = [m[0] + scale * (p[0] - m[0]), m[1] + scale * (p[1] - m[1])];
                }
                crate::model::growth::set_target_shape(
                    &mut ring,
                    biomass,
                    params.rest_length_ratio,
                    g,
                );
            }
            let axis = direction - ring.orientation_with(&params.ring_basis);
            cells.push(Cell {
                id: k as u64,
                ring,
                motility: Motility::new(params.swim.enabled, axis, params.tumble.rate0, rng),
                n_links: 0,
                growth: crate::model::growth::Biomass {
                    biomass,
                    threshold,
                    grows: ic.grows,
                    ..Default::default()
                },
            });
        }

        // Overlapping rings cannot be separated by the flow, and rings
        // within the capture distance link at the first link update.
        let mut close = Vec::new();
        for j in 0..cells.len() {
            for i in 0..j {
                let (a, b) = (&cells[i].ring, &cells[j].ring);
                let d = grid.min_image(a.centroid(), b.centroid());
                let reach = |r: &Ring| {
                    let c = r.centroid();
                    r.points
                        .iter()
                        .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
                        .fold(0.0, f64::max)
                };
                let shift = {
                    let (ca, cb) = (a.centroid(), b.centroid());
                    [ca[0] + d[0] - cb[0], ca[1] + d[1] - cb[1]]
                };
                let ic = |k: usize| {
                    let c = sc.initial_cells[k].center_um;
                    format!("[{}, {}]", c[0], c[1])
                };
                if d[0].hypot(d[1]) <= reach(a) + reach(b)
                    && structure::polygons_overlap(&a.points, &b.points, shift)
                {
                    return Err(invalid(
                        format!("initial_cells[{j}].center_um"),
                        ic(j),
                        format!(
                            "the cell's ring overlaps that of initial_cells[{i}] (centre {}, {:.3} µm apart); move one of them",
                            ic(i),
                            d[0].hypot(d[1]) / UM
                        ),
                    ));
                }
                let gap = structure::polygons_gap(&a.points, &b.points, shift);
                if sc.links.cell_cell && gap < params.links.cc_form {
                    close.push((i, j, gap));
                }
            }
        }
        if let Some(&(i, j, gap)) = close.first() {
            tracing::info!(
                "{} of initial cells within links.cell_cell_form_um = {} µm of each other (initial_cells[{i}] and [{j}]: {:.3} µm): they link at the first link update",
                crate::numerics::units::plural(close.len(), "pair"),
                sc.links.cell_cell_form_um,
                gap / UM
            );
        }

        let n = grid.len();
        let u0 = sc.fluid.initial_velocity_um_s;
        let state = State {
            step: 0,
            u: vec![u0[0] * UM; n],
            v: vec![u0[1] * UM; n],
            walls,
            next_cell_id: cells.len() as u64,
            cells,
            insertion_rng: microbe::stream(sc.seed, Purpose::Insertion, 0),
            cells_inserted: 0,
            cells_removed: 0,
            links: Vec::new(),
            links_formed: 0,
            links_broken: 0,
            bio_steps: 0,
            biomass_grown: 0.0,
            substrate_consumed: 0.0,
            biomass_lost: 0.0,
            biomass_inserted: 0.0,
            divisions: 0,
            division_rng: params
                .growth
                .map(|_| microbe::stream(sc.seed, Purpose::Division, 0)),
            source: Vec::new(),
            c: if sc.substrate.enabled {
                region
                    .iter()
                    .map(|&r| if r { sc.substrate.initial } else { 0.0 })
                    .collect()
            } else {
                Vec::new()
            },
        };
        Ok(Model::new(params, state, region))
    }
}
