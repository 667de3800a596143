//! Rings in the coupled solver: at rest they stay at rest, in a uniform flow
//! they are carried with it, and a stretched ellipse relaxes to a circle
//! losing little area, less on finer grids (SPEC §10).
use biofilm_ib::studies::validation::{ellipse_relaxation, ring_at_rest, ring_in_uniform_flow};

#[test]
fn a_ring_at_rest_stays_at_rest() {
    let r = ring_at_rest(64, 32);
    // Forces vanish at the reference shape up to round-off of the rest lengths.
    assert!(
        r.max_displacement <= 1e-9 * r.radius,
        "moved {:.3e} cm",
        r.max_displacement
    );
    assert!(r.max_speed < 1e-9, "fluid speed {:.3e} cm/s", r.max_speed);
}

#[test]
fn a_ring_in_uniform_flow_is_carried_with_it() {
    let c = ring_in_uniform_flow(32);
    // The mean mode is exact and interpolation of a constant is exact: only round-off.
    assert!(
        c.displacement_error <= 1e-9,
        "displacement error {:.3e}",
        c.displacement_error
    );
    assert!(
        c.shape_change <= 1e-9 * c.radius,
        "shape change {:.3e} cm",
        c.shape_change
    );
}

#[test]
fn a_stretched_ellipse_relaxes_to_a_circle_and_leaks_less_when_refined() {
    let runs: Vec<_> = [32, 64, 128]
        .iter()
        .map(|&n| ellipse_relaxation(n))
        .collect();
    for r in &runs {
        eprintln!("{r:?}");
        assert!(r.initial_aspect > 1.45, "starts as the 1.5 ellipse");
        assert!(
            r.final_aspect < 1.02,
            "{}²: aspect {} at the end",
            r.n,
            r.final_aspect
        );
        assert!(
            r.area_change.abs() < 0.01,
            "{}²: area change {}",
            r.n,
            r.area_change
        );
    }
    for w in runs.windows(2) {
        assert!(
            w[1].area_change.abs() < w[0].area_change.abs(),
            "area change does not fall: {:?}",
            runs
        );
    }
}
