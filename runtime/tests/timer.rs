//! GPU timestamps around a pass convert to milliseconds.

mod common;

use downpour_runtime::vulkan::{Access, GpuTimer};

const SHADER: &str = r#"#version 450
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) buffer Values { float values[]; };
void main() {
    uint i = gl_GlobalInvocationID.x;
    float x = float(i);
    for (int k = 0; k < 64; ++k) x = sin(x) + 1.0;
    values[i] = x;
}
"#;

#[test]
fn timer_measures_passes_in_finite_non_negative_milliseconds() {
    let device = common::validating_device();
    let kernel = common::BufferKernel::new(&device, "busy", SHADER, 64 * 256 * 4, 0);

    let mut timer = GpuTimer::new(&device, 4).expect("timer");
    device
        .submit_and_wait("timed", |rec| {
            timer.reset(rec);
            timer.begin(rec, "busy")?;
            kernel.bind(rec);
            rec.dispatch(256, 1, 1);
            timer.end(rec, "busy")?;
            timer.begin(rec, "empty")?;
            timer.end(rec, "empty")?;
            rec.memory_barrier(Access::ComputeShaderWrite, Access::HostRead);
            Ok(())
        })
        .expect("timed submission");

    let timings = timer.read().expect("timings");
    let names: Vec<_> = timings.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["busy", "empty"]);
    for t in &timings {
        assert!(t.milliseconds.is_finite() && t.milliseconds >= 0.0, "{}: {} ms", t.name, t.milliseconds);
    }

    drop((timer, kernel));
    common::finish(device);
}

#[test]
fn timer_misuse_is_an_error() {
    let device = common::validating_device();
    let mut timer = GpuTimer::new(&device, 1).expect("timer");
    let result = device.submit_and_wait("misuse", |rec| {
        timer.reset(rec);
        assert!(timer.end(rec, "never begun").is_err());
        timer.begin(rec, "a")?;
        assert!(timer.begin(rec, "b").is_err(), "capacity is one pass");
        Ok(())
    });
    result.expect("submission");
    let err = timer.read().unwrap_err();
    assert!(err.to_string().contains("never ended"), "{err}");
    drop(timer);
    common::finish(device);
}
