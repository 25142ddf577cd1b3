//! The reflections' vertical streak on the CPU, in f64, exactly as `streak_blur` samples: one
//! pass is `2·taps + 1` bilinear taps at `i · spacing` texels (`i = −taps ..= taps`), weighted
//! by `reflection_streak_weight` (`exp(−½ (i·spacing/σ)²)`, 1 at tap 0 and 0 elsewhere for
//! σ ≤ 0) and divided by the weights' sum; a tap at a fractional offset is the linear mix of the
//! two texels around it. The effect runs the pass twice, so its response is the pass's kernel
//! convolved with itself.
//!
//! Not modelled: the 10-10-10-2 rounding of the buffer between and after the passes, the
//! device's sub-texel precision of the bilinear weights (the offsets of the rows of the report
//! are multiples of ¼ texel, which every device holds exactly), and the clamp at the buffer's
//! top and bottom edges (the responses here are far from them).

/// The largest `taps` the shader takes (`REFLECTION_MAX_TAPS` of `includes/reflections.glsl`).
pub const MAX_TAPS: u32 = 16;

/// `Φ⁻¹(0.9)`: a Gaussian's 10–90 % edge is `2 · 1.2816 · σ` wide.
pub const Z90: f64 = 1.281_551_565_544_600_4;

/// One pass of `streak_blur`: the effect's `sigma`, `taps` and `spacing`, in texels of the
/// buffer it blurs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Streak {
    pub sigma: f64,
    pub taps: u32,
    pub spacing: f64,
}

impl Streak {
    /// `taps` taps a side spread to reach `reach · sigma`: `spacing = reach · sigma / taps`.
    pub fn covering(sigma: f64, taps: u32, reach: f64) -> Self {
        Self { sigma, taps, spacing: reach * sigma / f64::from(taps.max(1)) }
    }

    /// The taps the shader takes a side (`clamp(taps, 0, REFLECTION_MAX_TAPS)`).
    pub fn taps_used(&self) -> u32 {
        self.taps.min(MAX_TAPS)
    }

    /// How far the outermost tap reaches, in units of `sigma`.
    pub fn reach(&self) -> f64 {
        if self.sigma > 0.0 {
            f64::from(self.taps_used()) * self.spacing / self.sigma
        } else {
            0.0
        }
    }

    /// `reflection_streak_weight(i, spacing, sigma)`, unnormalised.
    pub fn weight(&self, i: i32) -> f64 {
        // `!(sigma > 0)` in the shader: NaN takes this branch too.
        if self.sigma.is_nan() || self.sigma <= 0.0 {
            return if i == 0 { 1.0 } else { 0.0 };
        }
        let x = f64::from(i) * self.spacing / self.sigma;
        (-0.5 * x * x).exp()
    }

    /// The pass as a kernel on whole-texel offsets: `out[y] = Σ_k kernel[k] · in[y + k]`.
    pub fn kernel(&self) -> Kernel {
        let n = self.taps_used() as i32;
        let total: f64 = (-n..=n).map(|i| self.weight(i)).sum();
        let mut taps = Vec::new();
        for i in -n..=n {
            let w = self.weight(i) / total.max(1e-6);
            if w == 0.0 {
                continue;
            }
            let p = f64::from(i) * self.spacing;
            let k = p.floor();
            let f = p - k;
            taps.push((k as i64, w * (1.0 - f)));
            if f > 0.0 {
                taps.push((k as i64 + 1, w * f));
            }
        }
        Kernel::from_taps(&taps)
    }

    /// The variance of one pass, texels², in closed form: `Σ w_i ((i·s)² + f_i (1 − f_i)) / Σ w_i`
    /// with `f_i` the fractional part of `i·s`; a bilinear tap between two texels adds
    /// `f (1 − f)` to the square of its offset.
    pub fn variance(&self) -> f64 {
        let n = self.taps_used() as i32;
        let (mut sum, mut total) = (0.0, 0.0);
        for i in -n..=n {
            let w = self.weight(i);
            let p = f64::from(i) * self.spacing;
            let f = p - p.floor();
            sum += w * (p * p + f * (1.0 - f));
            total += w;
        }
        sum / total
    }

    /// The effect's two passes: this pass convolved with itself.
    pub fn two_pass(&self) -> Kernel {
        let k = self.kernel();
        k.convolve(&k)
    }
}

/// Weights on consecutive whole-texel offsets from `origin`.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    pub origin: i64,
    pub weights: Vec<f64>,
}

