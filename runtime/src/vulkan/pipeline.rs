//! Graphics and compute pipelines created from SPIR-V words.
//!
//! Graphics pipelines use dynamic rendering (Vulkan 1.3), so they name their attachment
//! formats instead of a render pass, and take viewport and scissor as dynamic state so one
//! pipeline serves every target size. The fixed-function part is a [`GraphicsState`] value
//! (`Clone + Hash + Eq`), so a pipeline cache can be keyed by it plus the shader's permutation
//! key. Shader modules live only for the duration of pipeline creation.

use std::sync::Arc;

use ash::vk;

use super::deferred::Retired;
use super::descriptor::PipelineLayout;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};
use super::pipeline_cache::PipelineCache;

const SPIRV_MAGIC: u32 = 0x0723_0203;

/// How a colour target combines the fragment's output with what is there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BlendMode {
    Replace,
    /// `src * a + dst * (1 - a)`: transparent surfaces.
    Alpha,
    /// `src * a + dst`: light added over what is there, in any order.
    Additive,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ColorTargetState {
    pub format: vk::Format,
    pub blend: BlendMode,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DepthState {
    pub format: vk::Format,
    pub compare: vk::CompareOp,
    pub write: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VertexAttribute {
    pub location: u32,
    pub format: vk::Format,
    pub offset: u32,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct VertexBufferLayout {
    pub stride: u32,
    pub per_instance: bool,
    pub attributes: Vec<VertexAttribute>,
}

/// The fixed-function state of a graphics pipeline.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct GraphicsState {
    pub color_targets: Vec<ColorTargetState>,
    pub depth: Option<DepthState>,
    pub topology: vk::PrimitiveTopology,
    pub cull: vk::CullModeFlags,
    pub vertex_buffers: Vec<VertexBufferLayout>,
}

impl GraphicsState {
    /// One opaque colour target, no depth, no vertex buffers (vertices from `gl_VertexIndex`),
    /// no culling: the shape of fullscreen and post-processing passes.
    pub fn fullscreen(format: vk::Format) -> Self {
        Self {
            color_targets: vec![ColorTargetState { format, blend: BlendMode::Replace }],
            depth: None,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            cull: vk::CullModeFlags::NONE,
            vertex_buffers: Vec::new(),
        }
    }
}

/// SPIR-V for the two stages of a graphics pipeline; entry points are `main`.
#[derive(Clone, Copy, Debug)]
pub struct GraphicsShaders<'a> {
    pub name: &'a str,
    pub vertex: &'a [u32],
    pub fragment: &'a [u32],
}

/// A graphics or compute pipeline; dropping it retires it.
pub struct Pipeline {
    shared: Arc<DeviceShared>,
    raw: vk::Pipeline,
    bind_point: vk::PipelineBindPoint,
}

impl Pipeline {
    pub fn graphics(
        device: &Device,
        shaders: GraphicsShaders,
        layout: &PipelineLayout,
        state: &GraphicsState,
        cache: Option<&PipelineCache>,
    ) -> Result<Self> {
        let shared = &device.shared;
        let vertex = ShaderModule::new(shared, shaders.name, shaders.vertex)?;
        let fragment = ShaderModule::new(shared, shaders.name, shaders.fragment)?;
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(vertex.raw)
                .name(c"main"),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fragment.raw)
                .name(c"main"),
        ];

        let (bindings, attributes) = vertex_input(&state.vertex_buffers);
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&bindings)
            .vertex_attribute_descriptions(&attributes);
        let input_assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(state.topology);
        let viewport = vk::PipelineViewportStateCreateInfo::default().viewport_count(1).scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(state.cull)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample =
            vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = state.depth.unwrap_or(DepthState {
            format: vk::Format::UNDEFINED,
            compare: vk::CompareOp::ALWAYS,
            write: false,
        });
        let depth_stencil = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(state.depth.is_some())
            .depth_write_enable(depth.write)
            .depth_compare_op(depth.compare);
        let blend_attachments: Vec<_> = state.color_targets.iter().map(|t| blend_attachment(t.blend)).collect();
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let color_formats: Vec<_> = state.color_targets.iter().map(|t| t.format).collect();
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&color_formats)
            .depth_attachment_format(depth.format);

        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&input_assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth_stencil)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout.raw())
            .push_next(&mut rendering);
        let cache = cache.map_or(vk::PipelineCache::null(), PipelineCache::raw);
        // SAFETY: all referenced state lives until the call returns; the modules are valid.
        let created = unsafe { shared.raw.create_graphics_pipelines(cache, &[info], None) };
        let raw = first_pipeline(created, "vkCreateGraphicsPipelines")?;
        Ok(Self { shared: Arc::clone(shared), raw, bind_point: vk::PipelineBindPoint::GRAPHICS })
    }

    pub fn compute(
        device: &Device,
        name: &str,
        spirv: &[u32],
        layout: &PipelineLayout,
        cache: Option<&PipelineCache>,
    ) -> Result<Self> {
        let shared = &device.shared;
        let module = ShaderModule::new(shared, name, spirv)?;
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module.raw)
            .name(c"main");
        let info = vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout.raw());
        let cache = cache.map_or(vk::PipelineCache::null(), PipelineCache::raw);
        // SAFETY: as for graphics pipelines.
        let created = unsafe { shared.raw.create_compute_pipelines(cache, &[info], None) };
        let raw = first_pipeline(created, "vkCreateComputePipelines")?;
        Ok(Self { shared: Arc::clone(shared), raw, bind_point: vk::PipelineBindPoint::COMPUTE })
    }

    pub fn raw(&self) -> vk::Pipeline {
        self.raw
    }

    pub fn bind_point(&self) -> vk::PipelineBindPoint {
        self.bind_point
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        self.shared.retire(Retired::Pipeline(self.raw));
    }
}

