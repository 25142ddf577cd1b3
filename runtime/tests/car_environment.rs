//! The car's cube map (`materials/reflections/car_environment.effect.toml`), on the validating
//! device: a car (a box of `car_paint`) in the street corner built in code, the effect's
//! centre following it (`at = { follow = "car", offset }`). Parked, the cube's faces are drawn
//! on the first frame and never again; moving (position keys), every frame it moves, and no
//! longer once it stops; the car is drawn where its keys put it; and its paint shows the cube
//! (against the same car without the effect, whose paint reflects black).

mod common;
mod support;

use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{ObjectKey, Scene, SceneValue};
use downpour_runtime::render::{render_on, RenderOptions, RenderOutput};

const FRAMES: u32 = 6;

fn scene_with_car(dir: &std::path::Path, name: &str, keys: &[(f32, [f32; 3])]) -> Scene {
    let mut scene = support::street_scene(dir, name);
    let mut car = support::object("car", "cube.obj", "car_paint", [0.0, 0.45, 1.0], [0.9, 0.35, 0.5]);
    car.keys = keys
        .iter()
        .map(|&(time, position)| ObjectKey {
            time,
            position: Some(position),
            rotation: None,
            params: Vec::new(),
            spans: Vec::new(),
            span: 0..0,
        })
        .collect();
    scene.objects.push(car);
    let follow = SceneValue::Follow { object: "car".into(), offset: [0.0, 0.7, 0.0] };
    scene.effects.insert(0, support::effect("car_environment", &[("at", follow)]));
    scene
}

fn run(scene: &Scene, pack: &Arc<Pack>) -> RenderOutput {
    let device = common::validating_device();
    let options = RenderOptions {
        frames: Some(FRAMES),
        keep_frames: true,
        texture_dirs: vec![support::repo_root().join("materials")],
        ..RenderOptions::default()
    };
    let out = render_on(&device, scene, Arc::clone(pack), &options).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.report.validation_messages, 0, "{:?}", out.report.validation);
    common::finish(device);
    out
}

/// Frames the cube's faces were drawn in.
fn cube_runs(out: &RenderOutput) -> u32 {
    let runs: Vec<_> = out.report.pass_runs.iter().filter(|(n, _)| n.starts_with("car_environment.")).collect();
    assert_eq!(runs.len(), 1, "one pass of the effect in the graph: {:?}", out.report.pass_runs);
    runs[0].1
}

#[test]
fn the_cube_is_drawn_only_while_the_car_moves_and_the_paint_reflects_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let dt = 1.0 / 24.0;

    let parked = run(&scene_with_car(dir.path(), "parked_car", &[]), &pack);
    assert_eq!(cube_runs(&parked), 1, "a parked car's cube is drawn once");

    let path = [(0.0, [-1.0, 0.45, 1.0]), ((FRAMES - 1) as f32 * dt, [1.0, 0.45, 1.0])];
    let moving = run(&scene_with_car(dir.path(), "moving_car", &path), &pack);
    assert_eq!(cube_runs(&moving), FRAMES, "a moving car's cube is drawn every frame");
    // The street's frames change with time by themselves (its lights flicker), so the moving
    // car is compared with the parked one at each frame: it is never where the parked one is.
    for f in 0..FRAMES as usize {
        assert!(moving.frames[f].pixels != parked.frames[f].pixels, "frame {f}: the car did not move");
    }

    let stopping = [(0.0, [-1.0, 0.45, 1.0]), (2.0 * dt, [0.0, 0.45, 1.0])];
    let stops = run(&scene_with_car(dir.path(), "stopping_car", &stopping), &pack);
    assert_eq!(cube_runs(&stops), 3, "drawn at the first frame and the two it moves in, then kept");

    // Without the effect the paint's cube is the material's default, black.
    let mut plain = scene_with_car(dir.path(), "car_without_cube", &[]);
    plain.effects.retain(|e| e.name != "car_environment");
    let plain = run(&plain, &pack);
    assert!(plain.report.pass_runs.iter().all(|(n, _)| !n.starts_with("car_environment.")), "no cube without it");
    let (a, b) = (&parked.frames[0].pixels, &plain.frames[0].pixels);
    let changed = a.chunks_exact(4).zip(b.chunks_exact(4)).filter(|(p, q)| p != q).count();
    let brighter: i64 = a.iter().zip(b).map(|(&p, &q)| i64::from(p) - i64::from(q)).sum();
    assert!(changed > 50, "the paint does not show its cube: {changed} pixels differ");
    assert!(brighter > 0, "the reflected street should add light to the paint: {brighter}");
}
