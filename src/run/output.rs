//! Files a run writes (SPEC §9): the resolved scenario, `diagnostics.csv`,
//! `cells.csv`, `summary.json`.
//!
//! CSV rows are appended and flushed as soon as they are complete, so an
//! interrupted run keeps every row it reported. Whole files (`scenario.toml`,
//! `summary.json`) are written to a temporary name and renamed into place.

use crate::model::Model;
pub use crate::numerics::units::{format_time, plural, time_decimals};
use crate::scenario::UM;
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An output file problem, with the path.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct OutputError {
    /// The file or directory.
    pub path: PathBuf,
    /// What went wrong.
    #[source]
    pub source: std::io::Error,
}

fn err(path: &Path, source: std::io::Error) -> OutputError {
    OutputError {
        path: path.to_path_buf(),
        source,
    }
}

/// The file name of the picture at `step` (time step `dt`, s), named by its
/// time, zero-padded so that the names sort in time order:
/// `frame_0000.06250000s.png` at t = 0.0625 s with Δt = 1.25 µs.
pub fn frame_file_name(step: u64, dt: f64) -> String {
    let d = time_decimals(dt);
    format!("frame_{:0w$.d$}s.png", step as f64 * dt, w = d + 5, d = d)
}

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    {
        let mut f = File::create(&tmp).map_err(|e| err(&tmp, e))?;
        f.write_all(bytes).map_err(|e| err(&tmp, e))?;
        f.sync_all().map_err(|e| err(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| err(path, e))
}

/// The files of one run directly in its directory (SPEC §9, `render`).
pub const RUN_FILES: [&str; 9] = [
    "scenario.toml",
    "diagnostics.csv",
    "cells.csv",
    "events.csv",
    "growth.csv",
    "checkpoint.json",
    "summary.json",
    "animation.gif",
    "diagnostics.png",
];

/// Whether `name` (a file name) is one a run writes: [`RUN_FILES`], their
/// temporary names, or in `frames/` and `vtk/` the pictures and ParaView
/// files.
fn is_run_file(sub: Option<&str>, name: &str) -> bool {
    let base = name.strip_suffix(".tmp").unwrap_or(name);
    match sub {
        None => RUN_FILES.contains(&base),
        Some("frames") => base.starts_with("frame_") && base.ends_with(".png"),
        Some("vtk") => {
            (base.starts_with("fields_") && base.ends_with(".vti"))
                || (base.starts_with("structures_") && base.ends_with(".vtp"))
                || base == "fields.pvd"
                || base == "structures.pvd"
        }
        Some(_) => false,
    }
}

/// Removes an earlier run's outputs from `dir` (for `run --force`), so that
/// no stale frame or ParaView file lies beside the new run's: the files of
/// [`RUN_FILES`], `frames/frame_*.png` and `vtk/` frames and collections.
/// A symbolic link with an output's name is removed itself, never what it
/// points to. Anything else — a user's own files — is left where it is;
/// the returned list names them.
pub fn clear_run_outputs(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let mut kept = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| err(dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| err(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let ty = entry.file_type().map_err(|e| err(&path, e))?;
        if ty.is_dir() && (name == "frames" || name == "vtk") {
            let mut left = false;
            for sub in std::fs::read_dir(&path).map_err(|e| err(&path, e))? {
                let sub = sub.map_err(|e| err(&path, e))?;
                let p = sub.path();
                let n = sub.file_name().to_string_lossy().into_owned();
                let ty = sub.file_type().map_err(|e| err(&p, e))?;
                // a link named like an output is removed (not what it
                // points to): the run would otherwise write through it
                if (ty.is_file() || ty.is_symlink()) && is_run_file(Some(&name), &n) {
                    std::fs::remove_file(&p).map_err(|e| err(&p, e))?;
                } else {
                    kept.push(p);
                    left = true;
                }
            }
            if !left {
                std::fs::remove_dir(&path).map_err(|e| err(&path, e))?;
            }
        } else if (ty.is_file() || ty.is_symlink()) && is_run_file(None, &name) {
            std::fs::remove_file(&path).map_err(|e| err(&path, e))?;
        } else {
            kept.push(path);
        }
    }
    kept.sort();
    Ok(kept)
}

/// Why a directory cannot take a new run's outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutDirRefusal {
    /// It exists and holds files (a run, or the user's own).
    NotEmpty,
    /// It exists and is a file, not a directory.
    NotADirectory,
    /// It exists but cannot be listed: what is in it is unknown.
    Unreadable,
}

impl std::fmt::Display for OutDirRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            OutDirRefusal::NotEmpty => "the directory exists and is not empty",
            OutDirRefusal::NotADirectory => "exists and is not a directory",
            OutDirRefusal::Unreadable => "the directory exists but cannot be listed",
        })
    }
}

