//! The half-size reflection buffer against a full-size one, on the CPU (f64): sharp reflector
//! shapes drawn analytically into a full-size buffer (each texel the area its rectangles cover:
//! the mirrored, stretched shop window with a dark pole across it, a thin lamp post, a lamp's
//! bulb, a far lamp's small bulb), then either
//!
//! - **full size**: streaked at full size with `2σ` and `2·spacing` (the half-size kernel on
//!   the screen), read at every pixel; or
//! - **half size**: brought to half size, streaked with the effect's `σ`, `taps`, `spacing`,
//!   and read back at every full-size pixel with the bilinear filter the street samples it with
//!   (`texture(reflection_buffer, screen_uv)`, clamped at the edges).
//!
//! Two ways to the half size: *box*, the 2×2 mean of the full-size buffer (the area each
//! half-size texel covers: an antialiased half-size render), and *point*, the shapes sampled at
//! the half-size texels' centres (what the reflection pass's rasteriser does without
//! multisampling). The street's warp by the ripples, the 10-10-10-2 rounding and the tone map
//! are left out.

use super::streak::{Kernel, Streak};

/// An axis-aligned rectangle of radiance, full-size pixels (y down, pixel `(x, y)` covers
/// `[x, x + 1) × [y, y + 1)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub value: f64,
}

impl Rect {
    /// The area of `[x0, x1) × [y0, y1)` it covers, times its value.
    fn over(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
        let cx = (x1.min(self.x[1]) - x0.max(self.x[0])).max(0.0);
        let cy = (y1.min(self.y[1]) - y0.max(self.y[0])).max(0.0);
        self.value * cx * cy
    }

    fn contains(&self, x: f64, y: f64) -> bool {
        (self.x[0]..self.x[1]).contains(&x) && (self.y[0]..self.y[1]).contains(&y)
    }
}

/// A reflector: a sum of signed rectangles (a blocker in front of a light subtracts its part).
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    pub name: &'static str,
    pub rects: Vec<Rect>,
}

/// The full-size buffer of the study.
pub const WIDTH: usize = 1280;
pub const HEIGHT: usize = 720;

/// The reflectors of the study, in a 1280×720 buffer, at sub-pixel positions: the shop
/// window's reflection (stretched tall) with a 2-pixel pole across it, a lamp post 1.2 pixels
/// wide, a lamp's bulb of 6×5 pixels and a far lamp's bulb of 2.5×2 pixels (4× the window's
/// radiance).
pub fn shapes() -> Vec<Shape> {
    let window = Rect { x: [420.3, 700.6], y: [402.4, 530.9], value: 1.0 };
    let pole = Rect { x: [560.2, 562.2], y: [360.0, 720.0], value: 1.0 };
    let cut = Rect { x: [pole.x[0], pole.x[1]], y: [window.y[0], window.y[1]], value: -1.0 };
    vec![
        Shape { name: "shop window", rects: vec![window] },
        Shape { name: "shop window behind a 2 px pole", rects: vec![window, cut] },
        Shape {
            name: "lamp post, 1.2 px wide",
            rects: vec![Rect { x: [880.4, 881.6], y: [380.5, 700.0], value: 0.15 }],
        },
        Shape { name: "bulb, 6×5 px", rects: vec![Rect { x: [300.3, 306.3], y: [396.6, 401.6], value: 4.0 }] },
        Shape { name: "far bulb, 2.5×2 px", rects: vec![Rect { x: [1000.7, 1003.2], y: [420.2, 422.2], value: 4.0 }] },
    ]
}

/// All the study's reflectors in one buffer.
pub fn scene() -> Shape {
    let mut rects = Vec::new();
    for s in shapes().into_iter().skip(1) {
        rects.extend(s.rects);
    }
    Shape { name: "all of them", rects }
}

/// A buffer of `width × height` texels, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Buffer {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<f64>,
}

impl Buffer {
    fn zero(width: usize, height: usize) -> Self {
        Self { width, height, texels: vec![0.0; width * height] }
    }

    pub fn at(&self, x: usize, y: usize) -> f64 {
        self.texels[y * self.width + x]
    }

    pub fn peak(&self) -> f64 {
        self.texels.iter().fold(0.0, |m, v| m.max(v.abs()))
    }
}

/// The shape covered by area in a buffer of texels `scale` full-size pixels wide.
pub fn coverage(shape: &Shape, scale: f64) -> Buffer {
    let (w, h) = ((WIDTH as f64 / scale) as usize, (HEIGHT as f64 / scale) as usize);
    let mut b = Buffer::zero(w, h);
    for r in &shape.rects {
        let (x0, x1) = ((r.x[0] / scale).floor() as usize, ((r.x[1] / scale).ceil() as usize).min(w));
        let (y0, y1) = ((r.y[0] / scale).floor() as usize, ((r.y[1] / scale).ceil() as usize).min(h));
        for y in y0..y1 {
            for x in x0..x1 {
                let (fx, fy) = (x as f64 * scale, y as f64 * scale);
                b.texels[y * w + x] += r.over(fx, fx + scale, fy, fy + scale) / (scale * scale);
            }
        }
    }
    b
}

