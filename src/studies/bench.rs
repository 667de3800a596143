//! `biofilm-ib bench`: microseconds per step, per stage, on the paper's
//! channel with 64 rings, at several grids, beside the cost of one forward +
//! inverse 2D FFT pair on the same grid.

use crate::model::{Model, Stage};
use crate::numerics::fft::Fft2;
use crate::scenario::Scenario;
use crate::studies::validation::{cell_at, channel_scenario};
use std::time::Instant;

/// The benchmark scenario: the paper's two walls and body force, and
/// `n_cells` rings of `ring_points` points on a lattice inside the channel.
pub fn bench_scenario(nx: usize, ny: usize, n_cells: usize, ring_points: usize) -> Scenario {
    long_channel_scenario(nx, ny, 1, n_cells, ring_points)
}

/// The benchmark channel made `periods` times longer (80·periods µm, the
/// grid `nx·periods × ny` at the same mesh width), with `n_cells` rings on a
/// lattice of four rows along all of it.
pub fn long_channel_scenario(
    nx: usize,
    ny: usize,
    periods: usize,
    n_cells: usize,
    ring_points: usize,
) -> Scenario {
    let mut sc = channel_scenario(nx * periods, ny, 2095.1, 1.0);
    let length = 80.0 * periods as f64;
    sc.domain.length_x_um = length;
    sc.fluid.channel_point_um = Some([0.5 * length, 20.0]);
    for w in &mut sc.walls {
        w.vertices_um[1][0] = length;
    }
    sc.cells.points = ring_points;
    let rows = 4;
    let cols = n_cells.div_ceil(rows).max(1);
    for k in 0..n_cells {
        let (i, r) = (k % cols, k / cols);
        let x = (i as f64 + 0.5) * length / cols as f64;
        let y = 13.0 + r as f64 * 14.0 / (rows - 1) as f64;
        sc.initial_cells.push(cell_at(x, y));
    }
    sc
}

