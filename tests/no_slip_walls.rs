//! The walls held by their no-slip condition (`time.walls = "no-slip"`,
//! `model::no_slip`): the fluid at the walls' points is at rest to
//! round-off after every step, the channel's steady state is the tethered
//! walls' one, a resumed run is the uninterrupted one bit for bit, and
//! walls the solve cannot take are refused by key.

mod common;

use biofilm_ib::model::Model;
use biofilm_ib::scenario::Scenario;
use biofilm_ib::studies::integrators as si;

fn semi(dt: f64, walls: &str) -> Vec<String> {
    vec![
        format!("time.dt_s={dt:e}"),
        "time.integrator=\"semi-implicit\"".to_string(),
        format!("time.walls=\"{walls}\""),
    ]
}

/// Fig. 2 at 20× the paper's Δt for 0.015 s (cells swimming, linking and
/// entering): with no-slip walls the fluid's speed at every wall point
/// after the last step is round-off (measured 6.5e-16 cm/s, 6.5e-15 of the
/// channel's 1000 µm/s); the bound, 1e-9 of it, leaves room for round-off
/// through the inverse, whose smallest eigenvalue kept is 5e-8 of the
/// largest. The points never leave their anchors. The tethered walls at
/// the same step slip by 4.0e-4 cm/s, so the bound tells the two apart.
#[test]
fn no_slip_walls_leave_the_fluid_at_rest_at_their_points() {
    let run = |walls: &str| {
        let mut sets = semi(2.5e-5, walls);
        sets.push("time.end_s=0.015".into());
        let sc = Scenario::load("fig2-motile-strong", &sets).unwrap();
        let mut m = Model::from_scenario(&sc).unwrap();
        for _ in 0..sc.end_step() {
            m.step().unwrap();
        }
        let off_anchor = m
            .state
            .walls
            .iter()
            .flat_map(|w| w.points.iter().zip(&w.anchors))
            .map(|(p, a)| (p[0] - a[0]).hypot(p[1] - a[1]))
            .fold(0.0, f64::max);
        (m.wall_slip(), off_anchor, m.state.cells.len())
    };
    let u_channel = 0.1; // cm/s
    let (slip, off, cells) = run("no-slip");
    let (slip_t, off_t, _) = run("tethered");
    eprintln!(
        "slip no-slip {slip:.3e} cm/s, tethered {slip_t:.3e} cm/s; off anchor {off:.3e}, {off_t:.3e} cm; {cells} cells"
    );
    assert!(cells > 7, "cells entered");
    assert!(
        slip < 1e-9 * u_channel,
        "no-slip walls slip by {slip:e} cm/s"
    );
    assert_eq!(off, 0.0, "no-slip wall points moved by {off:e} cm");
    assert!(
        slip_t > 1e3 * slip,
        "the tethered walls slip by {slip_t:e} cm/s, not much more than the no-slip ones"
    );
    assert!(off_t > 0.0);
}

/// Walls given along −x (the upper wall's vertices reversed, then both):
/// one grid spacing is then `−p` points, and the block-circulant solve
/// must walk them the other way. Fig. 2 at 20× for 0.005 s (200 steps,
/// the seven initial cells linking): the fluid at the wall points stays at
/// rest to the bound of the first test (1e-9 of the channel's 0.1 cm/s),
/// as along +x (measured 6.4e-16 and 6.2e-16 cm/s). With the index step's
/// sign taken as +p for a −x wall (checked by breaking it) the run blows
/// up within the 200 steps.
#[test]
fn no_slip_walls_given_along_minus_x_hold_too() {
    let lower = "{vertices_um=[[0.0, 10.0], [80.0, 10.0]], substrate=\"insulated\"}";
    let lower_rev = "{vertices_um=[[80.0, 10.0], [0.0, 10.0]], substrate=\"insulated\"}";
    let upper_rev = "{vertices_um=[[80.0, 30.0], [0.0, 30.0]], substrate=\"insulated\"}";
    for (lo, what) in [(lower, "upper reversed"), (lower_rev, "both reversed")] {
        let mut sets = semi(2.5e-5, "no-slip");
        sets.push("time.end_s=0.005".into());
        sets.push(format!("walls=[{lo}, {upper_rev}]"));
        let sc = Scenario::load("fig2-motile-strong", &sets).unwrap();
        let w = &sc.walls;
        assert!(w[1].vertices_um[0][0] > w[1].vertices_um[1][0], "{what}");
        let mut m = Model::from_scenario(&sc).unwrap();
        for _ in 0..sc.end_step() {
            m.step().unwrap();
        }
        let slip = m.wall_slip();
        eprintln!(
            "{what}: slip {slip:.3e} cm/s, {} cells",
            m.state.cells.len()
        );
        assert!(slip < 1e-9 * 0.1, "{what}: the walls slip by {slip:e} cm/s");
    }
}

