//! Vulkan instance creation: loading libvulkan, the optional Khronos validation layer, and the
//! debug messenger that records its messages.
//!
//! The loader is dlopened at run time (ash's `loaded` feature) so a machine without Vulkan gets
//! a [`RuntimeError::LoaderMissing`] that says what to install, instead of failing to start.
//! With validation on, every warning and error the layer reports is appended to a
//! [`ValidationLog`]; tests assert it stays empty. The messenger is also chained into
//! `VkInstanceCreateInfo` so messages from instance creation and destruction are caught too.

use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

use ash::vk;

use super::error::{vk_error, Result, RuntimeError};

/// The Khronos validation layer's name.
pub const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How serious a recorded validation message is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MessageSeverity {
    Warning,
    Error,
}

/// One message reported by the validation layer (or the driver) through debug utils.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ValidationMessage {
    pub severity: MessageSeverity,
    /// The message id name, e.g. `VUID-vkCmdDraw-None-08600`; empty when the layer gave none.
    pub id: String,
    pub text: String,
}

impl std::fmt::Display for ValidationMessage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?} [{}] {}", self.severity, self.id, self.text)
    }
}

/// A shared, append-only list of validation messages. Cloning shares the list.
#[derive(Clone, Debug, Default)]
pub struct ValidationLog(Arc<Mutex<Vec<ValidationMessage>>>);

impl ValidationLog {
    /// A copy of every message recorded so far.
    pub fn messages(&self) -> Vec<ValidationMessage> {
        self.lock().clone()
    }

    /// Removes and returns every message recorded so far.
    pub fn take(&self) -> Vec<ValidationMessage> {
        std::mem::take(&mut *self.lock())
    }

    fn push(&self, message: ValidationMessage) {
        self.lock().push(message);
    }

    // A panic while holding the lock cannot leave a Vec half-updated, so a poisoned lock is
    // still safe to use; recovering keeps the debug callback from ever panicking.
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<ValidationMessage>> {
        self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// A loaded Vulkan library and an instance created from it.
pub struct Instance {
    // Field order matters only for clarity: `Drop` destroys the messenger and instance
    // explicitly; `entry` (the dlopened library) and the log box are dropped after that.
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    raw: ash::Instance,
    entry: ash::Entry,
    log: ValidationLog,
    // The debug callback's user data points here; boxed so the address is stable and kept
    // alive until after `vkDestroyInstance`, whose messages the chained messenger still sees.
    _callback_log: Box<ValidationLog>,
    validate: bool,
}

impl Instance {
    /// Loads libvulkan and creates a Vulkan 1.3 instance, with the validation layer if asked.
    pub fn new(validate: bool) -> Result<Self> {
        // SAFETY: loading the system Vulkan loader runs its initialisers; this is the
        // documented way to use ash's `loaded` feature.
        let entry = unsafe { ash::Entry::load() }.map_err(|source| RuntimeError::LoaderMissing { source })?;

        // SAFETY: entry is a valid loaded library.
        let loader_version = unsafe { entry.try_enumerate_instance_version() }
            .map_err(vk_error("vkEnumerateInstanceVersion"))?
            .unwrap_or(vk::API_VERSION_1_0);
        if loader_version < vk::API_VERSION_1_3 {
            return Err(RuntimeError::LoaderTooOld { found: super::conv::api_version_string(loader_version) });
        }

        if validate && !layer_available(&entry, VALIDATION_LAYER)? {
            return Err(RuntimeError::ValidationLayerMissing { layer: "VK_LAYER_KHRONOS_validation" });
        }

        let log = ValidationLog::default();
        let callback_log = Box::new(log.clone());
        let app_info = vk::ApplicationInfo::default()
            .application_name(c"downpour")
            .engine_name(c"downpour")
            .api_version(vk::API_VERSION_1_3);

        let layers = [VALIDATION_LAYER.as_ptr()];
        let extensions = [ash::ext::debug_utils::NAME.as_ptr(), ash::ext::validation_features::NAME.as_ptr()];
        // Synchronization validation catches missing barriers, the bug class lavapipe (which
        // executes in order) would otherwise hide until the code meets a real GPU.
        let enabled_checks = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_checks);
        let mut messenger_info = messenger_create_info(&callback_log);
        let mut create_info = vk::InstanceCreateInfo::default().application_info(&app_info);
        if validate {
            create_info = create_info
                .enabled_layer_names(&layers)
                .enabled_extension_names(&extensions)
                .push_next(&mut messenger_info)
                .push_next(&mut features);
        }

        // SAFETY: all pointers in create_info reference locals that outlive the call.
        let raw = unsafe { entry.create_instance(&create_info, None) }.map_err(|result| {
            if result == vk::Result::ERROR_INCOMPATIBLE_DRIVER {
                RuntimeError::NoDevice
            } else {
                vk_error("vkCreateInstance")(result)
            }
        })?;

        let debug = if validate {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &raw);
            let info = messenger_create_info(&callback_log);
            // SAFETY: the instance is valid; the user data box outlives the messenger.
            match unsafe { loader.create_debug_utils_messenger(&info, None) } {
                Ok(messenger) => Some((loader, messenger)),
                Err(result) => {
                    // SAFETY: nothing was created from the instance yet.
                    unsafe { raw.destroy_instance(None) };
                    return Err(vk_error("vkCreateDebugUtilsMessengerEXT")(result));
                }
            }
        } else {
            None
        };

        Ok(Self { debug, raw, entry, log, _callback_log: callback_log, validate })
    }

