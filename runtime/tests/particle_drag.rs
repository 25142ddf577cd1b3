//! The particle drag update of `includes/particles.glsl` on the GPU, against the exact solution
//! in f64, from free flight to drag so stiff that one step reaches terminal velocity: the
//! relative error stays at f32 rounding, nothing is NaN or infinite, and the velocity never
//! overshoots the terminal velocity (an explicit Euler step oscillates once k·dt > 1 and
//! diverges past 2). Raindrops and the book's sparks move with it.

mod common;

use std::path::Path;

use downpour_runtime::vulkan::Access;

/// The include modules as one GLSL text: `particles` after `math`, `#include` lines dropped.
fn includes() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../includes");
    ["math.glsl", "particles.glsl"]
        .iter()
        .map(|f| std::fs::read_to_string(root.join(f)).expect("include"))
        .flat_map(|t| t.lines().filter(|l| !l.starts_with("#include")).map(str::to_owned).collect::<Vec<_>>())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Each case is eight floats: in (v, terminal, k, dt), out (v', distance, 0, 0), one axis.
fn shader() -> String {
    format!(
        "#version 450\nlayout(local_size_x = 64) in;\n{}\n\
         layout(set = 0, binding = 0) buffer Cases {{ vec4 cases[]; }};\n\
         layout(push_constant) uniform Params {{ uint count; }};\n\
         void main() {{\n\
             uint i = gl_GlobalInvocationID.x;\n\
             if (i >= count) return;\n\
             vec4 c = cases[2u * i];\n\
             vec3 v = vec3(c.x, 0.0, 0.0), t = vec3(c.y, 0.0, 0.0);\n\
             cases[2u * i + 1u] = vec4(particle_drag_velocity(v, t, c.z, c.w).x, particle_drag_offset(v, t, c.z, c.w).x, 0.0, 0.0);\n\
         }}\n",
        includes()
    )
}

/// The exact solution of dv/dt = k (t - v) over dt: velocity and distance.
fn exact(v: f64, t: f64, k: f64, dt: f64) -> (f64, f64) {
    if k <= 0.0 {
        return (v, v * dt);
    }
    let e = (-k * dt).exp();
    let x = k * dt;
    // (1 - e^-x) / x without cancellation.
    let f = if x < 1e-8 { 1.0 - x / 2.0 } else { -(-x).exp_m1() / x };
    (t + (v - t) * e, t * dt + (v - t) * dt * f)
}

#[test]
fn drag_is_exact_and_stable_from_free_flight_to_stiff() {
    let dt = 1.0 / 60.0;
    // k·dt from 0 to 1e8; a drop at rest, a drop thrown up, a drop faster than terminal.
    let mut cases: Vec<[f64; 4]> = Vec::new();
    for kdt in [0.0, 1e-9, 1e-6, 1e-4, 9.99e-4, 1e-3, 0.01, 0.3, 1.0, 2.0, 2.5, 10.0, 100.0, 1e4, 1e8] {
        for (v, t) in [(0.0, -9.0), (4.0, -9.0), (-30.0, -9.0), (2.0, 0.0)] {
            cases.push([v, t, kdt / dt, dt]);
        }
    }
    let device = common::validating_device();
    let mut kernel = common::BufferKernel::new(&device, "drag", &shader(), cases.len() as u64 * 32, 4);
    let mut input: Vec<u8> = Vec::new();
    for c in &cases {
        for x in [c[0], c[1], c[2], c[3], 0.0, 0.0, 0.0, 0.0] {
            input.extend((x as f32).to_le_bytes());
        }
    }
    kernel.values.write(0, &input).expect("write cases");
    let count = cases.len() as u32;
    device
        .submit_and_wait("drag", |rec| {
            rec.memory_barrier(Access::HostWrite, Access::ComputeShaderWrite);
            kernel.bind(rec);
            rec.push_constants(&kernel.layout, &count.to_le_bytes());
            rec.dispatch(count.div_ceil(64), 1, 1);
            rec.memory_barrier(Access::ComputeShaderWrite, Access::HostRead);
            Ok(())
        })
        .expect("dispatch");
    let bytes = kernel.values.mapped().expect("mapped").to_vec();
    let float = |i: usize| f64::from(f32::from_le_bytes(bytes[i * 4..i * 4 + 4].try_into().unwrap()));
    let mut worst: f64 = 0.0;
    for (n, c) in cases.iter().enumerate() {
        let (v1, x1) = (float(n * 8 + 4), float(n * 8 + 5));
        let (ev, ex) = exact(c[0], c[1], c[2], c[3]);
        assert!(v1.is_finite() && x1.is_finite(), "k·dt = {}: non-finite ({v1}, {x1})", c[2] * c[3]);
        // Never past the terminal velocity: between where it started and where drag takes it.
        let (lo, hi) = (c[0].min(c[1]), c[0].max(c[1]));
        assert!(
            v1 >= lo - 1e-5 * hi.abs().max(1.0) && v1 <= hi + 1e-5 * hi.abs().max(1.0),
            "k·dt = {}: v' = {v1} outside [{lo}, {hi}]",
            c[2] * c[3]
        );
        // Errors relative to the scale of the motion (f32 keeps about 7 digits).
        let scale_v = c[0].abs().max(c[1].abs()).max(1e-3);
        let scale_x = scale_v * c[3];
        let err = ((v1 - ev).abs() / scale_v).max((x1 - ex).abs() / scale_x);
        assert!(
            err < 1e-6,
            "k·dt = {}, v = {}, terminal = {}: relative error {err:.2e} (v' {v1} against {ev}, x {x1} against {ex})",
            c[2] * c[3],
            c[0],
            c[1]
        );
        worst = worst.max(err);
    }
    eprintln!("{} drag cases, worst relative error {worst:.2e}", cases.len());
    drop(kernel);
    common::finish(device);
}
