//! The library's Fresnel terms (`includes/fresnel.glsl`) on the CPU, in f64, against the exact
//! Fresnel equations of a dielectric for unpolarised light, from air into water (n = 1.333) and
//! glass (n = 1.5):
//!
//! - `fresnel_schlick(c, F0) = F0 + (1 − F0)(1 − c)⁵`, with the library's F0 (the water's
//!   `FRESNEL_F0_WATER` = 0.02; the glass material's 0.04) and with the exact F0;
//! - `fresnel_power_term = saturate(bias + scale (1 − c)^power)`, at the arguments the street
//!   materials pass: bias 0.04, scale the wetness (1 here, a surface under a film of water), and
//!   each power their defaults take (3 to 6).
//!
//! The exact reflectance: `g = √(n² − 1 + c²)`,
//! `F = ½ ((g − c)/(g + c))² (1 + ((c (g + c) − 1)/(c (g − c) + 1))²)` (Cook and Torrance 1982).
//!
//! The errors are over the cosine `c` of the angle of incidence: the largest on a fine grid, the
//! mean over `c` taken evenly (which is even in solid angle over the hemisphere: `dω = dc dφ`),
//! weighted by `2c` (the projected solid angle, what an evenly lit surface reflects), and over
//! the angle itself taken evenly. Not modelled: f32 (the tests hold the mirror to the GLSL),
//! the materials' wetness below 1, and polarisation.

/// Water's and glass's indices, from air.
pub const WATER: f64 = 1.333;
pub const GLASS: f64 = 1.5;
/// `FRESNEL_F0_WATER` of `includes/fresnel.glsl`.
pub const F0_WATER: f64 = 0.02;
/// The glass material's F0 (`materials/glass/glass.toml`).
pub const F0_GLASS: f64 = 0.04;
/// The street materials' bias (`fresnel_power_term(n, v, fresnel_power, 0.04, wetness)`).
pub const POWER_BIAS: f64 = 0.04;
/// Their `fresnel_power` defaults.
pub const POWERS: [f64; 4] = [3.0, 4.0, 5.0, 6.0];

/// The exact reflectance at cosine `c` (clamped to [0, 1]) for relative index `n` > 1.
pub fn exact(n: f64, c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    let g = (n * n - 1.0 + c * c).sqrt();
    let a = (g - c) / (g + c);
    let b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    0.5 * a * a * (1.0 + b * b)
}

/// The reflectance at normal incidence, `((n − 1)/(n + 1))²`.
pub fn f0(n: f64) -> f64 {
    ((n - 1.0) / (n + 1.0)).powi(2)
}

/// `fresnel_schlick(c, f0)`.
pub fn schlick(f0: f64, c: f64) -> f64 {
    let m = 1.0 - c.clamp(0.0, 1.0);
    let f = f0.clamp(0.0, 1.0);
    let m2 = m * m;
    f + (1.0 - f) * (m2 * m2 * m)
}

/// `fresnel_power_term` at `dot(n, v) = c`.
pub fn power_term(power: f64, bias: f64, scale: f64, c: f64) -> f64 {
    (bias + scale * (1.0 - c.clamp(0.0, 1.0)).powf(power.max(1e-3))).clamp(0.0, 1.0)
}

/// An approximation against the exact reflectance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FresnelError {
    /// The largest |Δ| over `c` in [0, 1].
    pub max: f64,
    /// Where it is, as a cosine.
    pub at: f64,
    /// The mean |Δ| with `c` even (even in solid angle).
    pub mean_solid: f64,
    /// The mean |Δ| weighted by `2c` (projected solid angle).
    pub mean_projected: f64,
    /// The mean |Δ| with the angle even.
    pub mean_angle: f64,
}

/// Grid points a mean or maximum takes.
pub const SAMPLES: u32 = 100_000;

/// `f` against the exact reflectance for index `n`.
pub fn measure(n: f64, f: impl Fn(f64) -> f64) -> FresnelError {
    let mut e = FresnelError { max: 0.0, at: 0.0, mean_solid: 0.0, mean_projected: 0.0, mean_angle: 0.0 };
    let count = f64::from(SAMPLES);
    for j in 0..=SAMPLES {
        let c = f64::from(j) / count;
        let d = (f(c) - exact(n, c)).abs();
        if d > e.max {
            e.max = d;
            e.at = c;
        }
    }
    // Midpoint sums for the means.
    for j in 0..SAMPLES {
        let u = (f64::from(j) + 0.5) / count;
        let d = |c: f64| (f(c) - exact(n, c)).abs();
        e.mean_solid += d(u) / count;
        e.mean_projected += 2.0 * u * d(u) / count;
        e.mean_angle += d((u * std::f64::consts::FRAC_PI_2).cos()) / count;
    }
    e
}
