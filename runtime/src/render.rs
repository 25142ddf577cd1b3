//! Rendering a scene headless: the render loop and its report.
//!
//! [`render`] opens a device, [`render_on`] uses one the caller holds (tests keep theirs to
//! check validation). Setup, before the first frame: check that every permutation the scene
//! can bind is in the pack ([`lighting::resolve_objects`], and the post materials), load
//! meshes and textures, declare the frame graph from the scene's effects (only the passes and
//! targets it needs), create the pipelines and descriptor sets. Each frame: write the frame
//! globals for the frame's time (camera path, lightning timeline), record the graph with GPU
//! timestamps around every pass, read the display target back, and write it as PNG when an
//! output folder is given. The [`RenderReport`] has per-pass GPU milliseconds (median over
//! frames), CPU milliseconds per frame and device memory by category against the chapter's
//! 256 MB budget.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use downpour_dsl::layout::{BindingDesc, BindingKind};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{ParamOverride, Scene};

use crate::frame_data::{self, FrameInputs, View, ROTATION_TEXTURE_SIZE, SHADOW_MAP_SIZE};
use crate::graph::{FrameGraph, GraphBuilder, PassId};
use crate::math::{Mat4, Vec3};
use crate::passes::lighting::{self, ScenePass};
use crate::passes::post;
use crate::passes::{allocate_sets, record_draws, Bound, Draw};
use crate::scene_gpu::{self, AssetError, GpuMesh, MeshData, TextureCache, TextureEncoding};
use crate::shaders::{PipelineDesc, PipelineLibrary, SHADOW_FORMAT};
use crate::vulkan::{
    vk, Access, Buffer, BufferDesc, DescriptorPool, Device, DeviceOptions, GpuTimer, Image, MemoryUsage, PipelineCache,
    Rgba8Image, RuntimeError, Sampler, SamplerDesc,
};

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
    #[error(transparent)]
    Asset(#[from] AssetError),
    #[error(transparent)]
    Device(#[from] RuntimeError),
}

impl RenderError {
    pub fn is_user_error(&self) -> bool {
        match self {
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
    pub device: DeviceOptions,
    /// A persistent pipeline cache file, loaded and saved back.
    pub pipeline_cache: Option<PathBuf>,
    /// More folders to look for textures in, after the scene's folder.
    pub texture_dirs: Vec<PathBuf>,
    /// Keep every frame's pixels in [`RenderOutput::frames`].
    pub keep_frames: bool,
}

/// GPU time of one pass over the frames rendered.
#[derive(Clone, Debug, PartialEq)]
pub struct PassReport {
    pub name: String,
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
}

#[derive(Clone, Debug)]
pub struct RenderReport {
    pub scene: String,
    pub device: String,
    pub driver: String,
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    /// In execution order; empty when the device has no timestamps.
    pub passes: Vec<PassReport>,
    /// Wall-clock milliseconds of each frame: uniforms, recording, submission and the wait.
    pub cpu_ms: Vec<f64>,
    pub memory: MemoryUsage,
    pub budget_bytes: u64,
    /// Render targets the frame graph created.
    pub targets: Vec<String>,
    pub pipelines: usize,
    pub validation_messages: usize,
    pub files: Vec<PathBuf>,
}

fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

impl RenderReport {
    pub fn cpu_ms_median(&self) -> f64 {
        median(&self.cpu_ms)
    }

    pub fn gpu_ms_total(&self) -> f64 {
        self.passes.iter().map(|p| p.median_ms).sum()
    }

    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "scene": self.scene,
            "device": self.device,
            "driver": self.driver,
            "width": self.width,
            "height": self.height,
            "frames": self.frames,
            "passes": self.passes.iter().map(|p| serde_json::json!({
                "name": p.name, "median_ms": p.median_ms, "min_ms": p.min_ms, "max_ms": p.max_ms,
            })).collect::<Vec<_>>(),
            "gpu_ms_total": self.gpu_ms_total(),
            "cpu_ms_median": self.cpu_ms_median(),
            "cpu_ms_per_frame": self.cpu_ms,
            "memory": {
                "render_targets": self.memory.render_targets,
                "textures": self.memory.textures,
                "buffers": self.memory.buffers,
                "total": self.memory.total(),
                "budget": self.budget_bytes,
                "within_budget": self.memory.total() <= self.budget_bytes,
            },
            "targets": self.targets,
            "pipelines": self.pipelines,
            "validation_messages": self.validation_messages,
        })
    }

    pub fn to_markdown(&self) -> String {
        let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
        let mut s = format!(
            "# Render report: {}\n\n{} ({}) · {}×{} · {} frames · {} pipelines\n\n",
            self.scene, self.device, self.driver, self.width, self.height, self.frames, self.pipelines
        );
        s.push_str("| pass | GPU ms (median) | min | max |\n|---|---:|---:|---:|\n");
        for p in &self.passes {
            s.push_str(&format!("| {} | {:.3} | {:.3} | {:.3} |\n", p.name, p.median_ms, p.min_ms, p.max_ms));
        }
        s.push_str(&format!("| **total** | {:.3} | | |\n\n", self.gpu_ms_total()));
        s.push_str(&format!("CPU per frame (median): {:.3} ms\n\n", self.cpu_ms_median()));
        s.push_str("| memory | MiB |\n|---|---:|\n");
        for (what, bytes) in [
            ("render targets", self.memory.render_targets),
            ("textures", self.memory.textures),
            ("buffers", self.memory.buffers),
            ("total", self.memory.total()),
            ("budget (chapter)", self.budget_bytes),
        ] {
            s.push_str(&format!("| {what} | {:.2} |\n", mib(bytes)));
        }
        s.push_str(&format!("\nRender targets: {}\n", self.targets.join(", ")));
        s.push_str(&format!("Validation messages: {}\n", self.validation_messages));
        s
    }
}

