//! Link sites fixed in µm (issue 16's audit of h): the paper allows one
//! link per IB point, so a ring of 24 points (256×128) could hold twice
//! the links of the paper's 12-point ring (128×64). With the default site
//! spacings a linked point blocks its neighbours closer than the paper's
//! point spacing, so a cell holds at most 12 links at 12, 24 or 48 ring
//! points, on walls and across their periodic seam, and through a division;
//! on the paper's grid the rule is the paper's, link for link.
use biofilm_ib::model::links::{Link, Target};
use biofilm_ib::model::{EventKind, Model};
use biofilm_ib::scenario::Scenario;

/// The validation case's crowd: a cell with six neighbours 1.2 µm away in
/// a quiet 20 µm box of `n`² nodes, after 20 link updates.
fn crowd(n: usize, extra: &[&str]) -> Model {
    biofilm_ib::studies::validation::crowded_cell(n, extra)
}

/// The ring points of cell `id` that carry a link, sorted.
fn linked_points(links: &[Link], id: u64) -> Vec<u32> {
    let mut p: Vec<u32> = links
        .iter()
        .flat_map(|l| {
            let a = (l.cell == id).then_some(l.point);
            let b = match l.target {
                Target::Cell { cell, point } if cell == id => Some(point),
                _ => None,
            };
            a.into_iter().chain(b)
        })
        .collect();
    p.sort_unstable();
    p
}

/// The least cyclic index distance between two of `points` on a ring of `n`.
fn least_gap(points: &[u32], n: u32) -> u32 {
    let mut g = n;
    for (k, &a) in points.iter().enumerate() {
        let b = points[(k + 1) % points.len()];
        g = g.min((b + n - a) % n);
    }
    g
}

#[test]
fn a_crowded_cell_holds_the_same_links_on_the_paper_grid_under_either_rule() {
    let sites = crowd(32, &[]);
    let points = crowd(32, &["links.ring_site_spacing_um=0.0"]);
    assert_eq!(sites.state.cells[0].ring.len(), 12, "the paper's ring");
    assert_eq!(
        sites.state.links, points.state.links,
        "at 128×64's spacing a site is a point"
    );
    // the crowd fills the ring: every point of the centre carries a link
    assert_eq!(linked_points(&sites.state.links, 0).len(), 12);
}

#[test]
fn a_crowded_cell_holds_at_most_the_paper_s_twelve_links_on_a_finer_grid() {
    let sites = crowd(64, &[]);
    assert_eq!(sites.state.cells[0].ring.len(), 24);
    let held = linked_points(&sites.state.links, 0);
    // sites are every other point (k = 1): at most 12, and more than the 8
    // that blocking two neighbours each side (k = 2) would allow
    assert!(
        (9..=12).contains(&held.len()),
        "centre holds {} links at 24 points",
        held.len()
    );
    assert!(
        least_gap(&held, 24) >= 2,
        "no two neighbours linked: {held:?}"
    );
    for c in &sites.state.cells {
        let p = linked_points(&sites.state.links, c.id);
        if p.len() > 1 {
            assert!(least_gap(&p, 24) >= 2, "cell {}: {p:?}", c.id);
        }
    }
    // One link per IB point, read literally, lets the finer ring hold more
    // than the paper's ring can: the grid dependence the sites remove.
    let points = crowd(64, &["links.ring_site_spacing_um=0.0"]);
    let held = linked_points(&points.state.links, 0).len();
    assert!(held > 12, "one per point: centre holds {held} links");
}

#[test]
fn a_crowded_cell_keeps_four_point_sites_at_48_points() {
    let sites = crowd(128, &[]);
    assert_eq!(sites.state.cells[0].ring.len(), 48);
    let held = linked_points(&sites.state.links, 0);
    // k = 3: linked points at least 4 apart, and more links than the 9
    // that k = 4 would allow
    assert!(least_gap(&held, 48) >= 4, "{held:?}");
    assert!((10..=12).contains(&held.len()), "{held:?}");
}

