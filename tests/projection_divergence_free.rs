//! The exact projection: D₀·u = 0 to round-off on any grid, and the modes
//! where the centred-difference symbol vanishes (k = 0, Nyquist) handled
//! explicitly (SPEC §3).
use biofilm_ib::numerics::fluid::FluidSolver;
use biofilm_ib::numerics::grid::Grid;
use biofilm_ib::studies::validation::projection_divergence;

/// The force density as the solver takes it: `(fx, fy)` per node.
fn pack(fx: &[f64], fy: &[f64]) -> Vec<[f64; 2]> {
    fx.iter().zip(fy).map(|(&a, &b)| [a, b]).collect()
}

#[test]
fn projected_random_fields_are_divergence_free() {
    // Even and odd sizes (odd ones have no Nyquist mode), non-square.
    for (nx, ny) in [(32, 16), (33, 17), (16, 48), (128, 64)] {
        let d = projection_divergence(nx, ny, 11);
        assert!(d <= 1e-10, "{nx}×{ny}: relative divergence {d:.3e}");
    }
}

#[test]
fn mean_mode_is_moved_by_the_net_force_alone() {
    let g = Grid::new(16, 8, 2.0, 1.0);
    let (rho, dt) = (2.0, 0.01);
    let mut s = FluidSolver::new(g, rho, 0.3, dt);
    let mut u = vec![0.5; g.len()];
    let mut v = vec![-0.25; g.len()];
    let fx = vec![3.0; g.len()];
    let fy = vec![1.0; g.len()];
    s.step(&mut u, &mut v, &pack(&fx, &fy));
    for k in 0..g.len() {
        assert!((u[k] - (0.5 + dt * 3.0 / rho)).abs() < 1e-14);
        assert!((v[k] - (-0.25 + dt * 1.0 / rho)).abs() < 1e-14);
    }
}

#[test]
fn nyquist_modes_are_not_projected_but_are_diffused() {
    // u = (−1)^i along x: D₀ does not see it (sin(π) = 0), so no pressure acts;
    // the five-point Laplacian damps it by 1/(1 + νΔt·4/hx²) per step.
    let g = Grid::new(16, 8, 1.0, 0.5);
    let (rho, mu, dt) = (1.0, 0.01, 0.01);
    let mut s = FluidSolver::new(g, rho, mu, dt);
    s.set_advection(false);
    let mut u: Vec<f64> = (0..g.len())
        .map(|k| {
            if (k % g.nx).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            }
        })
        .collect();
    let mut v = vec![0.0; g.len()];
    // and a y-Nyquist component in v: (−1)^j
    for (k, vv) in v.iter_mut().enumerate() {
        *vv = if (k / g.nx).is_multiple_of(2) {
            0.5
        } else {
            -0.5
        };
    }
    let zero = vec![0.0; g.len()];
    s.step(&mut u, &mut v, &pack(&zero, &zero));
    let damp_x = 1.0 / (1.0 + mu / rho * dt * 4.0 / (g.hx * g.hx));
    let damp_y = 1.0 / (1.0 + mu / rho * dt * 4.0 / (g.hy * g.hy));
    for k in 0..g.len() {
        let ue = if (k % g.nx).is_multiple_of(2) {
            damp_x
        } else {
            -damp_x
        };
        let ve = if (k / g.nx).is_multiple_of(2) {
            0.5 * damp_y
        } else {
            -0.5 * damp_y
        };
        assert!((u[k] - ue).abs() < 1e-13, "u[{k}] = {} vs {ue}", u[k]);
        assert!((v[k] - ve).abs() < 1e-13, "v[{k}] = {} vs {ve}", v[k]);
    }
}

#[test]
fn a_gradient_is_removed_entirely() {
    // u = ∇φ (discretely, D₀φ) projects to zero.
    let g = Grid::new(24, 20, 1.0, 1.0);
    let phi: Vec<f64> = (0..g.len())
        .map(|k| {
            let [x, y] = g.node(k % g.nx, k / g.nx);
            (2.0 * std::f64::consts::PI * x).sin() * (4.0 * std::f64::consts::PI * y).cos()
                + (2.0 * std::f64::consts::PI * y).sin()
        })
        .collect();
    let mut u = vec![0.0; g.len()];
    let mut v = vec![0.0; g.len()];
    for j in 0..g.ny {
        for i in 0..g.nx {
            let k = g.idx(i, j);
            u[k] = (phi[g.idx((i + 1) % g.nx, j)] - phi[g.idx((i + g.nx - 1) % g.nx, j)])
                / (2.0 * g.hx);
            v[k] = (phi[g.idx(i, (j + 1) % g.ny)] - phi[g.idx(i, (j + g.ny - 1) % g.ny)])
                / (2.0 * g.hy);
        }
    }
    let scale = u.iter().chain(&v).fold(0.0f64, |a, b| a.max(b.abs()));
    let mut s = FluidSolver::new(g, 1.0, 1.0, 1.0);
    s.project(&mut u, &mut v);
    let left = u.iter().chain(&v).fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(left <= 1e-12 * scale, "left {left:.3e} of {scale:.3e}");
}

