//! The raindrop studies (`studies/src/rain`): the library's drag update from
//! `includes/particles.glsl`, compiled into the study's kernel and run on lavapipe with
//! validation on, against the closed form; explicit Euler failing where it must; the quadratic
//! reference; and collision tunnelling through a thin awning.

#[path = "../../runtime/tests/common/mod.rs"]
mod common;

use std::path::Path;

use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::Device;
use downpour_studies::rain::collision::OCCLUSION_BIAS;
use downpour_studies::rain::fall::GRAVITY;
use downpour_studies::rain::report::{fall_rows, stiff_cases, study_drop, WIND};
use downpour_studies::rain::{
    tunnelling, CollisionTest, FallCase, FallKernel, FallMethod, OcclusionMap, Slab, TunnellingSetup,
};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repository root")
}

fn kernel(device: &Device) -> FallKernel {
    let includes = IncludeLibrary::load(&root().join("includes"), "includes")
        .unwrap_or_else(|d| panic!("loading the include library:\n{}", d.render()));
    FallKernel::new(device, &includes).unwrap_or_else(|e| panic!("{e}"))
}

/// One f32 rounding a step: what the library's update may accumulate over `steps` steps.
fn f32_budget(steps: u32) -> f64 {
    f64::from(steps) * f64::from(f32::EPSILON)
}

#[test]
fn the_library_update_is_exact_to_f32_rounding_and_never_overshoots_at_kdt_100() {
    let device = common::validating_device();
    let mut kernel = kernel(&device);
    let dt = 1.0 / 60.0;
    let case = FallCase::linear(100.0 / dt, WIND, dt, 120);
    let gpu = kernel.trajectories(&device, &[case]).expect("dispatch").remove(0);
    let cpu = case.run::<f32>(FallMethod::Exact);
    for (what, run) in [("GPU", &gpu), ("CPU f32 mirror", &cpu)] {
        assert_eq!(run.velocities.len(), 120, "{what}: one state a step");
        let error = case.error(run);
        assert!(
            error.worst() < f32_budget(case.steps),
            "{what}: k·dt = 100 position error {:.2e}, velocity error {:.2e}",
            error.position,
            error.velocity
        );
        for (n, (x, v)) in run.positions.iter().zip(&run.velocities).enumerate() {
            for c in 0..3 {
                let t = case.terminal[c];
                assert!(x[c].is_finite() && v[c].is_finite(), "{what}: step {n} is not finite");
                // From rest, the velocity goes from 0 towards terminal and never past it.
                let slack = 1e-6 * t.abs();
                assert!(
                    v[c] >= t.min(0.0) - slack && v[c] <= t.max(0.0) + slack,
                    "{what}: step {n}, axis {c}: v = {} past terminal {t}",
                    v[c]
                );
            }
        }
    }
    // The mirror is the GPU's arithmetic up to the device's exp.
    let apart = case.error(&gpu).worst().max(case.error(&cpu).worst());
    assert!(apart < 1e-5, "GPU and CPU mirror apart by {apart:.2e}");
    drop(kernel);
    common::finish(device);
}

#[test]
fn the_library_update_error_does_not_grow_with_the_step_in_the_stiff_range() {
    let device = common::validating_device();
    let mut kernel = kernel(&device);
    let rows = fall_rows(&device, &mut kernel, &stiff_cases()).expect("fall rows");
    let stiff: Vec<_> = rows.iter().filter(|r| r.kdt() >= 1.0 - 1e-9).collect();
    assert!(stiff.len() >= 4, "the sweep reaches k·dt = 100");
    let at_one = stiff[0].gpu.worst();
    for r in &stiff {
        let e = r.gpu.worst();
        assert!(e < f32_budget(r.case.steps), "k·dt = {}: GPU error {e:.2e}", r.kdt());
        assert!(e <= 4.0 * at_one, "k·dt = {}: GPU error {e:.2e} grew from {at_one:.2e} at k·dt = 1", r.kdt());
        // The same measure is far from rounding for implicit Euler, which is stable but not exact.
        let implicit = r.f64_error(FallMethod::ImplicitEuler).velocity;
        assert!(implicit > 1e3 * e, "k·dt = {}: implicit Euler {implicit:.2e} against exact {e:.2e}", r.kdt());
    }
    drop(kernel);
    common::finish(device);
}

#[test]
fn explicit_euler_diverges_past_kdt_2_and_the_measure_shows_it() {
    let dt = 1.0 / 60.0;
    let error = |kdt: f64, method| {
        let case = FallCase::linear(kdt / dt, WIND, dt, 120);
        case.error(&case.run::<f64>(method))
    };
    // Below 1 it converges; between 1 and 2 it oscillates about terminal (at most twice it,
    // from rest) but decays; past 2 it grows every step.
    assert!(error(0.1, FallMethod::Euler).worst() < 0.05);
    assert!(error(1.9, FallMethod::Euler).velocity < 2.0);
    let past = error(2.1, FallMethod::Euler).velocity;
    assert!(past > 1e3, "k·dt = 2.1: Euler's velocity error {past:.2e} should have grown without bound");
    assert!(error(3.0, FallMethod::SymplecticEuler).velocity > 1e30);
    for kdt in [2.1, 3.0, 100.0] {
        assert!(FallMethod::Euler.velocity_factor(kdt).abs() > 1.0);
        assert!(FallMethod::ImplicitEuler.velocity_factor(kdt).abs() < 1.0);
        assert!(error(kdt, FallMethod::Exact).worst() < 1e-12, "k·dt = {kdt}: the f64 exact update");
        assert!(error(kdt, FallMethod::ImplicitEuler).velocity < 1.0);
    }
}

