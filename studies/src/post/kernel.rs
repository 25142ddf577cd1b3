//! The library's scalar post and shading functions on the GPU: `includes/hdr.glsl`'s
//! `tonemap_spline_curve` and `includes/fresnel.glsl`'s `fresnel_schlick` and
//! `fresnel_power_term`, compiled from the include library into a small compute kernel (one
//! invocation per input), beside the curves they approximate written here (the exposure curve,
//! the exact dielectric Fresnel equations) and a baseline that returns its input.
//!
//! [`ScalarKernel::values`] evaluates a function once per input (the tests hold the CPU mirrors
//! to it); [`ScalarKernel::ns_per_eval`] chains `iterations` evaluations per invocation, each
//! input made from the last output so none can be skipped, times the dispatch with timestamps,
//! and subtracts the baseline's chain: the function's own cost, not the loop's. Timing the
//! baseline against itself ([`Function::Baseline`]) gives the measurement's resolution.

use crate::kernel::{compile_kernel, timed_dispatch, two_buffer_layout, Dispatch};
use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::vulkan::{
    write_descriptor_set, Access, Buffer, BufferDesc, DescriptorPool, DescriptorWrite, Device, GpuTimer, Pipeline,
    PipelineLayout, RuntimeError,
};

use crate::rain::KernelError;

/// Invocations per workgroup.
const GROUP: u32 = 64;

/// The kernel's source; `FUNCTION` is set per pipeline.
const SOURCE: &str = r#"
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;
// As the generated prelude of every material defines them (`dsl/src/codegen.rs`).
vec3 dp_sanitize(vec3 c) {
    bvec3 bad = bvec3(isnan(c.x) || isinf(c.x), isnan(c.y) || isinf(c.y), isnan(c.z) || isinf(c.z));
    return max(mix(c, vec3(0.0), bad), vec3(0.0));
}
float dp_sanitize(float x) { return (isnan(x) || isinf(x)) ? 0.0 : x; }
#include "hdr.glsl"
#include "fresnel.glsl"

layout(std430, set = 0, binding = 0) readonly buffer Inputs { float inputs[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Outputs { float outputs[]; };
// args: tone map (k, norm), Fresnel (f0 or eta, power, bias, scale).
layout(push_constant) uniform Params { uint count; uint iterations; float range; uint pad; vec4 px; vec4 py; vec4 args; } params;

// The exact Fresnel reflectance of a dielectric for unpolarised light (eta > 1, from the
// thinner medium): 0.5 ((g - c) / (g + c))^2 (1 + ((c (g + c) - 1) / (c (g - c) + 1))^2).
float fresnel_exact(float c, float eta) {
    float g = sqrt(eta * eta - 1.0 + c * c);
    float a = (g - c) / (g + c);
    float b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
}

float evaluate(float x) {
#if FUNCTION == 0
    return x;
#elif FUNCTION == 1
    return tonemap_spline_curve(x, params.px, params.py);
#elif FUNCTION == 2
    return (1.0 - exp(-params.args.x * x)) * params.args.y;
#elif FUNCTION == 3
    return fresnel_schlick(x, params.args.x);
#elif FUNCTION == 4
    vec3 v = vec3(sqrt(max(1.0 - x * x, 0.0)), 0.0, x);
    return fresnel_power_term(vec3(0.0, 0.0, 1.0), v, params.args.y, params.args.z, params.args.w);
#else
    return fresnel_exact(x, params.args.x);
#endif
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) {
        return;
    }
    float x = inputs[i];
    if (params.iterations == 0u) {
        outputs[i] = evaluate(x);
        return;
    }
    float sum = 0.0;
    for (uint n = 0u; n < params.iterations; ++n) {
        float y = evaluate(x);
        sum += y;
        x = fract(x * 0.618034 + y) * params.range;
    }
    outputs[i] = sum;
}
"#;

/// A function the kernel evaluates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Function {
    /// Returns its input: the loop's own cost.
    Baseline,
    /// `tonemap_spline_curve(x, px, py)`.
    ToneSpline { px: [f32; 4], py: [f32; 4] },
    /// `(1 − exp(−k x)) · norm`.
    Exposure { k: f32, norm: f32 },
    /// `fresnel_schlick(cos, f0)`.
    Schlick { f0: f32 },
    /// `fresnel_power_term(n, v, power, bias, scale)` with `dot(n, v) = cos`.
    Power { power: f32, bias: f32, scale: f32 },
    /// The exact dielectric Fresnel equations, unpolarised, relative index `eta`.
    Exact { eta: f32 },
}

impl Function {
    fn index(&self) -> usize {
        match self {
            Self::Baseline => 0,
            Self::ToneSpline { .. } => 1,
            Self::Exposure { .. } => 2,
            Self::Schlick { .. } => 3,
            Self::Power { .. } => 4,
            Self::Exact { .. } => 5,
        }
    }

    /// The push constants after `count`, `iterations` and `range`.
    fn constants(&self) -> [f32; 12] {
        let mut c = [0.0; 12];
        match *self {
            Self::Baseline => {}
            Self::ToneSpline { px, py } => {
                c[..4].copy_from_slice(&px);
                c[4..8].copy_from_slice(&py);
            }
            Self::Exposure { k, norm } => c[8..10].copy_from_slice(&[k, norm]),
            Self::Schlick { f0 } => c[8] = f0,
            Self::Power { power, bias, scale } => c[9..12].copy_from_slice(&[power, bias, scale]),
            Self::Exact { eta } => c[8] = eta,
        }
        c
    }
}

