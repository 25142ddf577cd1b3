//! The execution sweep: every permutation of a pack run once on the device, its outputs read
//! back and checked.
//!
//! Creating a pipeline (what `tests/pipelines.rs` checks) proves that a permutation compiles
//! and links; it does not prove that it binds, draws and writes sane values. The sweep does
//! that for each permutation in turn, with every binding of its reflection bound generically:
//! surface permutations draw a cube at the camera's target, fullscreen ones the fullscreen
//! triangle, particle ones one billboard, compute ones dispatch over a [`SWEEP_SIZE`]² grid,
//! into targets of the formats their pass uses ([`PassTargets::for_pass`]). Uniform blocks get
//! plausible values: the frame globals of a scene (its camera, lights and fog, at its brightest
//! lightning flash) through [`crate::frame_data`], the material's parameter defaults, and the
//! cube's per-draw data; other uniform blocks are zero. Textures are the built-ins the
//! material names (a default naming a file binds gray: the sweep reads no files), the
//! stand-in shadow map and the PCF rotations; storage images and buffers start zeroed.
//!
//! Every colour, depth and storage image is read back. Float formats (f16 and f32 storage
//! images, the D32 scene depth) are scanned for NaN and Inf; UNORM formats cannot hold either
//! and count once read back. The generated fragment stages sanitise their outputs, so for
//! graphics permutations the sweep mostly catches validation errors, device faults, and draws
//! that leave every attachment as cleared (a surface or particle draw whose fragment stage
//! never ran: geometry off screen, or non-finite positions, which the rasteriser drops).
//!
//! Permutations are recorded in batches, one command buffer each. Validation messages are
//! blamed on the permutation that caused them: those raised while creating a pipeline or
//! writing its sets on that permutation, those raised by a batch's execution by running the
//! batch again one permutation at a time.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::sync::Arc;

use downpour_dsl::layout::{BindingDesc, BindingKind, Reflection};
use downpour_dsl::material::ImageFormat;
use downpour_dsl::pack::{Pack, PermutationEntry};
use downpour_dsl::scene::{Lightning, Scene};
use downpour_dsl::PermutationKey;

use crate::frame_data::{self, FrameInputs, View, ROTATION_TEXTURE_SIZE};
use crate::math::{Mat4, Vec3};
use crate::passes::{record_draws, Draw};
use crate::scene_gpu::{self, Corner, GpuMesh, MeshData, Pixels, TextureEncoding};
use crate::shaders::{PassTargets, PipelineDesc, PipelineLibrary, SHADOW_FORMAT};
use crate::vulkan::{
    vk, write_descriptor_set, Access, Buffer, BufferDesc, ColorAttachment, CommandRecorder, DepthAttachment,
    DescriptorPool, DescriptorWrite, Device, Image, ImageDesc, PipelineLayout, RenderingDesc, Result, RuntimeError,
    Sampler, SamplerDesc,
};

/// Width and height of every target and storage image the sweep creates.
pub const SWEEP_SIZE: u32 = 16;
/// Permutations recorded into one command buffer.
const BATCH: usize = 16;
/// Size of the zeroed storage buffers and of the zeros bound to unknown uniform blocks (the
/// smallest `maxUniformBufferRange` Vulkan guarantees).
const BUFFER_BYTES: u64 = 16 << 10;
/// `dispatch.args` of every compute dispatch: small positive values that keep an explicit
/// wave-equation step inside its stable region (dt 0.5 s at k = 1 is r = 0.5 < 1/√2) and give
/// other kernels a non-degenerate wavelength, decay and slope scale.
const DISPATCH_ARGS: [f32; 4] = [0.5, 1.0, 0.5, 0.0];

