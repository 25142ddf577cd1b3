//! The library's PCF on the device: `includes/shadow.glsl` compiled from the include library
//! into a small compute kernel that calls `shadow_hard`, `shadow_pcf_fixed` and
//! `shadow_pcf_rotated` themselves, on a real 1024² D16 map through the runtime's shadow
//! sampler (compare LESS_OR_EQUAL, linear, white border) and its rotation texture.
//!
//! shadow.glsl only compiles in surface and particle materials, so the kernel defines
//! `DOMAIN_SURFACE` and declares the `frame` block with the two members the module reads
//! (`shadow_view_proj`, the identity here, so a world position is its own NDC: `xy = uv · 2 −
//! 1`, `z` the receiver's depth; and `shadow_params` as the runtime sets it). It does two
//! things: the lit fraction at a list of pixels (to hold the CPU mirror of [`super::pcf`]
//! against the device), and its cost, a dispatch over every texel of the map per filter (16
//! texels an invocation), timed with timestamps.

use crate::kernel::{compile_kernel, timed_dispatch, Dispatch};
use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::frame_data::{ROTATION_TEXTURE_SIZE, SHADOW_MAP_SIZE};
use downpour_runtime::scene_gpu::rotation_pixels;
use downpour_runtime::vulkan::vk;
use downpour_runtime::vulkan::{
    write_descriptor_set, Access, Buffer, BufferDesc, DescriptorBindingDesc, DescriptorKind, DescriptorPool,
    DescriptorWrite, Device, GpuTimer, Image, ImageDesc, Pipeline, PipelineLayout, Sampler, SamplerDesc, ShaderStages,
};

use super::pcf::{Occluder, Pixel, DEPTH_BIAS, RADIUS_TEXELS};
use crate::rain::KernelError;

const SOURCE: &str = r#"#version 450
#extension GL_GOOGLE_include_directive : require
#define DOMAIN_SURFACE 1
layout(local_size_x = 64) in;
layout(std140, set = 0, binding = 0) uniform Frame { mat4 shadow_view_proj; vec4 shadow_params; } frame;
layout(set = 0, binding = 1) uniform sampler2DShadow shadow_map;
layout(set = 0, binding = 2) uniform sampler2D shadow_rotation;
// Per pixel: (uv, screen pixel) in list mode.
layout(std430, set = 0, binding = 3) readonly buffer Pixels { vec4 pixels[]; };
layout(std430, set = 0, binding = 4) writeonly buffer Lit { vec4 lit[]; };
// count; mode: 0 the list, 1 hard, 2 fixed, 3 rotated over the whole map; the map's size; the
// receiver's depth.
// w: a value no lit fraction takes (−1), which the compiler cannot know.
layout(push_constant) uniform Params { uint count; uint mode; uint size; float depth; float never; } params;
#include "shadow.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) {
        return;
    }
    if (params.mode == 0u) {
        vec4 p = pixels[i];
        vec3 world = vec3(p.xy * 2.0 - 1.0, params.depth);
        lit[i] = vec4(shadow_pcf_fixed(world, 1.0), shadow_pcf_rotated(world, 1.0, p.zw), shadow_hard(world, 1.0), 0.0);
        return;
    }
    // 16 texels of a row an invocation: the dispatch's own cost per invocation, large on a CPU
    // device, is spread over them.
    float sum = 0.0;
    for (uint k = 0u; k < 16u; ++k) {
        uint t = i * 16u + k;
        uvec2 texel = uvec2(t % params.size, t / params.size);
        vec2 uv = (vec2(texel) + 0.5) / float(params.size);
        vec3 world = vec3(uv * 2.0 - 1.0, params.depth);
        sum += params.mode == 1u ? shadow_hard(world, 1.0)
             : params.mode == 2u ? shadow_pcf_fixed(world, 1.0)
             : shadow_pcf_rotated(world, 1.0, vec2(texel) + 0.5);
    }
    // Never true, but the compiler cannot know it (it could prove `sum < 0.0` false: the
    // compares are in [0, 1]): the taps are kept and the timing is theirs, not a 16 MiB write's.
    if (sum == params.never) {
        lit[0] = vec4(sum);
    }
}
"#;

