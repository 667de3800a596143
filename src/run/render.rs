//! Pictures drawn like the paper's figures, as a scientist would put them
//! in a paper: walls, rings, links, velocity arrows with a scale, the
//! substrate or the speed as a colour map with a colour bar in units, axes
//! in µm, the time in the corner (`plotters` with its bitmap backend and the
//! bundled DejaVu Sans font, see [`figure`]); PNG (`png`) and animated GIF
//! (`gif`), pure Rust. A small rasteriser with a 5×7 font remains for the
//! sweep plots.
//!
//! A [`Frame`] is what a picture needs; it is taken from a running model
//! ([`Frame::of`]) or read back from the ParaView files of a finished run
//! ([`Frame::from_vtk`]), so `biofilm-ib render DIR` redraws any run.

use crate::scenario::UM;
use std::path::Path;

pub mod figure;

/// What one picture shows, in µm and µm/s.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Time (s).
    pub time: f64,
    /// Biological time (h), for runs with growth.
    pub bio_time_h: Option<f64>,
    /// Box (µm).
    pub size: [f64; 2],
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// Velocity at the nodes (µm/s), grid order.
    pub u: Vec<f64>,
    /// Velocity at the nodes (µm/s), grid order.
    pub v: Vec<f64>,
    /// Substrate at the nodes (empty if none).
    pub c: Vec<f64>,
    /// Channel region flags.
    pub region: Vec<bool>,
    /// Polylines to draw: (kind 0 wall / 1 ring / 2 link, points in µm).
    pub lines: Vec<(u8, Vec<[f64; 2]>)>,
}

/// An RGB image.
pub struct Image {
    /// Width (px).
    pub w: usize,
    /// Height (px).
    pub h: usize,
    /// Pixels, RGB, row-major from the top.
    pub rgb: Vec<u8>,
}

