//! Log-log line plots for the accuracy report, drawn with `plotters` and written as PNG.
//!
//! Every plot of the report goes through [`write_log_log_labelled`]: a title, labelled axes
//! with a tick and a value (`10⁻³`) at each decade and a lighter line at 2…9 × each decade, one
//! polyline with square markers per series in [`PALETTE`] order, and a legend box naming the
//! series, placed in the corner of the plot that hides fewest points. [`write_log_log`] draws
//! the same with generic axis titles for the callers that do not describe their plots yet.
//!
//! The rules the report's captions rely on: the axes span whole decades, [`decades`], which are
//! also returned so that a caption can quote them; a point with a coordinate that is not finite
//! or not positive is left out (a diverged run must be clamped by its caller, as the ripple
//! study draws its at 1e3) and the line joins the points either side of it; series `i` is drawn
//! in `PALETTE[i % 6]`, the colour [`legend`] names.
//!
//! Text is drawn with DejaVu Sans, embedded from `studies/fonts/` (its licence lies beside it)
//! and registered with plotters' `ab_glyph` text, so no system font is looked up. Nothing in the
//! file depends on the time: the same series give the same bytes, run to run.

use std::io;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, ValueFormatter};
use plotters::prelude::*;

/// One line of a plot: `(x, y)` points, both > 0.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// What a plot shows, in words: the title over it and the titles of its axes (with units).
/// An empty title draws none.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PlotLabels<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
}

impl PlotLabels<'static> {
    /// The labels of a plot whose caller has not described it: no title, "x" against "error".
    pub const GENERIC: PlotLabels<'static> = PlotLabels { title: "", x: "x", y: "error" };
}

/// The colours of series 0, 1, … (and the names the report uses for them).
pub const PALETTE: [([u8; 3], &str); 9] = [
    ([215, 48, 39], "red"),
    ([69, 117, 180], "blue"),
    ([26, 152, 80], "green"),
    ([230, 145, 20], "orange"),
    ([118, 42, 131], "purple"),
    ([60, 60, 60], "black"),
    ([0, 170, 190], "teal"),
    ([140, 86, 40], "brown"),
    ([230, 100, 180], "pink"),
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

const WIDTH: u32 = 800;
const HEIGHT: u32 = 500;
/// The family the embedded font is registered under: plotters' default, so that any text
/// plotters draws on its own (legend, labels) finds it too.
const FONT_FAMILY: &str = "sans-serif";
const FONT: &[u8] = include_bytes!("../../fonts/DejaVuSans.ttf");
const GRID: RGBColor = RGBColor(210, 210, 210);
const MINOR_GRID: RGBColor = RGBColor(238, 238, 238);
/// Half the side of a point's square marker, in pixels.
const MARKER: i32 = 3;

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

/// `10^k` as a tick label, with a superscript exponent: `10⁻³`, `10⁰`, `10²`.
fn power_of_ten(k: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let exponent: String = k
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => DIGITS[d.to_digit(10).map_or(0, |d| d as usize)],
        })
        .collect();
    format!("10{exponent}")
}

/// Registers the embedded font once per process.
fn register_font() -> io::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(io::Error::other("the embedded font studies/fonts/DejaVuSans.ttf is not a font plotters can read"))
    }
}

/// A log axis over the decades `[10^lo, 10^hi]`: a bold line and a label at each decade, a
/// light line at 2…9 times each. Values are in the plot's units; the axis takes their log10.
struct DecadeAxis {
    lo: i32,
    hi: i32,
}

impl Ranged for DecadeAxis {
    type ValueType = f64;
    type FormatOption = NoDefaultFormatting;