/// Texels one invocation of a timing mode filters (the kernel's loop).
const TEXELS_PER_INVOCATION: u32 = 16;

/// The filters the cost is measured for, with the `mode` the kernel takes.
pub const FILTERS: [(&str, u32); 3] = [("hard", 1), ("pcf_fixed", 2), ("pcf_rotated", 3)];

/// The kernel, its layout and the two textures' samplers.
pub struct PcfKernel {
    layout: PipelineLayout,
    pipeline: Pipeline,
    frame: Buffer,
    rotation: Image,
    shadow_sampler: Sampler,
    rotation_sampler: Sampler,
    timer: Option<GpuTimer>,
}

/// The receiver's depth the kernel's world positions sit at (the CPU mirror's).
const RECEIVER_DEPTH: f32 = 0.7;

impl PcfKernel {
    pub fn new(device: &Device, includes: &IncludeLibrary) -> Result<Self, KernelError> {
        let spirv = compile_kernel(SOURCE, includes, &["shadow"]).map_err(KernelError::Shader)?;
        let binding = |binding, kind| DescriptorBindingDesc { set: 0, binding, kind, stages: ShaderStages::COMPUTE };
        let layout = PipelineLayout::new(
            device,
            &[
                binding(0, DescriptorKind::UniformBuffer),
                binding(1, DescriptorKind::CombinedImageSampler),
                binding(2, DescriptorKind::CombinedImageSampler),
                binding(3, DescriptorKind::StorageBuffer),
                binding(4, DescriptorKind::StorageBuffer),
            ],
            20,
        )?;
        let pipeline = Pipeline::compute(device, "shadow pcf", &spirv, &layout, None)?;

        // shadow_view_proj = identity; shadow_params as runtime/src/frame_data.rs sets them.
        let mut block: Vec<f32> = (0..16).map(|k| if k % 5 == 0 { 1.0 } else { 0.0 }).collect();
        let size = SHADOW_MAP_SIZE as f32;
        block.extend([1.0 / size, DEPTH_BIAS as f32, 1.0 / ROTATION_TEXTURE_SIZE as f32, RADIUS_TEXELS as f32]);
        let bytes: Vec<u8> = block.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut frame = Buffer::new(device, "pcf frame", BufferDesc::upload(bytes.len() as u64))?;
        frame.write(0, &bytes)?;

        let pixels = rotation_pixels(ROTATION_TEXTURE_SIZE);
        let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        let rotation = Image::new(
            device,
            "pcf rotation",
            ImageDesc::flat(vk::Format::R8G8B8A8_UNORM, pixels.width, pixels.height, usage),
        )?;
        upload(device, &rotation, &pixels.rgba)?;
        let rotation_sampler = Sampler::new(
            device,
            SamplerDesc { address: vk::SamplerAddressMode::REPEAT, ..SamplerDesc::nearest_clamp() },
        )?;
        let shadow_sampler = Sampler::new(device, SamplerDesc::shadow_compare())?;
        Ok(Self {
            layout,
            pipeline,
            frame,
            rotation,
            shadow_sampler,
            rotation_sampler,
            timer: GpuTimer::new(device, 1).ok(),
        })
    }

    /// The occluder's 1024² D16 map on the device.
    pub fn shadow_map(&self, device: &Device, occluder: &Occluder) -> Result<Image, KernelError> {
        let n = SHADOW_MAP_SIZE;
        let mut bytes = Vec::with_capacity((n * n * 2) as usize);
        for j in 0..i64::from(n) {
            for i in 0..i64::from(n) {
                let d = (occluder.stored(i, j) * 65535.0).round() as u16;
                bytes.extend(d.to_le_bytes());
            }
        }
        let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        let image = Image::new(device, "pcf shadow map", ImageDesc::flat(vk::Format::D16_UNORM, n, n, usage))?;
        upload(device, &image, &bytes)?;
        Ok(image)
    }

