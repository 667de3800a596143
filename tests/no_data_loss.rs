//! No path — resume, force, interrupt, a report — loses or overwrites what
//! a user already has (issue 17): a resume with nothing to run changes no
//! file, `--force` leaves no stale file of the earlier run, summary.json
//! counts the whole run after an interrupt and a resume, and no command
//! writes a report unless asked with `--doc`.
mod common;
use common::{bin, run_code, run_expect, snapshot, summary};
use std::path::Path;

/// A short 64×32 Fig. 5 run (cells, insertions, substrate) with pictures
/// and ParaView frames.
fn run_args(out: &Path, steps: u64) -> Vec<String> {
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
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(|s| s.as_str()).collect()
}

#[test]
fn resume_of_a_finished_run_changes_no_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut a = run_args(&out, 400);
    a.extend(["--set".into(), "output.vtk_interval_s=2.5e-4".into()]);
    run_code(&strs(&a), 0);
    let before = snapshot(&out);
    let o = out.to_str().unwrap();
    // at its end time, and with an end time before it
    for extra in [vec![], vec!["--end-s", "2.5e-4"], vec!["--end-s", "5e-4"]] {
        let mut args = vec!["resume", o];
        args.extend(extra.iter().copied());
        run_expect(
            &args,
            2,
            &["already at step 400", "t = 0.0005 s", "no file changed"],
        );
        assert_eq!(snapshot(&out), before, "resume {extra:?} changed a file");
    }
    // and a later end time does extend it
    run_code(&["resume", o, "--quiet", "--end-s", "6.25e-4"], 0);
    assert_eq!(summary(&out)["final_step"], 500);
}

#[test]
fn force_leaves_no_stale_file_and_keeps_the_users_own() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut a = run_args(&out, 400);
    a.extend([
        "--set".into(),
        "output.png_interval_s=5e-5".into(),
        "--set".into(),
        "output.vtk_interval_s=5e-5".into(),
    ]);
    run_code(&strs(&a), 0);
    let n_frames = std::fs::read_dir(out.join("frames")).unwrap().count();
    assert_eq!(n_frames, 11, "frames at 0, 50, …, 500 µs");
    std::fs::write(out.join("notes.txt"), "my notes").unwrap();
    // a shorter rerun with --force, pictures less often, no ParaView frames
    let mut b = run_args(&out, 80);
    b.extend([
        "--force".into(),
        "--set".into(),
        "output.png_interval_s=5e-5".into(),
    ]);
    let err = run_expect(&strs(&b), 0, &["--force", "1 other entry", "notes.txt"]);
    assert!(
        !err.contains("\x1b["),
        "no colour codes in a redirected log"
    );
    let after = snapshot(&out);
    let frames: Vec<_> = after.keys().filter(|p| p.starts_with("frames")).collect();
    assert_eq!(frames.len(), 3, "frames at 0, 50, 100 µs only: {frames:?}");
    assert!(!out.join("vtk").exists(), "no stale ParaView frames");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "my notes",
        "a file the run did not write is kept"
    );
    assert_eq!(summary(&out)["final_step"], 80);
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    assert_eq!(diag.lines().count(), 1 + 5, "rows of the new run only");
}

#[cfg(unix)]
#[test]
fn force_never_writes_through_a_link_or_over_its_own_input() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    run_code(&strs(&run_args(&out, 40)), 0);
    // a link named like an output, pointing at a user's file
    let precious = d.path().join("precious.csv");
    std::fs::write(&precious, "keep me").unwrap();
    std::fs::remove_file(out.join("cells.csv")).unwrap();
    std::os::unix::fs::symlink(&precious, out.join("cells.csv")).unwrap();
    let mut b = run_args(&out, 40);
    b.push("--force".into());
    run_code(&strs(&b), 0);
    assert_eq!(std::fs::read_to_string(&precious).unwrap(), "keep me");
    assert!(
        !out.join("cells.csv").is_symlink(),
        "the link was replaced by the run's file"
    );
    // the scenario file the run reads, inside --out
    let input = out.join("scenario.toml");
    let before = std::fs::read(&input).unwrap();
    let i = input.to_str().unwrap();
    run_expect(
        &[
            "run",
            i,
            "--out",
            out.to_str().unwrap(),
            "--force",
            "--steps",
            "2",
        ],
        2,
        &["over the scenario file"],
    );
    assert_eq!(std::fs::read(&input).unwrap(), before);
}

