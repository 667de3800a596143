//! A cell's uptake under the fixed-width delta (issue 16): the substrate
//! one cell removes in a step does not change when the grid is refined,
//! where under the grid kernel δ_h its peak rate grows as 1/h² and the
//! implicit uptake `c/(1 + RΔt)` removes a different amount on each grid.
use biofilm_ib::model::Model;
use biofilm_ib::scenario::Spreading;
use biofilm_ib::studies::validation::{cell_at, channel_scenario};

/// Substrate (cm²) removed by one cell at rest in a saturated channel over
/// 10 steps (no flow, no swimming), and the smallest c afterwards.
fn removed(nx: usize, ny: usize, spreading: Spreading) -> (f64, f64) {
    let mut sc = channel_scenario(nx, ny, 0.0, 1e-4);
    sc.fluid.delta_spreading = spreading;
    sc.substrate.enabled = true;
    sc.initial_cells.push(cell_at(40.3, 20.2));
    let mut m = Model::from_scenario(&sc).unwrap();
    let before = m.substrate_total();
    for _ in 0..10 {
        m.step().unwrap();
    }
    (before - m.substrate_total(), m.substrate_stats().1)
}

#[test]
fn uptake_per_step_is_the_same_on_every_grid_fine_enough_for_the_width() {
    let (a, min_a) = removed(128, 64, Spreading::FixedWidth);
    let (b, min_b) = removed(256, 128, Spreading::FixedWidth);
    let (c, _) = removed(512, 256, Spreading::FixedWidth);
    eprintln!("fixed width: {a:e} at 128×64, {b:e} at 256×128, {c:e} at 512×256");
    assert!(a > 0.0 && min_a >= 0.0 && min_b >= 0.0);
    // The same bump sampled on each grid. The uptake saturates (RΔt ≈ 0.8
    // at the centre), so the removal is a quadrature of a nonlinear
    // function of the bump: 4 nodes across it at 128×64 leave an error of a
    // few per cent (4.5 % measured against 256×128), which falls with h
    // (8 and 16 nodes across: 0.1 % measured between 256×128 and
    // 512×256). The grid kernel removes a third as much at 256×128.
    assert!((b / a - 1.0).abs() < 0.06, "128→256 ratio {}", b / a);
    assert!((c / b - 1.0).abs() < 0.01, "256→512 ratio {}", c / b);
    assert!((c / b - 1.0).abs() < (b / a - 1.0).abs());
    let (ka, _) = removed(128, 64, Spreading::GridKernel);
    let (kb, _) = removed(256, 128, Spreading::GridKernel);
    eprintln!("grid kernel: {ka:e} at 128×64, {kb:e} at 256×128");
    // at 128×64 the two are one run (4h = the width)
    assert_eq!(a.to_bits(), ka.to_bits());
    assert!(
        (kb / ka - 1.0).abs() > 2.0 * (b / a - 1.0).abs(),
        "grid kernel ratio {} against fixed width {}",
        kb / ka,
        b / a
    );
}
