//! The semi-implicit integrator (`time.integrator = "semi-implicit"`,
//! `model::implicit`): its chain solver against a dense reference, its
//! stability at time steps the explicit scheme cannot take, and its accuracy
//! there against the explicit scheme at the paper's Δt.

#![allow(clippy::needless_range_loop)] // the dense reference reads as its formulas

mod common;

use biofilm_ib::model::implicit::ImplicitScheme;
use biofilm_ib::model::Model;
use biofilm_ib::numerics::chain::{ChainMatrix, DenseBatch, DenseSpd, LANES};
use biofilm_ib::numerics::units::UM;
use biofilm_ib::scenario::Scenario;
use biofilm_ib::studies::integrators as si;

/// A small deterministic generator for the random matrices.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// Dense Gaussian elimination with partial pivoting: the reference.
fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// The largest `|xᵢ − yᵢ|`.
fn max_difference(x: &[f64], y: &[f64]) -> f64 {
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Random SPD matrices with the bordered band structure (`n` unknowns,
/// half-bandwidth `kd`, border `p`): the chain solve equals the dense one.
#[test]
fn chain_solve_matches_a_dense_solve() {
    let mut rng = Lcg(7);
    for &(n, kd, p) in &[
        (10, 3, 0),
        (10, 3, 2),
        (24, 5, 4),
        (6, 5, 4),
        (4, 5, 4),
        (512, 3, 2),
        (96, 5, 4),
    ] {
        let m = n - p;
        let mut a = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in 0..i {
                let in_band = i < m && i - j <= kd;
                let bordered = i >= m;
                if in_band || bordered {
                    let v = rng.next();
                    a[i][j] = v;
                    a[j][i] = v;
                }
            }
        }
        // Diagonally dominant, hence SPD.
        for i in 0..n {
            a[i][i] = a[i].iter().map(|v| v.abs()).sum::<f64>() + 0.5 + rng.next().abs();
        }
        let mut c = ChainMatrix::default();
        c.reset(n, kd, p);
        for i in 0..n {
            for j in 0..=i {
                if a[i][j] != 0.0 {
                    c.add(i, j, a[i][j]);
                }
            }
        }
        let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let reference = dense_solve(a, b.clone());
        c.factor().expect("SPD");
        let mut x = b;
        c.solve(&mut x);
        let err = max_difference(&x, &reference);
        let scale = reference.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(
            err <= 1e-12 * scale,
            "n={n} kd={kd} p={p}: error {err:e} of {scale:e}"
        );
    }
}

/// Random dense SPD matrices of the rings' sizes (`2N` unknowns, and sizes
/// that are not multiples of the solve's four running sums), filled
/// through `add` and `entries_mut` alike: the Cholesky solve equals the
/// dense elimination, and an indefinite one is refused.
#[test]
fn dense_cholesky_matches_a_dense_solve() {
    let mut rng = Lcg(11);
    for n in [1, 2, 3, 5, 7, 24, 33, 48] {
        let mut a = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in 0..i {
                let v = rng.next();
                a[i][j] = v;
                a[j][i] = v;
            }
        }
        for i in 0..n {
            a[i][i] = a[i].iter().map(|v| v.abs()).sum::<f64>() + 0.1 + rng.next().abs();
        }
        let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let reference = dense_solve(a.clone(), b.clone());
        let scale = reference.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for through_entries in [false, true] {
            let mut d = DenseSpd::default();
            d.reset(n);
            if through_entries {
                for (e, v) in d.entries_mut().iter_mut().zip(a.iter().flatten()) {
                    *e = *v;
                }
            } else {
                for i in 0..n {
                    for j in 0..=i {
                        d.add(i, j, a[i][j]);
                    }
                }
            }
            d.factor().expect("SPD");
            let mut x = b.clone();
            d.solve(&mut x);
            let err = max_difference(&x, &reference);
            assert!(err <= 1e-12 * scale, "n={n}: error {err:e} of {scale:e}");
        }
    }
    let mut d = DenseSpd::default();
    d.reset(3);
    d.add(0, 0, 1.0);
    d.add(1, 0, 2.0);
    d.add(1, 1, 1.0);
    d.add(2, 2, 1.0);
    assert!(d.factor().is_err());
}

/// The rings' dense matrices, solved [`LANES`] to a batch side by side:
/// every lane's factor and solution are [`DenseSpd`]'s bit for bit, for
/// full and part-full batches, lanes added to a shared base or to the
/// identity, and sizes off the four running sums; of two lanes that are not positive
/// definite, the lower is named.
#[test]
fn dense_batch_is_dense_spd_lane_by_lane() {
    let mut rng = Lcg(23);
    let mut batch = DenseBatch::default();
    for n in [1, 2, 3, 5, 7, 24, 33] {
        // A base the lanes share (as the rings' inverse mobility), SPD.
        let mut base = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..i {
                let v = 0.5 * rng.next();
                base[i * n + j] = v;
                base[j * n + i] = v;
            }
            base[i * n + i] = n as f64;
        }
        let identity: Vec<f64> = (0..n * n)
            .map(|k| if k % (n + 1) == 0 { 1.0 } else { 0.0 })
            .collect();
        for used in 1..=LANES {
            // Lanes that start as the base and are added to (as the rings'
            // Hessians), or that start as the identity and get a whole
            // matrix added.
            let shared = used % 2 == 0;
            let start = if shared { &base } else { &identity };
            batch.reset_to(n, start);
            let mut singles = Vec::new();
            let mut rhs = vec![[0.0; LANES]; n];
            for l in 0..used {
                let mut d = DenseSpd::default();
                d.reset(n);
                d.entries_mut().copy_from_slice(start);
                assert!(batch.fits(n));
                let mut adds = Vec::new();
                for i in 0..n {
                    for j in 0..i {
                        adds.push((i, j, rng.next()));
                    }
                    adds.push((
                        i,
                        i,
                        0.1 + rng.next().abs() + if shared { 0.0 } else { n as f64 },
                    ));
                }
                for &(i, j, v) in &adds {
                    d.add(i, j, v);
                }
                let (lane, mut m) = batch.next_lane();
                assert_eq!(lane, l);
                for &(i, j, v) in &adds {
                    m.add(i, j, v);
                }
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                for (r, v) in rhs.iter_mut().zip(&b) {
                    r[l] = *v;
                }
                d.factor().expect("SPD");
                let mut x = b;
                d.solve(&mut x);
                singles.push(x);
            }
            assert_eq!(batch.len(), used);
            assert_eq!(batch.fits(n), used < LANES);
            batch.factor().expect("SPD");
            batch.solve(&mut rhs);
            for (l, x) in singles.iter().enumerate() {
                for (i, (r, v)) in rhs.iter().zip(x).enumerate() {
                    assert_eq!(
                        r[l].to_bits(),
                        v.to_bits(),
                        "n={n}, lane {l} of {used}, entry {i}"
                    );
                }
            }
            // Lanes without a matrix hold the identity or the base: their
            // solution for a zero right-hand side is zero.
            for r in &rhs {
                assert!(r[used..].iter().all(|v| *v == 0.0));
            }
        }
    }
    // Lane 1 is indefinite in its third column, lane 3 in its second: the
    // lowest lane is named (the rings' order), with its own column.
    let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    batch.reset_to(3, &identity);
    for l in 0..4 {
        let (_, mut m) = batch.next_lane();
        match l {
            1 => m.add(2, 1, 2.0),
            3 => m.add(1, 0, 2.0),
            _ => {}
        }
    }
    assert_eq!(batch.factor().map_err(|(l, e)| (l, e.0)), Err((1, 2)));
}

/// A matrix that is not positive definite is refused, not solved.
#[test]
fn chain_refuses_an_indefinite_matrix() {
    let mut c = ChainMatrix::default();
    c.reset(4, 1, 0);
    c.add(0, 0, 1.0);
    c.add(1, 1, 1.0);
    c.add(1, 0, 2.0);
    c.add(2, 2, 1.0);
    c.add(3, 3, 1.0);
    assert!(c.factor().is_err());
}

fn scenario(preset: &str, sets: &[String]) -> Scenario {
    Scenario::load(preset, sets).expect("valid scenario")
}

fn semi(dt: f64) -> Vec<String> {
    vec![
        format!("time.dt_s={dt:e}"),
        "time.integrator=\"semi-implicit\"".to_string(),
    ]
}

/// An `ImplicitWork` prepared at `dt` for the walls of `m` and `rings`
/// (the cosine kernel's weights at their points), solved for random point
/// velocities `U` of amplitude `amp` (cm/s) from `seed`; returns it and `U`.
fn solved_work(
    m: &Model,
    rings: &[biofilm_ib::model::structure::Ring],
    dt: f64,
    want_increment: bool,
    (seed, amp): (u64, f64),
) -> (biofilm_ib::model::implicit::ImplicitWork, Vec<[f64; 2]>) {
    let scheme = biofilm_ib::model::implicit::ImplicitScheme::BackwardEuler;
    solved_work_by(
        m,
        &m.state.walls,
        rings,
        (dt, scheme),
        want_increment,
        (seed, amp),
    )
}

