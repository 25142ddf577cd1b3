//! The textures the block-compression study measures: three 256² images generated here (a
//! brick wall's colour, a soft mask with hard edges, a normal map of bevelled bricks over
//! bumps), and the library's own street textures (`materials/street/textures/*.png`) where they
//! exist, each with the kind the runtime's rule gives its name.
//!
//! The generated images are deterministic (a counter-based hash, `f32` arithmetic that IEEE 754
//! rounds exactly, no threads) and hard for a block encoder in the ways real textures are:
//! mortar edges across a block, brick-to-brick hue changes, fine noise, a mask's step from 0 to
//! 1 inside a block, normals tilted up to about 45°.

use std::path::Path;

use downpour_runtime::scene_gpu::{read_png, Pixels};

/// Side of the generated images, texels (the library textures' size).
pub const SIZE: u32 = 256;

/// What a texture holds, in the study's terms: what the error is measured as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// sRGB colour: PSNR over r, g, b.
    Colour,
    /// One channel: PSNR and the largest error of r.
    Mask,
    /// A tangent-space normal map: the angle between the normals x and y give.
    Normal,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Colour => "colour",
            Self::Mask => "mask",
            Self::Normal => "normal map",
        }
    }
}

/// A texture to study: where it comes from, its kind, its pixels.
pub struct Sample {
    pub name: String,
    pub kind: Kind,
    pub pixels: Pixels,
}

/// The generated images: colour, mask, normal map.
pub fn generated() -> Vec<Sample> {
    vec![
        Sample { name: "generated bricks".into(), kind: Kind::Colour, pixels: brick_colour() },
        Sample { name: "generated puddle mask".into(), kind: Kind::Mask, pixels: puddle_mask() },
        Sample { name: "generated brick normals".into(), kind: Kind::Normal, pixels: brick_normals() },
    ]
}

/// The PNGs of `dir` (the library's `materials/street/textures`), sorted by name, with the kind
/// their names give under the runtime's rule (`_normal` a normal map, `_albedo` colour, a grey
/// image a mask); others, and files that do not read, are left out. Empty without the folder.
pub fn library(dir: &Path) -> Vec<Sample> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut paths: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .filter_map(|path| {
            let pixels = read_png(&path).ok()?;
            let name = path.file_stem()?.to_string_lossy().into_owned();
            let kind = if name.contains("normal") {
                Kind::Normal
            } else if ["albedo", "color", "colour", "diffuse"].iter().any(|w| name.contains(w)) {
                Kind::Colour
            } else if pixels.is_grey() {
                Kind::Mask
            } else {
                return None;
            };
            Some(Sample { name: format!("{name}.png"), kind, pixels })
        })
        .collect()
}

/// 0..1 from (x, y, salt).
fn hash01(x: u32, y: u32, salt: u32) -> f32 {
    let mut h = x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ salt.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    (h >> 8) as f32 / 16_777_216.0
}

/// Value noise of `cells` cells across the image, smooth (cubic fade), wrapping.
fn value_noise(x: f32, y: f32, cells: u32, salt: u32) -> f32 {
    let scale = cells as f32 / SIZE as f32;
    let (fx, fy) = (x * scale, y * scale);
    let (ix, iy) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - ix, fy - iy);
    let fade = |t: f32| t * t * (3.0 - 2.0 * t);
    let corner = |dx: u32, dy: u32| hash01((ix as u32 + dx) % cells, (iy as u32 + dy) % cells, salt);
    let top = corner(0, 0) + (corner(1, 0) - corner(0, 0)) * fade(tx);
    let bottom = corner(0, 1) + (corner(1, 1) - corner(0, 1)) * fade(tx);
    top + (bottom - top) * fade(ty)
}

/// Bricks of 64 × 21 texels in running bond (the library's 250 × 71 mm at 256 texels a metre),
/// 3-texel joints: (brick column, course, distance in texels to the nearest joint).
fn brick_at(x: u32, y: u32) -> (u32, u32, f32) {
    let course = y / 21;
    let shifted = (x + if course % 2 == 1 { 32 } else { 0 }) % SIZE;
    let (u, v) = ((shifted % 64) as f32, (y % 21) as f32);
    let edge = u.min(63.0 - u).min(v).min(20.0 - v);
    (shifted / 64, course, edge - 1.5)
}

fn brick_colour() -> Pixels {
    let mut rgba = Vec::with_capacity((SIZE * SIZE * 4) as usize);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (column, course, edge) = brick_at(x, y);
            let grain = value_noise(x as f32, y as f32, 64, 1) - 0.5 + (hash01(x, y, 2) - 0.5) * 0.3;
            let texel = if edge < 0.0 {
                // Mortar: light grey, gritty.
                [178.0, 172.0, 160.0].map(|c| c + grain * 40.0)
            } else {
                let tone = hash01(column, course, 3);
                let base = [150.0 + 60.0 * tone, 62.0 + 25.0 * tone, 42.0 + 10.0 * hash01(column, course, 4)];
                base.map(|c| c * (0.85 + 0.3 * grain))
            };
            rgba.extend(texel.map(|c| c.clamp(0.0, 255.0).round() as u8));
            rgba.push(255);
        }
    }
    Pixels { width: SIZE, height: SIZE, rgba }
}

fn puddle_mask() -> Pixels {
    let mut rgba = Vec::with_capacity((SIZE * SIZE * 4) as usize);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (fx, fy) = (x as f32, y as f32);
            let depth =
                0.6 * value_noise(fx, fy, 4, 5) + 0.3 * value_noise(fx, fy, 16, 6) + 0.1 * value_noise(fx, fy, 64, 7);
            // Standing water where the ground is low: a soft depth, cut hard at the shore.
            let water = if depth > 0.55 { (depth - 0.45) * 2.0 } else { 0.0 };
            let v = (water.clamp(0.0, 1.0) * 255.0).round() as u8;
            rgba.extend([v, v, v, 255]);
        }
    }
    Pixels { width: SIZE, height: SIZE, rgba }
}

fn brick_normals() -> Pixels {
    let height = |x: i64, y: i64| {
        let (x, y) = (x.rem_euclid(i64::from(SIZE)) as u32, y.rem_euclid(i64::from(SIZE)) as u32);
        let (_, _, edge) = brick_at(x, y);
        // A 3-texel bevel into the joints, and bumps over the brick faces.
        let bevel = (edge / 3.0).clamp(0.0, 1.0);
        2.0 * bevel + 0.8 * value_noise(x as f32, y as f32, 32, 8) + 0.2 * hash01(x, y, 9)
    };
    let mut rgba = Vec::with_capacity((SIZE * SIZE * 4) as usize);
    for y in 0..i64::from(SIZE) {
        for x in 0..i64::from(SIZE) {
            let dx = 0.5 * (height(x + 1, y) - height(x - 1, y));
            let dy = 0.5 * (height(x, y + 1) - height(x, y - 1));
            let len = (dx * dx + dy * dy + 1.0).sqrt();
            let n = [-dx / len, -dy / len, 1.0 / len];
            rgba.extend(n.map(|c| ((0.5 + 0.5 * c) * 255.0).round() as u8));
            rgba.push(255);
        }
    }
    Pixels { width: SIZE, height: SIZE, rgba }
}
