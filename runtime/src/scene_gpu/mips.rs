//! Mip chains, filtered in the space where averaging texels is right for what they hold.
//!
//! Every level is a 2×2 box filter of the level above, each side halved (rounding down, at
//! least 1) down to 1×1; on an odd side the last texel is taken twice. What is averaged
//! depends on the [`TextureEncoding`]:
//!
//! - data (`Linear`, `Mask`, `Rgbs`): the stored bytes, rounded to nearest, each level from
//!   the bytes of the level above;
//! - colour (`Color`): linear light. The sRGB bytes are decoded with the exact sRGB curve,
//!   averaged and encoded back; each level is filtered from the unrounded linear values of
//!   the level above, so rounding does not build up down the chain. Averaging the sRGB bytes
//!   instead darkens every edge between a light and a dark texel (the mean of 0 and 255 would
//!   be stored as 128, a linear 0.22 instead of 0.5);
//! - normals (`Normal`): unit vectors. A texel's normal is its x and y with z rebuilt as
//!   `sqrt(max(0, 1 − x² − y²))`, what `normal_from_map` (`includes/normal_map.glsl`) does
//!   with a BC5 texel, normalised; the four are summed and renormalised (a sum of zero, four
//!   normals that cancel, reads as the surface normal), and each level is filtered from the
//!   unit vectors of the level above. A plain average would shorten the normals, which the
//!   shader would read as a tilt towards the surface.
//!
//! Level 0 is always the pixels as given. Alpha is averaged as stored, in every encoding.

use super::{Pixels, TextureEncoding};

/// The mip chain of `pixels` for `encoding`, level 0 first (see the module documentation).
pub fn mip_chain(pixels: &Pixels, encoding: TextureEncoding) -> Vec<Pixels> {
    match encoding {
        TextureEncoding::Linear | TextureEncoding::Mask | TextureEncoding::Rgbs => byte_chain(pixels),
        TextureEncoding::Color => float_chain(pixels, &LinearLight::new()),
        TextureEncoding::Normal => float_chain(pixels, &UnitNormals),
    }
}

/// The number of levels of a full chain of a `width`×`height` image.
pub fn level_count(width: u32, height: u32) -> u32 {
    u32::BITS - width.max(height).max(1).leading_zeros()
}

/// The extent of `level` of a `width`×`height` image.
pub fn level_extent(width: u32, height: u32, level: u32) -> (u32, u32) {
    ((width >> level).max(1), (height >> level).max(1))
}

fn byte_chain(pixels: &Pixels) -> Vec<Pixels> {
    let mut levels = vec![Pixels { width: pixels.width, height: pixels.height, rgba: pixels.rgba.clone() }];
    while let Some(prev) = levels.last().filter(|p| p.width > 1 || p.height > 1) {
        let (w, h) = ((prev.width / 2).max(1), (prev.height / 2).max(1));
        let mut rgba = vec![0u8; (w * h * 4) as usize];
        for y in 0..h {
            for x in 0..w {
                for c in 0..4 {
                    let sum: u32 = box_taps(prev.width, prev.height, x, y)
                        .iter()
                        .map(|&i| u32::from(prev.rgba[i * 4 + c as usize]))
                        .sum();
                    rgba[((y * w + x) * 4 + c) as usize] = ((sum + 2) / 4) as u8;
                }
            }
        }
        levels.push(Pixels { width: w, height: h, rgba });
    }
    levels
}

/// The texel indices of the 2×2 box under texel (x, y) of the next level.
fn box_taps(width: u32, height: u32, x: u32, y: u32) -> [usize; 4] {
    [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(dx, dy)| {
        let sx = (2 * x + dx).min(width - 1);
        let sy = (2 * y + dy).min(height - 1);
        (sy * width + sx) as usize
    })
}

/// Where a float chain averages: bytes to values, a sum of four back to a value, values to bytes.
trait FilterSpace {
    fn decode(&self, texel: [u8; 4]) -> [f32; 4];
    /// The value of a next-level texel from the sum of its four texels.
    fn resolve(&self, sum: [f32; 4]) -> [f32; 4];
    fn encode(&self, value: [f32; 4]) -> [u8; 4];
}

fn float_chain(pixels: &Pixels, space: &dyn FilterSpace) -> Vec<Pixels> {
    let mut values: Vec<[f32; 4]> =
        pixels.rgba.chunks_exact(4).map(|t| space.decode([t[0], t[1], t[2], t[3]])).collect();
    let mut levels = vec![Pixels { width: pixels.width, height: pixels.height, rgba: pixels.rgba.clone() }];
    let (mut pw, mut ph) = (pixels.width, pixels.height);
    while pw > 1 || ph > 1 {
        let (w, h) = ((pw / 2).max(1), (ph / 2).max(1));
        let mut next = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0.0f32; 4];
                for i in box_taps(pw, ph, x, y) {
                    for (s, v) in sum.iter_mut().zip(values[i]) {
                        *s += v;
                    }
                }
                next.push(space.resolve(sum));
            }
        }
        levels.push(Pixels { width: w, height: h, rgba: next.iter().flat_map(|&v| space.encode(v)).collect() });
        (values, pw, ph) = (next, w, h);
    }
    levels
}

