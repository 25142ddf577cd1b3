//! Lightmap baking: the committed lightmaps of the small scenes are what a bake writes, the
//! bake is the same bytes for any thread count, a plane under a point light matches the
//! analytic irradiance and an occluder shadows it, and RGBS round-trips within its precision.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_assets::bake::{bake_objects, bake_scene, decode_rgbs, encode_rgbs, BakeOptions};
use downpour_assets::toyshop;
use downpour_dsl::scene::Scene;
use downpour_dsl::scene_parse::{load_scene, parse_scene};
use downpour_dsl::SourceFile;

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

/// The scene with its lightmaps redirected into `out`.
fn redirected(scene: &Scene, out: &Path) -> Scene {
    let mut scene = scene.clone();
    for o in &mut scene.objects {
        for path in [&mut o.lightmap, &mut o.lightning_lightmap].into_iter().flatten() {
            *path = out.join(path.file_name().unwrap());
        }
    }
    scene
}

#[test]
fn committed_test_scene_lightmaps_are_what_a_bake_writes() {
    for name in ["test_plane", "test_shadow", "test_lightning"] {
        let scene = load_scene(&scenes_dir().join(name).join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
        let tmp = tempfile::tempdir().unwrap();
        let report = bake_scene(&redirected(&scene, tmp.path()), &BakeOptions::default()).unwrap();
        assert_eq!(report.files.len(), 2 * scene.objects.len());
        for o in &scene.objects {
            for path in [&o.lightmap, &o.lightning_lightmap].into_iter().flatten() {
                let fresh = std::fs::read(tmp.path().join(path.file_name().unwrap())).unwrap();
                let committed = std::fs::read(path)
                    .unwrap_or_else(|_| panic!("{} is missing: run `downpour bake scenes/{name}`", path.display()));
                assert!(fresh == committed, "{} differs from a fresh bake", path.display());
            }
        }
    }
}

#[test]
fn the_bake_is_the_same_bytes_for_any_thread_count() {
    let scene = load_scene(&scenes_dir().join("test_shadow/scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let bake = |threads| {
        let baked = bake_objects(&scene, &BakeOptions { threads: Some(threads), ao_rays: 16 }).unwrap();
        baked.iter().map(|b| encode_rgbs(&b.light, 16.0)).collect::<Vec<_>>()
    };
    let one = bake(1);
    assert_eq!(one, bake(1), "two bakes differ");
    assert_eq!(one, bake(2), "one thread and two threads differ");
    assert_eq!(one, bake(3), "one thread and three threads differ");
}

/// A 6 m plane with a 0.5 m cube floating 1 m above its centre, under a point light 2 m up.
fn plane_under_point_light(dir: &Path) -> Scene {
    std::fs::write(dir.join("plane.obj"), toyshop::test_plane().to_obj()).unwrap();
    std::fs::write(dir.join("box.obj"), toyshop::test_box().to_obj()).unwrap();
    let text = r#"
[scene]
ambient = [0, 0, 0]
[camera]
[[camera.keys]]
time = 0
position = [0, 3, -5]
target = [0, 0, 0]
[[objects]]
name = "plane"
mesh = "plane.obj"
material = "m"
lightmap = "plane.png"
casts_shadow = false
[[objects]]
name = "blocker"
mesh = "box.obj"
material = "m"
position = [0, 1, 0]
scale = 0.5
[[lights]]
kind = "point"
position = [0, 2, 0]
intensity = 3
radius = 5
"#;
    let file = Arc::new(SourceFile::new("numeric.toml", dir.join("scene.toml"), text));
    parse_scene(file, dir.to_path_buf()).unwrap_or_else(|d| panic!("{d}"))
}

/// Whether the segment from `p` to the light crosses the blocker grown by `margin`.
fn segment_hits_blocker(p: [f32; 3], margin: f32) -> bool {
    let (lo, hi) = ([-0.25 - margin, 1.0 - margin, -0.25 - margin], [0.25 + margin, 1.5 + margin, 0.25 + margin]);
    let d = [-p[0], 2.0 - p[1], -p[2]];
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for k in 0..3 {
        if d[k].abs() < 1e-9 {
            if p[k] < lo[k] || p[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (a, b) = ((lo[k] - p[k]) / d[k], (hi[k] - p[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    t0 <= t1
}

#[test]
fn a_plane_under_a_point_light_matches_the_analytic_value_and_the_blocker_shadows_it() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = plane_under_point_light(tmp.path());
    let baked = bake_objects(&scene, &BakeOptions::default()).unwrap();
    let plane = &baked[0];
    let (mut lit, mut shadowed) = (0, 0);
    for (point, value) in plane.points.iter().zip(&plane.light) {
        let Some(p) = point else { continue };
        let r2 = p[0] * p[0] + p[2] * p[2];
        let d2 = r2 + 4.0;
        // intensity · window(d) · cos θ, with cos θ = h / d.
        let window = (1.0 - (d2 / 25.0f32).min(1.0)).powi(2);
        let expected = 3.0 * window * 2.0 / d2.sqrt();
        if segment_hits_blocker(*p, -0.02) {
            assert_eq!(*value, [0.0; 3], "a texel under the blocker at {p:?} is lit");
            shadowed += 1;
        } else if !segment_hits_blocker(*p, 0.02) {
            let err = (value[0] - expected).abs();
            assert!(err < 1e-4 + 1e-4 * expected, "at {p:?}: baked {} against analytic {expected}", value[0]);
            lit += 1;
        }
    }
    assert!(shadowed > 20 && lit > 1000, "{shadowed} shadowed and {lit} lit texels checked");

    // The encoded texels decode to the same values within RGBS precision (scale / 255 / 2).
    let bytes = encode_rgbs(&plane.light, 16.0);
    for (texel, value) in bytes.chunks_exact(4).zip(&plane.light) {
        let decoded = decode_rgbs([texel[0], texel[1], texel[2], texel[3]], 16.0);
        let s = 1.0 + texel[3] as f32 / 255.0 * 15.0;
        assert!((decoded[0] - value[0]).abs() <= s / 510.0 + 1e-6, "{value:?} decodes to {decoded:?}");
    }
}

#[test]
fn rgbs_uses_the_two_bit_scales_of_hdr_glsl_and_round_trips() {
    let values: Vec<[f32; 3]> = (0..=400)
        .map(|i| i as f32 / 400.0 * 18.0)
        .map(|x| [x, x * 0.5, f32::NAN])
        .chain([[-1.0, f32::INFINITY, 0.0]])
        .collect();
    let bytes = encode_rgbs(&values, 16.0);
    for (texel, v) in bytes.chunks_exact(4).zip(&values) {
        assert!([0, 85, 170, 255].contains(&texel[3]), "alpha {} is not a 2-bit step", texel[3]);
        let d = decode_rgbs([texel[0], texel[1], texel[2], texel[3]], 16.0);
        assert!(d.iter().all(|x| x.is_finite() && *x >= 0.0));
        if v[0].is_finite() && v[0] >= 0.0 {
            let want = v[0].min(16.0);
            let s = 1.0 + texel[3] as f32 / 255.0 * 15.0;
            assert!((d[0] - want).abs() <= s / 510.0 + 1e-5, "{want} decodes to {}", d[0]);
        }
    }
}

/// The baker reads meshes with the renderer's reader: every mesh of the render's bad-asset
/// corpus (`tests/render_bad_assets/`) is refused by the bake too, at the same line with the
/// same words, instead of being baked from what tobj made of it.
#[test]
fn the_bake_refuses_the_meshes_the_renderer_refuses() {
    let corpus = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/render_bad_assets");
    for (case, why) in [
        ("face_of_two_corners", "line 6: a face needs at least three corners, this one has 2"),
        ("vertex_not_finite", "line 3: vertex x is `inf`, not a finite number"),
        ("metres_per_uv_negative", "line 2: metres_per_uv must be a positive number of metres, not `-2.5`"),
        ("two_objects", "line 9: a second object `right` (the first, `left`, is at line 2)"),
        ("material_library", "line 2: `mtllib`: an object's material comes from the scene's `material` key"),
        ("inside_out", "2 of 2 triangles wind against their normals"),
        ("closed_inside_out", "the closed mesh encloses a negative volume (-8.000e0 cubic units)"),
    ] {
        let scene = load_scene(&corpus.join(case).join("scene.toml")).unwrap_or_else(|d| panic!("{case}: {d}"));
        let Err(diags) = bake_objects(&scene, &BakeOptions { threads: Some(1), ao_rays: 1 }) else {
            panic!("{case}: the bake took a mesh the renderer refuses")
        };
        let text = diags.to_string();
        assert!(text.contains(&format!("bad.obj`: {why}")), "{case}: {text}");
    }
}
