//! The threaded fluid step (`--threads`, `Model::set_threads`) changes the
//! speed, never the results: whole runs of the paper's presets on one, two
//! and three threads write byte-identical outputs, substrate included.
use biofilm_ib::model::{Model, AUTO_THREADS_MIN_NODES};
use biofilm_ib::run::Simulation;
use biofilm_ib::scenario::Scenario;
use std::path::Path;

fn run(sc: &Scenario, dir: &Path, threads: usize) -> Vec<f64> {
    let mut sim = Simulation::new(sc.clone(), Some(dir)).unwrap();
    sim.model.set_threads(threads);
    assert_eq!(sim.model.threads(), threads);
    let s = sim.run_until(sc.end_step(), &mut |_| {}).unwrap();
    assert_eq!(s.fluid_threads, threads);
    let st = &sim.model.state;
    st.u.iter().chain(&st.v).chain(&st.c).copied().collect()
}

fn same_runs(preset: &str, sets: &[&str]) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let sc = Scenario::load(preset, &sets).unwrap();
    let d = tempfile::tempdir().unwrap();
    let one = run(&sc, &d.path().join("1"), 1);
    for threads in [2, 3] {
        let dir = d.path().join(threads.to_string());
        let fields = run(&sc, &dir, threads);
        assert!(
            one.iter()
                .zip(&fields)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{preset}: fields on {threads} threads differ from one thread"
        );
        for f in ["diagnostics.csv", "cells.csv", "events.csv"] {
            let a = std::fs::read(d.path().join("1").join(f)).unwrap();
            let b = std::fs::read(dir.join(f)).unwrap();
            assert!(
                a == b,
                "{preset}: {f} on {threads} threads differs from one thread"
            );
        }
    }
}

#[test]
fn strong_links_run_is_the_same_on_one_two_and_three_threads() {
    // 800 steps with insertions and links forming.
    same_runs(
        "fig2-motile-strong",
        &["time.end_s=1e-3", "output.interval_s=1.25e-4"],
    );
}

#[test]
fn chemotaxis_run_with_substrate_is_the_same_on_one_and_more_threads() {
    // An odd grid (both ways), so that the strips and shares are uneven.
    same_runs(
        "fig5-chemotaxis-both-walls",
        &[
            "time.end_s=5e-4",
            "domain.nx=125",
            "domain.ny=67",
            "output.interval_s=1.25e-4",
        ],
    );
}

#[test]
fn auto_threads_keeps_small_grids_serial() {
    let grid = |nx, ny| {
        Model::from_scenario(
            &Scenario::load(
                "channel-flow",
                &[format!("domain.nx={nx}"), format!("domain.ny={ny}")],
            )
            .unwrap(),
        )
        .unwrap()
        .params
        .grid
    };
    assert_eq!(Model::auto_threads(&grid(128, 64), 2), 1);
    assert_eq!(Model::auto_threads(&grid(256, 128), 1), 1);
    assert!(grid(256, 128).len() >= AUTO_THREADS_MIN_NODES);
    assert_eq!(Model::auto_threads(&grid(256, 128), 2), 2);
    assert_eq!(Model::auto_threads(&grid(512, 256), 16), 2);
}
