//! The reflection test scene (`scenes/toyshop/reflections.toml`) rendered by the runtime with
//! the library's shaders: the streak's cost at the taps and spacings of the study (the scene's
//! `[effects.reflections]` parameters overridden on the loaded scene), and the effect's
//! half-size buffer against a full-size copy of the effect.
//!
//! The study's copy of the effect is written into a folder of its own under
//! `target/downpour/reflections-study/` and added to the scene's `library`; the scene turns the
//! copy on instead of the library's effect (a second effect may not declare the targets of the
//! first):
//!
//! - `reflections_full`: the library's effect file with every `size = "half"` made
//!   `size = "output"` and the upper end of `spacing`'s range doubled. It streaks with `2σ` and
//!   `2·spacing` full-size texels, the same kernel on the screen as the half-size effect's, so
//!   the two differ by the buffer's resolution alone.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::build::{build_scene_pack, load_effects, BuildOptions, LibraryPaths};
use downpour_dsl::effect::Effect;
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{EffectUse, Scene, SceneValue};
use downpour_dsl::scene_parse::load_scene;
use downpour_dsl::Diagnostic;
use downpour_runtime::render::{render_on, RenderOptions, RenderOutput};
use downpour_runtime::vulkan::{Device, Rgba8Image};

use super::streak::Streak;
use crate::report::{io, ReportError};

/// The effect, its file and the test scene, relative to the repository.
pub const EFFECT: &str = "reflections";
pub const EFFECT_FILE: &str = "materials/reflections/reflections.effect.toml";
pub const SCENE_FILE: &str = "scenes/toyshop/reflections.toml";
/// The streak passes' material file.
pub const STREAK_MATERIAL_FILE: &str = "materials/reflections/streak_blur.toml";
/// The full-size copy's name.
pub const FULL_EFFECT: &str = "reflections_full";
/// The streak's two passes, as the render report names them after the effect.
pub const STREAK_PASSES: [&str; 2] = ["streak", "streak_again"];

/// The library's effect file.
pub fn library_effect(root: &Path) -> Result<Effect, ReportError> {
    let path = root.join(EFFECT_FILE);
    let mut effects = load_effects(&[(path, EFFECT_FILE.to_owned())]).map_err(ReportError::Shader)?;
    Ok(effects.remove(0))
}

/// The effect's default streak (`sigma`, `taps`, `spacing` of its `[params]`).
pub fn default_streak(effect: &Effect) -> Streak {
    let value = |name: &str| effect.param(name).and_then(|p| p.default.first().copied()).unwrap_or(0.0);
    Streak { sigma: value("sigma"), taps: value("taps") as u32, spacing: value("spacing") }
}

/// Whether `effect` takes `streak`: its `sigma`, `taps` and `spacing` within their ranges (the
/// frame graph refuses a scene that sets one outside).
pub fn accepts(effect: &Effect, streak: &Streak) -> bool {
    let within =
        |name: &str, v: f64| effect.param(name).and_then(|p| p.range).is_none_or(|(lo, hi)| (lo..=hi).contains(&v));
    within("sigma", streak.sigma) && within("taps", f64::from(streak.taps)) && within("spacing", streak.spacing)
}

/// The test scene.
pub fn scene(root: &Path) -> Result<Scene, ReportError> {
    load_scene(&root.join(SCENE_FILE)).map_err(ReportError::Shader)
}

/// `scene` with `effect`'s parameters `values` set (replacing what the scene sets).
pub fn with_params(mut scene: Scene, effect: &str, values: &[(&str, SceneValue)]) -> Scene {
    if let Some(e) = scene.effects.iter_mut().find(|e| e.name == effect) {
        for (name, value) in values {
            e.params.retain(|(p, _, _)| p != name);
            e.params.push(((*name).to_owned(), value.clone(), 0..0));
        }
    }
    scene
}

