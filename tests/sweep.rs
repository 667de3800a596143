//! Parameter sweeps: a small 2 × 2 points × 2 seeds sweep of very short runs
//! (Fig. 2 at 32×16, 400 steps) writes one row per run in (point, seed)
//! order, gives the same results twice and with 1 or 2 worker threads, and
//! resumes after a stop without redoing finished runs; a failing point is
//! recorded with its message while the others finish; bad sweep files are
//! refused naming the key.
use biofilm_ib::studies::sweep::{self, Options, Sweep};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

const SMALL: &str = r#"
description = "test: 2 × 2 points × 2 seeds"
base = "fig2-motile-strong"
set = ["domain.nx=32", "domain.ny=16", "time.end_s=5e-4", "output.interval_s=1e-4"]
seeds = 2
metrics = ["wall_linked_end", "flux_end_ratio", "links_formed"]

[[parameter]]
key = "links.stiffness_dyn_per_cm2"
values = [10, 100]

[[parameter]]
key = "motility.swimming"
values = [true, false]
"#;

fn load(text: &str) -> Sweep {
    Sweep::from_toml(text, "test.toml", Path::new(".")).unwrap()
}

fn opts(jobs: usize) -> Options {
    Options {
        jobs,
        part: sweep::Part::All,
        force: false,
        stop: Arc::new(AtomicBool::new(false)),
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// results.csv without its last column, wall_s (the only nondeterministic one).
fn without_wall(csv: &str) -> String {
    csv.lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect()
}

#[test]
fn small_sweep_writes_one_row_per_run_same_twice_and_with_one_or_two_jobs() {
    let sw = load(SMALL);
    assert_eq!(sw.n_runs(), 8);
    let tmp = tempfile::tempdir().unwrap();
    let mut results = Vec::new();
    for (name, jobs) in [("a", 1), ("b", 1), ("c", 2)] {
        let out = tmp.path().join(name);
        let r = sweep::run(&sw, &out, &opts(jobs), &|_, _| {}).unwrap();
        assert_eq!((r.total, r.skipped, r.ran, r.failed), (8, 0, 8, 0));
        assert!(!r.interrupted);
        results.push((
            read(&out.join("results.csv")),
            read(&out.join("summary.csv")),
        ));
        // summary outputs only: no cells, events or checkpoint files
        let run = out.join("runs/p002_s1");
        for f in [
            "result.json",
            "summary.json",
            "diagnostics.csv",
            "scenario.toml",
        ] {
            assert!(run.join(f).exists(), "{f} kept");
        }
        for f in ["cells.csv", "events.csv", "checkpoint.json"] {
            assert!(!run.join(f).exists(), "{f} dropped");
        }
        // a plot per metric and swept parameter, and the overview
        assert_eq!(r.plots.len(), 3 * 2 + 1);
        assert!(r.plots.iter().all(|p| p.exists()));
    }
    let (csv, summary) = &results[0];
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "point,seed,links.stiffness_dyn_per_cm2,motility.swimming,status,wall_linked_end,flux_end_ratio,links_formed,error,wall_s"
    );
    assert_eq!(lines.len(), 9);
    let expected = [
        ("0", "1", "10", "true"),
        ("0", "2", "10", "true"),
        ("1", "1", "10", "false"),
        ("1", "2", "10", "false"),
        ("2", "1", "100", "true"),
        ("2", "2", "100", "true"),
        ("3", "1", "100", "false"),
        ("3", "2", "100", "false"),
    ];
    for (line, (p, s, k, m)) in lines[1..].iter().zip(expected) {
        let c: Vec<&str> = line.split(',').collect();
        assert_eq!(
            (c[0], c[1], c[2], c[3], c[4]),
            (p, s, k, m, "completed"),
            "{line}"
        );
        for v in &c[5..8] {
            assert!(v.parse::<f64>().is_ok_and(f64::is_finite), "{line}");
        }
        assert!(c[9].parse::<f64>().is_ok(), "wall_s in {line}");
    }
    // the links form at once: every run has wall-linked cells
    assert!(lines[1..].iter().all(|l| l.split(',').nth(5) != Some("0")));
    let s: Vec<&str> = summary.lines().collect();
    assert_eq!(s.len(), 5);
    assert!(s[0].starts_with("point,links.stiffness_dyn_per_cm2,motility.swimming,runs,failed,wall_linked_end_mean,wall_linked_end_sd,wall_linked_end_n"));
    assert!(s[1].starts_with("0,10,true,2,0,"));
    // the same sweep twice, and with 2 worker threads: identical apart from wall time
    assert_eq!(without_wall(csv), without_wall(&results[1].0), "rerun");
    assert_eq!(without_wall(csv), without_wall(&results[2].0), "--jobs 2");
    assert_eq!(summary, &results[1].1);
    assert_eq!(summary, &results[2].1);
    assert_ne!(csv, &without_wall(csv));
}

#[test]
fn an_interrupted_sweep_resumes_without_redoing_finished_runs() {
    let sw = load(SMALL);
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("ref");
    sweep::run(&sw, &reference, &opts(1), &|_, _| {}).unwrap();
    for jobs in [1, 2] {
        let out = tmp.path().join(format!("jobs{jobs}"));
        // stop (as Ctrl-C does) once three runs have finished
        let o = opts(jobs);
        let stop = o.stop.clone();
        let r = sweep::run(&sw, &out, &o, &|rec, done| {
            if rec.is_some() && done >= 3 {
                stop.store(true, Ordering::Relaxed);
            }
        })
        .unwrap();
        assert!(r.interrupted);
        let finished: Vec<_> = r.records.iter().flatten().cloned().collect();
        assert!(
            finished.len() >= 3 && finished.len() < 8,
            "{}",
            finished.len()
        );
        let csv = read(&out.join("results.csv"));
        assert_eq!(csv.lines().count(), 9);
        assert_eq!(csv.matches(",pending,").count(), 8 - finished.len());
        // the finished records, byte for byte, and which runs have none
        let rec_path = |p: usize, s: u64| {
            out.join("runs")
                .join(Sweep::run_dir_name(p, s))
                .join("result.json")
        };
        let before: Vec<(std::path::PathBuf, String)> = finished
            .iter()
            .map(|f| {
                let p = rec_path(f.point, f.seed);
                let t = read(&p);
                (p, t)
            })
            .collect();
        let with_record = (0..4)
            .flat_map(|p| [1, 2].map(|s| rec_path(p, s)))
            .filter(|p| p.exists())
            .count();
        assert_eq!(with_record, finished.len(), "abandoned runs have no record");
        let r2 = sweep::run(&sw, &out, &opts(jobs), &|_, _| {}).unwrap();
        assert!(!r2.interrupted);
        assert_eq!(r2.skipped, finished.len());
        assert_eq!(r2.ran, 8 - finished.len());
        for (p, t) in &before {
            assert_eq!(&read(p), t, "{} not redone", p.display());
        }
        assert_eq!(
            without_wall(&read(&out.join("results.csv"))),
            without_wall(&read(&reference.join("results.csv")))
        );
        assert_eq!(
            read(&out.join("summary.csv")),
            read(&reference.join("summary.csv"))
        );
        // a third run has nothing to do
        let r3 = sweep::run(&sw, &out, &opts(jobs), &|_, _| {}).unwrap();
        assert_eq!((r3.skipped, r3.ran), (8, 0));
    }
}

#[test]
fn a_failing_point_is_recorded_with_its_message_while_the_others_finish() {
    // point 1 blows up at once (any speed exceeds the bound), point 2 is
    // rejected by the scenario's validation, points 0 and 3 run
    let text = r#"
base = "fig2-motile-strong"
set = ["domain.nx=32", "domain.ny=16", "time.end_s=5e-4", "output.interval_s=1e-4"]
seeds = [7]
metrics = ["cells_end"]

[points]
keys = ["time.max_cfl"]
rows = [[0.5], [1e-12], [-1.0], [0.4]]
"#;
    let sw = load(text);
    let tmp = tempfile::tempdir().unwrap();
    let r = sweep::run(&sw, tmp.path(), &opts(2), &|_, _| {}).unwrap();
    assert_eq!((r.total, r.ran, r.failed), (4, 4, 2));
    assert!(!r.interrupted);
    let rec = |p: usize| r.records[p].as_ref().unwrap();
    assert_eq!(rec(0).status, "completed");
    assert_eq!(rec(3).status, "completed");
    assert_eq!(rec(1).status, "failed");
    let blew = rec(1).error.as_deref().unwrap();
    assert!(blew.contains("blew up"), "{blew}");
    let bad = rec(2).error.as_deref().unwrap();
    assert!(
        bad.contains("time.max_cfl") && bad.contains("-1") && bad.contains("positive"),
        "{bad}"
    );
    let csv = read(&tmp.path().join("results.csv"));
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows[1].starts_with("0,7,0.5,completed,7,"), "{}", rows[1]);
    assert!(rows[2].starts_with("1,7,1e-12,failed,,"), "{}", rows[2]);
    assert!(rows[2].contains("blew up"));
    assert!(rows[3].starts_with("2,7,-1.0,failed,,"), "{}", rows[3]);
    assert!(rows[4].starts_with("3,7,0.4,completed,7,"), "{}", rows[4]);
    let summary = read(&tmp.path().join("summary.csv"));
    assert!(summary
        .lines()
        .nth(2)
        .unwrap()
        .starts_with("1,1e-12,1,1,,,0"));
    // a rerun keeps the finished runs and reruns the failed ones
    let r2 = sweep::run(&sw, tmp.path(), &opts(2), &|_, _| {}).unwrap();
    assert_eq!((r2.skipped, r2.ran, r2.failed), (2, 2, 2));
}

