//! Swimming switched off per scenario, and the linked/unlinked hook for
//! adhesion (SPEC §4: a linked cell is nonmotile; re-motility is a setting).
use biofilm_ib::model::Model;
use biofilm_ib::scenario::Scenario;

#[test]
fn nonmotile_cells_do_not_swim() {
    let sc = Scenario::load(
        "lone-swimmer",
        &["motility.swimming=false".into(), "time.end_s=2.5e-4".into()],
    )
    .unwrap();
    let mut m = Model::from_scenario(&sc).unwrap();
    assert!(m.state.cells.iter().all(|c| !c.motility.motile));
    let c0 = m.state.cells[0].ring.centroid();
    for _ in 0..sc.end_step() {
        m.step().unwrap();
    }
    let c1 = m.state.cells[0].ring.centroid();
    assert!(
        (c1[0] - c0[0]).hypot(c1[1] - c0[1]) < 1e-12,
        "a nonmotile cell in still fluid stays put"
    );
}

#[test]
fn linking_stops_swimming_and_remotility_is_a_setting() {
    for remotile in [false, true] {
        let sc = Scenario::load(
            "lone-swimmer",
            &[format!("motility.remotile_after_unlink={remotile}")],
        )
        .unwrap();
        let mut m = Model::from_scenario(&sc).unwrap();
        let cell = &mut m.state.cells[0];
        assert!(cell.motility.motile);
        cell.set_links(2, m.params.remotile_after_unlink, m.params.swim.enabled);
        assert!(!cell.motility.motile, "a linked cell is nonmotile");
        cell.set_links(1, m.params.remotile_after_unlink, m.params.swim.enabled);
        assert!(!cell.motility.motile);
        cell.set_links(0, m.params.remotile_after_unlink, m.params.swim.enabled);
        assert_eq!(cell.motility.motile, remotile, "after the last link breaks");
    }
}

#[test]
fn a_linked_cell_exerts_no_swimming_force() {
    let sc = Scenario::load("lone-swimmer", &["time.end_s=1.25e-4".into()]).unwrap();
    let mut m = Model::from_scenario(&sc).unwrap();
    m.state.cells[0].set_links(1, false, true);
    for _ in 0..sc.end_step() {
        m.step().unwrap();
    }
    assert!(
        m.max_fluid_speed().0 < 1e-9,
        "no flow without swimming forces"
    );
}

#[test]
fn a_swimmer_in_a_prescribed_gradient_senses_its_own_motion() {
    // The lone swimmer swims along +x at ~70 µm/s; with c increasing along +x
    // it sees an increase at every sensing time (rate Λ₁), with c decreasing
    // along +x it never does (rate Λ₀). Coupled model, 64×32, sensing every 1 ms.
    for (g, want) in [(1.0, 0.1), (-1.0, 4.0)] {
        let sets = vec![
            "domain.nx=64".to_string(),
            "domain.ny=32".into(),
            "motility.chemotaxis=\"prescribed\"".into(),
            format!("motility.prescribed_gradient_per_um=[{g}, 0.0]"),
            "motility.tumble_rate_per_s=4.0".into(),
            "motility.tumble_rate_increase_per_s=0.1".into(),
            "motility.sensing_interval_s=1e-3".into(),
        ];
        let sc = Scenario::load("lone-swimmer", &sets).unwrap();
        let mut m = Model::from_scenario(&sc).unwrap();
        for _ in 0..(2 * 800 + 1) {
            m.step().unwrap();
        }
        assert_eq!(m.state.cells[0].motility.rate, want, "gradient {g}");
    }
}