fn unorm8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Colour in linear light, decoded with a table of the 256 sRGB byte values.
struct LinearLight {
    table: [f32; 256],
}

impl LinearLight {
    fn new() -> Self {
        Self { table: std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)) }
    }
}

impl FilterSpace for LinearLight {
    fn decode(&self, t: [u8; 4]) -> [f32; 4] {
        [self.table[t[0] as usize], self.table[t[1] as usize], self.table[t[2] as usize], f32::from(t[3]) / 255.0]
    }

    fn resolve(&self, sum: [f32; 4]) -> [f32; 4] {
        sum.map(|s| s * 0.25)
    }

    fn encode(&self, v: [f32; 4]) -> [u8; 4] {
        [unorm8(linear_to_srgb(v[0])), unorm8(linear_to_srgb(v[1])), unorm8(linear_to_srgb(v[2])), unorm8(v[3])]
    }
}

/// The sRGB transfer function's inverse (IEC 61966-2-1), 0..1 to linear 0..1.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB transfer function, linear 0..1 to 0..1.
pub fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Tangent-space unit normals, stored as `0.5 + 0.5 · n` in r, g, b.
struct UnitNormals;

/// The unit normal of a stored x and y (0..1, 0.5 = 0), as `normal_from_map` rebuilds it.
pub fn normal_from_xy(x: u8, y: u8) -> [f32; 3] {
    let [x, y] = [x, y].map(|v| f32::from(v) / 255.0 * 2.0 - 1.0);
    normalized([x, y, (1.0 - x * x - y * y).max(0.0).sqrt()])
}

fn normalized(v: [f32; 3]) -> [f32; 3] {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if len > 1e-12 {
        v.map(|c| c / len)
    } else {
        [0.0, 0.0, 1.0]
    }
}

impl FilterSpace for UnitNormals {
    fn decode(&self, t: [u8; 4]) -> [f32; 4] {
        let [x, y, z] = normal_from_xy(t[0], t[1]);
        [x, y, z, f32::from(t[3]) / 255.0]
    }

    fn resolve(&self, sum: [f32; 4]) -> [f32; 4] {
        let [x, y, z] = normalized([sum[0], sum[1], sum[2]]);
        [x, y, z, sum[3] * 0.25]
    }

    fn encode(&self, v: [f32; 4]) -> [u8; 4] {
        [unorm8(0.5 + 0.5 * v[0]), unorm8(0.5 + 0.5 * v[1]), unorm8(0.5 + 0.5 * v[2]), unorm8(v[3])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_chains_end_at_one_texel_and_average_bytes() {
        let p = Pixels { width: 4, height: 2, rgba: [[0u8, 0, 0, 255], [255, 255, 255, 255]].repeat(4).concat() };
        let chain = mip_chain(&p, TextureEncoding::Linear);
        assert_eq!(chain.iter().map(|l| (l.width, l.height)).collect::<Vec<_>>(), [(4, 2), (2, 1), (1, 1)]);
        assert_eq!(chain[2].rgba[0], 128);
        assert_eq!(level_count(4, 2), 3);
        assert_eq!(level_count(256, 256), 9);
        assert_eq!(level_count(1, 1), 1);
        assert_eq!(level_extent(256, 64, 7), (2, 1));
    }

    #[test]
    fn colour_averages_in_linear_light() {
        // Black and white: half the light is sRGB 188, not the byte average 128.
        let p = Pixels { width: 2, height: 1, rgba: vec![0, 0, 0, 255, 255, 255, 255, 255] };
        let chain = mip_chain(&p, TextureEncoding::Color);
        assert_eq!(&chain[1].rgba, &[188, 188, 188, 255]);
        for byte in 0..=255u8 {
            let c = f32::from(byte) / 255.0;
            assert_eq!(unorm8(linear_to_srgb(srgb_to_linear(c))), byte);
        }
    }

    #[test]
    fn normal_mips_stay_unit_length() {
        // Two normals tilted 45° apart along x: their average is the surface normal, unit length.
        let tilt = unorm8(0.5 + 0.5 * std::f32::consts::FRAC_1_SQRT_2);
        let back = unorm8(0.5 - 0.5 * std::f32::consts::FRAC_1_SQRT_2);
        let p = Pixels { width: 2, height: 1, rgba: vec![tilt, 128, 0, 255, back, 128, 0, 255] };
        let top = &mip_chain(&p, TextureEncoding::Normal)[1].rgba;
        let n = normal_from_xy(top[0], top[1]);
        assert!((n[2] - 1.0).abs() < 1e-3, "{n:?}");
        assert_eq!(top[2], 255, "z is stored for an uncompressed upload");
        // An xy beyond the unit disc is a normal lying in the surface.
        assert_eq!(normal_from_xy(255, 255)[2], 0.0);
        assert_eq!(normal_from_xy(128, 128).map(|c| (c * 100.0).round()), [0.0, 0.0, 100.0]);
    }
}
