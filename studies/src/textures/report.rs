//! The textures section of `downpour report accuracy`: block compression against RGBA8 for
//! the generated images and the library's street textures ([`rows`], which the tests call
//! too), one row per texture, written by [`write_section`]. CPU only.

use std::fmt::Write as _;
use std::path::Path;

use super::images::{self, Kind};
use super::study::{self, TextureRow, REPEATS};
use crate::report::sci;

/// Where the library's textures are, under the repository.
pub const LIBRARY_TEXTURES: &str = "materials/street/textures";

/// The stated error of each kind: what the tests hold every generated image to, and what the
/// report quotes.
pub mod bounds {
    /// BC1's level 0, and the chain, of a colour texture: PSNR over r, g, b at least this, dB.
    pub const COLOUR_PSNR_DB: f64 = 30.0;
    /// BC4 of a mask: PSNR at least this, dB.
    pub const MASK_PSNR_DB: f64 = 33.0;
    /// BC4: no texel off by more than this, in 1/255. Either codebook spans its texels'
    /// extremes, so a texel is within half a step of a code: (max − min) / 14 with eight codes,
    /// at most 255 / 10 with six and exact 0 and 255; plus half a level for the encoder's
    /// rounding of the block's values and one for texpresso's decoder, which rounds the codes
    /// down (a sampler does not).
    pub const MASK_MAX_ERROR: u8 = 27;
    /// BC5 of a normal map: the mean angle at most this, degrees.
    pub const NORMAL_MEAN_DEG: f64 = 2.0;
    /// BC5: the 99th percentile angle at most this, degrees.
    pub const NORMAL_P99_DEG: f64 = 8.0;
}

/// The rows of the generated images, then of the library textures under `root` (if any).
pub fn rows(root: &Path) -> Vec<TextureRow> {
    let samples = images::generated().into_iter().chain(images::library(&root.join(LIBRARY_TEXTURES)));
    samples.map(|s| study::study(&s)).collect()
}

/// Runs the study over the repository at `root` and appends its section to `md`.
pub fn write_section(md: &mut String, root: &Path, command: &str) {
    let rows = rows(root);
    // rayon's global pool, which texpresso's rows run on, has a thread a core.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let _ = writeln!(md, "## Textures: block compression against RGBA8\n");
    let _ = writeln!(
        md,
        "Textures are stored block-compressed where the device samples BC formats (the rule: `texture_format` in \
         `runtime/src/scene_gpu/block.rs`, the kind from the binding's name in `texture_encoding` of \
         `runtime/src/render/setup.rs`): colour as BC1 sRGB (BC3 with alpha), masks as BC4, normal maps as BC5 \
         (x and y; `normal_from_map` rebuilds z), each level of the mip chain compressed on its own, colour blocks by \
         texpresso's cluster fit (perceptual weights), one-channel blocks by the runtime's own fit \
         (`channel_block`: texpresso 2.0.2 misfits blocks holding a 0 or a 255), after the chain is filtered for what it holds (colour in linear light, \
         normals renormalised). Each texture here is encoded by the runtime's own encoder, decoded by texpresso's \
         decoder, and held against the RGBA8 texels of the same mip chain (`studies/src/textures/study.rs`). \
         Colour: PSNR over r, g, b in their stored sRGB values and the largest error of a channel, in 1/255; \
         masks: the same over r; normal maps: the angle between the normals the two texels give (z rebuilt from \
         x and y, as the shader does), mean and 99th percentile, in degrees. Level 0 first, then every level of \
         4×4 texels or more pooled (the chain). The generated images are a brick wall's colour, a puddle mask \
         with hard shores and a normal map of bevelled bricks over bumps, 256² \
         (`studies/src/textures/images.rs`); the library's are `{LIBRARY_TEXTURES}/*.png`, their kind from their \
         names. Bytes: every level, the 2×2 and 1×1 levels padded to one block, against the same levels as \
         RGBA8. Encode: the mip chain and its compression (texpresso's rows of blocks spread over rayon's threads, one a core: {threads} here), the fastest of {REPEATS} runs, in ms. \
         The tests hold every texture here to: colour PSNR ≥ {} dB; masks PSNR ≥ {} dB and every texel within \
         {}/255; normal maps a mean angle ≤ {}° and a 99th percentile ≤ {}°. Reproduce: `{command}`.\n",
        bounds::COLOUR_PSNR_DB,
        bounds::MASK_PSNR_DB,
        bounds::MASK_MAX_ERROR,
        bounds::NORMAL_MEAN_DEG,
        bounds::NORMAL_P99_DEG,
    );
    let _ = writeln!(
        md,
        "| texture | kind | format | bits/texel | level 0 | chain | KiB with mips | KiB as RGBA8 | encode ms |\n\
         |---|---|---|---:|---|---|---:|---:|---:|"
    );
    let kib = |b: u64| b as f64 / 1024.0;
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} |",
            r.name,
            r.kind.name(),
            format_name(r),
            r.bits_per_texel,
            error_text(r.kind, &r.level0),
            error_text(r.kind, &r.chain),
            kib(r.bytes),
            kib(r.rgba8_bytes),
            r.encode_ms,
        );
    }
    let (bytes, rgba8): (u64, u64) = rows.iter().fold((0, 0), |(b, r), row| (b + row.bytes, r + row.rgba8_bytes));
    let _ = writeln!(
        md,
        "\nTogether: {:.0} KiB against {:.0} KiB as RGBA8, {:.1}× less; encoding them all took {:.0} ms.\n",
        kib(bytes),
        kib(rgba8),
        rgba8 as f64 / bytes.max(1) as f64,
        rows.iter().map(|r| r.encode_ms).sum::<f64>(),
    );
}

fn format_name(row: &TextureRow) -> String {
    format!("{:?}", row.format).trim_end_matches("_BLOCK").replace('_', " ")
}

fn error_text(kind: Kind, e: &study::Error) -> String {
    match kind {
        Kind::Colour | Kind::Mask if e.psnr_db.is_finite() => {
            format!("{:.1} dB, max {}/255", e.psnr_db, e.max_error)
        }
        Kind::Colour | Kind::Mask => "exact".to_owned(),
        Kind::Normal => format!("{}° mean, {}° p99", sci_or_fixed(e.mean_deg), sci_or_fixed(e.p99_deg)),
    }
}

/// Degrees to two decimals, in scientific notation below 0.01.
fn sci_or_fixed(v: f64) -> String {
    if v != 0.0 && v.abs() < 0.01 {
        sci(v)
    } else {
        format!("{v:.2}")
    }
}
