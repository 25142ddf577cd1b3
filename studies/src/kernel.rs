//! What the studies' compute kernels share: compiling a kernel against the include library, so
//! a study measures the library's own text through the material compiler's include callback
//! ([`downpour_dsl::compile::compile_glsl`]), and one dispatch bracketed by timestamps.

use downpour_dsl::codegen::Included;
use downpour_dsl::compile::compile_glsl;
use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::material::Stage;
use downpour_dsl::Diagnostics;
use downpour_runtime::vulkan::{
    vk, Access, DescriptorBindingDesc, DescriptorKind, Device, GpuTimer, Pipeline, PipelineLayout, RuntimeError,
    ShaderStages,
};

/// `source` (a compute shader that `#include`s library modules) compiled to SPIR-V, with the
/// modules `roots` reach available to its includes.
pub fn compile_kernel(source: &str, includes: &IncludeLibrary, roots: &[&str]) -> Result<Vec<u32>, Diagnostics> {
    let roots: Vec<String> = roots.iter().map(|r| (*r).to_owned()).collect();
    let modules: Vec<Included> = includes
        .closure(&roots)
        .iter()
        .filter_map(|name| includes.get(name))
        .map(|m| Included { name: m.name.clone(), text: m.file.text.clone(), functions_kept: 0, functions_total: 0 })
        .collect();
    compile_glsl(source, Stage::Compute, includes, &modules, &[])
}

/// The layout every study kernel has: storage buffers at set 0, bindings 0 (inputs) and 1
/// (outputs), and `push_bytes` of push constants.
pub fn two_buffer_layout(device: &Device, push_bytes: u32) -> Result<PipelineLayout, RuntimeError> {
    let binding = |binding| DescriptorBindingDesc {
        set: 0,
        binding,
        kind: DescriptorKind::StorageBuffer,
        stages: ShaderStages::COMPUTE,
    };
    PipelineLayout::new(device, &[binding(0), binding(1)], push_bytes)
}

/// One dispatch of a study kernel.
pub struct Dispatch<'a> {
    /// Names the submission and the timestamp pair.
    pub label: &'static str,
    pub pipeline: &'a Pipeline,
    pub layout: &'a PipelineLayout,
    pub set: vk::DescriptorSet,
    pub push: &'a [u8],
    /// Workgroups along x.
    pub groups: u32,
    /// What the host did to the kernel's inputs before it: the barrier into the dispatch.
    pub after: Access,
}

/// Runs `dispatch` and waits for it, the host able to read what it wrote; the GPU milliseconds
/// between its timestamps, `None` where `timer` is `None` (a device without timestamps).
pub fn timed_dispatch(
    device: &Device,
    timer: &mut Option<GpuTimer>,
    dispatch: Dispatch<'_>,
) -> Result<Option<f64>, RuntimeError> {
    let Dispatch { label, pipeline, layout, set, push, groups, after } = dispatch;
    let mut t = timer.take();
    let submitted = device.submit_and_wait(label, |rec| {
        rec.memory_barrier(Access::HostWrite, after);
        if let Some(t) = t.as_mut() {
            t.reset(rec);
            t.begin(rec, label)?;
        }
        rec.bind_pipeline(pipeline);
        rec.bind_descriptor_set(pipeline, layout, 0, set);
        rec.push_constants(layout, push);
        rec.dispatch(groups, 1, 1);
        if let Some(t) = t.as_mut() {
            t.end(rec, label)?;
        }
        rec.memory_barrier(Access::ComputeShaderWrite, Access::HostRead);
        Ok(())
    });
    *timer = t;
    submitted?;
    Ok(match timer {
        Some(t) => t.read()?.first().map(|t| t.milliseconds),
        None => None,
    })
}
