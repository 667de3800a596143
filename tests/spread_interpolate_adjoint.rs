//! Discrete delta functions: spreading conserves total force, spreading and
//! interpolation are adjoint, for both kernels (SPEC §3, §10); the kernels
//! match their formulas and their moment conditions.
use biofilm_ib::numerics::delta::{sin_cos_quarter, DeltaKernel, KernelWeights};
use biofilm_ib::numerics::grid::Grid;
use biofilm_ib::studies::validation::spread_interpolate_identities;

#[test]
fn spreading_conserves_force_and_is_adjoint_to_interpolation() {
    for kernel in DeltaKernel::ALL {
        for seed in [1, 2, 3] {
            let (cons, adj) = spread_interpolate_identities(kernel, seed);
            // Sums of ~3000 terms of size ~1: round-off is ~1e-15 relative.
            assert!(
                cons <= 1e-12,
                "{kernel:?}: force conservation error {cons:.3e}"
            );
            assert!(adj <= 1e-12, "{kernel:?}: adjoint error {adj:.3e}");
        }
    }
}

#[test]
fn weights_match_the_kernel_formulas_and_sum_to_one() {
    let g = Grid::new(16, 16, 1.0, 1.0);
    for kernel in DeltaKernel::ALL {
        for k in 0..200 {
            let x = -0.3 + 1.7 * k as f64 / 199.0; // includes points outside [0, 1)
            let w = KernelWeights::compute(kernel, &g, [x, 0.5]);
            let sum: f64 = w.wx.iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "{kernel:?} at {x}: sum {sum}");
            // first moment: Σ (x_i − X) φ = 0 (both kernels)
            let s = x / g.hx;
            let mut m1 = 0.0;
            for a in 0..4 {
                let i = w.ix[a] as f64;
                // unwrap the node index to the image nearest the point
                let xi = i - (g.nx as f64) * ((i - s) / g.nx as f64).round();
                let r = xi - s;
                assert!(
                    (w.wx[a] - kernel.phi(r)).abs() < 1e-14,
                    "{kernel:?} weight at r = {r}"
                );
                m1 += r * w.wx[a];
            }
            // Peskin's kernel has a vanishing first moment; the paper's cosine kernel
            // does not (|Σ r φ| ≤ 0.0215 at r ≈ 0.25), a known property of Eq. 14.
            let bound = if kernel == DeltaKernel::Peskin4 {
                1e-13
            } else {
                0.022
            };
            assert!(m1.abs() < bound, "{kernel:?}: first moment {m1}");
        }
    }
}

#[test]
fn peskin_kernel_has_the_even_odd_condition() {
    // Σ_even φ = Σ_odd φ = ½ and Σ φ² = 3/8 (Peskin 2002, §6).
    for k in 0..50 {
        let r = k as f64 / 50.0;
        let w: Vec<f64> = [-1.0, 0.0, 1.0, 2.0]
            .iter()
            .map(|j| DeltaKernel::Peskin4.phi(r - j))
            .collect();
        assert!((w[0] + w[2] - 0.5).abs() < 1e-14 && (w[1] + w[3] - 0.5).abs() < 1e-14);
        let sq: f64 = w.iter().map(|p| p * p).sum();
        assert!((sq - 0.375).abs() < 1e-14, "Σφ² = {sq}");
    }
}

#[test]
fn fast_sin_cos_is_accurate() {
    for k in 0..=1000 {
        let r = k as f64 / 1000.0;
        let (s, c) = sin_cos_quarter(r);
        let x = std::f64::consts::FRAC_PI_2 * r;
        assert!(
            (s - x.sin()).abs() < 4e-16 && (c - x.cos()).abs() < 4e-16,
            "r = {r}"
        );
    }
}

#[test]
fn batched_weights_equal_point_by_point_weights() {
    // `compute_weights` runs the kernel in SIMD batches of eight points; it
    // must give exactly the numbers of `KernelWeights::compute` (also for a
    // count that is not a multiple of eight, and points off the box).
    let g = Grid::new(64, 32, 80e-4, 40e-4);
    let mut pts: Vec<[f64; 2]> = (0..29)
        .map(|k| {
            let t = k as f64 * 0.713;
            [t.sin() * 90e-4 + 40e-4, t.cos() * 30e-4 - 2e-4]
        })
        .collect();
    // Points on nodes (also negative ones and the seam) and −0.
    let (hx, hy) = (g.hx, g.hy);
    pts.extend([
        [0.0, 0.0],
        [-0.0, -0.0],
        [3.0 * hx, 5.0 * hy],
        [-2.0 * hx, -7.0 * hy],
    ]);
    pts.extend([[64.0 * hx, 32.0 * hy], [63.0 * hx, 31.0 * hy]]);
    for kernel in DeltaKernel::ALL {
        let mut w = vec![KernelWeights::default(); pts.len()];
        biofilm_ib::numerics::delta::compute_weights(kernel, &g, &pts, &mut w);
        for (p, wk) in pts.iter().zip(&w) {
            assert_eq!(
                *wk,
                KernelWeights::compute(kernel, &g, *p),
                "{kernel:?} at {p:?}"
            );
        }
    }
}
