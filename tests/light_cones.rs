//! The foggy light cones of issue 9 (chapter section 3.8.1), data only: the materials of
//! `materials/lights/` on the generated meshes `scenes/toyshop/meshes/light_cone*.obj`, drawn
//! by the street effect's transparent pass. The test scene is `scenes/rain` without its
//! raindrops (they move every frame) and its own light cones, with a light cone, its rain quad,
//! or both, under the near lamp, rendered small and compared with the same scene without them:
//!
//! - the cone adds light inside its projected outline, most under the lamp, and changes no
//!   pixel beside it; across its edge the added light rises from nothing without a step;
//! - the rain quad draws streaks that are long down the image and thin across it, and they
//!   move from frame to frame, while two runs give the same bytes; under a lamp tilted by 25°
//!   the streaks are still vertical (the quad is turned about the world's up axis) while the
//!   light they fill follows the tilted cone;
//! - time is wrapped: frames `period` seconds apart are byte-identical, nearer ones are not,
//!   and the fog moves across the wrap as between any two frames;
//! - at intensity 0 the cone and the rain quad change no byte of the frame.

mod common;

use std::sync::{Arc, OnceLock};

use common::{luminance, repo};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::Scene;
use downpour_dsl::scene_parse::parse_scene;
use downpour_dsl::SourceFile;
use downpour_runtime::render::{render, RenderOptions, RenderOutput};
use downpour_runtime::vulkan::{DeviceOptions, Rgba8Image};

/// Small enough for CI's lavapipe; the near lamp's cone is about 45 pixels wide at the ground.
const SIZE: [u32; 2] = [160, 90];
/// The scene's own size, for what needs finer pixels: the rain quad's streaks (a pixel wide and
/// eight long here; at half of it they are a third of a pixel apart and the material draws their
/// mean, a smooth sheet, as a mip-mapped rain texture would), and the profile across the cone's
/// edge.
const SCENE_SIZE: [u32; 2] = [320, 180];
/// The lamp's head (the underside of its glass) in the rain scene: the near lamp stands at the
/// origin, its head 0.85 m along its arm and 3.83 m up.
const HEAD: [f64; 3] = [0.85, 3.83, 0.0];
/// The cone materials' default shape (assets/src/light_cone.rs).
const TOP_RADIUS: f64 = 0.12;
const LENGTH: f64 = 3.83;
const HALF_ANGLE: f64 = 28.0;

/// A light cone at the near lamp's head, with `params` added to its own.
fn cone(params: &str, rotation: [f64; 3]) -> String {
    object("cone", "light_cone", params, rotation)
}

/// The rain quad of that cone.
fn cone_rain(params: &str, rotation: [f64; 3]) -> String {
    object("cone_rain", "light_cone_rain", params, rotation)
}

fn object(name: &str, material: &str, params: &str, rotation: [f64; 3]) -> String {
    let params = if params.is_empty() { String::new() } else { format!("params = {{ {params} }}\n") };
    format!(
        "[[objects]]\nname = \"{name}\"\nmesh = \"../toyshop/meshes/{material}.obj\"\nmaterial = \"{material}\"\n\
         position = [{}, {}, {}]\nrotation = [{}, {}, {}]\n{params}casts_shadow = false\n",
        HEAD[0], HEAD[1], HEAD[2], rotation[0], rotation[1], rotation[2]
    )
}

/// The rain scene without its raindrops and its own light cones, with `objects` (scene text)
/// added.
fn scene_with(objects: &[String]) -> Scene {
    let path = repo().join("scenes/rain/scene.toml");
    let text = format!("{}\n{}", std::fs::read_to_string(&path).unwrap(), objects.join("\n"));
    let file = Arc::new(SourceFile::new("scenes/rain/scene.toml", path.clone(), text));
    let mut scene = parse_scene(file, path.parent().unwrap().to_path_buf()).unwrap_or_else(|d| panic!("{d}"));
    scene.effects.retain(|e| e.name != "rain");
    let added: Vec<&str> = objects.iter().filter_map(|o| o.split('"').nth(1)).collect();
    scene.objects.retain(|o| !o.material.starts_with("light_cone") || added.contains(&o.name.as_str()));
    scene
}