/// The parameters of a streak.
pub fn streak_params(streak: &Streak) -> [(&'static str, SceneValue); 3] {
    [
        ("sigma", SceneValue::Float(streak.sigma)),
        ("taps", SceneValue::Int(i64::from(streak.taps))),
        ("spacing", SceneValue::Float(streak.spacing)),
    ]
}

/// `scene` without the effect `name`.
pub fn without(mut scene: Scene, name: &str) -> Scene {
    scene.effects.retain(|e| e.name != name);
    scene
}

/// Where the study writes its packs and the full-size effect.
fn work_dir(root: &Path) -> PathBuf {
    root.join("target/downpour/reflections-study")
}

fn replaced(text: &str, from: &str, to: &str, file: &str) -> Result<String, ReportError> {
    if !text.contains(from) {
        return Err(ReportError::Shader(
            Diagnostic::plain(format!("{file} no longer has `{from}`: the reflection study's copy cannot be made"))
                .into(),
        ));
    }
    Ok(text.replace(from, to))
}

/// The library's effect with full-size targets (every `size = "half"` made `"output"`) and the
/// upper end of `spacing`'s range doubled: its texels are half as tall, so the half-size
/// effect's largest spacing is twice as many of them.
pub fn full_size_effect_text(library_text: &str) -> Result<String, ReportError> {
    let text = replaced(library_text, "size = \"half\"", "size = \"output\"", EFFECT_FILE)?;
    let text = spacing_range_doubled(&text)?;
    Ok(format!("# Written by `downpour report accuracy` (studies/src/reflections/render.rs): {EFFECT_FILE}, its targets at the output size and its spacing's range doubled.\n{text}"))
}

/// `text` with the `range = [lo, hi]` of its `spacing = {` line made `[lo, 2·hi]`.
fn spacing_range_doubled(text: &str) -> Result<String, ReportError> {
    let missing = || {
        ReportError::Shader(
            Diagnostic::plain(format!(
                "{EFFECT_FILE} no longer has a `spacing = {{ .., range = [lo, hi], .. }}` line: the reflection \
                 study's full-size copy cannot be made"
            ))
            .into(),
        )
    };
    let line = text.lines().find(|l| l.starts_with("spacing ") && l.contains('{')).ok_or_else(missing)?;
    let open = line.find("range = [").ok_or_else(missing)? + "range = [".len();
    let close = open + line[open..].find(']').ok_or_else(missing)?;
    let bounds: Vec<f64> = line[open..close]
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| missing())?;
    let [lo, hi] = bounds[..] else { return Err(missing()) };
    let doubled = format!("{}{lo:?}, {:?}{}", &line[..open], 2.0 * hi, &line[close..]);
    Ok(text.replacen(line, &doubled, 1))
}

/// Writes the study's copy of the effect ([`FULL_EFFECT`]) into a folder of its own under
/// `target/downpour/`, and returns it.
pub fn study_library(root: &Path) -> Result<PathBuf, ReportError> {
    let read = |rel: &str| {
        let path = root.join(rel);
        std::fs::read_to_string(&path).map_err(io(&path))
    };
    let files = [(format!("{FULL_EFFECT}.effect.toml"), full_size_effect_text(&read(EFFECT_FILE)?)?)];
    let dir = work_dir(root).join("effects");
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    for (name, text) in files {
        let path = dir.join(name);
        if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            std::fs::write(&path, text).map_err(io(&path))?;
        }
    }
    std::fs::canonicalize(&dir).map_err(io(&dir))
}

/// `scene` with the library's effect replaced by the study's copy `name` from `library` (the
/// folder [`study_library`] wrote), with its parameters.
pub fn variant_scene(scene: &Scene, library: &Path, name: &str) -> Scene {
    let mut scene = scene.clone();
    if !scene.library.iter().any(|d| d == library) {
        scene.library.push(library.to_owned());
    }
    for e in &mut scene.effects {
        if e.name == EFFECT {
            *e = EffectUse { name: name.to_owned(), ..e.clone() };
        }
    }
    scene
}

/// The scene pack of `scene` (the library and the scene's own folders), written as `name.pack`
/// through the report's shader cache.
pub fn scene_pack(root: &Path, scene: &Scene, name: &str) -> Result<Arc<Pack>, ReportError> {
    let dir = work_dir(root);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let options = BuildOptions {
        out: dir.join(format!("{name}.pack")),
        cache: Some(root.join("target/downpour/cache")),
        jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
        pack_budget: downpour_dsl::build::DEFAULT_PACK_BUDGET,
        progress: &|_, _| {},
    };
    build_scene_pack(&LibraryPaths::in_repository(root).with_scene(scene), scene, &options)
        .map_err(ReportError::Shader)?;
    let pack = Pack::read(&options.out)
        .map_err(|e| ReportError::Shader(Diagnostic::plain(format!("{}: {e}", options.out.display())).into()))?;
    Ok(Arc::new(pack))
}

/// Renders `frames` frames of `scene` at `size` on `device`, keeping them.
pub fn render(
    device: &Device,
    root: &Path,
    scene: &Scene,
    pack: &Arc<Pack>,
    frames: u32,
    size: [u32; 2],
) -> Result<RenderOutput, ReportError> {
    let options = RenderOptions {
        frames: Some(frames),
        size: Some(size),
        keep_frames: true,
        texture_dirs: vec![root.join("materials")],
        ..RenderOptions::default()
    };
    Ok(render_on(device, scene, Arc::clone(pack), &options)?)
}

/// The median GPU milliseconds of `effect`'s pass `pass` in `output` (None without timestamps).
pub fn pass_ms(output: &RenderOutput, effect: &str, pass: &str) -> Option<f64> {
    let name = format!("{effect}.{pass}");
    output.report.passes.iter().find(|p| p.name == name).map(|p| p.median_ms)
}

/// The cost of one streak setting: the GPU milliseconds of each of the two passes (the smaller
/// of the sweeps' medians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreakCost {
    pub streak: Streak,
    pub first_ms: f64,
    pub second_ms: f64,
    /// How far apart the sweeps were: the largest of either pass's (slowest − fastest) / fastest
    /// median over the sweeps (0 with one sweep).
    pub spread: f64,
}