/// Whether `dir` can take a new run's outputs without touching anything
/// there: it does not exist, or is an empty directory. Every front end
/// (`run`, the Python package) asks this before a file is written.
pub fn check_out_dir(dir: &Path) -> Result<(), OutDirRefusal> {
    if dir.exists() && !dir.is_dir() {
        return Err(OutDirRefusal::NotADirectory);
    }
    if !dir.is_dir() {
        return Ok(());
    }
    match std::fs::read_dir(dir).map(|mut d| d.next().is_none()) {
        Err(_) => Err(OutDirRefusal::Unreadable),
        Ok(false) => Err(OutDirRefusal::NotEmpty),
        Ok(true) => Ok(()),
    }
}

/// A CSV file written row by row.
pub struct CsvWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl CsvWriter {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path, header: &str) -> Result<Self, OutputError> {
        let f = File::create(path).map_err(|e| err(path, e))?;
        let mut w = CsvWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(f),
        };
        w.line(header)?;
        w.flush()?;
        Ok(w)
    }

    /// Appends one line (a newline is added).
    pub fn line(&mut self, text: &str) -> Result<(), OutputError> {
        writeln!(self.out, "{text}").map_err(|e| err(&self.path, e))
    }

    /// Flushes complete rows to the file.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.out.flush().map_err(|e| err(&self.path, e))
    }
}

/// Header of `diagnostics.csv` (SPEC §9).
/// A column that does not apply (no substrate, no cell) is empty.
pub const DIAGNOSTICS_HEADER: &str = "step,time_s,n_cells,n_motile,n_wall_linked,n_cc_links,n_cw_links,links_formed,links_broken,cells_inserted,cells_removed,max_speed_um_s,flow_rate_um2_s,mean_substrate,min_substrate,mean_aspect_ratio,mean_cell_area_um2";

/// Rows of a `diagnostics.csv` text as numbers (header dropped; rows with
/// fewer than the 15 columns of [`DIAGNOSTICS_HEADER`] skipped; an
/// unreadable number is NaN). Columns as the header: 1 `time_s`,
/// 2 `n_cells`, 4 `n_wall_linked`, 12 `flow_rate_um2_s`, …
pub fn diagnostics_rows(csv: &str) -> Vec<Vec<f64>> {
    numeric_rows(csv, 15)
}

/// The rows of a `growth.csv` ([`GROWTH_HEADER`]) as numbers; rows with
/// fewer columns than the header are left out.
pub fn growth_rows(csv: &str) -> Vec<Vec<f64>> {
    numeric_rows(csv, GROWTH_HEADER.split(',').count())
}

/// A CSV text's rows after the header as numbers (an unreadable one is
/// NaN), keeping the rows of at least `columns` fields.
fn numeric_rows(csv: &str, columns: usize) -> Vec<Vec<f64>> {
    csv.lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .filter(|r: &Vec<f64>| r.len() >= columns)
        .collect()
}

/// The volume flux of a run (µm²/s) from its diagnostics rows:
/// `(flux at the first row after t = 0, mean flux over the last 5 % of the
/// run)`; NaN where there are no such rows. Their ratio is the occlusion
/// measure of the reproduction and the sweeps.
pub fn flux_start_end(rows: &[Vec<f64>]) -> (f64, f64) {
    let t_end = rows.last().map_or(f64::NAN, |r| r[1]);
    let start = rows.iter().find(|r| r[0] > 0.0).map_or(f64::NAN, |r| r[12]);
    let tail: Vec<f64> = rows
        .iter()
        .filter(|r| r[1] >= 0.95 * t_end)
        .map(|r| r[12])
        .collect();
    (start, tail.iter().sum::<f64>() / tail.len() as f64)
}

/// What the inserted cells did before their first link, from `events.csv`:
/// the time a cell swims freely before it is captured, against its runs
/// (issue 16: chemotaxis acts only if cells tumble before they are caught).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CaptureStats {
    /// Cells inserted over the run.
    pub inserted: usize,
    /// Of those, cells that formed a link (cell–cell or cell–wall).
    pub captured: usize,
    /// Mean time from insertion to the first link of the captured cells (s).
    pub mean_time_to_capture_s: f64,
    /// Mean time every inserted cell spent unlinked in the channel: until
    /// its first link, its removal or the end of the run (s).
    pub mean_free_s: f64,
    /// Tumbles of the inserted cells per inserted cell.
    pub tumbles_per_cell: f64,
}

