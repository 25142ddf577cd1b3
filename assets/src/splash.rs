//! The raindrop splash flipbook (chapter section 3.6.3, Figure 24): one splash, seen from the
//! side, frame by frame, which every splash particle plays. The chapter filmed a milk drop;
//! this one is drawn from a model of the same event, so it can be regenerated and changed:
//!
//! 1. the **crown**: a thin sheet rising from the surface round the impact, its radius growing
//!    as √t and its height rising and falling once, its rim broken into `JETS` cusps;
//! 2. the **droplets** the cusps shed: thrown up and out, falling under gravity, shrinking;
//! 3. the **Worthington jet**: the column that rises from the centre as the crater closes,
//!    pinching a droplet off its top;
//! 4. the **base ring** spreading along the surface.
//!
//! The sheet is seen through (coverage well below 1), its silhouette edges and the droplets are
//! dense; brightness is the light the water sends to the eye (the material multiplies it by
//! the lights), highest at the rim and on the droplets. Each of the `FRAMES` frames is a
//! `CELL`² cell of a `COLUMNS`-wide atlas, read left to right then top to bottom; in a cell the
//! surface is the bottom row and the splash stands on it, centred. A transparent border of
//! `BORDER` texels keeps mip levels and filtering from bleeding between frames. Written as an
//! 8-bit grey-alpha PNG (brightness, coverage), supersampled 4×4 per texel; the droplets'
//! scatter is a counter-based hash of their index, so the output is the same byte for byte on
//! every run.

use std::io;
use std::path::{Path, PathBuf};

/// Frames of the splash.
pub const FRAMES: u32 = 16;
/// Frames per row of the atlas.
pub const COLUMNS: u32 = 4;
/// Side of one frame, texels.
pub const CELL: u32 = 64;
/// Transparent texels around each frame's drawing.
pub const BORDER: u32 = 2;
/// Cusps on the crown's rim, each shedding one droplet.
const JETS: u32 = 12;

/// The atlas's width and height, texels.
pub fn atlas_size() -> (u32, u32) {
    (COLUMNS * CELL, FRAMES.div_ceil(COLUMNS) * CELL)
}

