//! Rendering a scene headless: the render loop and its report.
//!
//! [`render`] opens a device, [`render_on`] uses one the caller holds (tests keep theirs to
//! check validation). Setup, before the first frame (`setup.rs`): check that every permutation
//! the scene can bind is in the pack, resolve the scene's effects into a frame (from the effect
//! files the pack carries), load meshes and textures, declare the frame graph of the passes that
//! run (only the targets they touch), create the pipelines and descriptor sets. Each frame (`frame.rs`):
//! write the frame globals for the frame's time (camera path, lightning timeline), record the
//! graph with GPU timestamps around every pass, read the display target back; the loop here
//! writes it as PNG when an output folder is given. The [`RenderReport`] (`report.rs`) has
//! per-pass GPU milliseconds (median over frames), CPU milliseconds per frame and device
//! memory by category against the chapter's 256 MB budget.

mod frame;
mod report;
mod setup;

use std::ops::Range;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::Scene;

pub use report::{EffectReport, PassReport, RenderReport};
pub use setup::{pack_effects, resolve_frame};

use crate::scene_gpu::AssetError;
use crate::vulkan::{Device, DeviceOptions, Rgba8Image, RuntimeError};
use report::median;
use setup::Renderer;

/// The chapter's device-memory budget for the whole demo.
pub const MEMORY_BUDGET_BYTES: u64 = 256 << 20;

/// Why a render failed. [`RenderError::is_user_error`] separates what the scene's author can
/// fix (with [`RenderError::span`] into the scene file where known) from internal failures.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("object `{object}` uses material `{material}`, which the shader pack does not contain")]
    UnknownMaterial { object: String, material: String, span: Range<usize> },
    #[error(
        "the shader pack has no permutation of material `{material}` for pass `{pass}` with {axes}, \
         which object `{object}` binds"
    )]
    MissingPermutation { material: String, pass: String, axes: String, object: String, span: Range<usize> },
    #[error("the shader pack has no `{material}` material for the {pass} pass")]
    MissingPostMaterial { material: String, pass: String },
    #[error("object `{object}`: {reason}")]
    Object { object: String, span: Range<usize>, reason: String },
    #[error("{0}")]
    Scene(String),
    /// Problems in the scene's effects or the effect files, each at its file's line.
    #[error("{0}")]
    Diagnostics(downpour_dsl::Diagnostics),
    #[error(transparent)]
    Asset(#[from] AssetError),
    #[error(transparent)]
    Device(#[from] RuntimeError),
}

impl RenderError {
    pub fn is_user_error(&self) -> bool {
        match self {
            // A scene that needs more memory than its budget is the scene's to fix.
            Self::Device(RuntimeError::OverBudget { .. })
            | Self::Asset(AssetError::Device(RuntimeError::OverBudget { .. })) => true,
            Self::Device(_) | Self::Asset(AssetError::Device(_)) => false,
            Self::Asset(_) => true,
            _ => true,
        }
    }

    /// Where in the scene file the problem is, when it belongs to an object.
    pub fn span(&self) -> Option<Range<usize>> {
        match self {
            Self::UnknownMaterial { span, .. } | Self::MissingPermutation { span, .. } | Self::Object { span, .. } => {
                Some(span.clone())
            }
            _ => None,
        }
    }

    pub fn hint(&self) -> Option<String> {
        match self {
            Self::Device(RuntimeError::OverBudget { .. })
            | Self::Asset(AssetError::Device(RuntimeError::OverBudget { .. })) => Some(
                "raise `memory_budget_mb` in the scene's [scene] (or pass --memory-budget MIB), or make the largest \
                 holders smaller"
                    .to_owned(),
            ),
            Self::MissingPermutation { .. } | Self::MissingPostMaterial { .. } | Self::UnknownMaterial { .. } => Some(
                "rebuild the pack from a library that has it (`downpour build`), or change the object's features"
                    .to_owned(),
            ),
            _ => None,
        }
    }
}

/// How to render.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// Frames to render instead of the scene's count.
    pub frames: Option<u32>,
    /// Output size instead of the scene's resolution.
    pub size: Option<[u32; 2]>,
    /// Where to write `frame_NNNN.png`, `report.json` and `report.md`.
    pub out_dir: Option<PathBuf>,
    /// Write the last frame alone, as `NAME.png` in `out_dir`, and no report files: a shot
    /// (the frames before it run the simulations up to it).
    pub last_frame_as: Option<String>,
    pub device: DeviceOptions,
    /// A persistent pipeline cache file, loaded and saved back. Encoded (block-compressed)
    /// textures are cached in the `textures` folder beside it.
    pub pipeline_cache: Option<PathBuf>,
    /// More folders to look for textures in, after the scene's folder.
    pub texture_dirs: Vec<PathBuf>,
    /// Keep every frame's pixels in [`RenderOutput::frames`].
    pub keep_frames: bool,
    /// Create every pass, render target, simulation and texture the frame graph knows, as if
    /// every effect were on, without changing what is drawn: the unpruned side of the
    /// device-memory comparison (`scripts/report_pruning.py`).
    pub keep_unused: bool,
    /// Storage buffers of the frame (by resource name, as the report's effects list them) to
    /// read back after every frame, into [`RenderOutput::captures`]: what a simulation left
    /// there, for tests and studies to check against the rules it must keep.
    pub capture: Vec<String>,
}

