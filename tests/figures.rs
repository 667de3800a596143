//! The pictures a run draws (issue 17): the colour map shows the field it
//! names at the right place, the colour bar spans the map's colours, and
//! frames are named so that they sort in time order.
use biofilm_ib::run::render::{ramp, Frame};

/// A synthetic 80 × 40 µm frame on a 128×64 grid whose substrate rises
/// linearly with y from 0 to 1, with no flow.
fn linear_frame() -> Frame {
    let (nx, ny) = (128, 64);
    let mut c = Vec::new();
    for j in 0..ny {
        for _ in 0..nx {
            c.push((j as f64 + 0.5) / ny as f64);
        }
    }
    Frame {
        time: 0.125,
        bio_time_h: None,
        size: [80.0, 40.0],
        nx,
        ny,
        u: vec![0.0; nx * ny],
        v: vec![0.0; nx * ny],
        c,
        region: vec![true; nx * ny],
        lines: Vec::new(),
    }
}

fn pixel(img: &biofilm_ib::run::render::Image, x: usize, y: usize) -> [u8; 3] {
    let k = 3 * (y * img.w + x);
    [img.rgb[k], img.rgb[k + 1], img.rgb[k + 2]]
}

fn close(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
    a.iter()
        .zip(&b)
        .all(|(x, y)| (*x as i32 - *y as i32).abs() <= tol)
}

#[test]
fn the_colour_map_shows_the_field_where_it_is() {
    let img = linear_frame().draw();
    // the plot: 800 × 400 px from (62, 44), 10 px per µm, y upwards
    let (left, top, s) = (62.0, 44.0, 10.0);
    for (x_um, y_um) in [(40.0, 20.0), (10.0, 5.0), (70.0, 35.0), (25.0, 30.0)] {
        let px = (left + x_um * s) as usize;
        let py = (top + (40.0 - y_um) * s) as usize;
        let want = ramp(y_um / 40.0);
        let got = pixel(&img, px, py);
        assert!(
            close(got, want, 12),
            "at ({x_um}, {y_um}) µm: pixel {got:?}, the map's colour of c = {} is {want:?}",
            y_um / 40.0
        );
    }
}

#[test]
fn the_colour_bar_spans_the_map() {
    let img = linear_frame().draw();
    // the bar: the last 120 px, between the plot's top and bottom
    let column: Vec<[u8; 3]> = (0..img.h).map(|y| pixel(&img, img.w - 30, y)).collect();
    let has = |c: [u8; 3]| column.iter().any(|&p| close(p, c, 10));
    assert!(has(ramp(0.0)), "the bottom colour of the map");
    assert!(has(ramp(0.5)), "the middle colour of the map");
    assert!(has(ramp(1.0)), "the top colour of the map");
}

#[test]
fn frames_are_named_in_time_order() {
    let dt = 1.25e-6;
    let steps = [0u64, 8, 80, 800, 8_000, 80_000, 992_000, 1_992_000];
    let names: Vec<String> = steps
        .iter()
        .map(|&s| biofilm_ib::run::output::frame_file_name(s, dt))
        .collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted);
    assert_eq!(names[6], "frame_0001.24000000s.png");
}
