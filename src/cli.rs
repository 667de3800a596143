//! Command-line interface: `run`, `resume`, `render`, `presets`, `show`,
//! `validate`, `study`, `convergence`, `sweep`, `bench`.
//!
//! Exit codes: 0 success; 1 a run blew up or a validation case failed;
//! 2 bad input (scenario, arguments, output directory).

use anyhow::Context;
use biofilm_ib::run::output::{format_time, plural};
use biofilm_ib::run::{RunError, Simulation};
use biofilm_ib::scenario::{Scenario, ScenarioError, PRESETS};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "biofilm-ib",
    version,
    about = "Immersed-boundary simulator of biofilm formation (Dillon, Fauci, Fogelson & Gaver 1996)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a preset or a scenario file, writing outputs into --out.
    Run {
        /// A preset name (see `presets`) or a path to a scenario TOML file.
        scenario: String,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Override a scenario key: `section.key=value` (value parsed as TOML).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// End time (s), instead of the scenario's `time.end_s`.
        #[arg(long, conflicts_with = "steps")]
        end_s: Option<f64>,
        /// Number of steps, instead of the scenario's `time.end_s`.
        #[arg(long)]
        steps: Option<u64>,
        /// Seed of the run's random streams.
        #[arg(long)]
        seed: Option<u64>,
        /// No progress bar, only warnings and errors.
        #[arg(long)]
        quiet: bool,
        /// Write into an output directory that is not empty.
        #[arg(long)]
        force: bool,
        /// Refuse a time step beyond the scenario's stability estimate
        /// (otherwise a warning).
        #[arg(long)]
        strict: bool,
        /// Threads of the fluid step (the results are the same bit for
        /// bit); default 2 on grids of 256×128 nodes and more when 2 cores
        /// are available, else 1.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Continue a run from its checkpoint (bit for bit), appending outputs.
    Resume {
        /// The run's output directory.
        dir: PathBuf,
        /// New end time (s); default the scenario's `time.end_s`.
        #[arg(long)]
        end_s: Option<f64>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Threads of the fluid step, as for `run`.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Redraw the pictures of a finished run from its ParaView files
    /// (frames/*.png) and write animation.gif and diagnostics.png.
    Render {
        /// The run's output directory (run with `output.vtk_interval_s`).
        dir: PathBuf,
    },
    /// Run a parameter sweep / ensemble (a sweep TOML file) on --jobs
    /// worker threads, resumable; writes results.csv, summary.csv and plots
    /// into --out. Exit 0 when every run finished, failed runs included.
    Sweep {
        /// The sweep file (format in docs/SWEEP_FORMAT.md).
        file: PathBuf,
        /// Output directory (a rerun into it skips finished runs).
        #[arg(long)]
        out: PathBuf,
        /// Worker threads; default the available cores.
        #[arg(long)]
        jobs: Option<usize>,
        /// Rerun every run, even finished ones.
        #[arg(long)]
        force: bool,
        /// No progress bar, only warnings and errors.
        #[arg(long)]
        quiet: bool,
        /// Also write a markdown report (the sweep file, the summary table,
        /// the plots copied beside it, wall time by jobs count), e.g.
        /// docs/SWEEP.md.
        #[arg(long, conflicts_with = "shard")]
        doc: Option<PathBuf>,
        /// Run only the K-th of N disjoint shares of the runs (e.g. `3/8`,
        /// one per task of a Slurm job array; docs/CLUSTER.md); writes the
        /// runs' files, not the tables: `--merge` builds those.
        #[arg(long, value_name = "K/N", conflicts_with = "merge")]
        shard: Option<String>,
        /// Run nothing: build results.csv, summary.csv and the plots from
        /// the runs already in --out (the shards'); exit 1 if some are
        /// missing.
        #[arg(long)]
        merge: bool,
    },
    /// List the built-in presets.
    Presets,
    /// Print a preset's resolved scenario (every key, defaults filled in).
    Show {
        /// Preset name or scenario file.
        scenario: String,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Run the fast validation cases and print expected beside measured;
    /// with --doc, also write the report (docs/VALIDATION.md).
    Validate {
        /// Write the report, to PATH or (without one) docs/VALIDATION.md.
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/VALIDATION.md")]
        doc: Option<PathBuf>,
        /// Only the cases whose name contains NAME (repeatable, any case);
        /// `--case list` lists them.
        #[arg(long = "case", value_name = "NAME")]
        cases: Vec<String>,
    },
    /// The growth study: the lone growing cell on two grids and as a rod,
    /// and growth-channel with Δt_bio halved and the relaxation doubled,
    /// beside growth-eps and weak links (runs reused when finished); with --doc writes
    /// docs/GROWTH.md and its pictures into docs/growth/.
    GrowthStudy {
        /// Where the runs go.
        #[arg(long)]
        out: PathBuf,
        /// Biological time of the channel runs (h); default the preset's.
        #[arg(long)]
        hours: Option<f64>,
        /// Runs at a time.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Write the report, to PATH or (without one) docs/GROWTH.md, and
        /// the pictures beside it (growth/).
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/GROWTH.md")]
        doc: Option<PathBuf>,
    },
    /// The link-stiffness study (SPEC §5) and the substrate contrast of the
    /// saturated-walls case: full paper runs, two at a time; with --doc,
    /// writes docs/LINK_STIFFNESS.md (included in docs/VALIDATION.md).
    Study {
        /// Where the runs go.
        #[arg(long)]
        out: PathBuf,
        /// Shorten every run to this end time (s).
        #[arg(long)]
        end_s: Option<f64>,
        /// Write the report, to PATH or (without one) docs/LINK_STIFFNESS.md.
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/LINK_STIFFNESS.md")]
        doc: Option<PathBuf>,
    },
    /// The paper's six experiments (Figs. 2–7) over several seeds: full runs
    /// into DIR/<preset>/seed<N> (complete ones are reused), the measured
    /// outcomes beside the paper's claims; with --doc, the report
    /// (docs/REPRODUCTION.md).
    Reproduce {
        /// Where the runs go.
        #[arg(long)]
        out: PathBuf,
        /// Seeds 1..=N of every experiment.
        #[arg(long, default_value_t = 5)]
        seeds: u64,
        /// Runs at a time (default: the available cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Shorten every run to this end time (s) (a quick look; the report
        /// then does not stand for the paper's durations).
        #[arg(long)]
        end_s: Option<f64>,
        /// Only this experiment (preset name; repeatable).
        #[arg(long = "only", value_name = "PRESET")]
        only: Vec<String>,
        /// Set KEY=VALUE in every experiment's scenario, as `run --set`
        /// (repeatable), e.g. `--set fluid.scheme=divergence-free`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Run every experiment twice, as it is (into DIR/base) and with
        /// KEY=VALUE set too (into DIR/versus; repeatable), and report the
        /// findings side by side; with --doc the report goes to PATH or
        /// docs/REPRODUCTION-VERSUS.md (never over docs/REPRODUCTION.md:
        /// that PATH is taken as the default).
        #[arg(long = "versus", value_name = "KEY=VALUE")]
        versus: Vec<String>,
        /// Write the report, to PATH or (without one)
        /// docs/REPRODUCTION.md; its pictures go to `repro/` beside it
        /// (`repro-<name>/` for a report of another name).
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/REPRODUCTION.md")]
        doc: Option<PathBuf>,
    },
    /// Figures of the paper's Figs. 2, 5 and 7 (seed 1, runs into
    /// DIR/<preset>/seed1, complete ones reused): frames at the paper's
    /// panel times and the diagnostics → DIR/gallery/GALLERY.md; with
    /// --doc, docs/GALLERY.md and docs/gallery/.
    Gallery {
        /// Where the runs go (a `reproduce --out` directory is reused).
        #[arg(long)]
        out: PathBuf,
        /// Runs at a time (default: the available cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Shorten every run to this end time (s) (a quick look).
        #[arg(long)]
        end_s: Option<f64>,
        /// Write the gallery to PATH or (without one) docs/GALLERY.md, its
        /// pictures into `gallery/` beside it.
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/GALLERY.md")]
        doc: Option<PathBuf>,
    },
    /// The paper's Appendix convergence study: the `appendix-convergence`
    /// scenario on 64×32 … 512×256 (Δt halved on the finest), Table I
    /// (relative velocity errors at eight times) and Table II (centroid
    /// errors) → DIR/table1.csv, table2.csv, convergence.md; with --doc,
    /// also docs/CONVERGENCE.md.
    Convergence {
        /// Where the runs (one directory per grid, `NXxNY/`) and the tables
        /// go; files of an earlier study there are overwritten.
        #[arg(long)]
        out: PathBuf,
        /// Copy the report, to PATH or (without one) docs/CONVERGENCE.md.
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/CONVERGENCE.md")]
        doc: Option<PathBuf>,
        /// Steps of the coarse Δt between the comparison times (the paper:
        /// 1250; the finest grid takes twice as many).
        #[arg(long, default_value_t = 1250)]
        steps: u64,
        /// Number of comparison times (the paper: 8).
        #[arg(long, default_value_t = 8)]
        snapshots: usize,
        /// Grids, coarse to fine, e.g. `64x32` (repeatable); the last is the
        /// reference; default 64x32 128x64 256x128 512x256.
        #[arg(long = "grid", value_name = "NXxNY")]
        grids: Vec<String>,
        /// Override a scenario key on every grid: `section.key=value`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Keep the ring point constants of an N-point ring on every grid
        /// (fixed point constants) instead of fixed continuum moduli.
        #[arg(long, value_name = "N")]
        fixed_point_constants: Option<usize>,
        /// Grids run at the same time; with 1, the fluid step of the grids
        /// from 256×128 on runs on two threads (the same numbers).
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Do not run the study a second time with the paper's method
        /// (`fluid.delta_spreading = "grid-kernel"` and one link per IB
        /// point, `links.*_site_spacing_um = 0`, into DIR/grid-kernel/) for
        /// the comparison section.
        #[arg(long)]
        no_compare: bool,
    },
    /// The explicit and the semi-implicit integrators on Fig. 2: their work
    /// alternated in one process, the whole run at 20× the paper's Δt, and
    /// the largest Δt each survives on finer grids; with --doc, write the
    /// report (docs/INTEGRATORS.md).
    Integrators {
        /// Write the report, to PATH or (without one) docs/INTEGRATORS.md.
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/INTEGRATORS.md")]
        doc: Option<PathBuf>,
        /// The semi-implicit Δt as a multiple of the paper's 1.25 µs.
        #[arg(long, default_value_t = 20.0)]
        times: f64,
        /// Seeds of the whole Fig. 2 run.
        #[arg(long, default_value_t = 1)]
        seeds: u64,
        /// Grids of the refinement table, e.g. `256x128` (repeatable);
        /// default 128×64, 256×128, 512×256.
        #[arg(long = "grid", value_name = "NXxNY")]
        grids: Vec<String>,
        /// Also Table I against the explicit finest grid (the explicit
        /// 512×256 reference takes about 6 minutes), the semi-implicit rows
        /// at 25× the paper's Δt (50 steps between comparison times).
        #[arg(long)]
        table1: bool,
        /// Only the passive cells near a wall (seconds; the report's last
        /// table), e.g. `--near-wall --doc docs/semi-implicit/NEAR_WALL.md`.
        #[arg(long)]
        near_wall: bool,
        /// Only the accuracy at a large step (seconds; the report's
        /// accuracy table), e.g. `--accuracy --doc PATH`.
        #[arg(long, conflicts_with = "near_wall")]
        accuracy: bool,
    },
    /// Time the step at several grids; with --doc, write the report
    /// (docs/PERFORMANCE.md).
    Bench {
        /// Write the report, to PATH or (without one) docs/PERFORMANCE.md.
        #[arg(long, value_name = "PATH", num_args = 0..=1, default_missing_value = "docs/PERFORMANCE.md")]
        doc: Option<PathBuf>,
        /// Steps timed at 128×64 (scaled down on larger grids).
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Grids to time, e.g. `128x64` (repeatable); default 64×32 … 512×256.
        #[arg(long = "grid", value_name = "NXxNY")]
        grids: Vec<String>,
        /// Skip the cost-against-cells table (0, 64, 256, 1024 cells in a
        /// channel eight times longer).
        #[arg(long)]
        no_cells: bool,
        /// Also run the full Fig. 2 experiment (fig2-motile-strong, 992,000
        /// steps, outputs into this directory) and report its wall time.
        #[arg(long, value_name = "DIR")]
        full: Option<PathBuf>,
        /// Threads of the threaded fluid step timed against the serial one
        /// on each grid (the "Threads" table); 1 skips the table.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Skip the table of each vector kernel's gain (every kernel on,
        /// each one off, all off, in one process).
        #[arg(long)]
        no_kernels: bool,
        /// Skip the table of the divergence-free scheme's step against the
        /// standard one's.
        #[arg(long)]
        no_schemes: bool,
    },
}

/// Bad input: reported with exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct InputError(String);

pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    let quiet = matches!(
        cli.command,
        Command::Run { quiet: true, .. }
            | Command::Resume { quiet: true, .. }
            | Command::Sweep { quiet: true, .. }
    );
    let filter = if quiet { "warn" } else { "info" };
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("BIOFILM_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(filter)),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
    match dispatch(cli.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<InputError>().is_some()
                || e.downcast_ref::<ScenarioError>().is_some()
            {
                2
            } else {
                1
            }
        }
    }
}

/// `--end-s T` is a positive finite time (checked before it becomes a
/// `--set`, so that the message names the option).
fn check_end_s(end_s: Option<f64>) -> Result<(), InputError> {
    match end_s {
        Some(t) if !(t.is_finite() && t > 0.0) => Err(InputError(format!(
            "--end-s {t}: must be a positive finite time (s)"
        ))),
        _ => Ok(()),
    }
}

/// `--threads N` is 1 to `MAX_THREADS` (checked before any output is written).
fn check_threads(threads: Option<usize>) -> Result<(), InputError> {
    match threads {
        Some(n) if n == 0 || n > biofilm_ib::numerics::pool::MAX_THREADS => {
            Err(InputError(format!(
                "--threads {n}: the fluid step runs on 1 to {} threads",
                biofilm_ib::numerics::pool::MAX_THREADS
            )))
        }
        _ => Ok(()),
    }
}

/// The fluid-step threads of a run: `--threads` (checked by
/// [`check_threads`]), or [`biofilm_ib::model::Model::auto_threads`].
fn set_threads(sim: &mut Simulation, threads: Option<usize>) -> anyhow::Result<()> {
    check_threads(threads)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let n = match threads {
        Some(n) => {
            if n > cores {
                tracing::warn!(
                    "--threads {n}: only {cores} cores available; the fluid step's threads wait for each other by spinning, so more threads than cores slow it down"
                );
            }
            n
        }
        None => biofilm_ib::model::Model::auto_threads(&sim.model.params.grid, cores),
    };
    sim.model.set_threads(n);
    if n > 1 {
        tracing::info!("fluid step on {n} threads");
    }
    Ok(())
}

fn dispatch(cmd: Command) -> anyhow::Result<i32> {
    match cmd {
        Command::Run {
            scenario,
            out,
            sets,
            end_s,
            steps,
            seed,
            quiet,
            force,
            strict,
            threads,
        } => run(
            &scenario, out, &sets, end_s, steps, seed, quiet, force, strict, threads,
        ),
        Command::Resume {
            dir,
            end_s,
            quiet,
            threads,
        } => {
            check_threads(threads)?;
            check_end_s(end_s)?;
            let sets: Vec<String> = end_s
                .map(|t| format!("time.end_s={t:e}"))
                .into_iter()
                .collect();
            let mut sim = match Simulation::resume(&dir, &sets) {
                Ok(s) => s,
                Err(RunError::Scenario(e)) => return Err(e.into()),
                Err(e) => {
                    return Err(InputError(format!("cannot resume {}: {e}", dir.display())).into())
                }
            };
            let dt = sim.model.params.dt;
            tracing::info!(
                "resuming {} at step {} (t = {} s) to t = {} s",
                dir.display(),
                sim.model.state.step,
                format_time(sim.model.time(), dt),
                format_time(sim.scenario.time.end_s, dt)
            );
            set_threads(&mut sim, threads)?;
            let end = sim.scenario.end_step();
            drive(sim, end, &dir, quiet)
        }
        Command::Show { scenario, sets } => {
            let sc = Scenario::load(&scenario, &sets)?;
            print!("{}", sc.to_toml());
            Ok(0)
        }
        Command::Render { dir } => render(&dir),
        Command::Reproduce {
            out,
            seeds,
            jobs,
            end_s,
            only,
            set,
            versus,
            doc,
        } => reproduce(out, seeds, jobs, end_s, only, (set, versus), doc),
        Command::Gallery {
            out,
            jobs,
            end_s,
            doc,
        } => gallery(out, jobs, end_s, doc),
        Command::Sweep {
            file,
            out,
            jobs,
            force,
            quiet,
            doc,
            shard,
            merge,
        } => {
            let part = match (shard, merge) {
                (Some(s), _) => parse_shard(&s)?,
                (None, true) => biofilm_ib::studies::sweep::Part::Merge,
                (None, false) => biofilm_ib::studies::sweep::Part::All,
            };
            sweep(&file, &out, jobs, force, quiet, doc.as_deref(), part)
        }
        Command::Presets => {
            for p in PRESETS {
                let sc = Scenario::from_toml(p.toml, p.name, &[])?;
                println!("{:<28} {}", p.name, sc.description);
            }
            Ok(0)
        }
        Command::Validate { doc, cases } => validate(doc, &cases),
        Command::GrowthStudy {
            out,
            hours,
            jobs,
            doc,
        } => growth_study(&out, hours, jobs, doc),
        Command::Study { out, end_s, doc } => {
            let start = std::time::Instant::now();
            let runs = biofilm_ib::studies::validation::link_stiffness_study(&out, end_s)?;
            let text = biofilm_ib::studies::validation::link_study_markdown(&runs);
            println!("{text}");
            eprintln!("study took {:.0} s", start.elapsed().as_secs_f64());
            if let Some(doc) = doc {
                write_doc(&doc, &text)?;
            }
            Ok(0)
        }
        Command::Convergence {
            out,
            doc,
            steps,
            snapshots,
            grids,
            sets,
            fixed_point_constants,
            threads,
            no_compare,
        } => {
            let mut opts = biofilm_ib::studies::convergence::Options {
                sets,
                interval_steps: steps,
                snapshots,
                fixed_point_constants,
                threads,
                ..Default::default()
            };
            if !grids.is_empty() {
                opts.grids = parse_grids(&grids, 4)?;
            }
            convergence(&opts, &out, doc.as_deref(), !no_compare)
        }
        Command::Integrators {
            doc,
            times,
            seeds,
            grids,
            table1,
            near_wall,
            accuracy,
        } => integrators(doc, times, seeds, &grids, table1, near_wall, accuracy),
        Command::Bench {
            doc,
            steps,
            grids,
            no_cells,
            full,
            threads,
            no_kernels,
            no_schemes,
        } => bench(
            doc, steps, &grids, no_cells, full, threads, no_kernels, no_schemes,
        ),
    }
}

#[allow(clippy::too_many_arguments)]
fn run(
    name: &str,
    out: PathBuf,
    sets: &[String],
    end_s: Option<f64>,
    steps: Option<u64>,
    seed: Option<u64>,
    quiet: bool,
    force: bool,
    strict: bool,
    threads: Option<usize>,
) -> anyhow::Result<i32> {
    check_threads(threads)?;
    check_end_s(end_s)?;
    if steps == Some(0) {
        return Err(InputError("--steps 0: a run takes at least one step".into()).into());
    }
    let mut sets = sets.to_vec();
    if let Some(t) = end_s {
        sets.push(format!("time.end_s={t:e}"));
    }
    if let Some(s) = seed {
        if s > i64::MAX as u64 {
            return Err(InputError(format!(
                "--seed {s}: must be at most {} (a TOML integer)",
                i64::MAX
            ))
            .into());
        }
        sets.push(format!("seed={s}"));
    }
    if let Some(s) = steps {
        // Written into the resolved scenario, so that it reruns this run.
        let dt = Scenario::load(name, &sets)?.time.dt_s;
        sets.push(format!("time.end_s={:e}", s as f64 * dt));
    }
    let scenario = Scenario::load(name, &sets)?;
    let end_step = steps.unwrap_or_else(|| scenario.end_step());
    let model = biofilm_ib::model::Model::from_scenario(&scenario)?;
    let dt = scenario.time.dt_s;
    for (what, limit) in model.stability_limits() {
        if dt > limit {
            let msg = format!(
                "time.dt_s = {dt:e} exceeds the stability estimate {limit:.3e} s of the {what}; the run may blow up"
            );
            if strict {
                return Err(InputError(format!("{msg} (--strict)")).into());
            }
            tracing::warn!("{msg}");
        }
    }
    match biofilm_ib::run::output::check_out_dir(&out) {
        Err(biofilm_ib::run::output::OutDirRefusal::NotEmpty) if !force => {
            return Err(InputError(format!(
                "--out {}: the directory exists and is not empty (use --force to write into it, or `biofilm-ib resume` to continue a run)",
                out.display()
            ))
            .into())
        }
        Err(
            r @ (biofilm_ib::run::output::OutDirRefusal::NotADirectory
            | biofilm_ib::run::output::OutDirRefusal::Unreadable),
        ) => return Err(InputError(format!("--out {}: {r}", out.display())).into()),
        _ => {}
    }
    // The run writes its resolved scenario.toml into --out: never over the
    // scenario file it was started from.
    let input = std::path::Path::new(name);
    if input.is_file() {
        if let (Ok(a), Ok(b)) = (
            input.canonicalize(),
            out.join("scenario.toml").canonicalize(),
        ) {
            if a == b {
                return Err(InputError(format!(
                    "--out {}: the run writes its resolved scenario.toml there, over the scenario file {name} it reads; choose another output directory",
                    out.display()
                ))
                .into());
            }
        }
    }
    if force && out.is_dir() {
        let kept = biofilm_ib::run::output::clear_run_outputs(&out)
            .map_err(|e| InputError(format!("--force: cannot clear the earlier run: {e}")))?;
        if !kept.is_empty() {
            tracing::warn!(
                "--force: the earlier run's outputs in {} were removed; {} left as {} ({})",
                out.display(),
                plural(kept.len(), "other entry").replace("entrys", "entries"),
                if kept.len() == 1 { "it is" } else { "they are" },
                kept.iter()
                    .take(3)
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    let mut sim = match Simulation::from_model(model, scenario, Some(&out)) {
        Ok(s) => s,
        Err(RunError::Scenario(e)) => return Err(e.into()),
        Err(RunError::Output(e)) => {
            return Err(InputError(format!("cannot write the output directory: {e}")).into())
        }
        Err(e) => return Err(e.into()),
    };
    set_threads(&mut sim, threads)?;
    let g = sim.model.params.grid;
    let dt = sim.model.params.dt;
    tracing::info!(
        "{}: {}×{} grid, Δt = {:e} s, {} to t = {} s, {}, {} → {}",
        name,
        g.nx,
        g.ny,
        dt,
        plural(end_step as usize, "step"),
        format_time(end_step as f64 * dt, dt),
        plural(sim.model.state.cells.len(), "cell"),
        plural(sim.model.state.walls.len(), "wall"),
        out.display()
    );
    drive(sim, end_step, &out, quiet)
}

/// Runs to `end_step` with a progress bar and Ctrl-C handling; exit code 0
/// (completed), 1 (blew up) or 130 (interrupted, checkpoint written).
fn drive(
    mut sim: Simulation,
    end_step: u64,
    out: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<i32> {
    let stop = sim.stop.clone();
    let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::Relaxed));
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(end_step);
        b.set_style(
            ProgressStyle::with_template(
                "{bar:32.cyan/blue} {percent:>3}% {msg} [{elapsed_precise}, ETA {eta_precise}]",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_position(sim.model.state.step);
        b
    };
    let dt = sim.model.params.dt;
    let every = (end_step / 500).max(1);
    let (first, started) = (sim.model.state.step, std::time::Instant::now());
    let end_text = format_time(end_step as f64 * dt, dt);
    let result = sim.run_until(end_step, &mut |m| {
        if m.state.step % every == 0 {
            bar.set_position(m.state.step);
            let rate = (m.state.step - first) as f64 / started.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!(
                "t = {} of {end_text} s, {}, {rate:.0} steps/s",
                format_time(m.state.step as f64 * dt, dt),
                plural(m.state.cells.len(), "cell"),
            ));
        }
    });
    bar.finish_and_clear();
    match result {
        Ok(s) if s.status == "interrupted" => {
            eprintln!(
                "interrupted at step {} (t = {} s): checkpoint written; continue with `biofilm-ib resume {}`",
                s.final_step,
                format_time(s.simulated_time_s, dt),
                out.display()
            );
            Ok(130)
        }
        Ok(s) => {
            tracing::info!(
                "done: t = {} s, {} in {:.2} s ({:.1} µs/step), {}, max speed {:.1} µm/s, flux {:.4e} µm²/s",
                format_time(s.simulated_time_s, dt),
                plural(s.steps_this_invocation as usize, "step"),
                s.wall_s,
                s.us_per_step,
                plural(s.last.n_cells, "cell"),
                s.last.max_speed_um_s,
                s.last.flow_rate_um2_s
            );
            Ok(0)
        }
        Err(RunError::BlowUp(b)) => {
            eprintln!("error: {b}");
            eprintln!("outputs written so far are kept in {}", out.display());
            Ok(1)
        }
        Err(e) => Err(e.into()),
    }
}

fn render(dir: &std::path::Path) -> anyhow::Result<i32> {
    let vtk = dir.join("vtk");
    if !vtk.join("fields.pvd").exists() {
        // no ParaView frames: the diagnostics can still be drawn
        if let Ok(diag) = std::fs::read_to_string(dir.join("diagnostics.csv")) {
            biofilm_ib::run::render::diagnostics_plot(&diag)
                .save_png(&dir.join("diagnostics.png"))?;
            println!(
                "wrote {}; no ParaView frames in {} to redraw (run with --set output.vtk_interval_s=…)",
                dir.join("diagnostics.png").display(),
                vtk.display()
            );
            return Ok(0);
        }
    }
    let fields = std::fs::read_to_string(vtk.join("fields.pvd")).map_err(|e| {
        InputError(format!(
            "{}: no ParaView frames to render ({e}); run with --set output.vtk_interval_s=…",
            vtk.display()
        ))
    })?;
    let structures =
        std::fs::read_to_string(vtk.join("structures.pvd")).context("structures.pvd")?;
    let entries = biofilm_ib::run::output::pvd_entries;
    let frames_dir = dir.join("frames");
    std::fs::create_dir_all(&frames_dir)?;
    // the run's time step names the pictures by time, as the run does
    let dt = std::fs::read_to_string(dir.join("scenario.toml"))
        .ok()
        .and_then(|t| Scenario::from_toml(&t, "scenario.toml", &[]).ok())
        .map_or(1e-7, |sc| sc.time.dt_s);
    let mut images = Vec::new();
    for ((t, f), (_, s)) in entries(&fields).into_iter().zip(entries(&structures)) {
        let frame = biofilm_ib::run::render::Frame::from_vtk(&vtk.join(&f), &vtk.join(&s), t)
            .map_err(|e| InputError(format!("cannot render: {e}")))?;
        let img = frame.draw();
        let name = biofilm_ib::run::output::frame_file_name((t / dt).round() as u64, dt);
        img.save_png(&frames_dir.join(&name))?;
        images.push(img);
    }
    biofilm_ib::run::render::save_gif(&images, &dir.join("animation.gif"))?;
    let diag = std::fs::read_to_string(dir.join("diagnostics.csv")).context("diagnostics.csv")?;
    biofilm_ib::run::render::diagnostics_plot(&diag).save_png(&dir.join("diagnostics.png"))?;
    println!(
        "{} frames → {}, animation.gif, diagnostics.png",
        images.len(),
        frames_dir.display()
    );
    Ok(0)
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{cpu}, {cores} cores available, one thread used")
}

fn integrators(
    doc: Option<PathBuf>,
    times: f64,
    seeds: u64,
    grids: &[String],
    table1: bool,
    near_wall_only: bool,
    accuracy_only: bool,
) -> anyhow::Result<i32> {
    use biofilm_ib::studies::integrators as si;
    let fail = |what: &'static str| move |e: String| anyhow::anyhow!("{what}: {e}");
    let near_wall = || {
        eprintln!("passive cells near a wall …");
        si::near_wall(
            &[2.0, 5.0, 10.0],
            &[4.0, 10.0, 20.0],
            (0.01, 0.03),
            &[4.0, 20.0],
        )
        .map(|n| si::near_wall_markdown(&n))
        .map_err(fail("the passive cells near a wall"))
    };
    let accuracy = || {
        eprintln!("accuracy at a large step …");
        si::accuracy()
            .map(|rows| si::accuracy_markdown(&rows))
            .map_err(fail("the accuracy cases"))
    };
    // One table alone: printed, and written with --doc.
    let alone = |title: &str, flag: &str, body: String| -> anyhow::Result<i32> {
        let text = format!(
            "# {title}: explicit against semi-implicit\n\nGenerated by `biofilm-ib integrators {flag} --doc PATH`; do not edit by hand. The same table is in docs/INTEGRATORS.md.\n{body}"
        );
        print!("{text}");
        if let Some(path) = &doc {
            write_doc(path, &text)?;
        }
        Ok(0)
    };
    if accuracy_only {
        return alone("Accuracy at a large step", "--accuracy", accuracy()?);
    }
    if near_wall_only {
        return alone("Passive cells near a wall", "--near-wall", near_wall()?);
    }
    anyhow::ensure!(
        times.is_finite() && times > 0.0,
        "--times {times}: must be a positive multiple of the paper's Δt"
    );
    anyhow::ensure!(seeds >= 1, "--seeds 0: at least one whole run");
    let grids = if grids.is_empty() {
        vec![[128, 64], [256, 128], [512, 256]]
    } else {
        parse_grids(grids, 4)?
    };
    let dt = times * si::PAPER_DT;
    eprintln!("alternating explicit and semi-implicit blocks of Fig. 2 …");
    let alt = si::alternated(dt, 0.01, 5).map_err(fail("the alternated Fig. 2 blocks"))?;
    let mut whole = Vec::new();
    for seed in 1..=seeds {
        eprintln!("the whole Fig. 2 run at {times}× the paper's Δt, seed {seed} …");
        whole.push(si::whole_run(dt, seed).map_err(fail("the whole Fig. 2 run"))?);
    }
    let (survive, timed) = (0.003, 0.01);
    let mut rows = Vec::new();
    for &[nx, ny] in &grids {
        for (name, ladder) in [
            ("explicit", &[0.25, 0.5, 1.0, 2.0][..]),
            ("semi-implicit", &[5.0, 10.0, 20.0, 40.0, 80.0][..]),
        ] {
            eprintln!("{nx}×{ny}, {name} …");
            rows.push(
                si::refinement(nx, ny, name, ladder, survive, timed)
                    .map_err(fail("the refinement table"))?,
            );
        }
    }
    let mut text = si::markdown(&alt, &whole, &rows, timed, survive);
    text.push_str(&accuracy()?);
    text.push_str(&near_wall()?);
    if table1 {
        eprintln!("Table I against the explicit 512×256 run …");
        let t = si::table_one(25.0, 1.5625e-3, 8).map_err(fail("Table I"))?;
        text.push_str(&si::table_one_markdown(&t));
    }
    print!("{text}");
    if let Some(path) = doc {
        write_doc(&path, &text)?;
    }
    Ok(0)
}

fn write_doc(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    biofilm_ib::run::output::write_atomic(path, text.as_bytes())?;
    println!("wrote {}", path.display());
    Ok(())
}

fn growth_study(
    out: &std::path::Path,
    hours: Option<f64>,
    jobs: usize,
    doc: Option<PathBuf>,
) -> anyhow::Result<i32> {
    use biofilm_ib::model::growth::GrowthShape;
    use biofilm_ib::studies::growth;
    if hours.is_some_and(|h| !(h.is_finite() && h > 0.0)) {
        return Err(InputError(format!(
            "--hours {}: give a biological time > 0 h",
            hours.unwrap_or(0.0)
        ))
        .into());
    }
    let start = std::time::Instant::now();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::Relaxed));
    }
    eprintln!("the lone cell: 64×32, 128×64, and a rod …");
    let cells = vec![
        (
            "isotropic, 64×32".to_string(),
            growth::single_cell(64, 32, GrowthShape::Isotropic, 0.6),
        ),
        (
            "isotropic, 128×64".to_string(),
            growth::single_cell(128, 64, GrowthShape::Isotropic, 0.6),
        ),
        (
            "rod, 64×32".to_string(),
            growth::single_cell(64, 32, GrowthShape::Rod, 0.6),
        ),
    ];
    eprintln!(
        "growth-channel: base, half step, double relaxation, EPS, weak links ({jobs} at a time) …"
    );
    let runs = growth::split_study(out, hours, jobs, &stop)?;
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("interrupted: run the same command again to continue");
        return Ok(130);
    }
    let ghz =
        biofilm_ib::studies::bench::effective_clock_ghz(biofilm_ib::studies::bench::CLOCK_CHAIN);
    let mut text = growth::split_markdown(&runs, &cells, ghz);
    eprintln!("study took {:.0} s", start.elapsed().as_secs_f64());
    if let Some(doc) = doc {
        // the pictures: the base run's frames, an animation, the growth figure
        let dir = doc
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("growth");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let every = {
            let sc = biofilm_ib::scenario::Scenario::load("growth-channel", &[])?;
            let k = &sc.growth.clock;
            let png = sc.output.png_interval_s.unwrap_or(k.relax_s);
            format!("{} min", png / k.relax_s * k.step_min)
        };
        let mut pictures = String::from("\n## Pictures\n\n");
        for (name, sub) in [("base", "growth"), ("eps", "growth-eps")] {
            let run = out.join(name);
            let mut frames: Vec<PathBuf> = std::fs::read_dir(run.join("frames"))
                .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
                .unwrap_or_default();
            frames.retain(|p| p.extension().is_some_and(|e| e == "png"));
            frames.sort();
            let images: Vec<_> = frames
                .iter()
                .filter_map(|p| biofilm_ib::run::render::load_png(p).ok())
                .collect();
            if images.is_empty() {
                continue;
            }
            let gif = dir.join(format!("{sub}-animation.gif"));
            biofilm_ib::run::render::save_gif(&images, &gif)?;
            let last = dir.join(format!("{sub}-end.png"));
            images[images.len() - 1].save_png(&last)?;
            let mid = dir.join(format!("{sub}-half.png"));
            images[images.len() / 2].save_png(&mid)?;
            if let Ok(csv) = std::fs::read_to_string(run.join("growth.csv")) {
                biofilm_ib::run::render::growth_plot(&csv)
                    .save_png(&dir.join(format!("{sub}-plot.png")))?;
            }
            pictures.push_str(&format!(
                "### {name}\n\nHalf time and end (rings blue, links red, walls black; colour: the substrate; arrows: the flow): ![]({0}/{1}-half.png) ![]({0}/{1}-end.png)\n\nThe colony over time, a frame every {2} of biological time: ![]({0}/{1}-animation.gif)\n\n![]({0}/{1}-plot.png)\n\n",
                "growth", sub, every
            ));
        }
        text.push_str(&pictures);
        write_doc(&doc, &text)?;
    } else {
        println!("{text}");
    }
    Ok(0)
}