/// [`CaptureStats`] of a run from its `events.csv` text and its end time (s).
pub fn capture_stats(events: &str, end_s: f64) -> CaptureStats {
    use std::collections::BTreeMap;
    // per inserted cell: insertion time, and when its free time ended and
    // whether by a link (None while it swims unlinked)
    type Free = BTreeMap<u64, (f64, Option<(f64, bool)>)>;
    let mut cells: Free = BTreeMap::new();
    let mut tumbles = 0usize;
    for line in events.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            continue;
        }
        let (Ok(t), Ok(cell)) = (f[1].parse::<f64>(), f[3].parse::<u64>()) else {
            continue;
        };
        let end = |cells: &mut Free, id: u64, link: bool| {
            if let Some((_, e @ None)) = cells.get_mut(&id) {
                *e = Some((t, link));
            }
        };
        match f[2] {
            "inserted" => {
                cells.insert(cell, (t, None));
            }
            "tumble" if cells.get(&cell).is_some_and(|c| c.1.is_none()) => tumbles += 1,
            "cw_link_formed" => end(&mut cells, cell, true),
            "cc_link_formed" => {
                end(&mut cells, cell, true);
                // value: the other cell's identity
                if let Ok(other) = f[4].parse::<f64>() {
                    end(&mut cells, other as u64, true);
                }
            }
            "removed_downstream" | "removed_upstream" => end(&mut cells, cell, false),
            _ => {}
        }
    }
    let n = cells.len();
    let (mut captured, mut capture_sum, mut free_sum) = (0usize, 0.0, 0.0);
    for (t0, e) in cells.values() {
        let (t1, link) = e.unwrap_or((end_s, false));
        free_sum += t1 - t0;
        if link {
            captured += 1;
            capture_sum += t1 - t0;
        }
    }
    CaptureStats {
        inserted: n,
        captured,
        mean_time_to_capture_s: if captured > 0 {
            capture_sum / captured as f64
        } else {
            f64::NAN
        },
        mean_free_s: if n > 0 { free_sum / n as f64 } else { f64::NAN },
        tumbles_per_cell: if n > 0 {
            tumbles as f64 / n as f64
        } else {
            f64::NAN
        },
    }
}

/// The mean of `xs`, `None` if empty.
fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let (n, sum) = xs.fold((0usize, 0.0), |(n, s), x| (n + 1, s + x));
    (n > 0).then(|| sum / n as f64)
}

/// Header of `cells.csv` (SPEC §9).
pub const CELLS_HEADER: &str = "step,time_s,id,x_um,y_um,motile,n_links,wall_links";

/// One cell as a row of `cells.csv` ([`CELLS_HEADER`], less the step and
/// time).
#[derive(Clone, Debug, PartialEq)]
pub struct CellRow {
    /// The cell's identity.
    pub id: u64,
    /// Centroid x (µm), wrapped into the box.
    pub x_um: f64,
    /// Centroid y (µm), wrapped into the box.
    pub y_um: f64,
    /// Whether it swims.
    pub motile: bool,
    /// Its links (to cells and walls).
    pub n_links: u32,
    /// Its links to a wall.
    pub wall_links: usize,
}

/// The rows of `cells.csv` for the model's cells now, in the model's order.
pub fn cell_rows(model: &Model) -> Vec<CellRow> {
    let g = &model.params.grid;
    model
        .state
        .cells
        .iter()
        .map(|cell| {
            let c = g.wrap(cell.ring.centroid());
            CellRow {
                id: cell.id,
                x_um: c[0] / UM,
                y_um: c[1] / UM,
                motile: cell.motility.motile,
                n_links: cell.n_links,
                wall_links: model
                    .state
                    .links
                    .iter()
                    .filter(|l| l.cell == cell.id && l.is_wall())
                    .count(),
            }
        })
        .collect()
}