fn first_pipeline(
    created: std::result::Result<Vec<vk::Pipeline>, (Vec<vk::Pipeline>, vk::Result)>,
    call: &'static str,
) -> Result<vk::Pipeline> {
    match created {
        Ok(pipelines) => {
            pipelines.first().copied().ok_or(RuntimeError::Vulkan { call, result: vk::Result::ERROR_UNKNOWN })
        }
        // With one create info, a failure creates no pipeline, so nothing leaks here.
        Err((_, result)) => Err(vk_error(call)(result)),
    }
}

fn blend_attachment(mode: BlendMode) -> vk::PipelineColorBlendAttachmentState {
    let base = vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA);
    let (src, dst) = match mode {
        BlendMode::Replace => return base,
        BlendMode::Alpha => (vk::BlendFactor::SRC_ALPHA, vk::BlendFactor::ONE_MINUS_SRC_ALPHA),
        BlendMode::Additive => (vk::BlendFactor::SRC_ALPHA, vk::BlendFactor::ONE),
    };
    base.blend_enable(true)
        .src_color_blend_factor(src)
        .dst_color_blend_factor(dst)
        .color_blend_op(vk::BlendOp::ADD)
        .src_alpha_blend_factor(vk::BlendFactor::ONE)
        .dst_alpha_blend_factor(vk::BlendFactor::ONE_MINUS_SRC_ALPHA)
        .alpha_blend_op(vk::BlendOp::ADD)
}

fn vertex_input(
    buffers: &[VertexBufferLayout],
) -> (Vec<vk::VertexInputBindingDescription>, Vec<vk::VertexInputAttributeDescription>) {
    let bindings = buffers
        .iter()
        .enumerate()
        .map(|(binding, b)| vk::VertexInputBindingDescription {
            binding: binding as u32,
            stride: b.stride,
            input_rate: if b.per_instance { vk::VertexInputRate::INSTANCE } else { vk::VertexInputRate::VERTEX },
        })
        .collect();
    let attributes = buffers
        .iter()
        .enumerate()
        .flat_map(|(binding, b)| {
            b.attributes.iter().map(move |a| vk::VertexInputAttributeDescription {
                location: a.location,
                binding: binding as u32,
                format: a.format,
                offset: a.offset,
            })
        })
        .collect();
    (bindings, attributes)
}

/// A shader module that exists only while pipelines are created from it.
struct ShaderModule<'a> {
    shared: &'a DeviceShared,
    raw: vk::ShaderModule,
}

impl<'a> ShaderModule<'a> {
    fn new(shared: &'a DeviceShared, name: &str, words: &[u32]) -> Result<Self> {
        check_spirv(name, words)?;
        let info = vk::ShaderModuleCreateInfo::default().code(words);
        // SAFETY: the words start with the SPIR-V header (checked above).
        let raw = unsafe { shared.raw.create_shader_module(&info, None) }.map_err(vk_error("vkCreateShaderModule"))?;
        Ok(Self { shared, raw })
    }
}

impl Drop for ShaderModule<'_> {
    fn drop(&mut self) {
        // SAFETY: pipelines keep what they need from the module; destroying it right after
        // pipeline creation is explicitly allowed, and no command buffer ever references it.
        unsafe { self.shared.raw.destroy_shader_module(self.raw, None) };
    }
}

fn check_spirv(name: &str, words: &[u32]) -> Result<()> {
    let reason = match words {
        [] => "no words",
        [magic, ..] if *magic != SPIRV_MAGIC => "does not start with the SPIR-V magic number",
        _ if words.len() < 5 => "shorter than the 5-word SPIR-V header",
        _ => return Ok(()),
    };
    Err(RuntimeError::InvalidSpirv { name: name.to_owned(), reason: reason.to_owned() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spirv_header_is_checked() {
        assert!(check_spirv("x", &[]).is_err());
        let err = check_spirv("broken", &[0xdead_beef, 0, 0, 0, 0]).unwrap_err();
        assert!(err.to_string().contains("broken"), "{err}");
        assert!(check_spirv("x", &[SPIRV_MAGIC, 0x0001_0500, 0, 1, 0]).is_ok());
    }
}