    /// One dispatch of `count` invocations in `mode`; the output and the GPU ms (None without
    /// timestamps).
    fn dispatch(
        &mut self,
        device: &Device,
        map: &Image,
        input: &[u8],
        count: u32,
        mode: u32,
    ) -> Result<(Vec<f32>, Option<f64>), KernelError> {
        let mut pixels = Buffer::new(device, "pcf pixels", BufferDesc::readback(input.len().max(16) as u64))?;
        pixels.write(0, input)?;
        // The timing modes write nothing (see the kernel): one vec4 is enough for them.
        let texels = if mode == 0 { count.max(1) } else { 1 };
        let lit = Buffer::new(device, "pcf lit", BufferDesc::readback(16 * u64::from(texels)))?;
        let mut pool = DescriptorPool::new(device, 1, 4)?;
        let set = pool.allocate(&self.layout, 0)?;
        write_descriptor_set(
            device,
            set,
            &[
                DescriptorWrite::UniformBuffer { binding: 0, buffer: &self.frame },
                DescriptorWrite::CombinedImageSampler { binding: 1, image: map, sampler: &self.shadow_sampler },
                DescriptorWrite::CombinedImageSampler {
                    binding: 2,
                    image: &self.rotation,
                    sampler: &self.rotation_sampler,
                },
                DescriptorWrite::StorageBuffer { binding: 3, buffer: &pixels },
                DescriptorWrite::StorageBuffer { binding: 4, buffer: &lit },
            ],
        );
        let push: Vec<u8> = [count, mode, SHADOW_MAP_SIZE]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .chain(RECEIVER_DEPTH.to_le_bytes())
            .chain((-1.0f32).to_le_bytes())
            .collect();
        let dispatch = Dispatch {
            label: "shadow pcf",
            pipeline: &self.pipeline,
            layout: &self.layout,
            set,
            push: &push,
            groups: count.div_ceil(64),
            after: Access::ComputeShaderRead,
        };
        let ms = timed_dispatch(device, &mut self.timer, dispatch)?;
        let floats = lit.mapped()?.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        Ok((floats, ms))
    }

    /// `shadow_pcf_fixed`, `shadow_pcf_rotated` and `shadow_hard` at each of `pixels` (their
    /// `p` in texels of `map`, their screen pixel the rotation texel's), in that order.
    pub fn lit(&mut self, device: &Device, map: &Image, pixels: &[Pixel]) -> Result<Vec<[f64; 3]>, KernelError> {
        let size = f64::from(SHADOW_MAP_SIZE);
        let side = ROTATION_TEXTURE_SIZE as usize;
        let input: Vec<u8> = pixels
            .iter()
            .flat_map(|px| {
                let screen = [(px.rotation % side) as f64 + 0.5, (px.rotation / side) as f64 + 0.5];
                [px.p[0] / size, px.p[1] / size, screen[0], screen[1]]
            })
            .flat_map(|v| (v as f32).to_le_bytes())
            .collect();
        let (out, _) = self.dispatch(device, map, &input, pixels.len() as u32, 0)?;
        Ok(out.chunks_exact(4).map(|v| [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]).collect())
    }

    /// The GPU ms of one filter over every texel of `map` (16 a row an invocation); `None` on a
    /// device without timestamps.
    pub fn ms_over_map(&mut self, device: &Device, map: &Image, mode: u32) -> Result<Option<f64>, KernelError> {
        if self.timer.is_none() {
            return Ok(None);
        }
        let count = SHADOW_MAP_SIZE * SHADOW_MAP_SIZE / TEXELS_PER_INVOCATION;
        Ok(self.dispatch(device, map, &[], count, mode)?.1)
    }
}