/// Wall indices of the links to the lower wall in a channel at
/// `nx`×`nx/2`, cells side by side 1.2 µm above its anchors at `xs` (µm).
fn wall_points_at(nx: usize, xs: &[f64], extra: &[&str]) -> (Vec<u32>, usize) {
    let cells: Vec<String> = xs
        .iter()
        .map(|x| format!("{{center_um=[{x}, 11.2]}}"))
        .collect();
    let mut sets = vec![
        format!("domain.nx={nx}"),
        format!("domain.ny={}", nx / 2),
        "motility.swimming=false".to_string(),
        "links.cell_cell=false".into(),
        format!("initial_cells=[{}]", cells.join(", ")),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let mut m = Model::from_scenario(&Scenario::load("channel-flow", &sets).unwrap()).unwrap();
    for _ in 0..6 {
        m.update_links();
    }
    let lower = m
        .state
        .walls
        .iter()
        .position(|w| w.anchors.iter().all(|a| a[1] < 20e-4))
        .expect("a lower wall") as u32;
    let mut p: Vec<u32> = m
        .state
        .links
        .iter()
        .filter_map(|l| match l.target {
            Target::Wall { wall, point } if wall == lower => Some(point),
            _ => None,
        })
        .collect();
    p.sort_unstable();
    (p, m.state.walls[lower as usize].len())
}

/// Three cells side by side mid-channel.
fn wall_points(nx: usize, extra: &[&str]) -> (Vec<u32>, usize) {
    wall_points_at(nx, &[39.0, 40.2, 41.4], extra)
}

fn least_step(p: &[u32]) -> u32 {
    p.windows(2).map(|w| w[1] - w[0]).min().unwrap_or(u32::MAX)
}

#[test]
fn wall_links_keep_the_paper_s_site_spacing_on_a_finer_grid() {
    let (coarse, n) = wall_points(128, &[]);
    let (literal, _) = wall_points(128, &["links.wall_site_spacing_um=0.0"]);
    assert_eq!(n, 256);
    assert_eq!(coarse.len(), 9, "N_cw = 3 links for each of three cells");
    assert_eq!(coarse, literal, "at 128×64 a wall site is a point");
    let (fine, n) = wall_points(256, &[]);
    assert_eq!(n, 512);
    assert_eq!(fine.len(), 9);
    assert!(least_step(&fine) >= 2, "sites 2 points apart: {fine:?}");
    let (literal, _) = wall_points(256, &["links.wall_site_spacing_um=0.0"]);
    assert_eq!(literal.len(), 9);
    assert!(
        least_step(&literal) < 2,
        "one link per point takes neighbouring wall points: {literal:?}"
    );
}

#[test]
fn wall_sites_wrap_across_the_periodic_seam() {
    // a cell on the seam x = 0 (the walls close across it): one link per
    // point takes the wall's last point and its first, neighbours across
    // the seam; the sites keep them two apart there too
    let (p, n) = wall_points_at(256, &[0.05], &[]);
    assert_eq!(n, 512);
    assert_eq!(p.len(), 3);
    assert!(
        p.first().is_some_and(|&a| a < 4) && p.last().is_some_and(|&b| b > 507),
        "links on both sides of the seam: {p:?}"
    );
    assert!(least_gap(&p, 512) >= 2, "sites two points apart: {p:?}");
    let (literal, _) = wall_points_at(256, &[0.05], &["links.wall_site_spacing_um=0.0"]);
    assert_eq!(least_gap(&literal, 512), 1, "{literal:?}");
}

#[test]
fn a_negative_site_spacing_is_refused_naming_the_key() {
    for key in ["links.ring_site_spacing_um", "links.wall_site_spacing_um"] {
        let err = Scenario::from_toml("", "test", &[format!("{key}=-0.1")])
            .unwrap_err()
            .to_string();
        assert!(err.contains(key) && err.contains("-0.1"), "{err}");
    }
}

/// The growth-single-cell preset at 128×64 (24-point rings; Δt = 0.5 µs for
/// their bending), its cell by the wall with three non-growing neighbours
/// 1.2 µm away; after four link updates the cell is brought to its division
/// threshold. Returns the linked points of each daughter.
fn daughters_linked_points(extra: &[&str]) -> Vec<Vec<u32>> {
    let mut sets: Vec<String> = vec![
        "domain.nx=128".into(),
        "domain.ny=64".into(),
        "time.dt_s=5e-7".into(),
        "growth.clock.relax_s=0.00125".into(),
        "growth.clock.source_interval_s=0.000125".into(),
        "initial_cells=[{center_um=[20.0, 6.5]}, {center_um=[18.8, 6.5], grows=false}, \
         {center_um=[21.2, 6.5], grows=false}, {center_um=[20.0, 7.7], grows=false}]"
            .into(),
    ];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let mut m =
        Model::from_scenario(&Scenario::load("growth-single-cell", &sets).unwrap()).unwrap();
    for _ in 0..1001 {
        m.step().unwrap();
    }
    let parent = m.state.cells[0].id;
    assert!(
        linked_points(&m.state.links, parent).len() >= 10,
        "the parent is crowded before it divides"
    );
    m.state.cells[0].growth.biomass = m.state.cells[0].growth.threshold;
    for _ in 0..3000 {
        m.step().unwrap();
        if m.events.iter().any(|e| e.kind == EventKind::Divided) {
            break;
        }
    }
    let daughters: Vec<u64> = m
        .state
        .cells
        .iter()
        .map(|c| c.id)
        .filter(|&id| id > 3)
        .collect();
    assert_eq!(daughters.len(), 2, "the cell divided");
    daughters
        .iter()
        .map(|&id| linked_points(&m.state.links, id))
        .collect()
}

#[test]
fn a_dividing_cell_s_daughters_keep_the_sites_of_the_links_they_inherit() {
    for p in daughters_linked_points(&[]) {
        assert!(p.len() >= 5, "{p:?}");
        assert!(least_gap(&p, 24) >= 2, "daughter's linked points: {p:?}");
    }
    // one link per point: the inherited links crowd onto neighbouring points
    let literal = daughters_linked_points(&["links.ring_site_spacing_um=0.0"]);
    assert!(literal.iter().any(|p| least_gap(p, 24) == 1), "{literal:?}");
}
