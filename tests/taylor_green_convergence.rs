//! Taylor–Green vortex decay, fluid only (SPEC §10): the centred-difference
//! projection scheme is second order in h when Δt ∝ h² (its first-order time
//! error then also falls as h²), so the error ratio per halving approaches 4.
use biofilm_ib::studies::validation::taylor_green_error;

#[test]
fn taylor_green_error_falls_at_second_order() {
    let errs: Vec<f64> = [16, 32, 64]
        .iter()
        .map(|&n| taylor_green_error(n))
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        // 3.5 leaves room for the O(h⁴) remainder on the coarsest grid (ratio 4 in the limit).
        assert!(
            ratio >= 3.5,
            "error ratio {ratio:.3} < 3.5 (errors {errs:?})"
        );
    }
    // Absolute level: on 64² the max-norm error is well below 1e-3 of the amplitude.
    assert!(errs[2] < 1e-3, "64² error {:.3e}", errs[2]);
}
