//! Growth scenarios that cannot run are refused before anything is
//! written, naming the key, the value and why (issue 20); `end_h` sets the
//! run's length in biological time.
use biofilm_ib::scenario::{Scenario, ScenarioError};

fn refusal(sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    match Scenario::load("growth-single-cell", &sets) {
        Err(e @ ScenarioError::Invalid { .. }) => e.to_string(),
        other => panic!("{sets:?} was not refused: {other:?}"),
    }
}

#[test]
fn growth_that_cannot_run_is_refused_with_the_key_and_the_reason() {
    // no concentration at all
    let m = Scenario::load("growth-channel", &["substrate.enabled=false".into()])
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("growth.fixed_concentration") && m.contains("substrate.enabled"),
        "{m}"
    );
    // a biological step in which a cell could pass its threshold
    let m = refusal(&["growth.clock.step_min=60"]);
    assert!(
        m.contains("growth.clock.step_min") && m.contains("60") && m.contains("shorter step"),
        "{m}"
    );
    // a relaxation shorter than 10 steps
    let m = refusal(&["growth.clock.relax_s=1e-5"]);
    assert!(
        m.contains("growth.clock.relax_s") && m.contains("10 time steps"),
        "{m}"
    );
    // too few source updates per relaxation
    let m = refusal(&["growth.clock.source_interval_s=0.005"]);
    assert!(
        m.contains("growth.clock.source_interval_s") && m.contains("10 times"),
        "{m}"
    );
    // … a whole number of steps dividing the relaxation
    let m = refusal(&["growth.clock.source_interval_s=3.75e-4"]);
    assert!(m.contains("dividing the relaxation"), "{m}");
    // a relaxation that is not whole steps
    let m = refusal(&["growth.clock.relax_s=0.0100005"]);
    assert!(m.contains("whole number of time steps"), "{m}");
    // an end that is not a time
    let m = refusal(&["growth.clock.end_h=-1"]);
    assert!(m.contains("growth.clock.end_h"), "{m}");
    // detachment without cell–wall links would empty the box
    let m = refusal(&["links.cell_wall=false"]);
    assert!(
        m.contains("growth.detach") && m.contains("links.cell_wall"),
        "{m}"
    );
    // a threshold that could lie below the birth size
    let m = refusal(&[
        "growth.division_area_ratio=1.5",
        "growth.division_spread=0.4",
    ]);
    assert!(
        m.contains("growth.division_spread") && m.contains("below its birth size"),
        "{m}"
    );
    let m = refusal(&["growth.division_area_ratio=1.0"]);
    assert!(m.contains("growth.division_area_ratio"), "{m}");
    // an unknown key in the section, with the usual message
    let e = Scenario::load("growth-single-cell", &["growth.mu_max=1.0".into()]).unwrap_err();
    assert!(e.to_string().contains("mu_max"), "{e}");
}

#[test]
fn end_h_sets_the_length_in_biological_time() {
    // 1 h of 3-minute steps: 20 relaxations of 0.01 s
    let sc = Scenario::load("growth-single-cell", &["growth.clock.end_h=1.0".into()]).unwrap();
    assert!((sc.time.end_s - 0.2).abs() < 1e-12, "{}", sc.time.end_s);
    assert_eq!(sc.growth.clock.end_h, None, "resolved into time.end_s");
    // rounded up to whole biological steps
    let sc = Scenario::load("growth-single-cell", &["growth.clock.end_h=0.51".into()]).unwrap();
    assert!((sc.time.end_s - 0.11).abs() < 1e-12, "{}", sc.time.end_s);
    // the written scenario reads back the same
    let again = Scenario::from_toml(&sc.to_toml(), "written", &[]).unwrap();
    assert_eq!(again, sc);
}