pub struct RenderOutput {
    pub report: RenderReport,
    /// Every frame's pixels when [`RenderOptions::keep_frames`] is set.
    pub frames: Vec<Rgba8Image>,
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
    let mut renderer = Renderer::new(device, scene, pack, options)?;
    let frames = options.frames.unwrap_or(scene.frames).max(1);
    if let Some(dir) = &options.out_dir {
        std::fs::create_dir_all(dir)
            .map_err(|source| RenderError::Device(RuntimeError::Io { path: dir.clone(), source }))?;
    }
    let mut kept = Vec::new();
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
        if let Some(dir) = &options.out_dir {
            let path = dir.join(format!("frame_{frame:04}.png"));
            crate::vulkan::write_png(&path, &pixels)?;
            files.push(path);
        }
        if options.keep_frames {
            kept.push(pixels);
        }
    }
    if let (Some(cache), Some(path)) = (renderer.library.cache(), &options.pipeline_cache) {
        cache.save(path)?;
    }
    let info = device.info();
    let report = RenderReport {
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
        budget_bytes: MEMORY_BUDGET_BYTES,
        targets: renderer.graph.created_targets().iter().map(|s| s.to_string()).collect(),
        pipelines: renderer.library.pipeline_count(),
        validation_messages: device.validation_messages().len(),
        files,
    };
    if let Some(dir) = &options.out_dir {
        let write = |name: &str, text: String| {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|source| RenderError::Device(RuntimeError::Io { path, source }))
        };
        let json = serde_json::to_string_pretty(&report.to_json()).unwrap_or_default();
        write("report.json", json + "\n")?;
        write("report.md", report.to_markdown())?;
    }
    Ok(RenderOutput { report, frames: kept })
}

/// Samplers every pass shares.
struct Samplers {
    material: Sampler,
    target: Sampler,
    shadow: Sampler,
    rotation: Sampler,
}

/// What a pass records.
enum PassWork {
    Scene(ScenePass),
    Post(usize),
}

