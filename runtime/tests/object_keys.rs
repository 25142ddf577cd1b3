//! Keyframed object parameters (`[[objects.keys]]`): the street corner built in code with its
//! lamp's bulb keyed from full intensity at frame 0 to dark at frame 1, on the validating
//! device. The bulb's light leaves the frame (its glow too), and after its last key the frame
//! is, byte for byte, that of the bulb set to the last key's value without keys.

mod common;
mod support;

use std::sync::Arc;

use downpour_dsl::scene::{ObjectKey, ParamOverride};
use downpour_runtime::render::{render_on, RenderOptions};

#[test]
fn a_keyed_parameter_changes_the_frame_and_holds_after_its_last_key() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut scene = support::street_scene(dir.path(), "keyed_bulb");
    let dt = 1.0 / scene.rate;
    let key = |time: f32, intensity: f64| ObjectKey {
        position: None,
        rotation: None,
        time,
        params: vec![("intensity".into(), ParamOverride::Scalars(vec![intensity]))],
        spans: std::iter::once(0..0).collect(),
        span: 0..0,
    };
    let bulb = scene.objects.iter_mut().find(|o| o.name == "lamp bulb").expect("the corner has a bulb");
    bulb.keys = vec![key(0.0, 6.0), key(dt, 0.0)];
    let mut dark = scene.clone();
    let unlit = dark.objects.iter_mut().find(|o| o.name == "lamp bulb").expect("the bulb");
    unlit.keys.clear();
    unlit.params.push(("intensity".into(), ParamOverride::Scalars(vec![0.0])));
    let pack = Arc::new(support::library_pack(dir.path()));
    let frames = |scene: &downpour_dsl::scene::Scene| {
        let device = common::validating_device();
        let options = RenderOptions {
            frames: Some(3),
            keep_frames: true,
            texture_dirs: vec![support::repo_root().join("materials")],
            ..RenderOptions::default()
        };
        let out = render_on(&device, scene, Arc::clone(&pack), &options).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(out.report.validation_messages, 0, "{:?}", out.report.validation);
        common::finish(device);
        out.frames
    };
    let (keyed, unlit) = (frames(&scene), frames(&dark));
    let sum = |i: usize| keyed[i].pixels.iter().map(|&p| u64::from(p)).sum::<u64>();
    assert!(sum(0) > sum(1) + sum(1) / 100, "the bulb's keys change nothing: {} then {}", sum(0), sum(1));
    assert!(keyed[2].pixels == unlit[2].pixels, "after its last key the bulb is not the unlit bulb");
    assert!(keyed[0].pixels != unlit[0].pixels, "before it, the bulb is already unlit");
}
