//! The bench's effective-clock reading (`bench::effective_clock_ghz`):
//! a real chain of dependent multiplies, timed, not folded away.
use biofilm_ib::studies::bench::effective_clock_ghz;

fn median_of_five(n: u64) -> f64 {
    let mut g: Vec<f64> = (0..5).map(|_| effective_clock_ghz(n)).collect();
    g.sort_by(f64::total_cmp);
    g[2]
}

#[test]
fn the_clock_reading_is_a_plausible_frequency_and_scales_with_the_chain() {
    // No core runs a 3-cycle multiply chain beyond 8 GHz, and a loaded
    // shared core still gives more than 0.2 GHz of its time; a chain the
    // compiler had folded or cut short would read far above 8.
    let (short, long) = (median_of_five(2_000_000), median_of_five(8_000_000));
    for g in [short, long] {
        assert!(g.is_finite() && g > 0.2 && g < 8.0, "clock reading {g} GHz");
    }
    // A chain four times longer takes about four times as long: the same
    // reading within a factor of two (load changes between the readings on
    // this shared machine are smaller than that in the median of five; a
    // reading that did not grow with the chain would differ fourfold).
    let r = long / short;
    assert!(r > 0.5 && r < 2.0, "{short} GHz against {long} GHz");
}
