//! The streaky reflections of issue 10, an effect of data files only
//! (`materials/reflections/`): the committed test scene `scenes/toyshop/reflections.toml` (the
//! street seen low from the road, two lamps with their bulbs, the lit shop window and a pole
//! named reflectors, rippled puddles) is built into a scene pack and rendered small on lavapipe,
//! with and without the reflections. Reflections add light to the wet street under the lamps and
//! the window and change nothing above the horizon; the puddles' ripples move them from frame to
//! frame; and the frame leaves them out where a scene does not need them: without a reflector no
//! reflection pass runs and no reflection buffer is made, and without a material that samples
//! the buffer nothing reads it, so neither.

mod common;

use std::sync::{Arc, OnceLock};

use common::repo;
use downpour_dsl::build::{self, LibraryPaths};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::Scene;
use downpour_dsl::scene_parse::load_scene;
use downpour_runtime::render::render;
use downpour_runtime::vulkan::Rgba8Image;

const SIZE: [u32; 2] = [160, 90];

fn scene() -> Scene {
    load_scene(&repo().join("scenes/toyshop/reflections.toml")).unwrap_or_else(|d| panic!("{d}"))
}

fn without(mut scene: Scene, effect: &str) -> Scene {
    scene.effects.retain(|e| e.name != effect);
    scene
}

fn pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| Arc::new(common::scene_pack(&scene()))))
}

fn frames(scene: &Scene, count: u32) -> Vec<Rgba8Image> {
    render(scene, pack(), &common::render_options(count, SIZE)).unwrap_or_else(|e| panic!("render: {e}")).frames
}

/// The row of the horizon: the eye's height projected, everything above it is off the street.
fn horizon(scene: &Scene) -> f64 {
    let k = &scene.camera.keys[0];
    let far = [k.position[0] + 1000.0, k.position[1], k.position[2] + 1000.0 * 0.25];
    common::project(scene, far.map(f64::from), SIZE[0], SIZE[1]).1
}

#[test]
fn reflections_brighten_the_wet_street_and_nothing_above_the_horizon() {
    let scene = scene();
    let wet = frames(&scene, 4);
    let dry = frames(&without(scene.clone(), "reflections"), 4);
    let (a, b) = (wet.last().unwrap(), dry.last().unwrap());
    let top = horizon(&scene).floor() as usize;
    let (la, lb) = (common::luminance(a), common::luminance(b));
    let w = SIZE[0] as usize;
    let mut brighter = 0;
    for (i, (x, y)) in la.iter().zip(&lb).enumerate() {
        let row = i / w;
        if row + 1 < top {
            assert!((x - y).abs() < 0.5, "pixel ({}, {row}) above the horizon (row {top}) changed: {y} -> {x}", i % w);
        } else {
            brighter += usize::from(x - y > 4.0);
        }
    }
    let below = la.len() - top * w;
    assert!(brighter * 20 > below, "reflections brightened {brighter} of the {below} pixels below the horizon");
    // The shop window's reflection: under its image, the street is much brighter.
    let gain: f64 = la.iter().zip(&lb).map(|(x, y)| x - y).fold(0.0, f64::max);
    assert!(gain > 30.0, "the brightest reflection adds only {gain} of 255");
}

/// The summed absolute luminance change from each frame to the next.
fn motion(frames: &[Rgba8Image]) -> f64 {
    frames
        .windows(2)
        .map(|p| common::luminance(&p[0]).iter().zip(common::luminance(&p[1])).map(|(a, b)| (a - b).abs()).sum::<f64>())
        .sum()
}

#[test]
fn the_ripples_move_the_reflections() {
    let scene = scene();
    let rippled = motion(&frames(&scene, 6));
    let unreflected = motion(&frames(&without(scene.clone(), "reflections"), 6));
    let still = motion(&frames(&without(scene, "water"), 6));
    eprintln!(
        "frame-to-frame change: {rippled:.0} with reflections, {unreflected:.0} without, {still:.0} without ripples"
    );
    assert_eq!(still, 0.0, "without ripples the reflections stand still");
    assert!(
        rippled > 1.5 * unreflected,
        "the ripples move the reflections: {rippled} against {unreflected} without them"
    );
}

/// The frame of `scene` as the compiler resolves it: the reflection passes that run and whether
/// the buffer is made.
fn reflection_frame(scene: &Scene) -> (Vec<String>, bool) {
    let library = build::load_library(&LibraryPaths::in_repository(&repo())).unwrap_or_else(|d| panic!("{d}"));
    let frame = downpour_dsl::reach::resolve_frame(scene, &library).unwrap_or_else(|d| panic!("{d}"));
    let running =
        frame.order.iter().map(|&p| frame.passes[p].name.clone()).filter(|n| n.starts_with("reflections.")).collect();
    let made = frame.resources.iter().enumerate().any(|(i, r)| r.name == "reflection_buffer" && frame.live(i));
    (running, made)
}

#[test]
fn what_a_scene_does_not_need_is_left_out() {
    let (running, made) = reflection_frame(&scene());
    assert_eq!(running, ["reflections.proxies", "reflections.streak", "reflections.streak_again"]);
    assert!(made);
    // No reflector: nothing to draw, streak or read.
    let mut none = scene();
    for o in &mut none.objects {
        o.reflector = false;
    }
    assert_eq!(reflection_frame(&none), (Vec::new(), false), "no reflector");
    // No material that samples the buffer (the street and the sidewalk gone): nothing reads it.
    let mut unread = scene();
    unread.objects.retain(|o| o.name != "road" && o.name != "sidewalk_north");
    assert_eq!(reflection_frame(&unread), (Vec::new(), false), "no reflective material");
}
