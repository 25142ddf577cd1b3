//! `downpour render` and `downpour devices`: argument handling and the scene's checks; the
//! drawing is in `downpour_runtime::render`.
//!
//! A render validates its scene exactly as `downpour build --scene` does, before it reads or
//! builds a pack, opens a device or creates the output folder: the scene is checked against
//! the material library with [`check_against_library`] (materials, axes, parameter types and
//! ranges, the meshes, lightmaps and textures it names), then [`reach::check_pack`] checks that
//! the pack holds every permutation the scene can bind (and reports the reachability errors
//! `build --scene` reports). The library is the one `build --scene` reads: `--materials` and
//! `--includes` (`materials/` and `includes/` by default) and the scene's own `library`
//! folders. When a pack is given and there is no `--materials` folder (a pack rendered outside
//! the repository), the scene is checked against the pack alone, by the runtime, and a note
//! says what that leaves unchecked.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::build::{self, BuildOptions, Library, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::pack::Pack;
use downpour_dsl::reach;
use downpour_dsl::scene::{Scene, Shot};
use downpour_dsl::scene_parse::check_against_library;
use downpour_dsl::{Diagnostic, Diagnostics};
use downpour_runtime::render::{RenderError, RenderOptions};
use downpour_runtime::vulkan::RuntimeError;
use downpour_runtime::{DeviceOptions, DeviceSelector};

use crate::Failure;

/// What `downpour render` was asked.
pub struct RenderArgs {
    pub scene: PathBuf,
    pub pack: Option<PathBuf>,
    pub materials: PathBuf,
    pub includes: PathBuf,
    pub frames: Option<u32>,
    /// `--shot` names; `all` is every shot of the scene.
    pub shots: Vec<String>,
    pub size: Option<String>,
    pub out: PathBuf,
    pub device: Option<String>,
    pub validate: bool,
    pub keep_unused: bool,
    /// `--memory-budget`, MiB: the scene's `memory_budget_mb` for this render.
    pub memory_budget: Option<u32>,
}

fn user(message: impl Into<String>) -> Failure {
    Failure::User(Diagnostic::plain(message).into())
}

pub fn parse_size(text: &str) -> Result<[u32; 2], Failure> {
    let parsed = text.split_once(['x', 'X']).and_then(|(w, h)| Some([w.trim().parse().ok()?, h.trim().parse().ok()?]));
    let max = downpour_dsl::limits::MAX_IMAGE_SIDE;
    match parsed {
        Some([w, h]) if w > 0 && h > 0 && w <= max && h <= max => Ok([w, h]),
        Some([w, h]) if w > 0 && h > 0 => {
            Err(user(format!("--size `{text}` is larger than {max} texels on a side, the largest render target")))
        }
        _ => Err(user(format!("--size `{text}` is not WIDTHxHEIGHT with both above 0, e.g. 256x144"))),
    }
}

pub fn selector(device: Option<&str>) -> DeviceSelector {
    match device {
        None => DeviceSelector::Default,
        Some(d) => d.parse().map_or_else(|_| DeviceSelector::Name(d.to_owned()), DeviceSelector::Index),
    }
}

/// Errors of the Vulkan stack a user can fix (install a driver, pick another device).
fn device_failure(e: RuntimeError) -> Failure {
    match e {
        RuntimeError::LoaderMissing { .. }
        | RuntimeError::LoaderTooOld { .. }
        | RuntimeError::NoDevice
        | RuntimeError::ValidationLayerMissing { .. }
        | RuntimeError::DeviceNotFound { .. }
        | RuntimeError::MissingFeature { .. }
        | RuntimeError::InvalidSpirv { .. } => user(e.to_string()),
        e => Failure::Internal(e.into()),
    }
}

