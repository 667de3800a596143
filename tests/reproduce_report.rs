//! `biofilm-ib reproduce` on a very short slice: every (experiment, seed)
//! runs into its own directory, is measured, reused when complete, and the
//! report sets the measurements beside the paper's claims.

use biofilm_ib::studies::reproduce::{self, Options};

#[test]
fn reproduce_runs_measures_reuses_and_reports() {
    let out = tempfile::tempdir().unwrap();
    let opts = Options {
        seeds: vec![1, 2],
        jobs: 2,
        end_s: Some(0.002),
        only: vec!["fig2-motile-strong".into(), "fig3-motile-weak".into()],
        ..Default::default()
    };
    let r = reproduce::run(out.path(), &opts, &|_, _, _| {}).unwrap();
    assert_eq!(r.len(), 4);
    assert_eq!(
        r.iter().map(|x| (x.preset, x.seed)).collect::<Vec<_>>(),
        [
            ("fig2-motile-strong", 1),
            ("fig2-motile-strong", 2),
            ("fig3-motile-weak", 1),
            ("fig3-motile-weak", 2)
        ]
    );
    for x in &r {
        assert_eq!(x.steps, 1600, "{} seed {}", x.preset, x.seed);
        // The seven initial cells of §4.1 are in the channel; the time
        // measurements beyond the run's end are undefined, not made up.
        assert!(x.get("cells_end") >= 7.0);
        assert!(x.get("wall_linked_at_0.547s").is_nan());
        assert!(x.wall_s > 0.0);
    }
    // Different seeds are different runs (tumbles, orientations).
    assert_ne!(
        std::fs::read(out.path().join("fig2-motile-strong/seed1/cells.csv")).unwrap(),
        std::fs::read(out.path().join("fig2-motile-strong/seed2/cells.csv")).unwrap()
    );
    // A rerun reuses the complete runs: their files are untouched.
    let summary = out.path().join("fig3-motile-weak/seed2/summary.json");
    let before = std::fs::read(&summary).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let modified = std::fs::metadata(&summary).unwrap().modified().unwrap();
    let again = reproduce::run(out.path(), &opts, &|_, _, _| {}).unwrap();
    assert_eq!(std::fs::read(&summary).unwrap(), before);
    assert_eq!(
        std::fs::metadata(&summary).unwrap().modified().unwrap(),
        modified
    );
    assert_eq!(again.len(), 4);
    assert_eq!(again[3].get("links_formed"), r[3].get("links_formed"));
    // A different scenario in the same place is refused, not deleted.
    let other = Options {
        end_s: Some(0.003),
        ..opts.clone()
    };
    let e = reproduce::run(out.path(), &other, &|_, _, _| {}).unwrap_err();
    assert!(e.to_string().contains("not a run of this scenario"), "{e}");
    assert_eq!(std::fs::read(&summary).unwrap(), before);
    // The report: the checks, a table per experiment with a row per seed.
    let md = reproduce::markdown(&r, "test machine", Some(0.002), None, None, None);
    assert!(md.contains("shortened to 0.002 s"));
    assert!(md.contains("(128×64, Δt = 1.25e-6 s, **shortened"), "{md}");
    assert!(md.contains("## Fig. 2 (§4.1.1) — `fig2-motile-strong`"));
    assert!(md.contains("## Fig. 3 (§4.1.2) — `fig3-motile-weak`"));
    assert_eq!(md.matches("| mean ± sd |").count(), 2);
    assert!(md.contains("strong links occlude the channel"));
}

/// Fig. 2, seed 1, its first 2 ms, one run at a time.
fn fig2_seed1_for_2ms() -> Options {
    Options {
        seeds: vec![1],
        jobs: 1,
        end_s: Some(0.002),
        only: vec!["fig2-motile-strong".into()],
        ..Default::default()
    }
}

/// The report states the grid and step the runs had, not the presets':
/// `--set time.dt_s=…` used to leave "Δt = 1.25e-6 s" in its first line.
#[test]
fn the_report_names_the_step_that_was_set() {
    let out = tempfile::tempdir().unwrap();
    let opts = Options {
        sets: vec![
            "time.integrator=\"semi-implicit\"".into(),
            "time.dt_s=2.5e-5".into(),
            "domain.nx=64".into(),
            "domain.ny=32".into(),
        ],
        ..fig2_seed1_for_2ms()
    };
    let r = reproduce::run(out.path(), &opts, &|_, _, _| {}).unwrap();
    assert_eq!(r[0].steps, 80);
    let md = reproduce::markdown(&r, "test machine", Some(0.002), None, None, None);
    assert!(md.contains("(64×32, Δt = 2.5e-5 s, **shortened"), "{md}");
    assert!(!md.contains("1.25e-6"), "{md}");
}

#[test]
fn an_unknown_experiment_is_refused() {
    let out = tempfile::tempdir().unwrap();
    let opts = Options {
        only: vec!["fig9-nothing".into()],
        ..Default::default()
    };
    let e = reproduce::run(out.path(), &opts, &|_, _, _| {}).unwrap_err();
    assert!(e.to_string().contains("fig9-nothing"), "{e}");
}

/// `reproduce --versus`: the same experiments under a second setting, the
/// findings side by side, and the cells' area drift of each — smaller with
/// the divergence-free scheme than with the standard one already over the
/// first 2 ms of Fig. 2 (+0.04 % against 0.00 %).
#[test]
fn versus_report_sets_two_schemes_side_by_side() {
    let out = tempfile::tempdir().unwrap();
    let base = fig2_seed1_for_2ms();
    let versus = vec!["fluid.scheme=divergence-free".to_string()];
    let other = Options {
        sets: versus.clone(),
        ..base.clone()
    };
    let a = reproduce::run(&out.path().join("base"), &base, &|_, _, _| {}).unwrap();
    let b = reproduce::run(&out.path().join("versus"), &other, &|_, _, _| {}).unwrap();
    let text = std::fs::read_to_string(
        out.path()
            .join("versus/fig2-motile-strong/seed1/scenario.toml"),
    )
    .unwrap();
    assert!(text.contains("scheme = \"divergence-free\""), "{text}");
    let (da, db) = (a[0].get("area_drift_worst"), b[0].get("area_drift_worst"));
    assert!(da.is_finite() && db.is_finite(), "{da} {db}");
    assert!(
        db.abs() < da.abs(),
        "divergence-free {db} against standard {da}"
    );
    let md = reproduce::versus_markdown(&a, &b, &[], &versus, "test machine", Some(0.002));
    assert!(md.contains("| fig2-motile-strong | 1 |"), "{md}");
    assert!(md.contains("`fluid.scheme=divergence-free`"), "{md}");
    // Fig. 2 alone checks no finding: a sentence says so, not an empty table.
    assert!(
        md.contains("None of the paper's findings can be checked"),
        "{md}"
    );
    assert!(!md.contains("| finding | base |"), "{md}");
    // One seed a side: the outcomes are summarised, and the permutation
    // p-value of one run against one is 1 (both labellings as extreme).
    assert!(md.contains("## Outcomes over the seeds"), "{md}");
    let flux = md
        .lines()
        .find(|l| l.starts_with("| fig2-motile-strong | flux end / start |"))
        .unwrap_or_else(|| panic!("{md}"));
    assert!(flux.ends_with("| 1.000 |"), "{flux}");
}
