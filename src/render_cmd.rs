//! `downpour render` and `downpour devices`: argument handling only; the work is in
//! `downpour_runtime::render`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::build::{self, BuildOptions, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::pack::Pack;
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
    pub size: Option<String>,
    pub out: PathBuf,
    pub device: Option<String>,
    pub validate: bool,
    pub keep_unused: bool,
}

fn user(message: impl Into<String>) -> Failure {
    Failure::User(Diagnostic::plain(message).into())
}

pub fn parse_size(text: &str) -> Result<[u32; 2], Failure> {
    let parsed = text.split_once(['x', 'X']).and_then(|(w, h)| Some([w.trim().parse().ok()?, h.trim().parse().ok()?]));
    match parsed {
        Some([w, h]) if w > 0 && h > 0 => Ok([w, h]),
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
        | RuntimeError::MissingFeature { .. } => user(e.to_string()),
        e => Failure::Internal(e.into()),
    }
}

fn render_failure(e: RenderError, scene: &downpour_dsl::scene::Scene) -> Failure {
    if let RenderError::Device(e) = e {
        return device_failure(e);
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

fn load_or_build_pack(args: &RenderArgs) -> Result<Pack, Failure> {
    let path = match &args.pack {
        Some(path) => path.clone(),
        None => {
            let out = PathBuf::from("target/downpour/library.pack");
            let paths = LibraryPaths::new(
                args.materials.clone(),
                &args.materials.to_string_lossy(),
                args.includes.clone(),
                &args.includes.to_string_lossy(),
            );
            let options = BuildOptions {
                out: out.clone(),
                cache: Some(PathBuf::from("target/downpour/cache")),
                jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
                pack_budget: DEFAULT_PACK_BUDGET,
                progress: &|_, _| {},
            };
            build::build_pack(&paths, &options)?;
            out
        }
    };
    Pack::read(&path).map_err(|e| user(e.to_string()))
}

pub fn render(args: RenderArgs) -> Result<(), Failure> {
    let scene_path = if args.scene.is_dir() { args.scene.join("scene.toml") } else { args.scene.clone() };
    let scene = downpour_dsl::scene_parse::load_scene(&scene_path)?;
    let size = args.size.as_deref().map(parse_size).transpose()?;
    let pack = Arc::new(load_or_build_pack(&args)?);
    let options = RenderOptions {
        frames: args.frames,
        size,
        out_dir: Some(args.out.clone()),
        device: DeviceOptions {
            selector: selector(args.device.as_deref()),
            validate: args.validate,
            ..Default::default()
        },
        pipeline_cache: Some(PathBuf::from("target/downpour/pipelines.bin")),
        texture_dirs: vec![PathBuf::from("materials"), PathBuf::from("assets")],
        keep_frames: false,
        keep_unused: args.keep_unused,
    };
    if let Some(dir) = options.pipeline_cache.as_deref().and_then(Path::parent) {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Internal(e.into()))?;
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
    if args.validate && r.validation_messages > 0 {
        return Err(Failure::Internal(anyhow::anyhow!(
            "the validation layer reported {} messages",
            r.validation_messages
        )));
    }
    Ok(())
}

pub fn devices(validate: bool) -> Result<(), Failure> {
    let devices = downpour_runtime::list_devices(validate).map_err(device_failure)?;
    for d in devices {
        println!("[{}] {} ({}, Vulkan {}, {})", d.index, d.name, d.device_type, d.api_version, d.driver);
    }
    Ok(())
}