fn validate(doc: Option<PathBuf>, wanted: &[String]) -> anyhow::Result<i32> {
    use biofilm_ib::studies::validation::{run_cases, CASES};
    let names = || CASES.iter().map(|c| c.name).collect::<Vec<_>>().join(", ");
    if wanted.iter().any(|w| w == "list") {
        for c in CASES {
            println!("{}", c.name);
        }
        return Ok(0);
    }
    let cases: Vec<_> = CASES
        .iter()
        .filter(|c| {
            wanted.is_empty()
                || wanted
                    .iter()
                    .any(|w| c.name.to_lowercase().contains(&w.to_lowercase()))
        })
        .copied()
        .collect();
    if cases.is_empty() {
        return Err(InputError(format!(
            "--case {}: no validation case has that in its name; the cases: {}",
            wanted.join(" --case "),
            names()
        ))
        .into());
    }
    if doc.is_some() && cases.len() < CASES.len() {
        return Err(InputError(
            "--doc with --case: the report lists every case; run all of them to write it".into(),
        )
        .into());
    }
    let start = std::time::Instant::now();
    let rows = run_cases(&cases, &mut |name| eprintln!("… {name}"));
    let mut failed = 0;
    for r in &rows {
        println!(
            "{} {} [{}]\n    expected: {}\n    measured: {}",
            if r.pass { "PASS" } else { "FAIL" },
            r.case,
            r.grid,
            r.expected,
            r.measured
        );
        failed += usize::from(!r.pass);
    }
    let secs = start.elapsed().as_secs_f64();
    println!("{} passed, {} failed", rows.len() - failed, failed);
    if let Some(doc) = doc {
        let header = format!(
            "{} cases, {} failed, in {:.1} s on {} ({}).",
            rows.len(),
            failed,
            secs,
            machine(),
            env!("CARGO_PKG_VERSION")
        );
        let mut text = biofilm_ib::studies::validation::markdown(&rows, &header);
        if let Ok(study) = std::fs::read_to_string(doc.with_file_name("LINK_STIFFNESS.md")) {
            text.push('\n');
            text.push_str(&study);
        }
        write_doc(&doc, &text)?;
    }
    Ok(if failed == 0 { 0 } else { 1 })
}

