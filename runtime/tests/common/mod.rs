//! Shared helpers for the GPU tests: GLSL compilation with glslang and a validating device.
//!
//! Every test opens its device with the Khronos validation layer on and ends with
//! [`finish`], which drops the device (so leaks reported at `vkDestroyDevice` count too) and
//! fails on any recorded validation message.

#![allow(dead_code)]

use downpour_runtime::vulkan::ValidationMessage;
use downpour_runtime::{Device, DeviceOptions, DeviceSelector};

pub fn compile(stage: glslang::ShaderStage, source: &str) -> Vec<u32> {
    let compiler = glslang::Compiler::acquire().expect("glslang compiler");
    let source = glslang::ShaderSource::from(source);
    let options = glslang::CompilerOptions {
        source_language: glslang::SourceLanguage::GLSL,
        target: glslang::Target::Vulkan {
            version: glslang::VulkanVersion::Vulkan1_2,
            spirv_version: glslang::SpirvVersion::SPIRV1_5,
        },
        version_profile: None,
        messages: glslang::ShaderMessage::DEFAULT,
    };
    let input = glslang::ShaderInput::new(&source, stage, &options, None::<&[(&str, Option<&str>)]>, None)
        .expect("shader input");
    compiler.create_shader(input).expect("parse GLSL").compile().expect("compile GLSL")
}

/// The default device (lavapipe on a machine without GPU) with validation on.
pub fn validating_device() -> Device {
    Device::new(DeviceOptions { selector: DeviceSelector::Default, validate: true, ..DeviceOptions::default() })
        .unwrap_or_else(|e| panic!("opening a validating device: {e}"))
}

/// Drops the device and asserts that validation recorded nothing over its whole life.
pub fn finish(device: Device) {
    let log = device.validation_log().clone();
    drop(device);
    assert_no_messages(&log.messages());
}

pub fn assert_no_messages(messages: &[ValidationMessage]) {
    assert!(
        messages.is_empty(),
        "{} validation message(s):\n{}",
        messages.len(),
        messages.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n")
    );
}

/// A compute kernel over one storage buffer (set 0, binding 0), ready to dispatch: the
/// setup the compute, timer and timeout tests share.
pub struct BufferKernel {
    pub layout: downpour_runtime::vulkan::PipelineLayout,
    pub pipeline: downpour_runtime::vulkan::Pipeline,
    pub values: downpour_runtime::vulkan::Buffer,
    pub pool: downpour_runtime::vulkan::DescriptorPool,
    pub set: downpour_runtime::vulkan::vk::DescriptorSet,
}

impl BufferKernel {
    /// Compile `source`, and bind a host-readable buffer of `bytes` to it; `push_bytes` of push
    /// constants.
    pub fn new(device: &Device, name: &str, source: &str, bytes: u64, push_bytes: u32) -> Self {
        use downpour_runtime::vulkan::*;
        let spirv = compile(glslang::ShaderStage::Compute, source);
        let binding = DescriptorBindingDesc {
            set: 0,
            binding: 0,
            kind: DescriptorKind::StorageBuffer,
            stages: ShaderStages::COMPUTE,
        };
        let layout = PipelineLayout::new(device, &[binding], push_bytes).expect("layout");
        let pipeline = Pipeline::compute(device, name, &spirv, &layout, None).expect("pipeline");
        let values = Buffer::new(device, name, BufferDesc::readback(bytes)).expect("buffer");
        let mut pool = DescriptorPool::new(device, 1, 1).expect("pool");
        let set = pool.allocate(&layout, 0).expect("set");
        write_descriptor_set(device, set, &[DescriptorWrite::StorageBuffer { binding: 0, buffer: &values }]);
        Self { layout, pipeline, values, pool, set }
    }

    /// Bind the pipeline and its set on `rec`.
    pub fn bind(&self, rec: &mut downpour_runtime::vulkan::CommandRecorder) {
        rec.bind_pipeline(&self.pipeline);
        rec.bind_descriptor_set(&self.pipeline, &self.layout, 0, self.set);
    }
}
