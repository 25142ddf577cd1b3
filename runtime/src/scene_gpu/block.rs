//! Block-compressed textures: the one rule that gives a texture its format
//! ([`texture_format`]), which block formats a device can sample ([`BlockSupport`]), and the
//! encoding of a whole mip chain into its levels' bytes ([`encode`]): colour blocks by
//! `texpresso`'s cluster fit, one-channel blocks (BC4, BC5's two halves, BC3's alpha) by
//! [`channel_block`] here, and texpresso's decoder ([`decode_level`]) for the tests and the
//! accuracy study to hold the encoder against.
//!
//! Every level of the chain ([`super::mips`]) is compressed on its own. A level smaller than a
//! 4×4 block (the 2×2 and 1×1 ends of a chain) is one block whose texels outside the level are
//! left out of the fit (masked, in texpresso and in [`channel_block`]); the copy keeps its true
//! extent (`CommandRecorder::copy_buffer_to_image_mip`).

use std::fmt;

use crate::vulkan::{vk, Device};

use super::mips::{level_extent, mip_chain};
use super::{pack_rgbs, Pixels, TextureEncoding};

/// What produced an encoded texture's bytes; part of every cache key of one
/// ([`super::encoded_cache`]). Change it whenever the output would change: another texpresso
/// version or parameters, another mip filter.
pub const ENCODER_ID: &str =
    "texpresso 2.0.2 cluster fit, perceptual weights (BC1, BC3 colour); downpour channel fit 1 (BC3 alpha, BC4, BC5); downpour mips 1";

/// The block formats textures are stored in, where the device samples them.
pub const BLOCK_FORMATS: [vk::Format; 4] = [
    vk::Format::BC1_RGB_SRGB_BLOCK,
    vk::Format::BC3_SRGB_BLOCK,
    vk::Format::BC4_UNORM_BLOCK,
    vk::Format::BC5_UNORM_BLOCK,
];

/// The block formats a device can create, copy into and sample with linear filtering, and
/// why the others are missing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BlockSupport {
    formats: Vec<vk::Format>,
    /// Why some or all of [`BLOCK_FORMATS`] are not used.
    missing: Option<String>,
}

impl BlockSupport {
    pub fn of(device: &Device) -> Self {
        if !device.has_texture_compression_bc() {
            return Self::none("the device has no textureCompressionBC");
        }
        let (formats, lacking): (Vec<_>, Vec<_>) =
            BLOCK_FORMATS.into_iter().partition(|&f| device.supports_texture_format(f));
        let missing = (!lacking.is_empty()).then(|| {
            let names: Vec<_> = lacking.into_iter().map(short_name).collect();
            format!("{} cannot be copied into and sampled with linear filtering here", names.join(", "))
        });
        Self { formats, missing }
    }

    /// No block compression, for `reason`: every texture is stored uncompressed.
    pub fn none(reason: &str) -> Self {
        Self { formats: Vec::new(), missing: Some(reason.to_owned()) }
    }

    /// Every block format (a device known to sample them all, or none needed: CPU-side work).
    pub fn all() -> Self {
        Self { formats: BLOCK_FORMATS.to_vec(), missing: None }
    }

    pub fn allows(&self, format: vk::Format) -> bool {
        self.formats.contains(&format)
    }
}

impl fmt::Display for BlockSupport {
    /// `BC1, BC3, BC4, BC5`, or `none (the device has no textureCompressionBC)`, or the formats
    /// used and why the others are not.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let used = self.formats.iter().map(|&f| short_name(f)).collect::<Vec<_>>().join(", ");
        match (&self.missing, used.is_empty()) {
            (None, _) => f.write_str(&used),
            (Some(why), true) => write!(f, "none ({why}): textures stay uncompressed"),
            (Some(why), false) => write!(f, "{used} ({why}: those stay uncompressed)"),
        }
    }
}

fn short_name(format: vk::Format) -> &'static str {
    match format {
        vk::Format::BC1_RGB_SRGB_BLOCK => "BC1",
        vk::Format::BC3_SRGB_BLOCK => "BC3",
        vk::Format::BC4_UNORM_BLOCK => "BC4",
        vk::Format::BC5_UNORM_BLOCK => "BC5",
        _ => "uncompressed",
    }
}