/// What went wrong with one permutation.
#[derive(Debug)]
pub enum Problem {
    /// It could not be set up (pipeline, targets, bindings), so it never ran.
    Setup(RuntimeError),
    /// An output held NaN or Inf.
    NonFinite { output: String, format: vk::Format, count: usize, values: usize },
    /// A draw left every attachment as cleared: its fragment stage never ran (the vertex stage
    /// put the geometry off screen, or its positions are not finite).
    NothingDrawn,
    /// The validation layer reported something `during` its creation or execution.
    Validation { during: &'static str, messages: Vec<String> },
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Setup(e) => write!(f, "not executed: {e}"),
            Self::NonFinite { output, format, count, values } => {
                write!(f, "{count} of {values} values of `{output}` ({format:?}) are NaN or Inf")
            }
            Self::NothingDrawn => write!(f, "drew nothing: every attachment is as cleared"),
            Self::Validation { during, messages } => {
                write!(f, "{} validation message(s) {during}:", messages.len())?;
                messages.iter().try_for_each(|m| write!(f, "\n      {m}"))
            }
        }
    }
}

/// A permutation that failed, and how.
#[derive(Debug)]
pub struct SweepFailure {
    pub key: PermutationKey,
    pub material: String,
    pub pass: String,
    pub axes: Vec<(String, String)>,
    pub problem: Problem,
}

impl fmt::Display for SweepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let axes: Vec<String> = self.axes.iter().map(|(a, v)| format!("{a} = {v}")).collect();
        write!(f, "{}/{} [{}] {}: {}", self.material, self.pass, axes.join(", "), self.key, self.problem)
    }
}

/// What the sweep did and found.
#[derive(Debug, Default)]
pub struct SweepReport {
    /// Permutations in the pack.
    pub permutations: usize,
    /// Permutations executed and read back, failed or not, by `(domain, pass)`.
    pub executed: BTreeMap<(String, String), usize>,
    /// Images read back.
    pub outputs: usize,
    /// Float values scanned for NaN and Inf.
    pub float_values: usize,
    pub failures: Vec<SweepFailure>,
}

impl SweepReport {
    pub fn executed_total(&self) -> usize {
        self.executed.values().sum()
    }

    /// NaN and Inf values found in all outputs.
    pub fn non_finite(&self) -> usize {
        self.failures.iter().map(|f| if let Problem::NonFinite { count, .. } = f.problem { count } else { 0 }).sum()
    }

    fn fail(&mut self, entry: &PermutationEntry, problem: Problem) {
        self.failures.push(SweepFailure {
            key: entry.key,
            material: entry.material.clone(),
            pass: entry.pass.clone(),
            axes: entry.axes.clone(),
            problem,
        });
    }
}

impl fmt::Display for SweepReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "executed {} of {} permutations", self.executed_total(), self.permutations)?;
        for ((domain, pass), n) in &self.executed {
            writeln!(f, "  {domain:<10} {pass:<12} {n:>4}")?;
        }
        writeln!(
            f,
            "{} outputs read back, {} float values scanned, {} NaN or Inf",
            self.outputs,
            self.float_values,
            self.non_finite()
        )?;
        match self.failures.len() {
            0 => writeln!(f, "no failures"),
            n => {
                writeln!(f, "{n} failure(s):")?;
                self.failures.iter().try_for_each(|x| writeln!(f, "  {x}"))
            }
        }
    }
}

/// Why the sweep stopped before the end.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{what}: {source}")]
    Device { what: &'static str, source: RuntimeError },
    #[error("executing {permutations}: {source}")]
    Execute { permutations: String, source: RuntimeError },
}