/// [`solved_work`] for `walls` (e.g. none) and the scheme given.
fn solved_work_by(
    m: &Model,
    walls: &[biofilm_ib::model::structure::Wall],
    rings: &[biofilm_ib::model::structure::Ring],
    (dt, scheme): (f64, biofilm_ib::model::implicit::ImplicitScheme),
    want_increment: bool,
    (seed, amp): (u64, f64),
) -> (biofilm_ib::model::implicit::ImplicitWork, Vec<[f64; 2]>) {
    use biofilm_ib::model::implicit::{ImplicitWork, Weights};
    use biofilm_ib::numerics::delta::{compute_weights, DeltaKernel, KernelWeights};
    let grid = m.params.grid;
    let mut x: Vec<[f64; 2]> = walls.iter().flat_map(|w| w.points.clone()).collect();
    x.extend(rings.iter().flat_map(|r| r.points.clone()));
    let np = x.len();
    let mut w = vec![KernelWeights::default(); np];
    compute_weights(DeltaKernel::Cosine, &grid, &x, &mut w);
    let mut work = ImplicitWork::default();
    work.want_increment = want_increment;
    work.scheme = scheme;
    work.prepare(&grid, 1.0, dt, Weights::Kernel(&w), walls, rings.iter(), np)
        .unwrap();
    let mut rng = Lcg(seed);
    let u: Vec<[f64; 2]> = (0..np)
        .map(|_| [rng.next() * amp, rng.next() * amp])
        .collect();
    work.solve(&u);
    (work, u)
}

/// The channel's walls at 20× the paper's Δt, which the explicit scheme
/// cannot take (it blows up at 2×): the flow reaches the same plane
/// Poiseuille maximum as the explicit run at the paper's Δt, to the
/// discretisation's agreement between the two steady states (the steady
/// state of the semi-implicit scheme is the explicit one's: `V = 0` needs
/// `U = 0`), and the walls stay on their anchors.
#[test]
fn channel_flow_at_twenty_times_the_step_reaches_the_explicit_steady_state() {
    let end = vec!["time.end_s=0.004".to_string()];
    let (u_ex, wall_ex) = si::channel_u_max(&[], None).unwrap();
    let (u_si, wall_si) = si::channel_u_max(&[], Some(2.5e-5)).unwrap();
    assert!(
        ((u_si - u_ex) / u_ex).abs() < 1e-6,
        "u_max {u_si} µm/s against explicit {u_ex} µm/s"
    );
    assert!(
        (wall_si - wall_ex).abs() < 1e-3 * wall_ex.max(1e-6),
        "wall displacement {wall_si} µm against {wall_ex} µm"
    );
    // And the explicit scheme does blow up at 2×, so the test means something.
    let sc = scenario(
        "channel-flow",
        &[end, vec!["time.dt_s=2.5e-6".to_string()]].concat(),
    );
    let mut m = Model::from_scenario(&sc).unwrap();
    assert!((0..sc.end_step()).any(|_| m.step().is_err()));
}

/// The lone swimmer at 20× the paper's Δt swims at the explicit run's
/// speed, within 5 % (the bound), straight.
#[test]
fn lone_swimmer_at_twenty_times_the_step_keeps_its_speed() {
    let (ux, _) = si::swimmer_velocity(&[], None).unwrap();
    let (us, vs) = si::swimmer_velocity(&[], Some(2.5e-5)).unwrap();
    eprintln!(
        "lone swimmer: explicit {ux:.3} µm/s, semi-implicit at 20×: {us:.3} µm/s (lateral {vs:.3})"
    );
    assert!(((us - ux) / ux).abs() < 0.05, "{us} against {ux} µm/s");
    assert!(vs.abs() < 0.1 * ux, "lateral drift {vs} µm/s");
}

/// The implicit force increment `E = −ΔtHV` the solve hands the fluid
/// is the elastic forces' own change along `V`, by finite differences:
/// exactly the Hessian for springs and tethers, and for a ring at its
/// reference shape also for the bending (whose Gauss–Newton part is then
/// the whole Hessian).
#[test]
fn implicit_force_increment_is_the_elastic_forces_derivative() {
    let sc = scenario("lone-swimmer", &semi(2.5e-5));
    let m = Model::from_scenario(&sc).unwrap();
    let mut rings: Vec<_> = m.state.cells.iter().map(|c| c.ring.clone()).collect();
    // A second ring, stretched, for springs away from their rest length
    // (without bending, whose Gauss–Newton part is not its whole Hessian
    // off the reference shape).
    let mut stretched = rings[0].clone();
    stretched.k.bend = 0.0;
    for p in stretched.points.iter_mut() {
        p[0] = 20.0 * UM + 1.3 * (p[0] - 20.0 * UM);
    }
    rings.push(stretched);
    let walls = &m.state.walls;
    // A step short enough that ζ + ΔtH is well conditioned (cond ≈ 10),
    // so that the finite differences along the solved V are accurate.
    let dt = 1e-7;
    for scheme in [ImplicitScheme::BackwardEuler, ImplicitScheme::Rosenbrock] {
        let (work, _) = solved_work_by(&m, walls, &rings, (dt, scheme), true, (3, 100.0));
        increment_is_the_derivative(walls, &rings, &work, dt);
    }
}

/// The rings' part of [`implicit_force_increment_is_the_elastic_forces_derivative`].
fn increment_is_the_derivative(
    walls: &[biofilm_ib::model::structure::Wall],
    rings: &[biofilm_ib::model::structure::Ring],
    work: &biofilm_ib::model::implicit::ImplicitWork,
    dt: f64,
) {
    let v = work.v.clone();
    let e = work.increment.clone();
    // Finite differences of the rings' forces along V.
    let nw: usize = walls.iter().map(|w| w.len()).sum();
    let mut o = nw;
    for (i, ring) in rings.iter().enumerate() {
        let n = ring.len();
        let eps = 1e-6 * UM
            / v[o..o + n]
                .iter()
                .map(|q| q[0].hypot(q[1]))
                .fold(0.0, f64::max);
        let (mut f0, mut f1) = (vec![[0.0; 2]; n], vec![[0.0; 2]; n]);
        ring.elastic_forces(&mut f0);
        let mut moved = ring.clone();
        for (p, q) in moved.points.iter_mut().zip(&v[o..o + n]) {
            p[0] += eps * q[0];
            p[1] += eps * q[1];
        }
        moved.elastic_forces(&mut f1);
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        for k in 0..n {
            for c in 0..2 {
                let fd = dt * (f1[k][c] - f0[k][c]) / eps;
                err = err.max((fd - e[o + k][c]).abs());
                scale = scale.max(fd.abs());
            }
        }
        // Central differences would do better; one-sided ones at this ε are
        // good to ~1e-5 (measured 4e-6 and 1e-6).
        assert!(
            err <= 1e-4 * scale,
            "{:?}, ring {i}: {err:e} against {scale:e}",
            work.scheme
        );
        o += n;
    }
}

/// The Rosenbrock scheme is two backward-Euler solves with the stiffness
/// scaled by γ: `V = γW₁ + (1 − γ)W₂`, `W₂ = R₁W₁`, `R₁ = (I + γZ)⁻¹`.
/// With the diagonal drag `ζ = ρ/(Δt D)`, `Z = ΔtH/ζ ∝ Δt²`, so backward
/// Euler at `√γ Δt` is `R₁`. Checked on Fig. 2's walls (γ of β = 1) and,
/// separately, on a ring and a stretched ring (γ of β = 1.5), to
/// rounding; and the two stages differ from one by far more than that.
/// (The runs' walls and rings are solved mode by mode; the runs in this
/// file — the swimmer, the ellipses, the near-wall cells — take that path
/// with the default form.)
#[test]
fn rosenbrock_is_two_backward_euler_solves() {
    use biofilm_ib::model::implicit::{MODE_MARGIN, WALL_MODE_MARGIN};
    let sc = scenario("fig2-motile-strong", &semi(2.5e-5));
    let m = Model::from_scenario(&sc).unwrap();
    let mut stretched = m.state.cells[0].ring.clone();
    let c = stretched.centroid();
    for p in stretched.points.iter_mut() {
        p[0] = c[0] + 1.3 * (p[0] - c[0]);
    }
    let rings = [m.state.cells[1].ring.clone(), stretched];
    let ros = ImplicitScheme::Rosenbrock;
    let be = ImplicitScheme::BackwardEuler;
    // A step short enough that the walls' and the rings' Z are of order
    // one (at Fig. 2's 2.5e-5 s both are in the stiff limit, where the two
    // schemes agree, R(z) → 1/z).
    let dt = 5e-7;
    for (walls, rings, margin) in [
        (&m.state.walls[..], &[][..], WALL_MODE_MARGIN),
        (&[][..], &rings[..], MODE_MARGIN),
    ] {
        let g = ros.gamma(margin);
        let (v, u) = solved_work_by(&m, walls, rings, (dt, ros), false, (5, 0.1));
        let (w1, _) = solved_work_by(&m, walls, rings, (g.sqrt() * dt, be), false, (5, 0.1));
        // W₂ = R₁W₁: the same work solved again from W₁.
        let mut w2 = solved_work_by(&m, walls, rings, (g.sqrt() * dt, be), false, (5, 0.1)).0;
        w2.solve(&w1.v);
        let (mut err, mut scale, mut apart, mut change) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for k in 0..u.len() {
            for c in 0..2 {
                let want = g * w1.v[k][c] + (1.0 - g) * w2.v[k][c];
                err = err.max((v.v[k][c] - want).abs());
                scale = scale.max(want.abs());
                apart = apart.max((v.v[k][c] - w1.v[k][c]).abs());
                change = change.max((w1.v[k][c] - u[k][c]).abs());
            }
        }
        // To the factorisations' rounding (1.3e-8 measured at a step where
        // the rings' Z reached 1e3).
        assert!(
            err <= 1e-7 * scale,
            "β = {margin}: {err:e} against {scale:e}"
        );
        // The second stage changes what the first one did to U by a part
        // of it, not by rounding.
        assert!(
            apart > 0.05 * change,
            "β = {margin}: one stage is as good: {apart:e} against {change:e}"
        );
    }
}

