//! The puddles' ripples in a render, run by the water effect's compute passes: a scene without
//! ripples creates no simulation and no water images (its device memory shows it), the same
//! scene with ripples creates exactly the effect's; the ToyShop corner renders with its ripples
//! on the validating device with no message, they move the puddles, and two runs agree; and
//! `keep_unused` allocates more memory without changing a pixel.

mod common;
mod support;

use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Scene, Water};
use downpour_runtime::render::{render_on, RenderOptions, RenderOutput};

fn committed_scene(name: &str) -> Scene {
    let path = support::repo_root().join("scenes").join(name).join("scene.toml");
    downpour_dsl::scene_parse::load_scene(&path).unwrap_or_else(|d| panic!("{}", d.render()))
}

fn options(frames: u32, size: [u32; 2]) -> RenderOptions {
    let root = support::repo_root();
    RenderOptions {
        frames: Some(frames),
        size: Some(size),
        texture_dirs: vec![root.join("materials"), root.join("assets")],
        keep_frames: true,
        ..RenderOptions::default()
    }
}

/// Renders on a fresh validating device, which must report nothing.
fn render(pack: &Arc<Pack>, scene: &Scene, options: &RenderOptions) -> RenderOutput {
    let device = common::validating_device();
    let out = render_on(&device, scene, Arc::clone(pack), options).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    assert_eq!(out.report.validation_messages, 0);
    common::finish(device);
    out
}

#[test]
fn only_a_scene_with_ripples_creates_the_simulation_and_its_images() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let dry = committed_scene("test_plane");
    assert!(dry.ripple_water().is_none());
    let without = render(&pack, &dry, &options(1, [64, 36])).report;
    assert!(!without.effects.iter().any(|e| e.name == "water"), "{:?}", without.effects);
    assert!(!without.passes.iter().any(|p| p.name.starts_with("water.")), "a water pass without ripples");

    let mut wet = dry.clone();
    wet.effects.push(support::effect("water", &[]));
    wet.water = Some(Water { size: 128, ..Water::default() });
    let with = render(&pack, &wet, &options(1, [64, 36])).report;
    let water = with.effects.iter().find(|e| e.name == "water").expect("a water report");
    assert_eq!(water.resources, ["ripple_state", "ripple_iterate", "ripple_normals"], "{:?}", water.resources);
    // Two ping-pong pairs of rg32f lattices and an rgba8 normal map.
    let lattice_bytes = 128 * 128 * (4 * 8 + 4);
    assert_eq!(water.bytes, lattice_bytes, "the simulation's resources hold {} bytes", water.bytes);
    let grown = with.memory.total() - without.memory.total();
    assert!(grown >= lattice_bytes, "device memory grew by {grown} bytes with ripples");
    let passes: Vec<&str> = with.passes.iter().map(|p| p.name.as_str()).collect();
    for pass in ["water.rain_two_levels", "water.substeps", "water.normals"] {
        assert!(passes.contains(&pass), "{pass} did not run: {passes:?}");
    }
}

/// The ToyShop corner's ripples, run from the water effect's passes: the plan is the check's,
/// the picture differs from the same corner without ripples (slightly: nothing reflects in the
/// puddles yet), and two runs are byte-identical. `tests/custom_effects.rs` shows the normal
/// map itself.
#[test]
fn the_toyshop_ripples_run_clean_move_the_puddles_and_repeat() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let scene = committed_scene("toyshop");
    assert!(scene.ripple_water().is_some(), "the toyshop has ripples");
    let out = render(&pack, &scene, &options(6, [160, 90]));
    let water = out.report.effects.iter().find(|e| e.name == "water").expect("a water report");
    assert!(water.gpu_ms_median.is_finite() && water.gpu_ms_median >= 0.0, "{water:?}");
    let [check] = water.checks.as_slice() else { panic!("one check: {:?}", water.checks) };
    let plan = &check.figures;
    assert_eq!((check.check.as_str(), plan["integrator"].as_str()), ("wave_equation", Some("leapfrog")));
    assert!(plan["substeps_per_frame"].as_u64().is_some_and(|n| n >= 2), "{plan}");
    let (r, limit, growth) =
        (plan["r"].as_f64().unwrap(), plan["limit"].as_f64().unwrap(), plan["growth"].as_f64().unwrap());
    assert!(growth <= 1.0 + 1e-12 && r <= limit, "{plan}");
    assert_eq!(out.frames.len(), 6);

    let again = render(&pack, &scene, &options(6, [160, 90]));
    for (a, b) in out.frames.iter().zip(&again.frames) {
        assert!(a.pixels == b.pixels, "two runs of the ripples differ");
    }
    // The puddles sample the ripple normals: the picture differs from the corner without them.
    let mut dry = scene.clone();
    dry.effects.retain(|e| e.name != "water");
    let still = render(&pack, &dry, &options(6, [160, 90]));
    let differing = |a: &[u8], b: &[u8]| a.chunks_exact(4).zip(b.chunks_exact(4)).filter(|(x, y)| x != y).count();
    let last = out.frames.len() - 1;
    let by_ripples = differing(&out.frames[last].pixels, &still.frames[last].pixels);
    assert!(by_ripples > 0, "the ripples change no pixel of the puddles");
}

#[test]
fn keep_unused_allocates_more_and_draws_the_same() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let scene = committed_scene("test_plane");
    let pruned = render(&pack, &scene, &options(1, [64, 36]));
    let everything = render(&pack, &scene, &RenderOptions { keep_unused: true, ..options(1, [64, 36]) });
    let (a, b) = (pruned.report.memory.total(), everything.report.memory.total());
    assert!(b > a, "keep_unused holds {b} bytes, pruned {a}");
    assert!(everything.report.targets.len() > pruned.report.targets.len(), "{:?}", everything.report.targets);
    let names: Vec<&str> = everything.report.effects.iter().map(|e| e.name.as_str()).collect();
    assert!(!names.contains(&"water"), "keep_unused must not run a simulation the scene lacks: {names:?}");
    assert!(pruned.frames[0].pixels == everything.frames[0].pixels, "keep_unused changed what is drawn");
}
