//! Device memory: allocation through `gpu-allocator` and accounting by category.
//!
//! Why `gpu-allocator`: Vulkan caps the number of live `vkAllocateMemory` objects (as low as
//! 4096) and each one is slow, so resources must be sub-allocated from large blocks; memory
//! types must be chosen per use (device-local, upload, read-back) on every vendor's heap
//! layout; host-visible blocks should stay mapped. `gpu-allocator` does all three, is pure Rust
//! (no C++ build like VMA bindings), and its 0.28 release is built against ash 0.38.
//!
//! Accounting counts the bytes each resource asked for (its `VkMemoryRequirements::size`)
//! under one [`MemoryCategory`], from allocation until the memory is actually freed (after
//! deferred destruction), so the number reflects what the device really holds. The ToyShop
//! chapter budgets 256 MB; the frame layer compares [`MemoryUsage::total`] against it.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;

use super::error::{Result, RuntimeError};

/// What a piece of device memory is for, in the terms of the chapter's memory budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MemoryCategory {
    /// Images rendered into: colour, depth and storage targets of the frame graph.
    RenderTarget,
    /// Images sampled but not rendered into: albedo, lightmaps, normal maps.
    Texture,
    /// Vertex, index, uniform, storage, upload and read-back buffers.
    Buffer,
}

/// Bytes of device memory currently held, per category.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryUsage {
    pub render_targets: u64,
    pub textures: u64,
    pub buffers: u64,
}

impl MemoryUsage {
    pub fn total(&self) -> u64 {
        self.render_targets + self.textures + self.buffers
    }
}

/// Live byte counters per category.
#[derive(Debug, Default)]
pub(crate) struct MemoryAccounting {
    render_targets: AtomicU64,
    textures: AtomicU64,
    buffers: AtomicU64,
}

impl MemoryAccounting {
    fn counter(&self, category: MemoryCategory) -> &AtomicU64 {
        match category {
            MemoryCategory::RenderTarget => &self.render_targets,
            MemoryCategory::Texture => &self.textures,
            MemoryCategory::Buffer => &self.buffers,
        }
    }

    pub fn usage(&self) -> MemoryUsage {
        MemoryUsage {
            render_targets: self.render_targets.load(Ordering::Relaxed),
            textures: self.textures.load(Ordering::Relaxed),
            buffers: self.buffers.load(Ordering::Relaxed),
        }
    }
}

/// A sub-allocation together with what it is accounted as.
#[derive(Debug)]
pub(crate) struct DeviceMemory {
    pub allocation: Allocation,
    pub category: MemoryCategory,
    pub bytes: u64,
}

/// The allocator and the counters, behind one lock for the allocator's `&mut` API.
pub(crate) struct MemoryAllocator {
    // `None` only during device teardown, after which nothing may allocate.
    allocator: Mutex<Option<Allocator>>,
    pub accounting: MemoryAccounting,
}

impl MemoryAllocator {
    pub fn new(allocator: Allocator) -> Self {
        Self { allocator: Mutex::new(Some(allocator)), accounting: MemoryAccounting::default() }
    }

    pub fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
        category: MemoryCategory,
    ) -> Result<DeviceMemory> {
        let mut guard = self.lock();
        let allocator = guard.as_mut().ok_or_else(|| RuntimeError::InvalidDescription {
            what: "allocation",
            reason: "the device is being destroyed".to_owned(),
        })?;
        let allocation = allocator
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|source| RuntimeError::Allocation { name: name.to_owned(), bytes: requirements.size, source })?;
        self.accounting.counter(category).fetch_add(requirements.size, Ordering::Relaxed);
        Ok(DeviceMemory { allocation, category, bytes: requirements.size })
    }

    pub fn free(&self, memory: DeviceMemory) {
        self.accounting.counter(memory.category).fetch_sub(memory.bytes, Ordering::Relaxed);
        if let Some(allocator) = self.lock().as_mut() {
            // Freeing can only fail for an allocation from another allocator, which the
            // raw layer never creates; there is nothing useful to do with that error here.
            let _ = allocator.free(memory.allocation);
        }
    }

    /// Drops the allocator, returning its memory blocks; must run before `vkDestroyDevice`.
    pub fn shut_down(&self) {
        self.lock().take();
    }

    /// Forgets the allocator without freeing its blocks: for a hung device, whose GPU may
    /// still be writing to them.
    pub fn leak(&self) {
        if let Some(allocator) = self.lock().take() {
            std::mem::forget(allocator);
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Allocator>> {
        self.allocator.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}
