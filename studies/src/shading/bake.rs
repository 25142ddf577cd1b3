//! The lightmap bake's noise against its sample count (`assets/src/bake.rs`): the one random
//! term of a texel is its ambient occlusion, the unoccluded fraction of `ao_rays` stratified
//! cosine-weighted rays (8 strata across the radius, `ao_rays / 8` around), times the scene's
//! ambient; the direct light is one shadow ray per light, the same at every count.
//!
//! The scene is baked by the library's own [`bake_objects`] at each count and at a reference
//! count, and every covered texel (dilated gutter texels left out) compared in linear units
//! before the RGBS encoding. The bake seeds each texel from its object's index and its own, so
//! a bake is the same numbers every time; a *second seed* is the same scene with its objects
//! listed one place later (each object's index, hence every texel's random numbers, changes;
//! the geometry does not): half the mean square difference of the two bakes is the noise's
//! variance at that count, measured without the reference.

use std::time::Instant;

use downpour_assets::bake::{bake_objects, BakeOptions, BakedObject};
use downpour_dsl::scene::Scene;
use downpour_dsl::Diagnostics;

/// The sample counts of the report (`ao_rays`; the bake rounds up to a multiple of 8, so 4 would
/// be 8).
pub const RAYS: [u32; 4] = [8, 16, 64, 256];
/// The reference's: its noise is a tenth of the 256 rays' (at the measured rate), 0.5% of
/// their error.
pub const REFERENCE_RAYS: u32 = 4096;
/// Bakes timed per count (the median is reported).
pub const REPEATS: usize = 3;

/// The rays a bake of `ao_rays` traces per texel.
pub fn rays_traced(ao_rays: u32) -> u32 {
    8 * ao_rays.div_ceil(8).max(1)
}

/// One sample count's errors against the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakeRow {
    pub ao_rays: u32,
    /// RMS over covered texels and channels of the difference, over the reference's mean.
    pub rms_relative: f64,
    /// The mean over covered texels of |Δ| / reference (the channels summed; unlit texels left
    /// out).
    pub mean_relative: f64,
    /// The RMS of the ambient-occlusion difference (Δ over the scene's ambient), 0..1 units.
    pub ao_rms: f64,
    /// The same noise from two seeds, `RMS(bake − bake') / √2`, without the reference.
    pub seeds_rms: f64,
    /// The bake's CPU milliseconds, median of the repeats.
    pub ms: f64,
}

/// The study's results.
#[derive(Clone, Debug, Default)]
pub struct BakeStudy {
    pub rows: Vec<BakeRow>,
    pub reference_rays: u32,
    pub reference_ms: f64,
    pub texels: usize,
    pub threads: usize,
}

impl BakeStudy {
    /// The least-squares slope of ln(AO RMS) against ln(rays traced).
    pub fn slope(&self) -> f64 {
        let points: Vec<(f64, f64)> = self.rows.iter().map(|r| (f64::from(rays_traced(r.ao_rays)), r.ao_rms)).collect();
        super::pcf::log_slope(&points)
    }
}

/// The same scene, its objects one place later in the list (the last first).
fn reseeded(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.objects.rotate_right(1);
    s
}

/// Covered texels' values, object by object in `names`' order.
fn covered(baked: &[BakedObject], names: &[String]) -> Vec<[f32; 3]> {
    names
        .iter()
        .filter_map(|n| baked.iter().find(|b| &b.name == n))
        .flat_map(|b| b.light.iter().zip(&b.points).filter(|(_, p)| p.is_some()).map(|(l, _)| *l))
        .collect()
}

fn timed(scene: &Scene, options: &BakeOptions, repeats: usize) -> Result<(Vec<BakedObject>, f64), Diagnostics> {
    let mut times = Vec::new();
    let mut out = Vec::new();
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        out = bake_objects(scene, options)?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok((out, times[times.len() / 2]))
}

/// Bakes `scene` at every one of `rays` and at `reference_rays` with `threads` threads, the
/// counts' bakes `repeats` times each (the reference once).
pub fn bake_noise(
    scene: &Scene,
    rays: &[u32],
    reference_rays: u32,
    threads: usize,
    repeats: usize,
) -> Result<BakeStudy, Diagnostics> {
    let names: Vec<String> = scene.objects.iter().map(|o| o.name.clone()).collect();
    let options = |ao_rays| BakeOptions { threads: Some(threads), ao_rays };
    let (reference, reference_ms) = timed(scene, &options(reference_rays), 1)?;
    let reference = covered(&reference, &names);
    let ambient: f64 = scene.ambient.iter().map(|&a| f64::from(a)).sum();
    let mean: f64 =
        reference.iter().flatten().map(|&v| f64::from(v)).sum::<f64>() / (3 * reference.len()).max(1) as f64;
    let other = reseeded(scene);
    let mut rows = Vec::new();
    for &ao_rays in rays {
        let (baked, ms) = timed(scene, &options(ao_rays), repeats)?;
        let baked = covered(&baked, &names);
        let second = covered(&bake_objects(&other, &options(ao_rays))?, &names);
        let (mut sq, mut rel, mut lit, mut ao_sq, mut seed_sq) = (0.0, 0.0, 0usize, 0.0, 0.0);
        for ((b, r), s) in baked.iter().zip(&reference).zip(&second) {
            let d: [f64; 3] = [0, 1, 2].map(|c| f64::from(b[c]) - f64::from(r[c]));
            let e: [f64; 3] = [0, 1, 2].map(|c| f64::from(b[c]) - f64::from(s[c]));
            sq += d.iter().map(|d| d * d).sum::<f64>();
            let total: f64 = r.iter().map(|&v| f64::from(v)).sum();
            if total > 0.0 {
                rel += d.iter().sum::<f64>().abs() / total;
                lit += 1;
            }
            if ambient > 0.0 {
                ao_sq += (d.iter().sum::<f64>() / ambient).powi(2);
                seed_sq += (e.iter().sum::<f64>() / ambient).powi(2);
            }
        }
        let n = reference.len().max(1) as f64;
        rows.push(BakeRow {
            ao_rays,
            rms_relative: (sq / (3.0 * n)).sqrt() / mean,
            mean_relative: rel / lit.max(1) as f64,
            ao_rms: (ao_sq / n).sqrt(),
            seeds_rms: (seed_sq / (2.0 * n)).sqrt(),
            ms,
        });
    }
    Ok(BakeStudy { rows, reference_rays, reference_ms, texels: reference.len(), threads })
}
