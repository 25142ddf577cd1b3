//! From a shader pack to Vulkan pipelines.
//!
//! The pack's reflection says everything a pipeline needs about a permutation's interface:
//! descriptor bindings (→ set layouts), push constants, vertex inputs (→ one interleaved
//! vertex buffer) and colour outputs. What the pack cannot know is where the permutation
//! draws: that is the pass, and [`PassTargets::for_pass`] is the one table from pass (and
//! material) to attachment formats, depth test and blending. A [`PipelineDesc`] (permutation
//! key + targets) is a plain `Hash + Eq` value and is the key of [`PipelineLibrary`]'s cache;
//! pipeline layouts are shared by every permutation with the same reflection.

use std::collections::HashMap;
use std::sync::Arc;

use downpour_dsl::effect::TargetFormat;
use downpour_dsl::layout::{BindingKind, Reflection, VertexFormat, SURFACE_VERTEX_STRIDE};
use downpour_dsl::material::Stage;
use downpour_dsl::pack::{MaterialEntry, Pack, PermutationEntry};
use downpour_dsl::PermutationKey;

use crate::vulkan::{
    vk, BlendMode, ColorTargetState, DepthState, DescriptorBindingDesc, DescriptorKind, Device, GraphicsShaders,
    GraphicsState, Pipeline, PipelineCache, PipelineLayout, Result, RuntimeError, ShaderStages, VertexAttribute,
    VertexBufferLayout,
};

/// The HDR scene target: 10-10-10-2, its 2-bit alpha for the materials to use (chapter section
/// 3.3.1).
pub const HDR_FORMAT: vk::Format = vk::Format::A2B10G10R10_UNORM_PACK32;
/// The depth buffer of the main, reflection and transparent passes.
pub const SCENE_DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// The shadow map: 16-bit depth (section 3.3.3).
pub const SHADOW_FORMAT: vk::Format = vk::Format::D16_UNORM;
/// The tone-mapped output that is written to PNG.
pub const DISPLAY_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;

/// The Vulkan format of an effect file's target format.
pub fn target_format(format: TargetFormat) -> vk::Format {
    match format {
        TargetFormat::Rgb10a2 => vk::Format::A2B10G10R10_UNORM_PACK32,
        TargetFormat::Rgba8 => vk::Format::R8G8B8A8_UNORM,
        TargetFormat::Rgba8Srgb => vk::Format::R8G8B8A8_SRGB,
        TargetFormat::Rgba16f => vk::Format::R16G16B16A16_SFLOAT,
        TargetFormat::R32f => vk::Format::R32_SFLOAT,
        TargetFormat::Rg32f => vk::Format::R32G32_SFLOAT,
        TargetFormat::Rgba32f => vk::Format::R32G32B32A32_SFLOAT,
        TargetFormat::D16 => vk::Format::D16_UNORM,
        TargetFormat::D32f => vk::Format::D32_SFLOAT,
    }
}

/// Where a permutation draws: attachment formats, depth test and blending.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PassTargets {
    Graphics { color: Option<vk::Format>, blend: BlendMode, depth: Option<DepthState> },
    Compute,
}

impl PassTargets {
    /// The targets of `pass` for a permutation of `material` (see the module docs).
    pub fn for_pass(pass: &str, material: &MaterialEntry) -> Result<Self> {
        let depth_test = |format, write| Some(DepthState { format, compare: vk::CompareOp::LESS_OR_EQUAL, write });
        let blend = match material.blend.as_str() {
            "additive" => BlendMode::Additive,
            "alpha" => BlendMode::Alpha,
            _ => BlendMode::Replace,
        };
        Ok(match pass {
            "main" | "reflection" => {
                Self::Graphics { color: Some(HDR_FORMAT), blend, depth: depth_test(SCENE_DEPTH_FORMAT, true) }
            }
            "depth" => {
                Self::Graphics { color: None, blend: BlendMode::Replace, depth: depth_test(SHADOW_FORMAT, true) }
            }
            "transparent" => Self::Graphics {
                color: Some(HDR_FORMAT),
                blend: if blend == BlendMode::Replace { BlendMode::Alpha } else { blend },
                depth: depth_test(SCENE_DEPTH_FORMAT, false),
            },
            // Over a copy of the lit scene it samples: colour and glow replaced (or blended as
            // the material asks), depth-tested against the scene without writing depth.
            "refraction" => {
                Self::Graphics { color: Some(HDR_FORMAT), blend, depth: depth_test(SCENE_DEPTH_FORMAT, false) }
            }
            "post" => Self::Graphics { color: Some(HDR_FORMAT), blend, depth: None },
            "simulate" => Self::Compute,
            other => {
                return Err(RuntimeError::InvalidDescription {
                    what: "pass",
                    reason: format!("material `{}` has a permutation for unknown pass `{other}`", material.name),
                })
            }
        })
    }
}