/// Runs every permutation of `pack` once on `device` under the lighting of `scene`.
pub fn execute_all(device: &Device, pack: Arc<Pack>, scene: &Scene) -> Result<SweepReport, SweepError> {
    let device_error = |what| move |source| SweepError::Device { what, source };
    let fixtures = Fixtures::new(device, scene).map_err(device_error("creating the sweep's shared resources"))?;
    let mut library = PipelineLibrary::new(Arc::clone(&pack), None);
    let entries = &pack.manifest.permutations;
    let mut report = SweepReport { permutations: entries.len(), ..SweepReport::default() };
    let messages = || device.validation_messages().len();
    let since = |before: usize| -> Vec<String> {
        device.validation_messages().iter().skip(before).map(ToString::to_string).collect()
    };
    for start in (0..entries.len()).step_by(BATCH) {
        let batch = &entries[start..(start + BATCH).min(entries.len())];
        let mut pool = DescriptorPool::new(device, 3 * BATCH as u32, 16 * BATCH as u32)
            .map_err(device_error("creating a descriptor pool"))?;
        let mut runs = Vec::with_capacity(batch.len());
        for entry in batch {
            let before = messages();
            match Run::prepare(device, &mut library, &fixtures, &mut pool, entry) {
                Ok(run) => runs.push(run),
                Err(e) => report.fail(entry, Problem::Setup(e)),
            }
            let raised = since(before);
            if !raised.is_empty() {
                report.fail(entry, Problem::Validation { during: "creating its pipeline and sets", messages: raised });
            }
        }
        let execute = |runs: &[Run]| {
            submit(device, &library, &fixtures, runs).map_err(|source| SweepError::Execute {
                permutations: runs.iter().map(|r| r.entry.key.to_string()).collect::<Vec<_>>().join(", "),
                source,
            })
        };
        let before = messages();
        execute(&runs)?;
        let raised = since(before);
        if !raised.is_empty() {
            let mut blamed = false;
            for run in &runs {
                let before = messages();
                execute(std::slice::from_ref(run))?;
                let alone = since(before);
                if !alone.is_empty() {
                    report.fail(run.entry, Problem::Validation { during: "executing", messages: alone });
                    blamed = true;
                }
            }
            if !blamed {
                for run in &runs {
                    let during = "executing in a batch (not reproduced alone)";
                    report.fail(run.entry, Problem::Validation { during, messages: raised.clone() });
                }
            }
        }
        for run in &runs {
            run.check(&mut report)
                .map_err(|source| SweepError::Execute { permutations: run.entry.key.to_string(), source })?;
            *report.executed.entry((run.domain.clone(), run.entry.pass.clone())).or_default() += 1;
        }
        drop(runs);
        drop(pool);
        // Releases what the batch before last dropped.
        device.next_frame().map_err(device_error("ending a batch"))?;
    }
    Ok(report)
}

fn submit(device: &Device, library: &PipelineLibrary, fixtures: &Fixtures, runs: &[Run]) -> Result<()> {
    device.submit_and_wait("execution sweep", |rec| {
        for run in runs {
            run.record(rec, library, fixtures)?;
        }
        rec.memory_barrier(Access::TransferWrite, Access::HostRead);
        Ok(())
    })
}

/// How the texels of a read-back format are checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Texels {
    /// Normalised integers: every bit pattern is a finite value.
    Unorm,
    F16,
    F32,
}

/// Bytes per texel and how they are checked, for the formats the sweep reads back.
fn texel_layout(format: vk::Format) -> Option<(u64, Texels)> {
    use vk::Format as F;
    Some(match format {
        F::A2B10G10R10_UNORM_PACK32 | F::R8G8B8A8_UNORM | F::R8G8B8A8_SRGB => (4, Texels::Unorm),
        F::D16_UNORM => (2, Texels::Unorm),
        F::D32_SFLOAT | F::R32_SFLOAT => (4, Texels::F32),
        F::R32G32_SFLOAT => (8, Texels::F32),
        F::R32G32B32A32_SFLOAT => (16, Texels::F32),
        F::R16G16B16A16_SFLOAT => (8, Texels::F16),
        _ => return None,
    })
}

/// `(values, non-finite values)` in `bytes`; UNORM bytes hold no float values.
fn count_non_finite(bytes: &[u8], texels: Texels) -> (usize, usize) {
    match texels {
        Texels::Unorm => (0, 0),
        // An f16 is non-finite when its five exponent bits are all set.
        Texels::F16 => {
            let halves = bytes.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]]));
            (bytes.len() / 2, halves.filter(|h| h & 0x7c00 == 0x7c00).count())
        }
        Texels::F32 => {
            let floats = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            (bytes.len() / 4, floats.filter(|v| !v.is_finite()).count())
        }
    }
}

/// The bytes of one texel as [`Run::record`] clears it: depth to the far plane (1.0), colour
/// and storage images to zero.
fn cleared_texel(format: vk::Format) -> Vec<u8> {
    match format {
        vk::Format::D32_SFLOAT => 1.0f32.to_le_bytes().to_vec(),
        vk::Format::D16_UNORM => u16::MAX.to_le_bytes().to_vec(),
        other => vec![0; texel_layout(other).map_or(1, |(bytes, _)| bytes as usize)],
    }
}

