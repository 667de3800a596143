//! `fluid.scheme = "divergence-free"`: the pair of kernels against their
//! definition (the box average of the grid kernel, by quadrature), the
//! interpolated velocity against the plain reference (the curl of the
//! interpolated stream function, computed by FFT), its divergence, the
//! spreading's adjointness, and the area the peer's ellipse keeps.
use biofilm_ib::numerics::delta::{
    interpolate_divergence_free, spread_divergence_free, DeltaKernel, PairWeights, Scheme,
};
use biofilm_ib::numerics::fluid::FluidSolver;
use biofilm_ib::numerics::grid::Grid;
use biofilm_ib::numerics::stream::StreamFunction;
use biofilm_ib::scenario::{Scenario, ScenarioError};
use biofilm_ib::studies::validation::{peer_ellipse, test_rng};
use rand::Rng;

/// `½∫_{d−1}^{d+1} φ` by composite Simpson over the kernel's smooth pieces
/// (breaks at the integers), 200 intervals per unit.
fn box_average(kernel: DeltaKernel, d: f64) -> f64 {
    let (a, b) = (d - 1.0, d + 1.0);
    let mut cuts = vec![a];
    let mut k = a.floor() + 1.0;
    while k < b {
        cuts.push(k);
        k += 1.0;
    }
    cuts.push(b);
    let mut sum = 0.0;
    for w in cuts.windows(2) {
        let n = 200;
        let h = (w[1] - w[0]) / n as f64;
        for i in 0..n {
            let x0 = w[0] + i as f64 * h;
            sum += h / 6.0 * (kernel.phi(x0) + 4.0 * kernel.phi(x0 + 0.5 * h) + kernel.phi(x0 + h));
        }
    }
    0.5 * sum
}

#[test]
fn wide_kernel_is_the_box_average_of_the_grid_kernel_and_sums_to_one() {
    for kernel in DeltaKernel::ALL {
        for i in 0..=40 {
            let r = i as f64 / 40.0 * 0.999_999;
            let w = kernel.wide_weights6(r);
            let sum: f64 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "{kernel:?} r = {r}: Σ = {sum}");
            for (m, &wm) in w.iter().enumerate() {
                let d = m as f64 - 2.0 - r;
                let want = box_average(kernel, d);
                assert!(
                    (wm - want).abs() < 1e-9,
                    "{kernel:?} r = {r}, node {}: {wm} against the quadrature's {want}",
                    m as i64 - 2
                );
            }
        }
    }
}

