//! The composite rain of issue 9 (`materials/rain/rain_composite.effect.toml`, chapter section
//! 3.6.1), an effect of data files only: the test scene `scenes/rain` with its raindrop
//! particles left out (so the composite is all that moves) and the composite rain turned on is
//! rendered small on the validating device, and what the pass does to the pixels is measured
//! against the same scene without it.
//!
//! Without refraction the rain adds light and darkens no pixel; with it, no pixel is darker
//! than the darkest of the scene within the refraction's reach. In a lightning flash the drops
//! are more transparent by exactly `1 - bias·L` (L counting up to 1). Two runs give the same
//! bytes and the rain moves between frames. `outdoors = false` renders exactly the frame
//! without the effect (the pass is not created), and so does `opacity = 0` (the pass runs and
//! returns the scene's texels). The streaks fall along the rain's direction projected through
//! the camera: the autocorrelation of the rain's light peaks along it. Time is wrapped: the
//! frame one period later is the same frame, byte for byte. The frame graph runs the pass after
//! the raindrops and before the glow, as the book's example scene lists the effects.

mod common;

use std::sync::{Arc, OnceLock};

use common::{luminance, repo};
use downpour_dsl::build::{self, build_scene_pack, BuildOptions, LibraryPaths};
use downpour_dsl::frame::Culled;
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Scene, SceneValue};
use downpour_dsl::scene_parse::parse_scene;
use downpour_dsl::SourceFile;
use downpour_runtime::render::{render, RenderOptions};
use downpour_runtime::vulkan::{DeviceOptions, Rgba8Image};

/// Small enough for CI's lavapipe, large enough for streaks many pixels long.
const SIZE: [u32; 2] = [160, 90];
/// A pixel is rain where the composite adds more than this to its luminance (of 255).
const RAIN_THRESHOLD: f64 = 2.0;

/// `scenes/rain` with `effects` in place of its effect tables.
fn scene_with_effects(effects: &str) -> Scene {
    let path = repo().join("scenes/rain/scene.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let objects = text.split("\n[effects.").next().unwrap();
    let file = Arc::new(SourceFile::new("scenes/rain/scene.toml", path.clone(), format!("{objects}\n{effects}")));
    let mut scene = parse_scene(file, path.parent().unwrap().to_path_buf()).unwrap_or_else(|d| panic!("{d}"));
    // The composite rain alone: the light cones' drifting fog has periods of its own.
    scene.objects.retain(|o| !o.name.starts_with("light_cone"));
    scene
}

/// The rain scene without its raindrop particles and light cones, with the composite rain and `extra` (more
/// tables, such as the lightning's keys or an effect's keyframes).
fn composite_scene_with(extra: &str) -> Scene {
    scene_with_effects(&format!(
        "[effects.street]\nshadows = false\n\n[effects.rain_composite]\n\n[effects.tonemap]\n\n{extra}"
    ))
}

fn composite_scene() -> Scene {
    composite_scene_with("")
}

/// The scene with parameter `name` of effect `effect` set to `value`.
fn with_param(mut scene: Scene, effect: &str, name: &str, value: SceneValue) -> Scene {
    let e = scene.effects.iter_mut().find(|e| e.name == effect).unwrap_or_else(|| panic!("no effect `{effect}`"));
    e.params.retain(|(p, _, _)| p != name);
    e.params.push((name.to_owned(), value, 0..0));
    scene
}

fn composite(scene: Scene, name: &str, value: SceneValue) -> Scene {
    with_param(scene, "rain_composite", name, value)
}

fn without_composite(mut scene: Scene) -> Scene {
    scene.effects.retain(|e| e.name != "rain_composite");
    scene
}

/// A tone map that is a straight line through the origin, `display = radiance` up to 1: the
/// spline's control points on `y = x / 16` with an exposure of 16, so linear display values
/// (sRGB decoded) are the HDR radiance.
fn linear_tonemap(scene: Scene) -> Scene {
    let scene = with_param(scene, "tonemap", "exposure", SceneValue::Float(16.0));
    let scene = with_param(scene, "tonemap", "spline_x", SceneValue::Numbers(vec![0.0, 4.0, 8.0, 16.0]));
    with_param(scene, "tonemap", "spline_y", SceneValue::Numbers(vec![0.0, 0.25, 0.5, 1.0]))
}

/// One scene pack for every test: the book's example scene (the drops, the composite rain and
/// the glow) reaches every permutation the others bind.
fn pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| {
        let scene = book_scene();
        Arc::new(common::scene_pack(&scene))
    }))
}