/// The format of a texture holding `pixels` as `encoding`: the one rule, per kind.
///
/// | encoding | block-compressed | uncompressed |
/// |---|---|---|
/// | `Color` | BC1 sRGB (4 bits a texel); BC3 sRGB (8) where any alpha is below 255 | RGBA8 sRGB |
/// | `Mask` | BC4 (4 bits: r alone, viewed grey) | RGBA8 |
/// | `Normal` | BC5 (8 bits: x and y, z rebuilt by `normal_from_map`) | RGBA8 |
/// | `Linear` | never: every channel is data (rotations, flipbooks, built-ins) | RGBA8 |
/// | `Rgbs` | never: its scale does not survive a block's interpolation | 10-10-10-2 |
///
/// A texture is block-compressed when its kind has a block format, `support` allows it, and
/// both its sides are multiples of 4 (so level 0 is whole blocks: the 1×1 built-ins, and odd
/// sizes, stay uncompressed).
pub fn texture_format(encoding: TextureEncoding, pixels: &Pixels, support: &BlockSupport) -> vk::Format {
    let uncompressed = match encoding {
        TextureEncoding::Color => vk::Format::R8G8B8A8_SRGB,
        TextureEncoding::Linear | TextureEncoding::Mask | TextureEncoding::Normal => vk::Format::R8G8B8A8_UNORM,
        TextureEncoding::Rgbs => vk::Format::A2B10G10R10_UNORM_PACK32,
    };
    let block = match encoding {
        TextureEncoding::Color if pixels.is_opaque() => Some(vk::Format::BC1_RGB_SRGB_BLOCK),
        TextureEncoding::Color => Some(vk::Format::BC3_SRGB_BLOCK),
        TextureEncoding::Mask => Some(vk::Format::BC4_UNORM_BLOCK),
        TextureEncoding::Normal => Some(vk::Format::BC5_UNORM_BLOCK),
        TextureEncoding::Linear | TextureEncoding::Rgbs => None,
    };
    let whole_blocks = pixels.width % 4 == 0 && pixels.height % 4 == 0;
    match block {
        Some(format) if whole_blocks && support.allows(format) => format,
        _ => uncompressed,
    }
}

/// A texture's levels as they are copied to the device.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EncodedTexture {
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    /// Level 0 first: 4×4 blocks for a block format, else texels (RGBA8 or 10-10-10-2 words).
    pub levels: Vec<Vec<u8>>,
}

impl EncodedTexture {
    /// Bytes of every level together.
    pub fn bytes(&self) -> u64 {
        self.levels.iter().map(|l| l.len() as u64).sum()
    }

    /// What the same levels take as RGBA8 texels.
    pub fn rgba8_bytes(&self) -> u64 {
        (0..self.levels.len() as u32)
            .map(|level| {
                let (w, h) = level_extent(self.width, self.height, level);
                u64::from(w) * u64::from(h) * 4
            })
            .sum()
    }

    pub fn is_block_compressed(&self) -> bool {
        codec(self.format).is_some()
    }
}

/// The texpresso codec of a block format.
fn codec(format: vk::Format) -> Option<texpresso::Format> {
    Some(match format {
        vk::Format::BC1_RGB_SRGB_BLOCK | vk::Format::BC1_RGB_UNORM_BLOCK => texpresso::Format::Bc1,
        vk::Format::BC3_SRGB_BLOCK | vk::Format::BC3_UNORM_BLOCK => texpresso::Format::Bc3,
        vk::Format::BC4_UNORM_BLOCK => texpresso::Format::Bc4,
        vk::Format::BC5_UNORM_BLOCK => texpresso::Format::Bc5,
        _ => return None,
    })
}

/// The bytes level (`width`×`height` texels) of a texture of `format` takes.
pub fn level_bytes(format: vk::Format, width: u32, height: u32) -> usize {
    match codec(format) {
        Some(c) => c.compressed_size(width as usize, height as usize),
        None => width as usize * height as usize * 4,
    }
}