pub fn render_failure(e: RenderError, scene: &downpour_dsl::scene::Scene) -> Failure {
    if let RenderError::Device(e) = e {
        return device_failure(e);
    }
    if let RenderError::Diagnostics(d) = e {
        return Failure::User(d);
    }
    if !e.is_user_error() {
        return Failure::Internal(e.into());
    }
    let mut d = match e.span() {
        Some(span) if !span.is_empty() => Diagnostic::at(&scene.file, span, e.to_string()),
        _ => Diagnostic::in_file(&scene.file.name, &scene.file.path, e.to_string()),
    };
    if let Some(hint) = e.hint() {
        d = d.with_hint(hint);
    }
    Failure::User(Diagnostics::from(d))
}

/// The library `build --scene` reads for this scene (`--materials`, `--includes` and the
/// scene's own `library` folders), named in messages as given.
fn library_paths(args: &RenderArgs, scene: &Scene) -> LibraryPaths {
    LibraryPaths::new(
        args.materials.clone(),
        &crate::display(&args.materials),
        args.includes.clone(),
        &crate::display(&args.includes),
    )
    .with_scene(scene)
}

/// The library the scene is checked against: none only when a pack is given and there is no
/// library folder, since then the pack is all there is.
fn scene_library(args: &RenderArgs, paths: &LibraryPaths) -> Result<Option<Library>, Failure> {
    if args.pack.is_some() && !args.materials.is_dir() {
        eprintln!(
            "note: no material library at `{}` (--materials): the scene is checked against the pack \
             alone, which leaves parameter overrides unchecked (their types and ranges are not in \
             the pack)",
            paths.materials_prefix
        );
        return Ok(None);
    }
    Ok(Some(build::load_library(paths)?))
}

/// The pack given, or the whole library built into `target/downpour/library.pack`; with the
/// name messages show it under.
fn load_or_build_pack(
    args: &RenderArgs,
    paths: &LibraryPaths,
    library: Option<&Library>,
) -> Result<(Pack, String), Failure> {
    let path = match &args.pack {
        Some(path) => path.clone(),
        None => {
            let out = PathBuf::from("target/downpour/library.pack");
            let options = BuildOptions {
                out: out.clone(),
                cache: Some(PathBuf::from("target/downpour/cache")),
                jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
                pack_budget: DEFAULT_PACK_BUDGET,
                progress: &|_, _| {},
            };
            let library = library.cloned().map_or_else(|| build::load_library(paths), Ok)?;
            build::build_library(library, &options)?;
            out
        }
    };
    let pack = Pack::read(&path).map_err(|e| user(e.to_string()))?;
    Ok((pack, crate::display(&path)))
}

/// Adds pictures to the render's `report.md`: the GPU time of each pass as a bar chart
/// (`passes.png`, when the device timed the passes) and the frames it wrote.
fn report_pictures(out: &Path, report: &downpour_runtime::render::RenderReport) -> std::io::Result<()> {
    let mut md = String::new();
    if !report.passes.is_empty() {
        let bars: Vec<(String, f64)> = report.passes.iter().map(|p| (p.name.clone(), p.median_ms)).collect();
        let title =
            format!("GPU time per pass: {} at {}x{}, {}", report.scene, report.width, report.height, report.device);
        let labels = downpour_studies::water::plot::PlotLabels {
            title: &title,
            x: "milliseconds (median over the frames)",
            y: "",
        };
        downpour_studies::water::plot::write_bars(&out.join("passes.png"), &bars, &labels)?;
        md.push_str("\n## GPU time per pass\n\n![GPU time per pass, median over the frames](passes.png)\n");
    }
    let frames: Vec<String> = report
        .files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".png"))
        .collect();
    if !frames.is_empty() {
        md.push_str("\n## Frames\n\n");
        for name in &frames {
            md.push_str(&format!("![{name}]({name})\n"));
        }
    }
    let path = out.join("report.md");
    let text = std::fs::read_to_string(&path)?;
    std::fs::write(&path, text + &md)
}

