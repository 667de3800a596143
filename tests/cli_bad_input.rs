//! Bad input stops with exit code 2 and a message naming the key and value;
//! a blow-up stops with a message saying when and where and keeps the
//! outputs written so far (DEVELOPERS.md, issue 2).
mod common;
use common::{bin, run_expect};
use std::process::Command;

#[test]
fn bad_values_name_key_and_value() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "time.dt_s=-1e-6",
        ],
        2,
        &["time.dt_s", "-0.000001", "positive"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "fluid.viscosity_g_cm_s=0",
        ],
        2,
        &["fluid.viscosity_g_cm_s", "0"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "inflow.draws_per_attempt=0",
        ],
        2,
        &["inflow.draws_per_attempt", "0", "1 to 1000"],
    );
    for t in ["0", "9"] {
        run_expect(
            &["run", "channel-flow", "--out", o, "--threads", t],
            2,
            &["--threads", t, "1 to 8"],
        );
        assert!(!out.exists(), "no output for a bad --threads");
    }
    run_expect(
        &["run", "channel-flow", "--out", o, "--set", "domain.nx=0"],
        2,
        &["domain.nx", "0"],
    );
    run_expect(
        &["run", "channel-flow", "--out", o, "--set", "domain.ny=-4"],
        2,
        &["ny"],
    );
    run_expect(
        &["run", "channel-flow", "--out", o, "--set", "domain.nxx=64"],
        2,
        &["unknown field `nxx`", "did you mean `nx`?"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "initial_cells=[{center_um=[90.0, 20.0]}]",
        ],
        2,
        &["initial_cells[0].center_um", "[90, 20]", "outside the box"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "walls=[{vertices_um=[[0.0, 10.0], [85.0, 10.0]]}]",
        ],
        2,
        &["walls[0].vertices_um", "[85, 10]", "outside the box"],
    );
    run_expect(
        &["run", "no-such-preset", "--out", o],
        2,
        &["unknown preset `no-such-preset`"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--seed",
            "18446744073709551615",
        ],
        2,
        &["--seed", "at most"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "walls=[{vertices_um=[[10.0, 10.0], [10.0, 10.0]]}]",
        ],
        2,
        &["walls[0].vertices_um", "zero length"],
    );
    run_expect(&["bench", "--steps", "0", "--grid", "16x8"], 0, &[]);
    // a time step beyond the stability estimate: error with --strict …
    run_expect(
        &[
            "run",
            "fig2-motile-strong",
            "--out",
            o,
            "--strict",
            "--set",
            "time.dt_s=1e-4",
        ],
        2,
        &["time.dt_s", "stability estimate", "--strict"],
    );
    // … a warning without (the run itself then blows up: exit 1, outputs kept)
    let d2 = tempfile::tempdir().unwrap();
    let o2 = d2.path().join("o");
    run_expect(
        &[
            "run",
            "fig2-motile-strong",
            "--out",
            o2.to_str().unwrap(),
            "--quiet",
            "--steps",
            "50",
            "--set",
            "time.dt_s=1e-4",
        ],
        1,
        &["stability estimate", "blew up"],
    );
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            o,
            "--set",
            "motility.chemotaxis=\"substrate\"",
        ],
        2,
        &["motility.chemotaxis", "substrate.enabled"],
    );
}

#[test]
fn malformed_and_unknown_keys_in_files_give_line_and_column() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("bad.toml");
    std::fs::write(&f, "[domain]\nnx = 64\nbogus_key = 1\n").unwrap();
    let o = d.path().join("o");
    run_expect(
        &["run", f.to_str().unwrap(), "--out", o.to_str().unwrap()],
        2,
        &["line 3", "unknown field `bogus_key`"],
    );
    std::fs::write(&f, "[domain\nnx = 64\n").unwrap();
    run_expect(
        &["run", f.to_str().unwrap(), "--out", o.to_str().unwrap()],
        2,
        &["line 1"],
    );
    std::fs::write(&f, "[time]\nend_s = \"fast\"\n").unwrap();
    run_expect(
        &["run", f.to_str().unwrap(), "--out", o.to_str().unwrap()],
        2,
        &["line 2", "invalid type"],
    );
    // The step takes a number or "auto", and says so.
    std::fs::write(&f, "[time]\ndt_s = \"fast\"\n").unwrap();
    run_expect(
        &["run", f.to_str().unwrap(), "--out", o.to_str().unwrap()],
        2,
        &["line 2", "time.dt_s = \"fast\"", "\"auto\""],
    );
}

