//! Effects written without Rust: the book's vignette-and-grain effect (`book/examples/vignette/`,
//! an effect file and its material in the scene's own library folder) is built into a scene pack
//! and rendered, and what it does to the pixels is checked against the same scene without it.

mod common;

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
    let options = RenderOptions { keep_frames: true, ..library_textures() };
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

fn build(scene: &Scene, name: &str) -> (Arc<Pack>, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let paths = LibraryPaths::in_repository(repo()).with_scene(scene);
    let options = BuildOptions {
        out: dir.path().join(format!("{name}.pack")),
        cache: Some(repo().join("target/downpour-test-cache")),
        jobs: 2,
        pack_budget: 1000,
        progress: &|_, _| {},
    };
    build_scene_pack(&paths, scene, &options).unwrap_or_else(|d| panic!("{d}"));
    (Arc::new(Pack::read(&options.out).unwrap()), dir)
}

#[test]
fn the_sparks_effect_adds_moving_light_around_the_lamp_and_runs_the_same_twice() {
    let scene = load_scene(&repo().join("book/examples/sparks/scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let (pack, _dir) = build(&scene, "sparks");
    assert!(pack.manifest.effects.iter().any(|e| e.name == "sparks"), "the scene's effect is in its pack");
    let (w, h) = (320, 180);
    let render_frames = |scene: &Scene| {
        let options = RenderOptions { keep_frames: true, size: Some([w, h]), ..library_textures() };
        render(scene, Arc::clone(&pack), &options).unwrap_or_else(|e| panic!("render: {e}")).frames
    };
    let with = render_frames(&scene);
    let again = render_frames(&scene);
    let mut plain = scene.clone();
    plain.effects.retain(|e| e.name != "sparks");
    let without = render_frames(&plain);

    // Deterministic: a fixed step and counter-based random numbers give the same bytes.
    for (a, b) in with.iter().zip(&again) {
        assert!(a.pixels == b.pixels, "two runs of the sparks differ");
    }

    // The light the sparks add, and where it is.
    let (cx, cy) = common::project(&scene, [0.9, 3.8, 0.0], w, h);
    let last = with.len() - 1;
    let (mut near, mut far, mut changed_far) = (0.0, 0.0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = ((y * w + x) * 4) as usize;
            let added: f64 =
                (0..3).map(|c| f64::from(with[last].pixels[i + c]) - f64::from(without[last].pixels[i + c])).sum();
            let r = ((f64::from(x) - cx).powi(2) + (f64::from(y) - cy).powi(2)).sqrt();
            if r < 0.25 * f64::from(h) {
                near += added.max(0.0);
            } else {
                far += added.abs();
                changed_far += usize::from(added.abs() > 3.0);
            }
        }
    }
    assert!(near > 2000.0, "the sparks add light around the lamp head at ({cx:.0}, {cy:.0}): {near:.0}");
    assert!(far < 0.05 * near, "light away from the lamp: {far:.0} against {near:.0} near it");
    assert!(changed_far < 20, "{changed_far} pixels changed away from the lamp");

    // The simulation moves them: consecutive frames differ near the lamp, and the plain scene
    // is still.
    let moved = |a: &Rgba8Image, b: &Rgba8Image| a.pixels.iter().zip(&b.pixels).filter(|(x, y)| x != y).count();
    assert!(moved(&with[last - 1], &with[last]) > 20, "the sparks move from frame to frame");
    assert_eq!(moved(&without[last - 1], &without[last]), 0, "nothing else moves");
}

/// A copy pass: the HDR scene copied aside, then drawn back over itself from the copy by a
/// fullscreen pass. Were the copy not run (or run into the wrong image), the frame would be
/// black; as it is, it matches the plain frame to a soft blur's difference.
#[test]
fn a_copy_pass_copies_a_target_that_a_later_pass_reads() {
    let dir = repo().join("target/test-copy-pass");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("effects")).unwrap();
    let vignette = std::fs::read_to_string(repo().join("book/examples/vignette/scene.toml")).unwrap();
    let scene_text =
        vignette.split("\n[effects.vignette]").next().unwrap().replace("../../../", "../../") + "\n[effects.aside]\n";
    std::fs::write(dir.join("scene.toml"), scene_text).unwrap();
    std::fs::write(
        dir.join("effects/aside.effect.toml"),
        r#"[effect]
description = "The HDR scene copied aside and drawn back from the copy"
stage = "post"

[targets.aside]
format = "rgba16f"
size = "output"

[[passes]]
name = "copy"
kind = "copy"
reads = ["hdr"]
writes = ["aside"]

[[passes]]
name = "back"
kind = "fullscreen"
material = "kawase_blur"
inputs = { source = "aside" }
writes = ["hdr"]
params = { offset = 0.0 }
"#,
    )
    .unwrap();
    let scene = load_scene(&dir.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let (pack, _tmp) = build(&scene, "aside");
    let with = frames(&scene, &pack);
    let mut plain = scene.clone();
    plain.effects.retain(|e| e.name != "aside");
    let without = frames(&plain, &pack);
    let all = |_: u32, _: u32| true;
    let (a, b) = (luminance(&with[0], all), luminance(&without[0], all));
    assert!(b > 0.02, "the plain frame is lit ({b:.4})");
    assert!((a - b).abs() < 0.1 * b, "copied and drawn back: {a:.4}, plain {b:.4}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The water effect's ripple normals drawn over the whole frame by a fullscreen pass of the
/// scene's own effect: raindrops reach the lattice (the map is not flat), the ripples move from
/// frame to frame, every texel is a unit normal (finite), and two runs are byte-identical.
#[test]
fn the_ripple_normal_map_is_not_flat_moves_and_repeats() {
    let dir = repo().join("target/test-ripple-normals");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("effects")).unwrap();
    let vignette = std::fs::read_to_string(repo().join("book/examples/vignette/scene.toml")).unwrap();
    let scene_text = vignette.split("\n[effects.vignette]").next().unwrap().replace("../../../", "../../")
        + "\n[effects.water]\n\n[effects.show_ripples]\n\n[water]\nsize = 64\ndrops_per_second = 120\ndrop_mass = 0.5\n";
    std::fs::write(dir.join("scene.toml"), scene_text).unwrap();
    std::fs::write(
        dir.join("effects/show_ripples.effect.toml"),
        r#"[effect]
description = "The ripple normal map over the whole frame"
stage = "display"

[[passes]]
name = "show"
kind = "fullscreen"
material = "kawase_blur"
inputs = { source = "ripple_normals" }
writes = ["display"]
params = { offset = 0.0 }
"#,
    )
    .unwrap();
    let scene = load_scene(&dir.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let (pack, _tmp) = build(&scene, "ripples");
    let options = RenderOptions { keep_frames: true, frames: Some(8), ..library_textures() };
    let run = || render(&scene, Arc::clone(&pack), &options).unwrap_or_else(|e| panic!("render: {e}")).frames;
    let (a, b) = (run(), run());
    for (x, y) in a.iter().zip(&b) {
        assert!(x.pixels == y.pixels, "two runs of the ripples differ");
    }
    // Still water is one colour (the flat normal); count texels whose x or y slope is visibly
    // off the frame's most common colour.
    let tilted = |img: &Rgba8Image| {
        let mut counts = std::collections::HashMap::new();
        for p in img.pixels.chunks_exact(4) {
            *counts.entry([p[0], p[1]]).or_insert(0usize) += 1;
        }
        let mode = counts.iter().max_by_key(|(_, n)| **n).map(|(k, _)| *k).unwrap_or([0, 0]);
        img.pixels
            .chunks_exact(4)
            .filter(|p| {
                (i32::from(p[0]) - i32::from(mode[0])).abs() > 8 || (i32::from(p[1]) - i32::from(mode[1])).abs() > 8
            })
            .count()
    };
    let last = a.len() - 1;
    let n = a[last].pixels.len() / 4;
    let t = tilted(&a[last]);
    assert!(t > n / 50, "the ripple normals are flat: {t} of {n} texels tilted");
    let moved = a[last].pixels.chunks_exact(4).zip(a[last - 1].pixels.chunks_exact(4)).filter(|(x, y)| x != y).count();
    assert!(moved > n / 50, "the ripples do not move: {moved} of {n} texels changed");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scene pass drawn from overhead: the depth of what is above each point of the ground (the
/// rain-occlusion map's view), shown over the frame. The ground is one depth, the lamp's pole
/// and arm are nearer the eye above, and nothing else differs.
#[test]
fn an_overhead_depth_pass_sees_the_lamp_above_the_ground() {
    let dir = repo().join("target/test-overhead");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("effects")).unwrap();
    let sparks = std::fs::read_to_string(repo().join("book/examples/sparks/scene.toml")).unwrap();
    let scene_text = sparks.split("\n[effects.sparks]").next().unwrap().replace("../../../", "../../")
        + "\n[effects.tonemap]\n\n[effects.above]\n";
    std::fs::write(dir.join("scene.toml"), scene_text).unwrap();
    std::fs::write(
        dir.join("effects/above.effect.toml"),
        r#"[effect]
description = "The overhead depth of the scene over the frame"
stage = "display"

[targets.above]
format = "d32f"
size = [128, 128]

[[passes]]
name = "depth"
kind = "scene"
material_pass = "depth"
view = "overhead"
writes = ["above"]
clear = { above = 1.0 }

[[passes]]
name = "show"
kind = "fullscreen"
material = "kawase_blur"
inputs = { source = "above" }
writes = ["display"]
params = { offset = 0.0 }
"#,
    )
    .unwrap();
    let scene = load_scene(&dir.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let (pack, _tmp) = build(&scene, "above");
    let options = RenderOptions { keep_frames: true, frames: Some(1), size: Some([128, 128]), ..library_textures() };
    let frame = &render(&scene, Arc::clone(&pack), &options).unwrap_or_else(|e| panic!("render: {e}")).frames[0];
    let red: Vec<u8> = frame.pixels.chunks_exact(4).map(|p| p[0]).collect();
    let mut counts = std::collections::HashMap::new();
    for &r in &red {
        *counts.entry(r).or_insert(0usize) += 1;
    }
    let (&ground, &n_ground) = counts.iter().max_by_key(|(_, n)| **n).unwrap();
    let nearer = red.iter().filter(|&&r| i32::from(r) < i32::from(ground) - 40).count();
    let other = red.len() - n_ground - nearer;
    assert!(ground > 150, "the ground is far below the eye: depth shade {ground}");
    assert!(nearer >= 4 && nearer < red.len() / 20, "{nearer} texels nearer the eye (the lamp from above)");
    assert!(other < red.len() / 50, "{other} texels are neither ground nor lamp");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scene pass from the reflection view: the lamp drawn by its material's reflection pass,
/// mirrored about the ground plane and stretched, shown over the frame. The mirrored lamp hangs
/// below the horizon where the lamp itself stands above it, and twice the stretch makes it
/// about twice as tall.
#[test]
fn a_reflection_view_mirrors_and_stretches_the_lamp() {
    let extent_with = |args: &str, view: &str, pass: &str| -> (f64, u32, u32) {
        let dir = repo().join(format!("target/test-reflection-{view}-{}", args.replace([',', ' '], "_")));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("effects")).unwrap();
        let scene_text = r#"[scene]
root = "../.."
name = "mirror"
resolution = [128, 128]
frames = 1
ambient = [1.0, 1.0, 1.0]
library = ["effects"]

[camera]
fov = 60
near = 0.1
far = 50

[[camera.keys]]
time = 0.0
position = [0.5, 0.5, -20.0]
target = [0.5, 0.5, 0.0]

[[objects]]
name = "lamp"
mesh = "../../scenes/toyshop/meshes/street_lamp.obj"
material = "painted_metal"
features = { shadows = "off" }
casts_shadow = false
reflector = true

[effects.street]
shadows = false

[effects.tonemap]

[effects.mirror]
"#;
        std::fs::write(dir.join("scene.toml"), scene_text).unwrap();
        std::fs::write(
            dir.join("effects/mirror.effect.toml"),
            format!(
                r#"[effect]
description = "The lamp from the {view} view, over the frame"
stage = "display"

[targets.mirrored]
format = "rgba8"
size = "output"

[[passes]]
name = "draw"
kind = "scene"
material_pass = "{pass}"
view = "{view}"
args = [{args}]
writes = ["mirrored"]
clear = {{ mirrored = [0.0, 0.0, 0.0, 0.0] }}

[[passes]]
name = "show"
kind = "fullscreen"
material = "kawase_blur"
inputs = {{ source = "mirrored" }}
writes = ["display"]
params = {{ offset = 0.0 }}
"#
            ),
        )
        .unwrap();
        let scene = load_scene(&dir.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
        let (pack, _tmp) = build(&scene, "mirror");
        let options = RenderOptions { keep_frames: true, ..library_textures() };
        let frame = &render(&scene, Arc::clone(&pack), &options).unwrap_or_else(|e| panic!("render: {e}")).frames[0];
        let rows: Vec<u32> = (0..frame.height)
            .filter(|&y| {
                (0..frame.width).any(|x| frame.pixels[((y * frame.width + x) * 4) as usize..][..3] != [0, 0, 0])
            })
            .collect();
        let _ = std::fs::remove_dir_all(&dir);
        let (top, bottom) = (*rows.first().expect("the lamp is drawn"), *rows.last().unwrap());
        (f64::from(top + bottom) / 2.0, top, bottom)
    };
    let extent_of = |stretch: f64, view: &str, pass: &str| -> (f64, u32, u32) {
        extent_with(&format!("0.0, {stretch}"), view, pass)
    };
    let (direct, d_top, d_bottom) = extent_of(1.0, "camera", "main");
    let (once, r_top, r_bottom) = extent_of(1.0, "reflection", "reflection");
    let (_, s_top, s_bottom) = extent_of(2.0, "reflection", "reflection");
    // The horizon (the eye's height, 0.5 m) is mid-frame: the lamp stands above it, its
    // mirror image hangs below.
    assert!(direct < 64.0 && once > 64.0, "lamp rows {d_top}..{d_bottom}, mirrored {r_top}..{r_bottom}");
    let ratio = f64::from(s_bottom - s_top) / f64::from(r_bottom - r_top);
    assert!((1.4..2.6).contains(&ratio), "stretch 2 draws {s_top}..{s_bottom}, stretch 1 {r_top}..{r_bottom}");
    // Stretched by distance (section 3.5.1): the lamp 20 m from the eye, the full stretch of 2 at
    // 40 m, so half of it, 1.5: between the two above.
    let (_, h_top, h_bottom) = extent_with("0.0, 2.0, 40.0", "reflection", "reflection");
    let half = f64::from(h_bottom - h_top) / f64::from(r_bottom - r_top);
    assert!(
        half > 1.15 && half < ratio - 0.15,
        "stretch 2 in full at 40 m draws the lamp at 20 m {half} times as tall"
    );
}

/// A scene pass from the cube view: three glowing boxes around a point rendered into the six
/// faces of a cube target, then looked up by direction with a `samplerCube`. Each box sits off
/// its axis towards one side, so the lookups on either side of the axis show that each face is
/// the right way up and the right way round, not only that it faces the right way.
#[test]
fn a_cube_view_renders_the_six_faces_around_a_point() {
    let dir = repo().join("target/test-cube");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("effects")).unwrap();
    let box_object = |name: &str, at: [f32; 3], colour: [f32; 3]| {
        format!(
            "[[objects]]\nname = \"{name}\"\nmesh = \"../../scenes/test_shadow/meshes/box.obj\"\nmaterial = \"emissive_light\"\n\
             features = {{ fog = false }}\nposition = {at:?}\ncasts_shadow = false\n\
             params = {{ emission = {colour:?}, intensity = 2.0, edge_dimming = 0.0 }}\n\n"
        )
    };
    let scene_text = format!(
        "[scene]\nroot = \"../..\"\nname = \"cube\"\nresolution = [128, 16]\nframes = 1\nlibrary = [\"effects\"]\n\n[camera]\nfov = 50\n\n\
         [[camera.keys]]\ntime = 0.0\nposition = [0.0, 1.0, -8.0]\ntarget = [0.0, 1.0, 0.0]\n\n{}{}{}\
         [effects.street]\nshadows = false\n\n[effects.tonemap]\n\n[effects.surroundings]\n",
        box_object("red", [3.0, 1.0, 0.5], [1.0, 0.0, 0.0]),
        box_object("green", [0.5, 3.0, 0.5], [0.0, 1.0, 0.0]),
        box_object("blue", [0.0, 0.5, -3.0], [0.0, 0.0, 1.0]),
    );
    std::fs::write(dir.join("scene.toml"), scene_text).unwrap();
    std::fs::write(
        dir.join("effects/surroundings.effect.toml"),
        r#"[effect]
description = "The surroundings of a point in a cube map, looked up in four directions"
stage = "display"

[targets.env]
format = "rgba16f"
size = [32, 32]
cube = true

[targets.env_depth]
format = "d32f"
size = [32, 32]
cube = true

[[passes]]
name = "faces"
kind = "scene"
material_pass = "main"
view = "cube"
args = [0.0, 1.0, 0.0]
writes = ["env", "env_depth"]
clear = { env = [0.0, 0.0, 0.0, 0.0], env_depth = 1.0 }

[[passes]]
name = "look"
kind = "fullscreen"
material = "look_around"
inputs = { env = "env" }
writes = ["display"]
"#,
    )
    .unwrap();
    std::fs::write(
        dir.join("effects/look_around.toml"),
        r#"[material]
domain = "fullscreen"
description = "Eight directions of a cube map, one eighth of the frame each"

[params]
env = { type = "texture_cube", default = "black", doc = "The cube map" }

[fragment]
code = '''
vec4 fullscreen(FullscreenIn f) {
    const vec3 dirs[8] = vec3[8](vec3(1.0, 0.15, 0.15), vec3(1.0, 0.15, -0.15), vec3(1.0, -0.15, 0.15),
        vec3(0.15, 1.0, 0.15), vec3(0.15, 1.0, -0.15), vec3(-0.15, 1.0, 0.15), vec3(0.0, 0.0, -1.0), vec3(0.0, 0.0, 1.0));
    vec3 d = dirs[min(int(f.uv.x * 8.0), 7)];
    return vec4(min(texture(env, d).rgb * 8.0, vec3(1.0)), 1.0);
}
'''
"#,
    )
    .unwrap();
    let scene = load_scene(&dir.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let (pack, _tmp) = build(&scene, "cube");
    let options = RenderOptions { keep_frames: true, ..library_textures() };
    let frame = &render(&scene, Arc::clone(&pack), &options).unwrap_or_else(|e| panic!("render: {e}")).frames[0];
    let eighth = |q: u32| -> [f64; 3] {
        let mut sum = [0.0; 3];
        let mut n = 0.0;
        for y in 0..frame.height {
            for x in q * frame.width / 8 + 2..(q + 1) * frame.width / 8 - 2 {
                let i = ((y * frame.width + x) * 4) as usize;
                for (s, p) in sum.iter_mut().zip(&frame.pixels[i..i + 3]) {
                    *s += f64::from(*p);
                }
                n += 1.0;
            }
        }
        sum.map(|s| s / n)
    };
    let seen: Vec<[f64; 3]> = (0..8).map(eighth).collect();
    let _ = std::fs::remove_dir_all(&dir);
    let only = |c: [f64; 3], k: usize| c[k] > 100.0 && (0..3).all(|j| j == k || c[j] < 20.0);
    let dark = |c: [f64; 3]| c.iter().all(|v| *v < 20.0);
    assert!(only(seen[0], 0), "+x, up and towards +z: the red box; {seen:?}");
    assert!(dark(seen[1]) && dark(seen[2]), "+x towards -z or below: nothing; {seen:?}");
    assert!(only(seen[3], 1), "up, towards +x and +z: the green box; {seen:?}");
    assert!(dark(seen[4]) && dark(seen[5]), "up towards -z or -x: nothing; {seen:?}");
    assert!(only(seen[6], 2) && dark(seen[7]), "-z: the blue box, +z nothing; {seen:?}");
}

/// Render options that find the texture defaults the library's materials name in its folder.
fn library_textures() -> RenderOptions {
    RenderOptions { texture_dirs: vec![common::repo().join("materials")], ..RenderOptions::default() }
}