/// `count` frames of `scene` on the validating device; the rainfall texture, a material
/// default, is found under `materials/` as `downpour render` finds it.
fn frames_of(scene: &Scene, count: u32) -> Vec<Rgba8Image> {
    let options = RenderOptions {
        frames: Some(count),
        size: Some(SIZE),
        keep_frames: true,
        texture_dirs: vec![repo().join("materials")],
        device: DeviceOptions { validate: true, ..DeviceOptions::default() },
        ..RenderOptions::default()
    };
    let output = render(scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}"));
    assert_eq!(output.report.validation_messages, 0, "validation: {:?}", output.report.validation);
    output.frames
}

/// What the composite adds to each pixel's luminance (negative where it darkens).
fn added(with: &Rgba8Image, without: &Rgba8Image) -> Vec<f64> {
    luminance(with).iter().zip(luminance(without)).map(|(a, b)| a - b).collect()
}

fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear luminance of each pixel (the radiance, under [`linear_tonemap`]).
fn linear_luminance(image: &Rgba8Image) -> Vec<f64> {
    image
        .pixels
        .chunks_exact(4)
        .map(|p| 0.2126 * srgb_to_linear(p[0]) + 0.7152 * srgb_to_linear(p[1]) + 0.0722 * srgb_to_linear(p[2]))
        .collect()
}

#[test]
fn without_refraction_the_rain_adds_light_everywhere_and_darkens_nothing() {
    let scene = composite(composite_scene(), "refraction", SceneValue::Float(0.0));
    let last = 2;
    let with = &frames_of(&scene, last + 1)[last as usize];
    let without = &frames_of(&without_composite(scene), last + 1)[last as usize];
    let added = added(with, without);
    let [w, h] = SIZE.map(|v| v as usize);
    let mut cells = [0usize; 16];
    for (i, d) in added.iter().enumerate() {
        if *d > RAIN_THRESHOLD {
            cells[(i % w) * 4 / w + 4 * ((i / w) * 4 / h)] += 1;
        }
    }
    let fraction = cells.iter().sum::<usize>() as f64 / added.len() as f64;
    let mean = added.iter().sum::<f64>() / added.len() as f64;
    let darker = added.iter().filter(|d| **d < -1.0).count();
    let cell_pixels = (w * h / 16) as f64;
    eprintln!(
        "the composite rain adds {mean:.2} levels on average, more than {RAIN_THRESHOLD} to {:.1}% of the pixels \
         (per cell {:?} %); {darker} pixels darker",
        100.0 * fraction,
        cells.map(|n| (100.0 * n as f64 / cell_pixels).round())
    );
    // A full-screen pass: rain over the street, the lamps and the sky alike.
    assert!(fraction > 0.1, "the rain changes {:.1}% of the pixels", 100.0 * fraction);
    assert!(cells.iter().all(|&n| n as f64 > 0.03 * cell_pixels), "rain in every cell of a 4×4 grid: {cells:?}");
    assert!(mean > 0.5, "the rain adds {mean:.2} levels on average");
    assert_eq!(darker, 0, "{darker} pixels darker with the rain and no refraction");
}

