//! Filtering RGBS lightmaps (issue 12): `rgbs_decode_bilinear` of `includes/hdr.glsl` (the
//! four texels around a point decoded, then blended) against the hardware's bilinear filter of
//! the stored texels (colour and 2-bit scale blended apart, then decoded, what a linear sampler
//! gives) and against nearest sampling (what the library did before), in f64.
//!
//! The lightmap is a lamp's pool of light on a dark floor, `POOL · exp(−r²/σ²) + FLOOR`, baked
//! at texel centres and encoded as the baker does (`rgbs_encode`: the smallest of the four
//! scales 1, 6, 11, 16 that holds the value, rgb in 8 bits). It is read at [`MAGNIFY`] points a
//! texel in each direction. The reference is the bilinear blend of the exact texel values (a
//! float lightmap with a linear sampler), so what is measured is the filtering, not the
//! encoding's rounding, which the last row shows alone (decoded texels at their centres).

/// The lightmap's side in texels, the lamp's peak and spread, and the floor's radiance.
pub const SIZE: usize = 32;
pub const POOL: f64 = 12.0;
pub const SIGMA_TEXELS: f64 = 6.0;
pub const FLOOR: f64 = 0.05;
/// Points read a texel, in each direction.
pub const MAGNIFY: usize = 8;
/// The lightmaps' range (`lightmap_range`).
pub const RANGE: f64 = 16.0;

/// How the lightmap is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Filter {
    /// The nearest texel, decoded: one fetch.
    Nearest,
    /// The stored texels' colour and scale blended by the sampler, then decoded: one fetch.
    HardwareBilinear,
    /// The four texels decoded, then blended (`rgbs_decode_bilinear`): four fetches.
    DecodeThenBlend,
}

impl Filter {
    pub const ALL: [Filter; 3] = [Filter::Nearest, Filter::HardwareBilinear, Filter::DecodeThenBlend];

    pub fn name(self) -> &'static str {
        match self {
            Filter::Nearest => "nearest texel (before)",
            Filter::HardwareBilinear => "bilinear sampler on the stored texels",
            Filter::DecodeThenBlend => "four texels decoded, then blended (`rgbs_decode_bilinear`)",
        }
    }

    pub fn fetches(self) -> u32 {
        match self {
            Filter::DecodeThenBlend => 4,
            _ => 1,
        }
    }
}

/// A stored texel: colour (8-bit, as a value in [0, 1]) and scale alpha (0, 1/3, 2/3 or 1).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Texel {
    rgb: f64,
    a: f64,
}

fn scale(a: f64) -> f64 {
    1.0 + a.clamp(0.0, 1.0) * (RANGE - 1.0)
}

fn encode(c: f64) -> Texel {
    let c = c.clamp(0.0, RANGE);
    let step = (0..4).find(|&k| c <= scale(f64::from(k) / 3.0) + 1e-12).unwrap_or(3);
    let a = f64::from(step) / 3.0;
    Texel { rgb: ((c / scale(a)).min(1.0) * 255.0).round() / 255.0, a }
}

fn decode(t: Texel) -> f64 {
    t.rgb * scale(t.a)
}

/// The exact radiance at texel centre (x, y).
fn field(x: usize, y: usize) -> f64 {
    let c = (SIZE as f64 - 1.0) / 2.0;
    let r2 = (x as f64 - c).powi(2) + (y as f64 - c).powi(2);
    POOL * (-r2 / (SIGMA_TEXELS * SIGMA_TEXELS)).exp() + FLOOR
}

/// The error of one way of reading the lightmap against the bilinear blend of the exact texels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterError {
    /// The largest |Δ| over the reference, over every point.
    pub max_relative: f64,
    /// The mean |Δ| over the reference.
    pub mean_relative: f64,
    /// The share of points off by more than 5 %.
    pub over_5_percent: f64,
}