/// One level compressed as `codec`, blocks row by row: BC1's colour blocks and BC3's colour
/// halves by texpresso's cluster fit; every one-channel block (BC4, BC3's alpha, each half of
/// BC5) by [`channel_block`], since texpresso 2.0.2 scores its 8-code book with the endpoints
/// of its 6-code one (`codes7[0] = min5` in its `alpha.rs`), which differ wherever a block
/// holds a 0 or a 255: where that book wins, texels near the 0 are read as 0 or the 0 as
/// them, up to 42/255 off on the cobblestones' height map (18 here).
fn compress_level(codec: texpresso::Format, level: &Pixels) -> Vec<u8> {
    let (w, h) = (level.width as usize, level.height as usize);
    let mut out = vec![0u8; codec.compressed_size(w, h)];
    if matches!(codec, texpresso::Format::Bc1 | texpresso::Format::Bc3) {
        codec.compress(&level.rgba, w, h, texpresso::Params::default(), &mut out);
    }
    let block_size = codec.block_size();
    for (i, (texels, mask)) in blocks(level).enumerate() {
        let block = &mut out[i * block_size..(i + 1) * block_size];
        match codec {
            texpresso::Format::Bc3 => block[..8].copy_from_slice(&channel_block(&texels, 3, mask)),
            texpresso::Format::Bc4 => block.copy_from_slice(&channel_block(&texels, 0, mask)),
            texpresso::Format::Bc5 => {
                block[..8].copy_from_slice(&channel_block(&texels, 0, mask));
                block[8..].copy_from_slice(&channel_block(&texels, 1, mask));
            }
            texpresso::Format::Bc1 | texpresso::Format::Bc2 => {}
        }
    }
    out
}

/// The 4×4 blocks of `level`, row by row, each with the mask of its texels inside the level.
fn blocks(level: &Pixels) -> impl Iterator<Item = ([[u8; 4]; 16], u32)> + '_ {
    let (bw, bh) = (level.width.div_ceil(4), level.height.div_ceil(4));
    (0..bh * bw).map(move |b| {
        let (bx, by) = (b % bw, b / bw);
        let mut texels = [[0u8; 4]; 16];
        let mut mask = 0u32;
        for (i, texel) in texels.iter_mut().enumerate() {
            let (x, y) = (4 * bx + i as u32 % 4, 4 * by + i as u32 / 4);
            if x < level.width && y < level.height {
                let at = ((y * level.width + x) * 4) as usize;
                texel.copy_from_slice(&level.rgba[at..at + 4]);
                mask |= 1 << i;
            }
        }
        (texels, mask)
    })
}

/// One BC4 block of channel `c` of `texels`, those outside `mask` left out of the fit: the
/// better (least squared error) of the two codebooks, each spanning its texels' extremes. The
/// 8-value one (`a0 > a1`: the ends and six steps between) puts every texel within
/// (max − min) / 14 of a code; the 6-value one (`a0 ≤ a1`: the ends of the texels other than 0
/// and 255, four steps between, and exact 0 and 255) wins where a block mixes exact 0s or 255s
/// with values between. Codes are scored as the sampler reads them, unrounded.
pub fn channel_block(texels: &[[u8; 4]; 16], c: usize, mask: u32) -> [u8; 8] {
    let values: Vec<(usize, u8)> = (0..16).filter(|i| mask & (1 << i) != 0).map(|i| (i, texels[i][c])).collect();
    let (lo, hi) = values.iter().fold((255u8, 0u8), |(lo, hi), &(_, v)| (lo.min(v), hi.max(v)));
    let inner = values.iter().filter(|(_, v)| *v != 0 && *v != 255);
    let (lo6, hi6) = inner.fold((255u8, 0u8), |(lo, hi), &(_, v)| (lo.min(v), hi.max(v)));
    let (lo6, hi6) = if lo6 > hi6 { (lo.min(hi), lo.min(hi)) } else { (lo6, hi6) };
    let mut candidates = vec![(lo6, hi6)];
    if hi > lo {
        candidates.push((hi, lo));
    }
    let mut best: Option<(f32, [u8; 8])> = None;
    for (a0, a1) in candidates {
        let codes = channel_codes(a0, a1);
        let mut indices = [0u8; 16];
        let mut error = 0.0f32;
        for &(i, v) in &values {
            let (index, e) = codes
                .iter()
                .enumerate()
                .map(|(k, &code)| (k, (code - f32::from(v)).powi(2)))
                .fold((0, f32::INFINITY), |best, (k, e)| if e < best.1 { (k, e) } else { best });
            indices[i] = index as u8;
            error += e;
        }
        if best.as_ref().is_none_or(|(e, _)| error < *e) {
            let bits = indices.iter().enumerate().fold(0u64, |bits, (i, &k)| bits | u64::from(k) << (3 * i));
            let mut block = [a0, a1, 0, 0, 0, 0, 0, 0];
            block[2..].copy_from_slice(&bits.to_le_bytes()[..6]);
            best = Some((error, block));
        }
    }
    best.map_or([0; 8], |(_, block)| block)
}

