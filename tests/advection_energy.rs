//! The skew-symmetric advection term does no work on a discretely
//! divergence-free field: Σ u·S(u) = 0 to round-off (why the form is used).
use biofilm_ib::numerics::fluid::{advection, neighbour_tables, FluidSolver};
use biofilm_ib::numerics::grid::Grid;

#[test]
fn skew_symmetric_advection_conserves_kinetic_energy() {
    let g = Grid::new(32, 24, 1.0, 0.75);
    let mut u: Vec<f64> = (0..g.len())
        .map(|k| ((k * 7919 % 1013) as f64 / 1013.0) - 0.5)
        .collect();
    let mut v: Vec<f64> = (0..g.len())
        .map(|k| ((k * 104729 % 997) as f64 / 997.0) - 0.5)
        .collect();
    FluidSolver::new(g, 1.0, 1.0, 1.0).project(&mut u, &mut v);
    let (xp, xm) = neighbour_tables(g.nx);
    let mut su = vec![0.0; g.len()];
    let mut sv = vec![0.0; g.len()];
    advection(&g, &xp, &xm, &u, &v, &mut su, &mut sv);
    let work: f64 = (0..g.len()).map(|k| u[k] * su[k] + v[k] * sv[k]).sum();
    let scale: f64 = (0..g.len())
        .map(|k| (u[k] * su[k]).abs() + (v[k] * sv[k]).abs())
        .sum();
    assert!(
        work.abs() <= 1e-12 * scale,
        "work {work:.3e} vs scale {scale:.3e}"
    );
}
