//! `normal_from_map` of `includes/normal_map.glsl` on the device: the library's function
//! compiled from the include library into a compute kernel, one invocation per texel, so the
//! tests can hold its contract (a texel of (0.5, 0.5) gives the surface normal, an xy beyond
//! the unit disc one lying in the surface, never NaN, z ignored) and the study's CPU mirror
//! (`mips::normal_from_xy`) to the shader's own arithmetic.
//!
//! The frame is fixed: surface normal +y, tangent +x (w = 1), so the bitangent is
//! `cross(n, t)` = −z and a tangent-space normal (x, y, z) comes back as (x, z, −y).

use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::vulkan::Buffer;
use downpour_runtime::vulkan::{
    write_descriptor_set, Access, BufferDesc, DescriptorPool, DescriptorWrite, Device, Pipeline, RuntimeError,
};

use crate::kernel::{compile_kernel, timed_dispatch, two_buffer_layout, Dispatch};
use crate::rain::KernelError;

const SOURCE: &str = r#"#version 450
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;
// As the generated prelude of every material defines it (`dsl/src/codegen.rs`).
vec3 dp_safe_normalize(vec3 v, vec3 fallback) {
    float len2 = dot(v, v);
    return (len2 > 1e-20 && !isinf(len2) && !isnan(len2)) ? v * inversesqrt(len2) : fallback;
}
#include "normal_map.glsl"

// Each input: the texel's rgb and the strength.
layout(std430, set = 0, binding = 0) readonly buffer Inputs { vec4 inputs[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Outputs { vec4 outputs[]; };
layout(push_constant) uniform Params { uint count; } params;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) {
        return;
    }
    vec4 t = inputs[i];
    outputs[i] = vec4(normal_from_map(vec3(0.0, 1.0, 0.0), vec4(1.0, 0.0, 0.0, 1.0), t.xyz, t.w), 0.0);
}
"#;

/// World-space normals `normal_from_map` gives for each (texel rgb, strength), surface normal
/// +y and tangent +x.
pub fn normal_from_map_on_device(
    device: &Device,
    includes: &IncludeLibrary,
    inputs: &[([f32; 3], f32)],
) -> Result<Vec<[f32; 3]>, KernelError> {
    let count = u32::try_from(inputs.len()).map_err(|_| RuntimeError::InvalidDescription {
        what: "normal map kernel",
        reason: format!("{} inputs do not fit one dispatch", inputs.len()),
    })?;
    let spirv = compile_kernel(SOURCE, includes, &["normal_map"]).map_err(KernelError::Shader)?;
    let layout = two_buffer_layout(device, 16)?;
    let pipeline = Pipeline::compute(device, "normal_from_map", &spirv, &layout, None)?;
    let bytes: Vec<u8> = inputs.iter().flat_map(|(t, s)| [t[0], t[1], t[2], *s]).flat_map(f32::to_le_bytes).collect();
    let size = (bytes.len() as u64).max(16);
    let mut input = Buffer::new(device, "normal map inputs", BufferDesc::readback(size))?;
    input.write(0, &bytes)?;
    let output = Buffer::new(device, "normal map outputs", BufferDesc::readback(size))?;
    let mut pool = DescriptorPool::new(device, 1, 2)?;
    let set = pool.allocate(&layout, 0)?;
    write_descriptor_set(
        device,
        set,
        &[
            DescriptorWrite::StorageBuffer { binding: 0, buffer: &input },
            DescriptorWrite::StorageBuffer { binding: 1, buffer: &output },
        ],
    );
    let push: Vec<u8> = [count, 0, 0, 0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let dispatch = Dispatch {
        label: "normal_from_map",
        pipeline: &pipeline,
        layout: &layout,
        set,
        push: &push,
        groups: count.div_ceil(64),
        after: Access::ComputeShaderWrite,
    };
    timed_dispatch(device, &mut None, dispatch)?;
    let floats: Vec<f32> =
        output.mapped()?.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    Ok(floats.chunks_exact(4).take(inputs.len()).map(|v| [v[0], v[1], v[2]]).collect())
}
