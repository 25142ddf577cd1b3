//! Golden images: the committed test scenes (`scenes/test_plane`, `scenes/test_shadow`,
//! `scenes/test_lightning`, and `scenes/rain` and the ToyShop corner `scenes/toyshop` after a
//! warm-up of [`WARM_UP`] frames, the rain at its steady state, and the pane of `scenes/glass`
//! after [`GLASS_WARM_UP`], the corner's shop window up close, and the streaky reflections of
//! `scenes/toyshop/reflections.toml`) and a street corner built in
//! code (fog, glow, a directional shadow, and the same corner without post-processing)
//! rendered at 256×144 on the validating device and compared with the PNGs committed under
//! `runtime/tests/golden/`; and the lightning flash of `scenes/test_lightning` measured
//! against a frame after it, whose near-black detail must survive.
//!
//! Two measures must both pass. **FLIP** (NVIDIA's perceptual difference of an image from its
//! reference, through the `nv-flip` crate, at the default 67 pixels per degree): its mean over
//! the image and its 99th percentile (so a few pixels changed a lot fail as surely as many
//! changed a little) within [`Tolerance::flip_mean`] and [`Tolerance::flip_p99`]. And a
//! per-pixel count: a pixel fails when any channel differs from the golden by more than
//! [`Tolerance::channel`], a render when more than [`Tolerance::failing_fraction`] of its
//! pixels fail. The rain frames' FLIP is also taken against a changed frame (the rain a frame
//! later, the corner without splashes), which must fail, so the measure is known to see what a
//! golden is for. On failure `<name>-actual.png` and `<name>-diff.png` (differences ×4) are
//! written beside the golden (both gitignored). To accept intended changes, re-bless and review
//! the new PNGs before committing:
//!
//! ```sh
//! DOWNPOUR_BLESS=1 cargo test -p downpour-runtime --test golden
//! ```

mod common;
mod support;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Scene, SceneValue};
use downpour_runtime::frame_data::lightning_at;
use downpour_runtime::render::{render_on, RenderOptions};
use downpour_runtime::vulkan::{write_png, Rgba8Image};

/// The size every golden is rendered at.
const GOLDEN_SIZE: [u32; 2] = [256, 144];

/// How far a render may drift from its golden (driver versions round differently).
#[derive(Clone, Copy, Debug)]
struct Tolerance {
    channel: u8,
    failing_fraction: f64,
    flip_mean: f64,
    flip_p99: f64,
}

const DEFAULT_TOLERANCE: Tolerance = Tolerance { channel: 6, failing_fraction: 0.005, flip_mean: 0.01, flip_p99: 0.1 };

/// Rain streaks are a pixel or two wide: another rasteriser's rounding moves some edges by one.
/// FLIP's bounds are tight enough that the corner without its splashes (a few hundred pixels
/// at this size, FLIP mean 0.027 and 99th percentile 0.2 on lavapipe) fails.
const RAIN_TOLERANCE: Tolerance = Tolerance { channel: 8, failing_fraction: 0.01, flip_mean: 0.004, flip_p99: 0.05 };

/// Frames the rain scenes run before their golden frame (the last): the drops are simulated
/// from the first frame and the splashes play from it, so the golden also checks their steps.
const WARM_UP: u32 = 6;
/// Frames of the glass scene before its golden frame: one second at 24 frames a second, the
/// pane wet with drops that have run and merged.
const GLASS_WARM_UP: u32 = 24;