/// The shape sampled at the centres of texels `scale` full-size pixels wide.
pub fn point_sampled(shape: &Shape, scale: f64) -> Buffer {
    let (w, h) = ((WIDTH as f64 / scale) as usize, (HEIGHT as f64 / scale) as usize);
    let mut b = Buffer::zero(w, h);
    for y in 0..h {
        for x in 0..w {
            let (px, py) = ((x as f64 + 0.5) * scale, (y as f64 + 0.5) * scale);
            b.texels[y * w + x] = shape.rects.iter().filter(|r| r.contains(px, py)).map(|r| r.value).sum();
        }
    }
    b
}

/// The buffer streaked along its columns by `kernel` (clamped at the top and bottom, as the
/// sampler is); empty columns are left as they are.
pub fn streak(buffer: &Buffer, kernel: &Kernel) -> Buffer {
    let (w, h) = (buffer.width, buffer.height);
    let mut out = Buffer::zero(w, h);
    for x in 0..w {
        if (0..h).all(|y| buffer.at(x, y) == 0.0) {
            continue;
        }
        for y in 0..h {
            let mut sum = 0.0;
            for k in kernel.range() {
                let j = (y as i64 + k).clamp(0, h as i64 - 1) as usize;
                sum += kernel.at(k) * buffer.at(x, j);
            }
            out.texels[y * w + x] = sum;
        }
    }
    out
}

/// The half-size buffer read at every full-size pixel centre through the bilinear filter,
/// clamped at the edges.
pub fn upsample(half: &Buffer) -> Buffer {
    let (w, h) = (half.width * 2, half.height * 2);
    let mut out = Buffer::zero(w, h);
    let axis = |p: usize, n: usize| {
        // Full-size pixel p's centre in half-size texel coordinates: (p + ½) / 2 − ½.
        let t = (p as f64 + 0.5) / 2.0 - 0.5;
        let i = t.floor();
        let f = t - i;
        let clamp = |v: f64| (v.max(0.0) as usize).min(n - 1);
        (clamp(i), clamp(i + 1.0), f)
    };
    for y in 0..h {
        let (y0, y1, fy) = axis(y, half.height);
        for x in 0..w {
            let (x0, x1, fx) = axis(x, half.width);
            let top = half.at(x0, y0) * (1.0 - fx) + half.at(x1, y0) * fx;
            let bottom = half.at(x0, y1) * (1.0 - fx) + half.at(x1, y1) * fx;
            out.texels[y * w + x] = top * (1.0 - fy) + bottom * fy;
        }
    }
    out
}

/// The half-size result against the full-size one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResampleError {
    /// The full-size result's peak.
    pub peak: f64,
    /// The largest |half − full| over the peak.
    pub max: f64,
    /// The RMS of half − full over the pixels where either exceeds 1 % of the peak, over the
    /// peak.
    pub rms: f64,
    /// The half-size result's total radiance over the full-size one's, minus 1.
    pub energy: f64,
}

fn difference(full: &Buffer, half: &Buffer) -> ResampleError {
    let peak = full.peak();
    let (mut max, mut sum2, mut n) = (0.0f64, 0.0, 0usize);
    for (a, b) in full.texels.iter().zip(&half.texels) {
        max = max.max((a - b).abs());
        if a.abs().max(b.abs()) > 0.01 * peak {
            sum2 += (a - b).powi(2);
            n += 1;
        }
    }
    let (ea, eb): (f64, f64) = (full.texels.iter().sum(), half.texels.iter().sum());
    ResampleError { peak, max: max / peak, rms: (sum2 / n.max(1) as f64).sqrt() / peak, energy: eb / ea - 1.0 }
}

/// How the half-size buffer is made from the shapes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Downsample {
    /// The 2×2 mean (area coverage at half size).
    Box,
    /// The shapes sampled at the half-size texel centres (the rasteriser without MSAA).
    Point,
}

/// `shape` through the half-size path (`streak` in half-size texels) against the full-size one
/// (`2σ`, `2·spacing`).
pub fn half_against_full(shape: &Shape, streak_half: &Streak, downsample: Downsample) -> ResampleError {
    let full_pass =
        Streak { sigma: 2.0 * streak_half.sigma, taps: streak_half.taps, spacing: 2.0 * streak_half.spacing };
    let full = streak(&coverage(shape, 1.0), &full_pass.two_pass());
    let small = match downsample {
        Downsample::Box => coverage(shape, 2.0),
        Downsample::Point => point_sampled(shape, 2.0),
    };
    let half = upsample(&streak(&small, &streak_half.two_pass()));
    difference(&full, &half)
}