#[test]
fn bad_sweep_files_are_refused_naming_the_key_and_value() {
    let err = |text: &str| {
        Sweep::from_toml(text, "bad.toml", Path::new("."))
            .unwrap_err()
            .to_string()
    };
    let base = "base = \"fig2-motile-strong\"\n";
    let param = "[[parameter]]\nkey = \"links.stiffness_dyn_per_cm2\"\nvalues = [1]\n";
    let e = err(&format!("{base}metrics = [\"flux\"]\n{param}"));
    assert!(
        e.contains("`metrics`") && e.contains("\"flux\"") && e.contains("flux_end_ratio"),
        "{e}"
    );
    let e = err(&format!(
        "{base}[[parameter]]\nkey = \"links.stifness\"\nvalues = [1]\n"
    ));
    assert!(
        e.contains("links.stifness") && e.contains("unknown field"),
        "{e}"
    );
    let e = err(&format!("{base}seeds = 0\n{param}"));
    assert!(e.contains("`seeds` = 0"), "{e}");
    let e = err(&format!("{base}seeds = [1, 1]\n{param}"));
    assert!(e.contains("`seeds`"), "{e}");
    let e = err(&format!("{base}keep = \"everything\"\n{param}"));
    assert!(e.contains("everything") && e.contains("summary"), "{e}");
    let e = err(&format!("{base}jobs = 3\n{param}"));
    assert!(e.contains("unknown field `jobs`"), "{e}");
    let e = err(base);
    assert!(e.contains("`parameter`"), "{e}");
    let e = err(&format!("base = \"fig9\"\n{param}"));
    assert!(e.contains("`base`") && e.contains("fig9"), "{e}");
    let e = err(&format!(
        "{base}[points]\nkeys = [\"time.max_cfl\"]\nrows = [[0.5, 1]]\n"
    ));
    assert!(e.contains("points.rows[0]"), "{e}");
}

