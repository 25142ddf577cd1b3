//! The misty rain halos and rain splatters of the ToyShop chapter's section 3.8.4, data only
//! (`materials/rain_surface/`, `includes/rain_surface.glsl`, the meshes of
//! `assets/src/rain_halo.rs`): the scene `tests/rain_halos/scene.toml`, a 1 m box on a wet plane
//! under two dynamic lamps with its fins (`box_fins.obj`) and its shells (`box_shells.obj`), is
//! rendered small with and without them, and what they add is measured where the box projects.
//! The halo adds light along the box's outline and none across its faces; a crease seen from in
//! front (both its faces towards the eye) adds nothing, and does once the silhouette test is
//! widened to take it in; the lamps and a lightning flash brighten the halo; the splatters add
//! light over the box's top and nowhere else, and a splash's rings spread over its life; two
//! runs are byte-identical and both patterns repeat exactly after their period.

mod common;

use std::sync::{Arc, OnceLock};

use common::{project, repo};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{CameraKey, LightningKey, ParamOverride, Scene};
use downpour_dsl::scene_parse::load_scene;
use downpour_runtime::render::{render, RenderOptions};
use downpour_runtime::vulkan::Rgba8Image;

/// Small enough for CI's lavapipe; the fins are 15 cm, three or four pixels here.
const SIZE: [u32; 2] = [160, 90];

/// The test scene (`tests/rain_halos/scene.toml`), at 30 frames per second: a wet plane, the box
/// and its fins and shells, two dynamic lamps, no raindrops (so everything but the halos and
/// splatters is still).
fn scene() -> Scene {
    load_scene(&repo().join("tests/rain_halos/scene.toml")).unwrap_or_else(|d| panic!("{d}"))
}

/// The scene without the objects named.
fn without(mut scene: Scene, names: &[&str]) -> Scene {
    scene.objects.retain(|o| !names.contains(&o.name.as_str()));
    scene
}

/// The scene with the material parameters `params` of object `name` overridden.
fn with_params(mut scene: Scene, name: &str, params: &[(&str, f64)]) -> Scene {
    let object = scene.objects.iter_mut().find(|o| o.name == name).unwrap();
    for (p, v) in params {
        object.params.retain(|(q, _)| q != p);
        object.params.push(((*p).to_owned(), ParamOverride::Scalars(vec![*v])));
    }
    scene
}

fn with_camera(mut scene: Scene, position: [f32; 3], target: [f32; 3]) -> Scene {
    scene.camera.keys = vec![CameraKey { time: 0.0, position, target }];
    scene
}

/// One scene pack for every test: parameters, objects and the camera select no other permutation.
fn pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| Arc::new(common::scene_pack(&scene()))))
}

fn frames(scene: &Scene, count: u32) -> Vec<Rgba8Image> {
    let options = RenderOptions {
        frames: Some(count),
        size: Some(SIZE),
        keep_frames: true,
        texture_dirs: vec![repo().join("materials")],
        ..RenderOptions::default()
    };
    render(scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}")).frames
}

/// What `with` adds to each pixel's Rec. 709 luminance over `plain`, on the 0-255 scale.
fn added(with: &Rgba8Image, plain: &Rgba8Image) -> Vec<f64> {
    let lum = |p: &[u8]| 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]);
    with.pixels.chunks_exact(4).zip(plain.pixels.chunks_exact(4)).map(|(a, b)| lum(a) - lum(b)).collect()
}

type Point = (f64, f64);

/// The convex hull of `points`, in order round it (Andrew's monotone chain).
fn hull(mut points: Vec<Point>) -> Vec<Point> {
    points.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let cross = |o: Point, a: Point, b: Point| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut out: Vec<Point> = Vec::new();
    let backwards: Vec<Point> = points.iter().rev().copied().collect();
    for chain in [&points, &backwards] {
        let start = out.len();
        for &p in chain {
            while out.len() >= start + 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
    }
    out
}

fn segment_distance(p: Point, a: Point, b: Point) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy).max(1e-12)).clamp(0.0, 1.0);
    ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
}

