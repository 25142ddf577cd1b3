//! Effects written without Rust: the book's vignette-and-grain effect (`book/examples/vignette/`,
//! an effect file and its material in the scene's own library folder) is built into a scene pack
//! and rendered, and what it does to the pixels is checked against the same scene without it.

use std::path::Path;
use std::sync::Arc;

use downpour_dsl::build::{build_scene_pack, BuildOptions, LibraryPaths};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::Scene;
use downpour_dsl::scene_parse::load_scene;
use downpour_runtime::render::{render, RenderOptions};
use downpour_runtime::vulkan::Rgba8Image;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn luminance(image: &Rgba8Image, region: impl Fn(u32, u32) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for y in 0..image.height {
        for x in 0..image.width {
            if region(x, y) {
                let i = ((y * image.width + x) * 4) as usize;
                let p = &image.pixels[i..i + 3];
                sum += 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]);
                n += 1;
            }
        }
    }
    sum / f64::from(n.max(1)) / 255.0
}

fn frames(scene: &Scene, pack: &Arc<Pack>) -> Vec<Rgba8Image> {
    let options = RenderOptions { keep_frames: true, ..RenderOptions::default() };
    render(scene, Arc::clone(pack), &options).unwrap_or_else(|e| panic!("render: {e}")).frames
}

#[test]
fn the_vignette_effect_darkens_the_corners_and_its_grain_follows_its_keyframes() {
    let scene = load_scene(&repo().join("book/examples/vignette/scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let dir = tempfile::tempdir().unwrap();
    let paths = LibraryPaths::in_repository(repo()).with_scene(&scene);
    let options = BuildOptions {
        out: dir.path().join("vignette.pack"),
        cache: Some(repo().join("target/downpour-test-cache")),
        jobs: 2,
        pack_budget: 1000,
        progress: &|_, _| {},
    };
    build_scene_pack(&paths, &scene, &options).unwrap_or_else(|d| panic!("{d}"));
    let pack = Arc::new(Pack::read(&options.out).unwrap());
    assert!(pack.manifest.effects.iter().any(|e| e.name == "vignette"), "the scene's effect is in its pack");

    let with = frames(&scene, &pack);
    let mut plain = scene.clone();
    plain.effects.retain(|e| e.name != "vignette");
    let without = frames(&plain, &pack);

    let (w, h) = (with[0].width, with[0].height);
    // The bottom corners, on the plane (the top ones may be the black sky).
    let corner = |x: u32, y: u32| (x < w / 8 || x >= w - w / 8) && y >= h - h / 8;
    let centre = |x: u32, y: u32| (x as i64 - w as i64 / 2).abs() < 8 && (y as i64 - h as i64 / 2).abs() < 8;
    let (c_with, c_without) = (luminance(&with[1], corner), luminance(&without[1], corner));
    assert!(c_without > 0.02, "the plain corners are not black ({c_without:.4}), so darkening shows");
    assert!(c_with < 0.85 * c_without, "corners: {c_with:.4} with the vignette, {c_without:.4} without");
    let (m_with, m_without) = (luminance(&with[1], centre), luminance(&without[1], centre));
    assert!((m_with - m_without).abs() < 0.02, "centre: {m_with:.4} with, {m_without:.4} without");

    // Frame 0 has grain (0.03); by frame 1 the keyframes have turned it off: in the centre,
    // where the vignette leaves the image alone, only frame 0 differs from the plain render.
    let noise = |a: &Rgba8Image, b: &Rgba8Image| {
        let (mut sum, mut n) = (0.0, 0.0);
        for y in 0..h {
            for x in 0..w {
                if centre(x, y) {
                    let i = ((y * w + x) * 4 + 1) as usize;
                    sum += (f64::from(a.pixels[i]) - f64::from(b.pixels[i])).abs();
                    n += 1.0;
                }
            }
        }
        sum / n
    };
    let (grain0, grain1) = (noise(&with[0], &without[0]), noise(&with[1], &without[1]));
    assert!(grain0 > 1.0, "frame 0 shows grain: mean |difference| {grain0:.3} of 255");
    assert!(grain1 < 0.2 * grain0, "frame 1 has its grain keyed off: {grain1:.3} against {grain0:.3}");
}