pub fn render(args: RenderArgs) -> Result<(), Failure> {
    // The frames and the report go into a folder: a file there is the user's mistake, found
    // before anything is built or rendered.
    if let Some(file) = args.out.ancestors().find(|p| p.exists() && !p.is_dir()) {
        let what = if file == args.out { "is a file" } else { "lies under a file" };
        return Err(Failure::User(
            Diagnostic::plain(format!("--out `{}` {what}: a render writes a folder", args.out.display()))
                .with_hint("name a folder for the frames and the report (created if missing)")
                .into(),
        ));
    }
    let scene_path = if args.scene.is_dir() { args.scene.join("scene.toml") } else { args.scene.clone() };
    let mut scene = downpour_dsl::scene_parse::load_scene(&scene_path)?;
    if let Some(mib) = args.memory_budget {
        scene.memory_budget = u64::from(mib) << 20;
    }
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let shots = chosen_shots(&scene, &args.shots)?;
    let paths = library_paths(&args, &scene);
    let library = scene_library(&args, &paths)?;
    // `build --scene`'s checks, in its order: the scene against the library before any pack is
    // read or built, then the permutations the scene reaches against the pack.
    if let Some(library) = &library {
        check_against_library(&scene, library)?;
    }
    let (pack, pack_name) = load_or_build_pack(&args, &paths, library.as_ref())?;
    if let Some(library) = &library {
        reach::check_pack(&scene, library, &pack, &pack_name)?;
    }
    let pack = Arc::new(pack);
    let options = RenderOptions {
        frames: args.frames,
        size,
        out_dir: Some(args.out.clone()),
        last_frame_as: None,
        device: DeviceOptions {
            selector: selector(args.device.as_deref()),
            validate: args.validate,
            ..Default::default()
        },
        pipeline_cache: Some(PathBuf::from("target/downpour/pipelines.bin")),
        // Texture defaults a material names (`rain/splash_flipbook.png`) are found in the
        // library's folders: `--materials`, then the scene's own library folders.
        texture_dirs: std::iter::once(paths.materials.clone())
            .chain(paths.extra.iter().map(|(dir, _)| dir.clone()))
            .chain([PathBuf::from("assets")])
            .collect(),
        keep_frames: false,
        keep_unused: args.keep_unused,
        capture: Vec::new(),
    };
    if let Some(dir) = options.pipeline_cache.as_deref().and_then(Path::parent) {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Internal(e.into()))?;
    }
    if !shots.is_empty() {
        return render_shots(&scene, &shots, pack, &options, args.shots.iter().any(|s| s == "all"));
    }
    let output = downpour_runtime::render::render(&scene, pack, &options).map_err(|e| render_failure(e, &scene))?;
    let r = &output.report;
    eprintln!(
        "rendered {} frames of {} at {}x{} on {}: GPU {:.2} ms, CPU {:.2} ms per frame (median); \
         {:.1} MiB of {:.0} MiB device memory; {} → {}",
        r.frames,
        r.scene,
        r.width,
        r.height,
        r.device,
        r.gpu_ms_total(),
        r.cpu_ms_median(),
        r.memory.total() as f64 / (1 << 20) as f64,
        r.budget_bytes as f64 / (1 << 20) as f64,
        if args.validate { format!("{} validation messages", r.validation_messages) } else { "validation off".into() },
        args.out.display()
    );
    for warning in r.warnings() {
        eprintln!("warning: {warning}");
    }
    report_pictures(&args.out, r).map_err(|e| Failure::Internal(e.into()))?;
    if args.validate && r.validation_messages > 0 {
        return Err(Failure::Internal(anyhow::anyhow!(
            "the validation layer reported {} messages:\n{}",
            r.validation_messages,
            r.validation.join("\n")
        )));
    }
    Ok(())
}

