//! Growth of a lone attached cell at a fixed concentration (issue 20): its
//! ring's enclosed area doubles in ln 2/μ, it divides at the threshold into
//! two daughters of half its area, an inert neighbour keeps its area (the
//! sinks do not shrink it), and the net fluid source is zero to round-off.
use biofilm_ib::model::growth::GrowthShape;
use biofilm_ib::studies::growth::single_cell;

#[test]
fn a_lone_cell_doubles_in_ln2_over_mu_and_divides_into_halves() {
    // 0.6 h: the first division (at 30 min of a 30 min doubling, resolved
    // to the 3 min biological step) and one relaxation after it
    let s = single_cell(64, 32, GrowthShape::Isotropic, 0.6);
    eprintln!("{s:?}");
    let err = (s.doubling_h - s.expected_h).abs() / s.expected_h;
    assert!(
        err < 0.02,
        "doubling {} h against {} h",
        s.doubling_h,
        s.expected_h
    );
    // divided at the first biological step whose growth reached 2× birth
    assert!(
        s.threshold_before < 1.0 && s.threshold_after >= 1.0,
        "{s:?}"
    );
    assert!(
        s.daughters_error < 0.02,
        "daughters off by {}",
        s.daughters_error
    );
    assert!(
        s.neighbour_drift < 0.005,
        "neighbour drift {}",
        s.neighbour_drift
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
    eprintln!("{s:?}");
    let err = (s.doubling_h - s.expected_h).abs() / s.expected_h;
    assert!(
        err < 0.02,
        "doubling {} h against {} h",
        s.doubling_h,
        s.expected_h
    );
    assert!(
        s.daughters_error < 0.02,
        "daughters off by {}",
        s.daughters_error
    );
    assert!(
        s.neighbour_drift < 0.005,
        "neighbour drift {}",
        s.neighbour_drift
    );
}
