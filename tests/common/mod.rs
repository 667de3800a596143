//! Helpers shared by the tests that drive the `biofilm-ib` binary.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_biofilm-ib"))
}

/// Runs the binary with `args`; panics with its stderr unless it exits with
/// `code`; returns the output.
pub fn run_code(args: &[&str], code: i32) -> Output {
    let out = bin().args(args).output().expect("binary runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "args {args:?}: stderr {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    out
}

/// Runs the binary and checks the exit code and that stderr contains every
/// needle; returns stderr.
pub fn run_expect(args: &[&str], code: i32, needles: &[&str]) -> String {
    let out = run_code(args, code);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    for n in needles {
        assert!(err.contains(n), "args {args:?}: `{n}` not in {err}");
    }
    err
}

/// Every file under `dir` (relative path → bytes).
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Parsed `summary.json` of a run.
pub fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The step (first column) of the last row of a run's CSV text.
#[allow(dead_code)]
pub fn last_row_step(csv: &str) -> u64 {
    csv.lines()
        .last()
        .and_then(|l| l.split(',').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no step in the last row of {:?}", csv.lines().last()))
}

/// Runs `preset` with `sets` (`KEY=VALUE`) to 0.02 s in one go, and to
/// 0.01 s then resumed to 0.02 s; asserts that cells.csv, diagnostics.csv,
/// events.csv and checkpoint.json are the same bytes; returns the whole
/// run's events.csv.
pub fn assert_resume_is_bit_for_bit(preset: &str, sets: &[&str]) -> String {
    let d = tempfile::tempdir().unwrap();
    let run = |out: &Path, end: &str| {
        let out = out.to_str().unwrap();
        let mut args = vec!["run", preset, "--out", out, "--quiet", "--end-s", end];
        for s in sets {
            args.extend(["--set", s]);
        }
        run_code(&args, 0);
    };
    let (full, half) = (d.path().join("full"), d.path().join("half"));
    run(&full, "0.02");
    run(&half, "0.01");
    run_code(
        &[
            "resume",
            half.to_str().unwrap(),
            "--quiet",
            "--end-s",
            "0.02",
        ],
        0,
    );
    for f in [
        "cells.csv",
        "diagnostics.csv",
        "events.csv",
        "checkpoint.json",
    ] {
        let a = std::fs::read_to_string(full.join(f)).unwrap();
        let b = std::fs::read_to_string(half.join(f)).unwrap();
        assert!(a == b, "{f} differs after resume");
    }
    std::fs::read_to_string(full.join("events.csv")).unwrap()
}
