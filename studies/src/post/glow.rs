//! The Kawase glow of `materials/post/glow.effect.toml` on the CPU, in f64, as the linear
//! operator its passes make: `glow_downsample` (the mean of the 4×4 scene pixels a quarter-size
//! texel covers, texel `q` reading pixels `4q ..= 4q + 3` of each axis), `kawase_blur` at each
//! offset `i` (four bilinear taps at `±(i + ½)` texels on both axes: on one axis, a quarter of
//! each of the texels `q − i − 1`, `q − i`, `q + i`, `q + i + 1`), `glow_mix` (the core after the
//! first pass mixed with the wide halo after the last, `core` of the former), and the cubic
//! B-spline upsample of `glow_combine` (its two bilinear taps an axis, each weighing two texels as
//! the spline does). Every step is separable, so the glow is the mix of two separable kernels:
//! `psf(x, y) = (1 − core) · wide(x) · wide(y) + core · first(x) · first(y)`, where `wide` and
//! `first` are one axis's responses to a point at one of the four phases of the 4×4 grid.
//!
//! Closed forms the tests check: a pass at offset `i` has variance `i² + i + ½` quarter-size
//! texels², the cubic B-spline sampled at the four pixels of a texel adds `⅓` (its sampled
//! moments are exact: its spectrum vanishes to fourth order at every multiple of the sampling
//! rate), and the box adds none at a fixed phase (it moves the response by a whole texel or not
//! at all); averaged over the four phases it adds `(4² − 1) / 12` scene pixels². So the response
//! at a phase has variance `16 · (Σ (i² + i + ½) + ⅓)` scene pixels² an axis.
//!
//! Not modelled: the half-float rounding of the quarter-size targets between the passes and the
//! stochastic rounding of the sum into the 10-bit HDR target, the device's sub-texel precision of
//! the bilinear weights (the offsets here are multiples of ⅛ texel), the clamp at the screen's
//! edges and the threshold (a point light far from the edges, brighter than the threshold, its
//! glow amount 1).

use crate::reflections::streak::Kernel;

/// The offsets of the effect's passes (`kawase_0` to `kawase_3`).
pub const USED: [u32; 4] = [0, 1, 2, 3];
/// The effect's `core` default.
pub const CORE: f64 = 0.5;
/// The downsample factor of each axis.
pub const SCALE: i64 = 4;

/// How the quarter-size glow comes back to the screen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Upsample {
    /// `glow_combine`'s cubic B-spline from four bilinear taps.
    BSpline,
    /// One bilinear tap.
    Bilinear,
}

/// A pass of `kawase_blur` at `offset`, on one axis, on the quarter-size texels.
pub fn kawase_pass(offset: u32) -> Kernel {
    let i = i64::from(offset);
    Kernel::from_taps(&[(-i - 1, 0.25), (-i, 0.25), (i, 0.25), (i + 1, 0.25)])
}

/// The passes at `offsets`, one after the other (the identity for none).
pub fn kawase_chain(offsets: &[u32]) -> Kernel {
    offsets.iter().fold(Kernel { origin: 0, weights: vec![1.0] }, |k, &o| k.convolve(&kawase_pass(o)))
}

/// The closed form of a pass's variance, texels²: taps at `±i` and `±(i + 1)`.
pub fn pass_variance(offset: u32) -> f64 {
    let i = f64::from(offset);
    i * i + i + 0.5
}

/// One axis's response on the scene's pixels to a point at any of pixels 0 to 3 (the four the
/// quarter-size texel 0 averages: the box forgets which) after `quarter`, the blur on
/// quarter-size texels. Pixel `o`'s value is at index `o − origin`.
pub fn axis_response(quarter: &Kernel, up: Upsample) -> Kernel {
    let texel = |q: i64| 0.25 * quarter.at(q);
    let (lo, hi) = (*quarter.range().start() - 3, *quarter.range().end() + 3);
    let mut taps = Vec::new();
    for o in SCALE * lo..SCALE * (hi + 1) {
        // `p = uv · size − ½` at the pixel's centre, in texels.
        let p = (o as f64 + 0.5) / SCALE as f64 - 0.5;
        let i = p.floor();
        let x = p - i;
        let i = i as i64;
        let v = match up {
            Upsample::BSpline => {
                let w0 = (1.0 - x).powi(3) / 6.0;
                let w1 = (3.0 * x * x * x - 6.0 * x * x + 4.0) / 6.0;
                let w3 = x * x * x / 6.0;
                let w2 = 1.0 - w0 - w1 - w3;
                let (g0, g1) = (w0 + w1, w2 + w3);
                // Each bilinear tap weighs its two texels by the fractions the taps' positions give.
                let (f0, f1) = (w1 / g0, w3 / g1);
                g0 * ((1.0 - f0) * texel(i - 1) + f0 * texel(i)) + g1 * ((1.0 - f1) * texel(i + 1) + f1 * texel(i + 2))
            }
            Upsample::Bilinear => (1.0 - x) * texel(i) + x * texel(i + 1),
        };
        if v != 0.0 {
            taps.push((o, v));
        }
    }
    Kernel::from_taps(&taps)
}

