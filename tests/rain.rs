//! The raindrop particles of issue 9, an effect of data files only (`materials/rain/`): the
//! committed test scene `scenes/rain` is built into a scene pack and rendered small, with and
//! without the rain, and what the drops do to the pixels is measured. The rain adds light
//! spread over the whole frame and never darkens, most of all near the lamps; two runs give the
//! same bytes; the streaks are longer than wide, vertically, because they are stretched along
//! the drops' motion (with a zero shutter they are round); drag so stiff that `k·dt = 100`
//! still renders steady rain that moves at its terminal velocity while the wind changes (the
//! same test fails with an explicit Euler step); and the drop count sizes the particle buffer
//! in the frame graph, 32 bytes a drop, while the drops past the count at each time draw
//! nothing; and no drop is drawn under the scene's awning (the overhead occlusion map), at 30
//! or at 15 frames per second, while the open street beside it has rain.

mod common;

use std::sync::{Arc, OnceLock};

use common::{luminance, repo};
use downpour_dsl::build::{self, LibraryPaths};
use downpour_dsl::effect::{PassKind, Size};
use downpour_dsl::frame::ResourceDecl;
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Scene, SceneValue};
use downpour_dsl::scene_parse::{load_scene, parse_scene};
use downpour_dsl::SourceFile;
use downpour_runtime::render::{render, RenderOptions};
use downpour_runtime::vulkan::Rgba8Image;

/// Small enough for CI's lavapipe, large enough for streaks several pixels long.
const SIZE: [u32; 2] = [240, 135];
/// Frames rendered; the last ones are measured (the rain is steady from the first).
const FRAMES: u32 = 6;
/// A pixel is rain where the drops add more than this to its luminance (of 255).
const RAIN_THRESHOLD: f64 = 6.0;

fn rain_scene() -> Scene {
    load_scene(&repo().join("scenes/rain/scene.toml")).unwrap_or_else(|d| panic!("{d}"))
}

/// The rain scene with `extra` appended to its text (more keys for `[effects.rain]` must come
/// as a table of their own, such as keyframes).
fn rain_scene_with(extra: &str) -> Scene {
    let path = repo().join("scenes/rain/scene.toml");
    let text = format!("{}\n{extra}", std::fs::read_to_string(&path).unwrap());
    let file = Arc::new(SourceFile::new("scenes/rain/scene.toml", path.clone(), text));
    parse_scene(file, path.parent().unwrap().to_path_buf()).unwrap_or_else(|d| panic!("{d}"))
}

/// The scene with the rain effect's parameter `name` set to `value`.
fn with_rain_param(mut scene: Scene, name: &str, value: SceneValue) -> Scene {
    let rain = scene.effects.iter_mut().find(|e| e.name == "rain").expect("the scene enables the rain");
    rain.params.retain(|(p, _, _)| p != name);
    rain.params.push((name.to_owned(), value, 0..0));
    scene
}

fn without_rain(mut scene: Scene) -> Scene {
    scene.effects.retain(|e| e.name != "rain");
    scene
}

/// One scene pack for every test: the parameters they change select no other permutation.
fn pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| {
        let scene = rain_scene();
        Arc::new(common::scene_pack(&scene))
    }))
}

fn frames(scene: &Scene) -> Vec<Rgba8Image> {
    frames_of(scene, FRAMES)
}

fn frames_of(scene: &Scene, count: u32) -> Vec<Rgba8Image> {
    let options = RenderOptions { frames: Some(count), size: Some(SIZE), keep_frames: true, ..options() };
    render(scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}")).frames
}

/// Textures the materials name (the splash flipbook) are found in the library's folder.
fn options() -> RenderOptions {
    RenderOptions { texture_dirs: vec![repo().join("materials")], ..RenderOptions::default() }
}

/// What the rain adds to each pixel's luminance (negative where it darkens).
fn rain_added(with: &Rgba8Image, without: &Rgba8Image) -> Vec<f64> {
    luminance(with).iter().zip(luminance(without)).map(|(a, b)| a - b).collect()
}

