//! The substrate (SPEC §6, §10): diffusion between saturated walls against
//! the analytic solution, conservation with insulated walls, transport of a
//! blob at the flow speed, and bounds under uptake.
use biofilm_ib::model::structure::blocked_edges;
use biofilm_ib::model::substrate::{SubstrateParams, SubstrateSolver, WallSubstrate};
use biofilm_ib::model::Model;
use biofilm_ib::numerics::delta::KernelWeights;
use biofilm_ib::numerics::grid::Grid;
use biofilm_ib::scenario::Scenario;
use biofilm_ib::studies::validation::{
    channel_substrate, substrate_conservation, substrate_diffusion_error,
};

#[test]
fn diffusion_between_saturated_walls_follows_the_analytic_solution() {
    // FTCS: O(h²) + O(Δt); the error falls with refinement
    let (e1, e2) = (substrate_diffusion_error(32), substrate_diffusion_error(64));
    assert!(e2 < e1 && e2 < 5e-3, "errors {e1:.3e} → {e2:.3e}");
}

#[test]
fn saturated_walls_fill_the_channel_to_the_uniform_steady_state() {
    let (g, _, mut s) = channel_substrate(16, 64, [WallSubstrate::Saturated; 2], 1e-5);
    let mut c = vec![0.0; g.len()];
    let zero = vec![0.0; g.len()];
    for _ in 0..60_000 {
        s.step(
            &mut c,
            &zero,
            &zero,
            biofilm_ib::model::substrate::Footprints::Kernel(&[]),
            2e-5,
        );
    }
    let (mean, min) = s.mean_min(&c);
    assert!(
        (mean - 1.0).abs() < 1e-6 && (min - 1.0).abs() < 1e-6,
        "steady: mean {mean}, min {min}"
    );
}

#[test]
fn insulated_walls_conserve_total_substrate_in_channel_flow() {
    let dm = substrate_conservation();
    assert!(dm.abs() < 1e-12, "relative change {dm:e}");
}

#[test]
fn a_blob_is_carried_at_the_flow_speed() {
    // No walls: the region is the whole periodic box. Uniform U = (500, 250) µm/s.
    let g = Grid::new(64, 64, 40e-4, 40e-4);
    let region = vec![true; g.len()];
    let edges = blocked_edges(&g, &[]);
    let p = SubstrateParams {
        diffusivity: 1e-6,
        uptake: 0.0,
        wall_value: 1.0,
    };
    let mut s = SubstrateSolver::new(g, p, &region, &edges, &[]);
    let (u, v) = (vec![0.05; g.len()], vec![0.025; g.len()]);
    let blob = |k: usize| {
        let [x, y] = g.node(k % g.nx, k / g.nx);
        (-((x - 12e-4).powi(2) + (y - 15e-4).powi(2)) / (2e-4f64).powi(2)).exp()
    };
    let mut c: Vec<f64> = (0..g.len()).map(blob).collect();
    let moment = |c: &[f64]| {
        let (mut m, mut mx, mut my) = (0.0, 0.0, 0.0);
        for (k, &ck) in c.iter().enumerate() {
            let [x, y] = g.node(k % g.nx, k / g.nx);
            m += ck;
            mx += ck * x;
            my += ck * y;
        }
        [mx / m, my / m]
    };
    let c0 = moment(&c);
    let (dt, n) = (1e-4, 200); // t = 0.02 s: 10 µm along x, 5 along y, well inside the box
    for _ in 0..n {
        s.step(
            &mut c,
            &u,
            &v,
            biofilm_ib::model::substrate::Footprints::Kernel(&[]),
            dt,
        );
    }
    let c1 = moment(&c);
    let t = dt * n as f64;
    // Upwind transport moves the first moment exactly at U (its error is only diffusion).
    assert!(
        (c1[0] - c0[0] - 0.05 * t).abs() < 1e-3 * 0.05 * t,
        "x moved {:e} vs {:e}",
        c1[0] - c0[0],
        0.05 * t
    );
    assert!(
        (c1[1] - c0[1] - 0.025 * t).abs() < 1e-3 * 0.025 * t,
        "y moved {:e} vs {:e}",
        c1[1] - c0[1],
        0.025 * t
    );
    assert!(c.iter().all(|&x| (0.0..=1.0).contains(&x)), "bounds kept");
}

