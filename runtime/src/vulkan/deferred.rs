//! Deferred destruction: Vulkan objects dropped while a frame in flight may still use them.
//!
//! Dropping a resource wrapper never destroys its handle on the spot. It pushes a [`Retired`]
//! entry onto the list of the frame being recorded; [`FrameRing`] keeps one list and one fence
//! per frame in flight, and a list is released only after its frame's fence has signalled,
//! i.e. once the GPU has finished every command submitted up to the end of that frame. This is
//! the one module that calls `vkDestroy*` on resources (besides the device's own teardown).

use ash::vk;

use super::memory::{DeviceMemory, MemoryAllocator};

/// A handle waiting for the GPU to finish with it.
#[derive(Debug)]
pub(crate) enum Retired {
    Buffer(vk::Buffer, Option<DeviceMemory>),
    Image(vk::Image, Option<DeviceMemory>),
    ImageView(vk::ImageView),
    Sampler(vk::Sampler),
    Pipeline(vk::Pipeline),
    PipelineLayout(vk::PipelineLayout),
    DescriptorSetLayout(vk::DescriptorSetLayout),
    DescriptorPool(vk::DescriptorPool),
    QueryPool(vk::QueryPool),
    PipelineCache(vk::PipelineCache),
}

/// Destroys retired handles and returns their memory.
///
/// # Safety
/// The GPU must have finished every command that uses these handles.
pub(crate) unsafe fn release(device: &ash::Device, memory: &MemoryAllocator, retired: Vec<Retired>) {
    for item in retired {
        // SAFETY: guaranteed by the caller; each handle was created from `device`.
        unsafe {
            match item {
                Retired::Buffer(raw, mem) => {
                    device.destroy_buffer(raw, None);
                    if let Some(mem) = mem {
                        memory.free(mem);
                    }
                }
                Retired::Image(raw, mem) => {
                    device.destroy_image(raw, None);
                    if let Some(mem) = mem {
                        memory.free(mem);
                    }
                }
                Retired::ImageView(raw) => device.destroy_image_view(raw, None),
                Retired::Sampler(raw) => device.destroy_sampler(raw, None),
                Retired::Pipeline(raw) => device.destroy_pipeline(raw, None),
                Retired::PipelineLayout(raw) => device.destroy_pipeline_layout(raw, None),
                Retired::DescriptorSetLayout(raw) => device.destroy_descriptor_set_layout(raw, None),
                Retired::DescriptorPool(raw) => device.destroy_descriptor_pool(raw, None),
                Retired::QueryPool(raw) => device.destroy_query_pool(raw, None),
                Retired::PipelineCache(raw) => device.destroy_pipeline_cache(raw, None),
            }
        }
    }
}

/// One frame in flight: its fence and what was dropped while it was being recorded.
#[derive(Debug)]
struct FrameSlot {
    fence: vk::Fence,
    /// Whether `fence` has been submitted and not yet waited for.
    pending: bool,
    retired: Vec<Retired>,
}

/// The ring of frames in flight.
#[derive(Debug)]
pub(crate) struct FrameRing {
    slots: Vec<FrameSlot>,
    current: usize,
    frame_number: u64,
}

impl FrameRing {
    pub fn new(fences: Vec<vk::Fence>) -> Self {
        Self {
            slots: fences.into_iter().map(|fence| FrameSlot { fence, pending: false, retired: Vec::new() }).collect(),
            current: 0,
            frame_number: 0,
        }
    }

    pub fn retire(&mut self, item: Retired) {
        self.slots[self.current].retired.push(item);
    }

    pub fn frame_number(&self) -> u64 {
        self.frame_number
    }

    /// The fence that marks the end of the frame being recorded, and marks it pending.
    pub fn finish_current(&mut self) -> vk::Fence {
        let slot = &mut self.slots[self.current];
        slot.pending = true;
        slot.fence
    }

    /// Moves to the next slot; returns its fence if it must be waited for before reuse.
    pub fn advance(&mut self) -> Option<vk::Fence> {
        self.current = (self.current + 1) % self.slots.len();
        self.frame_number += 1;
        let slot = &self.slots[self.current];
        slot.pending.then_some(slot.fence)
    }

    /// Marks the current slot's fence as waited for and hands back its retired list.
    pub fn take_current(&mut self) -> Vec<Retired> {
        let slot = &mut self.slots[self.current];
        slot.pending = false;
        std::mem::take(&mut slot.retired)
    }

    /// Every retired handle of every slot; only valid to release once the device is idle.
    pub fn take_all(&mut self) -> Vec<Retired> {
        self.slots
            .iter_mut()
            .flat_map(|slot| {
                slot.pending = false;
                std::mem::take(&mut slot.retired)
            })
            .collect()
    }

    /// Fences submitted and not yet waited for.
    pub fn pending_fences(&self) -> Vec<vk::Fence> {
        self.slots.iter().filter(|s| s.pending).map(|s| s.fence).collect()
    }

    pub fn fences(&self) -> impl Iterator<Item = vk::Fence> + '_ {
        self.slots.iter().map(|s| s.fence)
    }
}