/// The empty channel at 20× the paper's Δt: with no-slip walls the flow
/// reaches the explicit run's plane Poiseuille maximum (999.98059 µm/s at
/// 128×64) to 7e-13 (measured); bound 1e-9. At steady state both walls
/// hold the fluid still at their points, so the two maxima differ only by
/// where the tethered points sit, a round-off's worth in the empty channel.
#[test]
fn no_slip_channel_flow_reaches_the_explicit_steady_state() {
    let (u_ex, _) = si::channel_u_max(&[], None).unwrap();
    let (u_ns, wall) = si::channel_u_max(&["time.walls=\"no-slip\"".into()], Some(2.5e-5)).unwrap();
    eprintln!("u_max explicit {u_ex} µm/s, no-slip {u_ns} µm/s, wall {wall} µm");
    assert!(
        ((u_ns - u_ex) / u_ex).abs() < 1e-9,
        "u_max {u_ns} µm/s against explicit {u_ex} µm/s"
    );
    assert_eq!(wall, 0.0, "no-slip walls stay on their anchors");
}

/// A no-slip run resumed from its checkpoint is the uninterrupted run, bit
/// for bit: the multiplier is solved afresh each step from the state, and
/// the symbols are measured from the parameters alone.
#[test]
fn no_slip_resume_is_bit_for_bit() {
    let ev = common::assert_resume_is_bit_for_bit(
        "fig2-motile-strong",
        &[
            "time.dt_s=2.5e-5",
            "time.integrator=\"semi-implicit\"",
            "time.walls=\"no-slip\"",
            "output.interval_s=2.5e-4",
        ],
    );
    assert!(ev.contains("link_formed"), "the run formed links");
}

/// `time.walls = "no-slip"` needs the semi-implicit integrator, and walls
/// straight along x with a whole number of points per grid spacing (the
/// expansion's are not): each refused by key, with the reason.
#[test]
fn no_slip_walls_refused_where_they_cannot_hold() {
    let explicit = Scenario::load("fig2-motile-strong", &["time.walls=\"no-slip\"".into()])
        .and_then(|sc| Model::from_scenario(&sc).map(|_| ()));
    let e = explicit
        .expect_err("explicit with no-slip walls")
        .to_string();
    assert!(
        e.contains("time.walls") && e.contains("semi-implicit"),
        "{e}"
    );

    let sc = Scenario::load("fig7-expansion", &semi(2.5e-5, "no-slip")).unwrap();
    let e = Model::from_scenario(&sc)
        .expect_err("expansion walls")
        .to_string();
    assert!(e.contains("time.walls") && e.contains("wall 0"), "{e}");

    let odd = [
        semi(2.5e-5, "no-slip"),
        vec!["walls=[{vertices_um=[[0.0, 10.0], [80.0, 10.0]], points=301}]".into()],
    ]
    .concat();
    let e = Scenario::load("fig2-motile-strong", &odd)
        .and_then(|sc| Model::from_scenario(&sc).map(|_| ()))
        .expect_err("301 points on 128 columns")
        .to_string();
    assert!(e.contains("whole number of points per grid spacing"), "{e}");
}
