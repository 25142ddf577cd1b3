//! The generic pass kinds effect files are made of, on top of the frame graph: [`scene`]
//! (draw the objects' permutations of one material pass from one view), fullscreen passes
//! (one material over its inputs), compute passes (one compute material dispatched over a
//! size), particle passes (a quad per element of a storage buffer) and copies, set up by the
//! renderer with the helpers here. No effect's
//! logic lives here: which passes a frame has, what they read and write and which material
//! each binds come from the effect files.
//!
//! Every kind binds resources the same way: a permutation's reflection lists its bindings by
//! set and name, and [`allocate_sets`] asks the caller what to bind for each one. A [`Work`] is
//! a pipeline, its descriptor sets and what to draw or dispatch; recording is the same for
//! every kind.

pub mod scene;

use downpour_dsl::layout::{BindingDesc, Reflection};

use crate::graph::{FrameGraph, TargetId};
use crate::shaders::{MaterialPipeline, PipelineDesc, PipelineLibrary};
use crate::vulkan::{
    vk, Buffer, CommandRecorder, DescriptorPool, DescriptorWrite, Device, Image, Result, RuntimeError, Sampler,
};

/// What one binding is bound to.
pub enum Bound<'a> {
    Uniform(&'a Buffer),
    Texture(&'a Image, &'a Sampler),
    Storage(&'a Buffer),
    StorageImage(&'a Image),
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
                Bound::Storage(buffer) => DescriptorWrite::StorageBuffer { binding: *binding, buffer },
                Bound::StorageImage(image) => DescriptorWrite::StorageImage { binding: *binding, image },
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

/// One compute dispatch, ready to record.
pub struct Dispatch {
    pub pipeline: PipelineDesc,
    pub sets: Vec<(u32, vk::DescriptorSet)>,
    /// Invocations in x and y; the groups are these over the kernel's local size.
    pub threads: [u32; 2],
    pub local_size: [u32; 3],
    /// Bytes of the kernel's push constants (`dispatch`), 0 when it has none.
    pub push_bytes: u32,
}

impl Dispatch {
    /// The `dispatch` push constants of a compute pass: `size` = (threads x, threads y, frame
    /// index, 0), `args` = (seconds, frame dt, 0, 0).
    pub fn constants(&self, frame_index: u32, time: f32, dt: f32) -> Vec<u8> {
        let size = [self.threads[0], self.threads[1], frame_index, 0];
        let mut bytes: Vec<u8> = size.iter().flat_map(|v| v.to_le_bytes()).collect();
        bytes.extend([time, dt, 0.0, 0.0].iter().flat_map(|v| v.to_le_bytes()));
        bytes.resize(self.push_bytes as usize, 0);
        bytes
    }
}

/// What a pass records: draws, dispatches or a copy between two graph targets.
pub enum Work {
    Draw(Draw),
    Dispatch(Dispatch),
    Copy { from: TargetId, to: TargetId },
}

/// The frame's clock, for the push constants of dispatches.
#[derive(Clone, Copy, Debug)]
pub struct Clock {
    pub frame_index: u32,
    pub time: f32,
    pub dt: f32,
}

/// Records `draws`, with `mesh` giving the vertex buffer of a draw's mesh.
pub fn record_draws<'b>(
    rec: &mut CommandRecorder,
    library: &PipelineLibrary,
    draws: &[Draw],
    mesh: impl Fn(usize) -> Option<&'b Buffer>,
) -> Result<()> {
    for draw in draws {
        record_draw(rec, library, draw, &mesh)?;
    }
    Ok(())
}

fn pipeline_of<'l>(library: &'l PipelineLibrary, desc: &PipelineDesc) -> Result<&'l MaterialPipeline> {
    library.get(desc).ok_or_else(|| RuntimeError::InvalidDescription {
        what: "pass",
        reason: format!("pipeline for permutation {} was not created", desc.key),
    })
}

fn record_draw<'b>(
    rec: &mut CommandRecorder,
    library: &PipelineLibrary,
    draw: &Draw,
    mesh: &impl Fn(usize) -> Option<&'b Buffer>,
) -> Result<()> {
    let pipeline = pipeline_of(library, &draw.pipeline)?;
    rec.bind_pipeline(&pipeline.pipeline);
    for &(number, set) in &draw.sets {
        rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, number, set);
    }
    if let Some(buffer) = draw.mesh.and_then(mesh) {
        rec.bind_vertex_buffer(0, buffer);
    }
    if draw.vertex_count > 0 {
        rec.draw(draw.vertex_count, 1);
    }
    Ok(())
}

/// Records a pass's work in order; `graph` gives the images of copies.
pub fn record_work<'b>(
    rec: &mut CommandRecorder,
    library: &PipelineLibrary,
    graph: &FrameGraph,
    work: &[Work],
    clock: Clock,
    mesh: impl Fn(usize) -> Option<&'b Buffer>,
) -> Result<()> {
    for w in work {
        match w {
            Work::Copy { from, to } => rec.copy_image(graph.require(*from)?, graph.require(*to)?),
            Work::Draw(draw) => record_draw(rec, library, draw, &mesh)?,
            Work::Dispatch(d) => {
                let pipeline = pipeline_of(library, &d.pipeline)?;
                rec.bind_pipeline(&pipeline.pipeline);
                for &(number, set) in &d.sets {
                    rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, number, set);
                }
                if d.push_bytes > 0 {
                    rec.push_constants(&pipeline.layout, &d.constants(clock.frame_index, clock.time, clock.dt));
                }
                let groups =
                    [d.threads[0].div_ceil(d.local_size[0].max(1)), d.threads[1].div_ceil(d.local_size[1].max(1))];
                if groups[0] > 0 && groups[1] > 0 {
                    rec.dispatch(groups[0], groups[1], 1);
                }
            }
        }
    }
    Ok(())
}