impl PassTargets {
    /// The targets of `pass` for a permutation of `material`, drawing into the attachment
    /// formats a frame pass writes: the pass's defaults with the formats replaced.
    pub fn with_formats(
        pass: &str,
        material: &MaterialEntry,
        color: Option<vk::Format>,
        depth: Option<vk::Format>,
    ) -> Result<Self> {
        Ok(match Self::for_pass(pass, material)? {
            Self::Graphics { blend, depth: d, .. } => Self::Graphics {
                color,
                blend,
                depth: match (d, depth) {
                    (Some(state), Some(format)) => Some(DepthState { format, ..state }),
                    (None, Some(format)) => {
                        Some(DepthState { format, compare: vk::CompareOp::LESS_OR_EQUAL, write: false })
                    }
                    (_, None) => None,
                },
            },
            Self::Compute => Self::Compute,
        })
    }
}

/// What pipeline to create: a permutation drawing into some targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PipelineDesc {
    pub key: PermutationKey,
    pub targets: PassTargets,
}

/// A created pipeline with the layout it was created against.
pub struct MaterialPipeline {
    pub pipeline: Pipeline,
    pub layout: Arc<PipelineLayout>,
    /// Index into the pack's `layouts`.
    pub reflection: u32,
}

/// A loaded pack and the pipelines created from it so far.
pub struct PipelineLibrary {
    pack: Arc<Pack>,
    by_key: HashMap<PermutationKey, usize>,
    layouts: HashMap<u32, Arc<PipelineLayout>>,
    pipelines: HashMap<PipelineDesc, MaterialPipeline>,
    cache: Option<PipelineCache>,
    validator: SpirvValidator,
}

/// The Khronos validator (`spirv-val` of SPIRV-Tools, which the project's setup installs) on
/// each module of the pack before the driver sees it: a pack whose checksum holds may still
/// carry altered SPIR-V (a pack made elsewhere, its checksum recomputed), and drivers crash on
/// invalid code. A module is validated once per library; with a record file, once per machine
/// (the BLAKE3 hashes of the modules that passed, one a line). Without the tool the pack's
/// structural check (`downpour_dsl::pack::check_spirv`) is all, and [`Self::tool_missing`] says so.
#[derive(Default)]
struct SpirvValidator {
    passed: std::collections::HashSet<u32>,
    record: Option<std::path::PathBuf>,
    known: std::collections::HashSet<String>,
    tool_missing: bool,
}

impl SpirvValidator {
    fn with_record(path: &std::path::Path) -> Self {
        let known = std::fs::read_to_string(path).map(|t| t.lines().map(str::to_owned).collect()).unwrap_or_default();
        Self { record: Some(path.to_owned()), known, ..Self::default() }
    }

    /// Validates module `index` (`words`) for the pipeline `name`.
    fn check(&mut self, index: u32, words: &[u32], name: &str) -> Result<()> {
        if self.passed.contains(&index) || self.tool_missing {
            return Ok(());
        }
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        let hash = blake3::hash(&bytes).to_hex().to_string();
        if self.known.contains(&hash) {
            self.passed.insert(index);
            return Ok(());
        }
        let child = std::process::Command::new("spirv-val")
            .args(["--target-env", "vulkan1.2", "-"])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn();
        let mut child = match child {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                self.tool_missing = true;
                return Ok(());
            }
            Err(e) => return Err(RuntimeError::Io { path: "spirv-val".into(), source: e }),
        };
        if let Some(mut stdin) = child.stdin.take() {
            use std::io::Write as _;
            // A validator that exits early closes the pipe: its verdict below is what counts.
            let _ = stdin.write_all(&bytes);
        }
        let out = child.wait_with_output().map_err(|source| RuntimeError::Io { path: "spirv-val".into(), source })?;
        if !out.status.success() {
            let text = String::from_utf8_lossy(&out.stderr);
            let first: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).take(2).collect();
            return Err(RuntimeError::InvalidSpirv {
                name: name.to_owned(),
                reason: format!(
                    "spirv-val: {} (the pack was altered or not made by this downpour; rebuild it)",
                    first.join(" ")
                ),
            });
        }
        self.passed.insert(index);
        if let Some(path) = &self.record {
            // Best effort: a record that cannot be written costs a validation next time.
            if let Some(dir) = path.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
                use std::io::Write as _;
                let _ = writeln!(f, "{hash}");
            }
            self.known.insert(hash);
        }
        Ok(())
    }
}