impl Image {
    /// A white image.
    pub(crate) fn new(w: usize, h: usize) -> Self {
        Image {
            w,
            h,
            rgb: vec![255; w * h * 3],
        }
    }
    pub(crate) fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let k = (y as usize * self.w + x as usize) * 3;
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }
    pub(crate) fn line(&mut self, a: [f64; 2], b: [f64; 2], c: [u8; 3], thick: i64) {
        let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (
                (a[0] + t * (b[0] - a[0])).round() as i64,
                (a[1] + t * (b[1] - a[1])).round() as i64,
            );
            for dx in 0..thick {
                for dy in 0..thick {
                    self.put(x + dx, y + dy, c);
                }
            }
        }
    }
    /// Text in the 5×7 font at twice its size, 12 px per character.
    pub(crate) fn text(&mut self, s: &str, x: i64, y: i64, c: [u8; 3]) {
        for (i, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (1 << (4 - col)) != 0 {
                        for s2 in 0..2 {
                            for t2 in 0..2 {
                                self.put(
                                    x + i as i64 * 12 + col * 2 + s2,
                                    y + row as i64 * 2 + t2,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    /// Writes the image as PNG (atomically).
    pub fn save_png(&self, path: &Path) -> std::io::Result<()> {
        let mut buf = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut buf, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().map_err(std::io::Error::other)?;
            wr.write_image_data(&self.rgb)
                .map_err(std::io::Error::other)?;
        }
        crate::run::output::write_atomic(path, &buf).map_err(|e| e.source)
    }
}

/// 5×7 glyphs of the characters the pictures use.
fn glyph(c: char) -> [u8; 7] {
    match c {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        't' => [8, 8, 28, 8, 8, 9, 6],
        's' => [0, 0, 14, 16, 14, 1, 30],
        'c' => [0, 0, 14, 16, 16, 17, 14],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        // letters and signs for the sweep plots' titles and legends
        'a' => [0, 0, 14, 1, 15, 17, 15],
        'b' => [16, 16, 22, 25, 17, 17, 30],
        'd' => [1, 1, 13, 19, 17, 17, 15],
        'e' => [0, 0, 14, 17, 31, 16, 14],
        'f' => [6, 9, 8, 28, 8, 8, 8],
        'g' => [0, 0, 15, 17, 15, 1, 14],
        'h' => [16, 16, 22, 25, 17, 17, 17],
        'i' => [4, 0, 12, 4, 4, 4, 14],
        'j' => [2, 0, 6, 2, 2, 18, 12],
        'k' => [16, 16, 18, 20, 24, 20, 18],
        'l' => [12, 4, 4, 4, 4, 4, 14],
        'm' => [0, 0, 26, 21, 21, 17, 17],
        'n' => [0, 0, 22, 25, 17, 17, 17],
        'o' => [0, 0, 14, 17, 17, 17, 14],
        'p' => [0, 0, 30, 17, 30, 16, 16],
        'q' => [0, 0, 13, 19, 15, 1, 1],
        'r' => [0, 0, 22, 25, 16, 16, 16],
        'u' => [0, 0, 17, 17, 17, 19, 13],
        'v' => [0, 0, 17, 17, 17, 10, 4],
        'w' => [0, 0, 17, 17, 21, 21, 10],
        'x' => [0, 0, 17, 10, 4, 10, 17],
        'y' => [0, 0, 17, 17, 15, 1, 14],
        'z' => [0, 0, 31, 2, 4, 8, 31],
        'A'..='Z' => glyph(c.to_ascii_lowercase()),
        '_' => [0, 0, 0, 0, 0, 0, 31],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '/' => [1, 1, 2, 4, 8, 16, 16],
        '±' => [4, 4, 31, 4, 4, 0, 31],
        '%' => [24, 25, 2, 4, 8, 19, 3],
        '"' => [10, 10, 0, 0, 0, 0, 0],
        _ => [0; 7],
    }
}

/// A perceptual blue–green–yellow ramp for c ∈ [0, 1].
pub fn ramp(c: f64) -> [u8; 3] {
    let t = c.clamp(0.0, 1.0);
    let stops = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let mut out = [0u8; 3];
    for k in 0..3 {
        out[k] = (stops[i][k] + f * (stops[i + 1][k] - stops[i][k])) as u8;
    }
    out
}

impl Frame {
    /// The picture data of a model now.
    pub fn of(model: &crate::model::Model) -> Frame {
        let g = model.params.grid;
        let st = &model.state;
        let mut lines = Vec::new();
        for w in &st.walls {
            lines.push((
                0u8,
                w.points.iter().map(|p| [p[0] / UM, p[1] / UM]).collect(),
            ));
        }
        for c in &st.cells {
            let mut pts: Vec<[f64; 2]> = c
                .ring
                .points
                .iter()
                .map(|p| [p[0] / UM, p[1] / UM])
                .collect();
            pts.push(pts[0]);
            lines.push((1u8, pts));
        }
        for l in &st.links {
            let d = crate::model::links::link_vector(&g, &st.cells, &st.walls, l);
            let i = crate::model::links::cell_index(&st.cells, l.cell).expect("live cell");
            let a = st.cells[i].ring.points[l.point as usize];
            lines.push((
                2u8,
                vec![
                    [a[0] / UM, a[1] / UM],
                    [(a[0] + d[0]) / UM, (a[1] + d[1]) / UM],
                ],
            ));
        }
        Frame {
            time: model.time(),
            bio_time_h: model.growth_report().map(|r| r.bio_time_h),
            size: [g.lx / UM, g.ly / UM],
            nx: g.nx,
            ny: g.ny,
            u: st.u.iter().map(|x| x / UM).collect(),
            v: st.v.iter().map(|x| x / UM).collect(),
            c: st.c.clone(),
            region: model.region.clone(),
            lines,
        }
    }

    /// Reads a frame back from a run's ParaView files.
    pub fn from_vtk(vti: &Path, vtp: &Path, time: f64) -> std::io::Result<Frame> {
        let a = std::fs::read_to_string(vti)?;
        let p = std::fs::read_to_string(vtp)?;
        let bad = |m: &str| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("{}: {m}", vti.display()),
            )
        };
        let attr = |t: &str, key: &str| -> Option<Vec<f64>> {
            let s = t.split(&format!("{key}=\"")).nth(1)?.split('"').next()?;
            Some(
                s.split_whitespace()
                    .filter_map(|x| x.parse().ok())
                    .collect(),
            )
        };
        let ext = attr(&a, "WholeExtent").ok_or_else(|| bad("no extent"))?;
        let sp = attr(&a, "Spacing").ok_or_else(|| bad("no spacing"))?;
        let (nx, ny) = (ext[1] as usize + 1, ext[3] as usize + 1);
        let vel = data(&a, "velocity_um_s").ok_or_else(|| bad("no velocity"))?;
        let pts = array_after(&p, "<Points>").ok_or_else(|| bad("no points"))?;
        let conn = data(&p, "connectivity").ok_or_else(|| bad("no connectivity"))?;
        let offs = data(&p, "offsets").ok_or_else(|| bad("no offsets"))?;
        let kind = data(&p, "kind").ok_or_else(|| bad("no kind"))?;
        let mut lines = Vec::new();
        let mut start = 0usize;
        let npts = pts.len() / 3;
        if vel.len() != 3 * nx * ny || kind.len() != offs.len() {
            return Err(bad("array sizes do not match the extent"));
        }
        for (k, o) in offs.iter().enumerate() {
            let end = *o as usize;
            if end < start
                || end > conn.len()
                || conn[start..end]
                    .iter()
                    .any(|&i| i < 0.0 || i as usize >= npts)
            {
                return Err(bad("line connectivity out of range"));
            }
            let poly: Vec<[f64; 2]> = conn[start..end]
                .iter()
                .map(|&i| [pts[3 * i as usize], pts[3 * i as usize + 1]])
                .collect();
            lines.push((kind[k] as u8, poly));
            start = end;
        }
        Ok(Frame {
            time,
            bio_time_h: None,
            size: [nx as f64 * sp[0], ny as f64 * sp[1]],
            nx,
            ny,
            u: vel.iter().step_by(3).copied().collect(),
            v: vel.iter().skip(1).step_by(3).copied().collect(),
            c: data(&a, "substrate").unwrap_or_default(),
            region: data(&a, "channel_region")
                .unwrap_or_default()
                .iter()
                .map(|&r| r > 0.5)
                .collect(),
            lines,
        })
    }

    /// Draws the frame as a figure: the box in µm with ticked axes, the
    /// substrate (or, without substrate, the fluid speed) as a colour map
    /// with its colour bar and units, velocity arrows with a scale arrow,
    /// walls, cells and links with a legend, and the time in the corner.
    pub fn draw(&self) -> Image {
        figure::frame(self)
    }
}

/// The numbers of the first ASCII DataArray after `marker`.
fn array_after(text: &str, marker: &str) -> Option<Vec<f64>> {
    let body = &text[text.find(marker)?..];
    let open = body.find("format=\"ascii\">")? + "format=\"ascii\">".len();
    let close = body.find("</DataArray>")?;
    Some(
        body[open..close]
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect(),
    )
}

fn data(text: &str, name: &str) -> Option<Vec<f64>> {
    array_after(text, &format!("Name=\"{name}\""))
}

/// Writes an animated GIF of the images (10 frames per second).
pub fn save_gif(images: &[Image], path: &Path) -> std::io::Result<()> {
    let Some(first) = images.first() else {
        return Ok(());
    };
    let mut buf = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut buf, first.w as u16, first.h as u16, &[])
            .map_err(std::io::Error::other)?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(std::io::Error::other)?;
        for im in images {
            let mut f = gif::Frame::from_rgb_speed(im.w as u16, im.h as u16, &im.rgb, 10);
            f.delay = 10;
            enc.write_frame(&f).map_err(std::io::Error::other)?;
        }
    }
    crate::run::output::write_atomic(path, &buf).map_err(|e| e.source)
}