/// The closed-form variance of one axis's response at a fixed phase, scene pixels².
pub fn response_variance(offsets: &[u32]) -> f64 {
    let texels: f64 = offsets.iter().map(|&o| pass_variance(o)).sum();
    (SCALE * SCALE) as f64 * (texels + 1.0 / 3.0)
}

/// A 2-D kernel on scene pixels: `values[(y − origin[1]) · width + (x − origin[0])]`.
#[derive(Clone, Debug)]
pub struct Psf {
    pub origin: [i64; 2],
    pub width: usize,
    pub height: usize,
    pub values: Vec<f64>,
}

impl Psf {
    /// `Σ_k w_k · a_k(x) · a_k(y)` over the separable terms `(w_k, a_k)`, on a window that
    /// reaches `margin` pixels past every term.
    pub fn separable_sum(terms: &[(f64, &Kernel)], margin: i64) -> Self {
        let lo = terms.iter().map(|t| *t.1.range().start()).min().unwrap_or(0) - margin;
        let hi = terms.iter().map(|t| *t.1.range().end()).max().unwrap_or(0) + margin;
        let n = (hi - lo + 1) as usize;
        let mut values = vec![0.0; n * n];
        for (w, a) in terms {
            for y in a.range() {
                let ay = w * a.at(y);
                let row = (y - lo) as usize * n;
                for x in a.range() {
                    values[row + (x - lo) as usize] += ay * a.at(x);
                }
            }
        }
        Self { origin: [lo, lo], width: n, height: n, values }
    }

    /// The value at pixel `(x, y)` (0 outside).
    pub fn at(&self, x: i64, y: i64) -> f64 {
        let (i, j) = (x - self.origin[0], y - self.origin[1]);
        if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
            return 0.0;
        }
        self.values[j as usize * self.width + i as usize]
    }

    pub fn mass(&self) -> f64 {
        self.values.iter().sum()
    }

    fn pixels(&self) -> impl Iterator<Item = (i64, i64, f64)> + '_ {
        self.values
            .iter()
            .enumerate()
            .map(move |(k, &v)| ((k % self.width) as i64 + self.origin[0], (k / self.width) as i64 + self.origin[1], v))
    }

    /// The mean position `(x, y)`.
    pub fn mean(&self) -> [f64; 2] {
        let m = self.mass();
        let (sx, sy) = self.pixels().fold((0.0, 0.0), |(sx, sy), (x, y, v)| (sx + x as f64 * v, sy + y as f64 * v));
        [sx / m, sy / m]
    }

    /// The variance along x, pixels².
    pub fn variance_x(&self) -> f64 {
        let [mx, _] = self.mean();
        self.pixels().map(|(x, _, v)| (x as f64 - mx).powi(2) * v).sum::<f64>() / self.mass()
    }

    pub fn peak(&self) -> f64 {
        self.values.iter().copied().fold(0.0, f64::max)
    }
}

/// `test` against `reference` on the pixels of either: the largest |difference| over the
/// reference's peak, the L1 over its total and the L2 over its L2.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KernelDifference {
    pub max: f64,
    pub l1: f64,
    pub l2: f64,
}

impl KernelDifference {
    pub fn worst(self, other: Self) -> Self {
        Self { max: self.max.max(other.max), l1: self.l1.max(other.l1), l2: self.l2.max(other.l2) }
    }
}

/// `test` against the function `reference(x, y)` over `test`'s window.
pub fn difference(test: &Psf, reference: impl Fn(i64, i64) -> f64) -> KernelDifference {
    let (mut max, mut peak, mut l1, mut total, mut l2, mut norm) = (0.0f64, 0.0f64, 0.0, 0.0, 0.0, 0.0);
    for (x, y, v) in test.pixels() {
        let r = reference(x, y);
        let d = (v - r).abs();
        max = max.max(d);
        peak = peak.max(r);
        l1 += d;
        total += r.abs();
        l2 += d * d;
        norm += r * r;
    }
    KernelDifference { max: max / peak, l1: l1 / total, l2: (l2 / norm).sqrt() }
}

/// The sampled Gaussian of variance `v` (an axis) centred on `mean`, at pixel `(x, y)`.
pub fn gaussian_2d(v: f64, mean: [f64; 2], x: i64, y: i64) -> f64 {
    let g = |d: f64| (-0.5 * d * d / v).exp() / (2.0 * std::f64::consts::PI * v).sqrt();
    g(x as f64 - mean[0]) * g(y as f64 - mean[1])
}

/// A glow: the offsets of its passes, the core's share (the response after the first pass) and
/// its upsample.
#[derive(Clone, Debug, PartialEq)]
pub struct Glow {
    pub offsets: Vec<u32>,
    pub core: f64,
    pub up: Upsample,
}

impl Glow {
    /// The wide halo alone (`core` = 0).
    pub fn halo(offsets: &[u32], up: Upsample) -> Self {
        Self { offsets: offsets.to_vec(), core: 0.0, up }
    }

