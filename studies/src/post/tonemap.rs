//! The tone map's spline (`includes/hdr.glsl`, `tonemap_spline_curve`; the defaults of
//! `materials/post/tonemap.effect.toml`) on the CPU, in f64, for any number of control points:
//! a monotone piecewise-cubic Hermite spline, interior tangents the harmonic mean of the
//! neighbouring secants (0 where they differ in sign), end tangents the end secants, each span
//! at least 1e-6 wide, inputs clamped to the first and last points (Fritsch and Butland, 1984).
//! With four points it is the shader's arithmetic, step for step.
//!
//! The reference: neither the chapter (section 3.3.2 names no curve, only an artist's spline
//! after a first linear one) nor the effect's docs say what the default points approximate.
//! They lie on the *exposure* curve `E(x) = (1 − e^(−k x)) / (1 − e^(−16 k))` (the curve of an
//! exposure-based tone map, through 0 and the lightmaps' ceiling of 16): at `k` ≈ 1.4 it passes
//! within a few thousandths of both interior points ([`fit_exposure`]). The study takes that
//! curve as what the spline approximates, and puts `N` control points on it.
//!
//! Errors are in output code values: the display target is 8-bit sRGB, so a value `y` is stored
//! as `round(255 · srgb(y))`; the 10-bit column scales the same encoding by 1023. Not modelled:
//! the luminance path's `curve(L) / L` colour scaling and clamp, the per-channel path, exposure,
//! the dither, and f32 (the tests hold the mirror to the GLSL on the device).

/// The default control points (`spline_x`, `spline_y`).
pub const DEFAULT_X: [f64; 4] = [0.0, 0.25, 1.0, 16.0];
pub const DEFAULT_Y: [f64; 4] = [0.0, 0.3, 0.75, 1.0];
/// The input range the study covers: the lightmaps' ceiling.
pub const WHITE: f64 = 16.0;

/// The spline through `(xs[i], ys[i])` at `x` (`xs` increasing; two points or more).
pub fn spline(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    let h: Vec<f64> = xs.windows(2).map(|w| (w[1] - w[0]).max(1e-6)).collect();
    let d: Vec<f64> = ys.windows(2).zip(&h).map(|(w, h)| (w[1] - w[0]) / h).collect();
    let mut m = vec![0.0; n];
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for j in 1..n - 1 {
        let (a, b) = (d[j - 1], d[j]);
        m[j] = if a * b > 0.0 { 2.0 * a * b / (a + b) } else { 0.0 };
    }
    let x = if x.is_finite() { x } else { 0.0 };
    let xc = x.max(xs[0]).min(xs[n - 1]);
    let i = (0..n - 2).find(|&i| xc < xs[i + 1]).unwrap_or(n - 2);
    let t = ((xc - xs[i]) / h[i]).clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + t;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    h00 * ys[i] + h10 * h[i] * m[i] + h01 * ys[i + 1] + h11 * h[i] * m[i + 1]
}

/// The exposure curve of rate `k`, through 0 at 0 and 1 at [`WHITE`].
pub fn exposure(k: f64, x: f64) -> f64 {
    (1.0 - (-k * x).exp()) / (1.0 - (-k * WHITE).exp())
}

/// The rate `k` whose exposure curve comes closest to the default interior points (the
/// smallest largest distance, by a fine scan then golden-section search), and that distance.
pub fn fit_exposure() -> (f64, f64) {
    let miss = |k: f64| (1..3).map(|j| (exposure(k, DEFAULT_X[j]) - DEFAULT_Y[j]).abs()).fold(0.0, f64::max);
    let mut best = (0.0, f64::MAX);
    for s in 1..=400 {
        let k = f64::from(s) * 0.01;
        if miss(k) < best.1 {
            best = (k, miss(k));
        }
    }
    let (mut a, mut b) = (best.0 - 0.01, best.0 + 0.01);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..80 {
        let (c, d) = (b - r * (b - a), a + r * (b - a));
        if miss(c) < miss(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let k = 0.5 * (a + b);
    (k, miss(k))
}

/// The sRGB encoding of a linear display value in [0, 1].
pub fn srgb(y: f64) -> f64 {
    let y = y.clamp(0.0, 1.0);
    if y <= 0.003_130_8 {
        12.92 * y
    } else {
        1.055 * y.powf(1.0 / 2.4) - 0.055
    }
}

/// `N` control points on the exposure curve of rate `k`: `0`, then `N − 1` points spaced evenly
/// in log from 1/8 to [`WHITE`] (two points: 0 and `WHITE`, the straight line).
pub fn points_on_curve(n: usize, k: f64) -> (Vec<f64>, Vec<f64>) {
    let mut xs = vec![0.0];
    let (lo, hi) = (0.125f64.ln(), WHITE.ln());
    for j in 0..n.max(2) - 1 {
        let s = if n <= 2 { 1.0 } else { j as f64 / (n - 2) as f64 };
        xs.push((lo + s * (hi - lo)).exp());
    }
    let ys = xs.iter().map(|&x| exposure(k, x)).collect();
    (xs, ys)
}

/// A spline against the exposure curve, in output code values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurveError {
    /// The largest |Δ| of the 8-bit sRGB code over the inputs, codes (not rounded).
    pub max_8: f64,
    /// The mean over the inputs taken evenly in log (every stop counts alike).
    pub mean_8: f64,
    /// The same in 10-bit codes.
    pub max_10: f64,
    pub mean_10: f64,
    /// The largest |Δ| in linear display units.
    pub max_linear: f64,
    /// The input of the largest code difference.
    pub at: f64,
}

/// Samples of the study: 4096 inputs spaced evenly in log over `[2⁻¹², 16]`, and 0.
pub fn samples() -> Vec<f64> {
    let (lo, hi) = ((2f64).powi(-12).ln(), WHITE.ln());
    std::iter::once(0.0).chain((0..4096).map(|j| (lo + (hi - lo) * f64::from(j) / 4095.0).exp())).collect()
}

/// The spline through `(xs, ys)` against the exposure curve of rate `k`.
pub fn measure(xs: &[f64], ys: &[f64], k: f64) -> CurveError {
    let (mut max, mut sum, mut lin, mut at) = (0.0f64, 0.0, 0.0f64, 0.0);
    let samples = samples();
    for &x in &samples {
        let (s, r) = (spline(xs, ys, x), exposure(k, x));
        let d = (srgb(s) - srgb(r)).abs();
        if d > max {
            max = d;
            at = x;
        }
        sum += d;
        lin = lin.max((s - r).abs());
    }
    let mean = sum / samples.len() as f64;
    CurveError {
        max_8: 255.0 * max,
        mean_8: 255.0 * mean,
        max_10: 1023.0 * max,
        mean_10: 1023.0 * mean,
        max_linear: lin,
        at,
    }
}