/// The ellipse relaxing in a quiescent box (it relaxes in about 100 µs,
/// five steps at 20×): the semi-implicit ring's area changes only by the
/// flux of its velocity (`ImplicitWork::ring_areas`), which is the
/// standard kernel's leak. So the change is no worse than the explicit
/// run's at 1×, 10× and 20× the preset's Δt, on the preset's 64² and on
/// 128² (where 20× is beyond the CFL bound), and does not grow with Δt.
/// Measured at 64²: −1.155e-3, −1.130e-3, −1.112e-3 against the explicit
/// −1.349e-3 (which also has the straight-line step's Δt²A(U) term); at
/// 128²: −5.93e-4, −5.83e-4 against −8.02e-4. Before the flux and area
/// steps it was −1.4e-2 at 20×, growing in proportion to Δt.
#[test]
fn ellipse_area_change_at_large_steps_is_no_worse_than_explicit() {
    let run = |n: usize, dt: Option<f64>| {
        let grid = [format!("domain.nx={n}"), format!("domain.ny={n}")];
        si::ellipse_area_change(&grid, dt).unwrap()
    };
    for (n, times) in [(64, &[1.0, 10.0, 20.0][..]), (128, &[1.0, 10.0][..])] {
        let (da_ex, asp_ex) = run(n, None);
        let semis: Vec<(f64, f64)> = times.iter().map(|&k| run(n, Some(k * 1e-6))).collect();
        let das: Vec<String> = semis.iter().map(|s| format!("{:.3e}", s.0)).collect();
        eprintln!("ellipse {n}²: ΔA/A explicit {da_ex:.3e}; semi-implicit {das:?} at {times:?}×");
        for (&k, &(da, asp)) in times.iter().zip(&semis) {
            // No worse than explicit (measured 14–27 % better).
            assert!(
                da.abs() <= da_ex.abs(),
                "{n}², {k}×: {da:e} against {da_ex:e}"
            );
            // Relaxed as far as the explicit run (to 1e-3 at the preset's
            // step, 1e-2 beyond).
            let tol = if k == 1.0 { 1e-3 } else { 1e-2 };
            assert!(
                (asp - asp_ex).abs() < tol,
                "{n}², {k}×: aspect {asp} against {asp_ex}"
            );
        }
        // Not first order in Δt: within 10 % of the 1× change at every
        // step (measured 3.7 % at 20×, 1.7 % at 10× on 128²).
        let da_1 = semis[0].0;
        for &(da, _) in &semis[1..] {
            assert!(
                (da - da_1).abs() < 0.1 * da_1.abs(),
                "{da:e} against {da_1:e} at 1×"
            );
        }
    }
}

/// Where a first-order part remains (docs/NUMERICS.md, "The ring's leak
/// grows with Δt where the ring relaxes slowly"): the ellipse with bending
/// and rest-length springs gains area by the kernel's leak of `U`, which
/// grows with the step. Measured +3.41e-4 explicit against +3.82e-4 at 1×,
/// +5.71e-4 at 20× (1.67 times). Bounds: same sign, within 1.3 times the
/// explicit change at 1× and 2.2 times at 20×, and the 20× change the
/// larger (first order, so this test fails if the remainder grows or if
/// it is removed without the docs saying so).
#[test]
fn slow_ring_area_leak_grows_with_the_step_as_documented() {
    let slow = [
        "cells.bending_modulus_dyn_cm=1e-9".to_string(),
        "cells.rest_length_ratio=1.0".to_string(),
    ];
    let (ex, _) = si::ellipse_area_change(&slow, None).unwrap();
    let (s1, _) = si::ellipse_area_change(&slow, Some(1e-6)).unwrap();
    let (s20, _) = si::ellipse_area_change(&slow, Some(2e-5)).unwrap();
    eprintln!("slow ring ΔA/A: explicit {ex:.3e}; semi-implicit {s1:.3e} (1×), {s20:.3e} (20×)");
    assert!(ex > 0.0 && s1 > 0.0 && s20 > 0.0, "{ex:e} {s1:e} {s20:e}");
    assert!(s1 < 1.3 * ex, "1×: {s1:e} against {ex:e}");
    assert!(
        s20 < 2.2 * ex && s20 > 1.3 * s1,
        "20×: {s20:e} against {ex:e}, 1× {s1:e}"
    );
}

/// The two area steps on their own, on two rings stretched to ellipses (the
/// second clockwise) and random fluid velocities: after `ring_areas` the correction
/// `V − U` carries no flux through the ring (`Φ(V) = Φ(U)` to rounding),
/// and after the points move by `ΔtV`, `keep_ring_areas` puts the ring's
/// area at `Aⁿ + ΔtΦ(U)` to rounding, moving the points by `O(Δt²)`.
#[test]
fn ring_areas_change_only_by_the_fluids_flux() {
    use biofilm_ib::model::structure::{area_rate, polygon_area};
    let sc = scenario("lone-swimmer", &semi(2.5e-5));
    let m = Model::from_scenario(&sc).unwrap();
    let mut ring = m.state.cells[0].ring.clone();
    let c = ring.centroid();
    for p in ring.points.iter_mut() {
        p[0] = c[0] + 1.4 * (p[0] - c[0]);
        p[1] = c[1] + (p[1] - c[1]) / 1.4;
    }
    // A second ring 8 µm along, its points in the other order (clockwise,
    // negative area): the offsets and the orientation.
    let mut other = ring.clone();
    other.translate([8.0 * UM, 0.0]);
    other.points.reverse();
    let rings = [ring, other];
    let nw: usize = m.state.walls.iter().map(|w| w.len()).sum();
    let dt = 2.5e-5;
    let (mut work, u) = solved_work(&m, &rings, dt, false, (11, 0.01));
    let v0 = work.v.clone();
    work.ring_areas(dt, &u, rings.iter(), nw);
    let v = work.v.clone();
    let mut moved = rings.clone();
    let mut o = nw;
    let mut straight = Vec::new();
    let mut targets = Vec::new();
    for (ring, after) in rings.iter().zip(moved.iter_mut()) {
        let n = ring.len();
        let r = o..o + n;
        let flux_u = area_rate(&ring.points, &u[r.clone()]);
        let scale: f64 = u[r.clone()].iter().map(|q| q[0].hypot(q[1])).sum::<f64>() * 1e-4;
        // The plain solve lets the correction through the ring …
        let flux_v0 = area_rate(&ring.points, &v0[r.clone()]);
        assert!(
            (flux_v0 - flux_u).abs() > 1e-3 * scale,
            "{flux_v0:e} against {flux_u:e}"
        );
        // … ring_areas does not.
        let flux_v = area_rate(&ring.points, &v[r.clone()]);
        assert!(
            (flux_v - flux_u).abs() <= 1e-12 * scale,
            "{flux_v:e} against {flux_u:e}"
        );
        for (p, q) in after.points.iter_mut().zip(&v[r]) {
            p[0] += dt * q[0];
            p[1] += dt * q[1];
        }
        let a0 = polygon_area(&ring.points);
        targets.push((a0 + dt * flux_u, a0));
        assert!((polygon_area(&after.points) - targets.last().unwrap().0).abs() > 1e-9 * a0.abs());
        straight.push(after.points.clone());
        o += n;
    }
    assert!(
        polygon_area(&rings[1].points) < 0.0,
        "the second ring is clockwise"
    );
    work.keep_ring_areas(moved.iter_mut());
    for ((after, line), (target, a0)) in moved.iter().zip(&straight).zip(&targets) {
        let a1 = polygon_area(&after.points);
        assert!(
            (a1 - target).abs() <= 1e-13 * a0.abs(),
            "{a1:e} against {target:e}"
        );
        // The straight-line step's area term is Δt²A(V): the projection
        // moves the points by at most about step²/R, against a step of
        // 0.1–1 % of the radius here (measured 0.007 and 0.087 step²/R for
        // the two rings).
        let step = v.iter().map(|q| dt * q[0].hypot(q[1])).fold(0.0, f64::max);
        let shift = after
            .points
            .iter()
            .zip(line)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max);
        let radius = 1.4 * sc.cells.radius_um * UM;
        eprintln!(
            "shift {shift:e}, step {step:e}, step²/R {:e}",
            step * step / radius
        );
        assert!(
            shift < step * step / radius,
            "shift {shift:e}, step {step:e}"
        );
    }
}

