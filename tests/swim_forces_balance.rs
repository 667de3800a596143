//! The two flagellar point forces (Eqs. 5–7 as corrected in SPEC §4): equal
//! and opposite, behind the cell at the paper's offsets, transverse to the
//! axis, pointing toward it, flipping every half period.
use biofilm_ib::microbe::{swim_forces, SwimParams};

fn params() -> SwimParams {
    SwimParams {
        enabled: true,
        force: 2.4e-3,
        wavelength: 2e-4,
        amplitude: 1e-4,
        period: 0.01,
        radius: 0.5e-4,
    }
}

#[test]
fn swimming_forces_sum_to_zero_exactly() {
    let p = params();
    for k in 0..500 {
        let theta = k as f64 * 0.37;
        let t = k as f64 * 1.3e-4;
        let f = swim_forces(&p, [1e-3 * k as f64, 2e-3], theta, t, 0.3);
        assert_eq!(f[0].1[0] + f[1].1[0], 0.0);
        assert_eq!(f[0].1[1] + f[1].1[1], 0.0);
    }
}

#[test]
fn forces_sit_behind_the_cell_and_point_toward_the_axis() {
    let p = params();
    let c = [4e-3, 2e-3];
    let theta = 0.6f64;
    let (e, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
    for (t, sigma) in [(0.001, 1.0), (0.006, -1.0), (0.011, 1.0)] {
        let f = swim_forces(&p, c, theta, t, 0.0);
        let local = |x: [f64; 2]| {
            let d = [x[0] - c[0], x[1] - c[1]];
            (d[0] * e[0] + d[1] * e[1], d[0] * n[0] + d[1] * n[1])
        };
        let (a1, b1) = local(f[0].0);
        let (a2, b2) = local(f[1].0);
        assert!((a1 - (-p.radius - 3.0 * p.wavelength / 8.0)).abs() < 1e-15);
        assert!((a2 - (-p.radius - 7.0 * p.wavelength / 8.0)).abs() < 1e-15);
        assert!(
            (b1 - sigma * p.amplitude).abs() < 1e-15 && (b2 + sigma * p.amplitude).abs() < 1e-15
        );
        for (x, g) in f {
            let (_, y) = local(x);
            let along = g[0] * e[0] + g[1] * e[1];
            let across = g[0] * n[0] + g[1] * n[1];
            assert!(along.abs() < 1e-18, "transverse to the axis");
            assert!(
                (across + y.signum() * p.force).abs() < 1e-15,
                "toward the axis: f = −sign(y) F_s n"
            );
        }
    }
}

#[test]
fn the_phase_offset_shifts_the_flip() {
    let p = params();
    let a = swim_forces(&p, [0.0, 0.0], 0.0, 0.001, 0.0);
    let b = swim_forces(&p, [0.0, 0.0], 0.0, 0.001, 0.5);
    assert_eq!(
        a[0].1[1], -b[0].1[1],
        "half a period of phase flips the forces"
    );
}
