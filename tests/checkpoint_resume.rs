//! Checkpoints: a run of 2N steps and a run of N steps checkpointed and
//! resumed for N more produce identical outputs and final state; Ctrl-C
//! leaves a valid checkpoint and complete CSV rows.
use std::path::Path;
mod common;
use common::bin;
use std::process::Command;

/// A short, busy run: swimming, tumbling, insertions, links and substrate.
fn args(out: &Path, steps: u64) -> Vec<String> {
    [
        "run",
        "fig5-chemotaxis-both-walls",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--steps",
        &steps.to_string(),
        "--set",
        "domain.nx=64",
        "--set",
        "domain.ny=32",
        "--set",
        "output.interval_s=2.5e-5",
        "--set",
        "inflow.interval_s=2.5e-4",
        "--set",
        "motility.tumble_rate_per_s=200.0",
        "--set",
        "motility.sensing_interval_s=1e-4",
        "--set",
        "links.cell_cell=true",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn read(dir: &Path, f: &str) -> String {
    std::fs::read_to_string(dir.join(f)).unwrap()
}

fn state(dir: &Path) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(&read(dir, "checkpoint.json")).unwrap();
    v["state"].clone()
}

/// Runs `total` steps in one go and `split` steps then `resume` to `total`;
/// the outputs and the final state must be identical.
fn assert_resume_matches(split: u64, total: u64) -> serde_json::Value {
    let d = tempfile::tempdir().unwrap();
    let (full, half) = (d.path().join("full"), d.path().join("half"));
    assert!(bin().args(args(&full, total)).status().unwrap().success());
    assert!(bin().args(args(&half, split)).status().unwrap().success());
    let st = bin()
        .args([
            "resume",
            half.to_str().unwrap(),
            "--quiet",
            "--end-s",
            &format!("{:e}", total as f64 * 1.25e-6),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    for f in ["cells.csv", "diagnostics.csv", "events.csv"] {
        assert_eq!(read(&full, f), read(&half, f), "{f} differs after resume");
    }
    let (a, b) = (state(&full), state(&half));
    assert_eq!(a["step"], total);
    assert_eq!(a["u"], b["u"], "final velocity field");
    assert_eq!(a["c"], b["c"], "final substrate field");
    assert_eq!(a, b, "the whole state, random streams included");
    let ev = read(&full, "events.csv");
    assert!(
        ev.contains("tumble") && ev.contains("link_formed") && ev.contains("inserted"),
        "the run exercised the state"
    );
    a
}

#[test]
fn resumed_run_is_bit_for_bit_the_uninterrupted_one() {
    assert_resume_matches(800, 1600);
}

#[test]
fn ctrl_c_leaves_a_checkpoint_and_complete_rows() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut child = bin().args(args(&out, 2_000_000)).spawn().unwrap();
    // wait until some rows are written
    let diag = out.join("diagnostics.csv");
    for _ in 0..200 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        if std::fs::read_to_string(&diag)
            .map(|s| s.lines().count() > 20)
            .unwrap_or(false)
        {
            break;
        }
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "interrupted exit code");
    let summary: serde_json::Value = serde_json::from_str(&read(&out, "summary.json")).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let ck = state(&out);
    let step = ck["step"].as_u64().unwrap();
    assert!(step > 0 && step < 2_000_000);
    for f in ["diagnostics.csv", "cells.csv", "events.csv"] {
        let text = read(&out, f);
        assert!(text.ends_with('\n'), "{f}: last row complete");
        let cols = text.lines().next().unwrap().split(',').count();
        for l in text.lines() {
            assert_eq!(l.split(',').count(), cols, "{f}: complete row {l}");
        }
    }
    let last = common::last_row_step(&read(&out, "diagnostics.csv"));
    assert!(last <= step, "no row beyond the checkpoint");
    // and it resumes
    let st = bin()
        .args([
            "resume",
            out.to_str().unwrap(),
            "--quiet",
            "--end-s",
            &format!("{:e}", (step + 40) as f64 * 1.25e-6),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(state(&out)["step"].as_u64().unwrap(), step + 40);
}

#[test]
fn resuming_a_finished_run_off_the_output_grid_matches_one_long_run() {
    // 810 is not a multiple of the 20-step output interval: the finished short
    // run wrote a last row there that the long run does not have.
    assert_resume_matches(810, 1620);
}

#[test]
fn a_checkpoint_that_does_not_fit_the_scenario_says_which_part_differs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    assert!(bin().args(args(&out, 40)).status().unwrap().success());
    let toml = read(&out, "scenario.toml");
    assert!(toml.contains("nx = 64"));
    std::fs::write(
        out.join("scenario.toml"),
        toml.replace("nx = 64", "nx = 32"),
    )
    .unwrap();
    let before = read(&out, "diagnostics.csv");
    let r = bin()
        .args(["resume", out.to_str().unwrap(), "--end-s", "1e-4"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("does not match the scenario: the velocity u field has 2048 values and the scenario's grid 1024"),
        "{err}"
    );
    assert_eq!(read(&out, "diagnostics.csv"), before, "nothing written");
}
