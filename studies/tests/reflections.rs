//! The reflections' numerics (issue 10), on the CPU: the two-pass streak's model conserves
//! mass, its variance is the closed form's, it is the shader's taps (checked against a
//! tap-by-tap bilinear evaluation), more taps spread over ±3σ bring it nearer the Gaussian, and
//! the half-size buffer stays within a stated distance of a full-size one at the effect's
//! defaults. The study's full-size copy of the effect is checked to be what it claims, and the
//! material to loop as the model and the report assume.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use downpour_dsl::effect_parse::parse_effect;
use downpour_dsl::SourceFile;
use downpour_studies::reflections::render::{
    accepts, default_streak, full_size_effect_text, library_effect, EFFECT_FILE, STREAK_MATERIAL_FILE,
};
use downpour_studies::reflections::report::{resample_rows, streak_rows, SpacingRule, TAPS};
use downpour_studies::reflections::resample::{self, half_against_full, Downsample};
use downpour_studies::reflections::streak::{measure, Streak, MAX_TAPS};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the workspace").to_path_buf()
}

fn defaults() -> Streak {
    default_streak(&library_effect(&repo()).unwrap_or_else(|e| panic!("{e}")))
}

/// Streaks of every kind: whole and fractional spacings, a clamped tap count, no width.
fn streaks() -> Vec<Streak> {
    let mut v = vec![
        defaults(),
        Streak { sigma: 8.0, taps: 8, spacing: 1.25 },
        Streak { sigma: 3.0, taps: 5, spacing: 0.7 },
        Streak { sigma: 20.0, taps: 40, spacing: 2.3 },
        Streak { sigma: 0.0, taps: 8, spacing: 1.25 },
        Streak { sigma: 8.0, taps: 0, spacing: 1.25 },
    ];
    v.extend(TAPS.iter().map(|&t| Streak::covering(8.0, t, 3.0)));
    v
}

#[test]
fn the_two_passes_conserve_mass_and_are_centred() {
    for s in streaks() {
        let k = s.two_pass();
        assert!((k.mass() - 1.0).abs() < 1e-12, "{s:?}: mass {}", k.mass());
        assert!(k.mean().abs() < 1e-10, "{s:?}: centred at {}", k.mean());
        assert!(k.weights.iter().all(|w| *w >= 0.0), "{s:?}: a negative weight");
    }
}

#[test]
fn the_variance_is_the_closed_forms() {
    for s in streaks() {
        let k = s.two_pass();
        assert!((k.variance() - 2.0 * s.variance()).abs() < 1e-9 * (1.0 + k.variance()), "{s:?}");
    }
    // By hand: one tap a side half a texel out, each split evenly between two texels.
    let s = Streak { sigma: 1.0, taps: 1, spacing: 0.5 };
    let w = (-0.125f64).exp();
    let one_pass = 2.0 * w * (0.25 + 0.25) / (1.0 + 2.0 * w);
    assert!((s.variance() - one_pass).abs() < 1e-15);
    assert!((s.kernel().variance() - one_pass).abs() < 1e-15);
    // Taps past REFLECTION_MAX_TAPS are clamped as the shader clamps them.
    assert_eq!(Streak { sigma: 20.0, taps: 40, spacing: 2.3 }.taps_used(), MAX_TAPS);
}

/// The pass as the shader runs it: at each texel, every tap's bilinear sample of the column
/// (clamped at its ends), weighted and normalised.
fn shader_pass(s: &Streak, column: &[f64]) -> Vec<f64> {
    let n = s.taps_used() as i32;
    let bilinear = |t: f64| {
        let i = t.floor();
        let f = t - i;
        let at = |j: f64| column[(j.max(0.0) as usize).min(column.len() - 1)];
        at(i) * (1.0 - f) + at(i + 1.0) * f
    };
    (0..column.len())
        .map(|y| {
            let (mut sum, mut total) = (0.0, 0.0);
            for i in -n..=n {
                let w = s.weight(i);
                sum += w * bilinear(y as f64 + f64::from(i) * s.spacing);
                total += w;
            }
            sum / total
        })
        .collect()
}

#[test]
fn the_kernel_is_the_shaders_taps() {
    // A column with an impulse, a step and a few bright rows, far from its ends.
    let mut column = vec![0.0; 400];
    column[120] = 1.0;
    for v in &mut column[200..280] {
        *v = 0.5;
    }
    column[300] = 3.0;
    column[303] = 2.0;
    for s in streaks() {
        let once = shader_pass(&s, &column);
        let twice = shader_pass(&s, &once);
        let k = s.two_pass();
        for (y, shader) in twice.iter().enumerate().take(340).skip(100) {
            let model = k.apply_at(&column, y as i64);
            assert!((model - shader).abs() < 1e-12, "{s:?} at {y}: {model} against the shader's {shader}");
        }
    }
}