/// A swimmer that crosses the periodic seam at 20× the paper's Δt (its
/// ring is shifted by a period when its centroid leaves the box, between the
/// rings' two area steps) moves and keeps its area exactly as its copy half
/// a period along, which never reaches the seam: the box, the walls' points
/// and the fixed-width delta are the same after a shift of 40 µm (64 h), so
/// only rounding may tell the two runs apart.
#[test]
fn swimmer_across_the_seam_matches_its_copy_half_a_period_along() {
    use biofilm_ib::model::structure::polygon_area;
    let run = |x_um: f64| {
        let mut sets = semi(2.5e-5);
        sets.push(format!(
            "initial_cells=[{{center_um=[{x_um}, 20.0], swim_direction_deg=0.0}}]"
        ));
        let mut m = Model::from_scenario(&scenario("lone-swimmer", &sets)).unwrap();
        let mut out = Vec::new();
        for _ in 0..40 {
            for _ in 0..10 {
                m.step().unwrap();
            }
            let ring = &m.state.cells[0].ring;
            out.push((ring.centroid(), polygon_area(&ring.points)));
        }
        out
    };
    let (seam, copy) = (run(79.7), run(39.7));
    let (c0, a0) = (seam[0].0, seam[0].1);
    assert!(c0[0] > 79.7 * UM, "swims along +x: {:.3} µm", c0[0] / UM);
    let last = seam.last().unwrap().0;
    assert!(
        last[0] < 1.0 * UM,
        "crossed the seam and was shifted back into the box: {:.3} µm",
        last[0] / UM
    );
    for ((cs, as_), (cc, ac)) in seam.iter().zip(&copy) {
        let dx = (cs[0] - cc[0] - 40.0 * UM).rem_euclid(80.0 * UM);
        let dx = dx.min(80.0 * UM - dx);
        assert!(
            dx.hypot(cs[1] - cc[1]) < 1e-9 * UM,
            "centroids {:?} and {:?} µm",
            [cs[0] / UM, cs[1] / UM],
            [cc[0] / UM, cc[1] / UM]
        );
        assert!((as_ - ac).abs() < 1e-10 * a0, "areas {as_:e} and {ac:e}");
    }
}

/// The semi-implicit integrator has no divergence-free form: refused with
/// the key, before anything runs.
#[test]
fn semi_implicit_with_the_divergence_free_scheme_is_refused() {
    let e = Scenario::load(
        "ellipse-relaxation",
        &[
            "time.integrator=\"semi-implicit\"".into(),
            "fluid.scheme=\"divergence-free\"".into(),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("time.integrator") && e.contains("divergence-free"),
        "{e}"
    );
}

/// `time.implicit_scheme` names how the semi-implicit step is solved: set
/// with the explicit integrator it is refused by key and value; unset it is
/// Rosenbrock, and a run's scenario.toml leaves it out.
#[test]
fn implicit_scheme_is_the_semi_implicit_integrators_key() {
    for scheme in ["rosenbrock", "backward-euler"] {
        let e = Scenario::load(
            "lone-swimmer",
            &[format!("time.implicit_scheme=\"{scheme}\"")],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("time.implicit_scheme") && e.contains(scheme) && e.contains("semi-implicit"),
            "{e}"
        );
    }
    let sc = scenario("lone-swimmer", &semi(2.5e-5));
    assert_eq!(sc.time.implicit_scheme, None);
    assert!(!sc.to_toml().contains("implicit_scheme"));
    let m = Model::from_scenario(&sc).unwrap();
    assert_eq!(m.params.implicit_scheme, ImplicitScheme::Rosenbrock);
    let set = [
        semi(2.5e-5),
        vec!["time.implicit_scheme=\"backward-euler\"".into()],
    ]
    .concat();
    let sc = scenario("lone-swimmer", &set);
    assert!(sc
        .to_toml()
        .contains("implicit_scheme = \"backward-euler\""));
    let m = Model::from_scenario(&sc).unwrap();
    assert_eq!(m.params.implicit_scheme, ImplicitScheme::BackwardEuler);
    // Unset with the no-slip walls: backward Euler (Fig. 2 over 15 seeds
    // occludes in 11 with it, in 6 with Rosenbrock); set, as set.
    let no_slip = [semi(2.5e-5), vec!["time.walls=\"no-slip\"".into()]].concat();
    let sc = scenario("fig2-motile-strong", &no_slip);
    assert_eq!(sc.time.implicit_scheme, None);
    let m = Model::from_scenario(&sc).unwrap();
    assert_eq!(m.params.implicit_scheme, ImplicitScheme::BackwardEuler);
    let ros = [no_slip, vec!["time.implicit_scheme=\"rosenbrock\"".into()]].concat();
    let m = Model::from_scenario(&scenario("fig2-motile-strong", &ros)).unwrap();
    assert_eq!(m.params.implicit_scheme, ImplicitScheme::Rosenbrock);
    let e = Scenario::load(
        "lone-swimmer",
        &[
            semi(2.5e-5),
            vec!["time.implicit_scheme=\"crank-nicolson\"".into()],
        ]
        .concat(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("implicit_scheme") && e.contains("crank-nicolson"),
        "{e}"
    );
}

/// `time.dt_s = "auto"`: on Fig. 2 the explicit integrator gets the
/// paper's Δt (a third of the tethers' estimate), the semi-implicit one a
/// fifth of the links' estimate, 20× the paper's, lowered to a whole number
/// of steps per link interval; the chosen step is what the scenario then
/// holds. Any other word is refused with the key.
#[test]
fn automatic_step_follows_the_integrator() {
    let dt = |integrator: &str| {
        let sc = scenario(
            "fig2-motile-strong",
            &[
                "time.dt_s=\"auto\"".into(),
                format!("time.integrator=\"{integrator}\""),
            ],
        );
        (sc.time.dt_s, sc.links.interval_s)
    };
    let (ex, every) = dt("explicit");
    assert!((ex / 1.25e-6 - 1.0).abs() < 1e-9, "explicit auto Δt {ex}");
    let (si, _) = dt("semi-implicit");
    let steps = every / si;
    assert!(
        (steps - steps.round()).abs() < 1e-9,
        "{steps} steps per link interval"
    );
    assert!(
        (si / 2.5e-5 - 1.0).abs() < 1e-9,
        "semi-implicit auto Δt {si}"
    );
    let e = Scenario::load("fig2-motile-strong", &["time.dt_s=\"fast\"".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("time.dt_s") && e.contains("auto"), "{e}");
}

/// Fig. 2's channel with its first cells attached (no swimming, no
/// insertion: a near-steady state) at 20× the paper's Δt: the flux past
/// them is the explicit run's within 2 % (measured 0.4 %; with a single
/// drag per ring instead of its modes, +4 %).
#[test]
fn attached_cells_block_the_flow_as_in_the_explicit_run() {
    let (q_ex, l_ex) = si::held_cells_flux(&[], None).unwrap();
    let (q_si, l_si) = si::held_cells_flux(&[], Some(2.5e-5)).unwrap();
    eprintln!("flux: explicit {q_ex:e}, semi-implicit at 20× {q_si:e}; links {l_ex} / {l_si}");
    assert!(
        ((q_si - q_ex) / q_ex).abs() < 0.02,
        "{q_si:e} against {q_ex:e}"
    );
    assert_eq!(l_si, l_ex);
}

/// A semi-implicit run checkpointed halfway and resumed is the
/// uninterrupted run bit for bit: the drag's calibration depends on the
/// parameters alone (a lone ring at the box centre, the walls' anchors),
/// not on the state it resumes from.
#[test]
fn semi_implicit_resume_is_bit_for_bit() {
    let ev = common::assert_resume_is_bit_for_bit(
        "fig2-motile-strong",
        &[
            "time.dt_s=2.5e-5",
            "time.integrator=\"semi-implicit\"",
            "output.interval_s=2.5e-4",
        ],
    );
    assert!(ev.contains("link_formed"), "the run formed links");
}

/// A passive cell 2 µm above the lower wall of Fig. 2's channel, carried
/// from rest (`studies::integrators::near_wall`): the semi-implicit run
/// moves it farther and lifts it from the wall by an amount that grows in
/// proportion to Δt — the walls' and the cell's implicit parts each see
/// the other's fluid only a step late (docs/NUMERICS.md, "Where the
/// semi-implicit integrator is first order"). Measured at 128×64 from
/// 0.01 s to 0.03 s: +0.52 % of the explicit travel at 4×, +2.59 % at 20×
/// (+0.69 % and +3.37 % with the walls' margin at 1.5, as the rings').
/// Bounds: the 20× error below 3 % (it is what Fig. 2's weaker occlusion
/// comes from, so a growth here is a regression; the walls at margin 1.5
/// would fail it), and the ratio of the two errors within ±40 % of the
/// steps' ratio 5 (first order, not worse). A cell 10 µm from the wall
/// (the channel's middle): +0.10 %; bound 0.3 %.
#[test]
fn near_wall_cell_error_is_first_order_in_the_step() {
    let n = biofilm_ib::studies::integrators::near_wall(
        &[2.0, 5.0, 10.0],
        &[4.0, 20.0],
        (0.01, 0.03),
        &[],
    )
    .expect("runs");
    let travel = |row: usize, cell: usize| n.rows[row].2[cell].0;
    let err = |row: usize, cell: usize| travel(row, cell) / travel(0, cell) - 1.0;
    let (e4, e20) = (err(1, 0), err(2, 0));
    eprintln!(
        "near the wall: explicit {:.4} µm, semi-implicit 4× {:+.3} %, 20× {:+.3} %; middle 20× {:+.3} %",
        travel(0, 0),
        100.0 * e4,
        100.0 * e20,
        100.0 * err(2, 2)
    );
    assert!(e20.abs() < 0.03, "20×: {e20:e}");
    let ratio = e20 / e4;
    assert!((3.0..7.0).contains(&ratio), "error ratio 20×/4× = {ratio}");
    assert!(err(2, 2).abs() < 3e-3, "middle: {:e}", err(2, 2));
}

/// `integrators --near-wall --doc PATH` writes that table alone: the
/// explicit row and one row per semi-implicit step, and nothing else runs.
#[test]
fn near_wall_report_from_the_cli() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("near.md");
    common::run_code(
        &[
            "integrators",
            "--near-wall",
            "--doc",
            path.to_str().unwrap(),
        ],
        0,
    );
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("# Passive cells near a wall"));
    assert!(text.contains("Generated by `biofilm-ib integrators --near-wall"));
    let rows = |name: &str| text.lines().filter(|l| l.starts_with(name)).count();
    assert_eq!((rows("| explicit |"), rows("| semi-implicit |")), (1, 3));
    assert!(!text.contains("FFT pairs"), "the rest of the report ran");
}

/// `integrators --accuracy --doc PATH` writes only the accuracy table:
/// one row per case, and on the ellipse the semi-implicit area change no
/// larger than the explicit one (the "no worse than explicit").
#[test]
fn accuracy_report_from_the_cli() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("accuracy.md");
    common::run_code(
        &["integrators", "--accuracy", "--doc", path.to_str().unwrap()],
        0,
    );
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("# Accuracy at a large step"));
    assert!(text.contains("Generated by `biofilm-ib integrators --accuracy"));
    assert!(!text.contains("FFT pairs"), "the rest of the report ran");
    let row = |case: &str| -> Vec<f64> {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("| {case}")))
            .unwrap_or_else(|| panic!("no row {case} in\n{text}"));
        line.split('|')
            .filter_map(|c| c.trim().parse::<f64>().ok())
            .collect()
    };
    // Δt, value, Δt, ×, value, relative difference.
    let e = row("ellipse, 64²");
    assert_eq!(e.len(), 6, "{e:?}");
    assert_eq!(e[3], 20.0);
    assert!(e[4].abs() <= e[1].abs(), "{e:?}");
    let s = row("lone swimmer");
    assert!(s[5].abs() < 0.05, "{s:?}");
}