fn rain_fraction(added: &[f64]) -> f64 {
    added.iter().filter(|d| **d > RAIN_THRESHOLD).count() as f64 / added.len() as f64
}

/// Normalised autocorrelation of `values` (a `w`×`h` image) at the offset (dx, dy).
fn autocorrelation(values: &[f64], w: usize, h: usize, dx: usize, dy: usize) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let variance: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
    let mut sum = 0.0;
    for y in 0..h - dy {
        for x in 0..w - dx {
            sum += (values[y * w + x] - mean) * (values[(y + dy) * w + x + dx] - mean);
        }
    }
    sum / variance.max(1e-12)
}

/// The streaks' elongation: vertical against horizontal autocorrelation of the rain's light at
/// a lag of two pixels (a streak 1.5 pixels wide and ten long correlates far more down it).
fn vertical_over_horizontal(added: &[f64]) -> (f64, f64) {
    let [w, h] = SIZE.map(|v| v as usize);
    let positive: Vec<f64> = added.iter().map(|d| d.max(0.0)).collect();
    (autocorrelation(&positive, w, h, 0, 2), autocorrelation(&positive, w, h, 2, 0))
}

#[test]
fn rain_adds_light_over_the_whole_frame_and_never_darkens_it() {
    let scene = rain_scene();
    let with = frames(&scene);
    let without = frames(&without_rain(scene));
    let last = with.len() - 1;
    let added = rain_added(&with[last], &without[last]);
    let fraction = rain_fraction(&added);
    let [w, h] = SIZE.map(|v| v as usize);
    // A 4×4 grid: the rain is everywhere, over the street, the lamps and the sky, not in a blob.
    let mut cells = [0usize; 16];
    for (i, d) in added.iter().enumerate() {
        if *d > RAIN_THRESHOLD {
            cells[(i % w) * 4 / w + 4 * ((i / w) * 4 / h)] += 1;
        }
    }
    let cell_pixels = (w * h / 16) as f64;
    let covered = cells.iter().filter(|&&n| n as f64 > 0.01 * cell_pixels).count();
    let darkened = added.iter().filter(|d| **d < -1.5).count();
    eprintln!(
        "rain covers {:.1}% of the frame; per cell {:?} %; {darkened} pixels darker",
        100.0 * fraction,
        cells.map(|n| (100.0 * n as f64 / cell_pixels).round())
    );
    assert!(fraction > 0.04, "the rain changes {:.2}% of the pixels", 100.0 * fraction);
    assert_eq!(covered, 16, "rain in {covered} of 16 cells of the frame: {cells:?}");
    // The streaks add their light over the scene they refract (sort-free), and the default
    // refraction bends it too little to show a darker street through a drop than beside it.
    assert_eq!(darkened, 0, "{darkened} pixels darker with the rain");
}

