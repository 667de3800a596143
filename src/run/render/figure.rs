//! Figures drawn with `plotters` (bitmap backend) into an [`Image`]: a run's
//! frame ([`frame`]) and its diagnostics ([`diagnostics`]). Text is set in
//! DejaVu Sans, bundled (`assets/fonts/`, Bitstream Vera licence), so the
//! pictures are the same on every machine and need no system font.

use super::{ramp, Frame, Image};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// The bundled font (DejaVu Sans 2.37).
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// Family name the figures ask for.
const FAMILY: &str = "sans-serif";

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the bundled font is a valid TrueType file"));
    });
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The smallest 1, 2 or 5 × 10ᵏ at or above `x` (> 0).
pub fn nice_ceil(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// The smallest of 1, 1.2, 1.5, 2, 2.5, 3, 4, 5, 6, 8 × 10ᵏ at or above `x`
/// (> 0): the top of a colour bar, close above the largest value.
fn bar_ceil(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// Time (s) as it is printed on a figure: to 0.1 µs, trailing zeros off.
fn time_text(t: f64) -> String {
    crate::run::output::format_time(t, 1e-7)
}

const WALL: RGBColor = RGBColor(0, 0, 0);
const CELL: RGBColor = RGBColor(20, 60, 220);
const LINK: RGBColor = RGBColor(230, 30, 30);
const ARROW: RGBColor = RGBColor(20, 20, 20);
const HALO: RGBColor = RGBColor(235, 235, 235);

/// Pixels per µm of a frame: the box 800 px wide, at most 480 px high.
fn frame_scale(size: [f64; 2]) -> f64 {
    (800.0 / size[0]).min(480.0 / size[1])
}

/// A frame as a figure (see [`Frame::draw`]).
pub fn frame(f: &Frame) -> Image {
    register_font();
    let s = frame_scale(f.size);
    let (plot_w, plot_h) = (
        (f.size[0] * s).round() as u32,
        (f.size[1] * s).round() as u32,
    );
    let (left, right, top, bottom, bar) = (62u32, 16u32, 44u32, 50u32, 120u32);
    let (w, h) = (left + plot_w + right + bar, top + plot_h + bottom);
    let mut img = Image::new(w as usize, h as usize);
    let drawn = draw_frame(f, &mut img.rgb, (w, h), (left, right, top, bottom, bar));
    if let Err(e) = drawn {
        tracing::warn!("drawing the frame at t = {} s: {e}", f.time);
    }
    img
}

type Margins = (u32, u32, u32, u32, u32);

fn draw_frame(
    f: &Frame,
    buf: &mut [u8],
    (w, h): (u32, u32),
    (left, right, top, bottom, bar): Margins,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (main, side) = root.split_horizontally(w - bar);
    let mut chart = ChartBuilder::on(&main)
        .margin_top(top)
        .margin_right(right)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(0.0..f.size[0], 0.0..f.size[1])?;
    let n = f.nx * f.ny;
    let speed: Vec<f64> = f.u.iter().zip(&f.v).map(|(a, b)| a.hypot(*b)).collect();
    let umax = speed.iter().copied().fold(0.0, f64::max);
    // the colour map: substrate where there is one, else the speed
    let (field, cmax, label): (&[f64], f64, &str) = if f.c.len() == n {
        let m = f.c.iter().copied().fold(0.0, f64::max);
        (
            &f.c,
            if m > 1.0 { bar_ceil(m) } else { 1.0 },
            "substrate c (dimensionless)",
        )
    } else {
        (&speed, bar_ceil(umax.max(1e-9)), "speed |u| (µm/s)")
    };
    if field.len() == n && n > 0 {
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let (hx, hy) = (f.size[0] / f.nx as f64, f.size[1] / f.ny as f64);
        for py in yr.clone() {
            let y = f.size[1] * (yr.end - py) as f64 / (yr.end - yr.start) as f64;
            let j = ((y / hy).floor() as usize).min(f.ny - 1);
            for px in xr.clone() {
                let x = f.size[0] * (px - xr.start) as f64 / (xr.end - xr.start) as f64;
                let i = ((x / hx).floor() as usize).min(f.nx - 1);
                let k = j * f.nx + i;
                if f.region.get(k).copied().unwrap_or(true) {
                    main.draw_pixel((px, py), &rgb(ramp(field[k] / cmax)))?;
                }
            }
        }
    }
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (µm)")
        .y_desc("y (µm)")
        .x_label_formatter(&|v| number(*v))
        .y_label_formatter(&|v| number(*v))
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 16))
        .draw()?;
    // velocity arrows every 4 µm, the longest ≤ 3 µm, against a round speed
    let vref = nice_ceil(umax);
    let um_per_speed = 3.0 / vref;
    if umax > 0.0 {
        let (hx, hy) = (f.size[0] / f.nx as f64, f.size[1] / f.ny as f64);
        let step = 4.0;
        let mut y = step / 2.0;
        while y < f.size[1] {
            let mut x = step / 2.0;
            while x < f.size[0] {
                let i = ((x / hx).round() as usize) % f.nx;
                let j = ((y / hy).round() as usize) % f.ny;
                let k = j * f.nx + i;
                let (dx, dy) = (f.u[k] * um_per_speed, f.v[k] * um_per_speed);
                let inside = f.region.get(k).copied().unwrap_or(true);
                if inside && dx.hypot(dy) > 0.15 {
                    // a light halo keeps the arrow visible on dark and light colours
                    for (colour, width) in [(HALO, 3), (ARROW, 1)] {
                        for seg in arrow([x, y], [dx, dy]) {
                            chart.draw_series(std::iter::once(PathElement::new(
                                seg,
                                colour.stroke_width(width),
                            )))?;
                        }
                    }
                }
                x += step;
            }
            y += step;
        }
    }
    // walls, cells, links (not across the periodic seam), with a legend
    let half = [0.5 * f.size[0], 0.5 * f.size[1]];
    let mut seen = [false; 3];
    for (kind, pts) in &f.lines {
        let (col, width, name) = match kind {
            0 => (WALL, 3, "wall"),
            1 => (CELL, 2, "cell"),
            _ => (LINK, 1, "link"),
        };
        let mut piece: Vec<(f64, f64)> = Vec::new();
        let mut pieces = Vec::new();
        for p in pts {
            if let Some(q) = piece.last() {
                if (p[0] - q.0).abs() > half[0] || (p[1] - q.1).abs() > half[1] {
                    pieces.push(std::mem::take(&mut piece));
                }
            }
            piece.push((p[0], p[1]));
        }
        pieces.push(piece);
        for piece in pieces.into_iter().filter(|p| p.len() > 1) {
            let series = chart.draw_series(std::iter::once(PathElement::new(
                piece,
                col.stroke_width(width),
            )))?;
            let k = (*kind as usize).min(2);
            if !seen[k] {
                seen[k] = true;
                series.label(name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(width))
                });
            }
        }
    }
    if seen.iter().any(|&s| s) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()?;
    }
    // the time in the corner and the scale arrow above the plot
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    main.draw(&Text::new(
        match f.bio_time_h {
            Some(h) => format!(
                "{} h of biological time (t = {} s)",
                number((h * 100.0).round() / 100.0),
                time_text(f.time)
            ),
            None => format!("t = {} s", time_text(f.time)),
        },
        (xr.start, 10),
        (FAMILY, 20).into_font().color(&BLACK),
    ))?;
    if umax > 0.0 {
        let px_len = (3.0 * (xr.end - xr.start) as f64 / f.size[0]).round() as i32;
        let (x1, yy) = (xr.end - 150, 22);
        let x0 = x1 - px_len;
        main.draw(&PathElement::new(
            vec![(x0, yy), (x1, yy)],
            ARROW.stroke_width(2),
        ))?;
        main.draw(&PathElement::new(
            vec![(x1 - 6, yy - 4), (x1, yy), (x1 - 6, yy + 4)],
            ARROW.stroke_width(2),
        ))?;
        main.draw(&Text::new(
            format!("{} µm/s", number(vref)),
            (x1 + 8, yy - 9),
            (FAMILY, 16).into_font().color(&BLACK),
        ))?;
    }
    let _ = yr;
    // the colour bar, with its units
    let mut cb = ChartBuilder::on(&side)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_right(4)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..1.0, 0.0..cmax)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_formatter(&|v| number(*v))
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 15))
        .draw()?;
    let bands = 100;
    cb.draw_series((0..bands).map(|b| {
        let (lo, hi) = (
            cmax * b as f64 / bands as f64,
            cmax * (b + 1) as f64 / bands as f64,
        );
        Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            rgb(ramp((lo + hi) * 0.5 / cmax)).filled(),
        )
    }))?;
    let _ = (right, h);
    root.present()?;
    Ok(())
}

