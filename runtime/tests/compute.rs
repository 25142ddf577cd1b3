//! A compute shader writes a storage buffer; the host reads it back.

mod common;

use downpour_runtime::vulkan::Access;

const COUNT: u32 = 1000;

const SHADER: &str = r#"#version 450
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) buffer Values { uint values[]; };
layout(push_constant) uniform Params { uint count; uint offset; };
void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i < count) values[i] = i * i + offset;
}
"#;

#[test]
fn compute_shader_fills_a_buffer() {
    let device = common::validating_device();
    let kernel = common::BufferKernel::new(&device, "squares", SHADER, u64::from(COUNT) * 4, 8);

    let offset = 7u32;
    let params: Vec<u8> = [COUNT, offset].iter().flat_map(|v| v.to_ne_bytes()).collect();
    device
        .submit_and_wait("squares", |rec| {
            kernel.bind(rec);
            rec.push_constants(&kernel.layout, &params);
            rec.dispatch(COUNT.div_ceil(64), 1, 1);
            rec.memory_barrier(Access::ComputeShaderWrite, Access::HostRead);
            Ok(())
        })
        .expect("dispatch");

    let bytes = kernel.values.mapped().expect("mapped");
    let read: Vec<u32> = bytes.chunks_exact(4).map(|c| u32::from_ne_bytes([c[0], c[1], c[2], c[3]])).collect();
    assert_eq!(read.len(), COUNT as usize);
    for (i, &v) in read.iter().enumerate() {
        let i = i as u32;
        assert_eq!(v, i * i + offset, "value {i}");
    }

    drop(kernel);
    common::finish(device);
}

#[test]
fn a_failing_recording_is_returned_and_nothing_is_submitted() {
    let device = common::validating_device();
    let err = device
        .submit_and_wait("nothing", |_rec| -> downpour_runtime::vulkan::Result<()> {
            Err(downpour_runtime::RuntimeError::Timer { reason: "stop here".to_owned() })
        })
        .unwrap_err();
    assert!(err.to_string().contains("stop here"), "{err}");
    common::finish(device);
}

const BUSY: &str = r#"#version 450
layout(local_size_x = 64) in;
layout(set = 0, binding = 0) buffer Values { float values[]; };
void main() {
    float x = float(gl_GlobalInvocationID.x);
    for (int k = 0; k < 20000; ++k) x = sin(x) + 1.0;
    values[gl_GlobalInvocationID.x] = x;
}
"#;

#[test]
fn a_fence_wait_past_the_timeout_is_an_error_not_a_hang() {
    let device = downpour_runtime::Device::new(downpour_runtime::DeviceOptions {
        validate: true,
        timeout: std::time::Duration::from_micros(1),
        ..Default::default()
    })
    .expect("device");
    let kernel = common::BufferKernel::new(&device, "busy", BUSY, 64 * 64 * 4, 0);
    let err = device
        .submit_and_wait("busy work", |rec| {
            kernel.bind(rec);
            rec.dispatch(64, 1, 1);
            Ok(())
        })
        .unwrap_err();
    assert!(matches!(err, downpour_runtime::RuntimeError::Timeout { what: "busy work", .. }), "{err:?}");
    assert!(device.is_hung());
    // Further work is refused at once instead of queueing behind a possibly hung GPU.
    let again = device.submit_and_wait("more", |_| Ok(())).unwrap_err();
    assert!(matches!(again, downpour_runtime::RuntimeError::Timeout { .. }), "{again:?}");
    // The work was slow, not hung: teardown's bounded wait sees it finish and destroys the
    // device normally, which validation checks for leaks.
    drop(kernel);
    common::finish(device);
}