impl PipelineLibrary {
    pub fn new(pack: Arc<Pack>, cache: Option<PipelineCache>) -> Self {
        let by_key = pack.manifest.permutations.iter().enumerate().map(|(i, p)| (p.key, i)).collect();
        Self {
            pack,
            by_key,
            layouts: HashMap::new(),
            pipelines: HashMap::new(),
            cache,
            validator: SpirvValidator::default(),
        }
    }

    /// Keeps the hashes of the modules `spirv-val` passed in `path`, so that a later library
    /// on this machine does not validate them again.
    pub fn with_validation_record(mut self, path: &std::path::Path) -> Self {
        self.validator = SpirvValidator::with_record(path);
        self
    }

    /// Whether `spirv-val` could not be run, so modules had the pack's structural check alone.
    pub fn tool_missing(&self) -> bool {
        self.validator.tool_missing
    }

    pub fn pack(&self) -> &Pack {
        &self.pack
    }

    pub fn cache(&self) -> Option<&PipelineCache> {
        self.cache.as_ref()
    }

    pub fn permutation(&self, key: PermutationKey) -> Option<&PermutationEntry> {
        self.by_key.get(&key).map(|&i| &self.pack.manifest.permutations[i])
    }

    pub fn material(&self, name: &str) -> Option<&MaterialEntry> {
        self.pack.manifest.materials.iter().find(|m| m.name == name)
    }

    pub fn reflection(&self, index: u32) -> &Reflection {
        &self.pack.manifest.layouts[index as usize]
    }

    /// The default targets of a permutation's pass.
    pub fn default_targets(&self, entry: &PermutationEntry) -> Result<PassTargets> {
        let material = self.material(&entry.material).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "shader pack",
            reason: format!("permutation {} names material `{}`, which the pack lacks", entry.key, entry.material),
        })?;
        PassTargets::for_pass(&entry.pass, material)
    }

    /// The pipeline for `desc`, created on first use.
    pub fn pipeline(&mut self, device: &Device, desc: PipelineDesc) -> Result<&MaterialPipeline> {
        if !self.pipelines.contains_key(&desc) {
            let created = self.create(device, desc)?;
            self.pipelines.insert(desc, created);
        }
        Ok(&self.pipelines[&desc])
    }

    /// A pipeline already created with [`PipelineLibrary::pipeline`].
    pub fn get(&self, desc: &PipelineDesc) -> Option<&MaterialPipeline> {
        self.pipelines.get(desc)
    }

    pub fn pipeline_count(&self) -> usize {
        self.pipelines.len()
    }

    fn create(&mut self, device: &Device, desc: PipelineDesc) -> Result<MaterialPipeline> {
        let index = *self.by_key.get(&desc.key).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "pipeline",
            reason: format!("permutation {} is not in the pack", desc.key),
        })?;
        let pack = Arc::clone(&self.pack);
        let entry = &pack.manifest.permutations[index];
        let reflection = &pack.manifest.layouts[entry.layout as usize];
        let layout = match self.layouts.get(&entry.layout) {
            Some(layout) => Arc::clone(layout),
            None => {
                let layout = Arc::new(pipeline_layout(device, reflection, desc.targets)?);
                self.layouts.insert(entry.layout, Arc::clone(&layout));
                layout
            }
        };
        let module = |stage: Stage| -> Result<&[u32]> {
            entry
                .stages
                .iter()
                .find(|s| s.stage == stage)
                .map(|s| pack.modules[s.module as usize].as_slice())
                .ok_or_else(|| RuntimeError::InvalidDescription {
                    what: "pipeline",
                    reason: format!(
                        "permutation {} ({}/{}) has no {stage:?} stage",
                        entry.key, entry.material, entry.pass
                    ),
                })
        };
        let name = format!("{}/{} {}", entry.material, entry.pass, entry.key);
        for s in &entry.stages {
            self.validator.check(s.module, &pack.modules[s.module as usize], &name)?;
        }
        let cache = self.cache.as_ref();
        let pipeline = match desc.targets {
            PassTargets::Compute => Pipeline::compute(device, &name, module(Stage::Compute)?, &layout, cache)?,
            PassTargets::Graphics { .. } => {
                let shaders =
                    GraphicsShaders { name: &name, vertex: module(Stage::Vertex)?, fragment: module(Stage::Fragment)? };
                Pipeline::graphics(device, shaders, &layout, &graphics_state(reflection, desc.targets), cache)?
            }
        };
        Ok(MaterialPipeline { pipeline, layout, reflection: entry.layout })
    }
}

