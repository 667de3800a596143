//! Randomness keyed by purpose and identity (SPEC §4): the same seed gives
//! the same run bit for bit, another seed another run, and the insertion
//! stream is independent of the grid.
use biofilm_ib::run::Simulation;
use biofilm_ib::scenario::Scenario;
use std::path::Path;

fn scenario(nx: usize, ny: usize, seed: u64) -> Scenario {
    let sets: Vec<String> = [
        format!("domain.nx={nx}"),
        format!("domain.ny={ny}"),
        format!("seed={seed}"),
        "motility.tumble_rate_per_s=200.0".into(), // many tumbles in a short run
        "motility.tumble_rate_increase_per_s=200.0".into(),
        "inflow.enabled=true".into(),
        "inflow.interval_s=1.25e-4".into(), // an attempt every 100 steps
        "inflow.remove_downstream_x_um=75.0".into(),
        "inflow.remove_upstream_x_um=1.25".into(),
        "output.interval_s=1.25e-4".into(),
        "initial_cells=[{center_um=[20.0, 25.0]}, {center_um=[40.0, 15.0]}, {center_um=[74.9, 20.0]}]".into(),
    ]
    .into();
    Scenario::load("channel-flow", &sets).unwrap()
}

fn run(sc: Scenario, dir: &Path, steps: u64) {
    let mut sim = Simulation::new(sc, Some(dir)).unwrap();
    sim.run_until(steps, &mut |_| {}).unwrap();
}

fn read(dir: &Path, f: &str) -> String {
    std::fs::read_to_string(dir.join(f)).unwrap()
}

#[test]
fn the_same_seed_gives_identical_outputs() {
    let d = tempfile::tempdir().unwrap();
    let (a, b, c) = (d.path().join("a"), d.path().join("b"), d.path().join("c"));
    run(scenario(64, 32, 7), &a, 1200);
    run(scenario(64, 32, 7), &b, 1200);
    run(scenario(64, 32, 8), &c, 1200);
    for f in ["cells.csv", "diagnostics.csv", "events.csv"] {
        assert_eq!(
            read(&a, f),
            read(&b, f),
            "{f} differs between two runs of one seed"
        );
    }
    assert_ne!(
        read(&a, "cells.csv"),
        read(&c, "cells.csv"),
        "another seed, another run"
    );
    let ev = read(&a, "events.csv");
    assert!(ev.contains(",tumble,"), "tumbles happened");
    assert!(ev.contains(",inserted,"), "insertions happened");
    assert!(
        ev.contains(",removed_downstream,"),
        "the cell at x = 74.9 µm left"
    );
    // counts in diagnostics agree with events
    let last = read(&a, "diagnostics.csv")
        .lines()
        .last()
        .unwrap()
        .to_string();
    let cols: Vec<&str> = last.split(',').collect();
    let inserted = ev.lines().filter(|l| l.contains(",inserted,")).count();
    let removed = ev.lines().filter(|l| l.contains(",removed_")).count();
    assert_eq!(cols[9].parse::<usize>().unwrap(), inserted);
    assert_eq!(cols[10].parse::<usize>().unwrap(), removed);
    assert_eq!(
        cols[2].parse::<usize>().unwrap(),
        3 + inserted - removed,
        "cells = initial + inserted − removed"
    );
}

#[test]
fn two_resolutions_see_identical_insertion_events() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("coarse"), d.path().join("fine"));
    run(scenario(64, 32, 3), &a, 1200);
    run(scenario(128, 64, 3), &b, 1200);
    let ins = |dir: &Path| -> Vec<String> {
        read(dir, "events.csv")
            .lines()
            .filter(|l| l.contains(",inserted,"))
            .map(String::from)
            .collect()
    };
    let (ia, ib) = (ins(&a), ins(&b));
    assert!(ia.len() >= 5, "insertions: {ia:?}");
    assert_eq!(ia, ib, "same times, places, identities and directions");
}

/// `inflow.draws_per_attempt`: more draws fill a crowded box — an attempt
/// then fails only when none of its points is clear — and every inserted
/// cell is still born `min_spacing_um` from every centroid. (One draw, the
/// default, keeps the presets' stream: `tests/fig2_regression.rs` pins its
/// insertions.)
#[test]
fn more_draws_per_attempt_insert_more_cells_never_too_close() {
    let d = tempfile::tempdir().unwrap();
    let crowd = |draws: u32, dir: &Path| -> Vec<[f64; 2]> {
        let mut sc = scenario(64, 32, 5);
        // a box that ten cells crowd, an attempt every 100 steps, no flow
        sc.inflow.box_min_um = [2.0, 12.0];
        sc.inflow.box_max_um = [20.0, 28.0];
        sc.inflow.min_spacing_um = 3.6;
        sc.inflow.draws_per_attempt = draws;
        sc.fluid.body_force_dyn_per_cm3 = 0.0;
        sc.motility.swimming = false;
        sc.validate().unwrap();
        run(sc, dir, 1500);
        read(dir, "events.csv")
            .lines()
            .filter(|l| l.contains(",inserted,"))
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                [c[5].parse().unwrap(), c[6].parse().unwrap()]
            })
            .collect()
    };
    let one = crowd(1, &d.path().join("one"));
    let many = crowd(20, &d.path().join("many"));
    eprintln!(
        "inserted in 15 attempts: {} with one draw, {} with 20",
        one.len(),
        many.len()
    );
    assert!(
        many.len() > one.len(),
        "{} against {}",
        many.len(),
        one.len()
    );
    // no flow and no swimming: the cells stay put, so the births' spacing holds
    for (k, p) in many.iter().enumerate() {
        for q in &many[..k] {
            let dist = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            assert!(dist >= 3.6 - 0.05, "born {dist} µm from a cell");
        }
    }
}