    fn map(&self, v: &f64, (start, end): (i32, i32)) -> i32 {
        let t = (v.log10() - f64::from(self.lo)) / f64::from(self.hi - self.lo);
        start + (t * f64::from(end - start)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            (self.lo..self.hi).flat_map(|k| (2..10).map(move |m| f64::from(m) * 10f64.powi(k))).collect()
        } else {
            (self.lo..=self.hi).map(|k| 10f64.powi(k)).collect()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        10f64.powi(self.lo)..10f64.powi(self.hi)
    }
}

impl ValueFormatter<f64> for DecadeAxis {
    fn format(v: &f64) -> String {
        power_of_ten(v.log10().round() as i32)
    }
}

/// The points of `series` that a log-log plot can draw: both coordinates finite and positive.
fn drawable(series: &Series) -> Vec<(f64, f64)> {
    series.points.iter().copied().filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite()).collect()
}

/// The corner whose quarter of the plot (in decades) holds fewest points, first of upper
/// right, upper left, lower left, lower right on a tie: where the legend hides least.
fn legend_corner(series: &[Series], xd: (i32, i32), yd: (i32, i32)) -> SeriesLabelPosition {
    let unit = |v: f64, (lo, hi): (i32, i32)| (v.log10() - f64::from(lo)) / f64::from(hi - lo);
    let points: Vec<(f64, f64)> = series.iter().flat_map(drawable).map(|(x, y)| (unit(x, xd), unit(y, yd))).collect();
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerLeft, false, false),
        (SeriesLabelPosition::LowerRight, true, false),
    ];
    let hidden = |right: bool, upper: bool| {
        let inside = |&&(x, y): &&(f64, f64)| {
            let x_in = if right { x >= 0.55 } else { x <= 0.45 };
            let y_in = if upper { y >= 0.6 } else { y <= 0.4 };
            x_in && y_in
        };
        points.iter().filter(inside).count()
    };
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (corner, right, upper) in corners {
        let n = hidden(right, upper);
        if n < best.1 {
            best = (corner, n);
        }
    }
    best.0
}

/// Draws `series` on log-log axes with generic axis titles ([`PlotLabels::GENERIC`]) and
/// writes the PNG; returns the decades of x and y.
pub fn write_log_log(path: &Path, series: &[Series]) -> io::Result<((i32, i32), (i32, i32))> {
    write_log_log_labelled(path, series, &PlotLabels::GENERIC)
}

/// Draws `series` on log-log axes titled by `labels` and writes the PNG; returns the decades
/// of x and y.
pub fn write_log_log_labelled(
    path: &Path,
    series: &[Series],
    labels: &PlotLabels<'_>,
) -> io::Result<((i32, i32), (i32, i32))> {
    register_font()?;
    let (xd, yd) = (decades(series, 0), decades(series, 1));
    let mut rgb = vec![0u8; WIDTH as usize * HEIGHT as usize * 3];
    draw(&mut rgb, series, labels, xd, yd).map_err(|e| io::Error::other(format!("drawing {}: {e}", path.display())))?;
    // Encoded here, with the `png` crate the project uses everywhere, rather than plotters'
    // image-crate encoder.
    let file = io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, WIDTH, HEIGHT);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header().map_err(io::Error::other)?.write_image_data(&rgb).map_err(io::Error::other)?;
    Ok((xd, yd))
}

/// Draws `bars` (a name and a value each, in order from the top) as horizontal bars on a
/// linear axis from 0, titled by `labels` (`y` is unused: the names label the rows), and writes
/// the PNG: the render report's GPU time per pass. The height grows with the number of bars.
pub fn write_bars(path: &Path, bars: &[(String, f64)], labels: &PlotLabels<'_>) -> io::Result<()> {
    register_font()?;
    let height = (90 + 22 * bars.len() as u32).max(160);
    let mut rgb = vec![0u8; WIDTH as usize * height as usize * 3];
    draw_bars(&mut rgb, height, bars, labels)
        .map_err(|e| io::Error::other(format!("drawing {}: {e}", path.display())))?;
    let file = io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, WIDTH, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header().map_err(io::Error::other)?.write_image_data(&rgb).map_err(io::Error::other)
}