/// One row of `diagnostics.csv`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Diagnostics {
    /// Step.
    pub step: u64,
    /// Time (s).
    pub time_s: f64,
    /// Cells in the box.
    pub n_cells: usize,
    /// Motile cells.
    pub n_motile: usize,
    /// Cells with at least one wall link.
    pub n_wall_linked: usize,
    /// Cell–cell links.
    pub n_cc_links: usize,
    /// Cell–wall links.
    pub n_cw_links: usize,
    /// Links formed since the start.
    pub links_formed: u64,
    /// Links broken since the start.
    pub links_broken: u64,
    /// Cells inserted since the start.
    pub cells_inserted: u64,
    /// Cells removed since the start.
    pub cells_removed: u64,
    /// Largest fluid speed on the grid (µm/s).
    pub max_speed_um_s: f64,
    /// Volume flux through the channel (µm²/s).
    pub flow_rate_um2_s: f64,
    /// Mean substrate over the channel region (`None` without substrate).
    pub mean_substrate: Option<f64>,
    /// Minimum substrate over the channel region (`None` without substrate).
    pub min_substrate: Option<f64>,
    /// Mean aspect ratio of the cells' rings ([`crate::model::structure::Ring::aspect_ratio`];
    /// `None` without cells).
    pub mean_aspect_ratio: Option<f64>,
    /// Mean area enclosed by the cells' rings (µm²; `None` without cells).
    pub mean_cell_area_um2: Option<f64>,
}

impl Diagnostics {
    /// The diagnostics of the model now; `max_speed` (cm/s) is passed in
    /// because the run loop has just computed it for the blow-up check.
    pub fn of(model: &Model, max_speed: f64) -> Self {
        Diagnostics {
            step: model.state.step,
            time_s: model.time(),
            n_cells: model.state.cells.len(),
            n_motile: model
                .state
                .cells
                .iter()
                .filter(|c| c.motility.motile)
                .count(),
            n_wall_linked: model
                .state
                .cells
                .iter()
                .filter(|c| {
                    model
                        .state
                        .links
                        .iter()
                        .any(|l| l.cell == c.id && l.is_wall())
                })
                .count(),
            n_cc_links: model.state.links.iter().filter(|l| !l.is_wall()).count(),
            n_cw_links: model.state.links.iter().filter(|l| l.is_wall()).count(),
            links_formed: model.state.links_formed,
            links_broken: model.state.links_broken,
            mean_substrate: model.params.substrate.map(|_| model.substrate_stats().0),
            min_substrate: model.params.substrate.map(|_| model.substrate_stats().1),
            mean_aspect_ratio: mean(model.state.cells.iter().map(|c| c.ring.aspect_ratio())),
            mean_cell_area_um2: mean(model.state.cells.iter().map(|c| c.ring.area() / (UM * UM))),
            cells_inserted: model.state.cells_inserted,
            cells_removed: model.state.cells_removed,
            max_speed_um_s: max_speed / UM,
            flow_rate_um2_s: model.flow_rate() / (UM * UM),
        }
    }

    /// The CSV row.
    pub fn csv(&self) -> String {
        let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.9e}"));
        format!(
            "{},{:.9e},{},{},{},{},{},{},{},{},{},{:.9e},{:.9e},{},{},{},{}",
            self.step,
            self.time_s,
            self.n_cells,
            self.n_motile,
            self.n_wall_linked,
            self.n_cc_links,
            self.n_cw_links,
            self.links_formed,
            self.links_broken,
            self.cells_inserted,
            self.cells_removed,
            self.max_speed_um_s,
            self.flow_rate_um2_s,
            opt(self.mean_substrate),
            opt(self.min_substrate),
            opt(self.mean_aspect_ratio),
            opt(self.mean_cell_area_um2)
        )
    }
}

/// Header of `events.csv`: one row per event; `value` is the tumble angle
/// (rad) or the new cell's swimming direction (rad), `x_um, y_um` the centroid.
pub const EVENTS_HEADER: &str = "step,time_s,event,cell,value,x_um,y_um";

/// A checkpoint: the complete state of the model (`checkpoint.json`).
#[derive(Serialize, serde::Deserialize)]
pub struct Checkpoint {
    /// Format version.
    pub format: u32,
    /// The state.
    pub state: crate::model::State,
}

/// Current checkpoint format.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Writes `dir/checkpoint.json` (the whole state) atomically. The events
/// of the steps before it must be in events.csv first (the tables writer
/// flushes them at the checkpoints' steps), so that a resume from it drops
/// and rewrites exactly the events after it.
pub fn write_checkpoint(dir: &Path, state: &crate::model::State) -> Result<(), OutputError> {
    let ck = Checkpoint {
        format: CHECKPOINT_FORMAT,
        state: state.clone(),
    };
    let text = serde_json::to_vec(&ck).expect("state serialises");
    write_atomic(&dir.join("checkpoint.json"), &text)
}

