//! The AVX-512 paths (in-place column and row transforms, the rows of `w`,
//! the kernel weights, the interpolation) change the speed, never the
//! results: the same runs with them and with `BIOFILM_IB_NO_AVX512` set
//! (the portable code and `rustfft` alone) write byte-identical files.
//! On a CPU without AVX-512 both runs take the portable paths and the
//! comparison holds trivially (the test says so).
mod common;
use biofilm_ib::numerics::simd;
use std::path::Path;

fn run(preset: &str, sets: &[&str], dir: &Path, portable: bool) {
    let mut cmd = common::bin();
    cmd.args(["run", preset, "--out"]).arg(dir).arg("--quiet");
    for s in sets {
        cmd.args(["--set", s]);
    }
    if portable {
        cmd.env(simd::NO_AVX512_ENV, "1");
    } else {
        cmd.env_remove(simd::NO_AVX512_ENV);
    }
    let out = cmd.output().expect("run the binary");
    assert!(
        out.status.success(),
        "{preset}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn same_files(preset: &str, sets: &[&str]) {
    if !simd::detected() {
        eprintln!("no AVX-512 here: both runs take the portable paths");
    }
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("avx512"), d.path().join("portable"));
    run(preset, sets, &a, false);
    run(preset, sets, &b, true);
    for f in [
        "diagnostics.csv",
        "cells.csv",
        "events.csv",
        "checkpoint.json",
    ] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{preset}: {f} differs between the AVX-512 and the portable paths"
        );
    }
}

#[test]
fn strong_links_run_is_the_same_with_and_without_avx512() {
    // 128×64 (in-place columns, four-row transforms): 4000 steps with
    // insertions and links forming.
    same_files(
        "fig2-motile-strong",
        &[
            "time.end_s=5e-3",
            "output.interval_s=5e-4",
            "output.checkpoint_interval_s=5e-3",
        ],
    );
}

#[test]
fn chemotaxis_run_is_the_same_with_and_without_avx512() {
    // Substrate and chemotaxis, and a grid whose columns are copied out
    // (ny ≠ 64) while the rest takes the vector paths.
    same_files(
        "fig5-chemotaxis-both-walls",
        &[
            "time.end_s=2e-3",
            "output.interval_s=5e-4",
            "domain.nx=96",
            "domain.ny=48",
        ],
    );
}

/// Steps `fig2-motile-strong` (128×64: every kernel applies) 3000 steps on
/// `backend` in this process and returns the state.
fn state_after(backend: simd::Backend) -> biofilm_ib::model::State {
    let sc = biofilm_ib::scenario::Scenario::load("fig2-motile-strong", &[]).unwrap();
    let mut m = biofilm_ib::model::Model::from_scenario(&sc).unwrap();
    m.set_backend(backend);
    for _ in 0..3000 {
        m.step().unwrap();
    }
    m.state
}

#[test]
fn every_backend_gives_the_same_state_in_one_process() {
    if !simd::detected() {
        eprintln!("no AVX-512 here: every backend is the portable one");
    }
    let portable = state_after(simd::Backend::PORTABLE);
    assert!(!portable.cells.is_empty(), "cells were inserted");
    let all = simd::Backend::avx512();
    assert!(state_after(all) == portable, "AVX-512 against portable");
    for k in simd::Kernel::ALL {
        assert!(
            state_after(all.without(k)) == portable,
            "AVX-512 without {} against portable",
            k.name()
        );
    }
}
