//! The HDR target's encoding against banding (issue 12): what the scene's radiance loses on
//! its way through the HDR target (`hdr` of `materials/street/street.effect.toml`, radiance
//! over the range `frame.hdr.y` = 4), the tone map's default spline and the 8-bit sRGB display,
//! on a smooth ramp of radiance, in f64 with each format's rounding.
//!
//! The metric is the one the issue names: along a ramp where the radiance changes at every
//! pixel, the *widest run of equal 8-bit display values*, against the run the display's own
//! 8 bits leave when the radiance reaches it exactly. A format that adds no banding of its own
//! has the same widest run as the exact pipeline; one that quantises coarser than the display
//! near black widens the runs there (the flat bands of a dark sky or wall), and jumps several
//! display codes at once at each of its steps. Also measured: the largest jump between
//! neighbouring pixels, and the darkest radiance that shows as anything but black.
//!
//! The dither at the tone map (the `dither` axis of `tonemap.toml`, `dither_srgb8` of
//! `hdr.glsl`: triangular noise one step of the stored 8-bit sRGB code wide) cannot mend a format's steps, which are wider than the noise; with a fine format
//! it turns the display's own 8-bit runs into noise whose mean is the exact value, measured
//! here as the error of the mean over [`DITHER_FRAMES`] noise values (the tone map's noise is
//! fixed per pixel: the mean is over the neighbourhood a smooth region spreads it across).
//!
//! Not modelled: colour (a grey ramp: the luminance and per-channel curves agree on grey),
//! exposure, the glow added before the tone map, and filtering of the target.

use super::tonemap::{self, srgb};

/// The HDR target's range: stored values are radiance over this (`frame.hdr.y`).
pub const HDR_RANGE: f64 = 4.0;
/// The ramp: radiance from 0 to this, the dark part of the frame (night sky, walls in shadow,
/// the street away from the lamps: the corner's ambient is 0.03 to 0.05), over [`RAMP_PIXELS`]
/// pixels; the display shows it as codes 0 to 76.
pub const RAMP_TOP: f64 = 0.0625;
pub const RAMP_PIXELS: usize = 1920;
/// Noise values (pixels of a smooth region) the dither's mean is taken over.
pub const DITHER_FRAMES: u32 = 64;

/// A format the HDR target could have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// 10-bit UNORM channels (`rgb10a2`, before this study), 4 bytes a pixel.
    Unorm10,
    /// 8-bit UNORM channels (`rgba8`), for comparison.
    Unorm8,
    /// Half floats (`rgba16f`, the choice), 8 bytes a pixel.
    Half,
    /// 11-bit floats with 6 mantissa bits (the green channel of `b10g11r11_ufloat`), 4 bytes a
    /// pixel, no alpha for the glow amount: for comparison.
    Float11,
}

impl Format {
    pub const ALL: [Format; 4] = [Format::Unorm8, Format::Unorm10, Format::Float11, Format::Half];

    pub fn name(self) -> &'static str {
        match self {
            Format::Unorm8 => "rgba8 (8-bit UNORM)",
            Format::Unorm10 => "rgb10a2 (10-bit UNORM)",
            Format::Float11 => "b10g11r11 (11-bit float)",
            Format::Half => "rgba16f (half float)",
        }
    }

    pub fn bytes_per_pixel(self) -> u32 {
        match self {
            Format::Half => 8,
            _ => 4,
        }
    }

    /// `v` (in [0, ∞)) as the format stores it.
    pub fn store(self, v: f64) -> f64 {
        let v = v.max(0.0);
        match self {
            Format::Unorm8 => (v.min(1.0) * 255.0).round() / 255.0,
            Format::Unorm10 => (v.min(1.0) * 1023.0).round() / 1023.0,
            Format::Half => float(v, 10, -14, 65504.0),
            Format::Float11 => float(v, 6, -14, 65024.0),
        }
    }
}

/// `v` rounded to a float of `mantissa` bits, smallest normal exponent `min_exp` (subnormals
/// below it), clamped at `max`.
fn float(v: f64, mantissa: i32, min_exp: i32, max: f64) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    let e = (v.log2().floor() as i32).max(min_exp);
    let step = 2f64.powi(e - mantissa);
    ((v / step).round() * step).min(max)
}

/// The 8-bit display code of a radiance, through the target (`None`: exact) and the tone map.
pub fn display(radiance: f64, format: Option<Format>) -> u8 {
    let stored = match format {
        Some(f) => f.store(radiance / HDR_RANGE) * HDR_RANGE,
        None => radiance,
    };
    let y = tonemap::spline(&tonemap::DEFAULT_X, &tonemap::DEFAULT_Y, stored);
    (srgb(y) * 255.0).round() as u8
}

/// A format's banding on the ramp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Banding {
    /// The widest run of equal display codes, pixels.
    pub widest_run: usize,
    /// The largest difference of display codes between neighbouring pixels.
    pub largest_jump: u8,
    /// Distinct display codes along the ramp.
    pub levels: usize,
    /// The darkest radiance that displays as code 1 or more (a search to 1e-6 relative).
    pub darkest_shown: f64,
}

