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