/// One benchmark measurement.
#[derive(Clone, Debug)]
pub struct BenchRow {
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// Cells.
    pub n_cells: usize,
    /// Lagrangian points.
    pub n_points: usize,
    /// Steps timed.
    pub steps: u64,
    /// Whole step (µs), the median block.
    pub us_per_step: f64,
    /// Whole step (µs), the fastest block (least disturbed by other load).
    pub fastest_us_per_step: f64,
    /// Per stage (µs per step).
    pub stages: Vec<(&'static str, f64)>,
    /// One forward + inverse 2D FFT pair on this grid (µs), median.
    pub fft_pair_us: f64,
    /// The fastest FFT pair (µs).
    pub fastest_fft_pair_us: f64,
    /// Step / FFT pair, the median over the blocks of each block's time per
    /// step over the median FFT pair timed right after it (the two under
    /// the same load).
    pub step_per_fft_pair: f64,
    /// From [`run_bench_scenarios`]: the median over the blocks of this
    /// row's block time minus the first scenario's (µs per step; 0 alone).
    pub over_first_us: f64,
    /// The core's effective clock (GHz, [`effective_clock_ghz`]), the
    /// median of the readings taken after each block.
    pub clock_ghz: f64,
    /// The step in thousands of clock cycles: the median over the blocks of
    /// the block's µs per step times the clock read right after it.
    pub kcycles_per_step: f64,
}

/// The threaded fluid step against the serial one on one grid.
#[derive(Clone, Debug)]
pub struct ThreadRow {
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// Threads of the threaded model.
    pub threads: usize,
    /// Steps timed per model.
    pub steps: u64,
    /// Serial step (µs): median and fastest block.
    pub serial_us: (f64, f64),
    /// Threaded step (µs): median and fastest block.
    pub threaded_us: (f64, f64),
    /// Speed-up, the median over block pairs of serial / threaded.
    pub speedup: f64,
    /// Whether the two models were bit for bit the same at the end.
    pub identical: bool,
}

/// Times the benchmark scenario on one thread and on `threads` threads,
/// block by block in turn (twenty blocks each, `steps` steps in all per
/// model, after `warmup`): the two models see the same load, and their
/// velocity fields are compared bit for bit at the end.
pub fn run_thread_comparison(
    nx: usize,
    ny: usize,
    threads: usize,
    warmup: u64,
    steps: u64,
) -> ThreadRow {
    let sc = bench_scenario(nx, ny, 64, 12);
    let mut serial = Model::from_scenario(&sc).expect("benchmark scenario is valid");
    let mut par = Model::from_scenario(&sc).expect("benchmark scenario is valid");
    par.set_threads(threads);
    let time = |m: &mut Model, n: u64| {
        let t = Instant::now();
        for _ in 0..n {
            m.step().expect("benchmark run is stable");
        }
        t.elapsed().as_secs_f64() * 1e6 / n.max(1) as f64
    };
    time(&mut serial, warmup);
    time(&mut par, warmup);
    let blocks = 20;
    let per_block = (steps / blocks).max(1);
    let (mut a, mut b, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..blocks {
        let ta = time(&mut serial, per_block);
        let tb = time(&mut par, per_block);
        a.push(ta);
        b.push(tb);
        ratio.push(ta / tb);
    }
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    let identical = same(&serial.state.u, &par.state.u) && same(&serial.state.v, &par.state.v);
    ThreadRow {
        nx,
        ny,
        threads: par.threads(),
        steps: per_block * blocks,
        serial_us: median_min(&mut a),
        threaded_us: median_min(&mut b),
        speedup: median_min(&mut ratio).0,
        identical,
    }
}

/// Median and smallest of `v` (sorted in place; `v` not empty).
pub(crate) fn median_min(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (v[v.len() / 2], v[0])
}

/// Median and fastest time of one forward + inverse 2D FFT pair (µs).
pub fn fft_pair_us(nx: usize, ny: usize, reps: usize) -> (f64, f64) {
    let mut fft = Fft2::new(nx, ny);
    let field: Vec<f64> = (0..nx * ny).map(|k| (k as f64 * 0.37).sin()).collect();
    let mut out = vec![0.0; nx * ny];
    let mut spec = fft.make_spectrum();
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = Instant::now();
        fft.forward(&field, &mut spec);
        fft.inverse(&mut spec, &mut out);
        times.push(t.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    (times[times.len() / 2], times[0])
}

/// Multiplies in one [`effective_clock_ghz`] reading (≈ 15 ms at 2 GHz).
pub const CLOCK_CHAIN: u64 = 10_000_000;

/// The effective clock of this core (GHz): a chain of `n` dependent 64-bit
/// integer multiplies (each waits for the last) timed on the wall clock, at
/// the 3-cycle latency such a multiply has on x86-64 cores since Nehalem and
/// on most AArch64 cores. It falls when the host lowers the core's frequency
/// or gives part of its time to other work, which slows every stage of the
/// step alike, so µs per step × GHz (thousands of cycles per step) compares
/// runs made under such load better than the µs alone. A neighbour on the
/// core's other hyper-thread is not seen: it slows wide vector code more
/// than this chain, and shows as more cycles per step.
pub fn effective_clock_ghz(n: u64) -> f64 {
    let mut x = std::hint::black_box(0x9E37_79B9_7F4A_7C15_u64);
    let t = Instant::now();
    for _ in 0..n {
        // An odd number squared stays odd: the chain never collapses to 0.
        x = x.wrapping_mul(x);
    }
    let s = t.elapsed().as_secs_f64();
    std::hint::black_box(x);
    3.0 * n as f64 / s / 1e9
}

/// Times `steps` steps (after `warmup`) of the benchmark scenario, in ten
/// blocks; reports the block with the median time (the machine is shared
/// and noisy: the median block is the robust figure), with its stages.
pub fn run_bench(
    nx: usize,
    ny: usize,
    n_cells: usize,
    ring_points: usize,
    warmup: u64,
    steps: u64,
) -> BenchRow {
    run_bench_scenario(&bench_scenario(nx, ny, n_cells, ring_points), warmup, steps)
}

/// [`run_bench`] for any scenario (e.g. [`long_channel_scenario`]).
pub fn run_bench_scenario(sc: &Scenario, warmup: u64, steps: u64) -> BenchRow {
    run_bench_scenarios(std::slice::from_ref(sc), warmup, steps)
        .pop()
        .expect("one row per scenario")
}

/// [`run_bench_scenario`] for several scenarios at once, their blocks in
/// turn (block 1 of every model, then block 2, …), so that a change of load
/// on the shared machine hits them all alike; each row's
/// `over_first_us` is the median over the blocks of its block time minus
/// the first scenario's block time.
pub fn run_bench_scenarios(scs: &[Scenario], warmup: u64, steps: u64) -> Vec<BenchRow> {
    struct Run {
        model: Model,
        fft: Fft2,
        field: Vec<f64>,
        out: Vec<f64>,
        spec: Vec<num_complex::Complex64>,
        results: Vec<(f64, Vec<(&'static str, f64)>)>,
        pairs: Vec<f64>,
        ratios: Vec<f64>,
        clocks: Vec<f64>,
        kcycles: Vec<f64>,
    }
    let mut runs: Vec<Run> = scs
        .iter()
        .map(|sc| {
            let (nx, ny) = (sc.domain.nx, sc.domain.ny);
            let mut model = Model::from_scenario(sc).expect("benchmark scenario is valid");
            for _ in 0..warmup {
                model.step().expect("benchmark run is stable");
            }
            let fft = Fft2::new(nx, ny);
            let spec = fft.make_spectrum();
            Run {
                model,
                fft,
                field: (0..nx * ny).map(|k| (k as f64 * 0.37).sin()).collect(),
                out: vec![0.0; nx * ny],
                spec,
                results: Vec::new(),
                pairs: Vec::new(),
                ratios: Vec::new(),
                clocks: Vec::new(),
                kcycles: Vec::new(),
            }
        })
        .collect();
    let blocks = 20;
    let per_block = (steps / blocks).max(1);
    for _ in 0..blocks {
        for r in &mut runs {
            let model = &mut r.model;
            model.work.timers = Default::default();
            let t = Instant::now();
            for _ in 0..per_block {
                model.step().expect("benchmark run is stable");
            }
            let total = t.elapsed().as_secs_f64() * 1e6 / per_block as f64;
            let stages = model
                .work
                .timers
                .per_step_us(per_block)
                .into_iter()
                .filter(|(name, _)| *name != Stage::Output.name())
                .collect();
            r.results.push((total, stages));
            // The FFT pair is timed after every block, under the same load.
            let mut block_pairs = [0.0; 20];
            for p in &mut block_pairs {
                let t = Instant::now();
                r.fft.forward(&r.field, &mut r.spec);
                r.fft.inverse(&mut r.spec, &mut r.out);
                *p = t.elapsed().as_secs_f64() * 1e6;
            }
            r.pairs.extend_from_slice(&block_pairs);
            r.ratios.push(total / median_min(&mut block_pairs).0);
            let ghz = effective_clock_ghz(CLOCK_CHAIN);
            r.clocks.push(ghz);
            r.kcycles.push(total * ghz);
        }
    }
    let first: Vec<f64> = runs
        .first()
        .map(|r| r.results.iter().map(|b| b.0).collect())
        .unwrap_or_default();
    runs.into_iter()
        .zip(scs)
        .map(|(mut r, sc)| {
            let mut over: Vec<f64> = r.results.iter().zip(&first).map(|(b, f)| b.0 - f).collect();
            let mut results = r.results;
            results.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (us_per_step, stages) = results[results.len() / 2].clone();
            let (fft_pair_us, fastest_fft_pair_us) = median_min(&mut r.pairs);
            BenchRow {
                nx: sc.domain.nx,
                ny: sc.domain.ny,
                n_cells: sc.initial_cells.len(),
                n_points: r.model.state.n_points(),
                steps: per_block * blocks,
                us_per_step,
                fastest_us_per_step: results[0].0,
                stages,
                fft_pair_us,
                fastest_fft_pair_us,
                step_per_fft_pair: median_min(&mut r.ratios).0,
                over_first_us: median_min(&mut over).0,
                clock_ghz: median_min(&mut r.clocks).0,
                kcycles_per_step: median_min(&mut r.kcycles).0,
            }
        })
        .collect()
}

/// `docs/PERFORMANCE.md` from benchmark rows.
pub fn markdown(
    rows: &[BenchRow],
    cell_rows: &[BenchRow],
    thread_rows: &[ThreadRow],
    machine: &str,
    extra: &str,
) -> String {
    let mut s = String::from(
        "# Performance\n\nGenerated by `biofilm-ib bench --doc`; do not edit by hand.\n\n",
    );
    s.push_str(&format!("Machine: {machine}. Release build.\n\n"));
    s.push_str("Scenario: the paper's channel (two tethered walls at y = 10 and 30 µm, spacing h/2, body force on), 64 cells of 12 points on a lattice in the channel, Δt = 1.25e-6 s. Times are those of the median of twenty blocks of steps after 20 warm-up steps, with the fastest block beside it (the machine is shared and timings vary by ±30 % between runs; the fastest block is the least disturbed); the FFT pair is the median (and fastest) of 400 forward + inverse 2D real transforms of one field on the same grid, twenty after each block of steps; step / FFT pair is the median over the blocks of the block's time per step over the median of the twenty FFT pairs after it, so that both were timed under the same load. A step needs two such pairs (done as one complex transform of u + iv forward and back). The clock is the core's effective clock, read after each block from a chain of dependent integer multiplies (3 cycles each; `bench::effective_clock_ghz`): it falls when the host lowers this core's frequency or gives its time to other work, and kcycles/step (the median over the blocks of µs per step × the clock read after it) is the step in clock cycles, which such changes leave alone. A neighbour on the same physical core (the other hyper-thread) slows the step's vector code more than the multiply chain, and shows as more kcycles per step.\n\n");
    let names: Vec<&str> = rows
        .first()
        .map(|r| r.stages.iter().map(|s| s.0).collect())
        .unwrap_or_default();
    s.push_str("| grid | points | steps | µs/step |");
    for n in &names {
        s.push_str(&format!(" {n} |"));
    }
    s.push_str(" FFT pair µs | step / FFT pair | fastest block µs/step | fastest FFT pair µs | clock GHz | kcycles/step |\n|---|---|---|---|");
    for _ in &names {
        s.push_str("---|");
    }
    s.push_str("---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {}×{} | {} | {} | {:.1} |",
            r.nx, r.ny, r.n_points, r.steps, r.us_per_step
        ));
        for (_, v) in &r.stages {
            s.push_str(&format!(" {v:.1} |"));
        }
        s.push_str(&format!(
            " {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {:.0} |\n",
            r.fft_pair_us,
            r.step_per_fft_pair,
            r.fastest_us_per_step,
            r.fastest_fft_pair_us,
            r.clock_ghz,
            r.kcycles_per_step
        ));
    }
    if !thread_rows.is_empty() {
        s.push_str("\n## Threads\n\nThe same scenario with the fluid step on one thread and on several (`--threads`; the rest of the step stays serial), twenty blocks of each in turn so that both see the same load; speed-up is the median over the block pairs. The threaded step does the same arithmetic: the velocity fields are compared bit for bit at the end. `run` uses two threads by default from 256×128 nodes when two cores are available (`AUTO_THREADS_MIN_NODES`).\n\n| grid | threads | steps each | one thread µs/step (median / fastest) | threaded µs/step (median / fastest) | speed-up | bit for bit |\n|---|---|---|---|---|---|---|\n");
        for r in thread_rows {
            s.push_str(&format!(
                "| {}×{} | {} | {} | {:.1} / {:.1} | {:.1} / {:.1} | {:.2} | {} |\n",
                r.nx,
                r.ny,
                r.threads,
                r.steps,
                r.serial_us.0,
                r.serial_us.1,
                r.threaded_us.0,
                r.threaded_us.1,
                r.speedup,
                if r.identical { "yes" } else { "**no**" }
            ));
        }
    }
    if !cell_rows.is_empty() {
        let r0 = &cell_rows[0];
        s.push_str(&format!(
            "\n## Cost against the number of cells\n\nThe channel {} times longer ({} µm, {}×{} grid, the same mesh width), cells of 12 points on a lattice of four rows along it (neighbours 2.5 µm apart at 1024 cells, so links form: the link stage is included). The four models run their twenty blocks in turn (block 1 of each, then block 2, …), so that a change of load hits them alike; the cost per cell is the median over the blocks of the block's time minus the 0-cell model's block time, divided by the cells.\n\n| cells | points | µs/step | fastest block | links | spread | fluid | interpolate | elastic | per cell (µs, above 0 cells) |\n|---|---|---|---|---|---|---|---|---|---|\n",
            r0.nx / 128,
            80 * r0.nx / 128,
            r0.nx,
            r0.ny
        ));
        for r in cell_rows {
            let st = |k: &str| r.stages.iter().find(|s| s.0 == k).map_or(0.0, |s| s.1);
            let per = if r.n_cells > 0 {
                format!("{:.2}", r.over_first_us / r.n_cells as f64)
            } else {
                "–".into()
            };
            s.push_str(&format!(
                "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} |\n",
                r.n_cells,
                r.n_points,
                r.us_per_step,
                r.fastest_us_per_step,
                st("links"),
                st("spread"),
                st("fluid"),
                st("interpolate"),
                st("elastic"),
                per
            ));
        }
    }
    s.push_str("\nStages: `elastic` ring and wall forces; `spread` kernel weights of every point (once per step) and spreading onto the body force; `fluid` advection, the forward and inverse complex 2D FFT of u + iv (the two pairs of real transforms; where the CPU has AVX-512 and ny = 64 (nx a multiple of 8), the columns are transformed in place four at a time and the length-128 rows four rows at a time, with rustfft's own arithmetic, bit for bit; otherwise rustfft on blocks of rows and strips of copied-out columns), projection and implicit viscosity, and the force density reset to the body force as it is read; `interpolate` velocity to the points; `move` the points and the blow-up check.\n");
    s.push_str(extra);
    s
}

/// What one vector kernel gains: the step with every kernel against the
/// step with this one on its portable path, in one process, block by block
/// in turn.
#[derive(Clone, Debug)]
pub struct KernelRow {
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// The kernel (`None`: all of them, i.e. the portable backend).
    pub kernel: Option<crate::numerics::simd::Kernel>,
    /// Median µs per step with every kernel.
    pub all_us: f64,
    /// Median µs per step with this kernel (or all) off.
    pub without_us: f64,
    /// Median over blocks of (without / all − 1): the share of a step the
    /// kernel saves.
    pub gain: f64,
    /// Source lines of the kernel (its functions with their doc comments).
    pub lines: usize,
}

/// Lines of the function `name` in `src` (from its doc comment and
/// attributes to its closing brace; 0 if absent).
fn fn_lines(src: &str, name: &str) -> usize {
    let lines: Vec<&str> = src.lines().collect();
    let needle = format!("fn {name}(");
    let Some(i) = lines.iter().position(|l| l.contains(&needle)) else {
        return 0;
    };
    let mut s = i;
    while s > 0 && {
        let t = lines[s - 1].trim_start();
        t.starts_with("///") || t.starts_with("#[")
    } {
        s -= 1;
    }
    let mut depth = 0i64;
    for (j, l) in lines.iter().enumerate().skip(i) {
        depth += l.matches('{').count() as i64 - l.matches('}').count() as i64;
        if depth == 0 && l.contains('}') {
            return j - s + 1;
        }
    }
    0
}

/// The source lines each kernel costs, counted from the sources this
/// binary was built from: its AVX-512 functions and the portable entry
/// points that exist only for it, and the butterflies of `numerics::fft`'s
/// `avx512` module.
pub fn kernel_lines(k: crate::numerics::simd::Kernel) -> usize {
    use crate::numerics::simd::Kernel;
    const FFT: &str = include_str!("../numerics/fft.rs");
    const FLUID: &str = include_str!("../numerics/fluid.rs");
    let sum = |src: &str, names: &[&str]| names.iter().map(|n| fn_lines(src, n)).sum::<usize>();
    match k {
        Kernel::InPlaceColumns64 => {
            module_lines(FFT, "mod avx512")
                + sum(FFT, &["columns_strided"])
                + sum(
                    FLUID,
                    &[
                        "transform_in_place",
                        "row_group_avx512",
                        "mode_block2_avx512",
                    ],
                )
        }
    }
}

/// Lines of the module whose first line starts with `head` (to its closing
/// brace at the start of a line).
fn module_lines(src: &str, head: &str) -> usize {
    let lines: Vec<&str> = src.lines().collect();
    let Some(start) = lines.iter().position(|l| l.starts_with(head)) else {
        return 0;
    };
    lines[start..]
        .iter()
        .position(|l| *l == "}")
        .map_or(0, |e| e + 1)
}

/// Times the benchmark scenario (64 rings) with every vector kernel,
/// with each kernel in turn on its portable path, and fully portable: one
/// model per backend in this process, blocks in turn (twenty, after
/// `warmup` steps each), so that every backend sees the same load. Empty
/// where the CPU has no AVX-512.
pub fn run_kernel_comparison(nx: usize, ny: usize, warmup: u64, steps: u64) -> Vec<KernelRow> {
    use crate::numerics::simd::{Backend, Kernel};
    let all = Backend::avx512();
    if !all.any() {
        return Vec::new();
    }
    let sc = bench_scenario(nx, ny, 64, 12);
    let mut backends: Vec<(Option<Kernel>, Backend)> = vec![(None, all)];
    backends.extend(
        Kernel::ALL
            .iter()
            .filter(|k| k.applies(nx, ny))
            .map(|&k| (Some(k), all.without(k))),
    );
    backends.push((None, Backend::PORTABLE));
    let mut models: Vec<Model> = backends
        .iter()
        .map(|(_, b)| {
            let mut m = Model::from_scenario(&sc).expect("benchmark scenario is valid");
            m.set_backend(*b);
            for _ in 0..warmup {
                m.step().expect("benchmark run is stable");
            }
            m
        })
        .collect();
    let blocks = 20;
    let per_block = (steps / blocks).max(1);
    let mut times = vec![Vec::new(); models.len()];
    for _ in 0..blocks {
        for (m, t) in models.iter_mut().zip(&mut times) {
            let start = Instant::now();
            for _ in 0..per_block {
                m.step().expect("benchmark run is stable");
            }
            t.push(start.elapsed().as_secs_f64() * 1e6 / per_block as f64);
        }
    }
    let all_us = median_min(&mut times[0].clone()).0;
    backends
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, (k, _))| {
            let mut ratio: Vec<f64> = times[i]
                .iter()
                .zip(&times[0])
                .map(|(w, a)| w / a - 1.0)
                .collect();
            KernelRow {
                nx,
                ny,
                kernel: *k,
                all_us,
                without_us: median_min(&mut times[i].clone()).0,
                gain: median_min(&mut ratio).0,
                lines: match k {
                    Some(k) => kernel_lines(*k),
                    None => Kernel::ALL.iter().map(|&k| kernel_lines(k)).sum::<usize>(),
                },
            }
        })
        .collect()
}

/// The divergence-free scheme's step against the standard one's.
#[derive(Clone, Debug)]
pub struct SchemeRow {
    /// The standard scheme.
    pub standard: BenchRow,
    /// The divergence-free scheme, its blocks alternated with the standard's.
    pub divergence_free: BenchRow,
    /// 1 + the median over blocks of (divergence-free block − standard
    /// block) / the standard step.
    pub ratio: f64,
}

/// Times the benchmark scenario (64 rings, the grid kernel for every point)
/// with `fluid.scheme = "standard"` and `"divergence-free"`, one model
/// each in this process, twenty blocks in turn ([`run_bench_scenarios`]).
pub fn run_scheme_comparison(nx: usize, ny: usize, warmup: u64, steps: u64) -> SchemeRow {
    use crate::numerics::delta::Scheme;
    let mut sc = bench_scenario(nx, ny, 64, 12);
    sc.fluid.delta_spreading = crate::scenario::Spreading::GridKernel;
    let mut dv = sc.clone();
    dv.fluid.scheme = Scheme::DivergenceFree;
    let mut rows = run_bench_scenarios(&[sc, dv], warmup, steps);
    let divergence_free = rows.pop().expect("two rows");
    let standard = rows.pop().expect("two rows");
    // over_first_us is the median of (dv − std) per block: as a ratio of
    // the standard step
    let ratio = 1.0 + divergence_free.over_first_us / standard.us_per_step;
    SchemeRow {
        standard,
        divergence_free,
        ratio,
    }
}

/// The schemes table of docs/PERFORMANCE.md.
pub fn schemes_markdown(rows: &[SchemeRow]) -> String {
    let mut s = String::from(
        "\n## IB schemes\n\n`fluid.scheme = \"divergence-free\"` against the standard scheme (docs/NUMERICS.md, \"Area conservation\"): the benchmark scenario (64 rings of 12 points, grid kernel), one model per scheme in one process, twenty blocks in turn. The new scheme spreads and interpolates on 6×4 nodes per component instead of 4×4 and needs no extra transform. Ratio: 1 + the median over blocks of (divergence-free − standard) / the standard step.\n\n| grid | standard µs/step | divergence-free µs/step | ratio | spread (std → div-free) | interpolate (std → div-free) | step / FFT pair (std, div-free) | clock GHz |\n|---|---|---|---|---|---|---|---|\n",
    );
    let stage = |r: &BenchRow, name: &str| {
        r.stages
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(f64::NAN, |s| s.1)
    };
    for r in rows {
        let (a, b) = (&r.standard, &r.divergence_free);
        s.push_str(&format!(
            "| {}×{} | {:.1} | {:.1} | {:.3} | {:.1} → {:.1} | {:.1} → {:.1} | {:.2}, {:.2} | {:.2} |\n",
            a.nx,
            a.ny,
            a.us_per_step,
            b.us_per_step,
            r.ratio,
            stage(a, "spread"),
            stage(b, "spread"),
            stage(a, "interpolate"),
            stage(b, "interpolate"),
            a.step_per_fft_pair,
            b.step_per_fft_pair,
            a.clock_ghz
        ));
    }
    s
}

/// The kernels table of docs/PERFORMANCE.md.
pub fn kernels_markdown(rows: &[KernelRow]) -> String {
    if rows.is_empty() {
        return "\n## Vector kernels\n\nThis CPU has no AVX-512: every step ran the portable code.\n".into();
    }
    let mut s = String::from(
        "\n## Vector kernels\n\nEach AVX-512 kernel's gain, measured in one process: the benchmark scenario (64 rings) with every kernel on, with that kernel alone on its portable path, and fully portable, one model each, twenty blocks in turn (`Backend::without`; the states are the same bit for bit, tests/simd_paths.rs). Gain: the median over blocks of (step without it / step with all − 1). Lines: the kernel's functions and modules with their doc comments, counted from the sources the binary was built from. A kernel that has no work on a grid (the FFT kernel exists for one length) is not listed there. Four more kernels — the four-row 128-point transforms, the cosine weights eight at a time, the interpolation and the advection rows — were measured the same way before they were dropped: in the longest of three runs (40,000 steps at 128×64, 10,000 at 256×128 per model) each saved 0.4–1.8 % of a step, and across the three runs their medians ranged from −3.8 % to +6.1 %, within this machine's block-to-block noise of a few per cent. None showed a gain of 3 % that the noise could not explain, so all four were dropped with their 380 lines of intrinsics. Together they had been worth 3.3 % of a step at 128×64 and 4.6 % at 256×128 (the builds with and without them alternated, 15 rounds, medians of 95.2 against 98.3 and 393.3 against 411.4 µs/step); the portable code they had to equal bit for bit remains (the note on issue 18 has the three runs).\n\n| grid | kernel | µs/step, all on | µs/step, this off | gain | lines |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {}×{} | {} | {:.1} | {:.1} | {:+.1} % | {} |\n",
            r.nx,
            r.ny,
            r.kernel.map_or("all (portable backend)", |k| k.name()),
            r.all_us,
            r.without_us,
            100.0 * r.gain,
            r.lines
        ));
    }
    s
}