/// One scene pack for every test: the parameters they change select no other permutation.
fn pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| {
        let scene = scene_with(&[cone("", [0.0; 3]), cone_rain("", [0.0; 3])]);
        Arc::new(common::scene_pack(&scene))
    }))
}

fn render_scene(scene: &Scene, frames: u32, size: [u32; 2], validate: bool) -> RenderOutput {
    let options = RenderOptions {
        frames: Some(frames),
        size: Some(size),
        keep_frames: true,
        texture_dirs: vec![repo().join("materials")],
        device: DeviceOptions { validate, ..DeviceOptions::default() },
        ..RenderOptions::default()
    };
    render(scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}"))
}

fn frames(scene: &Scene, count: u32) -> Vec<Rgba8Image> {
    render_scene(scene, count, SIZE, false).frames
}

fn scene_size_frames(scene: &Scene, count: u32) -> Vec<Rgba8Image> {
    render_scene(scene, count, SCENE_SIZE, false).frames
}

fn added(with: &Rgba8Image, without: &Rgba8Image) -> Vec<f64> {
    luminance(with).iter().zip(luminance(without)).map(|(a, b)| a - b).collect()
}

/// Rec. 709 luminance of each pixel in linear light (the display target's sRGB decoded), 0-1:
/// what a profile of brightness is measured in, since the encoding stretches the dark end.
fn linear_luminance(image: &Rgba8Image) -> Vec<f64> {
    let decode = |c: u8| {
        let c = f64::from(c) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    image
        .pixels
        .chunks_exact(4)
        .map(|p| 0.2126 * decode(p[0]) + 0.7152 * decode(p[1]) + 0.0722 * decode(p[2]))
        .collect()
}

/// Whether pixel `i` differs at all between two frames.
fn differs(a: &Rgba8Image, b: &Rgba8Image, i: usize) -> bool {
    a.pixels[4 * i..4 * i + 4] != b.pixels[4 * i..4 * i + 4]
}

fn project(scene: &Scene, p: [f64; 3]) -> (f64, f64) {
    common::project(scene, p, SIZE[0], SIZE[1])
}

fn project_at(scene: &Scene, p: [f64; 3], size: [u32; 2]) -> (f64, f64) {
    common::project(scene, p, size[0], size[1])
}

/// World point of the upright cone at (angle round the axis, fraction down it).
fn cone_point(phi: f64, v: f64) -> [f64; 3] {
    let r = TOP_RADIUS + LENGTH * v * HALF_ANGLE.to_radians().tan();
    [HEAD[0] + r * phi.cos(), HEAD[1] - LENGTH * v, HEAD[2] + r * phi.sin()]
}

/// The upright cone's outline in the image: the convex hull of its projected surface (a cone
/// is convex, so its image is the hull of its points).
fn cone_outline(scene: &Scene, size: [u32; 2]) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = (0..=40)
        .flat_map(|j| (0..128).map(move |i| (f64::from(i) / 128.0 * std::f64::consts::TAU, f64::from(j) / 40.0)))
        .map(|(phi, v)| project_at(scene, cone_point(phi, v), size))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &(f64, f64)>> =
            if pass == 0 { Box::new(points.iter()) } else { Box::new(points.iter().rev()) };
        for &p in ordered {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Signed distance in pixels from `p` to the outline: negative inside.
fn outline_distance(outline: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let n = outline.len();
    let area: f64 = (0..n).map(|k| outline[k].0 * outline[(k + 1) % n].1 - outline[(k + 1) % n].0 * outline[k].1).sum();
    let mut outside = f64::MIN;
    for k in 0..n {
        let (a, b) = (outline[k], outline[(k + 1) % n]);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        // Inside is on the side of each edge that the outline's winding (the sign of its area)
        // turns towards.
        let side = (ex * (p.1 - a.1) - ey * (p.0 - a.0)) / ex.hypot(ey).max(1e-9);
        outside = outside.max(-side * area.signum());
    }
    outside
}

fn pixel_centre(i: usize, size: [u32; 2]) -> (f64, f64) {
    let w = size[0] as usize;
    ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5)
}

/// Normalised autocorrelation of `values` (a `SCENE_SIZE` image) at the offset (dx, dy), dy >= 0.
fn autocorrelation(values: &[f64], dx: i64, dy: i64) -> f64 {
    let [w, h] = SCENE_SIZE.map(i64::from);
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let variance: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
    let mut sum = 0.0;
    for y in 0..h - dy {
        for x in (-dx).max(0)..w - dx.max(0) {
            sum += (values[(y * w + x) as usize] - mean) * (values[((y + dy) * w + x + dx) as usize] - mean);
        }
    }
    sum / variance.max(1e-12)
}

/// `values` less their mean over the seven pixels of their row round them: the streaks without
/// the smooth fade across the light they fall through, which would correlate in every
/// direction, and with all of their length.
fn high_pass(values: &[f64]) -> Vec<f64> {
    let [w, h] = SCENE_SIZE.map(|v| v as i64);
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let row = (x - 3).max(0)..=(x + 3).min(w - 1);
            let n = row.clone().count() as f64;
            values[i as usize] - row.map(|xx| values[(y * w + xx) as usize]).sum::<f64>() / n
        })
        .collect()
}