#[test]
fn summary_counts_the_whole_run_after_interrupt_and_resume() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut child = bin().args(run_args(&out, 2_000_000)).spawn().unwrap();
    let diag = out.join("diagnostics.csv");
    for _ in 0..200 {
        std::thread::sleep(std::time::Duration::from_millis(50));
        if std::fs::read_to_string(&diag).is_ok_and(|s| s.lines().count() > 10) {
            break;
        }
    }
    let kill = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let at = summary(&out)["final_step"].as_u64().unwrap();
    assert!(at > 0);
    let total = at + 200;
    let end = format!("{:e}", total as f64 * 1.25e-6);
    run_code(
        &["resume", out.to_str().unwrap(), "--quiet", "--end-s", &end],
        0,
    );
    let resumed = summary(&out);
    let whole = d.path().join("whole");
    run_code(&strs(&run_args(&whole, total)), 0);
    let uninterrupted = summary(&whole);
    assert_eq!(resumed["status"], "completed");
    assert_eq!(resumed["steps"], uninterrupted["steps"]);
    assert_eq!(resumed["steps"], total);
    assert_eq!(resumed["steps_this_invocation"], 200);
    assert_eq!(resumed["resumed_from_step"], at);
    assert_eq!(uninterrupted["resumed_from_step"], serde_json::Value::Null);
    assert_eq!(resumed["last"], uninterrupted["last"], "same final state");
}

/// Runs `args` in a fresh working directory holding a `docs/` folder and
/// returns the files under it afterwards.
fn docs_after(args: &[&str]) -> Vec<String> {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(d.path().join("docs")).unwrap();
    let out = bin()
        .args(args)
        .current_dir(d.path())
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut files: Vec<String> = snapshot(&d.path().join("docs"))
        .into_keys()
        .map(|p| p.display().to_string())
        .collect();
    files.sort();
    files
}

/// One seed of Fig. 4 for 2.5e-5 s (20 steps), on one job: `reproduce`'s quickest slice.
const REPRODUCE_SLICE: [&str; 8] = [
    "--seeds",
    "1",
    "--only",
    "fig4-nonmotile-weak",
    "--end-s",
    "2.5e-5",
    "--jobs",
    "1",
];

#[test]
fn no_command_writes_a_report_unless_asked_with_doc() {
    let bench = [
        "bench",
        "--grid",
        "16x8",
        "--steps",
        "50",
        "--no-cells",
        "--threads",
        "1",
    ];
    assert!(docs_after(&bench).is_empty(), "bench wrote under docs/");
    let mut asked = bench.to_vec();
    asked.push("--doc");
    assert_eq!(docs_after(&asked), ["PERFORMANCE.md"]);
    let reproduce = [&["reproduce", "--out", "runs"][..], &REPRODUCE_SLICE[..]].concat();
    assert!(
        docs_after(&reproduce).is_empty(),
        "reproduce wrote under docs/"
    );
    let convergence = [
        "convergence",
        "--out",
        "conv",
        "--grid",
        "16x8",
        "--grid",
        "32x16",
        "--steps",
        "2",
        "--snapshots",
        "1",
        "--no-compare",
    ];
    assert!(
        docs_after(&convergence).is_empty(),
        "convergence wrote under docs/"
    );
    let study = ["study", "--out", "study", "--end-s", "2.5e-6"];
    assert!(docs_after(&study).is_empty(), "study wrote under docs/");
    // the validation cases take about a minute
    assert!(
        docs_after(&["validate"]).is_empty(),
        "validate wrote under docs/"
    );
}

/// Two reproduction reports in one folder keep their own pictures: a
/// report of another name than REPRODUCTION.md draws into `repro-<name>/`
/// and leaves the `repro/` of the REPRODUCTION.md beside it as it was.
#[test]
fn a_second_reproduction_report_leaves_the_first_ones_pictures() {
    let d = tempfile::tempdir().unwrap();
    let docs = d.path().join("docs");
    std::fs::create_dir_all(docs.join("repro")).unwrap();
    let mine = docs.join("repro").join("fig4-nonmotile-weak-t0.000.png");
    std::fs::write(&mine, b"the first report's picture").unwrap();
    let out = d.path().join("runs");
    let other = docs.join("OTHER.md");
    let (out, other) = (out.to_str().unwrap(), other.to_str().unwrap());
    let args = [
        &["reproduce", "--out", out][..],
        &REPRODUCE_SLICE[..],
        &["--doc", other][..],
    ]
    .concat();
    run_code(&args, 0);
    assert_eq!(std::fs::read(&mine).unwrap(), b"the first report's picture");
    let drawn: Vec<_> = std::fs::read_dir(docs.join("repro-other"))
        .expect("the second report's pictures")
        .collect();
    assert!(!drawn.is_empty());
    let text = std::fs::read_to_string(docs.join("OTHER.md")).unwrap();
    assert!(
        text.contains("repro-other/"),
        "the report links its own pictures"
    );
}
