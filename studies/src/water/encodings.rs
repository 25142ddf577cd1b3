//! Rust mirrors of the HDR encodings of `includes/hdr.glsl` and the fog factors of
//! `includes/fog.glsl`, with the texel quantisation of the formats that store them, for the
//! accuracy report. They live beside the ripple numerics because the report that needs them
//! does; they know nothing of water.
//!
//! - RGBS: 10-10-10-2 UNORM texel, alpha picks one of four scales in `[1, range]`.
//! - RGBM: 8-8-8-8 UNORM texel, `rgb · a · range`.
//! - RGB9E5: Vulkan's `E5B9G9R9_UFLOAT_PACK32`, shared 5-bit exponent, 9-bit mantissas.
//! - Half: `R16G16B16A16_SFLOAT`, round to nearest even.

/// An HDR encoding and the bytes its texel takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HdrEncoding {
    Rgbs,
    Rgbm,
    Rgb9e5,
    Half,
}

impl HdrEncoding {
    pub const ALL: [HdrEncoding; 4] = [Self::Rgbs, Self::Rgbm, Self::Rgb9e5, Self::Half];

    pub fn name(self) -> &'static str {
        match self {
            Self::Rgbs => "RGBS (10-10-10-2)",
            Self::Rgbm => "RGBM (8-8-8-8)",
            Self::Rgb9e5 => "RGB9E5",
            Self::Half => "half float (RGBA16F)",
        }
    }

    pub fn bytes_per_texel(self) -> u32 {
        match self {
            Self::Half => 8,
            _ => 4,
        }
    }

    /// `c` through the encoder, the texel's quantisation and the decoder; `range` is the RGBS and
    /// RGBM range (ignored by the float formats).
    pub fn round_trip(self, c: [f32; 3], range: f32) -> [f32; 3] {
        match self {
            Self::Rgbs => {
                let t = rgbs_encode(c, range);
                let q = [unorm(t[0], 10), unorm(t[1], 10), unorm(t[2], 10), unorm(t[3], 2)];
                rgbs_decode(q, range)
            }
            Self::Rgbm => {
                let t = rgbm_encode(c, range);
                rgbm_decode(t.map(|v| unorm(v, 8)), range)
            }
            Self::Rgb9e5 => rgb9e5_decode(rgb9e5_encode(c)),
            Self::Half => c.map(|v| half_to_f32(f32_to_half(v))),
        }
    }
}

fn sanitize(v: f32) -> f32 {
    if v.is_finite() {
        v.max(0.0)
    } else if v == f32::INFINITY {
        f32::MAX
    } else {
        0.0
    }
}

fn saturate(v: f32) -> f32 {
    v.clamp(0.0, 1.0)
}

/// Quantises a UNORM value to `bits`.
fn unorm(v: f32, bits: u32) -> f32 {
    let max = ((1u32 << bits) - 1) as f32;
    (saturate(v) * max).round() / max
}

const RGBS_ALPHA_STEPS: f32 = 3.0;

fn rgbs_scale(a: f32, range: f32) -> f32 {
    1.0 + saturate(a) * (range.max(1.0) - 1.0)
}

/// `rgbs_encode` of `includes/hdr.glsl`.
pub fn rgbs_encode(c: [f32; 3], range: f32) -> [f32; 4] {
    let r = range.max(1.0);
    let v = c.map(|x| sanitize(x).min(r));
    let peak = v[0].max(v[1]).max(v[2]);
    let a = if r > 1.0 {
        (saturate((peak - 1.0) / (r - 1.0)) * RGBS_ALPHA_STEPS - 1e-4).ceil() / RGBS_ALPHA_STEPS
    } else {
        0.0
    };
    let a = saturate(a);
    let s = rgbs_scale(a, r);
    [saturate(v[0] / s), saturate(v[1] / s), saturate(v[2] / s), a]
}

/// `rgbs_decode` of `includes/hdr.glsl`.
pub fn rgbs_decode(t: [f32; 4], range: f32) -> [f32; 3] {
    let s = rgbs_scale(sanitize(t[3]), range);
    [t[0], t[1], t[2]].map(|x| saturate(sanitize(x)) * s)
}

/// `rgbm_encode` of `includes/hdr.glsl`.
pub fn rgbm_encode(c: [f32; 3], range: f32) -> [f32; 4] {
    let r = range.max(1e-6);
    let v = c.map(|x| sanitize(x).min(r));
    let peak = v[0].max(v[1]).max(v[2]) / r;
    let m = ((saturate(peak) * 255.0).ceil() / 255.0).max(1.0 / 255.0);
    [saturate(v[0] / (m * r)), saturate(v[1] / (m * r)), saturate(v[2] / (m * r)), m]
}

