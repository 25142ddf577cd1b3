//! Physical-device enumeration and selection.
//!
//! [`enumerate`] describes every device the loader reports as a [`DeviceInfo`]; [`select`]
//! applies a [`DeviceSelector`]. The default prefers real hardware (discrete, then integrated,
//! then virtual GPUs) and falls back to a CPU implementation (lavapipe), so a machine with a GPU
//! uses it and a headless CI box still renders.

use std::fmt;

use ash::vk;

use super::conv;
use super::error::{vk_error, Result, RuntimeError};
use super::instance::Instance;

/// The kind of a physical device, as Vulkan reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DeviceType {
    DiscreteGpu,
    IntegratedGpu,
    VirtualGpu,
    /// A CPU implementation such as Mesa's lavapipe (llvmpipe).
    Cpu,
    Other,
}

impl fmt::Display for DeviceType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::DiscreteGpu => "discrete GPU",
            Self::IntegratedGpu => "integrated GPU",
            Self::VirtualGpu => "virtual GPU",
            Self::Cpu => "CPU",
            Self::Other => "other",
        })
    }
}

/// A Vulkan API version `major.minor.patch`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ApiVersion {
    pub major: u32,
    pub minor: u32,
    pub patch: u32,
}

impl fmt::Display for ApiVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}.{}", self.major, self.minor, self.patch)
    }
}

/// What `downpour devices` prints about one physical device.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceInfo {
    /// Position in the loader's enumeration order; what `DeviceSelector::Index` refers to.
    pub index: usize,
    pub name: String,
    pub device_type: DeviceType,
    pub api_version: ApiVersion,
    /// Driver name and version text, e.g. `llvmpipe (Mesa 22.3.6 (LLVM 15.0.6))`.
    pub driver: String,
}

/// Which physical device to open.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub enum DeviceSelector {
    /// A GPU if there is one, otherwise a CPU implementation (lavapipe).
    #[default]
    Default,
    /// The device at this position of [`enumerate`]'s list.
    Index(usize),
    /// The first device whose name contains this text, ignoring case.
    Name(String),
}

impl fmt::Display for DeviceSelector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Default => f.write_str("the default selection"),
            Self::Index(i) => write!(f, "index {i}"),
            Self::Name(name) => write!(f, "name `{name}`"),
        }
    }
}

/// A physical device handle together with its description.
#[derive(Clone, Debug)]
pub(crate) struct PhysicalDevice {
    pub raw: vk::PhysicalDevice,
    pub info: DeviceInfo,
}

/// Describes every physical device the instance can see, in loader order.
pub(crate) fn enumerate(instance: &Instance) -> Result<Vec<PhysicalDevice>> {
    let raw = instance.raw();
    // SAFETY: the instance is valid for the duration of this call.
    let handles = unsafe { raw.enumerate_physical_devices() }.map_err(|result| match result {
        vk::Result::ERROR_INITIALIZATION_FAILED => RuntimeError::NoDevice,
        other => vk_error("vkEnumeratePhysicalDevices")(other),
    })?;
    Ok(handles
        .into_iter()
        .enumerate()
        .map(|(index, handle)| PhysicalDevice { raw: handle, info: describe(raw, handle, index) })
        .collect())
}

fn describe(instance: &ash::Instance, device: vk::PhysicalDevice, index: usize) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: the handle came from this instance; the instance is Vulkan 1.3, so
    // vkGetPhysicalDeviceProperties2 and the driver properties struct (1.2 core) exist.
    unsafe { instance.get_physical_device_properties2(device, &mut props2) };
    let props = props2.properties;
    let name = props
        .device_name_as_c_str()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|_| format!("device {index}"));
    let driver_name = driver.driver_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let driver_info = driver.driver_info_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let driver = match (driver_name.is_empty(), driver_info.is_empty()) {
        (false, false) => format!("{driver_name} ({driver_info})"),
        (false, true) => driver_name,
        (true, _) => format!("driver version {:#x}", props.driver_version),
    };
    DeviceInfo {
        index,
        name,
        device_type: conv::map_device_type(props.device_type),
        api_version: conv::map_api_version(props.api_version),
        driver,
    }
}

/// Picks the device `selector` names, or explains which devices exist.
pub(crate) fn select(devices: &[PhysicalDevice], selector: &DeviceSelector) -> Result<PhysicalDevice> {
    if devices.is_empty() {
        return Err(RuntimeError::NoDevice);
    }
    let found = match selector {
        DeviceSelector::Default => devices.iter().min_by_key(|d| default_preference(d.info.device_type)),
        DeviceSelector::Index(index) => devices.get(*index),
        DeviceSelector::Name(name) => {
            let needle = name.to_lowercase();
            devices.iter().find(|d| d.info.name.to_lowercase().contains(&needle))
        }
    };
    found.cloned().ok_or_else(|| RuntimeError::DeviceNotFound {
        selector: selector.to_string(),
        available: devices.iter().map(|d| d.info.clone()).collect(),
    })
}

/// Lower is preferred: real GPUs first, lavapipe as the fallback that always exists.
fn default_preference(device_type: DeviceType) -> u8 {
    match device_type {
        DeviceType::DiscreteGpu => 0,
        DeviceType::IntegratedGpu => 1,
        DeviceType::VirtualGpu => 2,
        DeviceType::Cpu => 3,
        DeviceType::Other => 4,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fake(index: usize, name: &str, device_type: DeviceType) -> PhysicalDevice {
        PhysicalDevice {
            raw: vk::PhysicalDevice::null(),
            info: DeviceInfo {
                index,
                name: name.to_owned(),
                device_type,
                api_version: ApiVersion { major: 1, minor: 3, patch: 0 },
                driver: String::new(),
            },
        }
    }

    #[test]
    fn default_prefers_gpu_over_lavapipe() {
        let devices = [
            fake(0, "llvmpipe (LLVM 15)", DeviceType::Cpu),
            fake(1, "Intel UHD 630", DeviceType::IntegratedGpu),
            fake(2, "NVIDIA RTX 4070", DeviceType::DiscreteGpu),
        ];
        let picked = select(&devices, &DeviceSelector::Default).unwrap();
        assert_eq!(picked.info.index, 2);
        let picked = select(&devices[..2], &DeviceSelector::Default).unwrap();
        assert_eq!(picked.info.index, 1);
        let picked = select(&devices[..1], &DeviceSelector::Default).unwrap();
        assert_eq!(picked.info.index, 0);
    }

    #[test]
    fn name_is_case_insensitive_substring() {
        let devices =
            [fake(0, "llvmpipe (LLVM 15)", DeviceType::Cpu), fake(1, "NVIDIA RTX 4070", DeviceType::DiscreteGpu)];
        let picked = select(&devices, &DeviceSelector::Name("LLVMPIPE".into())).unwrap();
        assert_eq!(picked.info.index, 0);
        let err = select(&devices, &DeviceSelector::Index(5)).unwrap_err();
        assert!(err.to_string().contains("index 5"), "{err}");
    }
}
