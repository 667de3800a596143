//! Physics that holds on every grid (issue 16): with the fixed-width delta
//! (`fluid.delta_spreading = "fixed-width"`, 2.5 µm, the default) the lone
//! swimmer keeps the paper's 70 µm/s when the grid is refined, where the
//! paper's grid-kernel spreading does not; and the fixed-width delta itself
//! conserves force, is the adjoint of its interpolation and is the paper's
//! cosine kernel where its width is 4h.
use biofilm_ib::numerics::delta::{Blob, BlobWeights, DeltaKernel, KernelWeights};
use biofilm_ib::numerics::grid::Grid;
use biofilm_ib::scenario::Spreading;
use biofilm_ib::studies::validation::{lone_swimmer, lone_swimmer_with};

#[test]
fn lone_swimmer_speed_is_the_same_at_128x64_and_256x128() {
    let coarse = lone_swimmer(128, 64, 2);
    let fine = lone_swimmer(256, 128, 2);
    eprintln!("{coarse:?}\n{fine:?}");
    for s in [&coarse, &fine] {
        assert!(
            (s.speed_um_s - 70.0).abs() <= 7.0,
            "net speed {} µm/s",
            s.speed_um_s
        );
        assert!(
            s.lateral_um_s.abs() < 0.1 * s.speed_um_s,
            "lateral {} µm/s",
            s.lateral_um_s
        );
    }
    // the measured difference is 1.5 % (69.8 against 70.8 µm/s); first-order
    // IB error at these grids is what the 5 % allows, not the 60 % of the
    // grid-kernel swimmer
    assert!(
        (fine.speed_um_s / coarse.speed_um_s - 1.0).abs() < 0.05,
        "128×64 {} against 256×128 {} µm/s",
        coarse.speed_um_s,
        fine.speed_um_s
    );
}

#[test]
fn the_grid_kernel_swimmer_still_changes_with_h() {
    // the paper's construction stays selectable and is what it was: at
    // 128×64 it is the fixed-width run (4h = 2.5 µm), at 256×128 it swims
    // far faster (115 µm/s measured)
    let a = lone_swimmer_with(128, 64, 1, Spreading::GridKernel);
    let b = lone_swimmer(128, 64, 1);
    assert_eq!(a.speed_um_s.to_bits(), b.speed_um_s.to_bits());
    let fine = lone_swimmer_with(256, 128, 1, Spreading::GridKernel);
    assert!(
        fine.speed_um_s > 1.3 * a.speed_um_s,
        "grid kernel: {} at 128×64, {} at 256×128",
        a.speed_um_s,
        fine.speed_um_s
    );
}

/// A few points of an irregular set, inside and outside `[0, L)`.
fn points(n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = k as f64 * 0.618_033_988_749_895;
            [
                (t.fract() * 1.4 - 0.2) * 80e-4,
                ((t * 1.7).fract() * 1.4 - 0.2) * 40e-4,
            ]
        })
        .collect()
}

#[test]
fn blob_weights_sum_to_one_and_keep_the_first_moment() {
    for (nx, ny, width) in [(256, 128, 2.5e-4), (512, 256, 2.5e-4), (200, 90, 3.3e-4)] {
        let g = Grid::new(nx, ny, 80e-4, 40e-4);
        let blob = Blob::new(&g, width).unwrap().expect("wider than 4h");
        let pts = points(50);
        let mut ws = BlobWeights::default();
        ws.fit(&blob, pts.len());
        blob.compute(&pts, 0, &mut ws);
        for (q, &p) in pts.iter().enumerate() {
            for (axis, h, x) in [(0, g.hx, p[0]), (1, g.hy, p[1])] {
                let (first_idx, w) = ws.axis(q, axis);
                let sum: f64 = w.iter().sum();
                assert!((sum - 1.0).abs() < 1e-14, "sum {sum}");
                // a symmetric bump: the weighted mean node lies close to the
                // point. Not exactly: like the paper's 4-point cosine kernel
                // (first moment up to 2.3e-2 h, measured here too) the
                // sampled bump does not satisfy Σ r φ = 0 for every offset;
                // a wider bump over more nodes satisfies it better.
                let n = [nx, ny][axis] as f64;
                let first = ((x - blob.half_width()[axis]) / h).floor() + 1.0;
                let m1: f64 = (0..w.len())
                    .map(|m| ((first + m as f64) * h - x) * w[m])
                    .sum();
                let k = KernelWeights::compute(DeltaKernel::Cosine, &g, p);
                let (kw, kx) = if axis == 0 {
                    (k.wx, p[0])
                } else {
                    (k.wy, p[1])
                };
                let f = (kx / h).floor();
                let k1: f64 = (0..4)
                    .map(|m| ((f - 1.0 + m as f64) * h - kx) * kw[m])
                    .sum();
                assert!(
                    m1.abs() <= k1.abs().max(1e-3 * h),
                    "first moment {:.3e} h, the 4-point kernel's {:.3e} h",
                    m1 / h,
                    k1 / h
                );
                assert_eq!(first_idx as f64, first.rem_euclid(n));
            }
        }
    }
}

