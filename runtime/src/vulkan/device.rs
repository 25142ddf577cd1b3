//! The logical device: queue, memory allocator, frames in flight and teardown.
//!
//! [`Device`] is the handle the rest of the runtime holds. Every resource wrapper keeps an
//! `Arc<DeviceShared>`, so the `VkDevice` outlives all of its objects, and a dropped resource
//! goes onto the current frame's retire list (see `deferred`). [`Device::next_frame`] marks the
//! end of a frame: it fences everything submitted so far and releases the list of the frame
//! that many frames ago, once its fence has signalled. Every wait is bounded by
//! [`DeviceOptions::timeout`]; a timeout or device loss becomes an error, never a hang. After a
//! timeout the device refuses new work; its teardown waits once more (bounded), and leaks the
//! device rather than destroy objects a still-running GPU may be using.

use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use gpu_allocator::{AllocationSizes, AllocatorDebugSettings};

use super::conv;
use super::deferred::{self, FrameRing, Retired};
use super::error::{vk_error, Result, RuntimeError};
use super::instance::{Instance, ValidationLog, ValidationMessage};
use super::memory::{MemoryAllocator, MemoryUsage};
use super::physical::{self, ApiVersion, DeviceInfo, DeviceSelector, PhysicalDevice};

/// How long any wait on the GPU may take before it is reported as a hang.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(10);

/// Frames the CPU may record ahead of the GPU; resources retire after this many frames.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// How to open a device.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct DeviceOptions {
    pub selector: DeviceSelector,
    /// Enable the Khronos validation layer and record its messages.
    pub validate: bool,
    /// Bound on every fence wait; exceeding it is [`RuntimeError::Timeout`].
    pub timeout: Duration,
}

impl Default for DeviceOptions {
    fn default() -> Self {
        Self { selector: DeviceSelector::Default, validate: false, timeout: DEFAULT_TIMEOUT }
    }
}

/// Lists the physical devices the Vulkan loader can see (what `downpour devices` prints).
pub fn list_devices(validate: bool) -> Result<Vec<DeviceInfo>> {
    let instance = Instance::new(validate)?;
    Ok(physical::enumerate(&instance)?.into_iter().map(|d| d.info).collect())
}

/// State shared by the device handle and every resource created from it.
pub(crate) struct DeviceShared {
    pub raw: ash::Device,
    pub physical: PhysicalDevice,
    pub properties: vk::PhysicalDeviceProperties,
    pub queue_family: u32,
    /// Valid bits of timestamps written on `queue`; 0 means no timestamp support.
    pub timestamp_valid_bits: u32,
    /// Whether `textureCompressionBC` is enabled (it is wherever the device has it).
    pub texture_compression_bc: bool,
    pub memory: MemoryAllocator,
    pub timeout: Duration,
    // vkQueueSubmit needs external synchronisation of the queue.
    queue: Mutex<vk::Queue>,
    frames: Mutex<FrameRing>,
    // Set when a wait timed out: new work is refused, and teardown must not block on the GPU
    // or destroy objects it may still be using.
    hung: AtomicBool,
    // Fences and command pools of submissions whose wait timed out; they may still be pending.
    abandoned: Mutex<Vec<(vk::Fence, vk::CommandPool)>>,
    // Dropped by hand, after the logical device, and not at all if the GPU hung.
    instance: ManuallyDrop<Instance>,
}

impl DeviceShared {
    pub fn instance(&self) -> &Instance {
        &self.instance
    }

    /// Queues a handle for destruction once the current frame's fence has signalled.
    pub fn retire(&self, item: Retired) {
        self.lock_frames().retire(item);
    }