#[test]
fn refraction_darkens_no_pixel_below_the_scene_within_its_reach() {
    // Opaque drops that reflect nothing, bending the scene by up to 3% of the screen height
    // (2.7 pixels): all they do is refract.
    let strength = 0.03;
    let mut scene = composite_scene();
    for (name, value) in [
        ("opacity", SceneValue::Float(1.0)),
        ("refraction", SceneValue::Float(strength)),
        ("sky", SceneValue::Numbers(vec![0.0, 0.0, 0.0])),
        ("light_gain", SceneValue::Float(0.0)),
        ("fresnel_bias", SceneValue::Float(0.0)),
        ("fresnel_scale", SceneValue::Float(0.0)),
        ("milk", SceneValue::Float(0.0)),
    ] {
        scene = composite(scene, name, value);
    }
    let with = frames_of(&scene, 1).remove(0);
    let without = frames_of(&without_composite(scene), 1).remove(0);
    let (lit, plain) = (luminance(&with), luminance(&without));
    let [w, h] = SIZE.map(|v| v as i64);
    let reach = (strength * h as f64).ceil() as i64 + 1;
    let (mut darker, mut below) = (0, Vec::new());
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let mut darkest = f64::MAX;
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let (sx, sy) = ((x + dx).clamp(0, w - 1), (y + dy).clamp(0, h - 1));
                    darkest = darkest.min(plain[(sy * w + sx) as usize]);
                }
            }
            if lit[i] < plain[i] - 1.0 {
                darker += 1;
            }
            if lit[i] < darkest - 1.0 {
                below.push((x, y, lit[i], darkest));
            }
        }
    }
    eprintln!(
        "with refraction {darker} pixels are darker than the scene, {} below its darkest within {reach} px",
        below.len()
    );
    // The drops do bend the scene: edges move, and some pixels show a darker neighbour.
    assert!(darker > 0, "refraction displaces nothing");
    assert!(
        below.is_empty(),
        "pixels darker than the scene within the refraction's reach: {:?}",
        &below[..below.len().min(8)]
    );
}

#[test]
fn a_flash_makes_the_drops_more_transparent_by_one_minus_bias_times_its_brightness() {
    // Lit by the sky alone (no flash light on the drops, no refraction), over the black sky the
    // rain's radiance is its opacity times what it reflects: a flash of brightness L scales it
    // by 1 - bias·L, L counting up to 1. The scene's bias is 1/2.
    let flash = |brightness: f64| {
        let extra = if brightness > 0.0 {
            format!("[[lightning.keys]]\ntime = 0.0\nbrightness = [{brightness}, 0.0]\n")
        } else {
            String::new()
        };
        let mut scene = linear_tonemap(composite_scene_with(&extra));
        for (name, value) in [
            ("lightning_gain", SceneValue::Float(0.0)),
            ("refraction", SceneValue::Float(0.0)),
            ("opacity", SceneValue::Float(1.0)),
            ("light_gain", SceneValue::Float(0.0)),
            ("sky", SceneValue::Numbers(vec![1.0, 1.0, 1.0])),
        ] {
            scene = composite(scene, name, value);
        }
        let with = frames_of(&scene, 1).remove(0);
        let without = frames_of(&without_composite(scene), 1).remove(0);
        (linear_luminance(&with), linear_luminance(&without))
    };
    let (calm, calm_plain) = flash(0.0);
    let cases = [(0.5, 0.75), (1.0, 0.5), (3.0, 0.5)];
    for (brightness, expected) in cases {
        let (lit, lit_plain) = flash(brightness);
        // The sky: black with and without the flash, before the rain.
        let sky: Vec<usize> = (0..calm.len()).filter(|&i| calm_plain[i] == 0.0 && lit_plain[i] == 0.0).collect();
        let sum = |v: &[f64]| sky.iter().map(|&i| v[i]).sum::<f64>();
        let ratio = sum(&lit) / sum(&calm);
        eprintln!(
            "flash {brightness}: the rain over {} sky pixels keeps {ratio:.3} of its radiance (1 - bias·min(L, 1) = {expected})",
            sky.len()
        );
        assert!(sky.len() > 500, "{} sky pixels", sky.len());
        assert!(sum(&calm) > 0.02 * sky.len() as f64, "the rain is visible over the sky: {:.4}", sum(&calm));
        assert!((ratio - expected).abs() < 0.02, "flash {brightness}: ratio {ratio:.3}, expected {expected}");
    }
}

