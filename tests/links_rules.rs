//! Adhesion links (SPEC §5): formed only inside CC_F / CW_F, broken only
//! beyond CC_B / CW_B, never more than N per pair nor two on one point,
//! removed with their cell, and strong enough to hold a pair in shear.
use biofilm_ib::model::links::{self, Target};
use biofilm_ib::model::Model;
use biofilm_ib::scenario::Scenario;

/// A quiet periodic box (no walls, no flow, no swimming) with cells at `centres` (µm).
fn box_with(centres: &[[f64; 2]], extra: &[&str]) -> Model {
    let cells: Vec<String> = centres
        .iter()
        .map(|c| format!("{{center_um=[{}, {}]}}", c[0], c[1]))
        .collect();
    let mut sets = vec![
        "domain.length_x_um=20.0".to_string(),
        "domain.length_y_um=20.0".into(),
        "domain.nx=32".into(),
        "domain.ny=32".into(),
        "motility.swimming=false".into(),
        format!("initial_cells=[{}]", cells.join(", ")),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let sc = Scenario::from_toml("", "test", &sets).unwrap();
    Model::from_scenario(&sc).unwrap()
}

fn update(m: &mut Model) -> links::UpdateCounts {
    m.update_links()
}

#[test]
fn cell_cell_links_form_only_inside_the_formation_distance() {
    let mut near = box_with(&[[10.0, 10.0], [13.55, 10.0]], &[]); // 3.55 µm < CC_F = 3.6
    let mut stepped = box_with(&[[10.0, 10.0], [13.55, 10.0]], &[]);
    stepped.step().unwrap();
    assert_eq!(
        stepped.state.links.len(),
        1,
        "formed at the first update (t = 0)"
    );
    update(&mut near);
    assert_eq!(near.state.links.len(), 1, "one link per pair per update");
    let mut far = box_with(&[[10.0, 10.0], [13.65, 10.0]], &[]); // 3.65 µm > CC_F
    for _ in 0..300 {
        far.step().unwrap();
    }
    assert!(far.state.links.is_empty(), "no link beyond CC_F");
    // the link joins the closest pair of points: facing each other
    let l = near.state.links[0];
    let a = near.state.cells[0].ring.points[l.point as usize];
    let Target::Cell { point, .. } = l.target else {
        panic!("cell-cell")
    };
    let b = near.state.cells[1].ring.points[point as usize];
    let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    assert!(
        (d - (3.55e-4 - 2.0 * 0.5e-4)).abs() < 1e-9,
        "closest pair: {d:e} cm"
    );
}

#[test]
fn cell_cell_links_break_only_beyond_the_breaking_distance() {
    // one link per pair, so that the second update cannot add another
    let mut m = box_with(&[[10.0, 10.0], [12.0, 10.0]], &["links.max_cell_cell=1"]);
    update(&mut m);
    assert_eq!(m.state.links.len(), 1);
    // The link joins the facing points, 1 µm apart. Stretch it to 2.55 µm (< CC_B = 2.6):
    m.state.cells[1].ring.translate([1.55e-4, 0.0]);
    let c = update(&mut m);
    assert_eq!(c.broken, 0, "not beyond CC_B");
    // … and to 2.65 µm (> CC_B): it breaks (and, centroids 3.65 µm apart, none re-forms)
    m.state.cells[1].ring.translate([0.1e-4, 0.0]);
    let c = update(&mut m);
    assert_eq!(c.broken, 1, "beyond CC_B");
    assert_eq!(c.formed, 0);
    assert!(m.state.links.is_empty());
}

#[test]
fn at_most_n_links_per_pair_and_one_per_point() {
    let mut m = box_with(&[[10.0, 10.0], [11.2, 10.0], [10.6, 11.1]], &[]);
    for _ in 0..8 {
        update(&mut m);
    }
    let ids: Vec<u64> = m.state.cells.iter().map(|c| c.id).collect();
    for (x, &a) in ids.iter().enumerate() {
        for &b in &ids[x + 1..] {
            let n = m
                .state
                .links
                .iter()
                .filter(|l| l.touches_cell(a) && l.touches_cell(b))
                .count();
            assert_eq!(
                n, 3,
                "pair ({a}, {b}) holds N_cc = 3 links after enough updates"
            );
        }
    }
    let mut ends: Vec<(u64, u32)> = Vec::new();
    for l in &m.state.links {
        ends.push((l.cell, l.point));
        if let Target::Cell { cell, point } = l.target {
            ends.push((cell, point));
        }
    }
    let n = ends.len();
    ends.sort_unstable();
    ends.dedup();
    assert_eq!(ends.len(), n, "an IB point carries at most one link");
    assert!(
        m.state.cells.iter().all(|c| c.n_links == 6),
        "each cell: 3 links to each of two partners"
    );
}

#[test]
fn cell_wall_links_form_inside_cw_f_and_break_beyond_cw_b() {
    let chan = |y: f64| {
        let sets = vec![
            "motility.swimming=false".to_string(),
            "links.cell_cell=false".into(),
            format!("initial_cells=[{{center_um=[40.0, {y}]}}]"),
        ];
        Model::from_scenario(&Scenario::load("channel-flow", &sets).unwrap()).unwrap()
    };
    let mut near = chan(13.5); // centroid 3.5 µm from the wall at y = 10
    let mut far = chan(13.7); // 3.7 µm
    for _ in 0..3 {
        update(&mut near);
        update(&mut far);
    }
    assert_eq!(
        near.state.links.iter().filter(|l| l.is_wall()).count(),
        3,
        "N_cw = 3 links to the near wall"
    );
    assert!(far.state.links.is_empty());
    // Each link is ≈ 3 µm long (the cell's lowest points to the wall). Lift the
    // cell until the longest link exceeds CW_B = 3.1 µm: exactly those break.
    let lengths = |m: &Model| -> Vec<f64> {
        m.state
            .links
            .iter()
            .map(|l| {
                let d = links::link_vector(&m.params.grid, &m.state.cells, &m.state.walls, l);
                d[0].hypot(d[1])
            })
            .collect()
    };
    let before = lengths(&near);
    assert!(before.iter().all(|&l| l < 3.1e-4));
    near.state.cells[0].ring.translate([0.0, 0.2e-4]);
    let after = lengths(&near);
    let expect_broken = after.iter().filter(|&&l| l > 3.1e-4).count() as u32;
    assert!(expect_broken > 0);
    let c = update(&mut near);
    assert_eq!(
        c.broken, expect_broken,
        "exactly the links longer than CW_B break"
    );
}

#[test]
fn removing_a_cell_removes_its_links() {
    let sets = vec![
        "motility.swimming=false".to_string(),
        "fluid.body_force_dyn_per_cm3=0.0".into(),
        "inflow.remove_downstream_x_um=75.0".into(),
        "initial_cells=[{center_um=[72.0, 20.0]}, {center_um=[74.5, 20.0]}]".into(),
    ];
    let mut m = Model::from_scenario(&Scenario::load("channel-flow", &sets).unwrap()).unwrap();
    m.step().unwrap();
    assert_eq!(m.state.links.len(), 1);
    assert_eq!(m.state.cells[0].n_links, 1);
    m.state.cells[1].ring.translate([1.0e-4, 0.0]); // centroid now at 75.5 µm
    m.step().unwrap();
    assert_eq!(m.state.cells.len(), 1, "removed in the outflow zone");
    assert!(m.state.links.is_empty(), "its link went with it");
    assert_eq!(m.state.cells[0].n_links, 0);
}

#[test]
fn a_linked_pair_moves_together_in_shear_and_an_unlinked_pair_separates() {
    // Two cells across the sheared flow near the lower wall of the channel,
    // driven 10× harder than the paper's (u_max 10 mm/s, so the shear shows in
    // 10 ms; still Stokes flow), 8000 steps at 128×64. In 2D the two rings are
    // strongly coupled hydrodynamically, so the free pair separates slowly.
    let run = |cell_cell: bool| {
        let sets = vec![
            "fluid.body_force_dyn_per_cm3=20951.0".to_string(),
            "motility.swimming=false".into(),
            "links.cell_wall=false".into(),
            format!("links.cell_cell={cell_cell}"),
            "initial_cells=[{center_um=[20.0, 14.0]}, {center_um=[20.0, 16.5]}]".into(),
        ];
        let sc = Scenario::load("channel-flow", &sets).unwrap();
        let mut m = Model::from_scenario(&sc).unwrap();
        for _ in 0..8000 {
            m.step().unwrap();
        }
        let (a, b) = (
            m.state.cells[0].ring.centroid(),
            m.state.cells[1].ring.centroid(),
        );
        (m.params.grid.min_image(a, b), m.state.links_broken)
    };
    let (linked, broken) = run(true);
    let (free, _) = run(false);
    let dl = linked[0].hypot(linked[1]);
    let df = free[0].hypot(free[1]);
    eprintln!(
        "linked separation {:.3} µm, unlinked {:.3} µm",
        dl * 1e4,
        df * 1e4
    );
    assert_eq!(broken, 0, "strong links hold");
    assert!(dl < 3.6e-4, "the linked pair stays together: {dl:e} cm");
    // measured: linked 1.85 µm (the pair rotates as a body), unlinked 6.3 µm
    assert!(
        df > dl + 2.0e-4,
        "the unlinked pair is sheared apart: {df:e} vs {dl:e} cm"
    );
}

#[test]
fn links_form_only_below_the_formation_fraction_of_their_break_length() {
    // centroids 3.55 µm apart: the facing points are 2.55 µm apart, inside
    // CC_F but above 0.8 × CC_B = 2.08 µm: no link is born near its break
    let fraction = ["links.form_max_length_fraction=0.8"];
    let mut near_break = box_with(&[[10.0, 10.0], [13.55, 10.0]], &fraction);
    update(&mut near_break);
    assert!(near_break.state.links.is_empty());
    // 3.0 µm apart: points 2.0 µm apart, below 2.08 µm: it forms
    let mut close = box_with(&[[10.0, 10.0], [13.0, 10.0]], &fraction);
    update(&mut close);
    assert_eq!(close.state.links.len(), 1);
    // and out-of-range fractions are refused with the key named
    let err = Scenario::from_toml("", "test", &["links.form_max_length_fraction=1.5".into()])
        .and_then(|s| s.validate())
        .unwrap_err()
        .to_string();
    assert!(err.contains("links.form_max_length_fraction"), "{err}");
}

/// The angle (degrees) between a link end's outward direction on its ring
/// and the direction from that ring's centroid to `toward`.
fn end_angle(m: &Model, cell: u64, point: u32, toward: [f64; 2]) -> f64 {
    let c = m.state.cells.iter().find(|c| c.id == cell).unwrap();
    let o = c.ring.centroid();
    let x = c.ring.points[point as usize];
    let (u, v) = (
        [x[0] - o[0], x[1] - o[1]],
        [toward[0] - o[0], toward[1] - o[1]],
    );
    let cos = (u[0] * v[0] + u[1] * v[1]) / (u[0].hypot(u[1]) * v[0].hypot(v[1]));
    cos.clamp(-1.0, 1.0).acos().to_degrees()
}

/// The link ends' angles (`ends`) after 14 link updates of the model
/// `make` builds with `sets`.
fn ends_after_updates(
    make: impl Fn(&[&str]) -> Model,
    sets: &[&str],
    ends: impl Fn(&Model) -> Vec<f64>,
) -> Vec<f64> {
    let mut m = make(sets);
    for _ in 0..14 {
        update(&mut m);
    }
    ends(&m)
}

#[test]
fn links_start_only_from_points_facing_the_other_body() {
    // Two 12-point cells 1.6 µm apart, the second turned by 15° so that the
    // two rings are not mirror images, allowed 12 links. Read literally, the
    // rule fills both rings: the last links join points 120–180° off the
    // line of centres (every pair it takes is within CC_B = 2.6 µm).
    let make = |extra: &[&str]| {
        let mut sets = vec![
            "initial_cells=[{center_um=[10.0, 10.0]}, {center_um=[11.6, 10.0], angle_deg=15.0}]",
            "links.max_cell_cell=12",
        ];
        sets.extend_from_slice(extra);
        box_with(&[], &sets)
    };
    let ends = |m: &Model| -> Vec<f64> {
        let c = |id: u64| {
            m.state
                .cells
                .iter()
                .find(|c| c.id == id)
                .unwrap()
                .ring
                .centroid()
        };
        let mut out = Vec::new();
        for l in &m.state.links {
            let Target::Cell { cell, point } = l.target else {
                panic!("cell-cell only")
            };
            out.push(end_angle(m, l.cell, l.point, c(cell)));
            out.push(end_angle(m, cell, point, c(l.cell)));
        }
        out
    };
    let lit = ends_after_updates(make, &[], ends);
    assert_eq!(lit.len(), 24, "read literally, 12 links: {lit:?}");
    assert!(
        lit.iter().any(|&a| a > 150.0),
        "read literally, links start on the far sides: {lit:?}"
    );
    // Within 70°: the first ring's points at 0°, 30°, 60° and the second's
    // at 15°, 45° (its 75° point is out), four links of two ends each; a rule
    // that checked one end only would also take the 75° point, one that lost
    // the sign of the cosine the far sides.
    let fac = ends_after_updates(make, &["links.form_max_angle_deg=70"], ends);
    assert_eq!(fac.len(), 8, "{fac:?}");
    assert!(fac.iter().all(|&a| a <= 70.0), "{fac:?}");
    // Within 120° (a negative cosine): seven links, every end within 120°.
    let wide = ends_after_updates(make, &["links.form_max_angle_deg=120"], ends);
    assert_eq!(wide.len(), 14, "{wide:?}");
    assert!(wide.iter().all(|&a| a <= 120.0), "{wide:?}");
    // out-of-range angles are refused with the key named
    for bad in ["0.0", "181.0"] {
        let err = Scenario::from_toml("", "test", &[format!("links.form_max_angle_deg={bad}")])
            .and_then(|s| s.validate())
            .unwrap_err()
            .to_string();
        assert!(err.contains("links.form_max_angle_deg"), "{err}");
    }
}

#[test]
fn wall_links_start_only_from_ring_points_facing_their_wall_point() {
    // A cell 2 µm above the lower wall (y = 10 µm), allowed 12 wall links.
    // The angle is taken against the direction to the end's own wall point,
    // so a point above the cell's equator may link to a wall point far
    // along the wall. Read literally, some ends sit more than 90° off that
    // direction.
    let chan = |extra: &[&str]| {
        let mut sets = vec![
            "motility.swimming=false".to_string(),
            "links.cell_cell=false".into(),
            "initial_cells=[{center_um=[40.0, 12.0]}]".into(),
        ];
        sets.extend(extra.iter().map(|s| s.to_string()));
        Model::from_scenario(&Scenario::load("channel-flow", &sets).unwrap()).unwrap()
    };
    let ends = |m: &Model| -> Vec<f64> {
        m.state
            .links
            .iter()
            .map(|l| {
                let Target::Wall { wall, point } = l.target else {
                    panic!("cell-wall only")
                };
                let w = m.state.walls[wall as usize].points[point as usize];
                end_angle(m, l.cell, l.point, w)
            })
            .collect()
    };
    let many = "links.max_cell_wall=12";
    let lit = ends_after_updates(chan, &[many], ends);
    let fac = ends_after_updates(chan, &[many, "links.form_max_angle_deg=70"], ends);
    assert!(
        lit.iter().any(|&a| a > 90.0),
        "read literally, some end sits beyond 90° of its wall point: {lit:?}"
    );
    assert!(
        !fac.is_empty() && fac.len() < lit.len(),
        "{fac:?} against {lit:?}"
    );
    assert!(fac.iter().all(|&a| a <= 70.0), "{fac:?}");
}
