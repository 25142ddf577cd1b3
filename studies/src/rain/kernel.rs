//! The drop update on the GPU: `includes/particles.glsl` compiled from the include library
//! into a small compute kernel (one invocation per drop, all its steps in one dispatch), on
//! the runtime's raw Vulkan layer.
//!
//! The kernel includes the library's module through the same glslang include callback the
//! material compiler uses ([`downpour_dsl::compile::compile_glsl`]), so a study of the update
//! measures the text `rain_simulate` runs, not a copy. Each drop starts at rest at the origin
//! with its own terminal velocity, drag rate, step and step count, and takes either the
//! library's update (`particle_drag_offset`, then `particle_drag_velocity`) or explicit Euler,
//! written here as the comparison. [`FallKernel::trajectories`] reads every step's state back
//! (the error study); [`FallKernel::ns_per_update`] keeps only the last and times the dispatch
//! with timestamps (the cost).

use crate::kernel::{compile_kernel, timed_dispatch, two_buffer_layout, Dispatch};
use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::Diagnostics;
use downpour_runtime::vulkan::{
    write_descriptor_set, Access, Buffer, BufferDesc, DescriptorPool, DescriptorWrite, Device, GpuTimer, Pipeline,
    PipelineLayout, RuntimeError,
};

use super::fall::{median, FallCase, FallMethod, Trajectory};

/// Invocations per workgroup.
const GROUP: u32 = 64;

/// The kernel's source: the library's `particles` module through `#include`.
const SOURCE: &str = r#"#version 450
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;
#include "particles.glsl"

// Per drop: (terminal.xyz, k), (dt, steps, method, 0); method 0 is the library's update,
// 1 explicit Euler. From rest at the origin.
layout(std430, set = 0, binding = 0) readonly buffer Cases { vec4 cases[]; };
// Per drop and step (record = 1) or per drop (record = 0): (x, 0), (v, 0).
layout(std430, set = 0, binding = 1) writeonly buffer States { vec4 states[]; };
layout(push_constant) uniform Params { uint count; uint stride; uint record; uint pad; } params;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) {
        return;
    }
    vec4 a = cases[2u * i];
    vec4 b = cases[2u * i + 1u];
    vec3 terminal = a.xyz;
    float k = a.w;
    float dt = b.x;
    uint steps = uint(b.y);
    bool library = b.z < 0.5;
    vec3 x = vec3(0.0);
    vec3 v = vec3(0.0);
    for (uint n = 0u; n < steps; ++n) {
        if (library) {
            x += particle_drag_offset(v, terminal, k, dt);
            v = particle_drag_velocity(v, terminal, k, dt);
        } else {
            x += v * dt;
            v += k * (terminal - v) * dt;
        }
        if (params.record != 0u) {
            uint o = 2u * (i * params.stride + n);
            states[o] = vec4(x, 0.0);
            states[o + 1u] = vec4(v, 0.0);
        }
    }
    if (params.record == 0u) {
        states[2u * i] = vec4(x, 0.0);
        states[2u * i + 1u] = vec4(v, 0.0);
    }
}
"#;

/// Why the kernel could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum KernelError {
    #[error("compiling the drop kernel against the include library:\n{0}")]
    Shader(Diagnostics),
    #[error("the drop kernel takes only the library's update and explicit Euler, not {0}")]
    Method(&'static str),
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
}

/// The compiled kernel and its layout.
pub struct FallKernel {
    layout: PipelineLayout,
    pipeline: Pipeline,
    /// `None` on a device without timestamps: [`Self::ns_per_update`] then reports nothing.
    timer: Option<GpuTimer>,
}

fn method_code(method: FallMethod) -> Result<f32, KernelError> {
    match method {
        FallMethod::Exact => Ok(0.0),
        FallMethod::Euler => Ok(1.0),
        other => Err(KernelError::Method(other.name())),
    }
}

impl FallKernel {
    /// Compiles the kernel against `includes` (the library's `includes/` folder, loaded).
    pub fn new(device: &Device, includes: &IncludeLibrary) -> Result<Self, KernelError> {
        let spirv = compile_kernel(SOURCE, includes, &["particles"]).map_err(KernelError::Shader)?;
        let layout = two_buffer_layout(device, 16)?;
        let pipeline = Pipeline::compute(device, "drop fall", &spirv, &layout, None)?;
        Ok(Self { layout, pipeline, timer: GpuTimer::new(device, 1).ok() })
    }