#[test]
fn two_runs_are_identical_and_the_rain_moves() {
    let scene = composite_scene();
    let (a, b) = (frames_of(&scene, 3), frames_of(&scene, 3));
    for (n, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!(x.pixels == y.pixels, "frame {n} differs between two runs");
    }
    let (p, q) = (luminance(&a[1]), luminance(&a[2]));
    let moved = p.iter().zip(&q).filter(|(x, y)| (*x - *y).abs() > RAIN_THRESHOLD).count() as f64 / p.len() as f64;
    eprintln!("consecutive frames differ in {:.1}% of the pixels", 100.0 * moved);
    assert!(moved > 0.05, "the rain moves from frame to frame: {:.2}% of the pixels change", 100.0 * moved);
}

#[test]
fn indoors_the_frame_is_exactly_the_frame_without_the_rain() {
    let scene = composite_scene();
    let without = frames_of(&without_composite(scene.clone()), 2);
    // `outdoors = false`: the pass is not created.
    let indoors = composite(scene.clone(), "outdoors", SceneValue::Bool(false));
    let library = build::load_library(&LibraryPaths::in_repository(&repo())).unwrap_or_else(|d| panic!("{d}"));
    let frame = downpour_dsl::reach::resolve_frame(&indoors, &library).unwrap_or_else(|d| panic!("{d}"));
    let pass = frame.passes.iter().find(|p| p.name == "rain_composite.composite").expect("the composite pass");
    assert!(matches!(&pass.culled, Some(Culled::Disabled(p)) if p == "outdoors"), "{:?}", pass.culled);
    assert!(!frame.resources.iter().any(|r| r.name == "hdr#2"), "indoors the pass makes no second HDR target");
    for (n, (a, b)) in frames_of(&indoors, 2).iter().zip(&without).enumerate() {
        assert!(a.pixels == b.pixels, "frame {n} indoors differs from the frame without the rain");
    }
    // `opacity = 0`, what a scene keyframes to walk indoors: the pass runs and returns the
    // scene's texels, colour and glow, exactly.
    let faded = composite(scene, "opacity", SceneValue::Float(0.0));
    for (n, (a, b)) in frames_of(&faded, 2).iter().zip(&without).enumerate() {
        assert!(a.pixels == b.pixels, "frame {n} with opacity 0 differs from the frame without the rain");
    }
}

/// Normalised autocorrelation of `v` (a `w`×`h` image) at the offset (dx, dy).
fn autocorrelation(v: &[f64], w: usize, h: usize, dx: i64, dy: i64) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let variance: f64 = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
    let (mut sum, mut n) = (0.0, 0.0);
    for y in 0..h as i64 - dy.abs() {
        for x in dx.abs()..w as i64 - dx.abs() {
            let (i, j) = ((y * w as i64 + x) as usize, ((y + dy) * w as i64 + x + dx) as usize);
            sum += (v[i] - mean) * (v[j] - mean);
            n += 1.0;
        }
    }
    sum / n / variance.max(1e-12)
}

