//! The raw Vulkan layer: everything that talks to ash, and nothing that knows about frames,
//! passes or effects.
//!
//! One module per concern: `instance` (loader, validation), `physical` (device list and
//! selection), `device` (logical device, frames in flight), `memory` (allocation and
//! accounting), `deferred` (retiring handles until the GPU is done), `buffer`, `image`,
//! `sampler`, `descriptor`, `pipeline`, `pipeline_cache`, `barrier`, `commands`, `timer`,
//! `readback`, and `conv` for the pure translations to `vk` types. The frame graph and the
//! effects build on the types re-exported here.

mod barrier;
mod buffer;
mod commands;
mod conv;
mod deferred;
mod descriptor;
mod device;
mod error;
mod image;
mod instance;
mod memory;
mod physical;
mod pipeline;
mod pipeline_cache;
mod readback;
mod sampler;
mod timer;

pub use ash;
pub use ash::vk;

pub use barrier::{image_barrier, memory_barrier, Access, AccessSync};
pub use buffer::{Buffer, BufferDesc, BufferLocation};
pub use commands::{ColorAttachment, CommandRecorder, DepthAttachment, RenderingDesc};
pub use descriptor::{
    write_descriptor_set, DescriptorBindingDesc, DescriptorKind, DescriptorPool, DescriptorWrite, PipelineLayout,
    ShaderStages, MAX_PUSH_CONSTANT_BYTES,
};
pub use device::{list_devices, Device, DeviceOptions, DEFAULT_TIMEOUT, FRAMES_IN_FLIGHT};
pub use error::{Result, RuntimeError, INSTALL_HINT};
pub use image::{Image, ImageDesc, ImageKind, ImageView, ViewDesc};
pub use instance::{Instance, MessageSeverity, ValidationLog, ValidationMessage, VALIDATION_LAYER};
pub use memory::{MemoryCategory, MemoryUsage};
pub use physical::{ApiVersion, DeviceInfo, DeviceSelector, DeviceType};
pub use pipeline::{
    BlendMode, ColorTargetState, DepthState, GraphicsShaders, GraphicsState, Pipeline, VertexAttribute,
    VertexBufferLayout,
};
pub use pipeline_cache::{CacheOrigin, PipelineCache};
pub use readback::{read_rgba8, save_png, write_png, Rgba8Image};
pub use sampler::{Sampler, SamplerDesc};
pub use timer::{GpuTimer, PassTiming};