/// Grown cells (rest shapes unlike the measured ring's) take the scalar
/// drag path, which needs the Gram rows: the growth channel runs with the
/// semi-implicit integrator instead of indexing an empty array.
#[test]
fn semi_implicit_runs_the_growth_channel() {
    let sc = scenario(
        "growth-channel",
        &[
            "time.integrator=\"semi-implicit\"".to_string(),
            "fluid.scheme=\"standard\"".to_string(),
            "time.end_s=0.002".to_string(),
        ],
    );
    let mut m = Model::from_scenario(&sc).unwrap();
    for _ in 0..sc.end_step() {
        m.step().unwrap();
    }
    assert!(m.state.cells.iter().all(|c| c.ring.area().is_finite()));
}

/// The links' rigid solve (`ImplicitWork::link_correction`) assembles its
/// matrix in blocks per linked pair of cells; here its result is checked
/// against the equation written link by link. Fig. 2's seven first cells,
/// linked point to point at random (several links between one pair, both
/// orders of a pair, and links to a wall point), a random `V⁰`: the
/// correction `V − V⁰` is a rigid motion `Rδ` of each cell, and `δ` solves
/// `(M_R⁻¹ + ΔtRᵀK_LR)δ = −ΔtRᵀK_LV⁰` to the solve's 1e-10 (checked at
/// 1e-8 of the right-hand side).
#[test]
fn links_rigid_solve_meets_its_equation_link_by_link() {
    use biofilm_ib::model::implicit::{ImplicitWork, RigidMobility};
    let RandomLinks {
        rings,
        starts,
        nw,
        np,
        ends,
    } = random_links();
    let nc = rings.len();
    // A rigid mobility of the order of the calibrated one (µm-sized cell).
    // Links 10× stiffer than the cells' drag over a step: strongly coupled.
    let (dt, k) = (2.5e-5, 1.0e5);
    let inv = [3.0e-1, 0.02, 0.0, 0.02, 2.5e-1, 0.0, 0.0, 0.0, 1.0e-9];
    let mut work = ImplicitWork::default();
    work.scheme = ImplicitScheme::BackwardEuler;
    work.rigid = Some(RigidMobility { inv });
    work.link_ends = ends.clone();
    let mut rng = Lcg(9);
    let v0: Vec<[f64; 2]> = (0..np)
        .map(|_| [rng.next() * 0.01, rng.next() * 0.01])
        .collect();
    work.v = v0.clone();
    work.link_correction(dt, k, rings.iter(), nw);
    // δ of each cell from its first two points' corrections.
    let cen: Vec<[f64; 2]> = rings.iter().map(|r| r.centroid()).collect();
    let lever = |p: usize, c: usize| {
        let q = rings[c].points[p - starts[c]];
        [q[0] - cen[c][0], q[1] - cen[c][1]]
    };
    let mut delta = vec![[0.0f64; 3]; nc];
    for c in 0..nc {
        let (p, q) = (starts[c], starts[c] + 1);
        let dv = |i: usize| [work.v[i][0] - v0[i][0], work.v[i][1] - v0[i][1]];
        let (rp, rq) = (lever(p, c), lever(q, c));
        // dv = W + Ω r^⊥: Ω from the difference of the two points.
        let (dp, dq) = (dv(p), dv(q));
        let dr = [rq[0] - rp[0], rq[1] - rp[1]];
        let om =
            ((dq[1] - dp[1]) * dr[0] - (dq[0] - dp[0]) * dr[1]) / (dr[0] * dr[0] + dr[1] * dr[1]);
        delta[c] = [dp[0] + om * rp[1], dp[1] - om * rp[0], om];
        // Every point of the cell moved by that rigid motion.
        for i in starts[c]..starts[c + 1] {
            let r = lever(i, c);
            let want = [delta[c][0] - om * r[1], delta[c][1] + om * r[0]];
            let got = dv(i);
            let tol = 1e-9 * (want[0].abs() + want[1].abs()).max(1e-12);
            assert!((got[0] - want[0]).abs() <= tol && (got[1] - want[1]).abs() <= tol);
        }
    }
    // The equation, link by link.
    let rigid_v = |c: usize, r: [f64; 2]| {
        [
            delta[c][0] - delta[c][2] * r[1],
            delta[c][1] + delta[c][2] * r[0],
        ]
    };
    let mut lhs: Vec<[f64; 3]> = delta
        .iter()
        .map(|d| {
            let mut out = [0.0; 3];
            for i in 0..3 {
                for j in 0..3 {
                    out[i] += inv[i * 3 + j] * d[j];
                }
            }
            out
        })
        .collect();
    let mut rhs = vec![[0.0f64; 3]; nc];
    let wrench = |out: &mut [f64; 3], r: [f64; 2], f: [f64; 2], s: f64| {
        out[0] += s * f[0];
        out[1] += s * f[1];
        out[2] += s * (r[0] * f[1] - r[1] * f[0]);
    };
    for &(ca, a, cb, b) in &ends {
        let ra = lever(a, ca);
        let mut d = rigid_v(ca, ra);
        let rb = cb.map(|cb| (cb, lever(b, cb)));
        if let Some((cb, rb)) = rb {
            let vb = rigid_v(cb, rb);
            d = [d[0] - vb[0], d[1] - vb[1]];
        }
        let f = [dt * k * d[0], dt * k * d[1]];
        let f0 = [
            -dt * k * (v0[a][0] - v0[b][0]),
            -dt * k * (v0[a][1] - v0[b][1]),
        ];
        wrench(&mut lhs[ca], ra, f, 1.0);
        wrench(&mut rhs[ca], ra, f0, 1.0);
        if let Some((cb, rb)) = rb {
            wrench(&mut lhs[cb], rb, f, -1.0);
            wrench(&mut rhs[cb], rb, f0, -1.0);
        }
    }
    let norm = |v: &[[f64; 3]]| v.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    let res: Vec<[f64; 3]> = lhs
        .iter()
        .zip(&rhs)
        .map(|(l, r)| [l[0] - r[0], l[1] - r[1], l[2] - r[2]])
        .collect();
    assert!(norm(&rhs) > 0.0);
    assert!(
        norm(&res) <= 1e-8 * norm(&rhs),
        "residual {:e} of {:e}",
        norm(&res),
        norm(&rhs)
    );
}