impl Checkpoint {
    /// Whether this checkpoint's state fits `model` (built from the run's
    /// scenario); otherwise which part differs: the format, a field's size
    /// (the grid, the substrate), the walls or their points, the ring
    /// points, the order of the cells, or a link that names a missing cell
    /// or point.
    pub fn check(&self, model: &Model) -> Result<(), String> {
        use crate::model::links::{cell_index, Target};
        let (st, m) = (&self.state, &model.state);
        if self.format != CHECKPOINT_FORMAT {
            return Err(format!(
                "format {} where this build reads {CHECKPOINT_FORMAT}",
                self.format
            ));
        }
        for (name, a, b) in [
            ("velocity u", st.u.len(), m.u.len()),
            ("velocity v", st.v.len(), m.v.len()),
            ("substrate", st.c.len(), m.c.len()),
        ] {
            if a != b {
                return Err(format!(
                    "the {name} field has {a} values and the scenario's grid {b} (grid or substrate.enabled differ)"
                ));
            }
        }
        if st.walls.len() != m.walls.len() {
            return Err(format!(
                "{} walls against the scenario's {}",
                st.walls.len(),
                m.walls.len()
            ));
        }
        for (k, (a, b)) in st.walls.iter().zip(&m.walls).enumerate() {
            if a.len() != b.len() {
                return Err(format!(
                    "walls[{k}] has {} points against the scenario's {}",
                    a.len(),
                    b.len()
                ));
            }
        }
        let n = model.params.ring_points;
        if let Some(c) = st.cells.iter().find(|c| c.ring.len() != n) {
            return Err(format!(
                "cell {} has {} ring points against the scenario's {n}",
                c.id,
                c.ring.len()
            ));
        }
        if let Some(w) = st.cells.windows(2).find(|w| w[0].id >= w[1].id) {
            return Err(format!(
                "cell ids out of order ({} before {})",
                w[0].id, w[1].id
            ));
        }
        let point_ok = |cell: u64, point: u32| {
            cell_index(&st.cells, cell).is_some_and(|i| (point as usize) < st.cells[i].ring.len())
        };
        for (k, l) in st.links.iter().enumerate() {
            let ok = point_ok(l.cell, l.point)
                && match l.target {
                    Target::Cell { cell, point } => point_ok(cell, point),
                    Target::Wall { wall, point } => st
                        .walls
                        .get(wall as usize)
                        .is_some_and(|w| (point as usize) < w.len()),
                };
            if !ok {
                return Err(format!(
                    "link {k} names a cell, wall or point that is not there"
                ));
            }
        }
        Ok(())
    }
}

/// Keeps the header and the rows of a CSV file whose first column (the
/// step) passes `keep`, rewriting it atomically.
fn truncate_rows(path: &Path, keep: impl Fn(u64) -> bool) -> Result<(), OutputError> {
    let text = std::fs::read_to_string(path).map_err(|e| err(path, e))?;
    let mut out = String::with_capacity(text.len());
    let cols = text.lines().next().map_or(0, |h| h.split(',').count());
    for (i, line) in text.lines().enumerate() {
        let step = line.split(',').next().and_then(|s| s.parse::<u64>().ok());
        // a partly written last line (wrong column count) is dropped
        let complete = line.split(',').count() == cols;
        if i == 0 || (complete && step.is_some_and(&keep)) {
            out.push_str(line);
            out.push('\n');
        }
    }
    write_atomic(path, out.as_bytes())
}

fn append(path: &Path) -> Result<CsvWriter, OutputError> {
    let f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| err(path, e))?;
    Ok(CsvWriter {
        path: path.to_path_buf(),
        out: BufWriter::new(f),
    })
}

/// Header of `growth.csv` (runs with growth on): one row per output row,
/// the colony's numbers ([`crate::model::growth::GrowthReport`]).
pub const GROWTH_HEADER: &str = "step,time_s,bio_time_h,n_cells,n_tied,biomass_um2,eps_um2,ring_area_um2,max_area_error,grown_um2,consumed_um2,lost_um2,divisions,footprint_um2,flow_rate_um2_s,colony_speed_um_s,net_source_um2_s,peak_source_um2_s,inserted_um2";

/// The open output files of a run.
pub struct Outputs {
    dir: PathBuf,
    diagnostics: CsvWriter,
    cells: CsvWriter,
    events: CsvWriter,
    /// `growth.csv`, for runs with growth.
    growth: Option<CsvWriter>,
}