#[test]
fn the_cone_lights_the_air_under_the_lamp_and_nothing_beside_it() {
    let base = scene_with(&[]);
    let outline = cone_outline(&base, SIZE);
    let without = frames(&base, 2);
    let with = frames(&scene_with(&[cone("", [0.0; 3])]), 2);
    let (a, b) = (&with[1], &without[1]);
    let lum = added(a, b);
    // Under the lamp: round the projected axis, from just below the glass to half-way down.
    let axis: Vec<(f64, f64)> =
        (1..=5).map(|k| project(&base, [HEAD[0], HEAD[1] - LENGTH * 0.1 * f64::from(k), HEAD[2]])).collect();
    let near_axis = |i: usize| {
        let c = pixel_centre(i, SIZE);
        axis.iter().any(|p| (c.0 - p.0).abs() < 2.0 && (c.1 - p.1).abs() < 2.0)
    };
    let under: Vec<f64> = (0..lum.len()).filter(|&i| near_axis(i)).map(|i| lum[i]).collect();
    let under_mean = under.iter().sum::<f64>() / under.len() as f64;
    // Inside the outline, down to where the light has fallen to (1 − 0.6)² of its top.
    let lit_rows = project(&base, [HEAD[0], HEAD[1] - 0.6 * LENGTH, HEAD[2]]).1;
    let (mut beside, mut beside_changed, mut inside, mut inside_lit) = (0, 0, 0, 0);
    for (i, added) in lum.iter().enumerate() {
        let d = outline_distance(&outline, pixel_centre(i, SIZE));
        if d > 2.0 {
            beside += 1;
            beside_changed += usize::from(differs(a, b, i));
        } else if d < -3.0 && pixel_centre(i, SIZE).1 < lit_rows {
            inside += 1;
            inside_lit += usize::from(*added > 0.5);
        }
    }
    eprintln!(
        "under the lamp the cone adds {under_mean:.1} levels ({} pixels); {inside_lit} of {inside} pixels inside \
         its outline are brighter; {beside_changed} of {beside} pixels beside it changed",
        under.len()
    );
    assert!(under.len() >= 20, "the axis falls outside the image: {axis:?}");
    assert!(under_mean > 20.0, "the air under the lamp is barely lit: {under_mean:.1} levels");
    assert!(under.iter().all(|v| *v > 3.0), "a pixel under the lamp is unlit: {under:?}");
    assert!(inside_lit as f64 > 0.8 * inside as f64, "only {inside_lit} of {inside} pixels inside the cone are lit");
    assert!(beside > 5000, "the outline covers the image");
    assert_eq!(beside_changed, 0, "{beside_changed} pixels beside the cone changed");
}