/// `rgbm_decode` of `includes/hdr.glsl`.
pub fn rgbm_decode(t: [f32; 4], range: f32) -> [f32; 3] {
    let m = saturate(sanitize(t[3])) * range.max(0.0);
    [t[0], t[1], t[2]].map(|x| saturate(sanitize(x)) * m)
}

/// Packs like `VK_FORMAT_E5B9G9R9_UFLOAT_PACK32` (the algorithm of the Vulkan spec, section
/// "Shared exponent").
pub fn rgb9e5_encode(c: [f32; 3]) -> u32 {
    const N: i32 = 9;
    const B: i32 = 15;
    const EMAX: i32 = 31;
    let sharedexp_max = ((1 << N) - 1) as f32 / (1 << N) as f32 * 2f32.powi(EMAX - B);
    let v = c.map(|x| sanitize(x).min(sharedexp_max));
    let max = v[0].max(v[1]).max(v[2]);
    let mut exp_shared = (-B - 1).max(max.log2().floor() as i32) + 1 + B;
    let mut denom = 2f32.powi(exp_shared - B - N);
    let max_s = (max / denom + 0.5).floor() as i32;
    if max_s == 1 << N {
        exp_shared += 1;
        denom *= 2.0;
    }
    let m = v.map(|x| ((x / denom + 0.5).floor() as u32).min((1 << N) - 1));
    m[0] | (m[1] << 9) | (m[2] << 18) | ((exp_shared as u32) << 27)
}

pub fn rgb9e5_decode(t: u32) -> [f32; 3] {
    let e = (t >> 27) as i32;
    let scale = 2f32.powi(e - 15 - 9);
    [t & 511, (t >> 9) & 511, (t >> 18) & 511].map(|m| m as f32 * scale)
}

/// IEEE binary16 from f32, round to nearest even; overflow gives infinity, NaN stays NaN.
pub fn f32_to_half(v: f32) -> u16 {
    let bits = v.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exp = ((bits >> 23) & 0xff) as i32;
    let mant = bits & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if mant != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        let m = mant | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = m >> shift;
        let rest = m & ((1 << shift) - 1);
        let mid = 1 << (shift - 1);
        let round = u32::from(rest > mid || (rest == mid && half & 1 == 1));
        return sign | (half + round) as u16;
    }
    let half = ((e as u32) << 10) | (mant >> 13);
    let rest = mant & 0x1fff;
    let round = u32::from(rest > 0x1000 || (rest == 0x1000 && half & 1 == 1));
    sign | (half + round) as u16
}

pub fn half_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let mant = f32::from(h & 0x3ff);
    sign * match exp {
        0 => mant * 2f32.powi(-24),
        0x1f if mant == 0.0 => f32::INFINITY,
        0x1f => f32::NAN,
        _ => (1.0 + mant / 1024.0) * 2f32.powi(exp - 15),
    }
}

/// The colours an HDR error is measured over: luminance (or each channel) log-uniform in a
/// range, drawn from a low-discrepancy sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ColourSet {
    /// Each channel independently log-uniform: most colours have channel ratios above 10,
    /// which no shared-scale encoding can hold (the original, unfair set).
    Independent,
    /// `r = g = b`: greys.
    Greys,
    /// A grey scaled per channel by a factor log-uniform in `[1, ratio]`: saturated colours up
    /// to that channel ratio, as lit surfaces and lamps are.
    BoundedRatio(f32),
}

impl ColourSet {
    pub fn name(self) -> String {
        match self {
            Self::Independent => "independent channels".to_owned(),
            Self::Greys => "greys".to_owned(),
            Self::BoundedRatio(r) => format!("channel ratio <= {r}"),
        }
    }

    /// The `i`-th colour of the set over `[lo, hi]`.
    pub fn colour(self, i: usize, lo: f32, hi: f32) -> [f32; 3] {
        let (ln_lo, ln_hi) = (f64::from(lo).ln(), f64::from(hi).ln());
        // Additive recurrences with the plastic-number constants: well spread in 3-D.
        let u = [0.819_172_513_396_164_4, 0.671_043_606_703_789_2, 0.549_700_477_901_970_6]
            .map(|g| (0.5 + g * i as f64).fract());
        let at = |t: f64| (ln_lo + t * (ln_hi - ln_lo)).exp();
        match self {
            Self::Independent => u.map(|t| at(t) as f32),
            Self::Greys => [at(u[0]) as f32; 3],
            Self::BoundedRatio(ratio) => {
                // The brightest channel spans the range; the others sit below it by up to the ratio.
                let peak = at(u[0]);
                let ln_ratio = f64::from(ratio.max(1.0)).ln();
                let order = i % 3;
                let mut c = [peak, peak * (-u[1] * ln_ratio).exp(), peak * (-u[2] * ln_ratio).exp()];
                c.rotate_right(order);
                c.map(|v| v.max(f64::from(lo) / f64::from(ratio.max(1.0))) as f32)
            }
        }
    }
}