/// The Vulkan format of a storage image format name of the material language.
fn storage_format(name: &str) -> Option<vk::Format> {
    Some(match ImageFormat::parse(name)? {
        ImageFormat::R32f => vk::Format::R32_SFLOAT,
        ImageFormat::Rg32f => vk::Format::R32G32_SFLOAT,
        ImageFormat::Rgba16f => vk::Format::R16G16B16A16_SFLOAT,
        ImageFormat::Rgba32f => vk::Format::R32G32B32A32_SFLOAT,
        ImageFormat::Rgba8 => vk::Format::R8G8B8A8_UNORM,
    })
}

/// A ±1 cube with uv 0..1 on each face: every face orientation, so every tangent frame.
fn cube() -> MeshData {
    let unit = |axis: usize, sign: f32| {
        let mut v = [0.0; 3];
        v[axis % 3] = sign;
        Vec3(v)
    };
    let mut triangles: Vec<[Corner; 3]> = Vec::with_capacity(12);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let (n, u, v) = (unit(axis, sign), unit(axis + 1, 1.0), unit(axis + 2, 1.0));
            let corner = |s: f32, t: f32| (n + u * (2.0 * s - 1.0) + v * (2.0 * t - 1.0), Some(n), [s, t]);
            triangles.push([corner(0.0, 0.0), corner(1.0, 0.0), corner(1.0, 1.0)]);
            triangles.push([corner(0.0, 0.0), corner(1.0, 1.0), corner(0.0, 1.0)]);
        }
    }
    MeshData::from_triangles(&triangles, 1.0)
}

/// The time of the scene's brightest lightning key, so that the lightning terms are lit.
fn brightest_flash(lightning: &Lightning) -> f32 {
    let brightness = |b: [f32; 2]| b[0] + b[1];
    lightning
        .keys
        .iter()
        .max_by(|a, b| brightness(a.brightness).total_cmp(&brightness(b.brightness)))
        .map_or(0.0, |k| k.time)
}

struct Samplers {
    material: Sampler,
    lightmap: Sampler,
    rotation: Sampler,
    shadow: Sampler,
}

/// What every permutation binds the same: frame and draw blocks, the cube, textures, zeros.
struct Fixtures {
    camera_globals: Buffer,
    shadow_globals: Buffer,
    draw_data: Buffer,
    zero_uniform: Buffer,
    /// Zeros to clear storage images from, large enough for the widest texel.
    zeros: Buffer,
    mesh: GpuMesh,
    /// Where the cube (and the particle) sits: the camera's target.
    anchor: Vec3,
    builtins: HashMap<&'static str, Image>,
    lightmap: Image,
    cube_map: Image,
    rotation: Image,
    shadow_map: Image,
    samplers: Samplers,
}

fn uniform(device: &Device, name: &str, bytes: &[u8]) -> Result<Buffer> {
    let mut buffer = Buffer::new(device, name, BufferDesc::upload(bytes.len() as u64))?;
    buffer.write(0, bytes)?;
    Ok(buffer)
}