/// The shots `--shot` names, in the scene's order; `all` is every one. An unknown name is a
/// user error naming the scene's shots, before anything is read or written.
fn chosen_shots(scene: &Scene, names: &[String]) -> Result<Vec<Shot>, Failure> {
    if names.is_empty() {
        return Ok(Vec::new());
    }
    let known: Vec<&str> = scene.shots.iter().map(|s| s.name.as_str()).collect();
    if scene.shots.is_empty() {
        return Err(user(format!("scene `{}` has no [[shots]]", scene.name)));
    }
    for name in names.iter().filter(|n| *n != "all") {
        if scene.shot(name).is_none() {
            let mut d = Diagnostic::plain(format!("scene `{}` has no shot `{name}`", scene.name));
            d.hint = Some(match downpour_dsl::parse::closest(name, &known) {
                Some(c) => format!("did you mean `{c}`? (or `all`)"),
                None => format!("its shots are {}, or `all`", known.join(", ")),
            });
            return Err(Failure::User(d.into()));
        }
    }
    let all = names.iter().any(|n| n == "all");
    Ok(scene.shots.iter().filter(|s| all || names.contains(&s.name)).cloned().collect())
}

/// Renders each shot into `NAME.png` in the output folder and, for `all`, their index
/// `shots.md`: each shot's image beside its caption, the frame and its cost, and the image of
/// the same shot before a change where `before/NAME.png` is there.
fn render_shots(
    scene: &Scene,
    shots: &[Shot],
    pack: Arc<Pack>,
    options: &RenderOptions,
    index: bool,
) -> Result<(), Failure> {
    let mut rows = Vec::new();
    for shot in shots {
        let shot_scene = scene.for_shot(shot);
        let options = RenderOptions { last_frame_as: Some(shot.name.clone()), ..options.clone() };
        let output = downpour_runtime::render::render(&shot_scene, pack.clone(), &options)
            .map_err(|e| render_failure(e, &shot_scene))?;
        let r = &output.report;
        eprintln!(
            "shot {} (frame {} of {}) at {}x{} on {}: GPU {:.2} ms, CPU {:.2} ms per frame (median) → {}",
            shot.name,
            scene.shot_frame(shot),
            scene.name,
            r.width,
            r.height,
            r.device,
            r.gpu_ms_total(),
            r.cpu_ms_median(),
            args_out(&options).join(format!("{}.png", shot.name)).display()
        );
        if options.device.validate && r.validation_messages > 0 {
            return Err(Failure::Internal(anyhow::anyhow!(
                "the validation layer reported {} messages:\n{}",
                r.validation_messages,
                r.validation.join("\n")
            )));
        }
        rows.push((shot, r.width, r.height, r.device.clone()));
    }
    if index {
        let out = args_out(options);
        let mut md = format!(
            "# Gallery: {}\n\nOne frame of each of the scene's shots, named after the chapter's figures they \
             should match; written by `downpour render {} --shot all --out {}`. Where an image of \
             the shot before a change is kept (`before/NAME.png`), it is shown first.\n",
            scene.name,
            crate::display(&scene.root),
            crate::display(&out)
        );
        // No timings: the index is the same file on every run of the same device.
        for (shot, w, h, device) in rows {
            md.push_str(&format!("\n## {}\n\n{}\n\n", shot.name, shot.caption));
            if out.join("before").join(format!("{}.png", shot.name)).is_file() {
                md.push_str(&format!("![{0}, before](before/{0}.png)\n", shot.name));
            }
            md.push_str(&format!(
                "![{0}]({0}.png)\n\n*Frame {1} (t = {2} s), {w}×{h}, {device}.*\n",
                shot.name,
                scene.shot_frame(shot),
                shot.time
            ));
        }
        let path = out.join("shots.md");
        std::fs::write(&path, md).map_err(|e| Failure::Internal(anyhow::anyhow!("writing {}: {e}", path.display())))?;
    }
    Ok(())
}

fn args_out(options: &RenderOptions) -> PathBuf {
    options.out_dir.clone().unwrap_or_default()
}

pub fn devices(validate: bool) -> Result<(), Failure> {
    let devices = downpour_runtime::list_devices(validate).map_err(device_failure)?;
    for d in devices {
        println!("[{}] {} ({}, Vulkan {}, {})", d.index, d.name, d.device_type, d.api_version, d.driver);
    }
    Ok(())
}