/// Errors of one encoding over one colour set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HdrError {
    /// Relative error per channel, `|Δc| / c`: max and mean.
    pub channel_max: f64,
    pub channel_mean: f64,
    /// Luminance-weighted: `Σ wᵢ |Δcᵢ| / Y` with Rec. 709 weights, so a dim channel beside a
    /// bright one counts by its share of the light: max and mean.
    pub luminance_max: f64,
    pub luminance_mean: f64,
}

/// The error of `encoding` over `samples` colours of `set` in `[lo, hi]` with `range` (see
/// [`ColourSet`], [`HdrError`]).
pub fn hdr_errors(encoding: HdrEncoding, set: ColourSet, lo: f32, hi: f32, range: f32, samples: usize) -> HdrError {
    const W: [f64; 3] = [0.2126, 0.7152, 0.0722];
    let mut e = HdrError { channel_max: 0.0, channel_mean: 0.0, luminance_max: 0.0, luminance_mean: 0.0 };
    for i in 0..samples {
        let c = set.colour(i, lo, hi);
        let d = encoding.round_trip(c, range);
        let y: f64 = (0..3).map(|ch| W[ch] * f64::from(c[ch])).sum();
        let mut weighted = 0.0;
        for ch in 0..3 {
            let abs = (f64::from(d[ch]) - f64::from(c[ch])).abs();
            let rel = abs / f64::from(c[ch]);
            e.channel_max = e.channel_max.max(rel);
            e.channel_mean += rel;
            weighted += W[ch] * abs;
        }
        let lum = weighted / y;
        e.luminance_max = e.luminance_max.max(lum);
        e.luminance_mean += lum;
    }
    let n = samples.max(1) as f64;
    e.channel_mean /= 3.0 * n;
    e.luminance_mean /= n;
    e
}

/// The relative error per channel of `encoding` over `samples` colours with independent
/// channels log-uniform in `[lo, hi]`: (max, mean).
pub fn hdr_error(encoding: HdrEncoding, lo: f32, hi: f32, range: f32, samples: usize) -> (f64, f64) {
    let e = hdr_errors(encoding, ColourSet::Independent, lo, hi, range, samples);
    (e.channel_max, e.channel_mean)
}

/// `fog_factor_linear` of `includes/fog.glsl` at eye distance `d`.
pub fn fog_linear(d: f64, start: f64, end: f64) -> f64 {
    let span = end - start;
    let f = if span.abs() > 1e-6 {
        (d - start) / span
    } else if d >= start {
        1.0
    } else {
        0.0
    };
    if f.is_nan() {
        0.0
    } else {
        f.clamp(0.0, 1.0)
    }
}

/// `fog_factor_exp` of `includes/fog.glsl` at eye distance `d`.
pub fn fog_exp(d: f64, density: f64) -> f64 {
    (1.0 - (-density.max(0.0) * d).exp()).clamp(0.0, 1.0)
}

/// The largest |linear - exponential| over eye distances `[0, 3·end]`, and where it is.
pub fn fog_max_difference(start: f64, end: f64, density: f64) -> (f64, f64) {
    const SAMPLES: usize = 3000;
    (0..=SAMPLES)
        .map(|i| {
            let d = 3.0 * end * i as f64 / SAMPLES as f64;
            ((fog_linear(d, start, end) - fog_exp(d, density)).abs(), d)
        })
        .fold((0.0, 0.0), |best, x| if x.0 > best.0 { x } else { best })
}

