//! The channel's fluid region by flood fill: the straight channel's rows,
//! and a polyline expansion (SPEC §6, §8).
use biofilm_ib::model::structure::{channel_region, polyline_points, Wall};
use biofilm_ib::numerics::grid::Grid;

fn wall(verts: &[[f64; 2]], g: &Grid) -> Wall {
    let (p, c) = polyline_points(verts, g.h() / 2.0, None, [g.lx, g.ly]);
    Wall::new(p, c, 3.2e8, 3.125)
}

#[test]
fn straight_channel_region_is_the_rows_strictly_between_the_walls() {
    let g = Grid::new(128, 64, 80.0, 40.0);
    let walls = [
        wall(&[[0.0, 10.0], [80.0, 10.0]], &g),
        wall(&[[0.0, 30.0], [80.0, 30.0]], &g),
    ];
    let r = channel_region(&g, &walls, [40.0, 20.0]).expect("seed inside");
    for j in 0..g.ny {
        let y = j as f64 * g.hy;
        let inside = y > 10.0 + 1e-9 && y < 30.0 - 1e-9;
        for i in 0..g.nx {
            assert_eq!(r[g.idx(i, j)], inside, "node ({i},{j}) y = {y}");
        }
    }
    // Seeding outside gives the complement (less the wall rows), through the y seam.
    let out = channel_region(&g, &walls, [40.0, 2.0]).expect("seed outside");
    let n_out = out.iter().filter(|&&b| b).count();
    assert_eq!(n_out, 128 * (64 - 31 - 2));
    // A seed on a wall is refused.
    assert!(channel_region(&g, &walls, [40.0, 10.0]).is_none());
}

#[test]
fn expansion_region_follows_the_polyline() {
    // The paper's §4.4 geometry: 20 µm channel widened by 7.5 µm each side over x ∈ [25, 55].
    let g = Grid::new(128, 64, 80.0, 40.0);
    let lower = wall(
        &[
            [0.0, 10.0],
            [25.0, 10.0],
            [25.0, 2.5],
            [55.0, 2.5],
            [55.0, 10.0],
            [80.0, 10.0],
        ],
        &g,
    );
    let upper = wall(
        &[
            [0.0, 30.0],
            [25.0, 30.0],
            [25.0, 37.5],
            [55.0, 37.5],
            [55.0, 30.0],
            [80.0, 30.0],
        ],
        &g,
    );
    let r = channel_region(&g, &[lower, upper], [40.0, 20.0]).expect("seed inside");
    for j in 0..g.ny {
        for i in 0..g.nx {
            let [x, y] = g.node(i, j);
            let e = 1e-9;
            let inside = (y > 10.0 + e && y < 30.0 - e)
                || (x > 25.0 + e && x < 55.0 - e && y > 2.5 + e && y < 37.5 - e);
            assert_eq!(r[g.idx(i, j)], inside, "node ({i},{j}) at ({x}, {y})");
        }
    }
}
