//! The rainfall texture of the composite rain (chapter section 3.6.1, Figure 20a): a tile of
//! falling streaks that the full-screen rain pass scrolls, several layers of it at different
//! scales and speeds, to make the parallax of rain at several depths.
//!
//! The tile holds two independent patterns of streaks, so the pass can give neighbouring layers
//! different drops from one texture. Each pattern takes two 8-bit channels, and one texture
//! fetch gives a layer all it shades with:
//!
//! * **coverage** (R for pattern 0, B for pattern 1): how much water a texel holds, the
//!   thickness of a drop's cross-section (a cylinder seen side-on: `√(1 − d²)` at the
//!   fraction `d` of its half-width off its axis), times the streak's brightness, its ends
//!   tapered, summed where streaks overlap and clamped to 1;
//! * **slope** (G, A): the drop's surface normal across the streak (`d`, from −1 at its left
//!   edge to +1 at its right), premultiplied by the coverage, stored as `128 + 254 · c·d`
//!   ([`SLOPE_SCALE`]); 128 is a flat texel. Premultiplied, it filters and mip-maps linearly
//!   with the coverage, and the shader recovers the normal as `(c·d) / c`. The tangent-space
//!   normal map the chapter pairs with its rainfall texture, in two channels.
//!
//! Streaks run down the tile (texture v): the pass turns the tile so they fall along the rain's
//! direction on screen. Each is pre-blurred vertically (a Gaussian of [`BLUR_SIGMA`] texels),
//! the long exposure of a falling drop that the chapter blurs in post-processing. Everything
//! wraps around the tile's edges (streaks are drawn with toroidal distances, the blur wraps
//! too), so it tiles without a seam. Columns are stratified, one streak per strip of the tile's
//! width with a jittered position, so drops do not clump; the rest (top, length, width,
//! brightness) is a counter-based hash of (pattern, streak, salt), the same PCG hash as the
//! include library's `hash_u32`: the output is the same byte for byte on every run.

use std::io;
use std::path::{Path, PathBuf};

/// Side of the square tile, texels.
pub const RAINFALL_SIZE: u32 = 256;
/// Streaks in each pattern of the tile.
pub const STREAKS_PER_PATTERN: u32 = 80;
/// Patterns in the tile, two channels each.
pub const PATTERNS: u32 = 2;
/// Standard deviation of the vertical pre-blur, texels.
pub const BLUR_SIGMA: f32 = 2.5;
/// The slope channel stores `SLOPE_ZERO + SLOPE_SCALE · coverage · normal`.
pub const SLOPE_ZERO: f32 = 128.0;
pub const SLOPE_SCALE: f32 = 254.0;

/// Supersamples across a streak per texel: streaks are one to four texels wide.
const ACROSS_SAMPLES: u32 = 4;

const SALT_COLUMN: u32 = 1;
const SALT_TOP: u32 = 2;
const SALT_LENGTH: u32 = 3;
const SALT_WIDTH: u32 = 4;
const SALT_BRIGHTNESS: u32 = 5;