impl StreakCost {
    pub fn per_pass(&self) -> f64 {
        0.5 * (self.first_ms + self.second_ms)
    }

    pub fn per_frame(&self) -> f64 {
        self.first_ms + self.second_ms
    }
}

/// One way to draw the streak: a scene, its pack and the effect in it that streaks.
pub struct Variant<'a> {
    pub scene: &'a Scene,
    pub pack: &'a Arc<Pack>,
    pub effect: &'a str,
}

/// Renders every variant once per streak (set on the variant's effect) in each of `sweeps`
/// sweeps over the streaks, the variants of one streak one after the other so that they share
/// the machine's load, and reads the two passes' GPU times, each the smallest of its sweeps'
/// medians (a CPU device on a shared machine is slowed, never sped up, by other work):
/// `costs[variant][streak]`, None where the device has no timestamps.
#[allow(clippy::too_many_arguments)]
pub fn streak_costs(
    device: &Device,
    root: &Path,
    variants: &[Variant],
    streaks: &[Streak],
    sweeps: u32,
    frames: u32,
    size: [u32; 2],
) -> Result<Vec<Vec<Option<StreakCost>>>, ReportError> {
    // times[variant][streak][pass]: every sweep's median.
    let mut times = vec![vec![[Vec::new(), Vec::new()]; streaks.len()]; variants.len()];
    let mut timed = vec![vec![true; streaks.len()]; variants.len()];
    for _ in 0..sweeps.max(1) {
        for (s, streak) in streaks.iter().enumerate() {
            for (v, variant) in variants.iter().enumerate() {
                let scene = with_params(variant.scene.clone(), variant.effect, &streak_params(streak));
                let output = render(device, root, &scene, variant.pack, frames, size)?;
                for (p, pass) in STREAK_PASSES.iter().enumerate() {
                    match pass_ms(&output, variant.effect, pass) {
                        Some(ms) => times[v][s][p].push(ms),
                        None => timed[v][s] = false,
                    }
                }
            }
        }
    }
    let smallest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let spread = |v: &[f64]| v.iter().copied().fold(0.0, f64::max) / smallest(v) - 1.0;
    Ok(times
        .iter()
        .zip(&timed)
        .map(|(per_streak, timed)| {
            per_streak
                .iter()
                .zip(streaks)
                .zip(timed)
                .map(|((t, streak), &timed)| {
                    timed.then(|| StreakCost {
                        streak: *streak,
                        first_ms: smallest(&t[0]),
                        second_ms: smallest(&t[1]),
                        spread: spread(&t[0]).max(spread(&t[1])),
                    })
                })
                .collect()
        })
        .collect())
}

/// sRGB-encoded byte to linear.
pub fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Two frames compared over a set of pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameDifference {
    /// Pixels compared.
    pub pixels: usize,
    /// FLIP's mean over those pixels (the error map of the whole frames, averaged there).
    pub flip_mean: f64,
    /// Mean |a − b| over the pixels and the three channels, linear (the display's sRGB bytes
    /// decoded).
    pub mean_abs: f64,
    /// The largest |a − b| of a channel there, linear.
    pub max_abs: f64,
}

/// FLIP's error map of `test` against `reference` (LDR FLIP of the display's bytes).
pub fn flip_map(reference: &Rgba8Image, test: &Rgba8Image) -> Vec<f32> {
    let rgb = |i: &Rgba8Image| {
        let data: Vec<u8> = i.pixels.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
        nv_flip::FlipImageRgb8::with_data(i.width, i.height, &data)
    };
    nv_flip::flip(rgb(reference), rgb(test), nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec()
}

/// `test` against `reference` over the pixels where `mask` is set.
pub fn compare(reference: &Rgba8Image, test: &Rgba8Image, mask: &[bool]) -> FrameDifference {
    let flip = flip_map(reference, test);
    let mut d = FrameDifference::default();
    let mut flip_sum = 0.0;
    let mut abs_sum = 0.0;
    for (i, &m) in mask.iter().enumerate() {
        if !m {
            continue;
        }
        d.pixels += 1;
        flip_sum += f64::from(flip[i]);
        for c in 0..3 {
            let e = (srgb_to_linear(reference.pixels[4 * i + c]) - srgb_to_linear(test.pixels[4 * i + c])).abs();
            abs_sum += e;
            d.max_abs = d.max_abs.max(e);
        }
    }
    let n = d.pixels.max(1) as f64;
    d.flip_mean = flip_sum / n;
    d.mean_abs = abs_sum / (3.0 * n);
    d
}

/// The pixels where any of `frames` differs from `plain` (by more than one step of a byte in
/// some channel): where the reflections show.
pub fn reflected_pixels(plain: &Rgba8Image, frames: &[&Rgba8Image]) -> Vec<bool> {
    (0..plain.pixels.len() / 4)
        .map(|i| frames.iter().any(|f| (0..3).any(|c| f.pixels[4 * i + c].abs_diff(plain.pixels[4 * i + c]) > 1)))
        .collect()
}
