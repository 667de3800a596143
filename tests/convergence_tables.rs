//! The Appendix convergence study, shortened: the paper's four grids
//! (64×32 … 512×256, Δt halved on the finest) but 3 comparison times 40
//! coarse steps apart instead of 8 times 1250 steps apart (about 2 s in
//! release), with an insertion attempt every 40 coarse steps so that the
//! insertion events can be compared across grids. Checks that Tables I and
//! II are finite and fall under refinement, that the table files have the
//! expected rows, and that bad study options are refused with exit code 2.
mod common;
use biofilm_ib::studies::convergence::{run_study, write_tables, Options};

const STEPS: u64 = 40;
const SNAPSHOTS: usize = 3;

fn short() -> Options {
    Options {
        interval_steps: STEPS,
        snapshots: SNAPSHOTS,
        // An insertion attempt at every comparison time but the last
        // (attempts run at the start of a step, and the run stops at the
        // last comparison time): two attempts, the same draws on every grid.
        sets: vec!["inflow.interval_s=5e-5".into()],
        ..Default::default()
    }
}

#[test]
fn shortened_study_converges_and_writes_the_tables() {
    let d = tempfile::tempdir().unwrap();
    let study = run_study(&short(), d.path()).unwrap();
    assert_eq!(study.runs.len(), 4);
    let fine = study.runs.last().unwrap();
    assert_eq!(fine.dt_s, 6.25e-7, "Δt halved on the finest grid");
    assert_eq!(fine.steps, 2 * STEPS * SNAPSHOTS as u64);
    assert_eq!(
        study.runs.iter().map(|r| r.ring_points).collect::<Vec<_>>(),
        [6, 12, 24, 48],
        "ring points follow the grid"
    );
    for r in &study.runs {
        assert_eq!(
            r.velocity.len(),
            SNAPSHOTS,
            "{:?}: one field per time",
            r.grid
        );
        assert_eq!(r.times_s, fine.times_s, "{:?}: the same times", r.grid);
    }

    let t1 = study.table1();
    for (norm, rows) in [("L1", &t1.l1), ("L2", &t1.l2)] {
        for (g, row) in rows.iter().enumerate() {
            for (k, &e) in row.iter().enumerate() {
                assert!(e.is_finite() && e > 0.0, "{norm} grid {g} t{k}: {e}");
                // Relative errors of a converging field are well below 1;
                // the shortened run's coarsest grid measures 0.25–0.39.
                assert!(e < 0.6, "{norm} grid {g} t{k}: {e}");
            }
        }
        // rows[0] = 64×32 (C), rows[1] = 128×64 (B), rows[2] = 256×128 (A).
        // First order predicts A/B = 1/3 and B/C = 3/7 (errors ∝ h − h_f);
        // the short run measures 0.32–0.37 and 0.42–0.49 (L1), 0.40–0.44
        // and 0.51–0.61 (L2). The bound 0.75 leaves room for the start-up
        // transient while failing any loss of convergence (a ratio near 1).
        for k in 0..SNAPSHOTS {
            for g in 1..rows.len() {
                let ratio = rows[g][k] / rows[g - 1][k];
                assert!(ratio < 0.75, "{norm} t{k}: ratio {ratio} of grid {g}");
            }
        }
    }

    let t2 = study.table2();
    assert_eq!(t2.ids.len(), 9 + 2, "the nine cells and two insertions");
    for g in 1..t2.mean.len() {
        assert!(t2.mean[g].is_finite() && t2.mean[g] > 0.0);
        // Measured 0.53 (A/B) and 0.73 (B/C) at this length; < 1 is the
        // property asked for (finer grids closer to the reference).
        assert!(
            t2.mean[g] < t2.mean[g - 1],
            "centroid errors {:?} do not fall",
            t2.mean
        );
    }
    // The same insertions on every grid (the insertion stream is keyed by
    // purpose, not by grid), and there were some.
    assert!(study.insertions_identical(), "insertions differ");
    assert_eq!(fine.inserted.len(), 2, "{:?}", fine.inserted);

    let out = d.path().join("tables");
    let md = write_tables(&study, &out, "test machine").unwrap();
    let t1csv = std::fs::read_to_string(out.join("table1.csv")).unwrap();
    let lines: Vec<&str> = t1csv.lines().collect();
    assert_eq!(lines[0], "source,row,norm,k,time_s,value");
    let measured = lines.iter().filter(|l| l.starts_with("measured,")).count();
    let paper = lines.iter().filter(|l| l.starts_with("paper,")).count();
    // (A, B, C, A/B, B/C) × (L1, L2) × times; the paper: 5 L1 rows × 8.
    assert_eq!(measured, 5 * 2 * SNAPSHOTS);
    assert_eq!(paper, 5 * 8);
    for row in ["A", "B", "C", "A/B", "B/C"] {
        assert!(t1csv.contains(&format!("measured,{row},L1,1,")), "{row}");
        assert!(t1csv.contains(&format!("measured,{row},L2,{SNAPSHOTS},")));
    }
    let t2csv = std::fs::read_to_string(out.join("table2.csv")).unwrap();
    let rows: Vec<&str> = t2csv.lines().collect();
    assert_eq!(rows[0], "source,row,compared,n_cells,value");
    assert_eq!(rows.len(), 1 + 5 + 5);
    assert!(rows[1].starts_with("measured,A,256x128 vs 512x256,11,"));
    assert!(t2csv.contains("paper,C,64x32 vs 512x256,9,0.596"));
    assert!(md.contains("## Table I") && md.contains("## Table II"));
    assert_eq!(
        std::fs::read_to_string(out.join("convergence.md")).unwrap(),
        md
    );
    // Every grid's run files are kept.
    for g in ["64x32", "128x64", "256x128", "512x256"] {
        assert!(d.path().join(g).join("events.csv").exists(), "{g}");
    }
}

fn cli(args: &[&str]) -> (Option<i32>, String) {
    let out = common::bin().args(args).output().expect("binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_study_options_exit_with_code_2() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("o");
    let o = o.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--grid", "64x32", "--grid", "100x50"],
            "each grid must refine",
        ),
        (vec!["--grid", "64x32"], "at least two grids"),
        (vec!["--grid", "64by32"], "--grid 64by32"),
        (vec!["--steps", "0"], "--steps"),
        (vec!["--set", "time.dt_s=-1"], "time.dt_s"),
        (vec!["--set", "cells.no_such_key=1"], "no_such_key"),
        (
            vec!["--fixed-point-constants", "2"],
            "--fixed-point-constants",
        ),
    ] {
        let mut a = vec!["convergence", "--out", o];
        a.extend(args.iter().copied());
        let (code, err) = cli(&a);
        assert_eq!(code, Some(2), "{a:?}: {err}");
        assert!(err.contains(needle), "{a:?}: `{needle}` not in {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