#[test]
fn the_cone_fades_to_nothing_at_its_silhouette() {
    let base = scene_with(&[]);
    let outline = cone_outline(&base, SCENE_SIZE);
    let without = scene_size_frames(&base, 1);
    let on_axis = |v: f64| project_at(&base, [HEAD[0], HEAD[1] - LENGTH * v, HEAD[2]], SCENE_SIZE);
    let profiles = |params: &str| {
        let with = scene_size_frames(&scene_with(&[cone(params, [0.0; 3])]), 1);
        let lum: Vec<f64> =
            linear_luminance(&with[0]).iter().zip(linear_luminance(&without[0])).map(|(a, b)| a - b).collect();
        // Rows through the middle third of the cone, from outside its left edge to its axis.
        let w = SCENE_SIZE[0] as usize;
        (on_axis(0.3).1.ceil() as usize..on_axis(0.6).1.floor() as usize)
            .map(|y| {
                let axis_x = on_axis(0.45).0 as usize;
                let inside = |x: usize| outline_distance(&outline, pixel_centre(y * w + x, SCENE_SIZE)) < 0.0;
                let edge = (0..axis_x).find(|&x| inside(x)).expect("the row crosses the outline");
                (edge - 3..axis_x).map(|x| lum[y * w + x]).collect::<Vec<f64>>()
            })
            .collect::<Vec<_>>()
    };
    // (largest step between neighbours over the edge, from three pixels outside to twelve
    // inside; the first two pixels inside) as fractions of the row's peak.
    let measure = |rows: &[Vec<f64>]| {
        let (mut step, mut rim) = (0.0f64, 0.0f64);
        for row in rows {
            assert!(row.len() > 15 && row[..3].iter().all(|v| *v == 0.0), "light outside the outline: {row:?}");
            let peak = row.iter().copied().fold(0.0, f64::max).max(1e-3);
            step = step.max(row[..15].windows(2).map(|p| (p[1] - p[0]).abs()).fold(0.0, f64::max) / peak);
            rim = rim.max(row[3..5].iter().copied().fold(0.0, f64::max) / peak);
        }
        (step, rim)
    };
    let rows = profiles("");
    let (step, rim) = measure(&rows);
    let (hard_step, hard_rim) = measure(&profiles("edge_falloff = 0.25"));
    eprintln!(
        "across the cone's edge ({} rows): largest step {:.0} % of the peak, first pixels inside {:.0} %; \
         with edge_falloff 0.25: {:.0} %, {:.0} %; the middle row, linear: {:?}",
        rows.len(),
        100.0 * step,
        100.0 * rim,
        100.0 * hard_step,
        100.0 * hard_rim,
        rows[rows.len() / 2].iter().take(16).map(|v| (1000.0 * v).round() / 1000.0).collect::<Vec<_>>()
    );
    assert!(rows.len() >= 16, "{} rows", rows.len());
    assert!(rim < 0.2, "the first pixels inside the silhouette have {:.0} % of the light", 100.0 * rim);
    assert!(step < 0.2, "the light steps by {:.0} % of its peak between two pixels", 100.0 * step);
    // The measurement sees an edge where there is one: a nearly flat falloff is much harder.
    assert!(hard_rim > 2.0 * rim, "edge_falloff 0.25 does not harden the edge: {hard_rim:.2} against {rim:.2}");
}