impl Outputs {
    /// Creates `dir` (if needed) and the CSV files, and writes the resolved
    /// scenario.
    /// With `growth`, `growth.csv` too.
    pub fn create(dir: &Path, scenario_toml: &str, growth: bool) -> Result<Self, OutputError> {
        std::fs::create_dir_all(dir).map_err(|e| err(dir, e))?;
        write_atomic(&dir.join("scenario.toml"), scenario_toml.as_bytes())?;
        Ok(Outputs {
            dir: dir.to_path_buf(),
            diagnostics: CsvWriter::create(&dir.join("diagnostics.csv"), DIAGNOSTICS_HEADER)?,
            cells: CsvWriter::create(&dir.join("cells.csv"), CELLS_HEADER)?,
            events: CsvWriter::create(&dir.join("events.csv"), EVENTS_HEADER)?,
            growth: if growth {
                Some(CsvWriter::create(&dir.join("growth.csv"), GROWTH_HEADER)?)
            } else {
                None
            },
        })
    }

    /// Reopens the files of an interrupted or finished run in `dir` to
    /// continue from step `step`: rows after it (events at or after it) are
    /// dropped, the rest kept, and new rows are appended.
    ///
    /// Rows are kept only at multiples of `every` (the output interval in
    /// steps): the extra row a finished run writes at its last step is one
    /// an uninterrupted longer run would not have.
    pub fn reopen(dir: &Path, step: u64, every: u64) -> Result<Self, OutputError> {
        let keep = |s: u64| s <= step && s.is_multiple_of(every.max(1));
        truncate_rows(&dir.join("diagnostics.csv"), keep)?;
        truncate_rows(&dir.join("cells.csv"), keep)?;
        truncate_rows(&dir.join("events.csv"), |s| s < step)?;
        let growth = dir.join("growth.csv");
        let growth = if growth.exists() {
            truncate_rows(&growth, keep)?;
            Some(append(&growth)?)
        } else {
            None
        };
        Ok(Outputs {
            dir: dir.to_path_buf(),
            diagnostics: append(&dir.join("diagnostics.csv"))?,
            cells: append(&dir.join("cells.csv"))?,
            events: append(&dir.join("events.csv"))?,
            growth,
        })
    }

    /// The output directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Appends events (written with the next flush).
    pub fn events(&mut self, events: &[crate::model::Event], dt: f64) -> Result<(), OutputError> {
        for e in events {
            self.events.line(&format!(
                "{},{:.9e},{},{},{:.9e},{:.9e},{:.9e}",
                e.step,
                e.step as f64 * dt,
                e.kind.name(),
                e.cell,
                e.value,
                e.at[0] / UM,
                e.at[1] / UM
            ))?;
        }
        Ok(())
    }

    /// Flushes the events written so far.
    pub fn flush_events(&mut self) -> Result<(), OutputError> {
        self.events.flush()
    }

    /// Writes one output interval: a diagnostics row and a row per cell.
    pub fn record(&mut self, model: &Model, diag: &Diagnostics) -> Result<(), OutputError> {
        self.events.flush()?;
        self.diagnostics.line(&diag.csv())?;
        for r in cell_rows(model) {
            self.cells.line(&format!(
                "{},{:.9e},{},{:.9e},{:.9e},{},{},{}",
                model.state.step,
                model.time(),
                r.id,
                r.x_um,
                r.y_um,
                u8::from(r.motile),
                r.n_links,
                r.wall_links
            ))?;
        }
        self.cells.flush()?;
        if let (Some(w), Some(r)) = (&mut self.growth, model.growth_report()) {
            w.line(&format!(
                "{},{:.9e},{:.9e},{},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
                model.state.step,
                model.time(),
                r.bio_time_h,
                r.n_cells,
                r.n_tied,
                r.biomass_um2,
                r.eps_um2,
                r.ring_area_um2,
                r.max_area_error,
                r.grown_um2,
                r.consumed_um2,
                r.lost_um2,
                r.divisions,
                r.footprint_um2,
                diag.flow_rate_um2_s,
                r.colony_speed_um_s,
                r.net_source_um2_s,
                r.peak_source_um2_s,
                r.inserted_um2
            ))?;
            w.flush()?;
        }
        self.diagnostics.flush()
    }

    /// Writes `summary.json` atomically.
    pub fn summary(&self, summary: &impl Serialize) -> Result<(), OutputError> {
        let text = serde_json::to_string_pretty(summary).expect("summary serialises");
        write_atomic(&self.dir.join("summary.json"), text.as_bytes())
    }
}

/// ParaView output: XML VTK files of the fluid grid (`fields_NNNNNN.vti`:
/// velocity in µm/s, pressure in dyn/cm², substrate, channel region) and of
/// the Lagrangian structures (`structures_NNNNNN.vtp`: walls, rings and links
/// as lines, in µm), with `fields.pvd` and `structures.pvd` time collections
/// rewritten atomically after every frame.
pub struct VtkWriter {
    dir: PathBuf,
    frames: Vec<(f64, String, String)>,
    pressure: Vec<f64>,
}

