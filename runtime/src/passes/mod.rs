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
    vk, Access, Buffer, CommandRecorder, DescriptorPool, DescriptorWrite, Device, Image, Result, RuntimeError, Sampler,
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
    /// The descriptor sets for each combination of the current images of the ping-pong pairs
    /// it binds: entry `v` has pair `histories[j]` at image `(v >> j) & 1`.
    pub variants: Vec<Vec<(u32, vk::DescriptorSet)>>,
    /// The ping-pong pairs it binds, as indices into the renderer's [`Pairs`].
    pub histories: Vec<usize>,
    /// The pairs that swap after each dispatch.
    pub swaps: Vec<usize>,
    /// Dispatches in a row.
    pub repeat: u32,
    /// Invocations in x and y; the groups are these over the kernel's local size.
    pub threads: [u32; 2],
    pub local_size: [u32; 3],
    /// Bytes of the kernel's push constants (`dispatch`), 0 when it has none.
    pub push_bytes: u32,
    /// `dispatch.args` the effect gives; `(seconds, frame dt, 0, 0)` when `None`.
    pub args: Option<[f32; 4]>,
}

impl Dispatch {
    /// The `dispatch` push constants of a compute pass: `size` = (threads x, threads y, frame
    /// index, round: the index of the round of a `loop` this dispatch is in, 0 outside one),
    /// `args` = the effect's, or (seconds, frame dt, 0, 0).
    pub fn constants(&self, frame_index: u32, round: u32, time: f32, dt: f32) -> Vec<u8> {
        let size = [self.threads[0], self.threads[1], frame_index, round];
        let mut bytes: Vec<u8> = size.iter().flat_map(|v| v.to_le_bytes()).collect();
        bytes.extend(self.args.unwrap_or([time, dt, 0.0, 0.0]).iter().flat_map(|v| v.to_le_bytes()));
        bytes.resize(self.push_bytes as usize, 0);
        bytes
    }
}

/// Which image of each ping-pong pair is current; kept from frame to frame.
#[derive(Debug, Default)]
pub struct Pairs(pub Vec<std::cell::Cell<u8>>);

/// What a pass records: draws, dispatches, a copy between two graph targets, or rounds of a
/// simulation's passes (each round the body in order).
pub enum Work {
    Draw(Draw),
    Dispatch(Dispatch),
    Copy {
        from: TargetId,
        to: TargetId,
    },
    Rounds {
        count: u32,
        body: Vec<Work>,
    },
    /// The work of each face of a pass drawn into a cube (the face being rendered picks).
    Faces(Vec<Vec<Work>>),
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

/// What recording a pass's work needs beside the work: the graph (the images of copies), the
/// ping-pong pairs and the frame's clock.
pub struct Recording<'r> {
    pub library: &'r PipelineLibrary,
    pub graph: &'r FrameGraph,
    pub pairs: &'r Pairs,
    pub clock: Clock,
    /// The cube face being rendered (0 for other passes).
    pub face: u32,
    /// The round of a simulation's `loop` being recorded (0 outside one).
    pub round: u32,
}

/// Records a pass's work in order.
pub fn record_work<'b>(
    rec: &mut CommandRecorder,
    r: &Recording,
    work: &[Work],
    mesh: &impl Fn(usize) -> Option<&'b Buffer>,
) -> Result<()> {
    for w in work {
        match w {
            Work::Copy { from, to } => rec.copy_image(r.graph.require(*from)?, r.graph.require(*to)?),
            Work::Draw(draw) => record_draw(rec, r.library, draw, mesh)?,
            Work::Rounds { count, body } => {
                for round in 0..*count {
                    let r = Recording { round, ..*r };
                    record_work(rec, &r, body, mesh)?;
                }
            }
            Work::Dispatch(d) => record_dispatch(rec, r, d)?,
            Work::Faces(faces) => {
                if let Some(work) = faces.get(r.face as usize) {
                    record_work(rec, r, work, mesh)?;
                }
            }
        }
    }
    Ok(())
}

fn record_dispatch(rec: &mut CommandRecorder, r: &Recording, d: &Dispatch) -> Result<()> {
    let pipeline = pipeline_of(r.library, &d.pipeline)?;
    let groups = [d.threads[0].div_ceil(d.local_size[0].max(1)), d.threads[1].div_ceil(d.local_size[1].max(1))];
    let parity = |i: usize| r.pairs.0.get(i).map_or(0, std::cell::Cell::get);
    rec.bind_pipeline(&pipeline.pipeline);
    if d.push_bytes > 0 {
        rec.push_constants(&pipeline.layout, &d.constants(r.clock.frame_index, r.round, r.clock.time, r.clock.dt));
    }
    for _ in 0..d.repeat {
        let variant: usize = d.histories.iter().enumerate().map(|(j, &h)| usize::from(parity(h)) << j).sum();
        let sets = d.variants.get(variant).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "dispatch",
            reason: format!("no descriptor sets for ping-pong variant {variant}"),
        })?;
        for &(number, set) in sets {
            rec.bind_descriptor_set(&pipeline.pipeline, &pipeline.layout, number, set);
        }
        if groups[0] > 0 && groups[1] > 0 {
            rec.dispatch(groups[0], groups[1], 1);
        }
        // The next dispatch (of this pass, or the next in its round) reads what this one wrote.
        rec.memory_barrier(Access::ComputeShaderWrite, Access::ComputeShaderWrite);
        for &s in &d.swaps {
            if let Some(p) = r.pairs.0.get(s) {
                p.set(1 - p.get());
            }
        }
    }
    Ok(())
}