/// What the rain quad adds in the last of `count` frames, and its frames.
fn rain_quad(rotation: [f64; 3], count: u32) -> (Vec<f64>, Vec<Rgba8Image>) {
    let without = scene_size_frames(&scene_with(&[]), count);
    let with = scene_size_frames(&scene_with(&[cone_rain("", rotation)]), count);
    let last = count as usize - 1;
    (added(&with[last], &without[last]).iter().map(|d| d.max(0.0)).collect(), with)
}

#[test]
fn the_rain_quad_draws_vertical_streaks_that_fall_and_repeat_run_to_run() {
    let (rain, first) = rain_quad([0.0; 3], 3);
    let streaks = high_pass(&rain);
    let second = scene_size_frames(&scene_with(&[cone_rain("", [0.0; 3])]), 3);
    assert!(first.iter().zip(&second).all(|(a, b)| a.pixels == b.pixels), "two runs differ");
    let down = autocorrelation(&streaks, 0, 2);
    let across = autocorrelation(&streaks, 2, 0);
    let moved = (0..rain.len()).filter(|&i| differs(&first[1], &first[2], i)).count();
    let lit = rain.iter().filter(|v| **v > 2.0).count();
    eprintln!(
        "rain quad: {lit} pixels lit, autocorrelation at two pixels {down:.2} down, {across:.2} across; {moved} \
         pixels changed between frames 1 and 2"
    );
    assert!(lit > 100, "the quad lights {lit} pixels");
    assert!(down > 0.3 && down > 2.0 * across, "streaks are not vertical: {down:.2} down, {across:.2} across");
    assert!(moved > lit / 4, "the rain barely moves: {moved} pixels changed, {lit} lit");
    let base = scene_with(&[]);
    let outline = cone_outline(&base, SCENE_SIZE);
    let outside = (0..rain.len())
        .filter(|&i| outline_distance(&outline, pixel_centre(i, SCENE_SIZE)) > 2.0 && differs(&first[1], &first[2], i))
        .count();
    assert_eq!(outside, 0, "{outside} pixels outside the cone changed");
}

/// The lag-3 autocorrelation down the image, straight and leaning one pixel either way.
fn lean(rain: &[f64]) -> [f64; 3] {
    let streaks = high_pass(rain);
    [-1, 0, 1].map(|dx| autocorrelation(&streaks, dx, 3))
}

/// The mean column of the rain's light in the lower half of the quad (the upper half is where
/// the tilted and upright quads overlap).
fn lower_centroid(rain: &[f64], from_row: usize) -> f64 {
    let w = SCENE_SIZE[0] as usize;
    let (mut sum, mut weight) = (0.0, 0.0);
    for (i, v) in rain.iter().enumerate().filter(|(i, _)| i / w >= from_row) {
        sum += v * (i % w) as f64;
        weight += v;
    }
    sum / weight.max(1e-9)
}

#[test]
fn the_rain_quad_stays_vertical_under_an_angled_lamp() {
    let (upright, _) = rain_quad([0.0; 3], 2);
    let (tilted, _) = rain_quad([0.0, 0.0, 25.0], 2);
    let base = scene_with(&[]);
    let from_row = project_at(&base, [HEAD[0], HEAD[1] - 0.5 * LENGTH, HEAD[2]], SCENE_SIZE).1 as usize;
    let (straight, leaning) = (lean(&upright), lean(&tilted));
    let shift = lower_centroid(&tilted, from_row) - lower_centroid(&upright, from_row);
    // Rotated 25° about z, the lamp's axis leans towards +x: where its lower half goes.
    let (sin, cos) = 25f64.to_radians().sin_cos();
    let on_axis = |v: f64, (s, c): (f64, f64)| {
        project_at(&base, [HEAD[0] + LENGTH * v * s, HEAD[1] - LENGTH * v * c, HEAD[2]], SCENE_SIZE).0
    };
    let expected = on_axis(0.7, (sin, cos)) - on_axis(0.7, (0.0, 1.0));
    eprintln!(
        "autocorrelation three pixels down, leaning left / straight / right: upright lamp {straight:.2?}, lamp \
         tilted 25°: {leaning:.2?}; the tilted quad's lower half moved {shift:.1} pixels, its axis {expected:.1}"
    );
    // The light moves with the lamp, and the streaks stay vertical.
    assert!(expected.abs() > 16.0, "the tilt hardly moves the axis in the image: {expected:.1} pixels");
    assert!(
        shift * expected.signum() > 0.4 * expected.abs(),
        "the tilted quad did not follow its lamp: {shift:.1} pixels"
    );
    for (name, c) in [("upright", straight), ("tilted", leaning)] {
        assert!(c[1] > 0.2, "{name}: the streaks are not long down the image: {c:.2?}");
        assert!(c[1] > 1.3 * c[0].max(c[2]), "{name}: the streaks lean: {c:.2?}");
    }
}

