//! Regression slice of the strong-links experiment (Fig. 2): the preset with
//! seed 1 for its first 0.05 s (40,000 steps: four insertions, a removal,
//! 34 links formed), checked against the values recorded from the build that
//! produced docs/REPRODUCTION.md. Any change that alters the physics — a
//! parameter, a force, the kernel, the fluid scheme, the random streams —
//! moves these numbers and fails the test; then rerun `biofilm-ib
//! reproduce`, and update the values here in the same change.
//!
//! Tolerances: counts exactly; continuous values to 1e-6 relative. The run
//! is deterministic bit for bit on one machine; 1e-6 leaves room for
//! rounding differences between CPUs (e.g. FFT code paths without AVX), which
//! stay many orders of magnitude smaller over this slice of a dissipative
//! flow, while any change of the model itself moves them far more.

use biofilm_ib::run::Simulation;
use biofilm_ib::scenario::Scenario;

#[test]
fn fig2_first_50_ms_match_the_recorded_run() {
    let sc = Scenario::load(
        "fig2-motile-strong",
        &["seed=1".into(), "time.end_s=0.05".into()],
    )
    .expect("preset");
    let mut sim = Simulation::new(sc.clone(), None).expect("model");
    let s = sim
        .run_until(sc.end_step(), &mut |_| {})
        .expect("stable run");
    let d = &s.last;
    let cells = &sim.model.state.cells;
    let n = cells.len() as f64;
    let (mx, my) = cells.iter().fold((0.0, 0.0), |(x, y), c| {
        let p = c.ring.centroid();
        (x + p[0] / n * 1e4, y + p[1] / n * 1e4)
    });
    let got_counts = [
        d.n_cells as u64,
        d.n_motile as u64,
        d.n_wall_linked as u64,
        d.n_cc_links as u64,
        d.n_cw_links as u64,
        d.links_formed,
        d.links_broken,
        d.cells_inserted,
        d.cells_removed,
    ];
    let got_values = [d.flow_rate_um2_s, d.max_speed_um_s, mx, my];
    println!("counts {got_counts:?} values {got_values:?}");
    // n_cells, n_motile, n_wall_linked, n_cc_links, n_cw_links,
    // links_formed, links_broken, cells_inserted, cells_removed
    let want_counts: [u64; 9] = [10, 3, 7, 13, 21, 34, 0, 4, 1];
    assert_eq!(got_counts, want_counts, "counts at t = 0.05 s");
    // flux (µm²/s), max speed (µm/s), mean centroid x, y (µm)
    let want_values: [f64; 4] = [
        10382.350563361968,
        1025.4647676371385,
        27.665953672138542,
        19.904734274842944,
    ];
    for (k, (g, w)) in got_values.iter().zip(&want_values).enumerate() {
        assert!(
            ((g - w) / w).abs() < 1e-6,
            "value {k}: got {g}, recorded {w} (flux, max speed, mean x, mean y)"
        );
    }
}