struct Renderer<'a> {
    device: &'a Device,
    scene: &'a Scene,
    library: PipelineLibrary,
    graph: FrameGraph,
    extent: vk::Extent2D,
    meshes: Vec<GpuMesh>,
    models: Vec<Mat4>,
    bounds: (Vec3, Vec3),
    camera_globals: Buffer,
    shadow_globals: Buffer,
    work: HashMap<PassId, PassWork>,
    scene_draws: HashMap<ScenePass, Vec<Draw>>,
    post_draws: Vec<Draw>,
    timer: Option<GpuTimer>,
    readback: Buffer,
    display: crate::graph::TargetId,
    // Kept alive for the descriptor sets that point at them.
    _textures: TextureCache,
    _buffers: Vec<Buffer>,
    _fixed: Vec<Image>,
    _samplers: Samplers,
    _pool: DescriptorPool,
}

/// Scene paths arrive resolved against the scene's folder (`load_scene` does it); scenes built
/// in code may give them relative to `root`.
fn resolve_path(root: &Path, path: &Path) -> PathBuf {
    if path.is_absolute() || path.exists() {
        path.to_owned()
    } else {
        root.join(path)
    }
}

fn texture_encoding(binding: &str) -> TextureEncoding {
    let colour = ["albedo", "color", "colour", "diffuse"].iter().any(|w| binding.contains(w));
    if colour && !binding.contains("normal") {
        TextureEncoding::Color
    } else {
        TextureEncoding::Linear
    }
}

