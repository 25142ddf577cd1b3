//! Log-log line plots for the accuracy report, drawn into an RGBA buffer and written as PNG.
//!
//! Deliberately small: a frame, a grey line at every decade of each axis, one polyline with
//! square markers per series, and a legend of colour swatches (the report's text names the
//! series in the same order and gives the decades, since there is no font here).

use std::path::Path;

/// One line of a plot: `(x, y)` points, both > 0.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// The colours of series 0, 1, … (and the names the report uses for them).
pub const PALETTE: [([u8; 3], &str); 6] = [
    ([215, 48, 39], "red"),
    ([69, 117, 180], "blue"),
    ([26, 152, 80], "green"),
    ([230, 145, 20], "orange"),
    ([118, 42, 131], "purple"),
    ([60, 60, 60], "black"),
];

/// The legend a caption gives for `series`: `red = first, blue = second, …`.
pub fn legend(series: &[Series]) -> String {
    series
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{} = {}", PALETTE[i % PALETTE.len()].1, s.name))
        .collect::<Vec<_>>()
        .join(", ")
}

const WIDTH: usize = 640;
const HEIGHT: usize = 420;
const MARGIN: usize = 40;

/// The decades `[10^lo, 10^hi]` that cover every point of every series.
pub fn decades(series: &[Series], axis: usize) -> (i32, i32) {
    let values = series.iter().flat_map(|s| s.points.iter()).map(|p| if axis == 0 { p.0 } else { p.1 });
    let values: Vec<f64> = values.filter(|v| v.is_finite() && *v > 0.0).collect();
    if values.is_empty() {
        return (0, 1);
    }
    let lo = values.iter().fold(f64::MAX, |m, v| m.min(*v)).log10().floor() as i32;
    let hi = values.iter().fold(f64::MIN, |m, v| m.max(*v)).log10().ceil() as i32;
    (lo, hi.max(lo + 1))
}

struct Canvas {
    pixels: Vec<u8>,
}

impl Canvas {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if (0..WIDTH as i64).contains(&x) && (0..HEIGHT as i64).contains(&y) {
            let i = (y as usize * WIDTH + x as usize) * 4;
            self.pixels[i..i + 4].copy_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }

    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3]) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                self.put(x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }

    fn square(&mut self, (x, y): (f64, f64), half: i64, c: [u8; 3]) {
        for dy in -half..=half {
            for dx in -half..=half {
                self.put(x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }
}

/// Draws `series` on log-log axes and writes the PNG; returns the decades of x and y.
pub fn write_log_log(path: &Path, series: &[Series]) -> std::io::Result<((i32, i32), (i32, i32))> {
    let (xd, yd) = (decades(series, 0), decades(series, 1));
    let mut canvas = Canvas { pixels: [255u8; 4].repeat(WIDTH * HEIGHT) };
    let (x0, x1) = (MARGIN as f64, (WIDTH - MARGIN) as f64);
    let (y0, y1) = ((HEIGHT - MARGIN) as f64, MARGIN as f64);
    let map = |(x, y): (f64, f64)| {
        let tx = (x.log10() - f64::from(xd.0)) / f64::from(xd.1 - xd.0);
        let ty = (y.log10() - f64::from(yd.0)) / f64::from(yd.1 - yd.0);
        (x0 + tx * (x1 - x0), y0 + ty * (y1 - y0))
    };
    let grid = [210, 210, 210];
    for d in xd.0..=xd.1 {
        let x = x0 + f64::from(d - xd.0) / f64::from(xd.1 - xd.0) * (x1 - x0);
        canvas.line((x, y0), (x, y1), grid);
    }
    for d in yd.0..=yd.1 {
        let y = y0 + f64::from(d - yd.0) / f64::from(yd.1 - yd.0) * (y1 - y0);
        canvas.line((x0, y), (x1, y), grid);
    }
    let frame = [0, 0, 0];
    canvas.line((x0, y0), (x1, y0), frame);
    canvas.line((x0, y0), (x0, y1), frame);
    for (i, s) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()].0;
        let points: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
            .map(map)
            .collect();
        for pair in points.windows(2) {
            canvas.line(pair[0], pair[1], colour);
        }
        for &p in &points {
            canvas.square(p, 3, colour);
        }
        // Legend: a swatch per series along the top margin, in series order.
        canvas.square((x0 + 12.0 + 24.0 * i as f64, 16.0), 6, colour);
    }
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, WIDTH as u32, HEIGHT as u32);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
    writer.write_image_data(&canvas.pixels).map_err(std::io::Error::other)?;
    writer.finish().map_err(std::io::Error::other)?;
    Ok((xd, yd))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plot_is_a_png_of_the_fixed_size_and_decades_cover_the_points() {
        let series = vec![Series { name: "a".into(), points: vec![(0.02, 3e-5), (0.4, 0.2)] }];
        assert_eq!(decades(&series, 0), (-2, 0));
        assert_eq!(decades(&series, 1), (-5, 0));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plot.png");
        write_log_log(&path, &series).unwrap();
        let decoder = png::Decoder::new(std::fs::File::open(&path).unwrap());
        let reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), (WIDTH as u32, HEIGHT as u32));
    }
}