    pub fn lock_queue(&self) -> MutexGuard<'_, vk::Queue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn lock_frames(&self) -> MutexGuard<'_, FrameRing> {
        self.frames.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits for `fence` within the device timeout.
    pub fn wait_fence(&self, fence: vk::Fence, what: &'static str) -> Result<()> {
        let nanos = u64::try_from(self.timeout.as_nanos()).unwrap_or(u64::MAX);
        // SAFETY: the fence belongs to this device.
        match unsafe { self.raw.wait_for_fences(&[fence], true, nanos) } {
            Ok(()) => Ok(()),
            Err(vk::Result::TIMEOUT) => {
                self.hung.store(true, Ordering::SeqCst);
                Err(RuntimeError::Timeout { what, timeout: self.timeout })
            }
            Err(result) => Err(vk_error(what)(result)),
        }
    }

    pub fn is_hung(&self) -> bool {
        self.hung.load(Ordering::SeqCst)
    }

    /// Keeps a timed-out submission's fence and pool until teardown can tell it has finished.
    pub fn abandon(&self, fence: vk::Fence, pool: vk::CommandPool) {
        self.abandoned.lock().unwrap_or_else(|p| p.into_inner()).push((fence, pool));
    }

    /// At teardown, gives submissions that timed out one last bounded wait. Returns whether
    /// the GPU is done with everything (or lost), so the device can be destroyed normally.
    fn settle_hung_work(&self) -> bool {
        if !self.is_hung() {
            return true;
        }
        let abandoned = std::mem::take(&mut *self.abandoned.lock().unwrap_or_else(|p| p.into_inner()));
        let mut fences: Vec<_> = abandoned.iter().map(|&(fence, _)| fence).collect();
        fences.extend(self.lock_frames().pending_fences());
        // Drop cannot report an error, so it waits at least the default timeout before
        // giving up, even when the device was opened with a shorter one.
        let grace = self.timeout.max(DEFAULT_TIMEOUT);
        let nanos = u64::try_from(grace.as_nanos()).unwrap_or(u64::MAX);
        // SAFETY: every fence belongs to this device.
        let waited = fences.is_empty()
            || matches!(
                unsafe { self.raw.wait_for_fences(&fences, true, nanos) },
                Ok(()) | Err(vk::Result::ERROR_DEVICE_LOST)
            );
        if !waited {
            return false;
        }
        // SAFETY: the fences signalled, so their command buffers are no longer pending.
        unsafe {
            for (fence, pool) in abandoned {
                self.raw.destroy_fence(fence, None);
                self.raw.destroy_command_pool(pool, None);
            }
        }
        self.hung.store(false, Ordering::SeqCst);
        true
    }

    fn wait_idle_and_release(&self) -> Result<()> {
        if self.is_hung() {
            return Err(RuntimeError::Timeout { what: "an earlier submission", timeout: self.timeout });
        }
        // SAFETY: the device is valid; the queue lock keeps submissions out meanwhile.
        let idle = {
            let _queue = self.lock_queue();
            unsafe { self.raw.device_wait_idle() }
        };
        idle.map_err(vk_error("vkDeviceWaitIdle"))?;
        let retired = self.lock_frames().take_all();
        // SAFETY: the device is idle, so no command uses any retired handle.
        unsafe { deferred::release(&self.raw, &self.memory, retired) };
        Ok(())
    }
}

impl Drop for DeviceShared {
    fn drop(&mut self) {
        if !self.settle_hung_work() {
            // vkDeviceWaitIdle could block forever and destroying objects the GPU may still
            // use is undefined behaviour; leaking the device (and the memory blocks the
            // allocator would otherwise free) is the only safe way out.
            self.memory.leak();
            return;
        }
        // A lost device makes this fail fast; either way nothing is executing after it.
        let _ = self.wait_idle_and_release();
        // SAFETY: the device is idle and every resource wrapper is gone (they hold this Arc).
        unsafe {
            for fence in self.lock_frames().fences() {
                self.raw.destroy_fence(fence, None);
            }
            self.memory.shut_down();
            self.raw.destroy_device(None);
            ManuallyDrop::drop(&mut self.instance);
        }
    }
}

/// An open Vulkan device with one graphics+compute queue.
#[derive(Clone)]
pub struct Device {
    pub(crate) shared: Arc<DeviceShared>,
}

impl Device {
    /// Opens the device `options.selector` picks, on a new instance.
    pub fn new(options: DeviceOptions) -> Result<Self> {
        let instance = Instance::new(options.validate)?;
        let physical = physical::select(&physical::enumerate(&instance)?, &options.selector)?;
        let shared = create_shared(instance, physical, options.timeout)?;
        Ok(Self { shared: Arc::new(shared) })
    }

    pub fn info(&self) -> &DeviceInfo {
        &self.shared.physical.info
    }

    pub fn limits(&self) -> &vk::PhysicalDeviceLimits {
        &self.shared.properties.limits
    }

    pub fn timeout(&self) -> Duration {
        self.shared.timeout
    }