impl<'a> Renderer<'a> {
    fn new(
        device: &'a Device,
        scene: &'a Scene,
        pack: Arc<Pack>,
        options: &RenderOptions,
    ) -> Result<Self, RenderError> {
        let [width, height] = options.size.unwrap_or(scene.resolution);
        if width == 0 || height == 0 {
            return Err(RenderError::Scene(format!("the output size {width}x{height} is empty")));
        }
        let extent = vk::Extent2D { width, height };
        let cache = match &options.pipeline_cache {
            Some(path) => Some(PipelineCache::load(device, path)?),
            None => None,
        };
        let mut library = PipelineLibrary::new(pack, cache);

        // Permutations first: a scene the pack cannot draw fails before anything is loaded.
        let shadow_light = scene.lights.iter().filter(|l| l.casts_shadow).count();
        if shadow_light > 1 {
            return Err(RenderError::Scene(format!(
                "{shadow_light} lights cast shadows; the renderer has one shadow map (one light)"
            )));
        }
        let shadows = scene.effects.shadows && shadow_light == 1;
        let objects = lighting::resolve_objects(&library, scene, shadows)?;
        let any_caster = objects.iter().any(|o| o.shadow.is_some());
        let any_transparent = objects.iter().any(|o| o.color.0 == ScenePass::Transparent);

        let mut builder = GraphBuilder::new(extent);
        let lit = lighting::declare(&mut builder, any_caster, any_transparent);
        let posts = post::declare(&mut builder, lit.hdr, scene);
        builder.output(posts.display, Access::TransferRead);
        let mut post_keys = Vec::new();
        for p in &posts.passes {
            let material = library.material(p.material).filter(|m| m.domain == "fullscreen").ok_or_else(|| {
                RenderError::MissingPostMaterial { material: p.material.to_owned(), pass: p.name.clone() }
            })?;
            let axes: Vec<(String, String)> =
                material.axes.iter().map(|a| (a.name.clone(), a.values.first().cloned().unwrap_or_default())).collect();
            let key = lighting::select_permutation(&library, material, "post", &axes).ok_or_else(|| {
                RenderError::MissingPostMaterial { material: p.material.to_owned(), pass: p.name.clone() }
            })?;
            post_keys.push(key);
        }
        let graph = builder.build(device)?;

        // Meshes, once per file.
        let mut meshes: Vec<GpuMesh> = Vec::new();
        let mut mesh_index: HashMap<PathBuf, usize> = HashMap::new();
        let mut object_mesh = Vec::new();
        for o in &objects {
            let object = &scene.objects[o.object];
            let path = resolve_path(&scene.root, &object.mesh);
            let index = match mesh_index.get(&path) {
                Some(&i) => i,
                None => {
                    let data = MeshData::load_obj(&path)?;
                    meshes.push(GpuMesh::upload(device, &object.name, &data)?);
                    mesh_index.insert(path, meshes.len() - 1);
                    meshes.len() - 1
                }
            };
            object_mesh.push(index);
        }
        let models: Vec<Mat4> = objects
            .iter()
            .map(|o| {
                let ob = &scene.objects[o.object];
                Mat4::model(ob.position, ob.rotation, ob.scale)
            })
            .collect();
        let mut lo = Vec3::new(f32::MAX, f32::MAX, f32::MAX);
        let mut hi = Vec3::new(f32::MIN, f32::MIN, f32::MIN);
        for (i, model) in models.iter().enumerate() {
            let (a, b) = meshes[object_mesh[i]].bounds;
            for corner in 0..8 {
                let p = Vec3::new(
                    if corner & 1 == 0 { a.0[0] } else { b.0[0] },
                    if corner & 2 == 0 { a.0[1] } else { b.0[1] },
                    if corner & 4 == 0 { a.0[2] } else { b.0[2] },
                );
                let w = model.transform_point(p);
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        if objects.is_empty() {
            (lo, hi) = (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0));
        }

        let samplers = Samplers {
            material: Sampler::new(device, SamplerDesc::linear_repeat())?,
            target: Sampler::new(device, SamplerDesc::linear_clamp())?,
            shadow: Sampler::new(device, SamplerDesc::shadow_compare())?,
            rotation: Sampler::new(
                device,
                SamplerDesc { address: vk::SamplerAddressMode::REPEAT, ..SamplerDesc::nearest_clamp() },
            )?,
        };
        let rotation = scene_gpu::upload_texture(
            device,
            "pcf rotations",
            &scene_gpu::rotation_pixels(ROTATION_TEXTURE_SIZE),
            TextureEncoding::Linear,
        )?;
        let no_shadow = scene_gpu::unshadowed_map(device, SHADOW_FORMAT)?;
        let ubo = |name: &str, size: u32| Buffer::new(device, name, BufferDesc::upload(u64::from(size)));
        let camera_globals = ubo("frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;
        let shadow_globals = ubo("shadow frame globals", downpour_dsl::layout::FRAME_GLOBALS_SIZE)?;

        // Pipelines, buffers and textures of every draw, then their descriptor sets.
        let mut textures = TextureCache::default();
        let mut search = vec![scene.root.clone()];
        search.extend(options.texture_dirs.iter().cloned());
        struct Planned {
            pass: ScenePass,
            desc: PipelineDesc,
            object: usize,
            textures: HashMap<String, usize>,
        }
        let mut planned = Vec::new();
        let mut buffers: Vec<Buffer> = Vec::new();
        // (param block buffer, draw data buffer) per object
        let mut object_buffers = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            let object = &scene.objects[o.object];
            let mut passes = vec![(o.color.0, o.color.1)];
            if let Some(key) = o.shadow {
                passes.push((ScenePass::Shadow, key));
            }
            let color_entry = library
                .permutation(o.color.1)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {} vanished from the pack", o.color.1)))?;
            let block = &library.reflection(color_entry.layout).params;
            let params =
                frame_data::param_block(block, &object.params).map_err(|(param, reason)| RenderError::Object {
                    object: object.name.clone(),
                    span: object.span.clone(),
                    reason: format!("parameter `{param}` of `{}` {reason}", object.material),
                })?;
            let mut param_buffer = ubo(&format!("{} params", object.name), params.len() as u32)?;
            param_buffer.write(0, &params)?;
            let mut draw_buffer = ubo(&format!("{} draw data", object.name), downpour_dsl::layout::DRAW_DATA_SIZE)?;
            draw_buffer.write(0, &frame_data::draw_data(&models[i], object.lightning_mix))?;
            object_buffers.push((buffers.len(), buffers.len() + 1));
            buffers.push(param_buffer);
            buffers.push(draw_buffer);
            for (pass, key) in passes {
                let entry = library
                    .permutation(key)
                    .cloned()
                    .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
                let desc = PipelineDesc { key, targets: library.default_targets(&entry)? };
                library.pipeline(device, desc)?;
                let reflection = library.reflection(entry.layout).clone();
                let mut bound = HashMap::new();
                for b in reflection.bindings.iter().filter(|b| b.kind == BindingKind::CombinedImageSampler) {
                    let (name, encoding) = match (b.set, b.name.as_str()) {
                        (1, name) => {
                            let given = object.params.iter().find(|(p, _)| p == name).map(|(_, v)| v);
                            let texture = match given {
                                Some(ParamOverride::Texture(t)) => t.clone(),
                                Some(ParamOverride::Scalars(_)) => {
                                    return Err(RenderError::Object {
                                        object: object.name.clone(),
                                        span: object.span.clone(),
                                        reason: format!("parameter `{name}` is a texture, the scene gives numbers"),
                                    })
                                }
                                None => b.default.clone().unwrap_or_else(|| "black".to_owned()),
                            };
                            (texture, texture_encoding(name))
                        }
                        (2, "lightmap") => (
                            object.lightmap.as_ref().map_or("black".to_owned(), |p| {
                                resolve_path(&scene.root, p).to_string_lossy().into_owned()
                            }),
                            TextureEncoding::Rgbs,
                        ),
                        (2, "lightning_lightmap") => (
                            object.lightning_lightmap.as_ref().map_or("black".to_owned(), |p| {
                                resolve_path(&scene.root, p).to_string_lossy().into_owned()
                            }),
                            TextureEncoding::Linear,
                        ),
                        _ => continue,
                    };
                    let index = textures.load(device, &name, encoding, &search)?;
                    bound.insert(b.name.clone(), index);
                }
                planned.push(Planned { pass, desc, object: i, textures: bound });
            }
        }
        let mut post_buffers = Vec::new();
        for (p, key) in posts.passes.iter().zip(&post_keys) {
            let entry = library
                .permutation(*key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
            library.pipeline(device, PipelineDesc { key: *key, targets: library.default_targets(&entry)? })?;
            let block = &library.reflection(entry.layout).params;
            let params = frame_data::param_block(block, &p.params).map_err(|(param, reason)| {
                RenderError::Scene(format!("post pass `{}`: parameter `{param}` {reason}", p.name))
            })?;
            let mut buffer = ubo(&format!("{} params", p.name), params.len() as u32)?;
            buffer.write(0, &params)?;
            post_buffers.push(buffers.len());
            buffers.push(buffer);
        }

        let no_reflection = textures.load(device, "black", TextureEncoding::Linear, &search)?;
        let set_count = (planned.len() + posts.passes.len()) as u32 * 3 + 4;
        let mut pool = DescriptorPool::new(device, set_count, set_count * 8)?;
        let shadow_map = match lit.shadow_map {
            Some(t) => Some(graph.require(t)?),
            None => None,
        };
        let mut scene_draws: HashMap<ScenePass, Vec<Draw>> = HashMap::new();
        for p in &planned {
            let object = &scene.objects[objects[p.object].object];
            let pipeline = library.get(&p.desc).ok_or_else(|| RenderError::Scene("pipeline missing".to_owned()))?;
            let entry = library
                .permutation(p.desc.key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {} vanished from the pack", p.desc.key)))?;
            let reflection = library.reflection(entry.layout).clone();
            let (params_at, draw_at) = object_buffers[p.object];
            let sets = allocate_sets(device, &mut pool, pipeline, &reflection, |b: &BindingDesc| {
                Ok::<_, RenderError>(match (b.set, b.kind, b.name.as_str()) {
                    (0, BindingKind::UniformBuffer, _) => {
                        Bound::Uniform(if p.pass == ScenePass::Shadow { &shadow_globals } else { &camera_globals })
                    }
                    // The shadow pass must not sample the map it renders into.
                    (0, BindingKind::ShadowSampler, _) => Bound::Texture(
                        match (p.pass, shadow_map) {
                            (ScenePass::Shadow, _) | (_, None) => &no_shadow,
                            (_, Some(map)) => map,
                        },
                        &samplers.shadow,
                    ),
                    (0, _, "shadow_rotation") => Bound::Texture(&rotation, &samplers.rotation),
                    // No reflection pass yet: puddles reflect black.
                    (0, _, "reflection_buffer") => Bound::Texture(textures.image(no_reflection), &samplers.target),
                    (1, BindingKind::UniformBuffer, _) => Bound::Uniform(&buffers[params_at]),
                    (2, BindingKind::UniformBuffer, _) => Bound::Uniform(&buffers[draw_at]),
                    (_, BindingKind::CombinedImageSampler, name) => match p.textures.get(name) {
                        Some(&t) => Bound::Texture(textures.image(t), &samplers.material),
                        None => return Err(unsupported(object.name.as_str(), b)),
                    },
                    _ => return Err(unsupported(object.name.as_str(), b)),
                })
            })?;
            let mesh = object_mesh[p.object];
            scene_draws.entry(p.pass).or_default().push(Draw {
                pipeline: p.desc,
                sets,
                mesh: Some(mesh),
                vertex_count: meshes[mesh].vertex_count,
            });
        }
        // A post material's texture that no target feeds is bound to its default.
        let mut post_defaults = HashMap::new();
        for (p, key) in posts.passes.iter().zip(&post_keys) {
            let layout = library.permutation(*key).map(|e| e.layout).unwrap_or_default();
            for b in &library.reflection(layout).bindings {
                let fed = p.inputs.iter().any(|(name, _)| *name == b.name);
                if b.set == 1 && b.kind == BindingKind::CombinedImageSampler && !fed {
                    let name = b.default.as_deref().unwrap_or("black");
                    let t = textures.load(device, name, texture_encoding(&b.name), &search)?;
                    post_defaults.insert((p.pass, b.name.clone()), t);
                }
            }
        }
        let mut post_draws = Vec::new();
        for ((p, key), &params_at) in posts.passes.iter().zip(&post_keys).zip(&post_buffers) {
            let entry = library
                .permutation(*key)
                .cloned()
                .ok_or_else(|| RenderError::Scene(format!("permutation {key} vanished from the pack")))?;
            let desc = PipelineDesc { key: *key, targets: library.default_targets(&entry)? };
            let pipeline = library.get(&desc).ok_or_else(|| RenderError::Scene("pipeline missing".to_owned()))?;
            let reflection = library.reflection(entry.layout).clone();
            let sets = allocate_sets(device, &mut pool, pipeline, &reflection, |b: &BindingDesc| {
                Ok::<_, RenderError>(match (b.set, b.kind) {
                    (0, BindingKind::UniformBuffer) => Bound::Uniform(&camera_globals),
                    (1, BindingKind::UniformBuffer) => Bound::Uniform(&buffers[params_at]),
                    (1, BindingKind::CombinedImageSampler) => match p.inputs.iter().find(|(name, _)| *name == b.name) {
                        Some((_, target)) => Bound::Texture(graph.require(*target)?, &samplers.target),
                        None => match post_defaults.get(&(p.pass, b.name.clone())) {
                            Some(&t) => Bound::Texture(textures.image(t), &samplers.material),
                            None => return Err(unsupported(&p.name, b)),
                        },
                    },
                    _ => return Err(unsupported(&p.name, b)),
                })
            })?;
            post_draws.push(Draw { pipeline: desc, sets, mesh: None, vertex_count: 3 });
        }

        let mut work = HashMap::new();
        if let Some(pass) = lit.shadow {
            work.insert(pass, PassWork::Scene(ScenePass::Shadow));
        }
        work.insert(lit.main, PassWork::Scene(ScenePass::Main));
        if let Some(pass) = lit.transparent {
            work.insert(pass, PassWork::Scene(ScenePass::Transparent));
        }
        for (i, p) in posts.passes.iter().enumerate() {
            work.insert(p.pass, PassWork::Post(i));
        }
        // Timestamps are optional: a device without them renders without timings.
        let timer = GpuTimer::new(device, graph.order().len().max(1)).ok();
        let readback = Buffer::new(
            device,
            "display read-back",
            BufferDesc::readback(u64::from(extent.width) * u64::from(extent.height) * 4),
        )?;
        Ok(Self {
            device,
            scene,
            library,
            graph,
            extent,
            meshes,
            models,
            bounds: (lo, hi),
            camera_globals,
            shadow_globals,
            work,
            scene_draws,
            post_draws,
            timer,
            readback,
            display: posts.display,
            _textures: textures,
            _buffers: buffers,
            _fixed: vec![rotation, no_shadow],
            _samplers: samplers,
            _pool: pool,
        })
    }

    /// Renders frame `index` and returns its pixels and pass timings.
    fn frame(&mut self, index: u32) -> Result<(Rgba8Image, Vec<crate::vulkan::PassTiming>), RenderError> {
        let scene = self.scene;
        let rate = if scene.rate > 0.0 { scene.rate } else { 24.0 };
        let time = index as f32 / rate;
        let aspect = self.extent.width as f32 / self.extent.height as f32;
        let camera = View::of_camera(&scene.camera, time, aspect);
        let shadow = frame_data::shadow_view(scene, self.bounds);
        let inputs = FrameInputs {
            scene,
            time,
            dt: 1.0 / rate,
            frame_index: index,
            viewport: [self.extent.width, self.extent.height],
            camera,
            shadow,
        };
        self.camera_globals.write(0, &frame_data::frame_globals(&inputs, &camera))?;
        if let Some(shadow) = &shadow {
            let inputs = FrameInputs { viewport: [SHADOW_MAP_SIZE, SHADOW_MAP_SIZE], ..inputs };
            self.shadow_globals.write(0, &frame_data::frame_globals(&inputs, shadow))?;
        }
        let mut timer = self.timer.take();
        let display = self.graph.require(self.display)?;
        let this = &*self;
        let recorded = self.device.submit_and_wait("frame", |rec| {
            this.graph.execute(rec, timer.as_mut(), |pass, rec| {
                let draws: &[Draw] = match this.work.get(&pass) {
                    Some(PassWork::Scene(p)) => this.scene_draws.get(p).map_or(&[], Vec::as_slice),
                    Some(PassWork::Post(i)) => std::slice::from_ref(&this.post_draws[*i]),
                    None => &[],
                };
                record_draws(rec, &this.library, draws, |m| this.meshes.get(m).map(|mesh| &mesh.buffer))
            })?;
            rec.copy_image_to_buffer(display, &this.readback);
            rec.memory_barrier(Access::TransferWrite, Access::HostRead);
            Ok(())
        });
        let timings = match (&recorded, &timer) {
            (Ok(()), Some(t)) => t.read()?,
            _ => Vec::new(),
        };
        self.timer = timer;
        recorded?;
        self.device.next_frame()?;
        let mut pixels = self.readback.mapped()?.to_vec();
        // The tone map passes the glow amount through in alpha; the picture itself is opaque.
        for texel in pixels.chunks_exact_mut(4) {
            texel[3] = u8::MAX;
        }
        let pixels = Rgba8Image { width: self.extent.width, height: self.extent.height, pixels };
        let _ = &self.models;
        Ok((pixels, timings))
    }
}

fn unsupported(owner: &str, b: &BindingDesc) -> RenderError {
    RenderError::Scene(format!(
        "`{owner}`: the renderer cannot bind `{}` (set {}, binding {}, {:?}) yet",
        b.name, b.set, b.binding, b.kind
    ))
}