#[test]
fn quadratic_drag_reference_agrees_with_runge_kutta_and_the_linear_model_error_is_the_models() {
    let drop = study_drop();
    let n = 2000;
    let dt = 2.0 / f64::from(n);
    let rk4 = drop.error(&drop.rk4(dt, n), dt).worst();
    assert!(rk4 < 1e-9, "RK4 against the closed form: {rk4:.2e}");
    // Terminal velocity: the closed form's and the matched linear law's are the same.
    let (_, v) = drop.exact(60.0);
    assert!((v[1] + drop.terminal_speed).abs() < 1e-9 * drop.terminal_speed);
    assert!((drop.matched_k() * drop.terminal_speed - GRAVITY).abs() < 1e-12);
    // The linear model's error is the same at a small and a large step, and not small.
    let model = |steps: u32| {
        let dt = 2.0 / f64::from(steps);
        let case = drop.matched_linear(dt, steps);
        drop.error(&case.run::<f64>(FallMethod::Exact), dt).position
    };
    let (fine, coarse) = (model(480), model(8));
    assert!(
        fine > 0.05 && (fine - coarse).abs() < 0.01 * fine,
        "model error {fine:.3e} at 1/240 s, {coarse:.3e} at 1/4 s"
    );
    // Euler on the true law converges to it: first order.
    let euler = |steps: u32| {
        let dt = 2.0 / f64::from(steps);
        drop.error(&drop.euler(dt, steps), dt).worst()
    };
    let ratio = euler(120) / euler(240);
    assert!((1.8..2.2).contains(&ratio), "Euler's error ratio per halving of the step: {ratio}");
}

#[test]
fn the_occlusion_column_lets_nothing_fall_under_the_awning_where_the_naive_test_does() {
    let setup = TunnellingSetup::awning(20_000);
    let row = tunnelling(&setup, 15.0);
    assert!(row.hits > setup.drops / 2, "{} of {} drops hit the awning", row.hits, setup.drops);
    assert!(row.step_length > 10.0 * setup.thickness());

    let naive = row.outcome(CollisionTest::InsideSlab);
    assert!(row.fraction(naive.tunnelled) > 0.5, "the naive test let {} drops through", naive.tunnelled);
    assert!(naive.deepest_under > 0.5, "tunnelled drops fall on under the awning");

    // With the library's bias, under the awning's thickness, no drop is drawn under it at all.
    assert!(OCCLUSION_BIAS < setup.thickness());
    let column = row.outcome(CollisionTest::OcclusionColumn);
    assert_eq!((column.tunnelled, column.under_before_stop), (0, 0), "{column:?}");
    assert!(column.deepest_under == 0.0);

    // With a bias over the thickness, whatever is drawn under it is within the bias of its top,
    // and some is: the measure sees what the library's bias is chosen against.
    let loose = row.outcome(CollisionTest::OcclusionColumnComparedBias);
    let band = setup.compared_bias - setup.thickness();
    assert!(loose.deepest_under <= band + 1e-9, "drawn {:.3} m under the underside", loose.deepest_under);
    assert!(loose.under_before_stop > 0 && row.fraction(loose.tunnelled) < 0.01, "{loose:?}");

    let swept = row.outcome(CollisionTest::SweptSegment);
    assert_eq!((swept.tunnelled, swept.clipped_edge, swept.false_stops), (0, 0, 0), "{swept:?}");
}

#[test]
fn the_column_lookup_covers_the_whole_footprint_and_little_more() {
    let slab = Slab { min: [-1.5, 2.5, -0.75], max: [1.5, 2.52, 0.75] };
    let map = OcclusionMap::of_slab(&slab, [0.0, 0.0], 10.0, 512);
    let texel = map.texel();
    let y = slab.max[1] - OCCLUSION_BIAS - 1e-6;
    let steps = 300;
    for i in 0..=steps {
        for j in 0..=steps {
            let x = slab.min[0] + (slab.max[0] - slab.min[0]) * f64::from(i) / f64::from(steps);
            let z = slab.min[2] + (slab.max[2] - slab.min[2]) * f64::from(j) / f64::from(steps);
            assert!(map.occluded([x, y, z], OCCLUSION_BIAS), "({x}, {z}) under the awning is not occluded");
            assert!(!map.occluded([x, y + 2e-6, z], OCCLUSION_BIAS), "({x}, {z}) within the bias is occluded");
        }
    }
    // Two texels past an edge is in the open; so is anything outside the view, or not finite.
    assert!(!map.occluded([slab.max[0] + 2.0 * texel, y, 0.0], OCCLUSION_BIAS));
    assert!(!map.occluded([0.0, y, slab.min[2] - 2.0 * texel], OCCLUSION_BIAS));
    assert!(!map.occluded([50.0, y, 0.0], OCCLUSION_BIAS));
    assert!(!map.occluded([f64::NAN, y, 0.0], OCCLUSION_BIAS));
}

/// The constants the mirrors copy from the include library.
#[test]
fn the_mirrors_use_the_include_librarys_constants() {
    let rain = std::fs::read_to_string(root().join("includes/rain.glsl")).expect("includes/rain.glsl");
    let value_of = |name: &str| -> String {
        let line = rain
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("const {name}")))
            .unwrap_or_else(|| panic!("rain.glsl declares {name}"));
        line.split('=').nth(1).map(|v| v.trim().trim_end_matches(';').to_owned()).unwrap_or_default()
    };
    let bias: f64 = value_of("float RAIN_OCCLUSION_BIAS").parse().expect("a number");
    assert_eq!(bias, OCCLUSION_BIAS);
    let gravity = value_of("vec3 RAIN_GRAVITY");
    assert_eq!(gravity, format!("vec3(0.0, -{GRAVITY}, 0.0)"));
}