/// Signed distance of `p` to the convex polygon `poly`, in pixels: negative inside.
fn polygon_distance(poly: &[Point], p: Point) -> f64 {
    let edges = (0..poly.len()).map(|i| (poly[i], poly[(i + 1) % poly.len()]));
    let d = edges.clone().map(|(a, b)| segment_distance(p, a, b)).fold(f64::MAX, f64::min);
    let cross = |(a, b): (Point, Point)| (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
    let signs: Vec<f64> = edges.map(cross).collect();
    let inside = signs.iter().all(|s| *s >= 0.0) || signs.iter().all(|s| *s <= 0.0);
    if inside {
        -d
    } else {
        d
    }
}

/// Pixel centres of the frame with their index.
fn pixels() -> impl Iterator<Item = (usize, Point)> {
    let [w, h] = SIZE;
    (0..(w * h) as usize).map(move |i| (i, ((i % w as usize) as f64 + 0.5, (i / w as usize) as f64 + 0.5)))
}

fn mean(values: impl Iterator<Item = f64>) -> (f64, usize) {
    let (sum, n) = values.fold((0.0, 0), |(s, n), v| (s + v, n + 1));
    (sum / n.max(1) as f64, n)
}

fn box_outline(scene: &Scene) -> Vec<Point> {
    let mut corners = Vec::new();
    for x in [-0.5, 0.5] {
        for y in [0.0, 1.0] {
            for z in [-0.5, 0.5] {
                corners.push(project(scene, [x, y, z], SIZE[0], SIZE[1]));
            }
        }
    }
    hull(corners)
}

#[test]
fn halos_appear_along_the_box_silhouette_and_not_across_its_faces() {
    let scene = without(scene(), &["box_shells"]);
    let with = frames(&scene, 1);
    let plain = frames(&without(scene.clone(), &["box_fins"]), 1);
    let add = added(&with[0], &plain[0]);
    let outline = box_outline(&scene);
    // Outside the outline, within the fins' reach; inside it, away from it by more than the
    // rounding of the rasterised edge.
    let (near, n_near) =
        mean(pixels().filter(|(_, p)| (0.5..6.0).contains(&polygon_distance(&outline, *p))).map(|(i, _)| add[i]));
    let (inside, n_inside) = mean(pixels().filter(|(_, p)| polygon_distance(&outline, *p) < -2.0).map(|(i, _)| add[i]));
    let brightest_inside =
        pixels().filter(|(_, p)| polygon_distance(&outline, *p) < -2.0).map(|(i, _)| add[i]).fold(0.0, f64::max);
    let far =
        pixels().filter(|(_, p)| polygon_distance(&outline, *p) > 10.0).map(|(i, _)| add[i].abs()).fold(0.0, f64::max);
    eprintln!(
        "halo: {near:.2} levels on average over {n_near} pixels just outside the outline, {inside:.3} over the \
         {n_inside} inside it (at most {brightest_inside:.2}), at most {far:.2} far from it"
    );
    assert!(n_near > 100 && n_inside > 500, "the box covers the frame's middle");
    assert!(near > 4.0, "the halo shows along the outline: {near:.2} levels");
    assert!(inside < 0.05 * near, "the halo stays off the box's faces: {inside:.3} inside against {near:.2}");
    assert!(brightest_inside < 0.5, "no crease inside the outline shows: {brightest_inside:.2} levels");
    assert!(far == 0.0, "the fins add nothing far from the box: {far:.2} levels");
    for d in &add {
        assert!(*d > -0.5, "the halo is added, it never darkens: {d:.2}");
    }
}

#[test]
fn the_halo_is_brighter_under_the_lamps_and_in_a_flash() {
    // Over the black sky, without the street: what the halo adds is the tone-mapped halo
    // alone, not its sum with a background the lamps brighten too.
    let scene = without(scene(), &["box_shells", "street"]);
    let outline = box_outline(&scene);
    // What the fins add just outside the outline, in `lit` (the scene relit), on average.
    let halo = |lit: &Scene| {
        let add = added(&frames(lit, 1)[0], &frames(&without(lit.clone(), &["box_fins"]), 1)[0]);
        mean(pixels().filter(|(_, p)| (0.5..6.0).contains(&polygon_distance(&outline, *p))).map(|(i, _)| add[i])).0
    };
    let mut dark = scene.clone();
    for light in &mut dark.lights {
        light.intensity = 0.0;
    }
    let mut flash = dark.clone();
    flash.lightning.keys =
        vec![LightningKey { time: 0.0, brightness: [1.0, 0.0] }, LightningKey { time: 1.0, brightness: [1.0, 0.0] }];
    let (lamps, unlit, flashed) = (halo(&scene), halo(&dark), halo(&flash));
    eprintln!("halo: {lamps:.2} levels under the lamps, {unlit:.2} with the lamps off, {flashed:.2} in a flash");
    assert!(unlit > 0.3, "the sky and the ambient light the halo: {unlit:.2} levels");
    assert!(lamps > 1.5 * unlit, "the lamps brighten the halo: {lamps:.2} against {unlit:.2}");
    assert!(flashed > 1.5 * unlit, "a flash brightens the halo: {flashed:.2} against {unlit:.2}");
}

/// The pixels along the box's three edges that face the eye in the test's view (the near
/// vertical edge and the two near top edges: both their faces are towards the camera), without
/// their ends, where they meet the silhouette.
fn front_creases(scene: &Scene) -> Vec<usize> {
    let edges =
        [([0.5, 0.0, 0.5], [0.5, 1.0, 0.5]), ([-0.5, 1.0, 0.5], [0.5, 1.0, 0.5]), ([0.5, 1.0, -0.5], [0.5, 1.0, 0.5])];
    let mut out = Vec::new();
    for (a, b) in edges {
        let lerp = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])];
        let (p, q) = (project(scene, lerp(0.2), SIZE[0], SIZE[1]), project(scene, lerp(0.8), SIZE[0], SIZE[1]));
        out.extend(pixels().filter(|(_, c)| segment_distance(*c, p, q) < 1.5).map(|(i, _)| i));
    }
    out.sort_unstable();
    out.dedup();
    out
}