impl Fixtures {
    fn new(device: &Device, scene: &Scene) -> Result<Self> {
        let time = brightest_flash(&scene.lightning);
        let (_, anchor) = frame_data::camera_at(&scene.camera, time);
        let model = Mat4::translation(anchor);
        let camera = View::of_camera(&scene.camera, time, 1.0);
        let shadow =
            frame_data::shadow_view(scene, (anchor - Vec3::new(1.0, 1.0, 1.0), anchor + Vec3::new(1.0, 1.0, 1.0)));
        let rate = if scene.rate > 0.0 { scene.rate } else { 24.0 };
        let inputs = FrameInputs {
            scene,
            time,
            dt: 1.0 / rate,
            frame_index: 0,
            viewport: [SWEEP_SIZE, SWEEP_SIZE],
            camera,
            shadow,
            overhead: frame_data::overhead_view((anchor - Vec3::new(1.0, 1.0, 1.0), anchor + Vec3::new(1.0, 1.0, 1.0))),
            reflection: [0.0, 1.0, 0.0],
        };
        let pixel = |name| Pixels { width: 1, height: 1, rgba: scene_gpu::builtin(name).unwrap_or_default().to_vec() };
        let mut builtins = HashMap::new();
        for name in ["black", "white", "gray", "flat_normal"] {
            builtins.insert(name, scene_gpu::upload_texture(device, name, &pixel(name), TextureEncoding::Linear)?);
        }
        let rotation = scene_gpu::rotation_pixels(ROTATION_TEXTURE_SIZE);
        let nearest = SamplerDesc::nearest_clamp();
        let mesh = GpuMesh::upload(device, "sweep cube", &cube())?;
        Ok(Self {
            camera_globals: uniform(device, "sweep frame globals", &frame_data::frame_globals(&inputs, &camera))?,
            shadow_globals: uniform(
                device,
                "sweep shadow frame globals",
                &frame_data::frame_globals(&inputs, shadow.as_ref().unwrap_or(&camera)),
            )?,
            draw_data: uniform(device, "sweep draw data", &frame_data::draw_data(&model, [1.0, 1.0], &mesh.packing))?,
            zero_uniform: uniform(device, "sweep zero block", &vec![0; BUFFER_BYTES as usize])?,
            zeros: uniform(device, "sweep zeros", &vec![0; (SWEEP_SIZE * SWEEP_SIZE * 16) as usize])?,
            mesh,
            anchor,
            builtins,
            lightmap: scene_gpu::upload_texture(device, "sweep lightmap", &pixel("gray"), TextureEncoding::Rgbs)?,
            cube_map: crate::scene_gpu::solid_cube(device, "sweep cube map", [0.5, 0.5, 0.5, 1.0])?,
            rotation: scene_gpu::upload_texture(device, "pcf rotations", &rotation, TextureEncoding::Linear)?,
            shadow_map: scene_gpu::unshadowed_map(device, SHADOW_FORMAT)?,
            samplers: Samplers {
                material: Sampler::new(device, SamplerDesc::linear_repeat())?,
                lightmap: Sampler::new(device, nearest)?,
                rotation: Sampler::new(device, SamplerDesc { address: vk::SamplerAddressMode::REPEAT, ..nearest })?,
                shadow: Sampler::new(device, SamplerDesc::shadow_compare())?,
            },
        })
    }

    /// The texture and sampler a sampled binding gets (see the module docs).
    fn texture(&self, b: &BindingDesc) -> (&Image, &Sampler) {
        let builtin = |name: &str| &self.builtins[name];
        match (b.set, b.name.as_str(), b.dimension.as_str()) {
            (_, _, "cube") => (&self.cube_map, &self.samplers.material),
            (0, "shadow_rotation", _) => (&self.rotation, &self.samplers.rotation),
            (2, "lightmap", _) => (&self.lightmap, &self.samplers.lightmap),
            (_, name, _) => {
                let fallback = if name.contains("normal") { "flat_normal" } else { "gray" };
                let image = b.default.as_deref().and_then(|d| self.builtins.get(d)).unwrap_or(builtin(fallback));
                (image, &self.samplers.material)
            }
        }
    }
}

/// A 1×1 mid-gray cube map, cleared face by face as a colour target.
/// One image the permutation writes, and where it is read back to.
struct Output {
    name: String,
    image: Image,
    /// How the permutation writes it: colour or depth attachment, or storage image.
    written: Access,
    readback: Buffer,
    texels: Texels,
}

impl Output {
    fn new(
        device: &Device,
        name: &str,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        written: Access,
    ) -> Result<Self> {
        let (bytes, texels) = texel_layout(format).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "execution sweep",
            reason: format!("`{name}` has format {format:?}, which the sweep cannot read back"),
        })?;
        let usage = usage | vk::ImageUsageFlags::TRANSFER_SRC;
        let image = Image::new(device, name, ImageDesc::flat(format, SWEEP_SIZE, SWEEP_SIZE, usage))?;
        let size = bytes * u64::from(SWEEP_SIZE * SWEEP_SIZE);
        let readback = Buffer::new(device, &format!("{name} read-back"), BufferDesc::readback(size))?;
        Ok(Self { name: name.to_owned(), image, written, readback, texels })
    }
}