/// A drop shows the scene behind it bent: the same drops drawn with no refraction and with a
/// strong one (5 % of the frame's height at their edges: 7 pixels here) differ where the scene
/// behind them changes across that reach (the lamp posts, the bulbs, the horizon), and not where
/// it is flat (the dark sky, the middle of the street): the drop shows the street beside it,
/// which is only different from what is behind it where the street changes.
#[test]
fn drops_refract_the_scene_behind_them() {
    let drops = |refraction: f64| {
        let scene = with_rain_param(rain_scene(), "refraction", SceneValue::Float(refraction));
        frames_of(&with_rain_param(scene, "splashes", SceneValue::Int(0)), 3).pop().unwrap()
    };
    let (straight, bent) = (drops(0.0), drops(0.05));
    let behind = luminance(&frames_of(&without_rain(rain_scene()), 3)[2]);
    let [w, h] = SIZE.map(|v| v as usize);
    let reach = 8;
    let (a, b) = (luminance(&straight), luminance(&bent));
    let (mut at_edges, mut flat) = ((0usize, 0usize), (0usize, 0usize));
    for y in 0..h {
        for x in reach..w - reach {
            let around = (x - reach..=x + reach).map(|i| behind[y * w + i]);
            let (lo, hi) = around.fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(v), h.max(v)));
            let differs = (a[y * w + x] - b[y * w + x]).abs() > 2.0;
            let bin = if hi - lo > 40.0 {
                &mut at_edges
            } else if hi - lo < 1.0 {
                &mut flat
            } else {
                continue;
            };
            bin.0 += usize::from(differs);
            bin.1 += 1;
        }
    }
    let share = |(n, of): (usize, usize)| n as f64 / of.max(1) as f64;
    eprintln!(
        "refraction changes (by more than 2 levels) {:.2}% of the pixels where the scene behind changes across {reach} px ({} pixels), \
         {:.3}% where it is flat ({} pixels)",
        100.0 * share(at_edges),
        at_edges.1,
        100.0 * share(flat),
        flat.1
    );
    // The street's textures leave fewer flat pixels behind the drops than a plain colour did.
    assert!(at_edges.1 > 200 && flat.1 > 1000, "regions: {at_edges:?} {flat:?}");
    assert!(share(at_edges) > 0.005, "drops show nothing of the scene beside them: {at_edges:?}");
    assert!(share(flat) < 0.1 * share(at_edges), "refraction changes flat regions: {flat:?} against {at_edges:?}");
}

/// Where a world point lands in the image, from the scene's first camera key.
fn project(scene: &Scene, p: [f64; 3]) -> (f64, f64) {
    common::project(scene, p, SIZE[0], SIZE[1])
}