pub struct RenderOutput {
    pub report: RenderReport,
    /// Every frame's pixels when [`RenderOptions::keep_frames`] is set.
    pub frames: Vec<Rgba8Image>,
    /// Each captured buffer's bytes after every frame, in the order [`RenderOptions::capture`]
    /// names them: `captures[i][frame]`.
    pub captures: Vec<Vec<Vec<u8>>>,
}

/// The device's budget for one render: what it already holds plus the scene's budget, put back
/// as it was when the render ends, however it ends.
struct BudgetGuard<'a> {
    device: &'a Device,
    before: u64,
}

impl<'a> BudgetGuard<'a> {
    fn set(device: &'a Device, budget: u64) -> Self {
        let before = device.memory_budget();
        device.set_memory_budget(device.memory_usage().total().saturating_add(budget));
        Self { device, before }
    }
}

impl Drop for BudgetGuard<'_> {
    fn drop(&mut self) {
        self.device.set_memory_budget(self.before);
    }
}

/// Opens the device `options.device` names and renders `scene` with `pack`.
pub fn render(scene: &Scene, pack: Arc<Pack>, options: &RenderOptions) -> Result<RenderOutput, RenderError> {
    let device = Device::new(options.device.clone())?;
    render_on(&device, scene, pack, options)
}