enum Work {
    Draw(Draw),
    Dispatch { desc: PipelineDesc, sets: Vec<(u32, vk::DescriptorSet)>, groups: [u32; 3], push: Vec<u8> },
}

/// One permutation, ready to record: its pipeline, sets, and the resources they point at.
struct Run<'p> {
    entry: &'p PermutationEntry,
    domain: String,
    work: Work,
    outputs: Vec<Output>,
    // Kept alive for the descriptor sets that point at them.
    _buffers: Vec<Buffer>,
}

impl<'p> Run<'p> {
    fn prepare(
        device: &Device,
        library: &mut PipelineLibrary,
        fixtures: &Fixtures,
        pool: &mut DescriptorPool,
        entry: &'p PermutationEntry,
    ) -> Result<Self> {
        let targets = library.default_targets(entry)?;
        let desc = PipelineDesc { key: entry.key, targets };
        library.pipeline(device, desc)?;
        let domain = library.material(&entry.material).map(|m| m.domain.clone()).unwrap_or_default();
        let reflection = library.reflection(entry.layout).clone();
        let unsupported = |reason: String| RuntimeError::InvalidDescription { what: "execution sweep", reason };

        let mut outputs = Vec::new();
        if let PassTargets::Graphics { color, depth, .. } = targets {
            if let Some(format) = color {
                let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT;
                outputs.push(Output::new(device, "colour", format, usage, Access::ColorAttachmentWrite)?);
            }
            if let Some(depth) = depth {
                let usage = vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT;
                outputs.push(Output::new(device, "depth", depth.format, usage, Access::DepthAttachmentWrite)?);
            }
        }
        for b in reflection.bindings.iter().filter(|b| b.kind == BindingKind::StorageImage) {
            if targets != PassTargets::Compute {
                return Err(unsupported(format!("storage image `{}` outside a compute permutation", b.name)));
            }
            let format = storage_format(&b.dimension).ok_or_else(|| {
                unsupported(format!("storage image `{}` has unknown format `{}`", b.name, b.dimension))
            })?;
            let usage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST;
            outputs.push(Output::new(device, &b.name, format, usage, Access::ComputeShaderWrite)?);
        }

        let params = frame_data::param_block(&reflection.params, &[])
            .map_err(|(param, reason)| unsupported(format!("parameter `{param}` {reason}")))?;
        let mut buffers = vec![uniform(device, &format!("{} params", entry.material), &params)?];
        let mut storage_buffers = Vec::new();
        for b in reflection.bindings.iter().filter(|b| b.kind == BindingKind::StorageBuffer) {
            let mut buffer = Buffer::new(device, &b.name, BufferDesc::readback(BUFFER_BYTES))?;
            buffer.write(0, &vec![0; BUFFER_BYTES as usize])?;
            if b.name == "Particles" {
                // One particle at the anchor: centre and size, then velocity and life.
                let a = fixtures.anchor.0;
                let particle = [a[0], a[1], a[2], 0.5, 0.0, -1.0, 0.0, 0.5];
                buffer.write(0, &particle.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>())?;
            }
            storage_buffers.push((b.name.clone(), buffer));
        }

        let pipeline = library.get(&desc).ok_or_else(|| unsupported("the pipeline vanished".to_owned()))?;
        let sets = write_sets(device, pool, &pipeline.layout, &reflection, |b| {
            let binding = b.binding;
            Ok(match b.kind {
                BindingKind::UniformBuffer => DescriptorWrite::UniformBuffer {
                    binding,
                    buffer: match b.name.as_str() {
                        "FrameGlobals" if entry.pass == "depth" => &fixtures.shadow_globals,
                        "FrameGlobals" => &fixtures.camera_globals,
                        "MaterialParams" => &buffers[0],
                        "DrawData" => &fixtures.draw_data,
                        _ => &fixtures.zero_uniform,
                    },
                },
                BindingKind::ShadowSampler => DescriptorWrite::CombinedImageSampler {
                    binding,
                    image: &fixtures.shadow_map,
                    sampler: &fixtures.samplers.shadow,
                },
                BindingKind::CombinedImageSampler => {
                    let (image, sampler) = fixtures.texture(b);
                    DescriptorWrite::CombinedImageSampler { binding, image, sampler }
                }
                BindingKind::StorageImage => {
                    let output = outputs.iter().find(|o| o.name == b.name);
                    let output = output.ok_or_else(|| unsupported(format!("no image for `{}`", b.name)))?;
                    DescriptorWrite::StorageImage { binding, image: &output.image }
                }
                BindingKind::StorageBuffer => {
                    let buffer = storage_buffers.iter().find(|(name, _)| *name == b.name).map(|(_, buffer)| buffer);
                    let buffer = buffer.ok_or_else(|| unsupported(format!("no buffer for `{}`", b.name)))?;
                    DescriptorWrite::StorageBuffer { binding, buffer }
                }
            })
        })?;

        let work = match (targets, domain.as_str()) {
            (PassTargets::Compute, _) => {
                let local = reflection.local_size.unwrap_or([1, 1, 1]).map(|l| l.max(1));
                let groups = [SWEEP_SIZE.div_ceil(local[0]), SWEEP_SIZE.div_ceil(local[1]), 1];
                Work::Dispatch { desc, sets, groups, push: dispatch_constants(&reflection) }
            }
            (_, "surface") => {
                Work::Draw(Draw { pipeline: desc, sets, mesh: Some(0), vertex_count: fixtures.mesh.vertex_count })
            }
            // Six corners per billboard.
            (_, "particle") => Work::Draw(Draw { pipeline: desc, sets, mesh: None, vertex_count: 6 }),
            _ => Work::Draw(Draw { pipeline: desc, sets, mesh: None, vertex_count: 3 }),
        };
        buffers.extend(storage_buffers.into_iter().map(|(_, b)| b));
        Ok(Self { entry, domain, work, outputs, _buffers: buffers })
    }

