//! Elastic rings and walls: forces are the exact negative gradient of the
//! elastic energy, sum to zero without torque, are invariant under rotation
//! and translation, and vanish at the reference shape; point constants are
//! derived from continuum moduli.
use biofilm_ib::model::structure::{
    circle_points, polygon_spacing, polyline_points, Ring, RingConstants, Wall,
};

fn test_ring(n: usize, rest_ratio: f64) -> Ring {
    let r = 0.5e-4;
    let k = RingConstants::from_moduli(2.588, 1.16e-9, polygon_spacing(r, n));
    let reference = circle_points([1e-3, 2e-3], r, n, 0.0);
    // a deformed current shape
    let current: Vec<[f64; 2]> = reference
        .iter()
        .enumerate()
        .map(|(m, p)| {
            let t = m as f64 * 0.7;
            [p[0] + 0.08 * r * t.sin(), p[1] + 0.05 * r * (1.3 * t).cos()]
        })
        .collect();
    Ring::new(&reference, current, rest_ratio, k)
}

#[test]
#[allow(clippy::needless_range_loop)]
fn forces_are_minus_the_energy_gradient() {
    for rest in [1.0, 0.0, 0.6] {
        let mut ring = test_ring(12, rest);
        let n = ring.len();
        let mut f = vec![[0.0; 2]; n];
        ring.elastic_forces(&mut f);
        let eps = 1e-10; // cm: 2e-6 of the radius
        let fmax = f
            .iter()
            .map(|g| g[0].abs().max(g[1].abs()))
            .fold(0.0, f64::max);
        for m in 0..n {
            for c in 0..2 {
                let x0 = ring.points[m][c];
                ring.points[m][c] = x0 + eps;
                let ep = ring.elastic_energy();
                ring.points[m][c] = x0 - eps;
                let em = ring.elastic_energy();
                ring.points[m][c] = x0;
                let fd = -(ep - em) / (2.0 * eps);
                // central difference error O(eps²·E''') is far below 1e-6 of the largest force
                assert!(
                    (fd - f[m][c]).abs() <= 1e-6 * fmax,
                    "rest {rest}, point {m}, axis {c}: {fd} vs {}",
                    f[m][c]
                );
            }
        }
    }
}

#[test]
fn forces_sum_to_zero_without_torque() {
    let ring = test_ring(24, 1.0);
    let mut f = vec![[0.0; 2]; ring.len()];
    ring.elastic_forces(&mut f);
    let c = ring.centroid();
    let (mut fx, mut fy, mut tq, mut scale) = (0.0, 0.0, 0.0, 0.0);
    for (p, g) in ring.points.iter().zip(&f) {
        fx += g[0];
        fy += g[1];
        tq += (p[0] - c[0]) * g[1] - (p[1] - c[1]) * g[0];
        scale += g[0].abs() + g[1].abs();
    }
    assert!(
        fx.abs() < 1e-12 * scale && fy.abs() < 1e-12 * scale,
        "net force ({fx}, {fy})"
    );
    assert!(tq.abs() < 1e-12 * scale * 0.5e-4, "net torque {tq}");
}

#[test]
fn forces_are_rotation_and_translation_invariant() {
    let ring = test_ring(12, 1.0);
    let mut f = vec![[0.0; 2]; ring.len()];
    ring.elastic_forces(&mut f);
    let (s, c) = (0.9f64).sin_cos();
    let mut moved = ring.clone();
    for p in &mut moved.points {
        let (x, y) = (p[0] - 1e-3, p[1] - 2e-3);
        *p = [5e-3 + c * x - s * y, 1e-3 + s * x + c * y];
    }
    let mut g = vec![[0.0; 2]; ring.len()];
    moved.elastic_forces(&mut g);
    let scale = f
        .iter()
        .map(|a| a[0].abs().max(a[1].abs()))
        .fold(0.0, f64::max);
    for (a, b) in f.iter().zip(&g) {
        let rot = [c * a[0] - s * a[1], s * a[0] + c * a[1]];
        assert!((rot[0] - b[0]).abs() < 1e-9 * scale && (rot[1] - b[1]).abs() < 1e-9 * scale);
    }
}

#[test]
fn reference_shape_is_force_free_in_any_position() {
    let r = 0.5e-4;
    let n = 12;
    let k = RingConstants::from_moduli(2.588, 1.16e-9, polygon_spacing(r, n));
    let reference = circle_points([0.0, 0.0], r, n, 0.0);
    // the same circle rotated by 40° and moved: stretching and bending are invariant
    let current = circle_points([3e-3, 1e-3], r, n, 40f64.to_radians());
    let ring = Ring::new(&reference, current, 1.0, k);
    let mut f = vec![[0.0; 2]; n];
    ring.elastic_forces(&mut f);
    let fmax = f
        .iter()
        .map(|g| g[0].abs().max(g[1].abs()))
        .fold(0.0, f64::max);
    // a 1 % stretch would give S_t·0.01·Δs ≈ 2.6e-2 dyn/cm: round-off is ~1e-10 of that
    assert!(fmax < 1e-11, "largest force {fmax:e} dyn/cm");
}

#[test]
fn point_constants_follow_the_moduli() {
    // The paper's 12-point ring of radius 0.5 µm: S_t = 1e5, S_b = 1e14 (SPEC §4).
    let ds = polygon_spacing(0.5e-4, 12);
    let k = RingConstants::from_moduli(
        biofilm_ib::scenario::CELL_STRETCH_MODULUS,
        biofilm_ib::scenario::CELL_BENDING_MODULUS,
        ds,
    );
    assert!((k.stretch / 1e5 - 1.0).abs() < 1e-12, "S_t = {}", k.stretch);
    assert!((k.bend / 1e14 - 1.0).abs() < 1e-12, "S_b = {}", k.bend);
    // Halving the spacing doubles S_t and multiplies S_b by 32.
    let k2 = RingConstants::from_moduli(2.588, 1.16e-9, ds / 2.0);
    let k1 = RingConstants::from_moduli(2.588, 1.16e-9, ds);
    assert!(
        (k2.stretch / k1.stretch - 2.0).abs() < 1e-12 && (k2.bend / k1.bend - 32.0).abs() < 1e-9
    );
}

#[test]
fn straight_periodic_wall_has_the_papers_points_and_is_force_free() {
    let h = 80e-4 / 128.0;
    let (pts, closing) = polyline_points(
        &[[0.0, 10e-4], [80e-4, 10e-4]],
        h / 2.0,
        None,
        [80e-4, 40e-4],
    );
    assert_eq!(pts.len(), 256, "the paper's 256 points per wall at 128×64");
    assert_eq!(closing, Some([80e-4, 0.0]));
    let wall = Wall::new(pts, closing, 3.2e8, 3.125);
    assert!((wall.tether - 1e4).abs() < 1e-6, "K = {}", wall.tether);
    let mut f = vec![[0.0; 2]; wall.len()];
    wall.elastic_forces(&mut f);
    assert!(f.iter().all(|g| g[0].abs() < 1e-12 && g[1].abs() < 1e-12));
    // displaced: tether pulls back toward the anchor
    let mut w2 = wall.clone();
    w2.points[5][1] += 1e-6;
    w2.elastic_forces(&mut f);
    // the tether alone gives −K·δ; the stretched neighbouring segments pull the same way
    assert!(
        f[5][1] <= -0.999 * 1e4 * 1e-6,
        "restoring force {}",
        f[5][1]
    );
}