/// The radiance of pixel `i` of the ramp: from 0 at the first to [`RAMP_TOP`] at the last.
pub fn ramp(i: usize) -> f64 {
    RAMP_TOP * i as f64 / (RAMP_PIXELS - 1) as f64
}

/// The banding of `format` (`None`: the exact pipeline, the 8-bit display's own).
pub fn banding(format: Option<Format>) -> Banding {
    let codes: Vec<u8> = (0..RAMP_PIXELS).map(|i| display(ramp(i), format)).collect();
    let (mut widest, mut run, mut jump) = (1, 1, 0u8);
    for w in codes.windows(2) {
        run = if w[1] == w[0] { run + 1 } else { 1 };
        widest = widest.max(run);
        jump = jump.max(w[1].abs_diff(w[0]));
    }
    let mut levels = codes.clone();
    levels.dedup();
    // The display is monotone in radiance: bisect for its first non-zero code.
    let (mut lo, mut hi) = (0.0f64, RAMP_TOP);
    while hi - lo > 1e-6 * hi {
        let mid = 0.5 * (lo + hi);
        if display(mid, format) > 0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Banding { widest_run: widest, largest_jump: jump, levels: levels.len(), darkest_shown: hi }
}

/// The dither's effect with `format`: the mean over the ramp of |mean over frames of the
/// dithered display − the exact display value (unrounded)|, in 8-bit codes, without and with
/// the dither. The noise is the tone map's: the sum of two uniform numbers minus one, over 255.
pub fn dither_error(format: Format) -> (f64, f64) {
    let (mut plain, mut dithered) = (0.0, 0.0);
    for i in 0..RAMP_PIXELS {
        let r = ramp(i);
        let exact = srgb(tonemap::spline(&tonemap::DEFAULT_X, &tonemap::DEFAULT_Y, r)) * 255.0;
        let stored = format.store(r / HDR_RANGE) * HDR_RANGE;
        let y = tonemap::spline(&tonemap::DEFAULT_X, &tonemap::DEFAULT_Y, stored);
        plain += ((srgb(y) * 255.0).round() - exact).abs();
        let mut sum = 0.0;
        for f in 0..DITHER_FRAMES {
            // A counter-based pair of uniforms per (pixel, frame), like the shader's hash.
            let u = |k: u64| {
                let mut h = (i as u64) << 32 ^ u64::from(f) << 8 ^ k;
                h = (h ^ (h >> 33)).wrapping_mul(0xff51_afd7_ed55_8ccd);
                h = (h ^ (h >> 33)).wrapping_mul(0xc4ce_b9fe_1a85_ec53);
                ((h ^ (h >> 33)) >> 11) as f64 / (1u64 << 53) as f64
            };
            let noise = u(1) + u(2) - 1.0;
            // `dither_srgb8`: the noise is one step of the stored sRGB code.
            sum += (srgb(y) * 255.0 + noise).round().clamp(0.0, 255.0);
        }
        dithered += (sum / f64::from(DITHER_FRAMES) - exact).abs();
    }
    (plain / RAMP_PIXELS as f64, dithered / RAMP_PIXELS as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_add_no_banding_and_ten_bit_unorm_does() {
        let exact = banding(None);
        let half = banding(Some(Format::Half));
        let ten = banding(Some(Format::Unorm10));
        assert!(half.widest_run <= exact.widest_run + 1, "{half:?} against {exact:?}");
        assert!(half.largest_jump <= exact.largest_jump + 1, "{half:?} against {exact:?}");
        assert!(ten.widest_run >= 2 * exact.widest_run, "{ten:?} against {exact:?}");
        assert!(ten.largest_jump >= 4, "{ten:?}");
        // Near black: the 10-bit target's first step is 4/1023 of radiance.
        assert!(half.darkest_shown < 0.25 * ten.darkest_shown, "{half:?} {ten:?}");
        assert!((ten.darkest_shown - 0.5 * HDR_RANGE / 1023.0).abs() < 1e-3, "{ten:?}");
    }

    #[test]
    fn the_formats_round_as_their_bits_say() {
        assert_eq!(Format::Half.store(1.0), 1.0);
        assert_eq!(Format::Half.store(1.0 + 1.0 / 2048.0 * 0.9), 1.0);
        assert_eq!(Format::Half.store(2f64.powi(-24)), 2f64.powi(-24));
        assert_eq!(Format::Half.store(1e6), 65504.0);
        assert_eq!(Format::Unorm10.store(0.5 / 1023.0 * 0.99), 0.0);
        assert_eq!(Format::Float11.store(1.0 + 1.0 / 64.0), 1.0 + 1.0 / 64.0);
    }

    #[test]
    fn the_dither_makes_the_mean_exact_with_a_fine_target_only() {
        let (plain, dithered) = dither_error(Format::Half);
        assert!(dithered < 0.5 * plain, "half: {plain} plain, {dithered} dithered");
        let (plain10, dithered10) = dither_error(Format::Unorm10);
        assert!(dithered10 > 2.0 * dithered, "10-bit: {plain10} plain, {dithered10} dithered");
    }
}
