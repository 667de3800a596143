//! The bench's effective-clock reading (`bench::effective_clock_ghz`):
//! a real chain of dependent multiplies, timed, not folded away.
use biofilm_ib::studies::bench::effective_clock_ghz;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn the_clock_reading_is_a_plausible_frequency_and_scales_with_the_chain() {
    // No core runs a 3-cycle multiply chain beyond 8 GHz, and a loaded
    // shared core still gives more than 0.2 GHz of its time; a chain the
    // compiler had folded or cut short would read far above 8.
    // Short and long readings alternate, so that a change of load on this
    // shared machine hits both alike; the ratio is taken pair by pair. Both
    // chains (≈ 0.25 and 1 ms) are shorter than a scheduler's time slice: a
    // longer one, on a core shared with other work, is cut by a preemption
    // in most readings and reads half the clock (seen: 3.57 against 1.60).
    let pairs: Vec<(f64, f64)> = (0..7)
        .map(|_| {
            (
                effective_clock_ghz(2_000_000),
                effective_clock_ghz(8_000_000),
            )
        })
        .collect();
    let (short, long) = (
        median(pairs.iter().map(|p| p.0).collect()),
        median(pairs.iter().map(|p| p.1).collect()),
    );
    for g in [short, long] {
        assert!(g.is_finite() && g > 0.2 && g < 8.0, "clock reading {g} GHz");
    }
    // A chain four times longer takes about four times as long: the same
    // reading. A chain whose time did not grow with its length (folded by
    // the compiler) would read four times higher with the longer chain;
    // load only ever lowers a reading, and on this 2-core machine under a
    // full load the longer one has read half the shorter's in pair after
    // pair (3.23 against 1.62 GHz). So: below twice, and above a quarter.
    let r = median(pairs.iter().map(|p| p.1 / p.0).collect());
    assert!(
        r > 0.25 && r < 2.0,
        "{short} GHz against {long} GHz (ratio {r})"
    );
}