/// The descriptor bindings of a reflection, as the raw layer describes them.
pub fn descriptor_bindings(reflection: &Reflection, compute: bool) -> Vec<DescriptorBindingDesc> {
    let stages = if compute { ShaderStages::COMPUTE } else { ShaderStages::GRAPHICS };
    reflection
        .bindings
        .iter()
        .map(|b| DescriptorBindingDesc { set: b.set, binding: b.binding, kind: map_binding_kind(b.kind), stages })
        .collect()
}

pub fn map_binding_kind(kind: BindingKind) -> DescriptorKind {
    match kind {
        BindingKind::UniformBuffer => DescriptorKind::UniformBuffer,
        // A depth texture read through a comparison sampler is still a combined image sampler.
        BindingKind::CombinedImageSampler | BindingKind::ShadowSampler => DescriptorKind::CombinedImageSampler,
        BindingKind::StorageImage => DescriptorKind::StorageImage,
        BindingKind::StorageBuffer => DescriptorKind::StorageBuffer,
    }
}

fn pipeline_layout(device: &Device, reflection: &Reflection, targets: PassTargets) -> Result<PipelineLayout> {
    let compute = targets == PassTargets::Compute;
    let push = reflection.push_constants.as_ref().map_or(0, |p| p.size);
    PipelineLayout::new(device, &descriptor_bindings(reflection, compute), push)
}

/// The vertex buffer of a reflection's vertex inputs: each attribute in the format and at the
/// offset the layout gives it (`downpour_dsl::layout::SURFACE_VERTEX`, packed), one stride.
/// [`crate::scene_gpu::VertexPacking`] writes meshes in this layout.
pub fn vertex_layout(reflection: &Reflection) -> Option<VertexBufferLayout> {
    if reflection.vertex_inputs.is_empty() {
        return None;
    }
    let attributes = reflection
        .vertex_inputs
        .iter()
        .map(|v| VertexAttribute {
            location: v.location,
            format: match v.format {
                VertexFormat::Unorm16x4 => vk::Format::R16G16B16A16_UNORM,
                VertexFormat::Unorm16x2 => vk::Format::R16G16_UNORM,
                VertexFormat::Unorm10x3x2 => vk::Format::A2B10G10R10_UNORM_PACK32,
            },
            offset: v.offset,
        })
        .collect();
    Some(VertexBufferLayout { stride: SURFACE_VERTEX_STRIDE, per_instance: false, attributes })
}

fn graphics_state(reflection: &Reflection, targets: PassTargets) -> GraphicsState {
    let PassTargets::Graphics { color, blend, depth } = targets else {
        unreachable!("graphics_state is only called for graphics targets");
    };
    GraphicsState {
        color_targets: color.into_iter().map(|format| ColorTargetState { format, blend }).collect(),
        depth,
        topology: vk::PrimitiveTopology::TRIANGLE_LIST,
        // Surfaces are drawn from both sides: the generated fragment stage flips the normal of
        // back faces, and the ToyShop corner has single-sided walls and awnings.
        cull: vk::CullModeFlags::NONE,
        vertex_buffers: vertex_layout(reflection).into_iter().collect(),
    }
}