    /// The 2-D response to a point at any pixel of the 4×4 block of quarter-size texel
    /// `(0, 0)`, on the scene's pixels (the same for all sixteen).
    pub fn psf(&self) -> Psf {
        let wide = axis_response(&kawase_chain(&self.offsets), self.up);
        let first = axis_response(&kawase_chain(&self.offsets[..self.offsets.len().min(1)]), self.up);
        let c = self.core.clamp(0.0, 1.0);
        let margin = (6.0 * response_variance(&self.offsets).sqrt()) as i64;
        Psf::separable_sum(&[(1.0 - c, &wide), (c, &first)], margin)
    }

    /// The same glow, shift-invariant: the response averaged over the 16 places of a point in
    /// its block, each moved so the point is at pixel 0 (the glow computed at full size with the
    /// same kernel: the box and the upsample as filters, without the quarter-size grid).
    pub fn averaged_psf(&self) -> Psf {
        let base = self.psf();
        let mut sum = Psf { values: vec![0.0; base.values.len()], ..base.clone() };
        sum.origin = [base.origin[0] - 3, base.origin[1] - 3];
        sum.width += 3;
        sum.height += 3;
        sum.values = vec![0.0; sum.width * sum.height];
        for py in 0..SCALE {
            for px in 0..SCALE {
                for j in 0..sum.height as i64 {
                    for i in 0..sum.width as i64 {
                        let (x, y) = (sum.origin[0] + i, sum.origin[1] + j);
                        sum.values[j as usize * sum.width + i as usize] += base.at(x + px, y + py) / 16.0;
                    }
                }
            }
        }
        sum
    }

    /// Fetches a scene pixel of the Kawase passes alone (four a quarter-size texel a pass).
    pub fn blur_fetches(&self) -> f64 {
        4.0 * self.offsets.len() as f64 / (SCALE * SCALE) as f64
    }

    /// Fetches a scene pixel of the whole effect: the downsample's 16 a texel, the passes, the
    /// mix's two a texel, the combine's scene tap and its glow taps (four for the B-spline).
    pub fn fetches(&self) -> f64 {
        let up = match self.up {
            Upsample::BSpline => 4.0,
            Upsample::Bilinear => 1.0,
        };
        let texel = (SCALE * SCALE) as f64;
        16.0 / texel + self.blur_fetches() + 2.0 / texel + 1.0 + up
    }
}

/// How far a glow is from its reference, worst over the 16 phases of a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlowError {
    /// One axis's variance at a phase, scene pixels² (every phase has the same).
    pub variance: f64,
    /// Against the Gaussian (the halo) or the mix of Gaussians (the glow) of the same variance,
    /// centred on the response's mean.
    pub gaussian: KernelDifference,
    /// Against the same glow without the grid ([`Glow::averaged_psf`]) centred on the point,
    /// worst over the point's places in its block: what the quarter-size grid adds (the
    /// response stays put while the light moves across the block, then jumps four pixels).
    pub grid: KernelDifference,
}

/// The phases of a point in its block the study takes (the response is symmetric, so these
/// four of the sixteen are all there are).
pub const PHASES: [[i64; 2]; 4] = [[0, 0], [1, 0], [1, 1], [0, 1]];

/// Measures `glow` against the Gaussian (or, with a core, the mix of the two Gaussians) of the
/// same variance, centred on its response's mean, and against itself without the grid.
pub fn measure(glow: &Glow) -> GlowError {
    let psf = glow.psf();
    let mean = psf.mean();
    let c = glow.core.clamp(0.0, 1.0);
    let vw = Glow { core: 0.0, ..glow.clone() }.psf().variance_x();
    let vc = Glow { core: 1.0, ..glow.clone() }.psf().variance_x();
    let gaussian = |x, y| (1.0 - c) * gaussian_2d(vw, mean, x, y) + c * gaussian_2d(vc, mean, x, y);
    let averaged = glow.averaged_psf();
    let mut grid = KernelDifference::default();
    for phase in PHASES {
        // The point sits at pixel `phase` of block 0; the shift-invariant glow is centred on it.
        grid = grid.worst(difference(&psf, |x, y| averaged.at(x - phase[0], y - phase[1])));
    }
    GlowError { variance: psf.variance_x(), gaussian: difference(&psf, gaussian), grid }
}

/// Kawase passes at full size: offsets `0 .. passes`, on scene pixels, with no grid.
pub fn full_size_chain(passes: u32) -> Kernel {
    kawase_chain(&(0..passes).collect::<Vec<_>>())
}

/// A full-size chain against the Gaussian of its variance (2-D, the point at pixel 0).
pub fn measure_full_size(passes: u32) -> (f64, KernelDifference) {
    let k = full_size_chain(passes);
    let margin = (6.0 * k.variance().sqrt()) as i64 + 2;
    let psf = Psf::separable_sum(&[(1.0, &k)], margin);
    let (v, mean) = (psf.variance_x(), psf.mean());
    (v, difference(&psf, |x, y| gaussian_2d(v, mean, x, y)))
}
