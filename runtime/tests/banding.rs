//! Banding on a smooth gradient, before and after the HDR target became half floats (issue 12):
//! a white, dry plane lit by one dynamic point light and nothing else (no lightmap, no ambient,
//! no fog), so the frame is a smooth falloff from the light to black, rendered on the
//! validating device with the library as it is and with a copy of it whose scene target and
//! its copies are `rgb10a2` again.
//!
//! The metric, over the dark part of the frame (display codes below [`DARK`], where a 10-bit
//! UNORM target over [0, 4] steps by 0.004 of radiance): the largest jump between horizontal
//! neighbours, and how many distinct codes the dark part shows. The exact gradient moves by at
//! most a code or so a pixel there, and the tone map's dither adds one; the 10-bit target's
//! steps jump several codes at once and leave a handful of levels.

mod common;
mod support;

use std::path::Path;
use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Light, LightKind, ParamOverride, Scene, SceneValue};
use downpour_runtime::render::{render_on, RenderOptions};
use downpour_runtime::vulkan::Rgba8Image;

/// Display codes below this are the dark part the metric looks at.
const DARK: u8 = 48;

fn gradient_scene(dir: &Path) -> Scene {
    let mut scene = support::street_scene(dir, "gradient");
    let mut ground = scene.objects.remove(0);
    ground.params = vec![
        ("albedo".into(), ParamOverride::Texture("white".into())),
        ("normal_map".into(), ParamOverride::Texture("flat_normal".into())),
        ("wetness".into(), ParamOverride::Scalars(vec![0.0])),
    ];
    ground.casts_shadow = false;
    ground.scale = [12.0, 1.0, 12.0];
    scene.objects = vec![ground];
    scene.lights = vec![Light {
        kind: LightKind::Point,
        casts_shadow: false,
        bake: false,
        position: [0.0, 1.0, 0.0],
        direction: [0.0, -1.0, 0.0],
        color: [1.0, 1.0, 1.0],
        intensity: 0.6,
        radius: 9.0,
        cone: 0.0,
        span: 0..0,
    }];
    scene.ambient = [0.0; 3];
    scene.fog.enabled = false;
    scene.lightning.keys.clear();
    scene.camera.keys[0].position = [0.0, 7.0, 0.01];
    scene.camera.keys[0].target = [0.0, 0.0, 0.0];
    scene.effects =
        vec![support::effect("street", &[("shadows", SceneValue::Bool(false))]), support::effect("tonemap", &[])];
    scene
}

fn render(pack: Pack, scene: &Scene) -> Rgba8Image {
    let device = common::validating_device();
    let options = RenderOptions {
        frames: Some(1),
        size: Some([256, 144]),
        keep_frames: true,
        texture_dirs: vec![support::repo_root().join("materials")],
        ..RenderOptions::default()
    };
    let out = render_on(&device, scene, Arc::new(pack), &options).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.report.validation_messages, 0, "{:?}", out.report.validation);
    common::finish(device);
    out.frames.into_iter().next().expect("one frame")
}

/// (largest jump between horizontal neighbours both below [`DARK`], distinct codes below it,
/// pixels below it) of the green channel.
fn banding(image: &Rgba8Image) -> (u8, usize, usize) {
    let (w, h) = (image.width as usize, image.height as usize);
    let g = |x: usize, y: usize| image.pixels[4 * (y * w + x) + 1];
    let (mut jump, mut levels, mut dark) = (0u8, [false; 256], 0);
    for y in 0..h {
        for x in 0..w {
            if g(x, y) < DARK {
                dark += 1;
                levels[g(x, y) as usize] = true;
                if x + 1 < w && g(x + 1, y) < DARK {
                    jump = jump.max(g(x, y).abs_diff(g(x + 1, y)));
                }
            }
        }
    }
    (jump, levels.iter().filter(|&&l| l).count(), dark)
}

/// A copy of `from` in `to`, folders and files.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

#[test]
fn half_floats_keep_a_dark_gradient_smooth_where_ten_bits_band_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = gradient_scene(dir.path());
    let after = banding(&render(support::library_pack(dir.path()), &scene));

    // The library before: the scene's target and the copies of it in 10-bit UNORM.
    let materials = dir.path().join("materials");
    copy_tree(&support::repo_root().join("materials"), &materials);
    for file in ["street/street.effect.toml", "glass/glass.effect.toml", "rain/rain.effect.toml"] {
        let path = materials.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("format = \"rgba16f\""), "{file} has a half-float target");
        std::fs::write(&path, text.replace("format = \"rgba16f\"", "format = \"rgb10a2\"")).unwrap();
    }
    let before = banding(&render(support::pack_of(&materials, dir.path()), &scene));

    // Measured on lavapipe: before, jumps of 16 codes and 18 levels; after, 3 and 45.
    eprintln!("dark part (codes < {DARK}): largest jump, levels, pixels: before {before:?}, after {after:?}");
    assert!(after.2 > 2000 && before.2 > 2000, "the frame has too little dark gradient: {before:?} {after:?}");
    assert!(after.0 <= 3 && after.1 >= 30, "half floats band the gradient: {after:?}");
    assert!(before.0 >= 2 * after.0 && before.1 * 2 <= after.1, "10 bits do not band it: {before:?} against {after:?}");
}
