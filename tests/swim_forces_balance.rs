//! The two flagellar point forces (Eqs. 5–7 as corrected in SPEC §4): equal
//! and opposite, behind the cell at the paper's offsets, transverse to the
//! axis, pointing toward it, flipping every half period.
use biofilm_ib::model::microbe::{swim_forces, SwimParams};

fn params() -> SwimParams {
    SwimParams {
        enabled: true,
        force: 2.4e-3,
        wavelength: 2e-4,
        amplitude: 1e-4,
        period: 0.01,
        radius: 0.5e-4,
    }
}

#[test]
fn the_model_spreads_exactly_the_swimming_forces_and_no_net_force() {
    // A lone swimmer at rest in its reference shape: in the first step the
    // spread force density is that of its two swimming points alone.
    use biofilm_ib::model::Model;
    use biofilm_ib::numerics::delta::{spread, KernelWeights};
    use biofilm_ib::numerics::grid::Grid;
    use biofilm_ib::scenario::Scenario;
    let sc = Scenario::load(
        "lone-swimmer",
        &["domain.nx=64".into(), "domain.ny=32".into()],
    )
    .unwrap();
    let mut m = Model::from_scenario(&sc).unwrap();
    let cell = m.state.cells[0].clone();
    let theta = cell.swim_direction(&m.params.ring_basis);
    let expected = swim_forces(
        &m.params.swim,
        cell.ring.centroid(),
        theta,
        0.0,
        cell.motility.phase,
    );
    let density = m.spread_only().to_vec();
    let g: Grid = m.params.grid;
    let mut e = vec![[0.0; 2]; g.len()];
    let w: Vec<KernelWeights> = expected
        .iter()
        .map(|(x, _)| KernelWeights::compute(m.params.kernel, &g, *x))
        .collect();
    let f: Vec<[f64; 2]> = expected.iter().map(|(_, f)| *f).collect();
    spread(&g, &w, &f, &mut e);
    let (ex, ey): (Vec<f64>, Vec<f64>) = e.iter().map(|f| (f[0], f[1])).unzip();
    let (fx, fy): (Vec<f64>, Vec<f64>) = density.iter().map(|f| (f[0], f[1])).unzip();
    let scale = ex.iter().chain(&ey).fold(0.0f64, |a, b| a.max(b.abs()));
    let diff = (0..g.len())
        .map(|k| (fx[k] - ex[k]).abs().max((fy[k] - ey[k]).abs()))
        .fold(0.0, f64::max);
    // the ring and walls at rest contribute only round-off
    assert!(diff <= 1e-9 * scale, "difference {diff:e} of {scale:e}");
    let net = [
        fx.iter().sum::<f64>() * g.cell_area(),
        fy.iter().sum::<f64>() * g.cell_area(),
    ];
    assert!(
        net[0].abs() < 1e-12 * m.params.swim.force && net[1].abs() < 1e-12 * m.params.swim.force,
        "net {net:?}"
    );
}

#[test]
fn forces_sit_behind_the_cell_and_point_toward_the_axis() {
    let p = params();
    let c = [4e-3, 2e-3];
    let theta = 0.6f64;
    let (e, n) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
    for (t, sigma) in [(0.001, 1.0), (0.006, -1.0), (0.011, 1.0)] {
        let f = swim_forces(&p, c, theta, t, 0.0);
        let local = |x: [f64; 2]| {
            let d = [x[0] - c[0], x[1] - c[1]];
            (d[0] * e[0] + d[1] * e[1], d[0] * n[0] + d[1] * n[1])
        };
        let (a1, b1) = local(f[0].0);
        let (a2, b2) = local(f[1].0);
        assert!((a1 - (-p.radius - 3.0 * p.wavelength / 8.0)).abs() < 1e-15);
        assert!((a2 - (-p.radius - 7.0 * p.wavelength / 8.0)).abs() < 1e-15);
        assert!(
            (b1 - sigma * p.amplitude).abs() < 1e-15 && (b2 + sigma * p.amplitude).abs() < 1e-15
        );
        for (x, g) in f {
            let (_, y) = local(x);
            let along = g[0] * e[0] + g[1] * e[1];
            let across = g[0] * n[0] + g[1] * n[1];
            assert!(along.abs() < 1e-18, "transverse to the axis");
            assert!(
                (across + y.signum() * p.force).abs() < 1e-15,
                "toward the axis: f = −sign(y) F_s n"
            );
        }
    }
}

#[test]
fn the_phase_offset_shifts_the_flip() {
    let p = params();
    let a = swim_forces(&p, [0.0, 0.0], 0.0, 0.001, 0.0);
    let b = swim_forces(&p, [0.0, 0.0], 0.0, 0.001, 0.5);
    assert_eq!(
        a[0].1[1], -b[0].1[1],
        "half a period of phase flips the forces"
    );
}
