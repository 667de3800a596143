//! The run loop in pieces (`Simulation::advance`, the Python package's
//! loop): a run paused and continued, stopped between pieces, extended
//! with `set_end` or checkpointed elsewhere writes what one uninterrupted
//! run writes; `check_out_dir` and `checkpoint_into` never touch a user's
//! files; a sweep's finished runs are found again.
use biofilm_ib::run::output::{check_out_dir, OutDirRefusal};
use biofilm_ib::run::{Advance, Simulation};
use biofilm_ib::scenario::Scenario;
use std::path::Path;
mod common;
use common::snapshot;

/// A short, busy run at 64×32: swimming, tumbling, insertions, links,
/// substrate; rows every 20 steps, a checkpoint every 100.
fn scenario(steps: u64) -> Scenario {
    let sets: Vec<String> = [
        "domain.nx=64",
        "domain.ny=32",
        "output.interval_s=2.5e-5",
        "output.checkpoint_interval_s=1.25e-4",
        "inflow.interval_s=2.5e-4",
        "motility.tumble_rate_per_s=200.0",
        "motility.sensing_interval_s=1e-4",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([format!("time.end_s={:e}", steps as f64 * 1.25e-6)])
    .collect();
    Scenario::load("fig5-chemotaxis-both-walls", &sets).unwrap()
}

/// The files of a run, summary.json without its timings and invocation.
fn files(dir: &Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    snapshot(dir)
        .into_iter()
        .map(|(p, b)| {
            if p.file_name().is_some_and(|n| n == "summary.json") {
                let mut v: serde_json::Value = serde_json::from_slice(&b).unwrap();
                for k in [
                    "wall_s",
                    "us_per_step",
                    "stage_us_per_step",
                    "steps_this_invocation",
                    "resumed_from_step",
                ] {
                    v.as_object_mut().unwrap().remove(k);
                }
                (p, v.to_string().into_bytes())
            } else {
                (p, b)
            }
        })
        .collect()
}

fn whole(dir: &Path, steps: u64) {
    let mut sim = Simulation::new(scenario(steps), Some(dir)).unwrap();
    sim.run_until(steps, &mut |_| {}).unwrap();
}

#[test]
fn pieces_stops_and_extensions_write_the_uninterrupted_runs_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    whole(&a, 600);

    // paused at uneven steps, between rows and checkpoints, then stopped
    // between pieces (a checkpoint, "interrupted") and continued
    let mut sim = Simulation::new(scenario(600), Some(&b)).unwrap();
    for until in [1, 37, 100, 250] {
        assert!(matches!(
            sim.advance(600, until, &mut |_| {}).unwrap(),
            Advance::Paused
        ));
        assert_eq!(sim.model.state.step, until);
        assert!(sim.is_paused());
    }
    let stopped = sim.stop_here().unwrap().expect("an invocation was paused");
    assert_eq!(
        (stopped.status.as_str(), stopped.final_step),
        ("interrupted", 250)
    );
    let ck: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(ck["state"]["step"], 250);
    assert!(sim.stop_here().unwrap().is_none(), "nothing to stop twice");
    match sim.advance(600, 600, &mut |_| {}).unwrap() {
        Advance::Finished(s) => {
            assert_eq!(s.status, "completed");
            assert_eq!(s.steps_this_invocation, 350);
            assert_eq!(s.resumed_from_step, Some(250));
        }
        Advance::Paused => panic!("the run reached its end"),
    }
    assert_eq!(files(&b), files(&a));

    // a run made with a shorter end, then moved on with set_end while paused
    let mut sim = Simulation::new(scenario(300), Some(&c)).unwrap();
    sim.advance(300, 200, &mut |_| {}).unwrap();
    sim.set_end(600.0 * 1.25e-6).unwrap();
    sim.run_until(600, &mut |_| {}).unwrap();
    assert_eq!(files(&c), files(&a));
    // an end before now, or one that is not a whole step, is refused and
    // changes nothing
    let toml = std::fs::read(c.join("scenario.toml")).unwrap();
    assert!(sim.set_end(1e-6).is_err());
    assert!(sim.set_end(f64::NAN).is_err());
    assert_eq!(std::fs::read(c.join("scenario.toml")).unwrap(), toml);
}

#[test]
fn a_checkpoint_elsewhere_resumes_to_the_same_state_and_never_overwrites() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    whole(&a, 500);
    let mut sim = Simulation::new(scenario(500), None).unwrap();
    sim.advance(500, 321, &mut |_| {}).unwrap();
    let ck = tmp.path().join("ck");
    sim.checkpoint_into(&ck).unwrap();
    // never into a directory with files in it, the same one included
    let before = snapshot(&ck);
    assert!(sim.checkpoint_into(&ck).is_err());
    assert_eq!(snapshot(&ck), before);
    let mut resumed = Simulation::resume(&ck, &[]).unwrap();
    assert_eq!(resumed.model.state.step, 321);
    resumed.run_until(500, &mut |_| {}).unwrap();
    assert_eq!(
        std::fs::read(ck.join("checkpoint.json")).unwrap(),
        std::fs::read(a.join("checkpoint.json")).unwrap()
    );
}

#[test]
fn out_directories_are_refused_unless_new_or_empty() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("d");
    assert_eq!(check_out_dir(&d), Ok(()));
    std::fs::create_dir(&d).unwrap();
    assert_eq!(check_out_dir(&d), Ok(()));
    std::fs::write(d.join("mine.txt"), "mine").unwrap();
    assert_eq!(check_out_dir(&d), Err(OutDirRefusal::NotEmpty));
    assert_eq!(
        check_out_dir(&d.join("mine.txt")),
        Err(OutDirRefusal::NotADirectory)
    );
}

#[test]
fn a_sweeps_finished_runs_are_found_and_the_rest_pending() {
    use biofilm_ib::studies::sweep::{self, Options, Part, Sweep};
    let text = r#"
base = "fig2-motile-strong"
set = ["domain.nx=32", "domain.ny=16", "time.end_s=2.5e-4", "output.interval_s=1.25e-4"]
seeds = 2
[[parameter]]
key = "links.stiffness_dyn_per_cm2"
values = [10, 100]
"#;
    let sw = Sweep::from_toml(text, "t.toml", Path::new(".")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path();
    assert_eq!(sweep::pending(&sw, out), vec![0, 1, 2, 3]);
    let opts = Options {
        jobs: 1,
        part: Part::Shard { k: 2, n: 4 },
        force: false,
        stop: Default::default(),
    };
    sweep::run(&sw, out, &opts, &|_, _| {}).unwrap();
    assert_eq!(sweep::pending(&sw, out), vec![0, 2, 3]);
    let found = sweep::finished_records(&sw, out);
    assert_eq!(found[1].as_ref().map(|r| (r.point, r.seed)), Some((0, 2)));
    // a run made with other settings is not this sweep's
    let other = Sweep::from_toml(
        &text.replace("[10, 100]", "[20, 100]"),
        "t.toml",
        Path::new("."),
    )
    .unwrap();
    assert_eq!(sweep::pending(&other, out), vec![0, 1, 2, 3]);
}