#[test]
fn a_blow_up_says_when_and_where_and_keeps_outputs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    // Wall tethers 1000× too stiff for Δt: the explicit coupling is unstable.
    let args = [
        "run",
        "channel-flow",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "walls=[{vertices_um=[[0.0, 10.0], [80.0, 10.0]], tether_modulus_dyn_per_cm3=3.2e12}]",
        "--set",
        "output.interval_s=1.25e-6",
        "--end-s",
        "0.001",
    ];
    run_expect(&args, 1, &["blew up at step", "t = ", "µm"]);
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    let lines: Vec<&str> = diag.lines().collect();
    assert!(lines.len() >= 2, "rows written before the blow-up are kept");
    let columns = lines[0].split(',').count();
    assert_eq!(
        columns, 17,
        "the columns of SPEC §9 and the two shape columns"
    );
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), columns, "complete row: {l}");
        assert!(
            !l.contains("NaN") && !l.contains("inf"),
            "only valid rows: {l}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "blew_up");
    assert!(summary["message"].as_str().unwrap().contains("step"));
}

#[test]
fn a_run_writes_the_outputs_of_spec_9() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    let st = bin()
        .args([
            "run",
            "channel-flow",
            "--out",
            o,
            "--quiet",
            "--steps",
            "40",
            "--set",
            "output.interval_s=1.25e-5",
        ])
        .set_set_initial_cell()
        .status()
        .unwrap();
    assert!(st.success());
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    assert!(diag.starts_with("step,time_s,n_cells,n_motile,n_wall_linked,n_cc_links,n_cw_links,links_formed,links_broken,cells_inserted,cells_removed,max_speed_um_s,flow_rate_um2_s,mean_substrate,min_substrate,mean_aspect_ratio,mean_cell_area_um2\n"));
    assert_eq!(
        diag.lines().count(),
        1 + 5,
        "rows at steps 0, 10, 20, 30, 40"
    );
    let cells = std::fs::read_to_string(out.join("cells.csv")).unwrap();
    assert!(cells.starts_with("step,time_s,id,x_um,y_um,motile,n_links,wall_links\n"));
    assert_eq!(cells.lines().count(), 1 + 5, "one cell, five rows");
    let resolved = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    let sc = biofilm_ib::scenario::Scenario::from_toml(&resolved, "resolved", &[])
        .expect("resolved scenario re-reads");
    assert_eq!(
        sc.end_step(),
        40,
        "--steps is written into time.end_s: the file reruns this run"
    );
    assert_eq!(sc.fluid.channel_point_um, Some([40.0, 20.0]));
    assert_eq!(sc.cells.points, 12, "the ring points used are written");
    assert!(
        resolved.contains("points = 0 # automatic: 256 points on this grid"),
        "a wall's automatic count stays automatic, the count used beside it"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["steps"], 40);
    assert_eq!(
        summary["ring_points"], 12,
        "the paper's 12 points at 128×64"
    );
    assert_eq!(
        summary["wall_points"][0], 256,
        "the paper's 256 points per wall"
    );
}

trait SetCell {
    fn set_set_initial_cell(&mut self) -> &mut Self;
}
impl SetCell for Command {
    fn set_set_initial_cell(&mut self) -> &mut Self {
        self.args(["--set", "initial_cells=[{center_um=[40.0, 20.0]}]"])
    }
}

#[test]
fn output_directory_rules() {
    let d = tempfile::tempdir().unwrap();
    let full = d.path().join("full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("something"), "x").unwrap();
    let f = full.to_str().unwrap();
    run_expect(
        &["run", "channel-flow", "--out", f, "--steps", "2"],
        2,
        &["not empty", "--force"],
    );
    let ok = bin()
        .args([
            "run",
            "channel-flow",
            "--out",
            f,
            "--steps",
            "2",
            "--quiet",
            "--force",
        ])
        .status()
        .unwrap();
    assert!(ok.success(), "--force writes into it");
    // an output directory that cannot be created: its parent is a file
    let bad = full.join("something").join("sub");
    run_expect(
        &[
            "run",
            "channel-flow",
            "--out",
            bad.to_str().unwrap(),
            "--steps",
            "2",
        ],
        2,
        &["cannot write the output directory"],
    );
}

#[test]
fn show_prints_the_resolved_scenario() {
    let out = bin().args(["show", "fig2-motile-strong"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let sc = biofilm_ib::scenario::Scenario::from_toml(&text, "shown", &[])
        .expect("shown file re-reads");
    assert_eq!(sc.initial_cells.len(), 7);
    assert!(
        text.contains("stiffness_dyn_per_cm2 = 100.0"),
        "defaults and settings filled in"
    );
}