/// The density that makes exponential fog closest to the linear ramp (smallest maximum
/// difference), by golden-section search.
pub fn fog_best_density(start: f64, end: f64) -> f64 {
    let (mut lo, mut hi) = (1e-4 / end, 20.0 / end);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let a = hi - g * (hi - lo);
        let b = lo + g * (hi - lo);
        if fog_max_difference(start, end, a).0 < fog_max_difference(start, end, b).0 {
            hi = b;
        } else {
            lo = a;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_round_trips_exact_values_and_rounds_to_even() {
        for v in [0.0f32, 1.0, -2.5, 65504.0, 6.103_515_6e-5, 5.960_464_5e-8] {
            assert_eq!(half_to_f32(f32_to_half(v)), v, "{v}");
        }
        assert_eq!(half_to_f32(f32_to_half(1.0 + 1.0 / 2048.0)), 1.0); // tie → even
        assert_eq!(half_to_f32(f32_to_half(1e6)), f32::INFINITY);
    }

    #[test]
    fn rgb9e5_holds_its_range_and_precision() {
        let d = rgb9e5_decode(rgb9e5_encode([1.0, 0.5, 16.0]));
        assert_eq!(d, [1.0, 0.5, 16.0]);
        let d = rgb9e5_decode(rgb9e5_encode([f32::NAN, -1.0, 1e9]));
        assert_eq!(d[0], 0.0);
        assert_eq!(d[1], 0.0);
        assert!(d[2] > 6e4 && d[2].is_finite());
    }

    #[test]
    fn rgbs_and_rgbm_clamp_to_their_range_and_decode_finite() {
        for enc in [HdrEncoding::Rgbs, HdrEncoding::Rgbm] {
            let d = enc.round_trip([100.0, f32::NAN, -3.0], 16.0);
            assert!((d[0] - 16.0).abs() < 1e-3, "{enc:?}: {d:?}");
            assert_eq!([d[1], d[2]], [0.0, 0.0]);
        }
        // RGBS at its four scales: a grey of 1 survives within 10-bit precision.
        let d = HdrEncoding::Rgbs.round_trip([1.0, 1.0, 1.0], 16.0);
        assert!((d[0] - 1.0).abs() < 1.0 / 1023.0);
    }

    #[test]
    fn half_is_the_most_precise_and_errors_are_bounded() {
        let (half_max, _) = hdr_error(HdrEncoding::Half, 1e-3, 16.0, 16.0, 2000);
        assert!(half_max < 1e-3, "{half_max}");
        let (e9_max, _) = hdr_error(HdrEncoding::Rgb9e5, 1e-3, 16.0, 16.0, 2000);
        assert!(e9_max > half_max);
    }

    #[test]
    fn fair_sets_tell_the_shared_scale_encodings_apart() {
        // Independent channels: every shared-scale encoding loses a dim channel entirely.
        for enc in [HdrEncoding::Rgbs, HdrEncoding::Rgbm, HdrEncoding::Rgb9e5] {
            let e = hdr_errors(enc, ColourSet::Independent, 1e-3, 16.0, 16.0, 4000);
            assert!(e.channel_max > 0.99, "{enc:?}: {e:?}");
        }
        // Greys keep every bit of RGB9E5's mantissa: 9 bits, half an ulp of rounding.
        let grey = hdr_errors(HdrEncoding::Rgb9e5, ColourSet::Greys, 1e-3, 16.0, 16.0, 4000);
        assert!(grey.channel_max <= 1.0 / 256.0 + 1e-6, "{grey:?}");
        // Bounded ratios: no encoding loses a channel, and they differ.
        let bounded: Vec<f64> = [HdrEncoding::Rgbs, HdrEncoding::Rgbm, HdrEncoding::Rgb9e5]
            .iter()
            .map(|&enc| hdr_errors(enc, ColourSet::BoundedRatio(4.0), 0.05, 16.0, 16.0, 4000).channel_max)
            .collect();
        assert!(bounded.iter().all(|&m| m < 0.5), "{bounded:?}");
        assert!(bounded[2] < bounded[0] && bounded[2] < bounded[1], "{bounded:?}");
        // Luminance weighting forgives a dim channel beside a bright one.
        let e = hdr_errors(HdrEncoding::Rgbm, ColourSet::Independent, 1e-3, 16.0, 16.0, 4000);
        assert!(e.luminance_mean < e.channel_mean, "{e:?}");
    }

    #[test]
    fn fog_linear_matches_its_ends_and_the_best_density_beats_a_poor_one() {
        assert_eq!(fog_linear(5.0, 10.0, 50.0), 0.0);
        assert_eq!(fog_linear(60.0, 10.0, 50.0), 1.0);
        assert_eq!(fog_linear(10.0, 10.0, 10.0), 1.0);
        let best = fog_best_density(10.0, 50.0);
        assert!(fog_max_difference(10.0, 50.0, best).0 < fog_max_difference(10.0, 50.0, 3.0 / 50.0).0 + 1e-12);
    }
}