#[test]
fn drops_near_a_lamp_are_brighter() {
    let scene = rain_scene();
    let without = frames(&without_rain(scene.clone()));
    let last = without.len() - 1;
    let lit = rain_added(&frames(&scene)[last], &without[last]);
    let unlit = rain_added(
        &frames(&with_rain_param(scene.clone(), "light_gain", SceneValue::Float(0.0)))[last],
        &without[last],
    );
    // Around each lamp's bulb, against what lies far from both.
    let [w, h] = SIZE.map(|v| v as usize);
    let bulbs: Vec<(f64, f64)> = scene.lights.iter().map(|l| project(&scene, l.position.map(f64::from))).collect();
    let distance = |i: usize, b: (f64, f64)| ((i % w) as f64 - b.0).hypot((i / w) as f64 - b.1) / h as f64;
    let near = |i: usize| distance(i, bulbs[0]) < 0.15;
    let far = |i: usize| bulbs.iter().all(|b| distance(i, *b) > 0.5);
    let mean = |added: &[f64], region: &dyn Fn(usize) -> bool| {
        let v: Vec<f64> = (0..added.len()).filter(|&i| region(i)).map(|i| added[i].max(0.0)).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let near_gain = mean(&lit, &near) / mean(&unlit, &near);
    let far_gain = mean(&lit, &far) / mean(&unlit, &far);
    eprintln!(
        "the lamps make the rain {near_gain:.2} times brighter within 0.15 of the image height of the near \
         bulb at ({:.0}, {:.0}), {far_gain:.2} times far from both bulbs",
        bulbs[0].0, bulbs[0].1
    );
    assert!(near_gain > 3.0, "drops by the bulb are brighter: {near_gain:.2}");
    assert!(
        near_gain > 1.8 * far_gain,
        "most of the lamps' light is on the drops near them: {near_gain:.2}, {far_gain:.2}"
    );
}

#[test]
fn two_runs_of_the_rain_are_identical_and_the_drops_move() {
    let scene = rain_scene();
    let (a, b) = (frames(&scene), frames(&scene));
    for (n, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(x.pixels == y.pixels, "frame {n} differs between two runs");
    }
    let changed = |p: &Rgba8Image, q: &Rgba8Image| {
        luminance(p).iter().zip(luminance(q)).filter(|(x, y)| (*x - y).abs() > RAIN_THRESHOLD).count()
    };
    let moved = changed(&a[a.len() - 2], &a[a.len() - 1]) as f64 / (SIZE[0] * SIZE[1]) as f64;
    eprintln!("consecutive frames differ in {:.1}% of the pixels", 100.0 * moved);
    assert!(moved > 0.03, "the drops move from frame to frame: {:.2}% of the pixels change", 100.0 * moved);
}

#[test]
fn streaks_are_stretched_vertically_along_the_drops_motion() {
    let scene = rain_scene();
    let without = frames(&without_rain(scene.clone()));
    let last = without.len() - 1;
    let with = frames(&scene);
    let (vertical, horizontal) = vertical_over_horizontal(&rain_added(&with[last], &without[last]));
    // With the shutter closed a drop is a round dot of its width: no direction.
    let dots = frames(&with_rain_param(scene, "shutter", SceneValue::Float(0.0)));
    let (dot_v, dot_h) = vertical_over_horizontal(&rain_added(&dots[last], &without[last]));
    eprintln!(
        "autocorrelation at 2 px: streaks vertical {vertical:.3}, horizontal {horizontal:.3}; \
         zero shutter vertical {dot_v:.3}, horizontal {dot_h:.3}"
    );
    assert!(vertical > 0.3, "streaks correlate down their length: {vertical:.3}");
    assert!(vertical > 3.0 * horizontal, "streaks: vertical {vertical:.3} against horizontal {horizontal:.3}");
    assert!(dot_v < 0.5 * vertical, "a zero shutter draws no streak: vertical {dot_v:.3} against {vertical:.3}");
    assert!(dot_v < 0.15, "a zero shutter draws dots shorter than 2 pixels: vertical {dot_v:.3}");
}

#[test]
fn stiff_drag_renders_steady_rain_at_its_terminal_velocity() {
    // 30 frames per second and k = 3000 / s: k·dt = 100. The exact update takes every drop to
    // its terminal velocity, wind + g/k, in one step and keeps it there; an explicit Euler step
    // would multiply each change of the wind by -99 every frame. Still air until 0.1 s (frame
    // 3), then a downdraft ramping to 8 m/s at 0.2 s (frame 6).
    let scene = rain_scene();
    assert_eq!(scene.rate, 30.0, "the scene runs at 30 frames per second");
    let keys = "[[effects.rain.keys]]\ntime = 0.0\nwind = [0.0, 0.0, 0.0]\n\n\
                [[effects.rain.keys]]\ntime = 0.1\nwind = [0.0, 0.0, 0.0]\n\n\
                [[effects.rain.keys]]\ntime = 0.2\nwind = [0.0, -8.0, 0.0]\n";
    // The drops alone: splashes play on whatever the drops do.
    let no_splashes = |s: Scene| with_rain_param(s, "splashes", SceneValue::Int(0));
    let stiff = no_splashes(with_rain_param(rain_scene_with(keys), "drag", SceneValue::Float(3000.0)));
    let count = 8;
    let run = frames_of(&stiff, count);
    let without = frames_of(&without_rain(scene.clone()), count);
    let default = frames_of(&no_splashes(scene.clone()), count);
    let fractions: Vec<f64> = run.iter().zip(&without).map(|(a, b)| rain_fraction(&rain_added(a, b))).collect();
    let changed = |a: &Rgba8Image, b: &Rgba8Image| {
        luminance(a).iter().zip(luminance(b)).filter(|(x, y)| (*x - y).abs() > RAIN_THRESHOLD).count()
    };
    let pixels = f64::from(SIZE[0] * SIZE[1]);
    let still: Vec<f64> = (1..=3).map(|n| changed(&run[n - 1], &run[n]) as f64 / (fractions[n] * pixels)).collect();
    let last = count as usize - 1;
    let moved = changed(&run[last - 1], &run[last]) as f64 / (fractions[last] * pixels);
    let (v_stiff, h_stiff) = vertical_over_horizontal(&rain_added(&run[last], &without[last]));
    let (v_default, _) = vertical_over_horizontal(&rain_added(&default[last], &without[last]));
    let default_fraction = rain_fraction(&rain_added(&default[last], &without[last]));
    eprintln!(
        "k·dt = 100: rain fraction per frame {:?}; in still air {:?} of the rain pixels change per frame, \
         in the 8 m/s downdraft {moved:.2}; then autocorrelation vertical {v_stiff:.3}, horizontal {h_stiff:.3} \
         (default drops at 8.2 m/s: vertical {v_default:.3}, rain fraction {default_fraction:.3})",
        fractions.iter().map(|f| (f * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
        still.iter().map(|f| (f * 1000.0).round() / 1000.0).collect::<Vec<_>>()
    );
    // No drop lost (a NaN or infinite position draws nothing) and none thrown across the frame.
    assert!(fractions.iter().all(|f| *f > 0.01), "rain in every frame: {fractions:?}");
    assert!(fractions.iter().all(|f| *f < 1.5 * default_fraction), "no streak runs wild: {fractions:?}");
    // In still air the terminal velocity is g/k = 3.3 mm/s: the drops hang, and the rain is
    // steady from frame to frame.
    assert!(still.iter().all(|f| *f < 0.05), "drops at 3.3 mm/s barely move: {still:?}");
    let hanging = &fractions[..4];
    assert!(hanging.iter().all(|f| (f / hanging[0] - 1.0).abs() < 0.05), "steady rain: {hanging:?}");
    // In the downdraft they fall with the air at once: the same long vertical streaks as the
    // default drops falling at 9.81 / 1.2 = 8.2 m/s, moving from frame to frame.
    assert!(moved > 0.5, "falling drops move: {moved:.2} of the rain pixels change");
    assert!(v_stiff > 3.0 * h_stiff, "stiff drops falling at 8 m/s streak vertically: {v_stiff:.3}, {h_stiff:.3}");
    assert!(
        (v_stiff - v_default).abs() < 0.25 * v_default,
        "streaks as long as at 8.2 m/s: {v_stiff:.3}, {v_default:.3}"
    );
    assert!(
        (fractions[last] / default_fraction - 1.0).abs() < 0.3,
        "as much rain as the default's: {:.3} against {default_fraction:.3}",
        fractions[last]
    );
}

#[test]
fn the_drop_count_sizes_the_particle_buffer_at_32_bytes_a_drop() {
    let library = build::load_library(&LibraryPaths::in_repository(&repo())).unwrap_or_else(|d| panic!("{d}"));
    let drops = |scene: &Scene| {
        let frame = downpour_dsl::reach::resolve_frame(scene, &library).unwrap_or_else(|d| panic!("{d}"));
        let i = frame.resources.iter().position(|r| r.name == "drops").expect("a drops buffer");
        let r = &frame.resources[i];
        assert!(matches!(&r.decl, ResourceDecl::Buffer(b) if b.element == "Particle"), "{:?}", r.decl);
        assert!(frame.live(i), "the buffer is created");
        // One invocation per drop, and the particles pass draws the same buffer.
        let passes: Vec<&PassKind> = frame.order.iter().map(|&p| &frame.passes[p].pass.kind).collect();
        assert!(passes.iter().any(|k| matches!(k, PassKind::Compute { material, threads, .. }
            if material == "rain_simulate" && matches!(&threads[0], Size::Resource(b) if b == "drops"))));
        assert!(passes.iter().any(|k| matches!(k, PassKind::Particles { material, buffer, .. }
            if material == "raindrop" && buffer == "drops")));
        // `inspect --graph` shows the same: name, element, count, bytes, owner.
        let text = frame.describe();
        let line = format!("drops [Particle] {} {} bytes rain", r.elements, r.bytes);
        assert!(text.lines().any(|l| l.split_whitespace().collect::<Vec<_>>().join(" ") == line), "{line}\n{text}");
        (r.elements, r.bytes)
    };
    // The scene's override, the effect's default, a keyframe above both, and a million.
    assert_eq!(drops(&rain_scene()), (16000, 16000 * 32));
    let mut default = rain_scene();
    default.effects.iter_mut().find(|e| e.name == "rain").unwrap().params.retain(|(p, _, _)| p != "count");
    assert_eq!(drops(&default), (12000, 12000 * 32));
    let keyed = rain_scene_with("[[effects.rain.keys]]\ntime = 0.1\ncount = 50000\n");
    assert_eq!(drops(&keyed), (50000, 50000 * 32), "the largest count over the keyframes");
    let million = with_rain_param(rain_scene(), "count", SceneValue::Int(1_000_000));
    assert_eq!(drops(&million), (1_000_000, 32_000_000));
    // Past the parameter's range the scene is refused at the override.
    let over = with_rain_param(rain_scene(), "count", SceneValue::Int(1_000_001));
    let err = downpour_dsl::reach::resolve_frame(&over, &library).expect_err("over the range").to_string();
    assert!(err.contains("count"), "{err}");
}

#[test]
fn drops_past_the_count_at_this_time_are_not_drawn() {
    // The count keyed from the scene's 16000 down to none from 0.1 s (frame 3 at 30 fps): the
    // buffer keeps 16000 elements and the simulation leaves the others unborn, drawing nothing.
    // Without splashes, which would still play on the street.
    let keyed = with_rain_param(
        rain_scene_with(
            "[[effects.rain.keys]]\ntime = 0.0\ncount = 16000\n\n[[effects.rain.keys]]\ntime = 0.1\ncount = 0\n",
        ),
        "splashes",
        SceneValue::Int(0),
    );
    let with = frames(&keyed);
    let without = frames(&without_rain(rain_scene()));
    let fractions: Vec<f64> = with.iter().zip(&without).map(|(a, b)| rain_fraction(&rain_added(a, b))).collect();
    eprintln!("rain fraction per frame with the count keyed to 0 at frame 3: {fractions:?}");
    assert!(fractions[..3].iter().all(|f| *f > 0.04), "rain before the key: {fractions:?}");
    for (n, (a, b)) in with.iter().zip(&without).enumerate().skip(3) {
        assert!(a.pixels == b.pixels, "frame {n} still shows rain with the count at 0");
    }
}

/// The awning's footprint in the scene, x and z ranges in metres, and the height of its
/// underside (the box mesh spans x and z in [-0.5, 0.5] and y in [0, 1] before its scale).
fn awning(scene: &Scene) -> ([f64; 2], [f64; 2], f64) {
    let o = scene.objects.iter().find(|o| o.name == "awning").expect("the rain scene has an awning");
    let (p, s) = (o.position.map(f64::from), o.scale.map(f64::from));
    ([p[0] - s[0] / 2.0, p[0] + s[0] / 2.0], [p[2] - s[2] / 2.0, p[2] + s[2] / 2.0], p[1])
}

/// Where the view ray through the centre of pixel (x, y) meets the ground (y = 0), from the
/// scene's first camera key (the inverse of `project`); None for a ray that does not go down.
fn ground_hit(scene: &Scene, x: usize, y: usize) -> Option<[f64; 3]> {
    let [w, h] = SIZE.map(f64::from);
    let key = &scene.camera.keys[0];
    let (eye, target) = (key.position.map(f64::from), key.target.map(f64::from));
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let norm = |a: [f64; 3]| {
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let forward = norm(sub(target, eye));
    let right = norm(cross(forward, [0.0, 1.0, 0.0]));
    let up = cross(right, forward);
    let f = 1.0 / (f64::from(scene.camera.fov_y).to_radians() / 2.0).tan();
    let ndc = (2.0 * (x as f64 + 0.5) / w - 1.0, 1.0 - 2.0 * (y as f64 + 0.5) / h);
    let (a, b) = (ndc.0 * (w / h) / f, ndc.1 / f);
    let d: Vec<f64> = (0..3).map(|i| forward[i] + a * right[i] + b * up[i]).collect();
    if d[1] >= -1e-6 {
        return None;
    }
    let t = -eye[1] / d[1];
    Some([eye[0] + t * d[0], 0.0, eye[2] + t * d[2]])
}

/// The rain under the awning and beside it, seen by a camera standing under the awning looking
/// out at the open street: the mean light the rain adds and the fraction of rain pixels over the
/// pixels whose view ray stays under the awning all the way to the ground (it ends at least
/// `margin` inside the footprint: the camera is under it too, the footprint is convex and the
/// ray below its underside), and the same over those whose ray reaches the ground in the open,
/// at least a metre past the awning's front edge.
fn rain_under_and_beside_the_awning(rate: f32, count: i64) -> ((f64, f64), (f64, f64)) {
    let mut scene = with_rain_param(rain_scene(), "count", SceneValue::Int(count));
    scene.rate = rate;
    let (xs, zs, underside) = awning(&scene);
    let key = &mut scene.camera.keys[0];
    key.position = [((xs[0] + xs[1]) / 2.0) as f32, 1.2, (zs[0] + 1.5) as f32];
    key.target = [((xs[0] + xs[1]) / 2.0) as f32, 0.0, (zs[1] + 1.5) as f32];
    assert!(f64::from(key.position[1]) < underside, "the camera stands under the awning");
    scene.camera.keys.truncate(1);
    let with = frames(&scene);
    let without = frames(&without_rain(scene.clone()));
    let last = with.len() - 1;
    let added = rain_added(&with[last], &without[last]);
    let margin = 0.4;
    let inside = |p: [f64; 3], m: f64| p[0] > xs[0] + m && p[0] < xs[1] - m && p[2] > zs[0] + m && p[2] < zs[1] - m;
    let [w, h] = SIZE.map(|v| v as usize);
    let (mut under, mut open) = (Vec::new(), Vec::new());
    for (i, d) in added.iter().enumerate() {
        match ground_hit(&scene, i % w, i / w) {
            Some(p) if inside(p, margin) => under.push(*d),
            Some(p) if p[2] > zs[1] + 1.0 && p[2] < zs[1] + 12.0 => open.push(*d),
            _ => {}
        }
    }
    assert!(under.len() > w * h / 10 && open.len() > w * h / 20, "regions: {} and {} pixels", under.len(), open.len());
    let stats = |v: &[f64]| (v.iter().map(|d| d.max(0.0)).sum::<f64>() / v.len() as f64, rain_fraction(v));
    (stats(&under), stats(&open))
}

#[test]
fn no_rain_falls_under_the_awning() {
    // 48,000 drops in the box around the camera (about 14 a cubic metre): without the occlusion
    // map a hundred of them would be in view under the awning at any time.
    for (rate, count) in [(30.0, 48_000), (15.0, 48_000)] {
        let ((under_mean, under_fraction), (open_mean, open_fraction)) = rain_under_and_beside_the_awning(rate, count);
        eprintln!(
            "{rate} fps, {count} drops: under the awning the rain adds {under_mean:.4} on average, {:.3}% of \
             the pixels rain; beside it {open_mean:.3}, {:.2}%",
            100.0 * under_fraction,
            100.0 * open_fraction
        );
        assert!(open_fraction > 0.02, "rain in the open at {rate} fps: {:.2}%", 100.0 * open_fraction);
        assert!(under_fraction == 0.0, "rain under the awning at {rate} fps: {:.3}%", 100.0 * under_fraction);
        assert!(under_mean < 0.01 * open_mean, "light under the awning at {rate} fps: {under_mean:.4}, {open_mean:.3}");
    }
}

/// One Particle of a captured buffer: position and half-size, then velocity and life.
fn particles(bytes: &[u8]) -> Vec<[f32; 8]> {
    bytes
        .chunks_exact(32)
        .map(|p| std::array::from_fn(|i| f32::from_le_bytes(p[4 * i..4 * i + 4].try_into().unwrap())))
        .collect()
}

/// The splash buffer after each of `frames` frames of `scene`.
fn splashes_of(scene: &Scene, frames: u32) -> Vec<Vec<[f32; 8]>> {
    let options =
        RenderOptions { frames: Some(frames), size: Some([96, 54]), capture: vec!["splashes".to_owned()], ..options() };
    let out = render(scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}"));
    out.captures[0].iter().map(|b| particles(b)).collect()
}

/// Where the splashes stand, at `rate` frames per second, counted over every frame: on the
/// ground in the open, on the awning's top, on the ground under the awning, on a lamp's head
/// (the lamps draw into the occlusion map too), anywhere else.
fn splash_places(rate: f32, frames: u32) -> [usize; 5] {
    let mut scene = with_rain_param(rain_scene(), "splashes", SceneValue::Int(8000));
    scene.rate = rate;
    let (xs, zs, underside) = awning(&scene);
    let o = scene.objects.iter().find(|o| o.name == "awning").unwrap();
    let top = underside + f64::from(o.scale[1]);
    let lamps: Vec<[f64; 3]> =
        scene.objects.iter().filter(|o| o.name.starts_with("lamp_")).map(|o| o.position.map(f64::from)).collect();
    let mut places = [0; 5];
    for (f, splashes) in splashes_of(&scene, frames).iter().enumerate() {
        assert_eq!(splashes.len(), 8000, "the buffer holds the configured splashes");
        for s in splashes {
            let [x, y, z, size, flip, _, _, life] = s.map(f64::from);
            assert!(s.iter().all(|v| v.is_finite()), "frame {f}: a splash is not finite: {s:?}");
            assert!(size > 0.0 && (0.0..1.0).contains(&life) && flip.abs() == 1.0, "frame {f}: {s:?}");
            // Nothing is ever below the ground (at y = 0), by any amount.
            assert!(y >= 0.0, "frame {f}: a splash below the ground at {rate} fps: {s:?}");
            let over = x > xs[0] + 0.05 && x < xs[1] - 0.05 && z > zs[0] + 0.05 && z < zs[1] - 0.05;
            let near = x > xs[0] - 0.05 && x < xs[1] + 0.05 && z > zs[0] - 0.05 && z < zs[1] + 0.05;
            let on_lamp = lamps.iter().any(|l| (x - l[0]).hypot(z - l[2]) < 1.5 && (3.5..4.6).contains(&(y - l[1])));
            let at = |h: f64| (y - h).abs() < 0.02;
            places[match (over, near) {
                (true, _) if at(top) => 1,
                (true, _) if at(0.0) => 2,
                (false, false) if at(0.0) => 0,
                // Within a texel of the awning's edge the map may hold either.
                (false, true) if at(0.0) || at(top) => 0,
                _ if on_lamp => 3,
                _ => 4,
            }] += 1;
        }
    }
    places
}

#[test]
fn splashes_stand_on_what_the_rain_strikes_and_never_below_the_ground() {
    for (rate, frames) in [(15.0, 4), (60.0, 4)] {
        let [open, roof, under, lamp, elsewhere] = splash_places(rate, frames);
        eprintln!(
            "{rate} fps: {open} splashes on the open street, {roof} on the awning, {under} under it, {lamp} on the \
             lamps' heads, {elsewhere} elsewhere"
        );
        assert!(open > 0 && roof > 0, "splashes on the street and on the awning's roof at {rate} fps");
        assert_eq!(under, 0, "splashes on the ground under the awning at {rate} fps");
        assert_eq!(elsewhere, 0, "splashes on nothing the rain strikes at {rate} fps");
    }
}
