//! Golden images: the committed test scenes (`scenes/test_plane`, `scenes/test_shadow`,
//! `scenes/test_lightning`, and `scenes/rain` after a warm-up of [`RAIN_WARM_UP`] frames) and a
//! street corner built in code (fog, glow, a directional shadow, and the same corner without
//! post-processing) rendered at 256×144 on the validating device and compared with the PNGs
//! committed under `runtime/tests/golden/`; and the lightning flash of `scenes/test_lightning`
//! measured against a frame after it.
//!
//! A pixel fails when any channel differs from the golden by more than [`Tolerance::channel`];
//! a render fails when more than [`Tolerance::failing_fraction`] of its pixels fail. On
//! failure `<name>-actual.png` and `<name>-diff.png` (differences ×4) are written beside the
//! golden (both gitignored). To accept intended changes, re-bless and review the new PNGs
//! before committing:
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
}

const DEFAULT_TOLERANCE: Tolerance = Tolerance { channel: 6, failing_fraction: 0.005 };

/// Rain streaks are a pixel or two wide: another rasteriser's rounding moves some edges by one.
const RAIN_TOLERANCE: Tolerance = Tolerance { channel: 8, failing_fraction: 0.01 };

/// Frames the rain scene runs before its golden frame (the last): the drops are simulated
/// from the first frame, so the golden also checks the simulation's steps.
const RAIN_WARM_UP: u32 = 6;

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
    if fraction > tolerance.failing_fraction {
        write_png(&actual_path, actual).expect("write actual");
        write_png(&diff_path, &Rgba8Image { width: actual.width, height: actual.height, pixels: diff })
            .expect("write diff");
        panic!(
            "{name}: {failing} of {pixels} pixels ({:.2}%) differ by more than {} (worst {worst}); \
             see {} and {}",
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
    let path = support::repo_root().join("scenes").join(name).join("scene.toml");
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

    let mut scenes: Vec<Scene> = ["test_plane", "test_shadow", "test_lightning", "rain"].map(committed_scene).into();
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
        let (count, tolerance) =
            if scene.name == "rain" { (RAIN_WARM_UP, RAIN_TOLERANCE) } else { (1, DEFAULT_TOLERANCE) };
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
}