#[test]
fn cli_sweep_exit_codes() {
    let exe = env!("CARGO_BIN_EXE_biofilm-ib");
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("s.toml");
    std::fs::write(
        &file,
        r#"
base = "fig2-motile-strong"
set = ["domain.nx=32", "domain.ny=16", "time.end_s=2.5e-4", "output.interval_s=1e-4"]
seeds = 1
metrics = ["cells_end"]
[[parameter]]
key = "links.stiffness_dyn_per_cm2"
values = [100, -5]
"#,
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = std::process::Command::new(exe)
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--jobs", "2", "--quiet"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("1 failed"), "{stdout}");
    assert!(stdout.contains("links.stiffness_dyn_per_cm2"), "{stdout}");
    let bad =
        "base = \"fig2-motile-strong\"\nseeds = -1\n[[parameter]]\nkey = \"seed\"\nvalues = [1]\n";
    std::fs::write(
        &file,
        bad.replace("key = \"seed\"", "key = \"links.interval_s\""),
    )
    .unwrap();
    let o = std::process::Command::new(exe)
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("seeds"), "{stderr}");
}

/// Slurm job arrays without Python (issue 21): shares 1/3, 2/3 and 3/3 run
/// as separate processes into one directory, then `--merge`, give the
/// unsharded sweep's results.csv and summary.csv (apart from wall time); a
/// merge with a share missing says which runs and exits 1; bad shares are
/// refused with exit 2.
#[test]
fn shards_run_apart_and_merged_equal_the_whole_sweep() {
    let exe = env!("CARGO_BIN_EXE_biofilm-ib");
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let sweep = |out: &Path, extra: &[&str]| {
        std::process::Command::new(exe)
            .args([
                "sweep",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--quiet", "--jobs", "1"])
            .args(extra)
            .output()
            .unwrap()
    };
    let whole = tmp.path().join("whole");
    assert!(sweep(&whole, &[]).status.success());
    let sharded = tmp.path().join("sharded");
    let children: Vec<_> = ["1/3", "2/3", "3/3"]
        .iter()
        .map(|k| {
            std::process::Command::new(exe)
                .args(["sweep", file.to_str().unwrap(), "--out"])
                .arg(&sharded)
                .args(["--quiet", "--jobs", "1", "--shard", k])
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    assert!(
        !sharded.join("results.csv").exists(),
        "a shard writes no tables"
    );
    let o = sweep(&sharded, &["--merge"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        without_wall(&read(&sharded.join("results.csv"))),
        without_wall(&read(&whole.join("results.csv")))
    );
    assert_eq!(
        read(&sharded.join("summary.csv")),
        read(&whole.join("summary.csv"))
    );
    // a share missing: the merge names the runs and fails
    let partial = tmp.path().join("partial");
    for k in ["1/3", "3/3"] {
        assert!(sweep(&partial, &["--shard", k]).status.success());
    }
    let o = sweep(&partial, &["--merge"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("merged 5 of 8") && err.contains("p000_s2"),
        "{err}"
    );
    for bad in ["0/3", "4/3", "two/3", "3"] {
        let o = sweep(&partial, &["--shard", bad]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--shard"), "{err}");
    }
}