#[test]
fn a_crease_seen_from_in_front_adds_nothing() {
    let scene = without(scene(), &["box_shells"]);
    let plain = frames(&without(scene.clone(), &["box_fins"]), 1);
    let creases = front_creases(&scene);
    let faded = added(&frames(&scene, 1)[0], &plain[0]);
    // The fade widened to the whole range of n·v: creases whose faces both face the eye show
    // again, the fainter the more squarely they face it.
    let unfaded = added(&frames(&with_params(scene, "box_fins", &[("silhouette", 1.0)]), 1)[0], &plain[0]);
    let (on, n) = mean(creases.iter().map(|&i| faded[i]));
    let brightest = creases.iter().map(|&i| faded[i]).fold(0.0, f64::max);
    let (widened, _) = mean(creases.iter().map(|&i| unfaded[i]));
    eprintln!(
        "along the {n} pixels of the creases facing the eye: {on:.3} levels on average (at most {brightest:.2}); \
         {widened:.2} with the silhouette widened to 1"
    );
    assert!(n > 40, "the creases cross the frame: {n} pixels");
    assert!(brightest < 0.5, "a crease seen from in front adds nothing: {brightest:.2} levels");
    assert!(widened > 1.5, "the same fins show once the test takes the crease in: {widened:.2} levels");
}

#[test]
fn splatters_add_light_on_the_top_surface_only() {
    let scene = without(scene(), &["box_fins"]);
    let count = 4;
    let with = frames(&scene, count);
    let plain = frames(&without(scene.clone(), &["box_shells"]), 1);
    let top = hull(
        [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]
            .iter()
            .map(|[x, z]| project(&scene, [*x, 1.0, *z], SIZE[0], SIZE[1]))
            .collect(),
    );
    let mut lit = vec![false; (SIZE[0] * SIZE[1]) as usize];
    let mut outside = 0.0f64;
    for frame in &with {
        let add = added(frame, &plain[0]);
        for (i, p) in pixels() {
            // The shells stand 3 to 33 mm above the top: a pixel of parallax.
            if polygon_distance(&top, p) > 1.5 {
                outside = outside.max(add[i].abs());
            } else if add[i] > 2.0 {
                lit[i] = true;
            }
        }
    }
    let inside = pixels().filter(|(_, p)| polygon_distance(&top, *p) < -1.0).count();
    let splashed = pixels().filter(|(i, p)| lit[*i] && polygon_distance(&top, *p) < -1.0).count();
    let share = splashed as f64 / inside as f64;
    eprintln!(
        "splatters lit {:.0}% of the top's {inside} pixels over {count} frames; at most {outside:.2} levels elsewhere",
        100.0 * share
    );
    assert!(inside > 150, "the top is in view: {inside} pixels");
    assert!(share > 0.15, "splatters cover the top: {:.1}% of it", 100.0 * share);
    assert!(outside == 0.0, "splatters add nothing off the top: {outside:.2} levels");
}