    pub fn raw(&self) -> &ash::Instance {
        &self.raw
    }

    pub fn entry(&self) -> &ash::Entry {
        &self.entry
    }

    /// Whether the validation layer is enabled on this instance.
    pub fn validates(&self) -> bool {
        self.validate
    }

    /// The shared list validation messages are recorded into.
    pub fn validation_log(&self) -> &ValidationLog {
        &self.log
    }

    /// Every warning and error recorded so far (always empty without validation).
    pub fn validation_messages(&self) -> Vec<ValidationMessage> {
        self.log.messages()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every child object (devices) is destroyed before the instance is dropped:
        // `DeviceShared` owns its `Instance` and destroys the logical device first.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}

fn layer_available(entry: &ash::Entry, name: &CStr) -> Result<bool> {
    // SAFETY: entry is a valid loaded library.
    let layers = unsafe { entry.enumerate_instance_layer_properties() }
        .map_err(vk_error("vkEnumerateInstanceLayerProperties"))?;
    Ok(layers.iter().any(|layer| layer.layer_name_as_c_str().is_ok_and(|n| n == name)))
}

fn messenger_create_info(log: &ValidationLog) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(record_message))
        .user_data(log as *const ValidationLog as *mut c_void)
}

/// Debug-utils callback: appends the message to the `ValidationLog` behind `user_data`.
unsafe extern "system" fn record_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    if user_data.is_null() || data.is_null() {
        return vk::FALSE;
    }
    // SAFETY: user_data is the boxed ValidationLog set in `messenger_create_info`, alive for
    // the messenger's lifetime; data is valid for the duration of the callback.
    let (log, data) = unsafe { (&*(user_data as *const ValidationLog), &*data) };
    let text = |s: Option<&CStr>| s.map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    // SAFETY: the layer passes NUL-terminated strings or null.
    let (id, message) = unsafe { (text(data.message_id_name_as_c_str()), text(data.message_as_c_str())) };
    let severity = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        MessageSeverity::Error
    } else {
        MessageSeverity::Warning
    };
    log.push(ValidationMessage { severity, id, text: message });
    // Returning FALSE is required: TRUE would abort the Vulkan call that triggered it.
    vk::FALSE
}
