//! The ripple normals' Sobel filter on the CPU, in f64, as `materials/water/water_normals.toml`
//! computes it: the 3×3 heights around a cell, `gx = ((h₂ + 2h₅ + h₈) − (h₀ + 2h₃ + h₆)) / 8`
//! (and `gy` the same down the columns), the normal `normalize(−slope, 1)`, stored in an RGBA8
//! map as `n · 0.5 + 0.5` and decoded by the puddles as `texel · 2 − 1`, normalised
//! (`puddle_ripple_normal` of `includes/wet.glsl`).
//!
//! Against the analytic normal of a standing wave `z = (S / k) sin(k x + φ) sin(k y + ψ)` sampled
//! at the cells (`k = 2π / λ`, λ in cells, its largest slope `S` after the effect's
//! `normal_scale`, which only scales the slope): in closed form the filter's slope is the
//! analytic one times `sin k / k · (1 + cos k) / 2`, the central difference's `sin k / k` and
//! Sobel's cross-smoothing `(1 + cos k) / 2`, so its relative error is `5k²/12 + O(k⁴)`: second
//! order, and Sobel's smoothing is `k²/4` of it, the central difference's alone `k²/6`.
//!
//! Not modelled: the lattice's boundary (every cell of the study is an interior cell, the
//! heights the analytic wave's, not a simulated lattice's), the f32 arithmetic of the shader,
//! the clamp of the slope at ±1e4 (never reached here).

/// Wavelengths of the study, cells.
pub const WAVELENGTHS: [f64; 9] = [4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0, 64.0];
/// The standing wave's largest slope (a 26.6° tilt).
pub const MAX_SLOPE: f64 = 0.5;
/// Cells along a side of the window the errors are taken over (two wavelengths at the longest).
pub const WINDOW: usize = 128;
/// Bytes a cell of the normal map (RGBA8) and of the lattice (RG32F).
pub const NORMAL_BYTES: u64 = 4;
pub const LATTICE_BYTES: u64 = 8;
/// The phases of the wave, radians (off the lattice, so no crest sits on a cell by symmetry).
const PHASE: [f64; 2] = [0.3, 0.7];

type Vec3 = [f64; 3];

fn normalize(v: Vec3) -> Vec3 {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

/// The angle between two unit vectors, degrees (by `atan2(|a × b|, a · b)`, exact near 0).
pub fn angle_degrees(a: Vec3, b: Vec3) -> f64 {
    let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let s = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    s.atan2(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).to_degrees()
}

/// The normal through the RGBA8 map: `round(255 · (n · 0.5 + 0.5))`, then `· 2 − 1`, normalised.
pub fn through_8_bits(n: Vec3) -> Vec3 {
    normalize(n.map(|c| ((c * 0.5 + 0.5).clamp(0.0, 1.0) * 255.0).round() / 255.0 * 2.0 - 1.0))
}

/// The largest angle the 8-bit map can turn a normal by: each decoded component is within
/// 1/255 of the normal's, so the decoded vector is within √3/255 of it.
pub fn quantisation_bound_degrees() -> f64 {
    (3f64.sqrt() / 255.0).asin().to_degrees()
}

/// The closed-form factors on the slope at wavenumber `k` (radians a cell): the central
/// difference's and Sobel's.
pub fn slope_factors(k: f64) -> (f64, f64) {
    let central = k.sin() / k;
    (central, central * (1.0 + k.cos()) / 2.0)
}

/// One wavelength's errors, degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SobelRow {
    pub wavelength: f64,
    /// Sobel's normal against the analytic one: mean and largest angle over the window.
    pub sobel_mean: f64,
    pub sobel_max: f64,
    /// The plain central difference `(h₅ − h₃) / 2` (for comparison: 4 fetches instead of 8).
    pub central_mean: f64,
    pub central_max: f64,
    /// The analytic normal through the 8-bit map alone: the encoding's floor.
    pub quantised_mean: f64,
    pub quantised_max: f64,
    /// Sobel's normal through the 8-bit map against the analytic one: what the puddles read.
    pub stored_mean: f64,
    pub stored_max: f64,
}

/// The study at `wavelength` cells over a `window`² block of cells.
pub fn measure(wavelength: f64, window: usize) -> SobelRow {
    let k = std::f64::consts::TAU / wavelength;
    let a = MAX_SLOPE / k;
    let h = |i: i64, j: i64| a * (k * i as f64 + PHASE[0]).sin() * (k * j as f64 + PHASE[1]).sin();
    let mut row = SobelRow { wavelength, ..SobelRow::default() };
    for j in 0..window as i64 {
        for i in 0..window as i64 {
            let zx = a * k * (k * i as f64 + PHASE[0]).cos() * (k * j as f64 + PHASE[1]).sin();
            let zy = a * k * (k * i as f64 + PHASE[0]).sin() * (k * j as f64 + PHASE[1]).cos();
            let exact = normalize([-zx, -zy, 1.0]);
            // h[jj * 3 + ii] = the height at (i + ii − 1, j + jj − 1), as the material reads it.
            let c: Vec<f64> = (0..9).map(|n| h(i + n % 3 - 1, j + n / 3 - 1)).collect();
            let gx = ((c[2] + 2.0 * c[5] + c[8]) - (c[0] + 2.0 * c[3] + c[6])) / 8.0;
            let gy = ((c[6] + 2.0 * c[7] + c[8]) - (c[0] + 2.0 * c[1] + c[2])) / 8.0;
            let sobel = normalize([-gx, -gy, 1.0]);
            let central = normalize([-(c[5] - c[3]) / 2.0, -(c[7] - c[1]) / 2.0, 1.0]);
            let errors = [
                angle_degrees(exact, sobel),
                angle_degrees(exact, central),
                angle_degrees(exact, through_8_bits(exact)),
                angle_degrees(exact, through_8_bits(sobel)),
            ];
            let fields = [
                (&mut row.sobel_mean, &mut row.sobel_max),
                (&mut row.central_mean, &mut row.central_max),
                (&mut row.quantised_mean, &mut row.quantised_max),
                (&mut row.stored_mean, &mut row.stored_max),
            ];
            for ((mean, max), e) in fields.into_iter().zip(errors) {
                *mean += e;
                *max = max.max(e);
            }
        }
    }
    let cells = (window * window) as f64;
    for mean in [&mut row.sobel_mean, &mut row.central_mean, &mut row.quantised_mean, &mut row.stored_mean] {
        *mean /= cells;
    }
    row
}

/// Every wavelength of [`WAVELENGTHS`] over a [`WINDOW`]² block.
pub fn rows() -> Vec<SobelRow> {
    WAVELENGTHS.iter().map(|&w| measure(w, WINDOW)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_8_bit_map_tilts_a_flat_normal_by_a_step() {
        // 0.5 · 255 = 127.5 rounds to 128: the flat normal's x and y decode to 1/255, not 0.
        let n = through_8_bits([0.0, 0.0, 1.0]);
        let tilt = (2f64.sqrt() / 255.0).atan().to_degrees();
        assert!((angle_degrees([0.0, 0.0, 1.0], n) - tilt).abs() < 1e-9);
        assert!(tilt < quantisation_bound_degrees());
    }
}
