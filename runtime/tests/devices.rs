//! Device enumeration and selection on the machine's Vulkan stack (lavapipe in CI).

mod common;

use downpour_runtime::vulkan::Instance;
use downpour_runtime::{list_devices, Device, DeviceOptions, DeviceSelector, DeviceType, RuntimeError};

#[test]
fn lavapipe_is_enumerated_without_validation_messages() {
    let instance = Instance::new(true).expect("validating instance");
    let devices = list_devices(true).expect("device list");
    let lavapipe = devices
        .iter()
        .find(|d| d.device_type == DeviceType::Cpu && d.name.contains("llvmpipe"))
        .unwrap_or_else(|| panic!("no lavapipe among {devices:?}"));
    assert!(lavapipe.api_version.major == 1 && lavapipe.api_version.minor >= 3);
    assert!(lavapipe.driver.contains("llvmpipe"), "{}", lavapipe.driver);
    for (i, d) in devices.iter().enumerate() {
        assert_eq!(d.index, i);
    }
    drop(instance);
    // list_devices' own instance is gone by now; a fresh log on an instance that lived
    // across it must be empty too.
    let instance = Instance::new(true).expect("validating instance");
    let log = instance.validation_log().clone();
    drop(instance);
    common::assert_no_messages(&log.messages());
}

#[test]
fn selecting_by_name_and_index_finds_lavapipe() {
    let devices = list_devices(false).expect("device list");
    let lavapipe = devices.iter().find(|d| d.name.contains("llvmpipe")).expect("lavapipe present");
    for selector in [DeviceSelector::Name("LLVMPIPE".to_owned()), DeviceSelector::Index(lavapipe.index)] {
        let device =
            Device::new(DeviceOptions { selector, validate: true, ..DeviceOptions::default() }).expect("open lavapipe");
        assert_eq!(device.info(), lavapipe);
        common::finish(device);
    }
}

#[test]
fn unknown_device_name_is_a_typed_error_naming_the_available_devices() {
    let err = Device::new(DeviceOptions {
        selector: DeviceSelector::Name("voodoo5".to_owned()),
        validate: true,
        ..DeviceOptions::default()
    })
    .err()
    .expect("no device is called voodoo5");
    match &err {
        RuntimeError::DeviceNotFound { selector, available } => {
            assert!(selector.contains("voodoo5"), "{selector}");
            assert!(available.iter().any(|d| d.name.contains("llvmpipe")));
        }
        other => panic!("expected DeviceNotFound, got {other:?}"),
    }
    let message = err.to_string();
    assert!(message.contains("voodoo5"), "{message}");
    assert!(message.contains("llvmpipe"), "{message}");

    let err = Device::new(DeviceOptions { selector: DeviceSelector::Index(99), ..DeviceOptions::default() })
        .err()
        .expect("there are not 100 devices");
    assert!(matches!(err, RuntimeError::DeviceNotFound { .. }), "{err:?}");
    assert!(err.to_string().contains("index 99"), "{err}");
}