/// Where the view ray through the pixel centre `p` meets the plane y = `height`, from the
/// scene's first camera key (the inverse of `common::project`).
fn on_plane(scene: &Scene, p: Point, height: f64) -> Option<[f64; 2]> {
    let key = &scene.camera.keys[0];
    let (eye, target) = (key.position.map(f64::from), key.target.map(f64::from));
    let norm = |a: [f64; 3]| {
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let forward = norm([target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]]);
    let right = norm(cross(forward, [0.0, 1.0, 0.0]));
    let up = cross(right, forward);
    let f = 1.0 / (f64::from(scene.camera.fov_y).to_radians() / 2.0).tan();
    let aspect = f64::from(SIZE[0]) / f64::from(SIZE[1]);
    let ndc = (p.0 / f64::from(SIZE[0]) * 2.0 - 1.0, 1.0 - p.1 / f64::from(SIZE[1]) * 2.0);
    let (x, y) = (ndc.0 * aspect / f, ndc.1 / f);
    let dir: Vec<f64> = (0..3).map(|k| forward[k] + x * right[k] + y * up[k]).collect();
    let t = (height - eye[1]) / dir[1];
    (t > 0.0).then(|| [eye[0] + t * dir[0], eye[2] + t * dir[2]])
}

#[test]
fn a_splash_ring_spreads_over_its_life() {
    // Every cell of 25 cm splashes at its centre, all at once: one life of 0.4 s (12 frames) per
    // period, rings up to 10 cm, the crown 2 cm high leaning out by its height.
    let cell = 0.25;
    let scene = with_params(
        with_camera(without(scene(), &["box_fins"]), [0.0, 3.0, 0.9], [0.0, 1.0, 0.0]),
        "box_shells",
        &[
            ("cell_size", cell),
            ("radius", 0.1),
            ("flare", 1.0),
            ("crown_height", 0.02),
            ("jitter", 0.0),
            ("phase_spread", 0.0),
            ("density", 1.0),
            ("life", 0.4),
            ("period", 0.4),
        ],
    );
    let with = frames(&scene, 10);
    let plain = frames(&without(scene.clone(), &["box_shells"]), 1);
    // The light-weighted mean distance of what the shells add from the nearest cell centre, on
    // the top (the middle of the stack of shells).
    let radius = |frame: &Rgba8Image| {
        let add = added(frame, &plain[0]);
        let (mut sum, mut weight) = (0.0, 0.0);
        for (i, p) in pixels() {
            if add[i] <= 1.0 {
                continue;
            }
            let Some([x, z]) = on_plane(&scene, p, 1.015) else { continue };
            let centre = |v: f64| ((v / cell).floor() + 0.5) * cell;
            sum += add[i] * (x - centre(x)).hypot(z - centre(z));
            weight += add[i];
        }
        (sum / weight.max(1e-9), weight)
    };
    let radii: Vec<(f64, f64)> = [2usize, 4, 6, 8].iter().map(|&n| radius(&with[n])).collect();
    eprintln!(
        "mean ring radius at ages 2/12, 4/12, 6/12, 8/12 of a life: {}",
        radii.iter().map(|(r, _)| format!("{:.1} cm", 100.0 * r)).collect::<Vec<_>>().join(", ")
    );
    for (r, weight) in &radii {
        assert!(*weight > 100.0, "the rings are lit: {weight:.0}");
        assert!(*r < 0.5 * cell, "the rings stay inside their cells: {:.1} cm", 100.0 * r);
    }
    for pair in radii.windows(2) {
        assert!(
            pair[1].0 > pair[0].0 + 0.003,
            "the ring spreads: {:.1} cm then {:.1} cm",
            100.0 * pair[0].0,
            100.0 * pair[1].0
        );
    }
    assert!(radii[3].0 > 1.5 * radii[0].0, "the ring spreads over its life");
}

#[test]
fn two_runs_are_identical_and_the_halos_and_splatters_move() {
    let scene = scene();
    let (a, b) = (frames(&scene, 3), frames(&scene, 3));
    for (n, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(x.pixels == y.pixels, "frame {n} differs between two runs");
    }
    let changed = a[1].pixels.chunks_exact(4).zip(a[2].pixels.chunks_exact(4)).filter(|(p, q)| p != q).count();
    eprintln!("consecutive frames differ in {changed} pixels");
    assert!(changed > 20, "the streaks fall and the splashes play: {changed} pixels change");
}

#[test]
fn both_patterns_repeat_after_their_period() {
    // 0.2 s at 30 frames per second: six frames.
    let scene = with_params(with_params(scene(), "box_fins", &[("period", 0.2)]), "box_shells", &[("period", 0.2)]);
    let run = frames(&scene, 7);
    let plain = frames(&without(scene.clone(), &["box_fins", "box_shells"]), 4);
    assert!(plain[0].pixels == plain[3].pixels, "the scene without them is still");
    assert!(run[0].pixels == run[6].pixels, "frame 6 (t = 0.2 s) repeats frame 0");
    let changed = run[0].pixels.chunks_exact(4).zip(run[3].pixels.chunks_exact(4)).filter(|(p, q)| p != q).count();
    assert!(changed > 20, "half a period later the frame differs: {changed} pixels");
}