/// Renders `scene` on `device`.
pub fn render_on(
    device: &Device,
    scene: &Scene,
    pack: Arc<Pack>,
    options: &RenderOptions,
) -> Result<RenderOutput, RenderError> {
    // The scene's budget holds for what this render allocates (a shared device may hold more);
    // measuring the unpruned frame (`keep_unused`) is not held to it.
    let budget = if options.keep_unused { u64::MAX } else { scene.memory_budget };
    let _budget = BudgetGuard::set(device, budget);
    let mut renderer = Renderer::new(device, scene, pack, options)?;
    let frames = options.frames.unwrap_or(scene.frames).max(1);
    if let Some(dir) = &options.out_dir {
        std::fs::create_dir_all(dir)
            .map_err(|source| RenderError::Device(RuntimeError::Io { path: dir.clone(), source }))?;
    }
    let mut kept = Vec::new();
    let mut captures = vec![Vec::new(); renderer.captures.len()];
    let mut files = Vec::new();
    let mut cpu_ms = Vec::new();
    let mut gpu: Vec<(String, Vec<f64>)> = Vec::new();
    for frame in 0..frames {
        let started = Instant::now();
        let (pixels, timings) = renderer.frame(frame)?;
        cpu_ms.push(started.elapsed().as_secs_f64() * 1e3);
        for t in timings {
            match gpu.iter_mut().find(|(n, _)| *n == t.name) {
                Some((_, v)) => v.push(t.milliseconds),
                None => gpu.push((t.name, vec![t.milliseconds])),
            }
        }
        let file = match &options.last_frame_as {
            Some(name) => (frame + 1 == frames).then(|| format!("{name}.png")),
            None => Some(format!("frame_{frame:04}.png")),
        };
        if let (Some(dir), Some(file)) = (&options.out_dir, file) {
            let path = dir.join(file);
            crate::vulkan::write_png(&path, &pixels)?;
            files.push(path);
        }
        if options.keep_frames {
            kept.push(pixels);
        }
        for (i, (_, _, readback)) in renderer.captures.iter().enumerate() {
            captures[i].push(readback.mapped()?.to_vec());
        }
    }
    if let (Some(cache), Some(path)) = (renderer.library.cache(), &options.pipeline_cache) {
        cache.save(path)?;
    }
    let info = device.info();
    // Each effect's cost: its passes' GPU time per frame, its live resources, its checks.
    let frames_timed = gpu.iter().map(|(_, v)| v.len()).max().unwrap_or(0);
    let effects = renderer
        .frame
        .effects
        .iter()
        .enumerate()
        .map(|(e, resolved)| {
            let prefix = format!("{}.", resolved.effect.name);
            let ms: Vec<f64> = (0..frames_timed)
                .map(|f| gpu.iter().filter(|(n, _)| n.starts_with(&prefix)).filter_map(|(_, v)| v.get(f)).sum())
                .collect();
            let live: Vec<usize> = (0..renderer.frame.resources.len())
                .filter(|&r| renderer.frame.live(r) && renderer.frame.resources[r].effect == e)
                .collect();
            EffectReport {
                name: resolved.effect.name.clone(),
                gpu_ms_median: median(&ms),
                bytes: live.iter().map(|&r| renderer.frame.resources[r].bytes).sum(),
                resources: live.iter().map(|&r| renderer.frame.resources[r].name.clone()).collect(),
                checks: resolved.checks.clone(),
            }
        })
        .collect();
    let report = RenderReport {
        pass_runs: renderer.pass_runs.iter().map(|(_, name, runs)| (name.clone(), *runs)).collect(),
        scene: scene.name.clone(),
        device: info.name.clone(),
        driver: info.driver.clone(),
        width: renderer.extent.width,
        height: renderer.extent.height,
        frames,
        passes: gpu
            .into_iter()
            .map(|(name, v)| PassReport {
                name,
                median_ms: median(&v),
                min_ms: v.iter().copied().fold(f64::INFINITY, f64::min),
                max_ms: v.iter().copied().fold(0.0, f64::max),
            })
            .collect(),
        cpu_ms,
        memory: device.memory_usage(),
        budget_bytes: budget,
        targets: renderer.graph.created_targets().iter().map(|s| s.to_string()).collect(),
        shared: renderer.graph.shared_targets().into_iter().map(|(a, b)| (a.to_owned(), b.to_owned())).collect(),
        effect_memory: renderer.frame.memory_by_effect(),
        pipelines: renderer.library.pipeline_count(),
        spirv_validated: !renderer.library.tool_missing(),
        validation_messages: device.validation_messages().len(),
        validation: device.validation_messages().iter().take(8).map(|m| m.to_string()).collect(),
        files,
        effects,
        textures: renderer.textures.stats().clone(),
    };
    if let Some(dir) = options.out_dir.as_ref().filter(|_| options.last_frame_as.is_none()) {
        let write = |name: &str, text: String| {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|source| RenderError::Device(RuntimeError::Io { path, source }))
        };
        let json = serde_json::to_string_pretty(&report.to_json()).unwrap_or_default();
        write("report.json", json + "\n")?;
        write("report.md", report.to_markdown())?;
    }
    Ok(RenderOutput { report, frames: kept, captures })
}
