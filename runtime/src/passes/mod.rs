//! The generic pass kinds effect files are made of, on top of the frame graph: [`scene`]
//! (draw the objects' permutations of one material pass from one view) and fullscreen passes
//! (one material over its inputs, set up by the renderer with the helpers here). No effect's
//! logic lives here: which passes a frame has, what they read and write and which material
//! each binds come from the effect files.
//!
//! Every kind binds resources the same way: a permutation's reflection lists its bindings by
//! set and name, and [`allocate_sets`] asks the caller what to bind for each one. A [`Draw`] is
//! a pipeline, its descriptor sets and what to draw; recording is the same for every kind.

pub mod scene;

use downpour_dsl::layout::{BindingDesc, Reflection};

use crate::shaders::{MaterialPipeline, PipelineDesc, PipelineLibrary};
use crate::vulkan::{
    vk, Buffer, CommandRecorder, DescriptorPool, DescriptorWrite, Device, Image, Result, RuntimeError, Sampler,
};

/// What one binding is bound to.
pub enum Bound<'a> {
    Uniform(&'a Buffer),
    Texture(&'a Image, &'a Sampler),
}

/// Allocates and writes one descriptor set per set number that `reflection` uses, asking
/// `resolve` for each binding. Returns `(set number, set)` in set order.
pub fn allocate_sets<'a, E: From<RuntimeError>>(
    device: &Device,
    pool: &mut DescriptorPool,
    pipeline: &MaterialPipeline,
    reflection: &Reflection,
    mut resolve: impl FnMut(&BindingDesc) -> Result<Bound<'a>, E>,
) -> Result<Vec<(u32, vk::DescriptorSet)>, E> {
    let mut numbers: Vec<u32> = reflection.bindings.iter().map(|b| b.set).collect();
    numbers.sort_unstable();
    numbers.dedup();
    let mut sets = Vec::with_capacity(numbers.len());
    for number in numbers {
        let set = pool.allocate(&pipeline.layout, number)?;
        let mut bound = Vec::new();
        for b in reflection.bindings.iter().filter(|b| b.set == number) {
            bound.push((b.binding, resolve(b)?));
        }
        let writes: Vec<DescriptorWrite> = bound
            .iter()
            .map(|(binding, r)| match *r {
                Bound::Uniform(buffer) => DescriptorWrite::UniformBuffer { binding: *binding, buffer },
                Bound::Texture(image, sampler) => {
                    DescriptorWrite::CombinedImageSampler { binding: *binding, image, sampler }
                }
            })
            .collect();
        crate::vulkan::write_descriptor_set(device, set, &writes);
        sets.push((number, set));
    }
    Ok(sets)
}

/// One draw call, ready to record.
pub struct Draw {
    pub pipeline: PipelineDesc,
    pub sets: Vec<(u32, vk::DescriptorSet)>,
    /// Index into the renderer's meshes; `None` draws a fullscreen triangle.
    pub mesh: Option<usize>,
    pub vertex_count: u32,
}

/// Records `draws`, with `mesh` giving the vertex buffer of a draw's mesh.
pub fn record_draws<'b>(
    rec: &mut CommandRecorder,
    library: &PipelineLibrary,
    draws: &[Draw],
    mesh: impl Fn(usize) -> Option<&'b Buffer>,
) -> Result<()> {
    for draw in draws {
        let pipeline = library.get(&draw.pipeline).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "draw",
            reason: format!("pipeline for permutation {} was not created", draw.pipeline.key),
        })?;
        rec.bind_pipeline(&pipeline.pipeline);
        for &(number, set) in &draw.sets {
            rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, number, set);
        }
        if let Some(buffer) = draw.mesh.and_then(&mesh) {
            rec.bind_vertex_buffer(0, buffer);
        }
        rec.draw(draw.vertex_count, 1);
    }
    Ok(())
}