    /// Clears the outputs, draws or dispatches, and copies every output to its read-back.
    fn record(&self, rec: &mut CommandRecorder, library: &PipelineLibrary, fixtures: &Fixtures) -> Result<()> {
        for o in &self.outputs {
            if o.written == Access::ComputeShaderWrite {
                rec.transition(&o.image, Access::Nothing, Access::TransferWrite);
                rec.copy_buffer_to_image(&fixtures.zeros, &o.image);
                rec.transition(&o.image, Access::TransferWrite, Access::ComputeShaderWrite);
            } else {
                rec.transition(&o.image, Access::Nothing, o.written);
            }
        }
        match &self.work {
            Work::Draw(draw) => {
                let written = |access| self.outputs.iter().filter(move |o| o.written == access);
                let color: Vec<_> = written(Access::ColorAttachmentWrite)
                    .map(|o| ColorAttachment { view: o.image.view(), clear: Some([0.0; 4]) })
                    .collect();
                let depth = written(Access::DepthAttachmentWrite)
                    .map(|o| DepthAttachment { view: o.image.view(), clear: Some(1.0) })
                    .next();
                let extent = vk::Extent2D { width: SWEEP_SIZE, height: SWEEP_SIZE };
                rec.begin_rendering(&RenderingDesc { extent, color: &color, depth });
                record_draws(rec, library, std::slice::from_ref(draw), |_| Some(&fixtures.mesh.buffer))?;
                rec.end_rendering();
            }
            Work::Dispatch { desc, sets, groups, push } => {
                let pipeline = library.get(desc).ok_or_else(|| RuntimeError::InvalidDescription {
                    what: "execution sweep",
                    reason: format!("pipeline for permutation {} was not created", desc.key),
                })?;
                rec.bind_pipeline(&pipeline.pipeline);
                for &(number, set) in sets {
                    rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, number, set);
                }
                if !push.is_empty() {
                    rec.push_constants(&pipeline.layout, push);
                }
                rec.dispatch(groups[0], groups[1], groups[2]);
            }
        }
        for o in &self.outputs {
            rec.transition(&o.image, o.written, Access::TransferRead);
            rec.copy_image_to_buffer(&o.image, &o.readback);
        }
        Ok(())
    }

    /// Counts the read-back outputs and records any NaN or Inf in them, and a draw that left
    /// its attachments as cleared.
    fn check(&self, report: &mut SweepReport) -> Result<()> {
        let mut drawn = false;
        for o in &self.outputs {
            let bytes = o.readback.mapped()?;
            let (values, count) = count_non_finite(bytes, o.texels);
            report.outputs += 1;
            report.float_values += values;
            let format = o.image.desc().format;
            if count > 0 {
                report.fail(self.entry, Problem::NonFinite { output: o.name.clone(), format, count, values });
            }
            let cleared = cleared_texel(format);
            drawn |= bytes.chunks_exact(cleared.len()).any(|texel| texel != cleared.as_slice());
        }
        let geometry = matches!(self.domain.as_str(), "surface" | "particle");
        if geometry && !drawn {
            report.fail(self.entry, Problem::NothingDrawn);
        }
        Ok(())
    }
}