fn ascii(values: impl Iterator<Item = f64>) -> String {
    let mut s = String::new();
    for (k, v) in values.enumerate() {
        if k > 0 {
            s.push(if k % 9 == 0 { '\n' } else { ' ' });
        }
        s.push_str(&format!("{v:.9e}"));
    }
    s
}

/// The `(timestep, file)` entries of a `.pvd` collection, in order.
pub fn pvd_entries(text: &str) -> Vec<(f64, String)> {
    text.lines()
        .filter_map(|l| {
            let ts = l
                .split("timestep=\"")
                .nth(1)?
                .split('"')
                .next()?
                .parse()
                .ok()?;
            let f = l.split("file=\"").nth(1)?.split('"').next()?.to_string();
            Some((ts, f))
        })
        .collect()
}

impl VtkWriter {
    /// A writer into `dir/vtk`; existing frames of a resumed run are kept
    /// up to `keep_until`, the checkpoint's step (read from the file names).
    pub fn new(dir: &Path, keep_until: Option<u64>) -> Result<Self, OutputError> {
        let d = dir.join("vtk");
        std::fs::create_dir_all(&d).map_err(|e| err(&d, e))?;
        let mut frames = Vec::new();
        if let (Some(t_max), Ok(text)) = (keep_until, std::fs::read_to_string(d.join("fields.pvd")))
        {
            let sp = std::fs::read_to_string(d.join("structures.pvd")).unwrap_or_default();
            let files = pvd_entries;
            let step_of = |f: &str| {
                f.trim_start_matches("fields_")
                    .trim_end_matches(".vti")
                    .parse::<u64>()
                    .ok()
            };
            for ((t, f), (_, g)) in files(&text).into_iter().zip(files(&sp)) {
                if step_of(&f).is_some_and(|s| s <= t_max) {
                    frames.push((t, f, g));
                }
            }
        }
        Ok(VtkWriter {
            dir: d,
            frames,
            pressure: Vec::new(),
        })
    }

