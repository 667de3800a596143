//! Run-and-tumble and chemotaxis statistics with fixed seeds; tolerances are
//! four standard errors of the sample (false-alarm rate ~6e-5 per check).
use biofilm_ib::model::microbe::{stream, Motility, Purpose, TumbleParams};
use biofilm_ib::studies::validation::{chemotactic_drift, mean_run_time, mean_tumble_angle};

#[test]
fn mean_run_time_is_one_over_lambda() {
    for (rate, n) in [(4.0, 20_000), (0.5, 5_000)] {
        let m = mean_run_time(rate, n, 1e-4, 9);
        let se = (1.0 / rate) / (n as f64).sqrt(); // exponential: sd = mean
                                                   // Δt discretisation delays each tumble by < Δt: bias ≤ 1e-4 s
        assert!(
            (m - 1.0 / rate).abs() <= 4.0 * se + 1e-4,
            "rate {rate}: mean run {m} s"
        );
    }
}

#[test]
fn mean_tumble_angle_is_67_5_degrees() {
    let (m, se) = mean_tumble_angle(400_000, 0);
    assert!(
        (se - 32.06 / 400_000f64.sqrt()).abs() < 0.01,
        "sd of the density is 32.06°"
    );
    assert!((m - 67.5).abs() <= 4.0 * se, "mean {m}° ± {se}");
}

#[test]
fn tumble_signs_are_balanced() {
    let mut rng = stream(4, Purpose::Cell, 2);
    let n = 100_000;
    let pos = (0..n)
        .filter(|_| biofilm_ib::model::microbe::tumble_angle(&mut rng) > 0.0)
        .count() as f64;
    let se = (0.25 / n as f64).sqrt();
    assert!((pos / n as f64 - 0.5).abs() <= 4.0 * se);
}

#[test]
fn chemotactic_cells_drift_up_the_gradient_and_controls_do_not() {
    let (up, se) = chemotactic_drift(400, 70.0, 4.0, 0.1, 0.01, 5.0, 1e-3, 21);
    assert!(up > 4.0 * se, "drift {up} µm, s.e. {se}");
    let (flat, se0) = chemotactic_drift(400, 70.0, 4.0, 4.0, 0.01, 5.0, 1e-3, 21);
    assert!(
        flat.abs() <= 4.0 * se0,
        "control drift {flat} µm, s.e. {se0}"
    );
    // Down the gradient (Λ₁ > Λ₀ means cells that see an increase tumble more)
    let (down, se1) = chemotactic_drift(400, 70.0, 0.1, 4.0, 0.01, 5.0, 1e-3, 22);
    assert!(down < -4.0 * se1, "reverse drift {down} µm, s.e. {se1}");
}

#[test]
fn sensing_sets_the_rate_from_the_change() {
    let tp = TumbleParams {
        rate0: 4.0,
        rate1: 0.1,
        chemotaxis: true,
        response: Default::default(),
    };
    let mut m = Motility::new(true, 0.0, 4.0, stream(1, Purpose::Cell, 0));
    m.sense(1.0, &tp);
    assert_eq!(m.rate, 4.0, "first sensing has nothing to compare with");
    m.sense(1.5, &tp);
    assert_eq!(m.rate, 0.1, "increase → Λ₁");
    m.sense(1.5, &tp);
    assert_eq!(m.rate, 4.0, "no increase → Λ₀");
    m.sense(1.2, &tp);
    assert_eq!(m.rate, 4.0, "decrease → Λ₀");
    let off = TumbleParams {
        chemotaxis: false,
        ..tp
    };
    m.sense(9.0, &off);
    assert_eq!(m.rate, 4.0, "without chemotaxis always Λ₀");
    // the paper's §3 as printed: an increase sets Λ₀, anything else Λ₁
    let printed = TumbleParams {
        response: biofilm_ib::model::microbe::Response::IncreaseSetsRate0,
        ..tp
    };
    let mut m = Motility::new(true, 0.0, 4.0, stream(1, Purpose::Cell, 0));
    m.sense(1.0, &printed);
    assert_eq!(m.rate, 0.1, "printed: nothing to compare with → Λ₁");
    m.sense(1.5, &printed);
    assert_eq!(m.rate, 4.0, "printed: increase → Λ₀");
    m.sense(1.5, &printed);
    assert_eq!(m.rate, 0.1, "printed: no increase → Λ₁");
}