/// A uniform number in [0, 1) from `n` and `salt` (SplitMix64's finaliser).
fn random(n: u32, salt: u32) -> f32 {
    let mut z = (u64::from(n) << 32 | u64::from(salt)).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// How far above the surface the splash is seen from, radians: a camera a little above the
/// street sees the crown's rim as an ellipse, its far side higher than its near one.
const ELEVATION: f32 = 0.3;
/// Where the impact point sits in the frame, as a fraction of its height above the bottom row:
/// room for the near side of the base ring, which is below it on screen.
const BASE: f32 = 0.08;

/// One frame of the splash being drawn: density of water and the light it sends, per texel of
/// the frame's drawable square (side `n`), row 0 at the top.
struct Frame {
    n: usize,
    density: Vec<f32>,
    light: Vec<f32>,
}

impl Frame {
    fn new(n: usize) -> Self {
        Self { n, density: vec![0.0; n * n], light: vec![0.0; n * n] }
    }

    /// Adds a soft round blob of water at (x, y) (x in [-1, 1] across the frame, y up from its
    /// bottom in [0, 1]), `radius` in the same units (at least ~0.7 texel), `amount` of
    /// density at its centre, sending `brightness`.
    fn splat(&mut self, x: f32, y: f32, radius: f32, amount: f32, brightness: f32) {
        let n = self.n as f32;
        let (px, py) = ((x * 0.5 + 0.5) * n, (1.0 - y) * n);
        let sigma = (radius * 0.5 * n).max(0.7);
        let reach = (3.0 * sigma).ceil() as i32;
        let (cx, cy) = (px.floor() as i32, py.floor() as i32);
        for ty in cy - reach..=cy + reach {
            for tx in cx - reach..=cx + reach {
                if tx < 0 || ty < 0 || tx >= self.n as i32 || ty >= self.n as i32 {
                    continue;
                }
                let (dx, dy) = (tx as f32 + 0.5 - px, ty as f32 + 0.5 - py);
                let w = amount * (-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp();
                let i = ty as usize * self.n + tx as usize;
                self.density[i] += w;
                self.light[i] += w * brightness;
            }
        }
    }

    /// A point (x, y, z) of the splash in its own metres-free units (x across, y up, z away
    /// from the viewer; the crown's radius is about 0.5) to the frame's (x, y).
    fn project(x: f32, y: f32, z: f32) -> (f32, f32) {
        (x, BASE + y * ELEVATION.cos() + z * ELEVATION.sin())
    }

    /// Coverage (1 − e^−density) and brightness of each texel.
    fn texels(&self) -> impl Iterator<Item = (f32, f32)> + '_ {
        self.density.iter().zip(&self.light).map(|(&d, &l)| {
            let coverage = 1.0 - (-d).exp();
            (coverage, if d > 0.0 { (l / d).clamp(0.0, 1.0) } else { 0.0 })
        })
    }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Draws the splash at time `t` in [0, 1] into a frame of side `n` texels.
fn draw(t: f32, n: usize) -> Frame {
    use std::f32::consts::PI;
    let mut f = Frame::new(n);
    let fade = 1.0 - smoothstep(0.7, 1.0, t);
    // The sheet's texel-sized splats: thin water adds a little density each.
    let texel = 2.0 / n as f32;

    // 1. The crown: radius ~ √t, height one arch that is gone by t = 0.65, the sheet flaring
    //    outwards as it rises, its rim broken into JETS cusps.
    let radius = 0.15 + 0.4 * t.sqrt();
    let height = 0.45 * (PI * (t / 0.65).min(1.0)).sin().max(0.0).powf(0.8);
    if height > 1e-3 {
        let around = 360;
        let up = 32;
        for i in 0..around {
            let theta = 2.0 * PI * (i as f32 + 0.5) / around as f32;
            let cusp = (JETS as f32 * theta).cos().max(0.0).powi(4);
            let top = height * (0.85 + 0.4 * cusp);
            // The near side faces the viewer and the lights behind come through it; the far
            // side is seen through the sheet.
            let near = theta.sin() < 0.0;
            for j in 0..up {
                let u = (j as f32 + 0.5) / up as f32;
                let r = radius * (1.0 + 0.35 * u);
                let (x, y) = Frame::project(r * theta.cos(), u * top, r * theta.sin());
                // Thin low down, where it is still the crater's wall, thickest at the rim.
                let rim = smoothstep(0.8, 1.0, u);
                let amount = fade * (0.005 * u.powf(0.6) + 0.04 * rim);
                let brightness = if near { 0.8 + 0.2 * rim } else { 0.55 + 0.2 * rim };
                f.splat(x, y, texel, amount, brightness);
            }
        }
    }

    // 2. The droplets the cusps shed: born at the rim from t = 0.2, ballistic after.
    for j in 0..JETS {
        let born = 0.2 + 0.15 * random(j, 1);
        if t < born {
            continue;
        }
        let age = t - born;
        let theta = 2.0 * PI * (j as f32 + 0.5 * random(j, 2)) / JETS as f32;
        let start = (0.15 + 0.4 * born.sqrt()) * 1.35;
        let rim = 0.45 * (PI * (born / 0.65).min(1.0)).sin().max(0.0).powf(0.8) * 1.2;
        let out = start + (0.7 + 0.5 * random(j, 3)) * age;
        let y = rim + (1.1 + 0.6 * random(j, 4)) * age - 4.5 * age * age;
        if y <= 0.0 {
            continue;
        }
        let r = (0.04 - 0.025 * age).max(0.018) * (0.8 + 0.4 * random(j, 5));
        let (x, sy) = Frame::project(out * theta.cos(), y, out * theta.sin());
        f.splat(x, sy, r, 2.5 * fade, if theta.sin() < 0.0 { 1.0 } else { 0.7 });
    }

    // 3. The Worthington jet: from t = 0.35 to 0.9, a droplet pinched off its top at the peak.
    if (0.35..0.9).contains(&t) {
        let phase = (t - 0.35) / 0.55;
        let jet = 0.55 * (PI * phase).sin();
        let width = 0.05 * (1.0 - 0.4 * phase);
        let steps = (jet / texel * 2.0).ceil() as usize;
        for k in 0..steps {
            let h = (k as f32 + 0.5) / steps as f32 * jet;
            let taper = 1.0 - 0.5 * (h / jet.max(1e-3));
            let (x, y) = Frame::project(0.0, h, 0.0);
            f.splat(x, y, width * taper, 0.5 * fade, 0.85);
        }
        if phase > 0.45 {
            let (x, y) = Frame::project(0.0, jet + 0.07 + 0.2 * (phase - 0.45), 0.0);
            f.splat(x, y, 0.045, 2.5 * fade, 1.0);
        }
    }

    // 4. The base ring spreading along the surface, seen flattened.
    let ring = 0.2 + 0.6 * t;
    for i in 0..240 {
        let theta = 2.0 * PI * (i as f32 + 0.5) / 240.0;
        let (x, y) = Frame::project(ring * theta.cos(), 0.0, ring * theta.sin());
        f.splat(x, y, texel, 0.06 * fade * (1.0 - t), 0.5);
    }
    f
}

/// The atlas as grey-alpha texels (brightness, coverage), row-major.
pub fn flipbook() -> Vec<[u8; 2]> {
    let (w, h) = atlas_size();
    let mut texels = vec![[0u8; 2]; (w * h) as usize];
    let inner = (CELL - 2 * BORDER) as usize;
    for frame in 0..FRAMES {
        let t = (frame as f32 + 0.5) / FRAMES as f32;
        let (cx, cy) = ((frame % COLUMNS) * CELL + BORDER, (frame / COLUMNS) * CELL + BORDER);
        for (k, (coverage, brightness)) in draw(t, inner).texels().enumerate() {
            let (x, y) = ((k % inner) as u32, (k / inner) as u32);
            let i = ((cy + y) * w + cx + x) as usize;
            texels[i] = [(brightness * 255.0).round() as u8, (coverage * 255.0).round() as u8];
        }
    }
    texels
}

/// The atlas encoded as an 8-bit grey-alpha PNG.
pub fn flipbook_png() -> io::Result<Vec<u8>> {
    let (w, h) = atlas_size();
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::GrayscaleAlpha);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(io::Error::other)?;
    writer.write_image_data(&flipbook().concat()).map_err(io::Error::other)?;
    writer.finish().map_err(io::Error::other)?;
    Ok(bytes)
}

/// Writes `rain/splash_flipbook.png` under `materials`.
pub fn write_flipbook(materials: &Path) -> io::Result<PathBuf> {
    crate::write_generated(materials.join("rain/splash_flipbook.png"), flipbook_png()?)
}