    /// The raw ash device, for recording commands the raw layer does not wrap.
    pub fn raw(&self) -> &ash::Device {
        &self.shared.raw
    }

    pub fn queue_family(&self) -> u32 {
        self.shared.queue_family
    }

    /// The shared list validation messages are recorded into.
    pub fn validation_log(&self) -> &ValidationLog {
        self.shared.instance().validation_log()
    }

    /// Every validation warning and error recorded so far (empty without validation).
    pub fn validation_messages(&self) -> Vec<ValidationMessage> {
        self.shared.instance().validation_messages()
    }

    /// Whether the `textureCompressionBC` feature is enabled: the device has it.
    pub fn has_texture_compression_bc(&self) -> bool {
        self.shared.texture_compression_bc
    }

    /// Whether textures of `format` can be created here, filled by buffer copies and sampled
    /// with linear filtering across their mips (optimal tiling). A block-compressed format also
    /// needs the `textureCompressionBC` feature, which device creation enables where it exists.
    pub fn supports_texture_format(&self, format: vk::Format) -> bool {
        if conv::block_extent(format).is_some() && !self.shared.texture_compression_bc {
            return false;
        }
        let needed = vk::FormatFeatureFlags::SAMPLED_IMAGE
            | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR
            | vk::FormatFeatureFlags::TRANSFER_DST;
        let instance = self.shared.instance().raw();
        // SAFETY: the physical device belongs to this instance.
        let properties = unsafe { instance.get_physical_device_format_properties(self.shared.physical.raw, format) };
        properties.optimal_tiling_features.contains(needed)
    }

    /// Device memory currently held, by category.
    pub fn memory_usage(&self) -> MemoryUsage {
        self.shared.memory.accounting.usage()
    }

    /// Refuse any allocation that would take [`Device::memory_usage`]'s total past `bytes`
    /// ([`RuntimeError::OverBudget`], before anything is allocated); `u64::MAX` lifts it.
    pub fn set_memory_budget(&self, bytes: u64) {
        self.shared.memory.set_budget(bytes);
    }

    /// The budget [`Device::set_memory_budget`] set (`u64::MAX` when none is).
    pub fn memory_budget(&self) -> u64 {
        self.shared.memory.budget()
    }

    /// The number of frames ended with [`Device::next_frame`] so far.
    pub fn frame_number(&self) -> u64 {
        self.shared.lock_frames().frame_number()
    }

    /// Ends the current frame and starts the next one.
    ///
    /// Signals the current frame's fence after everything submitted so far, then waits (within
    /// the timeout) for the fence of the frame that last used the next slot and destroys what
    /// was dropped during that frame.
    pub fn next_frame(&self) -> Result<()> {
        let shared = &self.shared;
        let mut frames = shared.lock_frames();
        let fence = frames.finish_current();
        {
            let queue = shared.lock_queue();
            // SAFETY: an empty submission with a fence signals it once all earlier work on
            // the queue has completed; the fence is unsignalled (reset when last waited).
            unsafe { shared.raw.queue_submit(*queue, &[], fence) }.map_err(vk_error("vkQueueSubmit (end of frame)"))?;
        }
        if let Some(fence) = frames.advance() {
            shared.wait_fence(fence, "frame fence")?;
            // SAFETY: the fence was signalled and is not in use by a pending submission.
            unsafe { shared.raw.reset_fences(&[fence]) }.map_err(vk_error("vkResetFences"))?;
        }
        let retired = frames.take_current();
        drop(frames);
        // SAFETY: the fence of the frame these were retired in has signalled.
        unsafe { deferred::release(&shared.raw, &shared.memory, retired) };
        Ok(())
    }

