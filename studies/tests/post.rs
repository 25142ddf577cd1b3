//! The post studies (`studies/src/post`): the Kawase glow's CPU mirror against its closed-form
//! variances and the Gaussian, the glow effect's `passes` choosing its passes in the resolved
//! frame, the tone-map spline's mirror against the library's GLSL on lavapipe, and the Fresnel
//! terms against the exact equations (and the GLSL). The report's sections themselves are
//! written by the ignored test at the end.

#[path = "../../runtime/tests/common/mod.rs"]
mod common;

use std::path::Path;

use downpour_dsl::build::{self, LibraryPaths};
use downpour_dsl::frame::Culled;
use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::scene::SceneValue;
use downpour_dsl::scene_parse::load_scene;
use downpour_runtime::Device;
use downpour_studies::post::glow::{self, axis_response, kawase_chain, kawase_pass, pass_variance, Glow, Upsample};
use downpour_studies::post::report::{glow_rows, sequences};
use downpour_studies::post::{fresnel, tonemap, Function, ScalarKernel};
use downpour_studies::reflections::streak::Kernel;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repository root")
}

fn kernel(device: &Device) -> ScalarKernel {
    let includes = IncludeLibrary::load(&root().join("includes"), "includes")
        .unwrap_or_else(|d| panic!("loading the include library:\n{}", d.render()));
    ScalarKernel::new(device, &includes).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn each_kawase_pass_and_the_effects_glow_have_their_hand_derived_variances() {
    for i in 0..8 {
        let k = kawase_pass(i);
        assert!((k.mass() - 1.0).abs() < 1e-15);
        assert!((k.variance() - pass_variance(i)).abs() < 1e-12, "pass {i}: {} against i² + i + ½", k.variance());
    }
    // Offsets 0 to 3: 0.5 + 2.5 + 6.5 + 12.5 = 22 texels², plus the B-spline's ⅓, times 16.
    let halo = Glow::halo(&glow::USED, Upsample::BSpline).psf();
    assert!((halo.mass() - 1.0).abs() < 1e-12, "the halo keeps the light's energy: {}", halo.mass());
    assert!((halo.variance_x() - 16.0 * (22.0 + 1.0 / 3.0)).abs() < 1e-9, "halo: {}", halo.variance_x());
    // The core: one pass (0.5) and the spline, 16 · (0.5 + ⅓); the effect mixes them half and half.
    let effect = Glow { offsets: glow::USED.to_vec(), core: glow::CORE, up: Upsample::BSpline }.psf();
    let expected = 0.5 * 16.0 * (22.0 + 1.0 / 3.0) + 0.5 * 16.0 * (0.5 + 1.0 / 3.0);
    assert!((effect.variance_x() - expected).abs() < 1e-9, "the effect's glow: {}", effect.variance_x());
    // Averaged over a point's places in its 4×4 block, the box adds (4² − 1) / 12 pixels².
    let averaged = Glow::halo(&glow::USED, Upsample::BSpline).averaged_psf();
    assert!((averaged.variance_x() - (halo.variance_x() + 1.25)).abs() < 1e-9, "{}", averaged.variance_x());
}

#[test]
fn the_upsamples_are_normalised() {
    // A constant quarter-size glow comes back constant at every pixel, with either upsample.
    let constant = Kernel { origin: -20, weights: vec![1.0; 41] };
    for up in [Upsample::BSpline, Upsample::Bilinear] {
        let r = axis_response(&constant, up);
        for o in -40..40 {
            // The downsample's quarter of a point on one axis: 0.25 a texel.
            assert!((r.at(o) - 0.25).abs() < 1e-15, "{up:?} at pixel {o}: {}", r.at(o));
        }
        // A point's response on one axis sums to one.
        let point = axis_response(&kawase_chain(&[]), up);
        assert!((point.mass() - 1.0).abs() < 1e-15, "{up:?}: {}", point.mass());
    }
}

#[test]
fn the_halo_approaches_the_gaussian_as_passes_are_added() {
    let rows = glow_rows();
    let plain: Vec<_> =
        rows.iter().filter(|r| r.glow.core == 0.0 && r.glow.offsets.windows(2).all(|w| w[1] == w[0] + 1)).collect();
    assert_eq!(plain.len(), 6, "offsets 0 to n − 1 for n = 2 to 7");
    for pair in plain.windows(2) {
        let (a, b) = (&pair[0].error.gaussian, &pair[1].error.gaussian);
        assert!(b.l2 < a.l2, "{:?} → {:?}: L2 {:.3} → {:.3}", pair[0].glow.offsets, pair[1].glow.offsets, a.l2, b.l2);
    }
    // The largest difference does not fall at every pass (five passes' is above four's), but
    // seven passes are far closer than two.
    let (first, last) = (&plain[0].error.gaussian, &plain[plain.len() - 1].error.gaussian);
    assert!(last.max < 0.25 * first.max, "{first:?} → {last:?}");
    // The effect's halo, at the figures the report gives.
    let used = plain.iter().find(|r| r.glow.offsets == glow::USED).expect("the effect's sequence");
    assert!(used.error.gaussian.max < 0.2 && used.error.gaussian.l2 < 0.22, "{:?}", used.error.gaussian);
    assert!(used.error.grid.l1 > 0.05, "the quarter-size grid shows: {:?}", used.error.grid);
}

/// The running glow passes of the toyshop scene with the glow's `passes` set to `n`, and the
/// resource version the mix's `wide` reads against the one the last of them writes.
fn glow_passes(n: Option<i64>) -> (Vec<String>, Option<usize>, Option<usize>) {
    let mut scene = load_scene(&root().join("scenes/toyshop/scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    if let Some(n) = n {
        let glow = scene.effects.iter_mut().find(|e| e.name == "glow").expect("the scene runs the glow");
        glow.params.retain(|(p, _, _)| p != "passes");
        glow.params.push(("passes".to_owned(), SceneValue::Int(n), 0..0));
    }
    let library = build::load_library(&LibraryPaths::in_repository(root())).unwrap_or_else(|d| panic!("{d}"));
    let frame = downpour_dsl::reach::resolve_frame(&scene, &library).unwrap_or_else(|d| panic!("{d}"));
    let running: Vec<_> =
        frame.passes.iter().filter(|p| p.name.starts_with("glow.kawase") && p.culled.is_none()).collect();
    for p in frame.passes.iter().filter(|p| p.name.starts_with("glow.kawase") && p.culled.is_some()) {
        assert!(matches!(p.culled, Some(Culled::Disabled(_))), "{}: {:?}", p.name, p.culled);
    }
    let mix = frame.passes.iter().find(|p| p.name == "glow.mix").expect("the mix");
    let wide = mix.reads.iter().find(|r| r.binding == "wide").and_then(|r| r.resource);
    let last = running.last().and_then(|p| p.writes.first()).map(|w| w.0);
    (running.iter().map(|p| p.name.clone()).collect(), wide, last)
}

#[test]
fn the_glow_runs_as_many_passes_as_its_passes_parameter_asks_for() {
    let (default, wide, last) = glow_passes(None);
    assert_eq!(default, ["glow.kawase_0", "glow.kawase_1", "glow.kawase_2", "glow.kawase_3"], "the chapter's four");
    assert_eq!(wide, last);
    for n in 2..=6 {
        let (passes, wide, last) = glow_passes(Some(n));
        assert_eq!(passes.len(), n as usize, "passes = {n}: {passes:?}");
        assert_eq!(wide, last, "passes = {n}: the mix reads what the last pass wrote ({passes:?})");
        assert!(wide.is_some());
    }
}

#[test]
fn the_spline_mirror_matches_the_librarys_glsl_and_the_defaults_lie_on_the_exposure_curve() {
    let (k, miss) = tonemap::fit_exposure();
    assert!((1.35..1.45).contains(&k) && miss < 0.005, "k = {k}, {miss} from the default points");
    let device = common::validating_device();
    {
        let mut kernel = kernel(&device);
        let px = tonemap::DEFAULT_X.map(|v| v as f32);
        let py = tonemap::DEFAULT_Y.map(|v| v as f32);
        let inputs: Vec<f32> = (0..48).map(|i| -0.5 + 17.0 * (i as f32 / 47.0).powi(2)).collect();
        let gpu = kernel.values(&device, Function::ToneSpline { px, py }, &inputs).expect("dispatch");
        for (x, g) in inputs.iter().zip(&gpu) {
            let cpu = tonemap::spline(&tonemap::DEFAULT_X, &tonemap::DEFAULT_Y, f64::from(*x));
            assert!((f64::from(*g) - cpu).abs() < 2e-6, "x = {x}: GLSL {g}, mirror {cpu}");
        }
        // At the control points the spline is the points.
        for (x, y) in tonemap::DEFAULT_X.iter().zip(&tonemap::DEFAULT_Y) {
            assert!((tonemap::spline(&tonemap::DEFAULT_X, &tonemap::DEFAULT_Y, *x) - y).abs() < 1e-12);
        }
    }
    common::finish(device);
}

#[test]
fn schlick_is_f0_head_on_and_within_the_reported_distance_of_the_exact_fresnel() {
    for n in [fresnel::WATER, fresnel::GLASS] {
        assert!((fresnel::exact(n, 1.0) - fresnel::f0(n)).abs() < 1e-15, "n = {n}: the exact F at normal incidence");
        assert!((fresnel::exact(n, 0.0) - 1.0).abs() < 1e-15, "n = {n}: grazing reflects everything");
    }
    assert_eq!(fresnel::schlick(fresnel::F0_WATER, 1.0), fresnel::F0_WATER);
    assert_eq!(fresnel::schlick(fresnel::F0_WATER, 0.0), 1.0);
    let water = fresnel::measure(fresnel::WATER, |c| fresnel::schlick(fresnel::F0_WATER, c));
    assert!(water.max < 0.06 && water.max > 0.05, "Schlick against water: {water:?}");
    assert!(water.at < 0.2, "largest near grazing: {water:?}");

    let device = common::validating_device();
    {
        let mut kernel = kernel(&device);
        let inputs: Vec<f32> = (0..=32).map(|i| i as f32 / 32.0).collect();
        let mirror = |function: &Function, c: f64| match *function {
            Function::Schlick { f0 } => fresnel::schlick(f64::from(f0), c),
            Function::Power { power, bias, scale } => {
                fresnel::power_term(f64::from(power), f64::from(bias), f64::from(scale), c)
            }
            Function::Exact { eta } => fresnel::exact(f64::from(eta), c),
            _ => unreachable!("only the Fresnel terms here"),
        };
        let cases = [
            Function::Schlick { f0: 0.02 },
            Function::Power { power: 5.0, bias: 0.04, scale: 1.0 },
            Function::Exact { eta: 1.333 },
        ];
        for function in &cases {
            let gpu = kernel.values(&device, *function, &inputs).expect("dispatch");
            for (c, g) in inputs.iter().zip(&gpu) {
                let want = mirror(function, f64::from(*c));
                assert!((f64::from(*g) - want).abs() < 2e-6, "{function:?} at cos {c}: GLSL {g}, mirror {want}");
            }
        }
    }
    common::finish(device);
}

#[test]
fn the_study_covers_the_sequences_the_effect_takes() {
    // The effect's `passes` takes 2 to 6: offsets 0 to passes − 1, each a row of the study.
    let seqs = sequences();
    for n in 2..=6u32 {
        assert!(seqs.contains(&(0..n).collect()), "offsets 0 to {}", n - 1);
    }
}

/// The post sections of the accuracy report, written on their own (about 6 s on lavapipe):
/// four sections and both plots. With `DOWNPOUR_POST_REPORT` set they go there, and
/// `-- --nocapture` prints the markdown.
#[test]
fn the_post_sections_are_written_with_their_plots() {
    let temp = tempfile::tempdir().expect("a temporary folder");
    let out = std::env::var_os("DOWNPOUR_POST_REPORT").map_or(temp.path().to_owned(), Into::into);
    std::fs::create_dir_all(&out).expect("the output folder");
    let device = Device::new(downpour_runtime::vulkan::DeviceOptions::default()).expect("a device");
    let mut md = String::new();
    let includes = root().join("includes");
    downpour_studies::post::report::write_sections(&mut md, &out, &device, &includes, "downpour report accuracy")
        .unwrap_or_else(|e| panic!("{e}"));
    println!("{md}");
    for png in ["accuracy-post-glow.png", "accuracy-post-tonemap.png"] {
        assert!(out.join(png).is_file(), "{png}");
        assert!(md.contains(png), "the markdown shows {png}");
    }
    assert_eq!(md.matches("\n## ").count() + usize::from(md.starts_with("## ")), 5, "five sections");
    assert!(md.contains("## Post: the HDR target's format against banding"), "the banding section");
}

/// Banding on the smooth dark gradient of `scenes/test_gradient`, before and after: with the
/// scene target and its copies in `rgb10a2` the dark part jumps many codes between neighbours
/// and shows few levels; with the library's half floats it is smooth (measured on lavapipe:
/// 16 codes and 18 levels before, 3 and 45 after). Rendered on the validating device.
#[test]
fn half_floats_keep_a_dark_gradient_smooth_where_ten_bits_band_it() {
    let options = downpour_runtime::vulkan::DeviceOptions { validate: true, ..Default::default() };
    let device = Device::new(options).expect("a validating device");
    let (before, after) =
        downpour_studies::post::gradient::before_and_after(&device, root()).unwrap_or_else(|e| panic!("{e}"));
    assert!(device.validation_messages().is_empty(), "{:?}", device.validation_messages());
    assert!(after.dark_pixels > 2000 && before.dark_pixels > 2000, "too little dark gradient: {before:?} {after:?}");
    assert!(after.largest_jump <= 3 && after.levels >= 30, "half floats band the gradient: {after:?}");
    assert!(
        before.largest_jump >= 2 * after.largest_jump && before.levels * 2 <= after.levels,
        "10 bits do not band it: {before:?} against {after:?}"
    );
}