/// The direction of the autocorrelation's central lobe, in degrees from the image's vertical
/// (positive leaning right as it goes down): the major axis of its second moments over the
/// offsets within `radius` pixels, each weighted by the (positive) autocorrelation there.
/// Streaks correlate far along themselves and hardly across, so the lobe lies along them.
fn streak_angle(v: &[f64], radius: i64) -> f64 {
    let [w, h] = SIZE.map(|v| v as usize);
    // Without the light's slow changes over the frame (brighter rain round the lamps), which
    // correlate at every offset: the image less its mean over the surrounding 9×9 pixels.
    let local = |i: usize| {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        let (mut sum, mut n) = (0.0, 0.0);
        for sy in (y - 4).max(0)..=(y + 4).min(h as i64 - 1) {
            for sx in (x - 4).max(0)..=(x + 4).min(w as i64 - 1) {
                sum += v[(sy * w as i64 + sx) as usize];
                n += 1.0;
            }
        }
        sum / n
    };
    let detail: Vec<f64> = (0..v.len()).map(|i| v[i] - local(i)).collect();
    let v = &detail;
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for dy in 0..=radius {
        for dx in -radius..=radius {
            if dx * dx + dy * dy > radius * radius || (dy == 0 && dx <= 0) {
                continue;
            }
            let c = autocorrelation(v, w, h, dx, dy).max(0.0);
            let (x, y) = (dx as f64, dy as f64);
            xx += c * x * x;
            xy += c * x * y;
            yy += c * y * y;
        }
    }
    0.5 * (2.0 * xy).atan2(yy - xx).to_degrees()
}

#[test]
fn the_streaks_fall_along_the_rain_direction_projected_through_the_camera() {
    let base = composite(composite_scene(), "refraction", SceneValue::Float(0.0));
    // Two coarse, near layers: long streaks, clear directions.
    let base = composite(base, "layers", SceneValue::Int(2));
    let base = composite(base, "layer_scale", SceneValue::Numbers(vec![1.0, 1.3, 1.0, 1.0]));
    let base = composite(base, "opacity", SceneValue::Float(0.5));
    let without = frames_of(&without_composite(base.clone()), 1).remove(0);
    let measure = |direction: [f64; 3]| {
        let scene = composite(base.clone(), "direction", SceneValue::Numbers(direction.to_vec()));
        let with = frames_of(&scene, 1).remove(0);
        let light: Vec<f64> = added(&with, &without).iter().map(|d| d.max(0.0)).collect();
        streak_angle(&light, 8)
    };
    // The direction a short fall from a point ahead of the eye takes in the image.
    let expected = |direction: [f64; 3]| {
        let key = &base.camera.keys[0];
        let (eye, target) = (key.position.map(f64::from), key.target.map(f64::from));
        let ahead: Vec<f64> = (0..3).map(|i| eye[i] + 0.5 * (target[i] - eye[i])).collect();
        let a = [ahead[0], ahead[1], ahead[2]];
        let b = [a[0] + 0.01 * direction[0], a[1] + 0.01 * direction[1], a[2] + 0.01 * direction[2]];
        let (pa, pb) = (common::project(&base, a, SIZE[0], SIZE[1]), common::project(&base, b, SIZE[0], SIZE[1]));
        (pb.0 - pa.0).atan2(pb.1 - pa.1).to_degrees()
    };
    for direction in [[0.0, -1.0, 0.0], [0.5, -1.0, 0.0], [-0.4, -1.0, 0.2]] {
        let (angle, want) = (measure(direction), expected(direction));
        eprintln!("rain falling along {direction:?}: streaks at {angle:.1}° from the vertical, projected {want:.1}°");
        assert!((angle - want).abs() < 3.0, "direction {direction:?}: streaks at {angle:.1}°, expected {want:.1}°");
    }
}

#[test]
fn time_is_wrapped_one_period_later_the_frame_is_the_same() {
    // 0.4 s at 30 frames per second: 12 frames. Every layer scrolls a whole number of tiles per
    // period (the defaults give 2, 2, 1 and 1), so frame n + 12 is frame n.
    let scene = composite(composite_scene(), "period", SceneValue::Float(0.4));
    assert_eq!(scene.rate, 30.0);
    let run = frames_of(&scene, 14);
    for n in 0..2 {
        assert!(run[n].pixels == run[n + 12].pixels, "frame {} differs from frame {n}, one period earlier", n + 12);
    }
    for n in 1..12 {
        assert!(run[n].pixels != run[0].pixels, "frame {n} repeats frame 0 before the period is over");
    }
}

