//! Growth of a lone attached cell at a fixed concentration (issue 20): its
//! ring's enclosed area doubles in ln 2/μ, it divides at the threshold into
//! two daughters of half its area, an inert neighbour keeps its area (the
//! sinks do not shrink it), and the net fluid source is zero to round-off.
use biofilm_ib::model::growth::GrowthShape;
use biofilm_ib::studies::growth::single_cell;

/// The doubling time (a least-squares fit of ln A over the biological
/// steps) within 0.5 % of ln 2/μ, the daughters within 0.5 % of half the
/// parent's biomass, and the inert neighbour's area within 0.1 %. Measured
/// at 64×32 (`validate`): −0.14 % (rod −0.12 %), 0.027 %, 0.008 %; the
/// first, uniform sink drained the neighbour by 0.31 %, which the 0.1 %
/// bound catches.
fn assert_doubles_and_halves(s: &biofilm_ib::studies::growth::SingleCell) {
    eprintln!("{s:?}");
    let err = (s.doubling_h - s.expected_h).abs() / s.expected_h;
    assert!(
        err < 0.005,
        "doubling {} h against {} h",
        s.doubling_h,
        s.expected_h
    );
    assert!(
        s.daughters_error < 0.005,
        "daughters off by {}",
        s.daughters_error
    );
    assert!(
        s.neighbour_drift < 0.001,
        "neighbour drift {}",
        s.neighbour_drift
    );
}

#[test]
fn a_lone_cell_doubles_in_ln2_over_mu_and_divides_into_halves() {
    // 0.6 h: the first division (at 30 min of a 30 min doubling, resolved
    // to the 3 min biological step) and one relaxation after it
    let s = single_cell(64, 32, GrowthShape::Isotropic, 0.6);
    assert_doubles_and_halves(&s);
    // divided at the first biological step whose growth reached 2× birth
    assert!(
        s.threshold_before < 1.0 && s.threshold_after >= 1.0,
        "{s:?}"
    );
    // Σ s over the box against one node's |s|: round-off of a sum of 2048
    assert!(
        s.net_source < 1e-11,
        "net source {:e} of the peak",
        s.net_source
    );
}

#[test]
fn a_rod_shaped_cell_also_doubles_in_ln2_over_mu() {
    let s = single_cell(64, 32, GrowthShape::Rod, 0.6);
    assert_doubles_and_halves(&s);
}

#[test]
fn a_cell_that_nothing_ties_to_a_wall_detaches_with_its_biomass() {
    use biofilm_ib::model::{EventKind, Model};
    use biofilm_ib::scenario::{InitialCell, Scenario};
    let mut sc = Scenario::load("growth-single-cell", &[]).unwrap();
    // 8.5 µm from the wall, 12 µm from the attached cell: beyond CW_F and CC_F
    sc.initial_cells.push(InitialCell {
        center_um: [32.0, 13.5],
        aspect: 1.0,
        angle_deg: 0.0,
        swim_direction_deg: None,
        grows: true,
    });
    let mut m = Model::from_scenario(&sc).unwrap();
    let relax = m.params.growth.unwrap().relax_steps;
    let free = m.state.cells[1].id;
    let mut detached = Vec::new();
    for _ in 0..=relax {
        m.step().unwrap();
        detached.extend(
            m.events
                .iter()
                .filter(|e| e.kind == EventKind::Detached)
                .map(|e| (e.cell, e.value)),
        );
    }
    // the free cell grew for one biological step, then left at the second
    assert_eq!(detached.len(), 1, "{detached:?}");
    assert_eq!(detached[0].0, free);
    assert_eq!(m.state.cells.len(), 1);
    assert_eq!(m.state.cells_removed, 1);
    let lost_um2 = m.state.biomass_lost / 1e-8;
    assert!(
        (lost_um2 - detached[0].1).abs() < 1e-9 * lost_um2,
        "{lost_um2} µm²"
    );
    assert!(lost_um2 > 0.75, "it had grown: {lost_um2} µm²");
    // the attached cell stays, tied by its wall links
    assert!(m.state.links.iter().any(|l| l.is_wall()));
}