/// The compiled kernels and their layout.
pub struct ScalarKernel {
    layout: PipelineLayout,
    pipelines: Vec<Pipeline>,
    timer: Option<GpuTimer>,
}

impl ScalarKernel {
    /// Compiles the kernel of every [`Function`] against `includes` (the library's `includes/`).
    pub fn new(device: &Device, includes: &IncludeLibrary) -> Result<Self, KernelError> {
        let layout = two_buffer_layout(device, 64)?;
        let mut pipelines = Vec::new();
        for function in 0..6 {
            let source = format!("#version 450\n#define FUNCTION {function}\n{SOURCE}");
            let spirv = compile_kernel(&source, includes, &["hdr", "fresnel"]).map_err(KernelError::Shader)?;
            pipelines.push(Pipeline::compute(device, "post scalar", &spirv, &layout, None)?);
        }
        Ok(Self { layout, pipelines, timer: GpuTimer::new(device, 1).ok() })
    }

    /// Runs `function` over `inputs`; returns the outputs and the GPU milliseconds (0 without
    /// timestamps).
    fn dispatch(
        &mut self,
        device: &Device,
        function: Function,
        inputs: &[f32],
        iterations: u32,
        range: f32,
    ) -> Result<(Vec<f32>, f64), KernelError> {
        let count = u32::try_from(inputs.len()).map_err(|_| RuntimeError::InvalidDescription {
            what: "post scalar kernel",
            reason: format!("{} inputs do not fit one dispatch", inputs.len()),
        })?;
        let bytes: Vec<u8> = inputs.iter().flat_map(|v| v.to_le_bytes()).collect();
        let size = (bytes.len() as u64).max(16);
        let mut input = Buffer::new(device, "post inputs", BufferDesc::readback(size))?;
        input.write(0, &bytes)?;
        let output = Buffer::new(device, "post outputs", BufferDesc::readback(size))?;
        let mut pool = DescriptorPool::new(device, 1, 2)?;
        let set = pool.allocate(&self.layout, 0)?;
        write_descriptor_set(
            device,
            set,
            &[
                DescriptorWrite::StorageBuffer { binding: 0, buffer: &input },
                DescriptorWrite::StorageBuffer { binding: 1, buffer: &output },
            ],
        );
        let mut push: Vec<u8> = [count, iterations].iter().flat_map(|v| v.to_le_bytes()).collect();
        push.extend(range.to_le_bytes());
        push.extend(0u32.to_le_bytes());
        push.extend(function.constants().iter().flat_map(|v| v.to_le_bytes()));
        let dispatch = Dispatch {
            label: "post scalar",
            pipeline: &self.pipelines[function.index()],
            layout: &self.layout,
            set,
            push: &push,
            groups: count.div_ceil(GROUP),
            after: Access::ComputeShaderWrite,
        };
        let ms = timed_dispatch(device, &mut self.timer, dispatch)?.unwrap_or(0.0);
        let floats = output.mapped()?.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        Ok((floats, ms))
    }

    /// `function` at each of `inputs`, in f32 on the device.
    pub fn values(&mut self, device: &Device, function: Function, inputs: &[f32]) -> Result<Vec<f32>, KernelError> {
        let (mut out, _) = self.dispatch(device, function, inputs, 0, 1.0)?;
        out.truncate(inputs.len());
        Ok(out)
    }

    /// GPU nanoseconds of one evaluation of `function` with inputs over `[0, range)`, the
    /// baseline's chain subtracted: `invocations` invocations of `iterations` chained
    /// evaluations, the fastest of `repeats` dispatches of each, taken in turn (after one
    /// warm-up each). `None` without timestamps. The baseline against itself is the
    /// measurement's resolution: differences within it are noise.
    pub fn ns_per_eval(
        &mut self,
        device: &Device,
        function: Function,
        range: f32,
        invocations: u32,
        iterations: u32,
        repeats: u32,
    ) -> Result<Option<f64>, KernelError> {
        if self.timer.is_none() {
            return Ok(None);
        }
        let inputs: Vec<f32> =
            (0..invocations).map(|i| range * ((i as f32 + 0.5) / invocations.max(1) as f32)).collect();
        let evals = f64::from(invocations.max(1)) * f64::from(iterations.max(1));
        // The baseline and the function in turn, so both see the same load; each the fastest of
        // its dispatches (other work on the machine slows a CPU device down, never up).
        let (mut base, mut own) = (f64::INFINITY, f64::INFINITY);
        for f in [Function::Baseline, function] {
            self.dispatch(device, f, &inputs, iterations.max(1), range)?;
        }
        for _ in 0..repeats.max(1) {
            base =
                base.min(self.dispatch(device, Function::Baseline, &inputs, iterations.max(1), range)?.1 * 1e6 / evals);
            own = own.min(self.dispatch(device, function, &inputs, iterations.max(1), range)?.1 * 1e6 / evals);
        }
        Ok(Some(own - base))
    }
}
