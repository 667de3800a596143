//! What cannot run is refused before it starts, with a message naming the
//! key, the value and why (issue 17): a grid too large for the machine's
//! memory, cells whose rings overlap, an empty scenario file, a run shorter
//! than one step (cells within the capture distance are accepted, with a
//! line saying they link at once); and messages that name the option the user gave.
mod common;
use common::{bin, run_expect};

#[test]
fn a_grid_larger_than_the_memory_is_refused_before_allocating() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    let big = [
        "run",
        "channel-flow",
        "--out",
        o,
        "--set",
        "domain.nx=16384",
        "--set",
        "domain.ny=16384",
        "--set",
        "fluid.delta_spreading=\"grid-kernel\"",
    ];
    // a machine of 8 GiB: the 16384² grid needs about 50 GiB
    let start = std::time::Instant::now();
    let out_ = bin()
        .args(big)
        .env("BIOFILM_MEMORY_BYTES", (8u64 << 30).to_string())
        .output()
        .unwrap();
    let secs = start.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out_.stderr);
    assert_eq!(out_.status.code(), Some(2), "{err}");
    for needle in [
        "domain.nx",
        "16384",
        "needs about 50.",
        "8.0 GiB is available",
    ] {
        assert!(err.contains(needle), "`{needle}` not in {err}");
    }
    assert!(secs < 5.0, "refused after {secs:.1} s: it allocated first");
    assert!(!out.exists(), "nothing written");
    // on this machine itself, when it has less than the estimate
    let need = 10u64 * (1 << 20) + 16384 * 16384 * 200;
    if biofilm_ib::scenario::memory::available_bytes().is_some_and(|a| a < need) {
        run_expect(&big, 2, &["needs about", "available"]);
        assert!(!out.exists());
    }
    // most of the memory: a warning, and the run goes ahead
    let small = bin()
        .args(["run", "channel-flow", "--out", o, "--steps", "2", "--quiet"])
        .env("BIOFILM_MEMORY_BYTES", (20u64 << 20).to_string())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&small.stderr);
    assert!(small.status.success(), "{err}");
    assert!(
        err.contains("needs about 11.6 MiB of the 20.0 MiB"),
        "{err}"
    );
}

#[test]
fn the_memory_estimate_is_above_the_measured_peak() {
    // the estimate against the peak resident size of a real run, on a grid
    // the constants were not measured on
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let sc = biofilm_ib::scenario::Scenario::load(
        "fig6-chemotaxis-upper-wall",
        &["domain.nx=768".into(), "domain.ny=384".into()],
    )
    .unwrap();
    let est = biofilm_ib::scenario::memory::estimate_bytes(&sc);
    let r = std::process::Command::new("/usr/bin/time")
        .args(["-f", "%M"])
        .arg(env!("CARGO_BIN_EXE_biofilm-ib"))
        .args([
            "run",
            "fig6-chemotaxis-upper-wall",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--steps",
            "3",
            "--set",
            "domain.nx=768",
            "--set",
            "domain.ny=384",
        ])
        .output();
    let Ok(r) = r else {
        eprintln!("no /usr/bin/time here: the comparison is skipped");
        return;
    };
    let err = String::from_utf8_lossy(&r.stderr);
    let Some(kb) = err
        .lines()
        .last()
        .and_then(|l| l.trim().parse::<u64>().ok())
    else {
        eprintln!("/usr/bin/time gave no peak: {err}");
        return;
    };
    let peak = kb * 1024;
    assert!(
        est >= peak && est < 2 * peak,
        "estimate {est} B against the measured peak {peak} B"
    );
}

#[test]
fn overlapping_cells_are_refused_and_close_ones_warned() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("o");
    let o = o.to_str().unwrap();
    for cells in [
        // the same centre
        "initial_cells=[{center_um=[40.0, 20.0]}, {center_um=[40.0, 20.0]}]",
        // rings of radius 0.5 µm, centres 0.8 µm apart
        "initial_cells=[{center_um=[40.0, 20.0]}, {center_um=[40.8, 20.0]}]",
        // across the periodic boundary, 0.4 µm apart
        "initial_cells=[{center_um=[0.2, 20.0]}, {center_um=[79.8, 20.0]}]",
    ] {
        run_expect(
            &[
                "run",
                "channel-flow",
                "--out",
                o,
                "--steps",
                "2",
                "--set",
                cells,
            ],
            2,
            &["initial_cells[1].center_um", "overlaps", "initial_cells[0]"],
        );
    }
    assert!(!std::path::Path::new(o).exists());
    // 1.5 µm apart is not overlapping is not overlapping
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--steps",
            "2",
            "--quiet",
            "--set",
            "initial_cells=[{center_um=[40.0, 20.0]}, {center_um=[41.5, 20.0]}]",
        ],
        0,
        &[],
    );
    std::fs::remove_dir_all(o).unwrap();
    // 2.5 µm apart: no overlap, but within the 3.6 µm capture distance
    run_expect(
        &[
            "run",
            "fig2-motile-strong",
            "--out",
            o,
            "--steps",
            "2",
            "--set",
            "inflow.enabled=false",
            "--set",
            "initial_cells=[{center_um=[40.0, 20.0]}, {center_um=[42.5, 20.0]}]",
        ],
        0,
        &["1 pair of initial cells", "link at the first link update"],
    );
}

#[test]
fn an_empty_scenario_file_and_a_run_shorter_than_a_step_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("o");
    let o = o.to_str().unwrap();
    let empty = d.path().join("empty.toml");
    std::fs::write(&empty, "# nothing yet\n\n").unwrap();
    run_expect(
        &["run", empty.to_str().unwrap(), "--out", o],
        2,
        &["empty.toml", "sets no key"],
    );
    run_expect(
        &["run", "channel-flow", "--out", o, "--end-s", "1e-9"],
        2,
        &["time.end_s", "shorter than one time step"],
    );
    run_expect(
        &["run", "channel-flow", "--out", o, "--set", "time.dt_s=1e10"],
        2,
        &["time.end_s", "shorter than one time step"],
    );
    assert!(!std::path::Path::new(o).exists());
}

#[test]
fn messages_name_what_the_user_wrote() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("o");
    let o = o.to_str().unwrap();
    let err = run_expect(
        &["run", "channel-flow", "--out", o, "--end-s", "nan"],
        2,
        &["--end-s NaN", "positive finite time"],
    );
    assert!(!err.contains("string"), "{err}");
    let err = run_expect(
        &["run", "channel-flow", "--out", o, "--steps", "0"],
        2,
        &["--steps 0"],
    );
    assert!(!err.contains("time.end_s"), "{err}");
    run_expect(
        &["run", "channel-flow", "--out", o, "--set", "nx=64"],
        2,
        &["unknown field `nx`", "did you mean `domain.nx`?"],
    );
    run_expect(
        &["resume", o, "--end-s=-1"],
        2,
        &["--end-s -1", "positive finite time"],
    );
    // the stability warning once per mechanism, not once per wall
    let err = run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--quiet",
            "--steps",
            "1",
            "--set",
            "time.dt_s=1e-4",
        ],
        0,
        &["wall tethers"],
    );
    assert_eq!(err.matches("wall tethers").count(), 1, "{err}");
    // plural and times to the precision of Δt
    let err = run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            &format!("{o}2"),
            "--steps",
            "120",
            "--set",
            "initial_cells=[{center_um=[40.0, 20.0]}]",
        ],
        0,
        &[
            "120 steps to t = 0.00015 s, 1 cell, 2 walls",
            "done: t = 0.00015 s",
        ],
    );
    assert!(!err.contains("1 cells"), "{err}");
}