impl Kernel {
    /// A kernel from `(offset, weight)` pairs (offsets may repeat: their weights add).
    pub fn from_taps(taps: &[(i64, f64)]) -> Self {
        let lo = taps.iter().map(|t| t.0).min().unwrap_or(0);
        let hi = taps.iter().map(|t| t.0).max().unwrap_or(0);
        let mut weights = vec![0.0; (hi - lo + 1) as usize];
        for &(k, w) in taps {
            weights[(k - lo) as usize] += w;
        }
        Self { origin: lo, weights }
    }

    /// The weight at offset `k` (0 outside the kernel).
    pub fn at(&self, k: i64) -> f64 {
        usize::try_from(k - self.origin).ok().and_then(|i| self.weights.get(i)).copied().unwrap_or(0.0)
    }

    /// The offsets it covers.
    pub fn range(&self) -> std::ops::RangeInclusive<i64> {
        self.origin..=self.origin + self.weights.len() as i64 - 1
    }

    pub fn mass(&self) -> f64 {
        self.weights.iter().sum()
    }

    pub fn mean(&self) -> f64 {
        self.range().map(|k| k as f64 * self.at(k)).sum::<f64>() / self.mass()
    }

    pub fn variance(&self) -> f64 {
        let m = self.mean();
        self.range().map(|k| (k as f64 - m).powi(2) * self.at(k)).sum::<f64>() / self.mass()
    }

    /// `self` then `other`.
    pub fn convolve(&self, other: &Kernel) -> Kernel {
        let mut weights = vec![0.0; self.weights.len() + other.weights.len() - 1];
        for (i, a) in self.weights.iter().enumerate() {
            for (j, b) in other.weights.iter().enumerate() {
                weights[i + j] += a * b;
            }
        }
        Kernel { origin: self.origin + other.origin, weights }
    }

    /// The response to `input` (texels `0..input.len()`, zero outside) at texel `y`.
    pub fn apply_at(&self, input: &[f64], y: i64) -> f64 {
        self.range()
            .filter_map(|k| usize::try_from(y + k).ok().and_then(|j| input.get(j)).map(|v| v * self.at(k)))
            .sum()
    }

    /// The 10–90 % width of the response to a step (0 above texel 0, 1 from it on), texels,
    /// read off the texel grid by linear interpolation between texel centres.
    pub fn step_width(&self) -> f64 {
        // out[y] = Σ_{k ≥ −y} kernel[k]: rises from 0 to the mass over y ∈ [−hi, −lo].
        let (lo, hi) = (*self.range().start(), *self.range().end());
        let mass = self.mass();
        let samples: Vec<(f64, f64)> = (-hi - 1..=-lo + 1)
            .map(|y| (y as f64, self.range().filter(|&k| k >= -y).map(|k| self.at(k)).sum::<f64>() / mass))
            .collect();
        crossing(&samples, 0.9) - crossing(&samples, 0.1)
    }
}

/// Where a rising sampled curve first reaches `level`, by linear interpolation.
fn crossing(samples: &[(f64, f64)], level: f64) -> f64 {
    for pair in samples.windows(2) {
        let ((x0, y0), (x1, y1)) = (pair[0], pair[1]);
        if y0 < level && y1 >= level {
            return x0 + (level - y0) / (y1 - y0) * (x1 - x0);
        }
    }
    samples.last().map_or(0.0, |s| s.0)
}

/// The Gaussian density of variance `v` at `x`.
pub fn gaussian(v: f64, x: f64) -> f64 {
    (-0.5 * x * x / v).exp() / (2.0 * std::f64::consts::PI * v).sqrt()
}

/// The standard normal distribution function (Abramowitz and Stegun 7.1.26 is too coarse here:
/// this is `erfc` by its continued fraction and series, good to about 1e-15).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 2.0 {
        // erf by its Taylor series, converging quickly for x < 2.
        let (mut term, mut sum, mut n) = (x, x, 0.0);
        while term.abs() > 1e-17 * sum.abs() {
            n += 1.0;
            term *= -x * x / n;
            sum += term / (2.0 * n + 1.0);
        }
        1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum
    } else {
        // The continued fraction, evaluated from the tail (Lentz would do as well).
        let mut f = 0.0;
        for k in (1..60).rev() {
            f = f64::from(k) / 2.0 / (x + f);
        }
        (-x * x).exp() / std::f64::consts::PI.sqrt() / (x + f)
    }
}

