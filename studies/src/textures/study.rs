//! Block compression against RGBA8, per texture: the runtime's own encoder
//! (`downpour_runtime::scene_gpu::block::encode`, the format the rule gives the texture's kind
//! on a device that samples every BC format) decoded by texpresso's decoder
//! (`block::decode_level`), against the RGBA8 texels of the same mip chain.
//!
//! The error is taken over level 0 (the level the screen magnifies, and the largest share of
//! the texels) and, as a check that the small levels hold up, over every level of 4×4 texels
//! or more pooled:
//!
//! - colour: PSNR = 10 log₁₀(255² / MSE) over r, g and b in their stored (sRGB) values, and
//!   the largest error of any channel;
//! - mask: the same over r alone;
//! - normal map: the angle between the unit normals the RGBA8 and the decoded texel give,
//!   both rebuilt from x and y as `normal_from_map` does (`mips::normal_from_xy`): its mean
//!   and 99th percentile, in degrees.
//!
//! Memory is the levels' bytes (`EncodedTexture::bytes`, the 2×2 and 1×1 levels padded to a
//! block) against the same levels as RGBA8; the encode time, the mip chain and its
//! compression (texpresso's rows of blocks on rayon's threads), is the fastest of a few runs.

use std::time::Instant;

use downpour_runtime::scene_gpu::block::{self, BlockSupport, EncodedTexture};
use downpour_runtime::scene_gpu::mips::{level_extent, mip_chain, normal_from_xy};
use downpour_runtime::scene_gpu::{texture_format, TextureEncoding};
use downpour_runtime::vulkan::vk;

use super::images::{Kind, Sample};

/// Timed encodes of each texture; the fastest is reported.
pub const REPEATS: usize = 3;

/// One texture's row.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureRow {
    pub name: String,
    pub kind: Kind,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    /// Level 0's error.
    pub level0: Error,
    /// Every level of 4×4 texels or more, pooled.
    pub chain: Error,
    /// Bits a texel of the format takes.
    pub bits_per_texel: f64,
    /// Bytes of every level, compressed, and as RGBA8.
    pub bytes: u64,
    pub rgba8_bytes: u64,
    /// Milliseconds to build the mip chain and compress it (the fastest of [`REPEATS`]).
    pub encode_ms: f64,
}

/// The error of some texels, as its kind measures it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Error {
    /// Colour and masks: PSNR in dB (infinite when exact).
    pub psnr_db: f64,
    /// Colour and masks: the largest error of a channel, in 1/255.
    pub max_error: u8,
    /// Normal maps: the mean and 99th-percentile angle, degrees.
    pub mean_deg: f64,
    pub p99_deg: f64,
}

fn encoding(kind: Kind) -> TextureEncoding {
    match kind {
        Kind::Colour => TextureEncoding::Color,
        Kind::Mask => TextureEncoding::Mask,
        Kind::Normal => TextureEncoding::Normal,
    }
}

/// The row of `sample`.
pub fn study(sample: &Sample) -> TextureRow {
    let encoding = encoding(sample.kind);
    let format = texture_format(encoding, &sample.pixels, &BlockSupport::all());
    let mut encode_ms = f64::INFINITY;
    let mut encoded = None;
    for _ in 0..REPEATS.max(1) {
        let started = Instant::now();
        let texture = block::encode(&sample.pixels, encoding, format);
        encode_ms = encode_ms.min(started.elapsed().as_secs_f64() * 1e3);
        encoded = Some(texture);
    }
    let texture = encoded.unwrap_or_else(|| block::encode(&sample.pixels, encoding, format));
    let reference = mip_chain(&sample.pixels, encoding);
    let decoded = decode(&texture);
    let pairs: Vec<(&[u8], &[u8])> = reference.iter().zip(&decoded).map(|(r, d)| (&r.rgba[..], &d[..])).collect();
    let chain: Vec<(&[u8], &[u8])> =
        reference.iter().zip(&pairs).filter(|(r, _)| r.width >= 4 && r.height >= 4).map(|(_, &p)| p).collect();
    let (w, h) = (sample.pixels.width, sample.pixels.height);
    TextureRow {
        name: sample.name.clone(),
        kind: sample.kind,
        format,
        width: w,
        height: h,
        level0: error(sample.kind, &pairs[..1]),
        chain: error(sample.kind, &chain),
        bits_per_texel: 8.0 * block::level_bytes(format, w, h) as f64 / (f64::from(w) * f64::from(h)),
        bytes: texture.bytes(),
        rgba8_bytes: texture.rgba8_bytes(),
        encode_ms,
    }
}

/// Every level's RGBA8 texels as the device samples them: decoded by texpresso where the
/// level is block-compressed.
pub fn decode(texture: &EncodedTexture) -> Vec<Vec<u8>> {
    texture
        .levels
        .iter()
        .enumerate()
        .map(|(level, bytes)| {
            let (w, h) = level_extent(texture.width, texture.height, level as u32);
            block::decode_level(texture.format, bytes, w, h).unwrap_or_else(|| bytes.clone())
        })
        .collect()
}

/// The error of decoded texels against reference ones (`(reference, decoded)` RGBA8 pairs).
pub fn error(kind: Kind, pairs: &[(&[u8], &[u8])]) -> Error {
    let texels = || pairs.iter().flat_map(|(r, d)| r.chunks_exact(4).zip(d.chunks_exact(4)));
    match kind {
        Kind::Colour | Kind::Mask => {
            let channels = if kind == Kind::Colour { 3 } else { 1 };
            let (mut sum, mut count, mut max) = (0.0f64, 0usize, 0u8);
            for (r, d) in texels() {
                for c in 0..channels {
                    let e = r[c].abs_diff(d[c]);
                    sum += f64::from(e) * f64::from(e);
                    max = max.max(e);
                    count += 1;
                }
            }
            let mse = sum / count.max(1) as f64;
            Error { psnr_db: 10.0 * (255.0f64 * 255.0 / mse).log10(), max_error: max, ..Error::default() }
        }
        Kind::Normal => {
            let mut angles: Vec<f64> = texels()
                .map(|(r, d)| {
                    let [a, b] = [normal_from_xy(r[0], r[1]), normal_from_xy(d[0], d[1])].map(|n| n.map(f64::from));
                    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
                    let cos = dot(a, b) / (dot(a, a) * dot(b, b)).sqrt();
                    cos.clamp(-1.0, 1.0).acos().to_degrees()
                })
                .collect();
            angles.sort_by(f64::total_cmp);
            let mean = angles.iter().sum::<f64>() / angles.len().max(1) as f64;
            let p99 = angles.get((angles.len() * 99 / 100).min(angles.len().saturating_sub(1))).copied().unwrap_or(0.0);
            Error { mean_deg: mean, p99_deg: p99, ..Error::default() }
        }
    }
}
