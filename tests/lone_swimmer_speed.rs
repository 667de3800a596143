//! The lone swimmer (SPEC §4, §10): with the calibrated F_s a cell at the
//! channel centre, no background flow, no tumbling, swims 70 µm/s ± 10 %
//! along its axis, averaged over whole flagellar periods, at 128×64.
use biofilm_ib::scenario::SWIM_FORCE;
use biofilm_ib::studies::validation::lone_swimmer;

#[test]
fn lone_swimmer_swims_70_um_per_s_along_its_axis() {
    let s = lone_swimmer(128, 64, 2);
    eprintln!("{s:?}");
    assert_eq!(
        s.swim_force, SWIM_FORCE,
        "the preset uses the calibrated default"
    );
    assert!(
        (s.speed_um_s - 70.0).abs() <= 7.0,
        "net speed {} µm/s",
        s.speed_um_s
    );
    // forward, not backwards (the paper's Eq. 7 taken literally swims backwards)
    assert!(s.speed_um_s > 0.0);
    // along its axis: the zigzag averages out over whole periods
    assert!(
        s.lateral_um_s.abs() < 0.1 * s.speed_um_s,
        "lateral {} µm/s",
        s.lateral_um_s
    );
}
