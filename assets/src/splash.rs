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

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Coverage and brightness of the splash at time `t` in [0, 1] at the point (x, y) of the
/// frame: x in [-1, 1] across it, y in [0, 1] up from the surface.
pub fn sample(t: f32, x: f32, y: f32) -> (f32, f32) {
    // (coverage, brightness) of each part, combined "over": coverage adds as 1 - Π(1 - a).
    let mut clear = 1.0f32;
    let mut light = 0.0f32;
    let mut add = |a: f32, b: f32| {
        let a = a.clamp(0.0, 1.0);
        light += a * b * clear;
        clear *= 1.0 - a;
    };
    let fade = 1.0 - smoothstep(0.7, 1.0, t);

    // 1. The crown: radius ~ √t, height one arch that is gone by t = 0.65.
    let radius = 0.18 + 0.55 * t.sqrt();
    let rise = (t / 0.65).min(1.0);
    let height = 0.5 * (std::f32::consts::PI * rise).sin().max(0.0).powf(0.8);
    // The sheet flares outwards as it rises, a cup rather than a cylinder.
    let flared = radius * (1.0 + 0.4 * (y / height.max(1e-3)).min(1.3));
    if height > 1e-3 && x.abs() < flared {
        let across = x / flared;
        // Where on the rim this column is: the cusps are sharp cos(JETS · angle) peaks.
        let angle = across.clamp(-1.0, 1.0).asin();
        let cusp = (JETS as f32 * angle).cos().max(0.0).powi(4);
        let top = height * (0.9 + 0.35 * cusp);
        if y < top {
            // Seen through the sheet: twice through the wall near the silhouette, where the
            // path through it is longest.
            // Soft at the silhouette (the sheet curves away) and thin low down, where it is
            // still the crater's wall rather than a sheet in the air.
            let path = 1.0 / (1.0 - across * across).max(0.04).sqrt();
            let edge = 1.0 - smoothstep(0.85, 1.0, across.abs());
            let density = 0.16 * path.min(4.0) * (y / top).powf(0.7) * edge;
            let rim = smoothstep(top - 0.06, top, y) * edge;
            add(density * fade + 0.5 * rim * fade, 0.55 + 0.45 * rim);
        }
    }

    // 2. The droplets the cusps shed: born at the rim top from t = 0.2, ballistic after.
    for j in 0..JETS {
        let born = 0.2 + 0.15 * random(j, 1);
        if t < born {
            continue;
        }
        let age = t - born;
        let around = 2.0 * std::f32::consts::PI * (j as f32 + 0.5 * random(j, 2)) / JETS as f32;
        let (side, depth) = (around.cos(), around.sin());
        let out = 0.9 + 0.6 * random(j, 3);
        let up = 1.6 + 0.8 * random(j, 4);
        let start = 0.18 + 0.55 * born.sqrt();
        let px = (start + out * age) * side;
        let py = 0.5 * (1.0 + 0.18) * (std::f32::consts::PI * (born / 0.65).min(1.0)).sin() + up * age
            - 0.5 * 9.0 * age * age;
        if py <= 0.0 {
            continue;
        }
        let r = (0.045 - 0.03 * age).max(0.015) * (0.8 + 0.4 * random(j, 5));
        let d = ((x - px).powi(2) + (y - py).powi(2)).sqrt();
        // Droplets behind the crown are dimmer: the sheet is between them and the eye.
        let behind = if depth < 0.0 { 0.6 } else { 1.0 };
        add(fade * (1.0 - smoothstep(r * 0.6, r, d)), behind);
    }

    // 3. The Worthington jet: from t = 0.35 to 0.9, a droplet pinched off its top at the peak.
    if (0.35..0.9).contains(&t) {
        let phase = (t - 0.35) / 0.55;
        let jet = 0.62 * (std::f32::consts::PI * phase).sin();
        let width = 0.07 * (1.0 - 0.5 * phase);
        if y < jet && x.abs() < width {
            add(0.75 * fade * (1.0 - (x / width).powi(2)), 0.8);
        }
        if phase > 0.45 {
            let drop_y = jet + 0.08 + 0.25 * (phase - 0.45);
            let d = (x * x + (y - drop_y).powi(2)).sqrt();
            add(fade * (1.0 - smoothstep(0.03, 0.05, d)), 1.0);
        }
    }

    // 4. The base ring along the surface, spreading and thinning.
    let ring = 0.25 + 0.75 * t;
    if x.abs() < ring {
        let thickness = 0.05 * (1.0 - 0.6 * t);
        add(0.3 * fade * (1.0 - smoothstep(0.0, thickness, y)) * (1.0 - (x / ring).powi(2)), 0.5);
    }
    (1.0 - clear, if clear < 1.0 { light / (1.0 - clear) } else { 0.0 })
}

/// The atlas as grey-alpha texels (brightness, coverage), row-major.
pub fn flipbook() -> Vec<[u8; 2]> {
    let (w, h) = atlas_size();
    let mut texels = vec![[0u8; 2]; (w * h) as usize];
    let inner = (CELL - 2 * BORDER) as f32;
    const SS: u32 = 4;
    for frame in 0..FRAMES {
        let t = (frame as f32 + 0.5) / FRAMES as f32;
        let (cx, cy) = ((frame % COLUMNS) * CELL, (frame / COLUMNS) * CELL);
        for ty in BORDER..CELL - BORDER {
            for tx in BORDER..CELL - BORDER {
                let (mut a, mut b) = (0.0, 0.0);
                for sy in 0..SS {
                    for sx in 0..SS {
                        let u = ((tx - BORDER) as f32 + (sx as f32 + 0.5) / SS as f32) / inner;
                        let v = ((ty - BORDER) as f32 + (sy as f32 + 0.5) / SS as f32) / inner;
                        // Row 0 is the top of the cell: the surface is at v = 1.
                        let (coverage, brightness) = sample(t, 2.0 * u - 1.0, 1.0 - v);
                        a += coverage;
                        b += coverage * brightness;
                    }
                }
                let n = (SS * SS) as f32;
                let coverage = a / n;
                let brightness = if a > 0.0 { b / a } else { 0.0 };
                let i = ((cy + ty) * w + cx + tx) as usize;
                texels[i] = [(brightness * 255.0).round() as u8, (coverage * 255.0).round() as u8];
            }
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
    let path = materials.join("rain/splash_flipbook.png");
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&path, flipbook_png()?)?;
    Ok(path)
}