/// The FLIP error of `test` against `reference`: its mean and its 99th percentile.
fn flip(reference: &Rgba8Image, test: &Rgba8Image) -> (f64, f64) {
    let rgb = |i: &Rgba8Image| {
        let data: Vec<u8> = i.pixels.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        nv_flip::FlipImageRgb8::with_data(i.width, i.height, &data)
    };
    let error = nv_flip::flip(rgb(reference), rgb(test), nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mut pool = nv_flip::FlipPool::from_image(&error);
    (f64::from(pool.mean()), f64::from(pool.get_percentile(0.99, false)))
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn read_png(path: &Path) -> Option<Rgba8Image> {
    let decoder = png::Decoder::new(std::fs::File::open(path).ok()?);
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).ok()?;
    (info.color_type == png::ColorType::Rgba && info.bit_depth == png::BitDepth::Eight).then(|| Rgba8Image {
        width: info.width,
        height: info.height,
        pixels: buf[..info.buffer_size()].to_vec(),
    })
}

/// Compares `actual` with the golden `name`, or re-blesses it under `DOWNPOUR_BLESS=1`.
fn check_golden(name: &str, actual: &Rgba8Image, tolerance: Tolerance) {
    let dir = golden_dir();
    let golden_path = dir.join(format!("{name}.png"));
    let actual_path = dir.join(format!("{name}-actual.png"));
    let diff_path = dir.join(format!("{name}-diff.png"));
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        write_png(&golden_path, actual).expect("write golden");
        let _ = std::fs::remove_file(&actual_path);
        let _ = std::fs::remove_file(&diff_path);
        return;
    }
    let Some(golden) = read_png(&golden_path) else {
        write_png(&actual_path, actual).expect("write actual");
        panic!(
            "no golden {} (the render is in {}); bless with DOWNPOUR_BLESS=1",
            golden_path.display(),
            actual_path.display()
        );
    };
    assert_eq!((golden.width, golden.height), (actual.width, actual.height), "{name}: size differs from the golden");
    let (flip_mean, flip_p99) = flip(&golden, actual);
    eprintln!("{name}: FLIP mean {flip_mean:.5}, 99th percentile {flip_p99:.4}");
    let mut diff = Vec::with_capacity(actual.pixels.len());
    let mut failing = 0usize;
    let mut worst = 0u8;
    for (a, g) in actual.pixels.chunks_exact(4).zip(golden.pixels.chunks_exact(4)) {
        let d: Vec<u8> = a.iter().zip(g).map(|(x, y)| x.abs_diff(*y)).collect();
        let max = d.iter().copied().max().unwrap_or(0);
        worst = worst.max(max);
        if max > tolerance.channel {
            failing += 1;
        }
        diff.extend(d[..3].iter().map(|v| v.saturating_mul(4)));
        diff.push(u8::MAX);
    }
    let pixels = (actual.width * actual.height) as usize;
    let fraction = failing as f64 / pixels as f64;
    if fraction > tolerance.failing_fraction || flip_mean > tolerance.flip_mean || flip_p99 > tolerance.flip_p99 {
        write_png(&actual_path, actual).expect("write actual");
        write_png(&diff_path, &Rgba8Image { width: actual.width, height: actual.height, pixels: diff })
            .expect("write diff");
        panic!(
            "{name}: FLIP mean {flip_mean:.5} (at most {}), 99th percentile {flip_p99:.4} (at most {}); \
             {failing} of {pixels} pixels ({:.2}%) differ by more than {} (worst {worst}); see {} and {}",
            tolerance.flip_mean,
            tolerance.flip_p99,
            100.0 * fraction,
            tolerance.channel,
            actual_path.display(),
            diff_path.display()
        );
    }
    let _ = std::fs::remove_file(&actual_path);
    let _ = std::fs::remove_file(&diff_path);
}