#[test]
fn time_wraps_to_the_period_without_a_seam() {
    // 32 frames a second and a two-second period: frames 64 apart are one period apart, every
    // frame's time is a binary fraction, exact in f32, and the fog moves a fifth of a cell of
    // its finer noise a frame.
    let at_32_fps = |objects: &[String]| {
        let mut scene = scene_with(objects);
        scene.rate = 32.0;
        render_scene(&scene, 66, SIZE, true)
    };
    let both = at_32_fps(&[cone("period = 2.0", [0.0; 3]), cone_rain("period = 2.0", [0.0; 3])]);
    let f = &both.frames;
    let changed = |a: usize, b: usize| (0..f[a].pixels.len() / 4).filter(|&i| differs(&f[a], &f[b], i)).count();
    // How much the fog moves from one frame to the next, in mean levels of luminance (the rain
    // is new in every frame: it would hide a jump of the fog).
    let fog = at_32_fps(&[cone("period = 2.0", [0.0; 3])]).frames;
    let motion = |a: usize| {
        let d = added(&fog[a + 1], &fog[a]);
        d.iter().map(|v| v.abs()).sum::<f64>() / d.len() as f64
    };
    let highest = (1..63).map(motion).fold(0.0, f64::max);
    eprintln!(
        "pixels changed: frames 0 and 1 {}, 0 and 64 {}, 1 and 65 {}; the fog moves at most {highest:.3} levels \
         a frame, {:.3} across the wrap (frames 63 to 64)",
        changed(0, 1),
        changed(0, 64),
        changed(1, 65),
        motion(63)
    );
    assert_eq!(both.report.validation_messages, 0, "{:?}", both.report.validation);
    assert!(changed(0, 1) > 50, "the fog and the rain do not move");
    assert_eq!(changed(0, 64), 0, "t = 0 and t = 2 s differ");
    assert_eq!(changed(1, 65), 0, "t = 1/32 s and t = 2 1/32 s differ");
    // The wrap is not a jump: the fog drifts on across it as between any two frames.
    assert!(motion(63) < 1.25 * highest, "the fog jumps at the wrap: {:.3} against {highest:.3}", motion(63));
}

#[test]
fn at_intensity_zero_the_cone_and_its_rain_add_nothing() {
    let without = frames(&scene_with(&[]), 2);
    let dark = frames(&scene_with(&[cone("intensity = 0.0", [0.0; 3]), cone_rain("intensity = 0.0", [0.0; 3])]), 2);
    let lit = frames(&scene_with(&[cone("", [0.0; 3]), cone_rain("", [0.0; 3])]), 2);
    for ((a, b), c) in dark.iter().zip(&without).zip(&lit) {
        let count = |x: &Rgba8Image| (0..x.pixels.len() / 4).filter(|&i| differs(x, b, i)).count();
        assert!(count(c) > 1000, "the lit cone changes {} pixels", count(c));
        assert_eq!(count(a), 0, "{} pixels changed by a cone of intensity 0", count(a));
    }
}
