//! Plane Poiseuille flow between tethered IB walls (SPEC §10): a parabolic
//! profile, u_max within 5 % of GH²/(8μ) at 128×64, and errors falling from
//! 64×32 to 128×64 to 256×128. The IB walls are smeared over ~2h, which
//! narrows the effective channel by O(h): first-order convergence.
use biofilm_ib::studies::validation::{poiseuille, preset_body_force};

#[test]
fn poiseuille_profile_converges_to_the_analytic_parabola() {
    let runs: Vec<_> = [(64, 32), (128, 64), (256, 128)]
        .iter()
        .map(|&(nx, ny)| poiseuille(nx, ny, 2000.0, 1.5e-3))
        .collect();
    let err = |p: &biofilm_ib::studies::validation::Poiseuille| {
        (p.u_max_um_s - p.expected_um_s).abs() / p.expected_um_s
    };
    for p in &runs {
        eprintln!("{p:?}");
        assert!(p.unsteadiness < 1e-6, "not steady: {p:?}");
        assert!(
            p.wall_displacement_um < 0.01,
            "walls move {} µm",
            p.wall_displacement_um
        );
    }
    assert!(
        err(&runs[1]) <= 0.05,
        "128×64: u_max {} vs {}",
        runs[1].u_max_um_s,
        runs[1].expected_um_s
    );
    for w in runs.windows(2) {
        assert!(err(&w[1]) < err(&w[0]), "u_max error does not fall");
        assert!(
            w[1].profile_error < w[0].profile_error,
            "profile error does not fall"
        );
    }
    // Parabolic: the x-averaged profile is within 4 % (L2) of the parabola at 256×128.
    assert!(
        runs[2].profile_error < 0.04,
        "profile error {}",
        runs[2].profile_error
    );
}

#[test]
fn channel_flow_preset_is_calibrated_to_1000_um_s() {
    let p = poiseuille(128, 64, preset_body_force(), 1.5e-3);
    assert!(
        (p.u_max_um_s - 1000.0).abs() < 10.0,
        "u_max {}",
        p.u_max_um_s
    );
}