    /// Writes one frame of `model` and updates the collections.
    pub fn frame(&mut self, model: &mut Model) -> Result<(), OutputError> {
        let g = model.params.grid;
        let step = model.state.step;
        self.pressure.resize(g.len(), 0.0);
        model.pressure(&mut self.pressure);
        let (fname, sname) = (
            format!("fields_{step:09}.vti"),
            format!("structures_{step:09}.vtp"),
        );
        let ext = format!("0 {} 0 {} 0 0", g.nx - 1, g.ny - 1);
        let mut v = format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<ImageData WholeExtent=\"{ext}\" Origin=\"0 0 0\" Spacing=\"{} {} 1\">\n<Piece Extent=\"{ext}\">\n<PointData Vectors=\"velocity_um_s\" Scalars=\"pressure_dyn_cm2\">\n",
            g.hx / UM,
            g.hy / UM
        );
        let u = &model.state.u;
        let vv = &model.state.v;
        v.push_str("<DataArray type=\"Float64\" Name=\"velocity_um_s\" NumberOfComponents=\"3\" format=\"ascii\">\n");
        v.push_str(&ascii(
            (0..g.len()).flat_map(|k| [u[k] / UM, vv[k] / UM, 0.0]),
        ));
        v.push_str("\n</DataArray>\n<DataArray type=\"Float64\" Name=\"pressure_dyn_cm2\" format=\"ascii\">\n");
        v.push_str(&ascii(self.pressure.iter().copied()));
        if !model.state.c.is_empty() {
            v.push_str("\n</DataArray>\n<DataArray type=\"Float64\" Name=\"substrate\" format=\"ascii\">\n");
            v.push_str(&ascii(model.state.c.iter().copied()));
        }
        v.push_str("\n</DataArray>\n<DataArray type=\"Float64\" Name=\"channel_region\" format=\"ascii\">\n");
        v.push_str(&ascii(model.region.iter().map(|&r| f64::from(u8::from(r)))));
        v.push_str("\n</DataArray>\n</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
        write_atomic(&self.dir.join(&fname), v.as_bytes())?;

        // Structures: points (walls, then cells), lines for walls, rings, links.
        let st = &model.state;
        let mut pts: Vec<[f64; 2]> = Vec::new();
        let mut lines: Vec<Vec<usize>> = Vec::new();
        let mut kind: Vec<f64> = Vec::new();
        let mut ident: Vec<f64> = Vec::new();
        let mut wall_off = Vec::new();
        for (wi, w) in st.walls.iter().enumerate() {
            let o = pts.len();
            wall_off.push(o);
            pts.extend_from_slice(&w.points);
            // the closing segment of a periodic wall would cross the box: left out
            lines.push((o..o + w.len()).collect());
            kind.push(0.0);
            ident.push(wi as f64);
        }
        let mut cell_off = std::collections::BTreeMap::new();
        for c in &st.cells {
            let o = pts.len();
            cell_off.insert(c.id, o);
            pts.extend_from_slice(&c.ring.points);
            let mut l: Vec<usize> = (o..o + c.ring.len()).collect();
            l.push(o);
            lines.push(l);
            kind.push(1.0);
            ident.push(c.id as f64);
        }
        for l in &st.links {
            let a = cell_off[&l.cell] + l.point as usize;
            let b = match l.target {
                crate::model::links::Target::Cell { cell, point } => {
                    cell_off[&cell] + point as usize
                }
                crate::model::links::Target::Wall { wall, point } => {
                    wall_off[wall as usize] + point as usize
                }
            };
            let d = [pts[b][0] - pts[a][0], pts[b][1] - pts[a][1]];
            if d[0].abs() < 0.5 * g.lx && d[1].abs() < 0.5 * g.ly {
                lines.push(vec![a, b]);
                kind.push(2.0);
                ident.push(l.cell as f64);
            }
        }
        let conn: Vec<f64> = lines.iter().flatten().map(|&k| k as f64).collect();
        let mut offs = Vec::with_capacity(lines.len());
        let mut acc = 0usize;
        for l in &lines {
            acc += l.len();
            offs.push(acc as f64);
        }
        let mut s = format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<PolyData>\n<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
            pts.len(),
            lines.len()
        );
        s.push_str(&ascii(pts.iter().flat_map(|p| [p[0] / UM, p[1] / UM, 0.0])));
        s.push_str("\n</DataArray>\n</Points>\n<Lines>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
        s.push_str(
            &conn
                .iter()
                .map(|k| format!("{}", *k as i64))
                .collect::<Vec<_>>()
                .join(" "),
        );
        s.push_str(
            "\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
        );
        s.push_str(
            &offs
                .iter()
                .map(|k| format!("{}", *k as i64))
                .collect::<Vec<_>>()
                .join(" "),
        );
        s.push_str("\n</DataArray>\n</Lines>\n<CellData Scalars=\"kind\">\n<DataArray type=\"Float64\" Name=\"kind\" format=\"ascii\">\n");
        s.push_str(&ascii(kind.into_iter()));
        s.push_str("\n</DataArray>\n<DataArray type=\"Float64\" Name=\"id\" format=\"ascii\">\n");
        s.push_str(&ascii(ident.into_iter()));
        s.push_str("\n</DataArray>\n</CellData>\n</Piece>\n</PolyData>\n</VTKFile>\n");
        write_atomic(&self.dir.join(&sname), s.as_bytes())?;

        self.frames.push((model.time(), fname, sname));
        for (name, pick) in [("fields.pvd", 0usize), ("structures.pvd", 1)] {
            let mut p = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n");
            for (t, f, g) in &self.frames {
                let file = if pick == 0 { f } else { g };
                p.push_str(&format!(
                    "<DataSet timestep=\"{t:.9e}\" part=\"0\" file=\"{file}\"/>\n"
                ));
            }
            p.push_str("</Collection>\n</VTKFile>\n");
            write_atomic(&self.dir.join(name), p.as_bytes())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_print_to_the_precision_of_the_step() {
        assert_eq!(time_decimals(1.25e-6), 8);
        assert_eq!(time_decimals(1e-7), 7);
        assert_eq!(time_decimals(2.0), 0);
        assert_eq!(time_decimals(0.5), 1);
        assert_eq!(format_time(0.15000000000000002, 1.25e-6), "0.15");
        assert_eq!(format_time(0.02, 1e-7), "0.02");
        assert_eq!(format_time(1.25e-6 * 3.0, 1.25e-6), "0.00000375");
        assert_eq!(format_time(0.0, 1.25e-6), "0");
        assert_eq!(format_time(12.0, 2.0), "12");
        assert_eq!(frame_file_name(50_000, 1.25e-6), "frame_0000.06250000s.png");
        assert_eq!(plural(1, "cell"), "1 cell");
        assert_eq!(plural(0, "cell"), "0 cells");
    }
}