fn draw_bars(
    rgb: &mut [u8],
    height: u32,
    bars: &[(String, f64)],
    labels: &PlotLabels<'_>,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(rgb, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let largest = bars.iter().map(|(_, v)| *v).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let top = if largest > 0.0 { largest * 1.1 } else { 1.0 };
    let n = bars.len().max(1);
    let name_width = bars.iter().map(|(n, _)| n.len()).max().unwrap_or(4) as u32 * 7 + 16;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(12).x_label_area_size(44).y_label_area_size(name_width.min(WIDTH / 2));
    if !labels.title.is_empty() {
        builder.caption(labels.title, (FONT_FAMILY, 18));
    }
    let mut chart = builder.build_cartesian_2d(0.0..top, 0.0..n as f64)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .bold_line_style(GRID)
        .light_line_style(MINOR_GRID)
        .axis_style(BLACK)
        .label_style((FONT_FAMILY, 13))
        .x_desc(labels.x)
        .axis_desc_style((FONT_FAMILY, 15))
        .y_labels(0)
        .draw()?;
    // The names beside their rows (plotters' own labels sit on grid lines, not between them).
    for (i, (name, _)) in bars.iter().enumerate() {
        let y = n as f64 - 0.5 - i as f64;
        let at = chart.backend_coord(&(0.0, y));
        root.draw(&Text::new(
            name.clone(),
            (at.0 - 8 - 7 * name.len() as i32, at.1 - 7),
            (FONT_FAMILY, 13).into_font().color(&BLACK),
        ))?;
    }
    let [r, g, b] = PALETTE[1].0;
    chart.draw_series(bars.iter().enumerate().map(|(i, (_, v))| {
        let y = n as f64 - 1.0 - i as f64;
        let v = if v.is_finite() { v.max(0.0) } else { 0.0 };
        Rectangle::new([(0.0, y + 0.15), (v, y + 0.85)], RGBColor(r, g, b).filled())
    }))?;
    root.present()?;
    Ok(())
}