#[test]
fn more_taps_over_three_sigma_come_nearer_the_gaussian() {
    let rows = streak_rows(&defaults());
    let covering: Vec<_> = rows.iter().filter(|r| r.rule == SpacingRule::Covering).collect();
    assert_eq!(covering.len(), TAPS.len());
    for pair in covering.windows(2) {
        let (a, b) = (&pair[0].error, &pair[1].error);
        assert!(
            b.impulse_rms < a.impulse_rms && b.impulse_max < a.impulse_max,
            "{} taps: RMS {:.3e}, {} taps: {:.3e}",
            pair[0].streak.taps,
            a.impulse_rms,
            pair[1].streak.taps,
            b.impulse_rms
        );
    }
    // Spread over ±3σ the variance is 2σ² to within the truncation's 3%.
    for r in &covering {
        let nominal = 2.0 * r.streak.sigma.powi(2);
        assert!((r.error.variance / nominal - 1.0).abs() < 0.03, "{:?}: variance {}", r.streak, r.error.variance);
    }
    // At the default spacing more taps reach further: the variance grows towards 2σ².
    let default: Vec<_> = rows.iter().filter(|r| r.rule == SpacingRule::Default).collect();
    for pair in default.windows(2) {
        assert!(pair[1].error.variance > pair[0].error.variance);
        assert!(pair[1].error.variance < 2.0 * pair[1].streak.sigma.powi(2));
    }
    // The Gaussian sampled finely enough: 16 taps 1.25 texels apart at σ = 8 are within 3% of it.
    let fine = measure(&Streak { sigma: 8.0, taps: 16, spacing: 1.25 });
    assert!(fine.impulse_rms < 0.03 && fine.impulse_max < 0.03, "{fine:?}");
}

#[test]
fn the_half_size_buffer_is_near_a_full_size_one_at_the_defaults() {
    let streak = defaults();
    let all = resample::scene();
    let boxed = half_against_full(&all, &streak, Downsample::Box);
    let point = half_against_full(&all, &streak, Downsample::Point);
    // Stated bounds: RMS within 5% of the peak, no pixel off by half of it.
    for (how, e) in [("box", &boxed), ("point", &point)] {
        assert!(e.rms < 0.05, "{how}: RMS {:.3e} of the peak", e.rms);
        assert!(e.max < 0.5, "{how}: max {:.3e} of the peak", e.max);
    }
    // The 2×2 mean and the bilinear read are normalised: the radiance is kept, but for what the
    // clamp at the bottom edge (which the lamp post's streak reaches) moves.
    assert!(boxed.energy.abs() < 1e-6, "box energy {:.3e}", boxed.energy);
    // Every shape is in the report's rows.
    assert_eq!(resample_rows(&streak).len(), resample::shapes().len() + 1);
}

#[test]
fn the_study_copy_changes_only_what_it_claims() {
    let effect = std::fs::read_to_string(repo().join(EFFECT_FILE)).unwrap();
    let full = full_size_effect_text(&effect).unwrap_or_else(|e| panic!("{e}"));
    assert!(!full.contains("size = \"half\"") && full.contains("size = \"output\""));
    assert_eq!(full.lines().count(), effect.lines().count() + 1, "one comment line more");
    let changed: Vec<_> = effect.lines().zip(full.lines().skip(1)).filter(|(a, b)| a != b).collect();
    assert!(changed.iter().all(|(a, _)| a.contains("size = \"half\"") || a.starts_with("spacing ")), "{changed:?}");
    // The full-size copy takes the half-size defaults' kernel in its own texels: twice the spacing.
    let library = library_effect(&repo()).unwrap_or_else(|e| panic!("{e}"));
    let copy =
        parse_effect(Arc::new(SourceFile::new("reflections_full.effect.toml", "reflections_full.effect.toml", full)))
            .unwrap_or_else(|e| panic!("{e:?}"));
    let range = |e: &downpour_dsl::effect::Effect| e.param("spacing").and_then(|p| p.range).expect("a spacing range");
    assert_eq!(range(&copy), (range(&library).0, 2.0 * range(&library).1));
    let d = default_streak(&library);
    let doubled = Streak { sigma: 2.0 * d.sigma, spacing: 2.0 * d.spacing, ..d };
    assert!(accepts(&library, &d) && accepts(&copy, &doubled) && !accepts(&library, &doubled));
}

/// The model's pass and the report's cost line assume the shader's loop: `taps` clamped to
/// `REFLECTION_MAX_TAPS`, one texture sample per tap over `−taps ..= taps`.
#[test]
fn the_material_loops_over_the_taps_it_takes() {
    let material = std::fs::read_to_string(repo().join(STREAK_MATERIAL_FILE)).unwrap();
    assert!(material.contains("int taps = clamp(params.taps, 0, REFLECTION_MAX_TAPS);"));
    assert!(material.contains("for (int i = -taps; i <= taps; ++i) {"));
    assert_eq!(material.matches("texture(").count(), 1, "one sample a tap");
    let includes = std::fs::read_to_string(repo().join("includes/reflections.glsl")).unwrap();
    assert!(
        includes.contains(&format!("const int REFLECTION_MAX_TAPS = {MAX_TAPS};")),
        "REFLECTION_MAX_TAPS is {MAX_TAPS}"
    );
}
