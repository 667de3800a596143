//! Every preset runs its first 0.01 s (or its whole length if shorter) with
//! the invariants of a healthy run: cell counts consistent with insertions,
//! divisions and removals, finite fields, substrate within [0, 1], links on live cells.
use biofilm_ib::run::Simulation;
use biofilm_ib::scenario::{Scenario, PRESETS};

fn check(name: &str) {
    let sc = Scenario::load(name, &[]).unwrap();
    let t = sc.time.end_s.min(0.01);
    let sc = Scenario::load(name, &[format!("time.end_s={t:e}")]).unwrap();
    let n0 = sc.initial_cells.len() as u64;
    let mut sim = Simulation::new(sc, None).unwrap();
    let end = sim.scenario.end_step();
    let s = sim
        .run_until(end, &mut |_| {})
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let st = &sim.model.state;
    assert_eq!(s.status, "completed", "{name}");
    // a division replaces one cell by two
    assert_eq!(
        st.cells.len() as u64,
        n0 + st.cells_inserted + st.divisions - st.cells_removed,
        "{name}: cell bookkeeping"
    );
    assert!(
        st.u.iter().chain(&st.v).all(|x| x.is_finite()),
        "{name}: finite velocity"
    );
    assert!(
        st.c.iter().all(|c| (0.0..=1.0).contains(c)),
        "{name}: substrate in range"
    );
    assert!(
        st.cells.iter().all(|c| c
            .ring
            .points
            .iter()
            .all(|p| p[0].is_finite() && p[1].is_finite())),
        "{name}: finite points"
    );
    for l in &st.links {
        assert!(
            st.cells.iter().any(|c| c.id == l.cell),
            "{name}: link to a live cell"
        );
    }
    assert!(
        st.cells
            .iter()
            .all(|c| !(c.n_links > 0 && c.motility.motile)),
        "{name}: linked cells are nonmotile"
    );
    eprintln!(
        "{name}: {} steps, {} cells, {} links, {:.1} µs/step",
        s.steps,
        st.cells.len(),
        st.links.len(),
        s.us_per_step
    );
}

#[test]
fn every_preset_runs_its_first_hundredth_of_a_second() {
    assert_eq!(PRESETS.len(), 14);
    for p in PRESETS {
        check(p.name);
    }
}