/// Mean Rec. 709 luminance of an sRGB image, in linear units.
fn mean_luminance(image: &Rgba8Image) -> f64 {
    let linear = |v: u8| {
        let c = f64::from(v) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let sum: f64 = image
        .pixels
        .chunks_exact(4)
        .map(|p| 0.2126 * linear(p[0]) + 0.7152 * linear(p[1]) + 0.0722 * linear(p[2]))
        .sum();
    sum / f64::from(image.width * image.height)
}

/// A committed scene under `scenes/`.
fn committed_scene(name: &str) -> Scene {
    committed_scene_file(&format!("{name}/scene.toml"))
}

/// A committed scene file, by its path under `scenes/`.
fn committed_scene_file(path: &str) -> Scene {
    let path = support::repo_root().join("scenes").join(path);
    downpour_dsl::scene_parse::load_scene(&path).unwrap_or_else(|d| panic!("{}", d.render()))
}

/// Renders `frames` frames of `scene` at [`GOLDEN_SIZE`] on a validating device, which must
/// report nothing.
fn render_frames(pack: &Arc<Pack>, scene: &Scene, frames: u32) -> Vec<Rgba8Image> {
    let device = common::validating_device();
    let root = support::repo_root();
    let options = RenderOptions {
        frames: Some(frames),
        size: Some(GOLDEN_SIZE),
        texture_dirs: vec![root.join("materials"), root.join("assets")],
        keep_frames: true,
        ..RenderOptions::default()
    };
    let out = render_on(&device, scene, Arc::clone(pack), &options).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    assert_eq!(out.report.validation_messages, 0);
    common::finish(device);
    out.frames
}

#[test]
fn goldens_match() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));

    let mut scenes: Vec<Scene> =
        ["test_plane", "test_shadow", "test_lightning", "rain", "glass", "toyshop"].map(committed_scene).into();
    scenes.push(committed_scene_file("toyshop/reflections.toml"));
    // The corner's shop window up close: the drops on its glass, the toys behind it in their
    // shadows, the street in its reflection.
    let mut window = committed_scene("toyshop");
    window.name = "toyshop_window".to_owned();
    window.camera.keys =
        vec![downpour_dsl::scene::CameraKey { time: 0.0, position: [0.3, 1.5, 4.2], target: [0.0, 1.3, 7.5] }];
    scenes.push(window);
    // What the committed scenes leave out: fog, glow, a directional shadow light and a point
    // light on wet brick; and the same corner with no post-processing at all.
    scenes.push(support::street_scene(dir.path(), "street"));
    let mut plain = support::street_scene(dir.path(), "street_plain");
    // No shadow map, no glow, no fog, and a tone map that is a straight line.
    let line = SceneValue::Numbers(vec![0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]);
    plain.effects = vec![
        support::effect("street", &[("shadows", SceneValue::Bool(false))]),
        support::effect("tonemap", &[("spline_x", line.clone()), ("spline_y", line)]),
    ];
    plain.fog.enabled = false;
    scenes.push(plain);

    let mut failures = Vec::new();
    for scene in &scenes {
        let rains = scene.effects.iter().any(|e| e.name == "rain");
        let glass = scene.name == "glass";
        let (count, tolerance) = match (rains, glass) {
            (true, _) => (WARM_UP, RAIN_TOLERANCE),
            (_, true) => (GLASS_WARM_UP, RAIN_TOLERANCE),
            _ => (1, DEFAULT_TOLERANCE),
        };
        let frames = render_frames(&pack, scene, count);
        let last = frames.last().expect("at least one frame");
        let result = std::panic::catch_unwind(|| check_golden(&scene.name, last, tolerance));
        if let Err(e) = result {
            failures.push(e.downcast_ref::<String>().cloned().unwrap_or_else(|| scene.name.clone()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_lightning_flash_is_brighter_than_the_frame_after_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let scene = committed_scene("test_lightning");
    // The scene's one lightning key lights frame 0; frame 1 lies after it, in the dark.
    let times = [0.0, 1.0 / scene.rate];
    let [during, after] = times.map(|t| lightning_at(&scene.lightning, t));
    assert!(during[0] > 0.0 && after == [0.0, 0.0], "the scene's flash is {during:?} then {after:?}");
    let frames = render_frames(&pack, &scene, 2);
    let (flash, dark) = (mean_luminance(&frames[0]), mean_luminance(&frames[1]));
    assert!(
        flash > dark * 1.25 && flash - dark > 0.01,
        "mean luminance during the flash {flash:.4}, after it {dark:.4}"
    );
    // Near black survives after the flash: the dark frame (ambient 0.01) keeps its detail.
    // A 10-bit UNORM target over [0, 4] stored the floor's radiance in a handful of steps and
    // displayed most of it as black; half floats keep it (the accuracy report's HDR rows).
    let codes: Vec<u8> = frames[1].pixels.chunks_exact(4).map(|p| p[1]).collect();
    let black = codes.iter().filter(|&&c| c == 0).count() as f64 / codes.len() as f64;
    let mut levels: Vec<u8> = codes.iter().copied().filter(|&c| c < 32).collect();
    levels.sort_unstable();
    levels.dedup();
    // Measured on lavapipe: 0.59 black (the sky is) and 12 levels; with rgb10a2, 0.88 and 2.
    assert!(
        black < 0.7 && levels.len() >= 8,
        "after the flash {black:.3} of the pixels black, {} levels",
        levels.len()
    );
}

/// FLIP sees what a rain golden is for: the rain scene a frame later (every drop moved) and the
/// ToyShop corner without its splashes both fail the rain tolerance against their goldens,
/// while the golden frame itself passes.
#[test]
fn flip_fails_a_changed_rain_frame() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let golden = |name: &str| read_png(&golden_dir().join(format!("{name}.png"))).expect("the golden is committed");

    let rain = render_frames(&pack, &committed_scene("rain"), WARM_UP + 1);
    let (same, _) = flip(&golden("rain"), &rain[WARM_UP as usize - 1]);
    let (later, later_p99) = flip(&golden("rain"), &rain[WARM_UP as usize]);
    eprintln!("rain: FLIP mean {same:.5} at the golden's frame, {later:.5} (99th {later_p99:.4}) a frame later");
    assert!(same <= RAIN_TOLERANCE.flip_mean, "the golden frame itself: {same}");
    assert!(later > RAIN_TOLERANCE.flip_mean || later_p99 > RAIN_TOLERANCE.flip_p99, "a frame later: {later}");

    let mut dry = committed_scene("toyshop");
    let rain = dry.effects.iter_mut().find(|e| e.name == "rain").expect("the corner rains");
    rain.params.retain(|(p, _, _)| p != "splashes");
    rain.params.push(("splashes".to_owned(), SceneValue::Int(0), 0..0));
    let frames = render_frames(&pack, &dry, WARM_UP);
    let (mean, p99) = flip(&golden("toyshop"), frames.last().unwrap());
    eprintln!("toyshop without splashes: FLIP mean {mean:.5}, 99th percentile {p99:.4}");
    assert!(mean > RAIN_TOLERANCE.flip_mean || p99 > RAIN_TOLERANCE.flip_p99, "splashes make no difference FLIP sees");

    // A scene without the effect a golden is for, at the golden's frame: FLIP sees the effect.
    let fails_without = |golden_name: &str, mut scene: Scene, effect: &str, frames: u32, tolerance: Tolerance| {
        scene.effects.retain(|e| e.name != effect);
        let frames = render_frames(&pack, &scene, frames);
        let (mean, p99) = flip(&golden(golden_name), frames.last().unwrap());
        eprintln!("{golden_name} without {effect}: FLIP mean {mean:.5}, 99th percentile {p99:.4}");
        assert!(mean > tolerance.flip_mean || p99 > tolerance.flip_p99, "{effect} make no difference FLIP sees");
    };
    fails_without("reflections", committed_scene_file("toyshop/reflections.toml"), "reflections", 1, DEFAULT_TOLERANCE);
    fails_without("glass", committed_scene("glass"), "droplets", GLASS_WARM_UP, RAIN_TOLERANCE);
}