/// The scene of the book's section on composite rain: `scenes/rain` with the effects as the
/// book lists them (the TOML block of `book/src/rain.md` that enables `rain_composite`).
fn book_scene() -> Scene {
    let book = std::fs::read_to_string(repo().join("book/src/rain.md")).unwrap();
    let block = book
        .split("```toml\n")
        .skip(1)
        .filter_map(|b| b.split("```").next())
        .find(|b| b.contains("[effects.rain_composite]"))
        .expect("book/src/rain.md shows how to enable the composite rain");
    scene_with_effects(block)
}

#[test]
fn the_pass_runs_after_the_drops_and_before_the_glow_as_the_book_lists_it() {
    let scene = book_scene();
    let library = build::load_library(&LibraryPaths::in_repository(&repo())).unwrap_or_else(|d| panic!("{d}"));
    let frame = downpour_dsl::reach::resolve_frame(&scene, &library).unwrap_or_else(|d| panic!("{d}"));
    let position = |name: &str| {
        frame
            .order
            .iter()
            .position(|&p| frame.passes[p].name == name)
            .unwrap_or_else(|| panic!("`{name}` does not run"))
    };
    let (drops, rain, glow) =
        (position("rain.draw"), position("rain_composite.composite"), position("glow.downsample"));
    assert!(drops < rain && rain < glow, "drops at {drops}, composite rain at {rain}, glow at {glow}");
    // After every pass of the raindrops' effect (their splashes too).
    let last = frame.order.iter().rposition(|&p| frame.passes[p].name.starts_with("rain.")).unwrap();
    assert!(last < rain, "`{}` runs after the composite rain", frame.passes[frame.order[last]].name);
    // It reads the HDR target the drops drew into and writes the version the glow reads.
    let pass = &frame.passes[frame.order[rain]];
    let read = pass.reads.iter().find(|r| r.binding == "scene").and_then(|r| r.resource).expect("reads the scene");
    let (written, _) = pass.writes[0];
    assert!(frame.passes[frame.order[drops]].writes.iter().any(|(r, _)| *r == read), "reads what the drops wrote");
    let glow_pass = &frame.passes[frame.order[glow]];
    assert!(glow_pass.reads.iter().any(|r| r.resource == Some(written)), "the glow reads what the rain wrote");
    assert_eq!(frame.resources[written].name, "hdr#2");
    // The book's scene renders, on the validating device.
    let frames = frames_of(&scene, 2);
    assert_eq!(frames.len(), 2);
}

