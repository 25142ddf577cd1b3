//! The error type of the raw Vulkan layer.
//!
//! Every failure a caller can reach is a [`RuntimeError`] variant with the fields needed to
//! act on it: which Vulkan call failed and with what result, which device a selector could
//! not find (and which ones exist), what to install when the loader or driver is missing.
//! Device loss and fence timeouts are their own variants so that callers (and tests) can tell
//! "the GPU went away or hung" from ordinary misuse.

use std::path::PathBuf;
use std::time::Duration;

use ash::vk;

use super::physical::DeviceInfo;

/// How to get a working Vulkan stack on Debian/Ubuntu; shown whenever none is found.
pub const INSTALL_HINT: &str = "install a Vulkan loader and a driver; on Debian/Ubuntu: \
     `apt-get install libvulkan1 mesa-vulkan-drivers` (mesa-vulkan-drivers provides lavapipe, \
     a CPU implementation that needs no GPU)";

/// Errors of the raw Vulkan layer.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("no Vulkan loader could be loaded ({source}); {hint}", hint = INSTALL_HINT)]
    LoaderMissing {
        #[source]
        source: ash::LoadingError,
    },

    #[error(
        "the Vulkan loader supports only API {found}, downpour needs 1.3; {hint}",
        hint = INSTALL_HINT
    )]
    LoaderTooOld { found: String },

    #[error("no Vulkan device found; {hint}", hint = INSTALL_HINT)]
    NoDevice,

    #[error(
        "validation was requested but the layer {layer} is not installed; on Debian/Ubuntu: \
         `apt-get install vulkan-validationlayers`"
    )]
    ValidationLayerMissing { layer: &'static str },

    #[error(
        "no Vulkan device matches {selector}; available devices: {}",
        list_devices(.available)
    )]
    DeviceNotFound { selector: String, available: Vec<DeviceInfo> },

    #[error("device `{device}` lacks {feature}, which downpour needs")]
    MissingFeature { device: String, feature: &'static str },

    #[error("device `{device}` has no queue family that supports both graphics and compute")]
    NoQueueFamily { device: String },

    #[error("Vulkan call {call} failed: {result}")]
    Vulkan { call: &'static str, result: vk::Result },

    #[error("the Vulkan device was lost during {during} (driver crash, GPU reset or hang)")]
    DeviceLost { during: &'static str },

    #[error("waiting for {what} timed out after {timeout:?}; the GPU may be hung")]
    Timeout { what: &'static str, timeout: Duration },

    /// The allocation would take the device past the budget set on it.
    #[error(
        "`{name}` needs {bytes} bytes ({:.1} MiB) of device memory, which would take the render past its budget of \
         {budget} bytes ({:.1} MiB): {used} bytes ({:.1} MiB) are held already, the most by {}",
        *.bytes as f64 / 1048576.0,
        *.budget as f64 / 1048576.0,
        *.used as f64 / 1048576.0,
        largest_list(.largest)
    )]
    OverBudget { name: String, bytes: u64, used: u64, budget: u64, largest: Vec<(String, u64)> },
    #[error("allocating {bytes} bytes of device memory for `{name}` failed: {source}")]
    Allocation {
        name: String,
        bytes: u64,
        #[source]
        source: gpu_allocator::AllocationError,
    },

    #[error("invalid {what}: {reason}")]
    InvalidDescription { what: &'static str, reason: String },

    #[error("SPIR-V for `{name}` is not valid: {reason}")]
    InvalidSpirv { name: String, reason: String },

    #[error("GPU timer: {reason}")]
    Timer { reason: String },

    #[error("cannot read back an image of format {format:?} as RGBA8")]
    UnsupportedReadbackFormat { format: vk::Format },

    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("writing PNG {}: {source}", path.display())]
    PngEncode {
        path: PathBuf,
        #[source]
        source: png::EncodingError,
    },
}

fn list_devices(devices: &[DeviceInfo]) -> String {
    if devices.is_empty() {
        return "none".to_owned();
    }
    devices.iter().map(|d| format!("[{}] {} ({})", d.index, d.name, d.device_type)).collect::<Vec<_>>().join(", ")
}

/// Maps the result of a failed Vulkan call to an error, singling out device loss.
pub(crate) fn vk_error(call: &'static str) -> impl Fn(vk::Result) -> RuntimeError {
    move |result| match result {
        vk::Result::ERROR_DEVICE_LOST => RuntimeError::DeviceLost { during: call },
        result => RuntimeError::Vulkan { call, result },
    }
}

pub type Result<T, E = RuntimeError> = std::result::Result<T, E>;

fn largest_list(largest: &[(String, u64)]) -> String {
    if largest.is_empty() {
        return "nothing yet".to_owned();
    }
    largest.iter().map(|(n, b)| format!("`{n}` ({:.1} MiB)", *b as f64 / 1048576.0)).collect::<Vec<_>>().join(", ")
}