/// `NXxNY` arguments of `--grid`, each side at least `min`.
fn parse_grids(args: &[String], min: usize) -> anyhow::Result<Vec<[usize; 2]>> {
    let mut grids = Vec::new();
    for g in args {
        let parsed = g
            .split_once('x')
            .and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?)));
        match parsed {
            Some((nx, ny)) if nx >= min && ny >= min => grids.push([nx, ny]),
            _ => {
                return Err(InputError(format!(
                    "--grid {g}: expected NXxNY with both at least {min}, e.g. 128x64"
                ))
                .into())
            }
        }
    }
    Ok(grids)
}

fn reproduce(
    out: PathBuf,
    seeds: u64,
    jobs: Option<usize>,
    end_s: Option<f64>,
    only: Vec<String>,
    (sets, versus): (Vec<String>, Vec<String>),
    doc: Option<PathBuf>,
) -> anyhow::Result<i32> {
    use biofilm_ib::studies::reproduce;
    if seeds == 0 || seeds > 1000 {
        return Err(InputError(format!("--seeds {seeds}: must be between 1 and 1000")).into());
    }
    if let Some(t) = end_s {
        if !(t.is_finite() && t > 0.0) {
            return Err(InputError(format!("--end-s {t}: must be a positive time (s)")).into());
        }
    }
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let jobs = jobs.unwrap_or(cores);
    if jobs == 0 {
        return Err(InputError("--jobs 0: at least one run at a time".into()).into());
    }
    let mut only = only;
    only.sort();
    only.dedup();
    let opts = reproduce::Options {
        seeds: (1..=seeds).collect(),
        jobs,
        end_s,
        only,
        sets,
        stop: Default::default(),
    };
    {
        let stop = opts.stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::Relaxed));
    }
    let n_exp = if opts.only.is_empty() {
        reproduce::EXPERIMENTS.len()
    } else {
        opts.only.len()
    };
    let bar = ProgressBar::new((n_exp * opts.seeds.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (ETA {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    tracing::info!(
        "{} experiments × {} seeds, {} at a time → {} (complete runs are reused)",
        n_exp,
        opts.seeds.len(),
        jobs,
        out.display()
    );
    if !versus.is_empty() {
        let other_opts = reproduce::Options {
            sets: [opts.sets.clone(), versus.clone()].concat(),
            ..opts.clone()
        };
        reproduce::check_settings(&opts)?;
        reproduce::check_settings(&other_opts)?;
        let base = match run_experiments(&out.join("base"), &opts, &bar)? {
            Ok(r) => r,
            Err(code) => return Ok(code),
        };
        bar.reset();
        let other = match run_experiments(&out.join("versus"), &other_opts, &bar)? {
            Ok(r) => r,
            Err(code) => return Ok(code),
        };
        let md = reproduce::versus_markdown(&base, &other, &opts.sets, &versus, &machine(), end_s);
        print!("{md}");
        if let Some(doc) = doc {
            // Never over the main report, however its path is spelled.
            let doc = if doc.file_name() == Some(std::ffi::OsStr::new("REPRODUCTION.md")) {
                doc.with_file_name("REPRODUCTION-VERSUS.md")
            } else {
                doc
            };
            write_doc(&doc, &md)?;
        }
        return Ok(0);
    }
    let results = match run_experiments(&out, &opts, &bar)? {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    for c in reproduce::checks(&results) {
        println!(
            "{} {}: {}",
            if c.holds { "HOLDS" } else { "DIFFERS" },
            c.finding,
            c.measured
        );
    }
    if let Some(doc) = doc {
        let doc_dir = doc
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(std::path::Path::new("."))
            .to_path_buf();
        let conv = std::fs::read_to_string(doc_dir.join("CONVERGENCE.md")).ok();
        let notes = std::fs::read_to_string(doc_dir.join("REPRODUCTION_NOTES.md")).ok();
        let machine = machine().replace(
            &format!("{cores} cores available, one thread used"),
            &format!("{cores} cores available, {jobs} runs at a time"),
        );
        let md = reproduce::markdown(
            &results,
            &machine,
            end_s,
            Some((&doc_dir.join(pictures_dir_name(&doc)), &doc_dir)),
            conv.as_deref(),
            notes.as_deref(),
        );
        let md = if opts.sets.is_empty() {
            md
        } else {
            md.replacen(
                "do not edit by hand.\n\n",
                &format!(
                    "do not edit by hand.\n\n{}",
                    reproduce::settings_note(&opts.sets)
                ),
                1,
            )
        };
        write_doc(&doc, &md)?;
    }
    Ok(0)
}

/// The folder beside a reproduction report that holds its pictures:
/// `repro` for `REPRODUCTION.md`, `repro-<stem>` for any other name, so
/// that two reports in one folder never write over each other's pictures.
fn pictures_dir_name(doc: &std::path::Path) -> String {
    match doc.file_stem().and_then(|s| s.to_str()) {
        Some("REPRODUCTION") | None => "repro".into(),
        Some(stem) => format!("repro-{}", stem.to_lowercase()),
    }
}

/// Runs the experiments of `opts` into `out` with the progress `bar`:
/// the results, or the exit code (1: a run failed, its siblings kept; 130:
/// interrupted), or bad input as an error.
fn run_experiments(
    out: &std::path::Path,
    opts: &biofilm_ib::studies::reproduce::Options,
    bar: &ProgressBar,
) -> anyhow::Result<Result<Vec<biofilm_ib::studies::reproduce::RunResult>, i32>> {
    use biofilm_ib::studies::reproduce::{self, ReproduceError};
    let results = match reproduce::run(out, opts, &|n, _total, what| {
        bar.set_position(n as u64);
        bar.set_message(format!("done: {what}"));
    }) {
        Ok(r) => r,
        Err(ReproduceError::Scenario(e)) => return Err(e.into()),
        Err(e @ (ReproduceError::Foreign(_) | ReproduceError::Output(_))) => {
            bar.abandon();
            return Err(InputError(e.to_string()).into());
        }
        Err(e) => {
            bar.abandon();
            eprintln!("error: {e}");
            eprintln!("runs finished so far are kept in {}", out.display());
            return Ok(Err(1));
        }
    };
    bar.finish_and_clear();
    if opts.stop.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("interrupted: rerun the same command to continue");
        return Ok(Err(130));
    }
    Ok(Ok(results))
}

fn gallery(
    out: PathBuf,
    jobs: Option<usize>,
    end_s: Option<f64>,
    doc: Option<PathBuf>,
) -> anyhow::Result<i32> {
    use biofilm_ib::studies::reproduce;
    check_end_s(end_s)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs.unwrap_or(cores);
    if jobs == 0 {
        return Err(InputError("--jobs 0: at least one run at a time".into()).into());
    }
    let opts = reproduce::Options {
        seeds: vec![1],
        jobs,
        end_s,
        only: reproduce::GALLERY.iter().map(|s| s.to_string()).collect(),
        sets: Vec::new(),
        stop: Default::default(),
    };
    {
        let stop = opts.stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::Relaxed));
    }
    let bar = ProgressBar::new(reproduce::GALLERY.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (ETA {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    tracing::info!(
        "{} runs, {jobs} at a time → {} (complete runs are reused)",
        reproduce::GALLERY.len(),
        out.display()
    );
    let results = match run_experiments(&out, &opts, &bar)? {
        Ok(r) => r,
        Err(code) => return Ok(code),
    };
    let asked_doc = doc.is_some();
    let path = doc.unwrap_or_else(|| out.join("GALLERY.md"));
    let doc_dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."))
        .to_path_buf();
    let mut command = format!("biofilm-ib gallery --out {}", out.display());
    if let Some(t) = end_s {
        command.push_str(&format!(" --end-s {t}"));
    }
    if asked_doc {
        command.push_str(&format!(" --doc {}", path.display()));
    }
    let cpu = machine().replace(
        &format!("{cores} cores available, one thread used"),
        &format!("{cores} cores"),
    );
    let md =
        reproduce::gallery_markdown(&results, &command, &cpu, &doc_dir.join("gallery"), &doc_dir);
    write_doc(&path, &md)?;
    Ok(0)
}

fn convergence(
    opts: &biofilm_ib::studies::convergence::Options,
    out: &std::path::Path,
    doc: Option<&std::path::Path>,
    compare: bool,
) -> anyhow::Result<i32> {
    use biofilm_ib::studies::convergence::{run_study, write_tables, ConvergenceError};
    if out.exists() && !out.is_dir() {
        return Err(InputError(format!(
            "--out {}: exists and is not a directory",
            out.display()
        ))
        .into());
    }
    let run =
        |opts: &biofilm_ib::studies::convergence::Options, out: &std::path::Path| match run_study(
            opts, out,
        ) {
            Ok(s) => Ok(Ok(s)),
            Err(ConvergenceError::Scenario(e)) => Err(anyhow::Error::from(e)),
            Err(e @ ConvergenceError::Invalid { .. }) => Err(InputError(e.to_string()).into()),
            Err(e @ ConvergenceError::Run { .. }) => {
                eprintln!("error: {e}");
                eprintln!("outputs written so far are kept in {}", out.display());
                Ok(Err(1))
            }
            Err(e) => Err(e.into()),
        };
    let study = match run(opts, out)? {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    // The paper's method beside it — its grid-kernel spreading and one link
    // per IB point, both of which change with h — unless the study already
    // chose the spreading itself.
    const PAPER: [&str; 3] = [
        "fluid.delta_spreading=\"grid-kernel\"",
        "links.ring_site_spacing_um=0.0",
        "links.wall_site_spacing_um=0.0",
    ];
    let compare = compare && !opts.sets.iter().any(|s| s.contains("delta_spreading"));
    let other = if compare {
        let mut o = opts.clone();
        o.sets.extend(PAPER.iter().map(|s| s.to_string()));
        match run(&o, &out.join("grid-kernel"))? {
            Ok(s) => Some(s),
            Err(code) => return Ok(code),
        }
    } else {
        None
    };
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let threads = if opts.threads == 1 && cores >= 2 {
        "each grid on one thread, the fluid step of the grids from 256×128 on two".to_string()
    } else {
        format!("{} grid(s) at a time, one thread each", opts.threads)
    };
    let machine = machine().replace(
        &format!("{cores} cores available, one thread used"),
        &format!("{cores} cores available, {threads}"),
    );
    let mut text = write_tables(&study, out, &machine)?;
    if let Some(other) = &other {
        write_tables(other, &out.join("grid-kernel"), &machine)?;
        text.push('\n');
        text.push_str(&biofilm_ib::studies::convergence::comparison_markdown(
            &study,
            other,
            "the paper's method",
            &PAPER.join(" --set "),
        ));
    }
    println!("{text}");
    println!(
        "wrote {}, {}, {}",
        out.join("table1.csv").display(),
        out.join("table2.csv").display(),
        out.join("convergence.md").display()
    );
    if let Some(doc) = doc {
        write_doc(doc, &text)?;
    }
    Ok(0)
}

#[allow(clippy::too_many_arguments)]
fn bench(
    doc: Option<PathBuf>,
    steps: u64,
    grid_args: &[String],
    no_cells: bool,
    full: Option<PathBuf>,
    threads: usize,
    no_kernels: bool,
    no_schemes: bool,
) -> anyhow::Result<i32> {
    check_threads(Some(threads))?;
    let mut grids = vec![(64, 32), (128, 64), (256, 128), (512, 256)];
    if !grid_args.is_empty() {
        grids = parse_grids(grid_args, 8)?
            .into_iter()
            .map(|g| (g[0], g[1]))
            .collect();
    }
    let mut rows = Vec::new();
    for (nx, ny) in grids {
        let n = (steps.saturating_mul(8192) / (nx * ny) as u64)
            .clamp(50, steps.saturating_mul(4).max(50));
        eprintln!("… {nx}×{ny}, {n} steps");
        let r = biofilm_ib::studies::bench::run_bench(nx, ny, 64, 12, 20, n);
        println!(
            "{nx}×{ny}: {:.1} µs/step ({} points), FFT pair {:.1} µs, step/FFT pair {:.2}; fastest block {:.1} µs/step, fastest FFT pair {:.1} µs; clock {:.2} GHz, {:.0} kcycles/step",
            r.us_per_step,
            r.n_points,
            r.fft_pair_us,
            r.step_per_fft_pair,
            r.fastest_us_per_step,
            r.fastest_fft_pair_us,
            r.clock_ghz,
            r.kcycles_per_step
        );
        rows.push(r);
    }
    let mut thread_rows = Vec::new();
    if threads > 1 {
        for r in &rows {
            let (nx, ny) = (r.nx, r.ny);
            eprintln!("… {nx}×{ny}, one thread against {threads}");
            let t = biofilm_ib::studies::bench::run_thread_comparison(nx, ny, threads, 20, r.steps);
            println!(
                "{nx}×{ny}: one thread {:.1} µs/step (fastest {:.1}), {} threads {:.1} (fastest {:.1}), speed-up {:.2}, bit for bit: {}",
                t.serial_us.0, t.serial_us.1, t.threads, t.threaded_us.0, t.threaded_us.1, t.speedup, t.identical
            );
            thread_rows.push(t);
        }
    }
    let mut kernel_rows = Vec::new();
    if !no_kernels {
        for r in &rows {
            let (nx, ny) = (r.nx, r.ny);
            eprintln!("… {nx}×{ny}, each vector kernel off in turn");
            let n = r.steps.saturating_mul(5);
            for k in biofilm_ib::studies::bench::run_kernel_comparison(nx, ny, 20, n) {
                println!(
                    "{nx}×{ny}: {}: {:.1} µs/step with all, {:.1} without, gain {:+.1} %, {} lines",
                    k.kernel.map_or("all (portable)", |k| k.name()),
                    k.all_us,
                    k.without_us,
                    100.0 * k.gain,
                    k.lines
                );
                kernel_rows.push(k);
            }
        }
    }
    let mut scheme_rows = Vec::new();
    if !no_schemes {
        for r in &rows {
            let (nx, ny) = (r.nx, r.ny);
            eprintln!("… {nx}×{ny}, standard and divergence-free scheme in turn");
            let c = biofilm_ib::studies::bench::run_scheme_comparison(nx, ny, 20, r.steps);
            println!(
                "{nx}×{ny}: standard scheme {:.1} µs/step, divergence-free {:.1} µs/step, ratio {:.3}; clock {:.2} GHz",
                c.standard.us_per_step, c.divergence_free.us_per_step, c.ratio, c.standard.clock_ghz
            );
            scheme_rows.push(c);
        }
    }
    let mut cell_rows = Vec::new();
    if !no_cells {
        let periods = 8;
        let counts = [0, 64, 256, 1024];
        eprintln!("… {}×64, {counts:?} cells, blocks in turn", 128 * periods);
        let scs: Vec<_> = counts
            .iter()
            .map(|&n| biofilm_ib::studies::bench::long_channel_scenario(128, 64, periods, n, 12))
            .collect();
        for r in biofilm_ib::studies::bench::run_bench_scenarios(&scs, 20, (steps / 8).max(100)) {
            println!(
                "{}×64, {} cells: {:.1} µs/step (fastest block {:.1}), {:.1} µs above 0 cells",
                128 * periods,
                r.n_cells,
                r.us_per_step,
                r.fastest_us_per_step,
                r.over_first_us
            );
            cell_rows.push(r);
        }
    }
    let mut extra = String::new();
    if let Some(dir) = full {
        let sc = biofilm_ib::scenario::Scenario::load("fig2-motile-strong", &[])?;
        let empty = std::fs::read_dir(&dir).map_or(true, |mut d| d.next().is_none());
        if !empty {
            if !(dir.join("scenario.toml").exists() && dir.join("summary.json").exists()) {
                return Err(InputError(format!(
                    "--full {}: not empty and not an earlier run; choose an empty or new directory",
                    dir.display()
                ))
                .into());
            }
            std::fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
        }
        eprintln!("… the full Fig. 2 run into {}", dir.display());
        let clock = |n: usize| {
            let mut g: Vec<f64> = (0..n)
                .map(|_| {
                    biofilm_ib::studies::bench::effective_clock_ghz(
                        biofilm_ib::studies::bench::CLOCK_CHAIN,
                    )
                })
                .collect();
            g.sort_by(f64::total_cmp);
            g[n / 2]
        };
        let before = clock(5);
        let mut sim = Simulation::new(sc.clone(), Some(&dir))?;
        let s = sim.run_until(sc.end_step(), &mut |_| {})?;
        let fft = biofilm_ib::studies::bench::fft_pair_us(128, 64, 400);
        let after = clock(5);
        let ghz = 0.5 * (before + after);
        println!(
            "full Fig. 2: {:.1} s wall, {:.1} µs/step, FFT pair {:.1} µs (fastest {:.1}), step / FFT pair {:.2}; clock {before:.2} GHz before, {after:.2} after, {:.0} kcycles/step",
            s.wall_s,
            s.us_per_step,
            fft.0,
            fft.1,
            s.us_per_step / fft.0,
            s.us_per_step * ghz
        );
        extra.push_str(&format!(
            "\n## The full Fig. 2 experiment\n\n`biofilm-ib bench --full DIR`: `fig2-motile-strong` (128×64, {} steps, {} cells at the end, outputs written as by `run`) in **{:.1} s** of wall time on one core ({:.1} µs per step; the FFT pair measured right after it: median {:.1} µs, fastest {:.1} µs; step / FFT pair {:.2}; the clock read before and after the run: {before:.2} and {after:.2} GHz, so ≈ {:.0} kcycles per step at their mean). The paper: 29 hours. Stages (µs per step):",
            s.steps, s.last.n_cells, s.wall_s, s.us_per_step, fft.0, fft.1, s.us_per_step / fft.0, s.us_per_step * ghz
        ));
        for (k, v) in &s.stage_us_per_step {
            extra.push_str(&format!(" {k} {v:.1};"));
        }
        extra.push('\n');
    }
    let docs_dir = doc
        .as_deref()
        .and_then(|d| d.parent())
        .unwrap_or(std::path::Path::new("docs"));
    if let Ok(text) = std::fs::read_to_string(docs_dir.join("SWEEP.md")) {
        let (a, b) = ("<!-- timings", "<!-- /timings -->");
        if let (Some(i), Some(j)) = (text.find(a), text.find(b)) {
            let table: String = text[i..j]
                .lines()
                .filter(|l| l.starts_with('|'))
                .map(|l| format!("{l}\n"))
                .collect();
            extra.push_str(&format!("\n## Sweeps\n\nThe example sweep `sweeps/links-x-motility.toml` (16 runs of 0.1 s at 128×64), timed by `biofilm-ib sweep … --jobs N --doc docs/SWEEP.md` (copied from docs/SWEEP.md; the load average says how busy the shared machine was):\n\n{table}"));
        }
    }
    extra.push_str(&biofilm_ib::studies::bench::kernels_markdown(&kernel_rows));
    if !scheme_rows.is_empty() {
        extra.push_str(&biofilm_ib::studies::bench::schemes_markdown(&scheme_rows));
    }
    if let Some(doc) = doc {
        write_doc(
            &doc,
            &biofilm_ib::studies::bench::markdown(
                &rows,
                &cell_rows,
                &thread_rows,
                &machine(),
                &extra,
            ),
        )?;
    }
    Ok(0)
}

/// `--shard K/N`: 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> Result<biofilm_ib::studies::sweep::Part, InputError> {
    let bad = || {
        InputError(format!(
            "--shard {s}: give K/N with 1 ≤ K ≤ N, e.g. 3/8 (the third of eight shares)"
        ))
    };
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok(biofilm_ib::studies::sweep::Part::Shard { k, n })
}

fn sweep(
    file: &std::path::Path,
    out: &std::path::Path,
    jobs: Option<usize>,
    force: bool,
    quiet: bool,
    doc: Option<&std::path::Path>,
    part: biofilm_ib::studies::sweep::Part,
) -> anyhow::Result<i32> {
    use biofilm_ib::studies::sweep;
    let sw = sweep::Sweep::load(file).map_err(|e| InputError(e.to_string()))?;
    let jobs = match jobs {
        Some(0) => return Err(InputError("--jobs 0: needs at least one worker".into()).into()),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if out.exists() && !out.is_dir() {
        return Err(InputError(format!(
            "--out {}: exists and is not a directory",
            out.display()
        ))
        .into());
    }
    // (a shard starting beside another may find only its sweep.toml being
    // written, or the runs/ folder)
    let ours = |name: &std::ffi::OsStr| {
        let n = name.to_string_lossy();
        n == "runs" || n.starts_with("sweep.toml")
    };
    let foreign = out.is_dir()
        && !out.join("sweep.toml").exists()
        && std::fs::read_dir(out)
            .is_ok_and(|d| d.filter_map(|e| e.ok()).any(|e| !ours(&e.file_name())));
    if foreign && !force {
        return Err(InputError(format!(
            "--out {}: the directory is not empty and holds no sweep (use --force to write into it)",
            out.display()
        ))
        .into());
    }
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::Relaxed));
    }
    let total = sw.n_runs();
    tracing::info!(
        "{}: {} points × {} seeds = {} runs of {}, {} worker threads → {}",
        file.display(),
        sw.points.len(),
        sw.seeds.len(),
        total,
        sw.file.base,
        jobs,
        out.display()
    );
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(total as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} runs {msg} [{elapsed_precise} < {eta_precise}]",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b
    };
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let opts = sweep::Options {
        jobs,
        part,
        force,
        stop: stop.clone(),
    };
    let on_done = |r: Option<&sweep::RunRecord>, done: usize| {
        let Some(r) = r else {
            // the runs reused from an earlier invocation
            bar.set_position(done as u64);
            bar.reset_eta();
            return;
        };
        if r.status != "completed" {
            failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        bar.set_position(done as u64);
        let f = failed.load(std::sync::atomic::Ordering::Relaxed);
        if f > 0 {
            bar.set_message(format!("({f} failed this time)"));
        }
    };
    let report = sweep::run(&sw, out, &opts, &on_done).map_err(|e| {
        if e.is_input() {
            anyhow::Error::from(InputError(e.to_string()))
        } else {
            e.into()
        }
    })?;
    bar.finish_and_clear();
    println!(
        "{} runs: {} reused, {} run now, {} failed, in {:.1} s with {} worker threads → {}",
        report.total,
        report.skipped,
        report.ran,
        report.failed,
        report.wall_s,
        report.jobs,
        out.display()
    );
    for r in report
        .records
        .iter()
        .flatten()
        .filter(|r| r.status != "completed")
    {
        println!(
            "  failed: point {} seed {}: {}",
            r.point,
            r.seed,
            r.error.as_deref().unwrap_or("")
        );
    }
    if let Some(doc) = doc {
        let stem = file
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("sweep")
            .to_string();
        let dir = doc.parent().filter(|d| !d.as_os_str().is_empty());
        let image = format!("sweep-{stem}.png");
        let overview = out.join("plots").join("overview.png");
        let dest = dir.map_or_else(|| PathBuf::from(&image), |d| d.join(&image));
        if let Some(d) = dir {
            std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
        }
        let bytes = std::fs::read(&overview).with_context(|| overview.display().to_string())?;
        biofilm_ib::run::output::write_atomic(&dest, &bytes)?;
        let previous = std::fs::read_to_string(doc).ok();
        let command = format!(
            "biofilm-ib sweep {} --out {} --jobs {}{} --doc {}",
            file.display(),
            out.display(),
            jobs,
            if force { " --force" } else { "" },
            doc.display()
        );
        let cpu = machine().replace(", one thread used", "");
        let text = sweep::markdown(&sw, &report, &command, &cpu, &image, previous.as_deref());
        write_doc(doc, &text)?;
        println!("wrote {}", dest.display());
    }
    if part == sweep::Part::Merge && report.interrupted {
        let missing: Vec<String> = report
            .records
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_none())
            .map(|(i, _)| {
                let (p, s) = (i / sw.seeds.len(), sw.seeds[i % sw.seeds.len()]);
                sweep::Sweep::run_dir_name(p, s)
            })
            .collect();
        eprintln!(
            "merged {} of {} runs; missing (pending in results.csv): {} — run their shards, then --merge again",
            report.total - missing.len(),
            report.total,
            missing.join(", ")
        );
        return Ok(1);
    }
    if report.interrupted {
        eprintln!(
            "interrupted: {} of {} runs finished; rerun the same command to do the rest",
            report.records.iter().flatten().count(),
            report.total
        );
        return Ok(130);
    }
    Ok(0)
}