/// `composite_rain_lights` (four layers at once, from the quadratic distance along the view
/// ray) is the raindrops' `rain_lights` at each layer's point: a fullscreen material of a
/// scene's own effect computes both per pixel at four distances and writes their largest
/// relative difference into the frame, under two street lamps and the scene's shadowing light,
/// a spot and then a directional light.
#[test]
fn the_layers_are_lit_as_the_raindrops_are() {
    for (kind, extra) in [
        ("spot", "position = [1.5, 5.0, 3.0]\ndirection = [-0.3, -1.0, -0.2]\ncone = 40\nradius = 14"),
        ("directional", "direction = [0.3, -0.8, 0.5]"),
    ] {
        let dir = repo().join(format!("target/test-composite-rain-lights-{kind}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("effects")).unwrap();
        let text = std::fs::read_to_string(repo().join("scenes/rain/scene.toml")).unwrap();
        let objects = text.split("\n[effects.").next().unwrap().replace("\"../", "\"../../scenes/");
        let objects = objects
            .replacen("[scene]\n", "[scene]\nlibrary = [\"effects\"]\n", 1)
            .replace("root = \"..\"", "root = \"../..\"");
        let scene_text = format!(
            "{objects}\n[[lights]]\nkind = \"{kind}\"\nshadow = true\nbake = false\ncolor = [0.8, 0.9, 1.0]\n\
             intensity = 3.0\n{extra}\n\n[effects.street]\nshadows = false\n\n[effects.tonemap]\n\n[effects.lights_agree]\n"
        );
        std::fs::write(dir.join("scene.toml"), scene_text).unwrap();
        std::fs::write(
            dir.join("effects/lights_agree.effect.toml"),
            r#"[effect]
description = "How far the composite rain's four-layer lights are from the raindrops' lights"
stage = "display"

[[passes]]
name = "compare"
kind = "fullscreen"
material = "lights_agree"
writes = ["display"]
"#,
        )
        .unwrap();
        std::fs::write(
            dir.join("effects/lights_agree.toml"),
            r#"[material]
domain = "fullscreen"
description = "r: largest relative difference over 0.05; g: brightest layer's radiance over 2"

[fragment]
uses = ["composite_rain", "rain"]
code = '''
vec4 fullscreen(FullscreenIn f) {
    vec3 eye = frame.camera_pos.xyz;
    vec3 ray = composite_rain_view_ray(f.uv);
    vec4 t = vec4(1.5, 4.0, 7.5, 16.0);
    mat4x3 layers = composite_rain_lights(eye, ray, t, 0.55);
    float worst = 0.0;
    float brightest = 0.0;
    for (int i = 0; i < 4; ++i) {
        vec3 one = rain_lights(eye + ray * t[i], eye, 0.55);
        vec3 d = abs(layers[i] - one);
        float peak = max(one.r, max(one.g, one.b));
        worst = max(worst, max(d.r, max(d.g, d.b)) / max(peak, 1e-3));
        brightest = max(brightest, peak);
    }
    return vec4(worst / 0.05, brightest / 2.0, 0.0, 1.0);
}
'''
"#,
        )
        .unwrap();
        let scene = downpour_dsl::scene_parse::load_scene(&dir.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
        let tmp = tempfile::tempdir().unwrap();
        let options = BuildOptions {
            out: tmp.path().join("lights.pack"),
            cache: Some(repo().join("target/downpour-test-cache")),
            jobs: 2,
            pack_budget: 1000,
            progress: &|_, _| {},
        };
        let paths = LibraryPaths::in_repository(&repo()).with_scene(&scene);
        build_scene_pack(&paths, &scene, &options).unwrap_or_else(|d| panic!("{d}"));
        let pack = Arc::new(Pack::read(&options.out).unwrap());
        let render_options = RenderOptions {
            frames: Some(1),
            size: Some(SIZE),
            keep_frames: true,
            device: DeviceOptions { validate: true, ..DeviceOptions::default() },
            ..RenderOptions::default()
        };
        let output = render(&scene, pack, &render_options).unwrap_or_else(|e| panic!("render: {e}"));
        assert_eq!(output.report.validation_messages, 0, "validation: {:?}", output.report.validation);
        let frame = &output.frames[0];
        let worst = frame.pixels.chunks_exact(4).map(|p| srgb_to_linear(p[0]) * 0.05).fold(0.0, f64::max);
        let brightest = frame.pixels.chunks_exact(4).map(|p| srgb_to_linear(p[1]) * 2.0).fold(0.0, f64::max);
        let _ = std::fs::remove_dir_all(&dir);
        eprintln!(
            "with a {kind} shadowing light: largest relative difference {worst:.2e}, brightest layer {brightest:.3}"
        );
        assert!(brightest > 0.1, "the lights reach the layers: {brightest:.3}");
        assert!(worst < 1e-3, "the four-layer lights differ from rain_lights by {worst:.2e} (relative)");
    }
}