/// The include library's `hash_u32` (`includes/math.glsl`): one round of the PCG output
/// permutation.
fn hash_u32(x: u32) -> u32 {
    let state = x.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// A uniform number in [0, 1) from (pattern, streak, salt): the top 24 bits of the hash.
fn random01(pattern: u32, streak: u32, salt: u32) -> f32 {
    let h = hash_u32(streak ^ hash_u32(pattern ^ hash_u32(salt)));
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// One streak, in texels of the tile.
#[derive(Clone, Copy, Debug)]
pub struct Streak {
    /// Column of its axis.
    pub x: f32,
    /// Row where its tail starts; it runs down from there (and wraps round the bottom).
    pub top: f32,
    pub length: f32,
    pub half_width: f32,
    /// Peak coverage, 0..1.
    pub brightness: f32,
}

/// The streaks of `pattern`: one per strip of the tile's width, jittered within it.
pub fn streaks(pattern: u32) -> Vec<Streak> {
    let size = RAINFALL_SIZE as f32;
    let strip = size / STREAKS_PER_PATTERN as f32;
    (0..STREAKS_PER_PATTERN)
        .map(|i| {
            let r = |salt| random01(pattern, i, salt);
            Streak {
                x: (i as f32 + 0.1 + 0.8 * r(SALT_COLUMN)) * strip,
                top: r(SALT_TOP) * size,
                length: 20.0 + 60.0 * r(SALT_LENGTH),
                half_width: 0.8 + 1.0 * r(SALT_WIDTH),
                brightness: 0.4 + 0.6 * r(SALT_BRIGHTNESS),
            }
        })
        .collect()
}

/// The signed distance from `a` to `b` round a circle of `size`, in [-size/2, size/2).
fn wrapped(b: f32, a: f32, size: f32) -> f32 {
    (b - a + size / 2.0).rem_euclid(size) - size / 2.0
}

/// Bright at the middle of the streak, fading over the first and last fifth of its length.
fn taper(t: f32) -> f32 {
    let s = |e0: f32, e1: f32, x: f32| {
        let u = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
        u * u * (3.0 - 2.0 * u)
    };
    s(0.0, 0.2, t) * (1.0 - s(0.8, 1.0, t))
}

/// One pattern before quantisation: per texel (row-major) its coverage and premultiplied
/// slope, after the vertical blur.
pub fn pattern(pattern: u32) -> Vec<(f32, f32)> {
    draw(&streaks(pattern))
}

/// `streaks` drawn into a tile and blurred: coverage and premultiplied slope per texel.
pub fn draw(streaks: &[Streak]) -> Vec<(f32, f32)> {
    let n = RAINFALL_SIZE as usize;
    let size = RAINFALL_SIZE as f32;
    let mut coverage = vec![0.0f32; n * n];
    let mut slope = vec![0.0f32; n * n];
    for s in streaks {
        let reach = s.half_width.ceil() as i32 + 1;
        let rows = s.length.ceil() as i32 + 1;
        for dy in 0..rows {
            let row = (s.top.floor() as i32 + dy).rem_euclid(n as i32) as usize;
            let along = wrapped(row as f32 + 0.5, s.top, size).rem_euclid(size) / s.length;
            if along > 1.0 {
                continue;
            }
            let weight = s.brightness * taper(along);
            for dx in -reach..=reach {
                let col = (s.x.floor() as i32 + dx).rem_euclid(n as i32) as usize;
                let (mut c, mut m) = (0.0, 0.0);
                for k in 0..ACROSS_SAMPLES {
                    let x = col as f32 + (k as f32 + 0.5) / ACROSS_SAMPLES as f32;
                    let d = wrapped(x, s.x, size) / s.half_width;
                    if d.abs() < 1.0 {
                        let thickness = (1.0 - d * d).sqrt();
                        c += thickness;
                        m += thickness * d;
                    }
                }
                coverage[row * n + col] += weight * c / ACROSS_SAMPLES as f32;
                slope[row * n + col] += weight * m / ACROSS_SAMPLES as f32;
            }
        }
    }
    let coverage = vertical_blur(&coverage, n);
    let slope = vertical_blur(&slope, n);
    coverage
        .iter()
        .zip(&slope)
        .map(|(&c, &m)| {
            // Clamping the coverage scales the slope with it, so (c·d) / c stays the normal.
            let clamped = c.clamp(0.0, 1.0);
            let m = if c > 1.0 { m / c } else { m };
            (clamped, m.clamp(-clamped, clamped))
        })
        .collect()
}

/// A Gaussian blur down each column of an `n`×`n` image, wrapping round its bottom.
fn vertical_blur(values: &[f32], n: usize) -> Vec<f32> {
    let radius = (3.0 * BLUR_SIGMA).ceil() as i32;
    let weights: Vec<f32> =
        (-radius..=radius).map(|k| (-(k * k) as f32 / (2.0 * BLUR_SIGMA * BLUR_SIGMA)).exp()).collect();
    let total: f32 = weights.iter().sum();
    let mut out = vec![0.0; n * n];
    for y in 0..n {
        for x in 0..n {
            let mut sum = 0.0;
            for (k, w) in (-radius..=radius).zip(&weights) {
                let sy = (y as i32 + k).rem_euclid(n as i32) as usize;
                sum += w * values[sy * n + x];
            }
            out[y * n + x] = sum / total;
        }
    }
    out
}

/// The tile as RGBA8 texels, row-major: pattern 0 in R (coverage) and G (slope), pattern 1 in
/// B and A.
pub fn rainfall() -> Vec<[u8; 4]> {
    let patterns: Vec<Vec<(f32, f32)>> = (0..PATTERNS).map(pattern).collect();
    let coverage = |c: f32| (c * 255.0).round().clamp(0.0, 255.0) as u8;
    let slope = |m: f32| (SLOPE_ZERO + SLOPE_SCALE * m).round().clamp(0.0, 255.0) as u8;
    patterns[0]
        .iter()
        .zip(&patterns[1])
        .map(|(&(c0, m0), &(c1, m1))| [coverage(c0), slope(m0), coverage(c1), slope(m1)])
        .collect()
}

/// The tile encoded as an 8-bit RGBA PNG.
pub fn rainfall_png() -> io::Result<Vec<u8>> {
    let texels: Vec<u8> = rainfall().concat();
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, RAINFALL_SIZE, RAINFALL_SIZE);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(io::Error::other)?;
    writer.write_image_data(&texels).map_err(io::Error::other)?;
    writer.finish().map_err(io::Error::other)?;
    Ok(bytes)
}

/// Writes `rain/rainfall.png` under `materials`, where the composite rain material's default
/// names it.
pub fn write_rainfall(materials: &Path) -> io::Result<PathBuf> {
    crate::write_generated(materials.join("rain/rainfall.png"), rainfall_png()?)
}