fn upload(device: &Device, image: &Image, bytes: &[u8]) -> Result<(), KernelError> {
    let mut staging = Buffer::new(device, "pcf upload", BufferDesc::upload(bytes.len() as u64))?;
    staging.write(0, bytes)?;
    device.submit_and_wait("pcf upload", |rec| {
        rec.transition(image, Access::Nothing, Access::TransferWrite);
        rec.copy_buffer_to_image(&staging, image);
        rec.transition(image, Access::TransferWrite, Access::ComputeShaderRead);
        Ok(())
    })?;
    Ok(())
}

/// The device against the CPU mirror, and the filters' cost.
#[derive(Clone, Debug, Default)]
pub struct GpuPcf {
    /// Pixels compared (the penumbra of every occluder).
    pub pixels: usize,
    /// The largest |device − mirror| of `shadow_pcf_fixed`, `shadow_pcf_rotated` and
    /// `shadow_hard` over them.
    pub max_fixed: f64,
    pub max_rotated: f64,
    pub max_hard: f64,
    /// Each of [`FILTERS`]: GPU ms over the 1024² map (one invocation a texel), `None` without
    /// timestamps.
    pub ms: Vec<(&'static str, Option<f64>)>,
}

/// Runs the library's filters on `device` at the penumbra of every occluder of `setup` and
/// holds them against the mirror with `library` (`POISSON_DISK_8`); then times each filter over
/// the first occluder's map, the smallest of `repeats` rounds (none for 0).
pub fn device_pcf(
    device: &Device,
    includes: &IncludeLibrary,
    setup: &super::pcf::PcfSetup,
    library: &[[f64; 2]],
    repeats: usize,
) -> Result<GpuPcf, KernelError> {
    use super::pcf::{self, receiver_reference};
    let mut kernel = PcfKernel::new(device, includes)?;
    let occluders = pcf::occluders();
    let tiles = setup.tiles(&occluders);
    let pixels = pcf::penumbra(setup, &tiles);
    let angles = pcf::rotations();
    let mut out = GpuPcf { pixels: pixels.len(), ..GpuPcf::default() };
    let mut first_map = None;
    for (k, occluder) in occluders.iter().enumerate() {
        let map = kernel.shadow_map(device, occluder)?;
        let own: Vec<Pixel> = pixels.iter().copied().filter(|p| p.occluder == k).collect();
        let lit = kernel.lit(device, &map, &own)?;
        for (px, gpu) in own.iter().zip(&lit) {
            let tile = &tiles[k];
            let cpu = [
                pcf::pcf(tile, library, [1.0, 0.0], px.p),
                pcf::pcf(tile, library, angles[px.rotation], px.p),
                tile.compare_bilinear(px.p, receiver_reference()),
            ];
            out.max_fixed = out.max_fixed.max((gpu[0] - cpu[0]).abs());
            out.max_rotated = out.max_rotated.max((gpu[1] - cpu[1]).abs());
            out.max_hard = out.max_hard.max((gpu[2] - cpu[2]).abs());
        }
        if first_map.is_none() {
            first_map = Some(map);
        }
    }
    // The filters in turn, `repeats` rounds after a warm-up one, each filter's smallest time:
    // on a shared machine the noise only ever adds.
    if let Some(map) = first_map.filter(|_| repeats > 0) {
        let mut best: Vec<Option<f64>> = vec![None; FILTERS.len()];
        for round in 0..=repeats {
            for (k, &(_, mode)) in FILTERS.iter().enumerate() {
                let ms = kernel.ms_over_map(device, &map, mode)?;
                if round > 0 {
                    best[k] = match (best[k], ms) {
                        (Some(a), Some(b)) => Some(a.min(b)),
                        (a, b) => a.or(b),
                    };
                }
            }
        }
        out.ms = FILTERS.iter().map(|f| f.0).zip(best).collect();
    }
    Ok(out)
}
