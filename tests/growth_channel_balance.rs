//! Growth in the channel (issue 20), from the run's own files: biomass
//! produced = Y × substrate consumed, the net fluid source zero to
//! round-off, every division recorded with unique identities, and a run
//! checkpointed and resumed mid-relaxation is the uninterrupted run bit for
//! bit (the source field is part of the state).
use std::path::Path;
mod common;
use common::bin;

fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// `preset` for `relaxations` biological steps on 64×32 (the channel at
/// half resolution keeps the test short), with `extra` settings.
fn run(preset: &str, out: &Path, end_s: &str, extra: &[&str]) {
    let mut args = vec![
        "run",
        preset,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--end-s",
        end_s,
        "--set",
        "domain.nx=64",
        "--set",
        "domain.ny=32",
        "--set",
        "growth.clock.relax_s=0.004",
        "--set",
        "growth.clock.step_min=12",
        "--set",
        "output.interval_s=0.004",
        "--set",
        "output.png_interval_s=1.0",
    ];
    args.extend_from_slice(extra);
    let st = bin().args(&args).status().unwrap();
    assert!(st.success(), "{preset} ran");
}

#[test]
fn biomass_produced_is_yield_times_substrate_consumed() {
    for preset in ["growth-channel", "growth-eps"] {
        let d = tempfile::tempdir().unwrap();
        // 20 biological steps of 12 min: 4 h, several divisions
        run(preset, d.path(), "0.08", &[]);
        let g = rows(&d.path().join("growth.csv"));
        let (a, e) = (&g[0], g.last().unwrap());
        let y = 2e-3; // the presets' growth.yield_coefficient, checked below
        let text = std::fs::read_to_string(d.path().join("scenario.toml")).unwrap();
        assert!(text.contains("yield_coefficient = 0.002"), "the preset's Y");
        let produced = e[5] - a[5] + e[11] - e[18];
        let consumed = e[10];
        assert!(e[12] >= 6.0, "{preset}: divisions {}", e[12]);
        // growth.csv carries 10 significant digits; the bookkeeping itself
        // balances to round-off (≤ 2.1e-10 relative in the growth study)
        assert!(
            (produced - y * consumed).abs() <= 1e-7 * produced,
            "{preset}: produced {produced} against Y × consumed {}",
            y * consumed
        );
        // the net source: round-off of a sum over 2048 nodes
        for r in &g {
            if r[17] > 0.0 {
                assert!(
                    r[16].abs() < 1e-11 * r[17],
                    "net {} of peak {}",
                    r[16],
                    r[17]
                );
            }
        }
        // every division recorded twice (one row per daughter), identities unique
        let ev = std::fs::read_to_string(d.path().join("events.csv")).unwrap();
        let divided = ev.lines().filter(|l| l.contains(",divided,")).count();
        assert_eq!(divided as f64, 2.0 * e[12], "{preset}: division rows");
        let cells = std::fs::read_to_string(d.path().join("cells.csv")).unwrap();
        let last_step = common::last_row_step(&cells).to_string();
        let mut ids: Vec<&str> = cells
            .lines()
            .filter(|l| l.split(',').next() == Some(last_step.as_str()))
            .map(|l| l.split(',').nth(2).unwrap())
            .collect();
        let n = ids.len();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), n, "unique identities");
        assert_eq!(n as f64, e[3], "cells.csv and growth.csv agree");
        if preset == "growth-eps" {
            assert!(e[6] > 0.0, "EPS secreted");
        }
    }
}

#[test]
fn a_growing_run_resumed_mid_relaxation_is_the_same_run() {
    let d = tempfile::tempdir().unwrap();
    let (full, part) = (d.path().join("full"), d.path().join("part"));
    run("growth-channel", &full, "0.04", &[]);
    // 0.0221 s: inside a relaxation, between two source updates
    run("growth-channel", &part, "0.0221", &[]);
    let st = bin()
        .args([
            "resume",
            part.to_str().unwrap(),
            "--quiet",
            "--end-s",
            "0.04",
        ])
        .status()
        .unwrap();
    assert!(st.success());
    for f in ["growth.csv", "cells.csv", "diagnostics.csv", "events.csv"] {
        assert_eq!(
            std::fs::read_to_string(full.join(f)).unwrap(),
            std::fs::read_to_string(part.join(f)).unwrap(),
            "{f} differs after resume"
        );
    }
}