/// A ring strained beyond [`MODES_MAX_STRAIN`] is solved in a dense matrix
/// assembled in its points' radial frames, `B + γΔtRᵀHR` (`B` the modes'
/// inverse mobility). Here its `V` is checked against the same equation
/// built in global coordinates from its definitions, `(RBRᵀ + γΔtH)W =
/// RBRᵀU`, with `H` written independently: the springs' Hessian by central
/// differences of the elastic forces (every spring stretched, where it is
/// exact), the bending's Gauss–Newton part `S_b Σ ∇c∇cᵀ` with `∇c` by
/// central differences of each vertex's cross product. Both forms, and the
/// increment `−ΔtHV`. The mobility is a Gaussian kernel's (isotropic, so
/// its blocks in the radial frames are rotations and the frames matter),
/// scaled so that `B` and `γΔtH` are of one size.
#[test]
fn strained_ring_dense_solve_in_its_frames_meets_the_global_equation() {
    use biofilm_ib::model::implicit::{
        ImplicitWork, Modes, Weights, MODES_MAX_STRAIN, MODE_MARGIN,
    };
    use biofilm_ib::numerics::delta::{compute_weights, DeltaKernel, KernelWeights};
    let sc = scenario("fig2-motile-strong", &semi(2.5e-5));
    let m = Model::from_scenario(&sc).unwrap();
    let grid = m.params.grid;
    let rest = m.state.cells[0].ring.clone();
    let n = rest.len();
    let c = rest.centroid();
    // Strained 30 % and 15 % along the axes, and jittered: every spring
    // stretched, no symmetry left.
    let mut ring = rest.clone();
    let mut rng = Lcg(21);
    for p in ring.points.iter_mut() {
        p[0] = c[0] + 1.3 * (p[0] - c[0]) + 0.02 * UM * rng.next();
        p[1] = c[1] + 1.15 * (p[1] - c[1]) + 0.02 * UM * rng.next();
    }
    let cross = |x: &[[f64; 2]], k: usize| {
        let (km, kp) = ((k + n - 1) % n, (k + 1) % n);
        let a = [x[k][0] - x[km][0], x[k][1] - x[km][1]];
        let b = [x[kp][0] - x[k][0], x[kp][1] - x[k][1]];
        a[0] * b[1] - a[1] * b[0]
    };
    let strain = (0..n)
        .map(|k| (cross(&ring.points, k) / ring.rest_cross[k] - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(strain > 2.0 * MODES_MAX_STRAIN, "not strained: {strain}");
    // H: springs by differences of the forces of the ring without bending.
    let nn = 2 * n;
    let mut h = vec![vec![0.0; nn]; nn];
    let mut springs = ring.clone();
    springs.k.bend = 0.0;
    let eps = 1e-7 * UM;
    let (mut fp, mut fm) = (vec![[0.0; 2]; n], vec![[0.0; 2]; n]);
    for j in 0..nn {
        let mut moved = springs.clone();
        moved.points[j / 2][j % 2] += eps;
        moved.elastic_forces(&mut fp);
        moved.points[j / 2][j % 2] -= 2.0 * eps;
        moved.elastic_forces(&mut fm);
        for i in 0..nn {
            h[i][j] = -(fp[i / 2][i % 2] - fm[i / 2][i % 2]) / (2.0 * eps);
        }
    }
    // … and the bending's Gauss–Newton part.
    for k in 0..n {
        let mut g = vec![0.0; nn];
        for (j, gj) in g.iter_mut().enumerate() {
            let mut x = ring.points.clone();
            x[j / 2][j % 2] += eps;
            let cp = cross(&x, k);
            x[j / 2][j % 2] -= 2.0 * eps;
            *gj = (cp - cross(&x, k)) / (2.0 * eps);
        }
        for i in 0..nn {
            for j in 0..nn {
                h[i][j] += ring.k.bend * g[i] * g[j];
            }
        }
    }
    let hmax = h.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    // The mobility: m (I/2 + Gaussian of width 0.6 R), at the rest ring.
    let dt = 2.5e-5;
    let mob = 1.0 / (dt * hmax);
    let radius = (rest.points[0][0] - c[0]).hypot(rest.points[0][1] - c[1]);
    let xs = rest.points.clone();
    let gauss = |x: [f64; 2], y: [f64; 2]| {
        let d2 = (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2);
        (-d2 / (2.0 * (0.6 * radius).powi(2))).exp()
    };
    let probe = |f: &[[f64; 2]], out: &mut [[f64; 2]]| {
        for (j, o) in out.iter_mut().enumerate() {
            *o = [0.5 * mob * f[j][0], 0.5 * mob * f[j][1]];
            for (k, fk) in f.iter().enumerate() {
                let w = mob * gauss(xs[j], xs[k]);
                o[0] += w * fk[0];
                o[1] += w * fk[1];
            }
        }
    };
    let blocks = Modes::ring(&rest, probe).inverse_blocks();
    // RBRᵀ in global coordinates, R from the strained ring's radial frames.
    let frame = |k: usize| {
        let cc = ring.centroid();
        let (dx, dy) = (ring.points[k][0] - cc[0], ring.points[k][1] - cc[1]);
        let r = dx.hypot(dy);
        [[dx / r, -dy / r], [dy / r, dx / r]]
    };
    let mut bg = vec![vec![0.0; nn]; nn];
    for j in 0..n {
        for k in 0..n {
            let b = blocks[(j + n - k) % n];
            let (rj, rk) = (frame(j), frame(k));
            for p in 0..2 {
                for q in 0..2 {
                    // (R_j B R_kᵀ)[p][q] = Σ R_j[p][s] B[s][t] R_k[q][t]
                    let mut s = 0.0;
                    for a in 0..2 {
                        for b2 in 0..2 {
                            s += rj[p][a] * b[2 * a + b2] * rk[q][b2];
                        }
                    }
                    bg[2 * j + p][2 * k + q] = s;
                }
            }
        }
    }
    let mul = |a: &Vec<Vec<f64>>, x: &[f64]| -> Vec<f64> {
        a.iter()
            .map(|row| row.iter().zip(x).map(|(p, q)| p * q).sum())
            .collect()
    };
    let mut rng = Lcg(22);
    let u: Vec<[f64; 2]> = (0..n).map(|_| [rng.next(), rng.next()]).collect();
    let uf: Vec<f64> = u.iter().flatten().copied().collect();
    let mut w = vec![KernelWeights::default(); n];
    compute_weights(DeltaKernel::Cosine, &grid, &ring.points, &mut w);
    for scheme in [ImplicitScheme::BackwardEuler, ImplicitScheme::Rosenbrock] {
        let g = scheme.gamma(MODE_MARGIN);
        let a: Vec<Vec<f64>> = (0..nn)
            .map(|i| (0..nn).map(|j| bg[i][j] + g * dt * h[i][j]).collect())
            .collect();
        // V and −ΔtHV of the global equation for a ring's U.
        let reference = |u: &[f64]| -> (Vec<f64>, Vec<f64>) {
            let w1 = dense_solve(a.clone(), mul(&bg, u));
            let want: Vec<f64> = match scheme {
                ImplicitScheme::BackwardEuler => w1,
                ImplicitScheme::Rosenbrock => {
                    let w2 = dense_solve(a.clone(), mul(&bg, &w1));
                    (0..nn).map(|i| g * w1[i] + (1.0 - g) * w2[i]).collect()
                }
            };
            let want_e = mul(&h, &want).iter().map(|x| -dt * x).collect();
            (want, want_e)
        };
        let (want, want_e) = reference(&uf);
        let mut work = ImplicitWork::default();
        work.scheme = scheme;
        work.want_increment = true;
        work.ring_inverse = blocks.clone();
        work.modes_ring = Some((ring.k, ring.rest_length[0], ring.rest_cross[0]));
        work.ring_modes = Some(Modes::ring(&rest, probe));
        work.prepare(
            &grid,
            1.0,
            dt,
            Weights::Kernel(&w),
            &[],
            std::iter::once(&ring),
            n,
        )
        .unwrap();
        work.solve(&u);
        let got: Vec<f64> = work.v.iter().flatten().copied().collect();
        let got_e: Vec<f64> = work.increment.iter().flatten().copied().collect();
        // B and γΔtH are both felt: V moved well away from U.
        let wants = (&uf[..], &want[..], &want_e[..]);
        solve_meets(scheme, wants, (&got, &got_e), (1e-8, 1e-6));

        // Six copies side by side, each with its own U: two batches, one
        // full and one half full; each ring meets its own equation.
        let copies: Vec<_> = (0..6)
            .map(|i| {
                let mut r = ring.clone();
                r.translate([12.0 * UM * i as f64, 0.0]);
                r
            })
            .collect();
        let us: Vec<[f64; 2]> = (0..6 * n).map(|_| [rng.next(), rng.next()]).collect();
        let xs6: Vec<[f64; 2]> = copies.iter().flat_map(|r| r.points.clone()).collect();
        let mut w6 = vec![KernelWeights::default(); 6 * n];
        compute_weights(DeltaKernel::Cosine, &grid, &xs6, &mut w6);
        work.prepare(
            &grid,
            1.0,
            dt,
            Weights::Kernel(&w6),
            &[],
            copies.iter(),
            6 * n,
        )
        .unwrap();
        work.solve(&us);
        let (v6, e6) = (work.v.clone(), work.increment.clone());
        for r in 0..6 {
            let ur: Vec<f64> = us[r * n..(r + 1) * n].iter().flatten().copied().collect();
            let (want, want_e) = reference(&ur);
            let got: Vec<f64> = v6[r * n..(r + 1) * n].iter().flatten().copied().collect();
            let got_e: Vec<f64> = e6[r * n..(r + 1) * n].iter().flatten().copied().collect();
            let wants = (&ur[..], &want[..], &want_e[..]);
            solve_meets(scheme, wants, (&got, &got_e), (1e-8, 1e-6));
        }
        // Without the increment: the same V, bit for bit, and no increment.
        work.want_increment = false;
        work.solve(&us);
        assert_eq!(work.v, v6, "{scheme:?}: V changed without the increment");
        assert!(work.increment.iter().flatten().all(|x| *x == 0.0));
    }
}

/// Fig. 2's seven first cells linked point to point at random: forty links,
/// among them links to a wall point, pairs linked in both orders and pairs
/// linked several times (asserted, so that a changed draw cannot drop the
/// cases that catch swapped levers or a block used untransposed).
struct RandomLinks {
    rings: Vec<biofilm_ib::model::structure::Ring>,
    /// Each ring's first flat point, and one past the last ring's.
    starts: Vec<usize>,
    /// Wall points, and all points.
    nw: usize,
    np: usize,
    ends: Vec<(usize, usize, Option<usize>, usize)>,
}

fn random_links() -> RandomLinks {
    let sc = scenario("fig2-motile-strong", &semi(2.5e-5));
    let m = Model::from_scenario(&sc).unwrap();
    let rings: Vec<_> = m.state.cells.iter().map(|c| c.ring.clone()).collect();
    let nw: usize = m.state.walls.iter().map(|w| w.len()).sum();
    let nr: usize = rings.iter().map(|r| r.len()).sum();
    let mut starts = vec![nw];
    for r in &rings {
        starts.push(starts.last().unwrap() + r.len());
    }
    let nc = rings.len();
    let mut rng = Lcg(5);
    let mut pick = |n: usize| (((rng.next() + 0.5) * n as f64) as usize).min(n - 1);
    let mut ends = vec![];
    for _ in 0..40 {
        let ca = pick(nc);
        let a = starts[ca] + pick(rings[ca].len());
        if pick(5) == 0 {
            ends.push((ca, a, None, pick(nw)));
        } else {
            let cb = (ca + 1 + pick(nc - 1)) % nc;
            ends.push((ca, a, Some(cb), starts[cb] + pick(rings[cb].len())));
        }
    }
    let pairs: Vec<(usize, usize)> = ends
        .iter()
        .filter_map(|&(ca, _, cb, _)| cb.map(|cb| (ca, cb)))
        .collect();
    assert!(ends.iter().any(|e| e.2.is_none()), "no link to a wall");
    assert!(
        pairs.iter().any(|&(a, b)| pairs.contains(&(b, a))),
        "no pair linked in both orders"
    );
    assert!(
        pairs
            .iter()
            .enumerate()
            .any(|(i, p)| pairs[i + 1..].contains(p)),
        "no pair linked twice in one order"
    );
    RandomLinks {
        rings,
        starts,
        nw,
        np: nw + nr,
        ends,
    }
}

/// The links' Rosenbrock form is two backward-Euler corrections with the
/// stiffness scaled by γ (`ImplicitScheme::gamma` at the rings' margin): with
/// `W₁ = V⁰ + Rδ₁` backward Euler's result at `γΔt` and `W₂` the same from
/// `W₁`, the Rosenbrock result at Δt is `W₁ + (1 − γ)(W₂ − W₁)`, to the CG's
/// tolerance; and it differs from one correction by far more than that.
#[test]
fn links_rosenbrock_is_two_backward_euler_corrections() {
    use biofilm_ib::model::implicit::{ImplicitWork, RigidMobility, MODE_MARGIN};
    let RandomLinks {
        rings,
        nw,
        np,
        ends,
        ..
    } = random_links();
    let (dt, k) = (2.5e-5, 1.0e5);
    let inv = [3.0e-1, 0.02, 0.0, 0.02, 2.5e-1, 0.0, 0.0, 0.0, 1.0e-9];
    let mut rng = Lcg(9);
    let v0: Vec<[f64; 2]> = (0..np)
        .map(|_| [rng.next() * 0.01, rng.next() * 0.01])
        .collect();
    let correct = |scheme: ImplicitScheme, dt: f64, v: &[[f64; 2]]| {
        let mut work = ImplicitWork::default();
        work.scheme = scheme;
        work.rigid = Some(RigidMobility { inv });
        work.link_ends = ends.clone();
        work.v = v.to_vec();
        work.link_correction(dt, k, rings.iter(), nw);
        work.v.iter().flatten().copied().collect::<Vec<f64>>()
    };
    let g = ImplicitScheme::Rosenbrock.gamma(MODE_MARGIN);
    let be = ImplicitScheme::BackwardEuler;
    let w1 = correct(be, g * dt, &v0);
    let w1v: Vec<[f64; 2]> = w1.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    let w2 = correct(be, g * dt, &w1v);
    let ros = correct(ImplicitScheme::Rosenbrock, dt, &v0);
    let want: Vec<f64> = (0..w1.len())
        .map(|i| w1[i] + (1.0 - g) * (w2[i] - w1[i]))
        .collect();
    let v0f: Vec<f64> = v0.iter().flatten().copied().collect();
    let change = max_difference(&w1, &v0f);
    assert!(
        max_difference(&ros, &want) <= 1e-8 * change,
        "{:e} against a correction of {change:e}",
        max_difference(&ros, &want)
    );
    assert!(
        max_difference(&ros, &w1) > 1e-3 * change,
        "the second correction did nothing"
    );
}

/// A channel's two straight walls are solved together mode by mode
/// ([`WallPair`]), with their coupling through the fluid. Here with a
/// mobility known in closed form — a Gaussian kernel, periodic along the
/// walls, wide enough (σ = 10 µm) to couple walls 20 µm apart,
/// anisotropic, and with an x–y coupling across the walls — the pair's `V`
/// is checked against the dense equation of
/// both walls' points, `(I + γΔtMH)W = U` (both forms; `H` by central
/// differences of the walls' forces at their anchors), and its increment
/// against `−ΔtHV`. Solved wall by wall, without the coupling, `V` is off
/// by more than 1 %, so the test sees it.
#[test]
fn channel_walls_solved_together_meet_their_equation() {
    use biofilm_ib::model::implicit::{ImplicitWork, Modes, WallPair, Weights, WALL_MODE_MARGIN};
    use biofilm_ib::numerics::delta::{compute_weights, DeltaKernel, KernelWeights};
    let sets: Vec<String> = semi(2.5e-5)
        .into_iter()
        .chain(["domain.nx=32".into(), "domain.ny=16".into()])
        .collect();
    let sc = scenario("fig2-motile-strong", &sets);
    let m = Model::from_scenario(&sc).unwrap();
    let grid = m.params.grid;
    let walls = &m.state.walls[..2];
    let n = walls[0].len();
    let period = walls[0].closing.unwrap()[0].abs();
    let x: Vec<[f64; 2]> = walls.iter().flat_map(|w| w.anchors.clone()).collect();
    let np = x.len();
    let nn = 2 * np;
    // H: each wall's, by central differences at its anchors.
    let mut h = vec![vec![0.0; nn]; nn];
    let eps = 1e-7 * UM;
    for (wi, wall) in walls.iter().enumerate() {
        let o = wi * n;
        let (mut fp, mut fm) = (vec![[0.0; 2]; n], vec![[0.0; 2]; n]);
        for j in 0..2 * n {
            let mut moved = wall.clone();
            moved.points = wall.anchors.clone();
            moved.points[j / 2][j % 2] += eps;
            moved.elastic_forces(&mut fp);
            moved.points[j / 2][j % 2] -= 2.0 * eps;
            moved.elastic_forces(&mut fm);
            for i in 0..2 * n {
                h[2 * o + i][2 * o + j] = -(fp[i / 2][i % 2] - fm[i / 2][i % 2]) / (2.0 * eps);
            }
        }
    }
    let hmax = h.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    let dt = 2.5e-5;
    let mob = 1.0 / (dt * hmax);
    let sigma = 10.0 * UM;
    let kernel = |p: [f64; 2], q: [f64; 2]| {
        let mut dx = (p[0] - q[0]).rem_euclid(period);
        if dx > 0.5 * period {
            dx -= period;
        }
        let dy = p[1] - q[1];
        mob * (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp()
    };
    // x along one wall moves y along the other, and back, as a Stokeslet's
    // `dx dy / r²` does: symmetric, zero within a wall, and imaginary in
    // the pair's symbol, so that the modes' conjugate halves are tested.
    let cross = |p: [f64; 2], q: [f64; 2]| {
        let s = (2.0 * std::f64::consts::PI * (p[0] - q[0]) / period).sin();
        kernel(p, q) * s * (p[1] - q[1]) / sigma
    };
    // M = K ⊗ diag(1, 0.6) + cross ⊗ [[0, 1], [1, 0]] + (mob/2) I, at the
    // points `pts`.
    let apply = |pts: &[[f64; 2]], f: &[[f64; 2]], out: &mut [[f64; 2]]| {
        for (i, o) in out.iter_mut().enumerate() {
            *o = [0.5 * mob * f[i][0], 0.5 * mob * f[i][1]];
            for (j, fj) in f.iter().enumerate() {
                let (k, c) = (kernel(pts[i], pts[j]), cross(pts[i], pts[j]));
                o[0] += k * fj[0] + c * fj[1];
                o[1] += c * fj[0] + 0.6 * k * fj[1];
            }
        }
    };
    let mut dense_m = vec![vec![0.0; nn]; nn];
    for i in 0..np {
        for j in 0..np {
            let k = kernel(x[i], x[j]) + if i == j { 0.5 * mob } else { 0.0 };
            let ky = 0.6 * kernel(x[i], x[j]) + if i == j { 0.5 * mob } else { 0.0 };
            dense_m[2 * i][2 * j] = k;
            dense_m[2 * i + 1][2 * j + 1] = ky;
            dense_m[2 * i][2 * j + 1] = cross(x[i], x[j]);
            dense_m[2 * i + 1][2 * j] = cross(x[i], x[j]);
        }
    }
    let biggest_cross = (0..np)
        .flat_map(|i| (0..np).map(move |j| (i, j)))
        .fold(0.0f64, |a, (i, j)| a.max(cross(x[i], x[j]).abs()));
    assert!(
        biggest_cross > 0.05 * mob,
        "the walls' x–y coupling is {:e} of the diagonal's scale",
        biggest_cross / mob
    );
    let modes =
        |w: usize| Modes::wall(&walls[w], |f, out| apply(&walls[w].anchors, f, out)).unwrap();
    let mut rng = Lcg(31);
    let u: Vec<[f64; 2]> = (0..np).map(|_| [rng.next(), rng.next()]).collect();
    let uf: Vec<f64> = u.iter().flatten().copied().collect();
    let mut w = vec![KernelWeights::default(); np];
    compute_weights(DeltaKernel::Cosine, &grid, &x, &mut w);
    for scheme in [ImplicitScheme::BackwardEuler, ImplicitScheme::Rosenbrock] {
        let g = scheme.gamma(WALL_MODE_MARGIN);
        let a: Vec<Vec<f64>> = (0..nn)
            .map(|i| {
                (0..nn)
                    .map(|j| {
                        let mh: f64 = (0..nn).map(|k| dense_m[i][k] * h[k][j]).sum();
                        g * dt * mh + if i == j { 1.0 } else { 0.0 }
                    })
                    .collect()
            })
            .collect();
        let w1 = dense_solve(a.clone(), uf.clone());
        let want = match scheme {
            ImplicitScheme::BackwardEuler => w1,
            ImplicitScheme::Rosenbrock => {
                let w2 = dense_solve(a, w1.clone());
                (0..nn).map(|i| g * w1[i] + (1.0 - g) * w2[i]).collect()
            }
        };
        let want_e: Vec<f64> = (0..nn)
            .map(|i| -dt * (0..nn).map(|k| h[i][k] * want[k]).sum::<f64>())
            .collect();
        let solve = |together: bool| {
            let mut work = ImplicitWork::default();
            work.scheme = scheme;
            work.want_increment = true;
            work.wall_modes = vec![Some(modes(0)), Some(modes(1))];
            if together {
                let (ma, mb) = (modes(0), modes(1));
                work.wall_pair = WallPair::new(0, (&walls[0], &walls[1]), (&ma, &mb), |f, out| {
                    apply(&x, f, out)
                });
                assert!(work.wall_pair.is_some(), "the channel's walls make a pair");
            }
            work.prepare(
                &grid,
                1.0,
                dt,
                Weights::Kernel(&w),
                walls,
                std::iter::empty(),
                np,
            )
            .unwrap();
            work.solve(&u);
            let v: Vec<f64> = work.v.iter().flatten().copied().collect();
            let e: Vec<f64> = work.increment.iter().flatten().copied().collect();
            (v, e)
        };
        let (got, got_e) = solve(true);
        // H by differences is good to about 1e-8 (measured 4.6e-9).
        let wants = (&uf[..], &want[..], &want_e[..]);
        solve_meets(scheme, wants, (&got, &got_e), (1e-7, 1e-6));
        let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let (alone, _) = solve(false);
        assert!(
            max_difference(&alone, &want) > 1e-2 * scale,
            "{scheme:?}: the coupling does not matter here ({:e})",
            max_difference(&alone, &want)
        );
    }
    // The pair's operators are kept per (Δt, γ, stages): one work solved
    // with backward Euler, then Rosenbrock at half the step, then backward
    // Euler again, gives each time what a fresh work gives, bit for bit.
    let pair_solve = |work: &mut ImplicitWork, scheme, dt| {
        work.scheme = scheme;
        work.want_increment = true;
        if work.wall_pair.is_none() {
            work.wall_modes = vec![Some(modes(0)), Some(modes(1))];
            let (ma, mb) = (modes(0), modes(1));
            work.wall_pair = WallPair::new(0, (&walls[0], &walls[1]), (&ma, &mb), |f, out| {
                apply(&x, f, out)
            });
        }
        let none = std::iter::empty();
        work.prepare(&grid, 1.0, dt, Weights::Kernel(&w), walls, none, np)
            .unwrap();
        work.solve(&u);
        (work.v.clone(), work.increment.clone())
    };
    let mut kept = ImplicitWork::default();
    for (scheme, dt) in [
        (ImplicitScheme::BackwardEuler, dt),
        (ImplicitScheme::Rosenbrock, 0.5 * dt),
        (ImplicitScheme::BackwardEuler, dt),
    ] {
        let fresh = pair_solve(&mut ImplicitWork::default(), scheme, dt);
        assert_eq!(
            pair_solve(&mut kept, scheme, dt),
            fresh,
            "{scheme:?} at {dt:e} s"
        );
    }
}

/// A structure's solved `V` and increment (`got`) against the reference
/// (`wants`: `U`, `V`, `−ΔtHV`), to the relative tolerances `tol`; and `V`
/// far enough from `U` (a tenth of its size) that the solve did something.
fn solve_meets(
    scheme: ImplicitScheme,
    (u, want, want_e): (&[f64], &[f64], &[f64]),
    (got, got_e): (&[f64], &[f64]),
    (tol, tol_e): (f64, f64),
) {
    let scale = want.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let scale_e = want_e.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(max_difference(want, u) > 0.1 * scale, "{scheme:?}: V ≈ U");
    let (dv, de) = (max_difference(got, want), max_difference(got_e, want_e));
    assert!(
        dv <= tol * scale,
        "{scheme:?}: V off by {dv:e} of {scale:e}"
    );
    assert!(
        de <= tol_e * scale_e,
        "{scheme:?}: increment off by {de:e} of {scale_e:e}"
    );
}