/// Bilinear weights of a point `p` (in texels, centres at integers) between texels.
fn corners(p: f64) -> (usize, usize, f64) {
    let base = p.floor().clamp(0.0, (SIZE - 1) as f64);
    let i = base as usize;
    (i, (i + 1).min(SIZE - 1), (p - base).clamp(0.0, 1.0))
}

/// `filter` against the reference, over the points between the texel centres.
pub fn measure(filter: Filter) -> FilterError {
    let exact: Vec<f64> = (0..SIZE * SIZE).map(|i| field(i % SIZE, i / SIZE)).collect();
    let stored: Vec<Texel> = exact.iter().map(|&c| encode(c)).collect();
    let (mut max, mut sum, mut over, mut n) = (0.0f64, 0.0, 0usize, 0usize);
    let points = (SIZE - 1) * MAGNIFY;
    for py in 0..=points {
        for px in 0..=points {
            let (x, y) = (px as f64 / MAGNIFY as f64, py as f64 / MAGNIFY as f64);
            let ((x0, x1, wx), (y0, y1, wy)) = (corners(x), corners(y));
            let blend = |v: &dyn Fn(usize, usize) -> f64| {
                let top = v(x0, y0) * (1.0 - wx) + v(x1, y0) * wx;
                let bottom = v(x0, y1) * (1.0 - wx) + v(x1, y1) * wx;
                top * (1.0 - wy) + bottom * wy
            };
            let reference = blend(&|i, j| exact[j * SIZE + i]);
            let got = match filter {
                Filter::Nearest => decode(stored[y.round() as usize * SIZE + x.round() as usize]),
                Filter::HardwareBilinear => decode(Texel {
                    rgb: blend(&|i, j| stored[j * SIZE + i].rgb),
                    a: blend(&|i, j| stored[j * SIZE + i].a),
                }),
                Filter::DecodeThenBlend => blend(&|i, j| decode(stored[j * SIZE + i])),
            };
            let d = (got - reference).abs() / reference;
            max = max.max(d);
            sum += d;
            over += usize::from(d > 0.05);
            n += 1;
        }
    }
    FilterError { max_relative: max, mean_relative: sum / n as f64, over_5_percent: over as f64 / n as f64 }
}

/// The encoding's rounding alone: the decoded texels against the exact, at the centres.
pub fn encoding_error() -> FilterError {
    let (mut max, mut sum, mut over) = (0.0f64, 0.0, 0usize);
    for i in 0..SIZE * SIZE {
        let c = field(i % SIZE, i / SIZE);
        let d = (decode(encode(c)) - c).abs() / c;
        max = max.max(d);
        sum += d;
        over += usize::from(d > 0.05);
    }
    let n = (SIZE * SIZE) as f64;
    FilterError { max_relative: max, mean_relative: sum / n, over_5_percent: over as f64 / n }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoding_before_blending_is_as_good_as_the_encoding_and_the_sampler_is_not() {
        let ours = measure(Filter::DecodeThenBlend);
        let sampler = measure(Filter::HardwareBilinear);
        let nearest = measure(Filter::Nearest);
        let rounding = encoding_error();
        // Blending decoded texels is linear: its error is the texels' own rounding, no more.
        assert!(ours.max_relative <= rounding.max_relative + 1e-9, "{ours:?} against {rounding:?}");
        // The sampler blends scales with colours: wrong by far more where scales change.
        assert!(sampler.max_relative > 5.0 * ours.max_relative, "{sampler:?} against {ours:?}");
        assert!(nearest.mean_relative > 3.0 * ours.mean_relative, "{nearest:?} against {ours:?}");
    }

    #[test]
    fn the_encoder_picks_the_smallest_scale_that_holds_the_value() {
        assert_eq!(encode(0.5).a, 0.0);
        assert_eq!(encode(5.0).a, 1.0 / 3.0);
        assert_eq!(encode(16.0).a, 1.0);
        assert!((decode(encode(5.0)) - 5.0).abs() < 6.0 / 255.0);
    }
}