#[test]
fn mixed_nyquist_modes_project_only_the_seen_direction() {
    // Mode (kx = nx/2, ky = 1): the symbol is s = (0, s_y). A field along x
    // there is divergence-free (D₀ₓ cannot see it) and stays; a field along y
    // has D₀ᵧ·v ≠ 0 and no divergence-free part, so it is removed entirely.
    let g = Grid::new(16, 12, 1.0, 0.75);
    let mut s = FluidSolver::new(g, 1.0, 1.0, 1.0);
    let phase = |k: usize| {
        let (i, j) = (k % g.nx, k / g.nx);
        let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
        (sign, 2.0 * std::f64::consts::PI * j as f64 / g.ny as f64)
    };
    let u0: Vec<f64> = (0..g.len())
        .map(|k| {
            let (s, t) = phase(k);
            s * t.cos()
        })
        .collect();
    let mut u = u0.clone();
    let mut v: Vec<f64> = (0..g.len())
        .map(|k| {
            let (s, t) = phase(k);
            s * t.sin()
        })
        .collect();
    s.project(&mut u, &mut v);
    for k in 0..g.len() {
        assert!((u[k] - u0[k]).abs() < 1e-13, "u kept at {k}");
        assert!(v[k].abs() < 1e-13, "v removed at {k}: {}", v[k]);
    }
}

#[test]
fn a_gradient_force_makes_pressure_not_flow() {
    // f = A cos(2πx/L) = D₀φ with φ = A sin(2πx/L)·h/sin(2πh/L): no flow, p = φ.
    let g = Grid::new(32, 16, 1.0, 0.5);
    let (rho, dt) = (1.0, 1e-3);
    let mut s = FluidSolver::new(g, rho, 0.1, dt);
    let k = 2.0 * std::f64::consts::PI;
    let fx: Vec<f64> = (0..g.len())
        .map(|n| 3.0 * (k * g.node(n % g.nx, n / g.nx)[0]).cos())
        .collect();
    let fy = vec![0.0; g.len()];
    let (mut u, mut v) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    s.step(&mut u, &mut v, &pack(&fx, &fy));
    assert!(
        u.iter().chain(&v).all(|x| x.abs() < 1e-12),
        "the force is a gradient: no flow"
    );
    let mut p = vec![0.0; g.len()];
    s.pressure(&mut p);
    let shape = g.hx / (k * g.hx).sin();
    for (n, pn) in p.iter().enumerate() {
        let want = 3.0 * (k * g.node(n % g.nx, n / g.nx)[0]).sin() * shape;
        assert!((pn - want).abs() < 1e-10, "p at {n}: {pn} vs {want}");
    }
}

#[test]
fn a_discrete_gradient_in_any_direction_is_all_pressure() {
    // f = D₀φ for a φ with x-only, y-only (the kx = 0 column), mixed and
    // x-Nyquist (kx = nx/2, the other self-conjugate column) parts: from
    // rest the step makes no flow and the pressure is φ (zero mean).
    let g = Grid::new(32, 16, 1.0, 0.5);
    let (rho, dt) = (1.0, 1e-3);
    let mut s = FluidSolver::new(g, rho, 0.1, dt);
    let (kx, ky) = (2.0 * std::f64::consts::PI, 4.0 * std::f64::consts::PI);
    let phi = |i: usize, j: usize| {
        let [x, y] = g.node(i % g.nx, j % g.ny);
        let sign = if (i % g.nx).is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        2.0 * (kx * x).sin() * (ky * y).cos()
            + 0.5 * (ky * y).cos()
            + 0.3 * sign * (ky * y).sin()
            + 0.2 * (2.0 * kx * x).cos()
    };
    let (nx, ny) = (g.nx, g.ny);
    let mut fx = vec![0.0; g.len()];
    let mut fy = vec![0.0; g.len()];
    for j in 0..ny {
        for i in 0..nx {
            fx[j * nx + i] = (phi(i + 1, j) - phi(i + nx - 1, j)) / (2.0 * g.hx);
            fy[j * nx + i] = (phi(i, j + 1) - phi(i, j + ny - 1)) / (2.0 * g.hy);
        }
    }
    let (mut u, mut v) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    s.step(&mut u, &mut v, &pack(&fx, &fy));
    let fmax = fx.iter().chain(&fy).fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(
        u.iter().chain(&v).all(|x| x.abs() < 1e-12 * fmax),
        "a gradient force makes no flow"
    );
    let mut p = vec![0.0; g.len()];
    s.pressure(&mut p);
    let mean = (0..g.len()).map(|n| phi(n % nx, n / nx)).sum::<f64>() / g.len() as f64;
    for (n, pn) in p.iter().enumerate() {
        let want = phi(n % nx, n / nx) - mean;
        assert!(
            (pn - want).abs() < 1e-10,
            "p at ({}, {}): {pn} vs {want}",
            n % nx,
            n / nx
        );
    }
}