/// An arrow from `a` along `d` (µm): the shaft and the two barbs.
fn arrow(a: [f64; 2], d: [f64; 2]) -> Vec<Vec<(f64, f64)>> {
    let b = [a[0] + d[0], a[1] + d[1]];
    let len = d[0].hypot(d[1]);
    let (ux, uy) = (d[0] / len, d[1] / len);
    let head = (0.35 * len).min(0.6);
    let barb = |s: f64| {
        (
            b[0] - head * ux - s * 0.5 * head * uy,
            b[1] - head * uy + s * 0.5 * head * ux,
        )
    };
    vec![
        vec![(a[0], a[1]), (b[0], b[1])],
        vec![barb(1.0), (b[0], b[1]), barb(-1.0)],
    ]
}

/// A tick or scale number without trailing zeros: 1000, 2.5, 0.05; in
/// exponent form beyond 10⁶ or below 10⁻⁴.
fn number(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e6 || x.abs() < 1e-4) {
        return format!("{x:.2e}");
    }
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// One curve of a panel: its label, colour and the value of a
/// `diagnostics.csv` row it plots.
type Curve = (&'static str, RGBColor, fn(&[f64]) -> f64);

/// One panel of the diagnostics: its title, y label and curves, and what it
/// says when they have no value.
struct Panel {
    title: &'static str,
    y: &'static str,
    curves: Vec<Curve>,
    empty: &'static str,
}

/// The diagnostics figure (see [`super::diagnostics_plot`]).
pub fn diagnostics(csv: &str) -> Image {
    register_font();
    let rows = crate::run::output::diagnostics_rows(csv);
    let (w, h) = (1100u32, 1000u32);
    let mut img = Image::new(w as usize, h as usize);
    if let Err(e) = draw_diagnostics(&rows, &mut img.rgb, (w, h)) {
        tracing::warn!("drawing the diagnostics: {e}");
    }
    img
}

fn col(r: &[f64], k: usize) -> f64 {
    r.get(k).copied().unwrap_or(f64::NAN)
}

fn draw_diagnostics(
    rows: &[Vec<f64>],
    buf: &mut [u8],
    size: (u32, u32),
) -> Result<(), Box<dyn std::error::Error>> {
    let panels = [
        Panel {
            title: "(a) cells",
            y: "cells",
            curves: vec![
                ("in the box", CELL, |r| col(r, 2)),
                ("motile", RGBColor(0, 150, 160), |r| col(r, 3)),
                ("linked to a wall", LINK, |r| col(r, 4)),
            ],
            empty: "",
        },
        Panel {
            title: "(b) links",
            y: "links",
            curves: vec![
                ("cell–cell", RGBColor(120, 40, 170), |r| col(r, 5)),
                ("cell–wall", RGBColor(230, 120, 0), |r| col(r, 6)),
                ("broken so far", RGBColor(90, 90, 90), |r| col(r, 8)),
            ],
            empty: "",
        },
        Panel {
            title: "(c) volume flux through the channel",
            y: "flux (µm²/s)",
            curves: vec![("flux", BLACK, |r| col(r, 12))],
            empty: "",
        },
        Panel {
            title: "(d) substrate over the channel",
            y: "substrate c (dimensionless)",
            curves: vec![
                ("mean", RGBColor(30, 140, 60), |r| col(r, 13)),
                ("minimum", RGBColor(140, 200, 60), |r| col(r, 14)),
            ],
            empty: "no substrate in this run",
        },
        Panel {
            title: "(e) cell shape",
            y: "mean aspect ratio",
            curves: vec![("aspect ratio", CELL, |r| col(r, 15))],
            empty: "no cells in this run",
        },
        Panel {
            title: "(f) cell area",
            y: "mean enclosed area (µm²)",
            curves: vec![("area", CELL, |r| col(r, 16))],
            empty: "no cells in this run",
        },
    ];
    draw_panels(rows, &panels, (1, "time t (s)"), buf, size)
}

/// The growth figure (see [`super::growth_plot`]): a `growth.csv` against
/// biological time.
pub fn growth(csv: &str) -> Image {
    register_font();
    let rows = crate::run::output::growth_rows(csv);
    let (w, h) = (1100u32, 1000u32);
    let mut img = Image::new(w as usize, h as usize);
    let panels = [
        Panel {
            title: "(a) cells",
            y: "cells",
            curves: vec![
                ("in the box", CELL, |r| col(r, 3)),
                ("tied to a wall", LINK, |r| col(r, 4)),
                ("divisions so far", RGBColor(120, 40, 170), |r| col(r, 12)),
            ],
            empty: "",
        },
        Panel {
            title: "(b) biomass",
            y: "area (µm²)",
            curves: vec![
                ("biomass", RGBColor(30, 140, 60), |r| col(r, 5)),
                ("EPS", RGBColor(230, 120, 0), |r| col(r, 6)),
                ("detached or left", RGBColor(90, 90, 90), |r| col(r, 11)),
            ],
            empty: "",
        },
        Panel {
            title: "(c) volume flux through the channel",
            y: "flux (µm²/s)",
            curves: vec![("flux", BLACK, |r| col(r, 14))],
            empty: "",
        },
        Panel {
            title: "(d) footprint of the colony",
            y: "area within 1 µm of a cell (µm²)",
            curves: vec![("footprint", CELL, |r| col(r, 13))],
            empty: "",
        },
        Panel {
            title: "(e) flow through the colony",
            y: "mean speed within 1 µm of a cell (µm/s)",
            curves: vec![("speed", RGBColor(30, 140, 160), |r| col(r, 15))],
            empty: "",
        },
        Panel {
            title: "(f) ring areas behind the biomass",
            y: "largest |A − B|/B",
            curves: vec![("area lag", CELL, |r| col(r, 8))],
            empty: "",
        },
    ];
    if let Err(e) = draw_panels(
        &rows,
        &panels,
        (2, "biological time (h)"),
        &mut img.rgb,
        (w, h),
    ) {
        tracing::warn!("drawing the growth figure: {e}");
    }
    img
}

/// Six panels of curves against the column `x.0` of the rows, labelled
/// `x.1`.
fn draw_panels(
    rows: &[Vec<f64>],
    panels: &[Panel],
    x: (usize, &str),
    buf: &mut [u8],
    (w, h): (u32, u32),
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (xc, x_desc) = x;
    let areas = root.split_evenly((3, 2));
    let t_end = rows.last().map_or(0.0, |r| r[xc]).max(1e-12);
    for (area, p) in areas.iter().zip(panels) {
        let values: Vec<f64> = rows
            .iter()
            .flat_map(|r| p.curves.iter().map(move |c| (c.2)(r)))
            .filter(|v| v.is_finite())
            .collect();
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(14)
            .caption(p.title, (FAMILY, 19))
            .x_label_area_size(44)
            .y_label_area_size(78);
        if values.is_empty() {
            let mut chart = builder.build_cartesian_2d(0.0..t_end, 0.0..1.0)?;
            chart
                .configure_mesh()
                .disable_y_axis()
                .x_desc(x_desc)
                .label_style((FAMILY, 14))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE)
                .draw()?;
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            area.draw(&Text::new(
                if p.empty.is_empty() {
                    "no rows"
                } else {
                    p.empty
                },
                ((xr.start + xr.end) / 2 - 80, (yr.start + yr.end) / 2),
                (FAMILY, 16).into_font().color(&RGBColor(90, 90, 90)),
            ))?;
            continue;
        }
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo >= 0.0
            && (p.y.starts_with("cells") || p.y.starts_with("links") || lo < 0.2 * hi)
        {
            (0.0, if hi > 0.0 { hi * 1.08 } else { 1.0 })
        } else if (hi - lo).abs() < 1e-12 * hi.abs().max(1e-300) {
            (
                lo - 0.05 * lo.abs().max(1e-12),
                hi + 0.05 * hi.abs().max(1e-12),
            )
        } else {
            let pad = 0.08 * (hi - lo);
            (lo - pad, hi + pad)
        };
        let mut chart = builder.build_cartesian_2d(0.0..t_end, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(p.y)
            .x_label_formatter(&|v| number(*v))
            .y_label_formatter(&|v| number(*v))
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (label, colour, f) in &p.curves {
            let colour = *colour;
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (r[xc], f(r)))
                .filter(|(_, v)| v.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FAMILY, 14))
            .draw()?;
    }
    root.present()?;
    Ok(())
}