#[test]
fn uptake_keeps_substrate_within_bounds() {
    // Swimming cells with a 100× stronger uptake than the paper's, saturated walls.
    let sets = vec![
        "domain.nx=64".to_string(),
        "domain.ny=32".into(),
        "substrate.enabled=true".into(),
        "substrate.uptake_cm2_s=1.0".into(),
        "walls=[{vertices_um=[[0.0, 10.0], [80.0, 10.0]], substrate=\"saturated\"}, {vertices_um=[[0.0, 30.0], [80.0, 30.0]], substrate=\"saturated\"}]".into(),
        "initial_cells=[{center_um=[20.0, 20.0]}, {center_um=[40.0, 12.5]}, {center_um=[60.0, 27.0]}]".into(),
    ];
    let sc = Scenario::load("channel-flow", &sets).unwrap();
    let mut m = Model::from_scenario(&sc).unwrap();
    for _ in 0..2000 {
        m.step().unwrap();
    }
    let (mean, min) = m.substrate_stats();
    let max = m
        .region
        .iter()
        .zip(&m.state.c)
        .filter(|(r, _)| **r)
        .map(|(_, c)| *c)
        .fold(0.0, f64::max);
    assert!(min >= 0.0, "min {min}");
    assert!(max <= 1.0, "max {max}");
    assert!(mean < 1.0, "cells consumed substrate: mean {mean}");
    // Uptake is implicit: at a centroid R Δt ≈ a Δt /h² ≫ 1 here, still no undershoot.
    let g = m.params.grid;
    let w = KernelWeights::compute(m.params.kernel, &g, m.state.cells[0].ring.centroid());
    assert!(1.0 * 1.25e-6 * w.wx[1] * w.wy[1] / g.cell_area() > 0.1);
}

#[test]
fn insulated_expansion_conserves_substrate_in_the_coupled_model() {
    // The §4.4 geometry, substrate on, no cells: the flow is tangential
    // nowhere exactly, so conservation holds only up to the IB walls' leak.
    let sets = vec![
        "domain.nx=64".to_string(),
        "domain.ny=32".into(),
        "substrate.enabled=true".into(),
        "walls=[{vertices_um=[[0.0, 10.0], [25.0, 10.0], [25.0, 2.5], [55.0, 2.5], [55.0, 10.0], [80.0, 10.0]]}, {vertices_um=[[0.0, 30.0], [25.0, 30.0], [25.0, 37.5], [55.0, 37.5], [55.0, 30.0], [80.0, 30.0]]}]".into(),
    ];
    let sc = Scenario::load("channel-flow", &sets).unwrap();
    let mut m = Model::from_scenario(&sc).unwrap();
    let n_region = m.region.iter().filter(|&&r| r).count();
    // region: 15 rows of the channel plus the expansion's extra 12 rows over 24 columns (h = 1.25 µm)
    assert_eq!(n_region, 64 * 15 + 23 * 12, "expansion region");
    let m0 = m.substrate_total();
    for _ in 0..400 {
        m.step().unwrap();
    }
    let (mean, min) = m.substrate_stats();
    // uniform c = 1 stays uniform (the advective form preserves constants exactly)
    assert!(
        (mean - 1.0).abs() < 1e-12 && (min - 1.0).abs() < 1e-12,
        "mean {mean} min {min}"
    );
    assert!(((m.substrate_total() - m0) / m0).abs() < 1e-12);
}