/// The compute push constants (`dispatch`: `uvec4 size; vec4 args;`): the sweep's grid, one
/// item (one particle, say) in a row of [`SWEEP_SIZE`], and [`DISPATCH_ARGS`].
fn dispatch_constants(reflection: &Reflection) -> Vec<u8> {
    let Some(push) = &reflection.push_constants else { return Vec::new() };
    let size = [SWEEP_SIZE, SWEEP_SIZE, 1, SWEEP_SIZE];
    let mut bytes: Vec<u8> = size.iter().flat_map(|v| v.to_le_bytes()).collect();
    bytes.extend(DISPATCH_ARGS.iter().flat_map(|v| v.to_le_bytes()));
    bytes.resize(push.size as usize, 0);
    bytes
}

/// Allocates and writes one descriptor set per set number `reflection` uses, with `resolve`
/// saying what each binding points at. Like [`crate::passes::allocate_sets`], but for every
/// kind of binding, storage images and buffers included.
fn write_sets<'a>(
    device: &Device,
    pool: &mut DescriptorPool,
    layout: &PipelineLayout,
    reflection: &Reflection,
    mut resolve: impl FnMut(&BindingDesc) -> Result<DescriptorWrite<'a>>,
) -> Result<Vec<(u32, vk::DescriptorSet)>> {
    let mut numbers: Vec<u32> = reflection.bindings.iter().map(|b| b.set).collect();
    numbers.sort_unstable();
    numbers.dedup();
    let mut sets = Vec::with_capacity(numbers.len());
    for number in numbers {
        let set = pool.allocate(layout, number)?;
        let writes =
            reflection.bindings.iter().filter(|b| b.set == number).map(&mut resolve).collect::<Result<Vec<_>>>()?;
        write_descriptor_set(device, set, &writes);
        sets.push((number, set));
    }
    Ok(sets)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_and_inf_are_counted_in_f32_and_f16_but_not_unorm() {
        let floats: Vec<u8> = [1.0f32, f32::NAN, f32::INFINITY, -0.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(count_non_finite(&floats, Texels::F32), (4, 2));
        // 1.0, +Inf, NaN, the largest finite half.
        let halves: Vec<u8> = [0x3c00u16, 0x7c00, 0x7e00, 0x7bff].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(count_non_finite(&halves, Texels::F16), (4, 2));
        assert_eq!(count_non_finite(&[0xff; 16], Texels::Unorm), (0, 0));
    }

    #[test]
    fn every_storage_format_of_the_language_can_be_read_back() {
        for format in ImageFormat::ALL {
            let vk_format = storage_format(format.name()).expect("mapped");
            assert!(texel_layout(vk_format).is_some(), "{format:?}");
        }
    }

    #[test]
    fn the_cube_has_twelve_triangles_around_the_origin() {
        let mesh = cube();
        assert_eq!(mesh.vertex_count(), 36);
        assert_eq!(mesh.bounds, (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0)));
    }
}