/// The two passes against the continuous Gaussian of the same variance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreakError {
    /// The two passes' variance, texels² (the artist asked for `2σ²`).
    pub variance: f64,
    /// The largest |response − Gaussian| of the impulse response (unit mass), over the
    /// Gaussian's peak.
    pub impulse_max: f64,
    /// The RMS of the same difference over the Gaussian's RMS (both over every texel where
    /// either is not zero).
    pub impulse_rms: f64,
    /// The 10–90 % width of the step response, texels.
    pub step_width: f64,
    /// `step_width` over the Gaussian's (`2 · 1.2816 · √variance`), minus 1.
    pub step_width_error: f64,
    /// Thin bright rows (one texel tall, area-covered) at sub-texel positions: the largest
    /// |response − the continuous bar blurred by the Gaussian| over the latter's peak, worst
    /// over the phases.
    pub rows_max: f64,
    /// How much the brightest texel of the response to a bright row changes as the row moves by
    /// sub-texel steps: (largest − smallest) / largest over the phases, worst over the heights
    /// (the continuous blur's peak does not depend on the phase: it is 0 for it).
    pub rows_flicker: f64,
}

/// Phases of the bright rows, texels.
pub const ROW_PHASES: [f64; 8] = [0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875];
/// Heights of the bright rows, texels: a thin bulb's and a lamp's image.
pub const ROW_HEIGHTS: [f64; 2] = [1.0, 3.0];

/// Measures `pass`, run twice, against the Gaussian of the same variance.
pub fn measure(pass: &Streak) -> StreakError {
    let r = pass.two_pass();
    let v = r.variance();
    let reach = (10.0 * v.sqrt()).ceil() as i64 + 2;
    let lo = r.range().start().min(&-reach).to_owned();
    let hi = r.range().end().max(&reach).to_owned();
    let peak = gaussian(v, 0.0);
    let (mut max, mut diff2, mut ref2) = (0.0f64, 0.0, 0.0);
    for k in lo..=hi {
        let g = gaussian(v, k as f64);
        let d = r.at(k) - g;
        max = max.max(d.abs());
        diff2 += d * d;
        ref2 += g * g;
    }
    let step_width = r.step_width();
    let gaussian_width = 2.0 * Z90 * v.sqrt();

    // Bright rows: a bar over [a, a + h) in texel coordinates (texel j covers [j − ½, j + ½)),
    // its texels covered by area, and the exact blur of the continuous bar.
    let s = v.sqrt();
    let mut rows_max = 0.0f64;
    let mut rows_flicker = 0.0f64;
    for &h in &ROW_HEIGHTS {
        let mut peaks = Vec::new();
        for &phase in &ROW_PHASES {
            let centre = reach + r.weights.len() as i64 + 8;
            let a = centre as f64 + phase;
            let n = (2 * centre + 8) as usize;
            let input: Vec<f64> = (0..n)
                .map(|j| {
                    let (t0, t1) = (j as f64 - 0.5, j as f64 + 0.5);
                    (t1.min(a + h) - t0.max(a)).max(0.0)
                })
                .collect();
            let exact = |y: f64| normal_cdf((y - a) / s) - normal_cdf((y - a - h) / s);
            let top = exact(a + h / 2.0);
            let mut peak = 0.0f64;
            for y in 0..n as i64 {
                let out = r.apply_at(&input, y);
                peak = peak.max(out);
                rows_max = rows_max.max((out - exact(y as f64)).abs() / top);
            }
            peaks.push(peak);
        }
        let (lo, hi) = peaks.iter().fold((f64::MAX, 0.0f64), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        rows_flicker = rows_flicker.max((hi - lo) / hi);
    }
    StreakError {
        variance: v,
        impulse_max: max / peak,
        impulse_rms: (diff2 / ref2).sqrt(),
        step_width,
        step_width_error: step_width / gaussian_width - 1.0,
        rows_max,
        rows_flicker,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_distribution_function_matches_known_values() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-15);
        assert!((normal_cdf(Z90) - 0.9).abs() < 1e-13);
        assert!((normal_cdf(1.0) - 0.841_344_746_068_542_9).abs() < 1e-13);
        assert!((normal_cdf(-3.0) - 0.001_349_898_031_630_094_6).abs() < 1e-15);
        assert!((normal_cdf(2.5) - 0.993_790_334_674_223_8).abs() < 1e-13);
    }

    #[test]
    fn a_pass_without_width_is_the_identity() {
        for pass in [
            Streak { sigma: 0.0, taps: 8, spacing: 1.25 },
            Streak { sigma: 8.0, taps: 0, spacing: 1.25 },
            Streak { sigma: 8.0, taps: 8, spacing: 0.0 },
        ] {
            let k = pass.two_pass();
            assert_eq!(k.range(), 0..=0, "{pass:?}");
            assert!((k.at(0) - 1.0).abs() < 1e-15);
        }
    }
}