/// A discretely divergence-free field on an odd grid (no checkerboard modes
/// outside the stream function's reach).
fn projected_field(grid: Grid, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = test_rng(seed);
    let mut u: Vec<f64> = (0..grid.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut v: Vec<f64> = (0..grid.len()).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut fluid = FluidSolver::new(grid, 1.0, 0.01, 1e-3);
    fluid.project(&mut u, &mut v);
    (u, v)
}

fn pack(u: &[f64], v: &[f64]) -> Vec<[f64; 2]> {
    u.iter().zip(v).map(|(&a, &b)| [a, b]).collect()
}

fn interpolate(kernel: DeltaKernel, grid: &Grid, uv: &[[f64; 2]], p: [f64; 2]) -> [f64; 2] {
    let w = [PairWeights::compute(kernel, grid, p)];
    let mut out = [[0.0; 2]];
    interpolate_divergence_free(grid, &w, uv, grid.nx, &mut out);
    out[0]
}

/// `Ψ(X) = Σ ψ φ̃(xᵢ − X) φ̃(yⱼ − Y)`, the stream function interpolated
/// with the wide kernel, by the weights' definition alone.
fn psi_at(kernel: DeltaKernel, grid: &Grid, psi: &[f64], p: [f64; 2]) -> f64 {
    let w = PairWeights::compute(kernel, grid, p);
    let mut s = 0.0;
    for b in 0..6 {
        for a in 0..6 {
            s += psi[w.jy[b] as usize * grid.nx + w.ix[a] as usize] * w.wide_x[a] * w.wide_y[b];
        }
    }
    s
}

#[test]
fn interpolated_velocity_is_the_curl_of_the_interpolated_stream_function() {
    for (nx, ny, kernel) in [
        (33, 17, DeltaKernel::Cosine),
        (15, 21, DeltaKernel::Peskin4),
    ] {
        let grid = Grid::new(nx, ny, 1.0, 1.3);
        let (u, v) = projected_field(grid, 7);
        let uv = pack(&u, &v);
        let mut sf = StreamFunction::new(grid);
        sf.compute(&u, &v);
        let (psi, mean) = (sf.psi(), sf.mean());
        let mut rng = test_rng(8);
        let e = 1e-5 * grid.hx;
        let scale = u.iter().chain(&v).fold(0.0f64, |m, x| m.max(x.abs()));
        for _ in 0..100 {
            let p = [rng.gen_range(-0.5..1.5), rng.gen_range(-0.5..1.8)];
            let got = interpolate(kernel, &grid, &uv, p);
            let dy = (psi_at(kernel, &grid, psi, [p[0], p[1] + e])
                - psi_at(kernel, &grid, psi, [p[0], p[1] - e]))
                / (2.0 * e);
            let dx = (psi_at(kernel, &grid, psi, [p[0] + e, p[1]])
                - psi_at(kernel, &grid, psi, [p[0] - e, p[1]]))
                / (2.0 * e);
            let want = [dy + mean[0], -dx + mean[1]];
            for c in 0..2 {
                assert!(
                    (got[c] - want[c]).abs() < 1e-6 * scale,
                    "{nx}×{ny} {kernel:?} at {p:?}: {got:?} against ∇⊥Ψ {want:?}"
                );
            }
            // and its divergence, by centred differences in X
            let div = (interpolate(kernel, &grid, &uv, [p[0] + e, p[1]])[0]
                - interpolate(kernel, &grid, &uv, [p[0] - e, p[1]])[0]
                + interpolate(kernel, &grid, &uv, [p[0], p[1] + e])[1]
                - interpolate(kernel, &grid, &uv, [p[0], p[1] - e])[1])
                / (2.0 * e);
            assert!(
                div.abs() * grid.hx < 1e-6 * scale,
                "{nx}×{ny} {kernel:?} at {p:?}: ∇·U = {div:e}"
            );
        }
    }
}

#[test]
fn spreading_is_the_adjoint_of_the_interpolation() {
    let grid = Grid::new(24, 16, 2.0, 1.5);
    let mut rng = test_rng(9);
    let points: Vec<[f64; 2]> = (0..40)
        .map(|_| [rng.gen_range(-1.0..3.0), rng.gen_range(-1.0..2.5)])
        .collect();
    let forces: Vec<[f64; 2]> = (0..40)
        .map(|_| [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)])
        .collect();
    let uv: Vec<[f64; 2]> = (0..grid.len())
        .map(|_| [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)])
        .collect();
    for kernel in DeltaKernel::ALL {
        let w: Vec<PairWeights> = points
            .iter()
            .map(|&p| PairWeights::compute(kernel, &grid, p))
            .collect();
        let mut f = vec![[0.0; 2]; grid.len()];
        spread_divergence_free(&grid, &w, &forces, &mut f);
        let mut vel = vec![[0.0; 2]; points.len()];
        interpolate_divergence_free(&grid, &w, &uv, grid.nx, &mut vel);
        let lhs: f64 = f
            .iter()
            .zip(&uv)
            .map(|(a, b)| (a[0] * b[0] + a[1] * b[1]) * grid.cell_area())
            .sum();
        let rhs: f64 = forces
            .iter()
            .zip(&vel)
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
            .sum();
        assert!(
            (lhs - rhs).abs() < 1e-12 * rhs.abs().max(1.0),
            "{kernel:?}: {lhs} vs {rhs}"
        );
        // and a spread force is conserved
        let total: f64 = f.iter().map(|a| a[0] * grid.cell_area()).sum();
        let want: f64 = forces.iter().map(|a| a[0]).sum();
        assert!(
            (total - want).abs() < 1e-12,
            "{kernel:?}: {total} vs {want}"
        );
    }
}

/// The pyIB2d comparison's ellipse keeps its area with the new scheme (the
/// issue's target, ≤ 1 %) where the standard one loses over 5 %.
#[test]
fn peer_ellipse_keeps_its_area_with_the_divergence_free_scheme() {
    for n in [32, 64] {
        let d = peer_ellipse(n, Scheme::DivergenceFree, None);
        let s = peer_ellipse(n, Scheme::Standard, None);
        assert!(
            d.worst_area_change <= 0.01,
            "{n}²: {:?}",
            d.worst_area_change
        );
        assert!(s.area_change < -0.05, "{n}²: standard {}", s.area_change);
    }
}

#[test]
fn divergence_free_scheme_without_the_grid_kernel_is_refused() {
    // Finer along both axes, and finer along x only (the fixed-width delta
    // is active as soon as one axis is fine enough for it).
    for (nx, ny) in [(256, 128), (256, 64)] {
        let e = Scenario::load(
            "fig2-motile-strong",
            &[
                "fluid.scheme=divergence-free".into(),
                format!("domain.nx={nx}"),
                format!("domain.ny={ny}"),
            ],
        )
        .unwrap_err();
        assert!(matches!(e, ScenarioError::Invalid { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("fluid.scheme") && msg.contains("grid-kernel"),
            "{nx}×{ny}: {msg}"
        );
    }
    // The same with the grid kernel, and on the paper's grid, is fine.
    for sets in [
        vec![
            "fluid.delta_spreading=grid-kernel",
            "domain.nx=256",
            "domain.ny=128",
        ],
        vec![],
    ] {
        let mut sets: Vec<String> = sets.into_iter().map(String::from).collect();
        sets.push("fluid.scheme=divergence-free".into());
        Scenario::load("fig2-motile-strong", &sets).unwrap();
    }
}