fn draw(
    rgb: &mut [u8],
    series: &[Series],
    labels: &PlotLabels<'_>,
    xd: (i32, i32),
    yd: (i32, i32),
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(rgb, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(12).x_label_area_size(48).y_label_area_size(64);
    if !labels.title.is_empty() {
        builder.caption(labels.title, (FONT_FAMILY, 18));
    }
    let mut chart = builder.build_cartesian_2d(DecadeAxis { lo: xd.0, hi: xd.1 }, DecadeAxis { lo: yd.0, hi: yd.1 })?;
    chart
        .configure_mesh()
        .bold_line_style(GRID)
        .light_line_style(MINOR_GRID)
        .axis_style(BLACK)
        .label_style((FONT_FAMILY, 14))
        .x_desc(labels.x)
        .y_desc(labels.y)
        .axis_desc_style((FONT_FAMILY, 15))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        let [r, g, b] = PALETTE[i % PALETTE.len()].0;
        let colour = RGBColor(r, g, b);
        let points = drawable(s);
        chart
            .draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))?
            .label(s.name.as_str())
            .legend(move |(x, y)| {
                EmptyElement::at((x + 10, y))
                    + PathElement::new(vec![(-10, 0), (10, 0)], colour.stroke_width(2))
                    + Rectangle::new([(-MARKER, -MARKER), (MARKER, MARKER)], colour.filled())
            });
        chart.draw_series(PointSeries::of_element(points, MARKER, colour.filled(), &|c, s, style| {
            EmptyElement::at(c) + Rectangle::new([(-s, -s), (s, s)], style)
        }))?;
    }
    if !series.is_empty() {
        chart
            .configure_series_labels()
            .position(legend_corner(series, xd, yd))
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .margin(12)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_rgba(path: &Path) -> (u32, u32, Vec<[u8; 4]>) {
        let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("unexpected PNG colour type {other:?}"),
        };
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        let pixels = buf[..info.buffer_size()]
            .chunks_exact(channels)
            .map(|c| [c[0], c[1], c[2], if channels == 4 { c[3] } else { 255 }])
            .collect();
        (info.width, info.height, pixels)
    }

    #[test]
    fn a_plot_is_a_png_of_the_fixed_size_and_decades_cover_the_points() {
        let series = vec![Series { name: "a".into(), points: vec![(0.02, 3e-5), (0.4, 0.2)] }];
        assert_eq!(decades(&series, 0), (-2, 0));
        assert_eq!(decades(&series, 1), (-5, 0));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plot.png");
        assert_eq!(write_log_log(&path, &series).unwrap(), ((-2, 0), (-5, 0)));
        let (width, height, _) = read_rgba(&path);
        assert_eq!((width, height), (WIDTH, HEIGHT));
    }

    #[test]
    fn decades_ignore_values_a_log_axis_cannot_hold_and_span_at_least_one() {
        let series = vec![Series {
            name: "a".into(),
            points: vec![(0.0, 1.0), (-1.0, f64::NAN), (f64::INFINITY, 5.0), (3.0, 3.0)],
        }];
        assert_eq!(decades(&series, 0), (0, 1));
        assert_eq!(decades(&series, 1), (0, 1));
        assert_eq!(decades(&[], 0), (0, 1));
    }

    #[test]
    fn tick_labels_are_powers_of_ten_with_superscript_exponents() {
        assert_eq!(power_of_ten(-12), "10⁻¹²");
        assert_eq!(power_of_ten(0), "10⁰");
        assert_eq!(power_of_ten(3), "10³");
    }

    #[test]
    fn the_legend_goes_to_the_emptiest_corner() {
        let falling = vec![Series { name: "a".into(), points: vec![(1e-3, 1.0), (1e-2, 1e-2), (1e-1, 1e-4)] }];
        assert_eq!(legend_corner(&falling, (-3, -1), (-4, 0)), SeriesLabelPosition::UpperRight);
        let rising = vec![Series { name: "a".into(), points: vec![(1e-3, 1e-4), (1e-2, 1e-2), (1e-1, 1.0)] }];
        assert_eq!(legend_corner(&rising, (-3, -1), (-4, 0)), SeriesLabelPosition::UpperLeft);
    }

    #[test]
    fn a_labelled_plot_draws_every_series_in_its_colour_and_the_same_bytes_twice() {
        let series = vec![
            Series { name: "first".into(), points: vec![(1.0, 0.5), (10.0, 0.05), (100.0, 0.005)] },
            Series { name: "second".into(), points: vec![(1.0, 0.1), (10.0, f64::INFINITY), (100.0, 1e-4)] },
        ];
        let labels = PlotLabels { title: "error against cost", x: "cost", y: "|error|" };
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
        assert_eq!(write_log_log_labelled(&a, &series, &labels).unwrap(), ((0, 2), (-4, 0)));
        write_log_log_labelled(&b, &series, &labels).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "two draws differ");
        let (width, height, pixels) = read_rgba(&a);
        assert_eq!((width, height), (WIDTH, HEIGHT));
        let white = pixels.iter().filter(|p| **p == [255, 255, 255, 255]).count();
        assert!(white < pixels.len() * 98 / 100, "the plot is (almost) blank: {white} of {} white", pixels.len());
        for (colour, name) in &PALETTE[..series.len()] {
            let n = pixels.iter().filter(|p| p[..3] == colour[..]).count();
            assert!(n > 100, "{n} pixels of the {name} series' colour");
        }
        // Antialiased black text makes greys, so only the chromatic colours must be absent.
        for (colour, name) in PALETTE[series.len()..].iter().filter(|(c, _)| c[0] != c[1]) {
            assert!(!pixels.iter().any(|p| p[..3] == colour[..]), "a {name} pixel with only two series");
        }
    }
}