/// The eight codes of a BC4 block with endpoints `a0`, `a1`, in 0..255, unrounded.
fn channel_codes(a0: u8, a1: u8) -> [f32; 8] {
    let (a0, a1) = (f32::from(a0), f32::from(a1));
    let mut codes = [a0, a1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    if a0 > a1 {
        for i in 1..7 {
            codes[1 + i] = ((7 - i) as f32 * a0 + i as f32 * a1) / 7.0;
        }
    } else {
        for i in 1..5 {
            codes[1 + i] = ((5 - i) as f32 * a0 + i as f32 * a1) / 5.0;
        }
        codes[7] = 255.0;
    }
    codes
}

/// The mip chain of `pixels` for `encoding` ([`mip_chain`]), each level stored as `format`
/// (which [`texture_format`] gave): compressed block by block, packed as RGBS words, or the
/// texels as they are. RGBS lightmaps keep one level (their texels do not filter into valid
/// RGBS texels).
pub fn encode(pixels: &Pixels, encoding: TextureEncoding, format: vk::Format) -> EncodedTexture {
    let levels = if encoding == TextureEncoding::Rgbs {
        vec![pack_rgbs(&pixels.rgba)]
    } else {
        mip_chain(pixels, encoding)
            .into_iter()
            .map(|level| match codec(format) {
                Some(c) => compress_level(c, &level),
                None => level.rgba,
            })
            .collect()
    };
    EncodedTexture { format, width: pixels.width, height: pixels.height, levels }
}

/// RGBA8 texels of a block-compressed level, decoded by texpresso as a sampler reads them: BC4
/// grey (r in r, g and b), BC5 with x and y in r and g (b 0), BC1's alpha as its 3-colour mode
/// says (`BC1_RGB` formats read 1). `None` when `format` is not a block format or `bytes` is
/// not the size of such a level.
pub fn decode_level(format: vk::Format, bytes: &[u8], width: u32, height: u32) -> Option<Vec<u8>> {
    let c = codec(format)?;
    let (w, h) = (width as usize, height as usize);
    if bytes.len() != c.compressed_size(w, h) {
        return None;
    }
    let mut rgba = vec![0u8; w * h * 4];
    c.decompress(bytes, w, h, &mut rgba);
    Some(rgba)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixels(width: u32, height: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> Pixels {
        let rgba = (0..width * height).flat_map(|i| texel(i % width, i / width)).collect();
        Pixels { width, height, rgba }
    }

    #[test]
    fn the_rule_compresses_what_it_can_and_keeps_the_rest() {
        let all = BlockSupport::all();
        let opaque = pixels(8, 8, |x, _| [x as u8 * 30, 0, 0, 255]);
        let translucent = pixels(8, 8, |x, _| [0, 0, 0, x as u8 * 30]);
        let fmt = |e, p: &Pixels, s: &BlockSupport| texture_format(e, p, s);
        assert_eq!(fmt(TextureEncoding::Color, &opaque, &all), vk::Format::BC1_RGB_SRGB_BLOCK);
        assert_eq!(fmt(TextureEncoding::Color, &translucent, &all), vk::Format::BC3_SRGB_BLOCK);
        assert_eq!(fmt(TextureEncoding::Mask, &opaque, &all), vk::Format::BC4_UNORM_BLOCK);
        assert_eq!(fmt(TextureEncoding::Normal, &opaque, &all), vk::Format::BC5_UNORM_BLOCK);
        assert_eq!(fmt(TextureEncoding::Linear, &opaque, &all), vk::Format::R8G8B8A8_UNORM);
        assert_eq!(fmt(TextureEncoding::Rgbs, &opaque, &all), vk::Format::A2B10G10R10_UNORM_PACK32);
        // Not whole blocks, or not sampled here: uncompressed, sRGB kept for colour.
        let odd = pixels(6, 8, |_, _| [0, 0, 0, 255]);
        assert_eq!(fmt(TextureEncoding::Color, &odd, &all), vk::Format::R8G8B8A8_SRGB);
        let none = BlockSupport::none("a test");
        assert_eq!(fmt(TextureEncoding::Color, &opaque, &none), vk::Format::R8G8B8A8_SRGB);
        assert_eq!(fmt(TextureEncoding::Normal, &opaque, &none), vk::Format::R8G8B8A8_UNORM);
        assert_eq!(all.to_string(), "BC1, BC3, BC4, BC5");
        assert_eq!(none.to_string(), "none (a test): textures stay uncompressed");
    }

    #[test]
    fn every_level_is_whole_blocks_down_to_one_texel() {
        let p = pixels(16, 8, |x, y| [(x * 16) as u8, (y * 32) as u8, 0, 255]);
        let t = encode(&p, TextureEncoding::Normal, vk::Format::BC5_UNORM_BLOCK);
        // 16×8, 8×4, 4×2, 2×1, 1×1: 8, 2, 1, 1, 1 blocks of 16 bytes.
        assert_eq!(t.levels.iter().map(Vec::len).collect::<Vec<_>>(), [128, 32, 16, 16, 16]);
        assert_eq!(t.rgba8_bytes(), 4 * (128 + 32 + 8 + 2 + 1));
        for (level, bytes) in t.levels.iter().enumerate() {
            let (w, h) = level_extent(16, 8, level as u32);
            assert_eq!(level_bytes(t.format, w, h), bytes.len());
            assert_eq!(decode_level(t.format, bytes, w, h).map(|d| d.len()), Some((w * h * 4) as usize));
        }
        assert_eq!(decode_level(t.format, &t.levels[0][1..], 16, 8), None);
        let flat = encode(&p, TextureEncoding::Linear, vk::Format::R8G8B8A8_UNORM);
        assert_eq!(flat.bytes(), flat.rgba8_bytes());
        assert!(!flat.is_block_compressed() && t.is_block_compressed());
    }

    #[test]
    fn one_channel_blocks_keep_every_texel_near_a_code() {
        // A block of the cobblestones' height map (`cobble_height.png`): a gap (0) beside a
        // crown (213). texpresso 2.0.2's fit reads its 29 as 0 and its 0 as 30; here every
        // texel is within a fourteenth of the range (the 8-code book's half step) and rounding.
        let cobbles = [0u8, 52, 122, 160, 29, 115, 154, 180, 108, 152, 178, 197, 145, 178, 199, 213];
        let ramp: [u8; 16] = std::array::from_fn(|i| 40 + (i as u8) * 5);
        let with_white: [u8; 16] = std::array::from_fn(|i| if i == 5 { 255 } else { 100 + (i as u8) * 8 });
        for (values, bound) in
            [(cobbles, 213.0 / 14.0 + 1.0), (ramp, 75.0 / 14.0 + 1.0), (with_white, 155.0 / 10.0 + 1.0)]
        {
            let texels = values.map(|v| [v, 0, 0, 255]);
            let back = texpresso::Format::Bc4.decompress_block(&channel_block(&texels, 0, 0xffff));
            for (v, b) in values.iter().zip(back) {
                assert!(f32::from(v.abs_diff(b[0])) <= bound, "{values:?}: {v} read as {} (bound {bound})", b[0]);
            }
        }
        // A partial block fits the texels inside the mask alone.
        let mut texels = [[200u8, 0, 0, 255]; 16];
        texels[0][0] = 10;
        let block = channel_block(&texels, 0, 0b10);
        assert_eq!(texpresso::Format::Bc4.decompress_block(&block)[1][0], 200);
    }

    #[test]
    fn a_flat_block_decodes_to_itself() {
        // Uniform blocks are exact in every format: the endpoints are the value.
        let grey = pixels(4, 4, |_, _| [90, 90, 90, 255]);
        for (encoding, format) in [
            (TextureEncoding::Color, vk::Format::BC1_RGB_SRGB_BLOCK),
            (TextureEncoding::Mask, vk::Format::BC4_UNORM_BLOCK),
            (TextureEncoding::Normal, vk::Format::BC5_UNORM_BLOCK),
        ] {
            let t = encode(&grey, encoding, format);
            let back = decode_level(format, &t.levels[0], 4, 4).unwrap_or_default();
            assert!(back.chunks_exact(4).all(|t| (t[0] as i32 - 90).abs() <= 1), "{format:?}: {back:?}");
        }
    }
}