#[test]
fn blob_spreading_conserves_force_and_is_adjoint_to_interpolation() {
    let g = Grid::new(256, 128, 80e-4, 40e-4);
    let blob = Blob::new(&g, 2.5e-4).unwrap().unwrap();
    let pts = points(40);
    let mut weights = BlobWeights::default();
    weights.fit(&blob, pts.len());
    blob.compute(&pts, 0, &mut weights);
    let forces: Vec<[f64; 2]> = (0..pts.len())
        .map(|k| [(k as f64 * 0.37).sin(), (k as f64 * 0.91).cos()])
        .collect();
    let mut density = vec![[0.0; 2]; g.len()];
    weights.spread(0, &forces, &mut density, 1.0 / g.cell_area());
    let area = g.cell_area();
    for c in 0..2 {
        let total: f64 = density.iter().map(|d| d[c]).sum::<f64>() * area;
        let want: f64 = forces.iter().map(|f| f[c]).sum();
        assert!((total - want).abs() < 1e-12 * forces.len() as f64);
    }
    // a smooth field u, interpolated: ⟨S f, u⟩ = ⟨f, J u⟩
    let uv: Vec<[f64; 2]> = (0..g.len())
        .map(|k| {
            let (i, j) = ((k % g.nx) as f64, (k / g.nx) as f64);
            [(0.1 * i).sin() + 0.3, (0.07 * j).cos() * 2.0]
        })
        .collect();
    let mut vel = vec![[0.0; 2]; pts.len()];
    weights.interpolate(0, &uv, g.nx, &mut vel);
    let lhs: f64 = density
        .iter()
        .zip(&uv)
        .map(|(d, u)| d[0] * u[0] + d[1] * u[1])
        .sum::<f64>()
        * area;
    let rhs: f64 = forces
        .iter()
        .zip(&vel)
        .map(|(f, v)| f[0] * v[0] + f[1] * v[1])
        .sum();
    assert!(
        (lhs - rhs).abs() <= 1e-12 * rhs.abs().max(1.0),
        "{lhs} vs {rhs}"
    );
}

#[test]
fn blob_of_width_8h_is_the_cosine_bump_and_4h_is_the_grid_kernel() {
    // at 256×128 a 2.5 µm blob spans 8h: the continuous bump
    // (1 + cos(πr/W))/(2W)·h sampled at the nodes, no renormalisation needed
    let g = Grid::new(256, 128, 80e-4, 40e-4);
    let blob = Blob::new(&g, 2.5e-4).unwrap().unwrap();
    let x = 31.3e-4;
    let mut ws = BlobWeights::default();
    ws.fit(&blob, 1);
    blob.compute(&[[x, 20e-4]], 0, &mut ws);
    let (_, wx) = ws.axis(0, 0);
    let w = 1.25e-4;
    let first = ((x - w) / g.hx).floor() as i64 + 1;
    assert_eq!(wx.len(), 8);
    for (m, &got) in wx.iter().enumerate() {
        let r = (first + m as i64) as f64 * g.hx - x;
        let want = (1.0 + (std::f64::consts::PI * r / w).cos()) / (2.0 * w) * g.hx;
        assert!((got - want).abs() < 1e-13, "node {m}");
    }
    // a width of at most 4h is the grid kernel: no blob
    let paper = Grid::new(128, 64, 80e-4, 40e-4);
    assert!(Blob::new(&paper, 2.5e-4).unwrap().is_none());
    assert!(Blob::new(&paper, 1.0e-4).unwrap().is_none());
    // and the cosine kernel's weights are the 4h bump's
    let k = KernelWeights::compute(DeltaKernel::Cosine, &paper, [x, 20e-4]);
    let sum: f64 = k.wx.iter().sum();
    assert!((sum - 1.0).abs() < 1e-15);
    // a blob too wide for the grid is refused with the count
    let err = Blob::new(&Grid::new(64, 32, 80e-4, 40e-4), 70e-4).unwrap_err();
    assert!(err.contains("nodes"), "{err}");
}
