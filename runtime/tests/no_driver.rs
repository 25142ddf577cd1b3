//! Without any Vulkan driver, opening a device is a typed error that says what to install.
//!
//! Its own test binary, because it points the loader at a driver list that does not exist
//! through the environment, which would affect any test running beside it.

use downpour_runtime::{list_devices, Device, DeviceOptions, RuntimeError};

#[test]
fn missing_driver_says_what_to_install() {
    // Both names: VK_DRIVER_FILES for current loaders, VK_ICD_FILENAMES for older ones.
    std::env::set_var("VK_DRIVER_FILES", "/nonexistent/downpour_icd.json");
    std::env::set_var("VK_ICD_FILENAMES", "/nonexistent/downpour_icd.json");

    let err = Device::new(DeviceOptions::default()).err().expect("no device without a driver");
    assert!(matches!(err, RuntimeError::NoDevice), "{err:?}");
    let message = err.to_string();
    assert!(message.contains("apt-get install libvulkan1 mesa-vulkan-drivers"), "{message}");
    assert!(matches!(list_devices(false), Err(RuntimeError::NoDevice)));
}