    /// Waits until the GPU is idle and destroys everything retired so far.
    pub fn wait_idle(&self) -> Result<()> {
        self.shared.wait_idle_and_release()
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // Resources may outlive this handle; they keep the shared state alive, and its own
        // drop destroys the device once the last of them is gone.
        let _ = self.shared.wait_idle_and_release();
    }
}

fn create_shared(instance: Instance, physical: PhysicalDevice, timeout: Duration) -> Result<DeviceShared> {
    let raw_instance = instance.raw();
    let name = physical.info.name.clone();
    let vulkan_1_3 = ApiVersion { major: 1, minor: 3, patch: 0 };
    if physical.info.api_version < vulkan_1_3 {
        return Err(RuntimeError::MissingFeature { device: name, feature: "Vulkan 1.3" });
    }

    // SAFETY: the physical device handle came from this instance.
    let families = unsafe { raw_instance.get_physical_device_queue_family_properties(physical.raw) };
    let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    let (queue_family, family) = families
        .iter()
        .enumerate()
        .find(|(_, f)| f.queue_flags.contains(wanted))
        .ok_or_else(|| RuntimeError::NoQueueFamily { device: name.clone() })?;
    let queue_family = queue_family as u32;

    let mut supported13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut supported = vk::PhysicalDeviceFeatures2::default().push_next(&mut supported13);
    // SAFETY: as above; the instance is Vulkan 1.3.
    unsafe { raw_instance.get_physical_device_features2(physical.raw, &mut supported) };
    // Optional: without it textures stay uncompressed (`scene_gpu::BlockSupport`).
    let texture_compression_bc = supported.features.texture_compression_bc == vk::TRUE;
    for (present, feature) in
        [(supported13.dynamic_rendering, "dynamicRendering"), (supported13.synchronization2, "synchronization2")]
    {
        if present == vk::FALSE {
            return Err(RuntimeError::MissingFeature { device: name, feature });
        }
    }

    let priorities = [1.0];
    let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
    let mut enabled13 = vk::PhysicalDeviceVulkan13Features::default().dynamic_rendering(true).synchronization2(true);
    let core = vk::PhysicalDeviceFeatures::default().texture_compression_bc(texture_compression_bc);
    let mut enabled = vk::PhysicalDeviceFeatures2::default().features(core).push_next(&mut enabled13);
    let create_info = vk::DeviceCreateInfo::default().queue_create_infos(&queues).push_next(&mut enabled);
    // SAFETY: create_info references locals that outlive the call.
    let raw =
        unsafe { raw_instance.create_device(physical.raw, &create_info, None) }.map_err(vk_error("vkCreateDevice"))?;
    // From here on, `raw` must be destroyed on every error path.
    let destroy_raw = |raw: &ash::Device| unsafe { raw.destroy_device(None) };

    // SAFETY: queue 0 of this family was requested above.
    let queue = unsafe { raw.get_device_queue(queue_family, 0) };
    // SAFETY: as above.
    let properties = unsafe { raw_instance.get_physical_device_properties(physical.raw) };

    let allocator = match Allocator::new(&AllocatorCreateDesc {
        instance: raw_instance.clone(),
        device: raw.clone(),
        physical_device: physical.raw,
        debug_settings: AllocatorDebugSettings::default(),
        buffer_device_address: false,
        // Smaller first blocks than the defaults: lavapipe backs device memory with host RAM,
        // and a test device needs only a few megabytes.
        allocation_sizes: AllocationSizes::new(32 << 20, 8 << 20)
            .with_max_device_memblock_size(256 << 20)
            .with_max_host_memblock_size(64 << 20),
    }) {
        Ok(allocator) => allocator,
        Err(source) => {
            destroy_raw(&raw);
            return Err(RuntimeError::Allocation { name: "memory allocator".to_owned(), bytes: 0, source });
        }
    };

    let mut fences = Vec::with_capacity(FRAMES_IN_FLIGHT);
    for _ in 0..FRAMES_IN_FLIGHT {
        // SAFETY: the device is valid.
        match unsafe { raw.create_fence(&vk::FenceCreateInfo::default(), None) } {
            Ok(fence) => fences.push(fence),
            Err(result) => {
                // SAFETY: nothing uses these fences yet.
                unsafe {
                    for fence in fences {
                        raw.destroy_fence(fence, None);
                    }
                }
                drop(allocator);
                destroy_raw(&raw);
                return Err(vk_error("vkCreateFence")(result));
            }
        }
    }

    Ok(DeviceShared {
        timestamp_valid_bits: family.timestamp_valid_bits,
        texture_compression_bc,
        raw,
        physical,
        properties,
        queue_family,
        memory: MemoryAllocator::new(allocator),
        timeout,
        queue: Mutex::new(queue),
        frames: Mutex::new(FrameRing::new(fences)),
        hung: AtomicBool::new(false),
        abandoned: Mutex::new(Vec::new()),
        instance: ManuallyDrop::new(instance),
    })
}