#[test]
fn a_step_beyond_the_explicit_limit_is_split_into_substeps() {
    // D Δt/h² = 1e-5·1e-3/(6.25e-5)² ≈ 2.6: one explicit step would blow up.
    let (g, region, mut s) = channel_substrate(128, 64, [WallSubstrate::Saturated; 2], 1e-5);
    let zero = vec![0.0; g.len()];
    assert!(s.substeps_for(1e-3, &zero, &zero) >= 10);
    assert_eq!(
        s.substeps_for(1.25e-6, &zero, &zero),
        1,
        "the paper's step needs none"
    );
    let mut c = vec![0.0; g.len()];
    for _ in 0..20 {
        s.step(
            &mut c,
            &zero,
            &zero,
            biofilm_ib::model::substrate::Footprints::Kernel(&[]),
            1e-3,
        );
    }
    assert!(s.substeps >= 10);
    let inside: Vec<f64> = region
        .iter()
        .zip(&c)
        .filter(|(r, _)| **r)
        .map(|(_, v)| *v)
        .collect();
    assert!(
        inside.iter().all(|v| (0.0..=1.0).contains(v)),
        "stable and bounded"
    );
}

#[test]
fn substeps_advance_the_whole_step() {
    // one step of Δt split into n sub-steps = n steps of Δt/n (no uptake): bit for bit
    let (g, region, mut a) = channel_substrate(
        128,
        64,
        [WallSubstrate::Saturated, WallSubstrate::Insulated],
        1e-5,
    );
    let (_, _, mut b) = channel_substrate(
        128,
        64,
        [WallSubstrate::Saturated, WallSubstrate::Insulated],
        1e-5,
    );
    let zero = vec![0.0; g.len()];
    let mut ca = vec![0.0; g.len()];
    let mut cb = vec![0.0; g.len()];
    let dt = 1e-3;
    let n = a.substeps_for(dt, &zero, &zero);
    assert!(n >= 10);
    a.step(
        &mut ca,
        &zero,
        &zero,
        biofilm_ib::model::substrate::Footprints::Kernel(&[]),
        dt,
    );
    for _ in 0..n {
        b.step(
            &mut cb,
            &zero,
            &zero,
            biofilm_ib::model::substrate::Footprints::Kernel(&[]),
            dt / n as f64,
        );
    }
    assert_eq!(b.substeps, 1);
    assert_eq!(ca, cb);
    let filled: f64 = region
        .iter()
        .zip(&ca)
        .filter(|(r, _)| **r)
        .map(|(_, c)| c)
        .sum();
    assert!(filled > 0.0, "substrate entered from the saturated wall");
}

#[test]
fn uptake_is_implicit_with_the_kernel_rate() {
    // no transport: c¹ = c⁰ / (1 + a δ_h(x − X̄) Δt) at every node
    let (g, region, _) = channel_substrate(64, 32, [WallSubstrate::Insulated; 2], 0.0);
    let edges = blocked_edges(&g, &[]);
    let a = 0.01;
    let p = SubstrateParams {
        diffusivity: 0.0,
        uptake: a,
        wall_value: 1.0,
    };
    let mut s = SubstrateSolver::new(g, p, &region, &edges, &[WallSubstrate::Insulated; 2]);
    let centre = [31.3e-4, 19.6e-4];
    let w = KernelWeights::compute(biofilm_ib::numerics::delta::DeltaKernel::Cosine, &g, centre);
    let mut c = vec![1.0; g.len()];
    let zero = vec![0.0; g.len()];
    let dt = 1.25e-6;
    s.step(
        &mut c,
        &zero,
        &zero,
        biofilm_ib::model::substrate::Footprints::Kernel(&[w]),
        dt,
    );
    let mut touched = 0;
    for b in 0..4 {
        for q in 0..4 {
            let k = w.jy[b] as usize * g.nx + w.ix[q] as usize;
            let r = a * w.wx[q] * w.wy[b] / g.cell_area();
            if r > 0.0 {
                assert!((c[k] - 1.0 / (1.0 + r * dt)).abs() < 1e-15, "node {k}");
                touched += 1;
            }
        }
    }
    assert!(touched >= 9);
    let untouched = c.iter().filter(|&&x| x == 1.0).count();
    assert_eq!(untouched, g.len() - touched, "uptake only under the kernel");
}