/// The diagnostics of a run as labelled panels against time (s): cells
/// (in the box, motile, wall-linked), links (cell–cell, cell–wall), the
/// volume flux (µm²/s), the substrate (mean and minimum over the channel),
/// and the cells' mean aspect ratio and area (µm²); a panel whose columns
/// are empty (no substrate, no cells) says so.
pub fn diagnostics_plot(csv: &str) -> Image {
    figure::diagnostics(csv)
}

/// A run's `growth.csv` as labelled panels against biological time (h):
/// cells (in the box, tied to a wall, divisions), biomass (grown, EPS,
/// detached), the volume flux, the colony's footprint, the substrate
/// consumed and the ring areas' lag behind the biomass.
pub fn growth_plot(csv: &str) -> Image {
    figure::growth(csv)
}

/// Reads an 8-bit RGB or RGBA PNG (as [`Image::save_png`] writes them).
pub fn load_png(path: &Path) -> std::io::Result<Image> {
    let file = std::fs::File::open(path)?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(std::io::Error::other)?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(std::io::Error::other)?;
    let (w, h) = (info.width as usize, info.height as usize);
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => {
            return Err(std::io::Error::other(format!(
                "{}: a {other:?} PNG, not RGB",
                path.display()
            )))
        }
    };
    let rgb = buf[..w * h * channels]
        .chunks(channels)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    Ok(Image { w, h, rgb })
}