    /// Runs `drops` (case, method) in one dispatch; returns the states buffer and the GPU
    /// milliseconds (0 without timestamps).
    fn dispatch(
        &mut self,
        device: &Device,
        drops: &[(FallCase, FallMethod)],
        record: bool,
    ) -> Result<(Vec<f32>, f64), KernelError> {
        let count = u32::try_from(drops.len()).map_err(|_| RuntimeError::InvalidDescription {
            what: "drop kernel",
            reason: format!("{} drops do not fit one dispatch", drops.len()),
        })?;
        let stride = drops.iter().map(|(c, _)| c.steps).max().unwrap_or(0).max(1);
        let mut input = Vec::with_capacity(drops.len() * 32);
        for (case, method) in drops {
            let t = case.terminal;
            let values = [t[0] as f32, t[1] as f32, t[2] as f32, case.k as f32];
            let more = [case.dt as f32, case.steps as f32, method_code(*method)?, 0.0];
            input.extend(values.iter().chain(&more).flat_map(|v| v.to_le_bytes()));
        }
        let states_per_drop = if record { u64::from(stride) } else { 1 };
        let state_bytes = u64::from(count.max(1)) * states_per_drop * 32;
        let mut cases = Buffer::new(device, "drop cases", BufferDesc::readback(input.len().max(32) as u64))?;
        cases.write(0, &input)?;
        let states = Buffer::new(device, "drop states", BufferDesc::readback(state_bytes))?;
        let mut pool = DescriptorPool::new(device, 1, 2)?;
        let set = pool.allocate(&self.layout, 0)?;
        write_descriptor_set(
            device,
            set,
            &[
                DescriptorWrite::StorageBuffer { binding: 0, buffer: &cases },
                DescriptorWrite::StorageBuffer { binding: 1, buffer: &states },
            ],
        );
        let push: Vec<u8> = [count, stride, u32::from(record), 0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let dispatch = Dispatch {
            label: "drop fall",
            pipeline: &self.pipeline,
            layout: &self.layout,
            set,
            push: &push,
            groups: count.div_ceil(GROUP),
            after: Access::ComputeShaderWrite,
        };
        let ms = timed_dispatch(device, &mut self.timer, dispatch)?.unwrap_or(0.0);
        let floats = states.mapped()?.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        Ok((floats, ms))
    }

    /// The library's update, in f32 on the GPU, for each case: its state after every step.
    pub fn trajectories(&mut self, device: &Device, cases: &[FallCase]) -> Result<Vec<Trajectory>, KernelError> {
        let drops: Vec<(FallCase, FallMethod)> = cases.iter().map(|c| (*c, FallMethod::Exact)).collect();
        let (floats, _) = self.dispatch(device, &drops, true)?;
        let stride = cases.iter().map(|c| c.steps).max().unwrap_or(0).max(1) as usize;
        let vec3 = |o: usize| [0, 1, 2].map(|c| f64::from(floats[o + c]));
        Ok(cases
            .iter()
            .enumerate()
            .map(|(i, case)| {
                let mut t = Trajectory::default();
                for n in 0..case.steps as usize {
                    let o = 8 * (i * stride + n);
                    t.positions.push(vec3(o));
                    t.velocities.push(vec3(o + 4));
                }
                t
            })
            .collect())
    }

    /// GPU cost of one drop-update of `method` (the library's or explicit Euler), nanoseconds:
    /// `drops` drops with the library's spread of drag rates (k = 1.2/s over 0.6 to 1.4),
    /// `steps` steps at 60 fps in registers per invocation, timestamps around the dispatch, the
    /// median of `repeats` (after one warm-up). `None` on a device without timestamps.
    pub fn ns_per_update(
        &mut self,
        device: &Device,
        method: FallMethod,
        drops: u32,
        steps: u32,
        repeats: u32,
    ) -> Result<Option<f64>, KernelError> {
        method_code(method)?;
        if self.timer.is_none() {
            return Ok(None);
        }
        let cases: Vec<(FallCase, FallMethod)> = (0..drops)
            .map(|i| {
                let k = 1.2 / (0.6 + 0.8 * (f64::from(i) + 0.5) / f64::from(drops.max(1)));
                (FallCase::linear(k, [1.5, 0.0, 0.3], 1.0 / 60.0, steps), method)
            })
            .collect();
        self.dispatch(device, &cases, false)?;
        let mut samples = Vec::new();
        for _ in 0..repeats.max(1) {
            let (_, ms) = self.dispatch(device, &cases, false)?;
            samples.push(ms * 1e6 / (f64::from(drops.max(1)) * f64::from(steps.max(1))));
        }
        Ok(Some(median(samples)))
    }
}
