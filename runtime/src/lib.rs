//! downpour's Vulkan runtime.
//!
//! For now this is the raw Vulkan layer ([`vulkan`]): instance and device selection
//! (lavapipe when no GPU is present), memory with per-category accounting, buffers, images, samplers,
//! pipelines, barriers, one-shot submission with bounded waits, GPU timers and PNG read-back.
//! The frame graph and the effects will be separate modules on top of it.
//!
//! ```no_run
//! use downpour_runtime::{Device, DeviceOptions};
//! for info in downpour_runtime::list_devices(false)? {
//!     println!("[{}] {} ({}, Vulkan {}, {})", info.index, info.name, info.device_type,
//!              info.api_version, info.driver);
//! }
//! let device = Device::new(DeviceOptions::default())?;
//! assert!(device.validation_messages().is_empty());
//! # Ok::<(), downpour_runtime::RuntimeError>(())
//! ```

pub mod frame_data;
pub mod graph;
pub mod math;
pub mod passes;
pub mod render;
pub mod scene_gpu;
pub mod shaders;
pub mod sweep;
pub mod vulkan;

pub use vulkan::{
    list_devices, Device, DeviceInfo, DeviceOptions, DeviceSelector, DeviceType, MemoryUsage, RuntimeError,
    ValidationMessage,
};
