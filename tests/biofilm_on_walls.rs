//! What the reproduction calls a wall's biofilm (issue 16): the cells
//! attached to that wall directly or through a chain of cell–cell links,
//! beside the cells linked to it directly; and the capture statistics read
//! from `events.csv` (how long inserted cells swim before their first link).
use biofilm_ib::model::links::{Link, Target};
use biofilm_ib::model::Model;
use biofilm_ib::run::output::capture_stats;
use biofilm_ib::studies::validation::{cell_at, channel_scenario};

fn cc(a: u64, b: u64, p: u32) -> Link {
    Link {
        cell: a,
        point: p,
        target: Target::Cell { cell: b, point: p },
    }
}

fn cw(a: u64, wall: u32, p: u32) -> Link {
    Link {
        cell: a,
        point: p,
        target: Target::Wall { wall, point: p },
    }
}

#[test]
fn biofilm_counts_cells_reached_through_chains_of_links() {
    let mut sc = channel_scenario(64, 32, 0.0, 1e-5);
    for x in [10.0, 20.0, 30.0, 40.0, 50.0, 60.0] {
        sc.initial_cells.push(cell_at(x, 20.0));
    }
    let mut m = Model::from_scenario(&sc).unwrap();
    // walls[0] is at y = 10 µm (lower), walls[1] at y = 30 µm (upper)
    let upper = sc.upper_walls();
    assert_eq!(upper, vec![false, true]);
    // 0 on the upper wall; 1 and 2 hang from it in a chain; 3 free;
    // 4 on the lower wall, linked to 5, which is free of walls
    m.state.links = vec![
        cw(0, 1, 0),
        cc(0, 1, 1),
        cc(2, 1, 2),
        cw(4, 0, 3),
        cc(5, 4, 4),
    ];
    assert_eq!(m.wall_linked_by_side(&upper), (1, 1));
    assert_eq!(m.biofilm_by_side(&upper), (3, 2));
    // a bridge: 2 links to 5, so the whole cluster reaches both walls
    m.state.links.push(cc(2, 5, 5));
    assert_eq!(m.biofilm_by_side(&upper), (5, 5));
    assert_eq!(m.wall_linked_by_side(&upper), (1, 1));
    // a link to a cell that has left counts for nothing
    m.state.links = vec![cw(0, 1, 0), cc(0, 99, 1)];
    assert_eq!(m.biofilm_by_side(&upper), (1, 0));
}

#[test]
fn capture_statistics_from_events() {
    let events = "step,time_s,event,cell,value,x_um,y_um
0,0.0,cc_link_formed,0,1.0,1,1
8000,0.01,inserted,7,0.3,2,20
8000,0.01,inserted,8,0.3,2,20
12000,0.015,tumble,7,0.5,3,20
16000,0.02,inserted,9,0.3,2,20
24000,0.03,cw_link_formed,7,1.0,4,27
24000,0.03,tumble,7,0.5,3,20
32000,0.04,cc_link_formed,3,8.0,4,20
40000,0.05,removed_downstream,9,0,76,20
";
    let s = capture_stats(events, 0.1);
    assert_eq!(s.inserted, 3);
    // 7 by its wall link at 0.03 s, 8 as the other end of a link at 0.04 s
    assert_eq!(s.captured, 2);
    assert!((s.mean_time_to_capture_s - 0.025).abs() < 1e-12);
    // free: 7 for 0.02 s, 8 for 0.03 s, 9 until its removal, 0.03 s
    assert!((s.mean_free_s - (0.02 + 0.03 + 0.03) / 3.0).abs() < 1e-12);
    // one tumble while free (the one after the link does not count)
    assert!((s.tumbles_per_cell - 1.0 / 3.0).abs() < 1e-12);
}
