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
//! chapter budgets 256 MB; a render sets the scene's budget on the device
//! ([`super::Device::set_memory_budget`]) and an allocation that would pass it is refused
//! before it is made, naming the largest holders.

use std::collections::HashMap;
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
    /// What it was allocated as, for the holders' list.
    pub name: String,
}

/// The allocator and the counters, behind one lock for the allocator's `&mut` API.
pub(crate) struct MemoryAllocator {
    // `None` only during device teardown, after which nothing may allocate.
    allocator: Mutex<Option<Allocator>>,
    pub accounting: MemoryAccounting,
    /// Bytes the accounted total may reach; `u64::MAX` until a budget is set.
    budget: AtomicU64,
    /// Live bytes by allocation name, to name the largest holders when the budget refuses.
    holders: Mutex<HashMap<String, u64>>,
}

impl MemoryAllocator {
    pub fn new(allocator: Allocator) -> Self {
        Self {
            allocator: Mutex::new(Some(allocator)),
            accounting: MemoryAccounting::default(),
            budget: AtomicU64::new(u64::MAX),
            holders: Mutex::new(HashMap::new()),
        }
    }

    pub fn set_budget(&self, bytes: u64) {
        self.budget.store(bytes, Ordering::Relaxed);
    }

    pub fn budget(&self) -> u64 {
        self.budget.load(Ordering::Relaxed)
    }

    /// The `n` largest live holders, by name, largest first.
    fn largest(&self, n: usize) -> Vec<(String, u64)> {
        let holders = self.holders.lock().unwrap_or_else(|p| p.into_inner());
        let mut all: Vec<(String, u64)> = holders.iter().map(|(k, v)| (k.clone(), *v)).collect();
        all.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        all.truncate(n);
        all
    }

    pub fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
        category: MemoryCategory,
    ) -> Result<DeviceMemory> {
        let used = self.accounting.usage().total();
        let budget = self.budget();
        if used.saturating_add(requirements.size) > budget {
            return Err(RuntimeError::OverBudget {
                name: name.to_owned(),
                bytes: requirements.size,
                used,
                budget,
                largest: self.largest(3),
            });
        }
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
        *self.holders.lock().unwrap_or_else(|p| p.into_inner()).entry(name.to_owned()).or_default() +=
            requirements.size;
        Ok(DeviceMemory { allocation, category, bytes: requirements.size, name: name.to_owned() })
    }

    pub fn free(&self, memory: DeviceMemory) {
        self.accounting.counter(memory.category).fetch_sub(memory.bytes, Ordering::Relaxed);
        {
            let mut holders = self.holders.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(held) = holders.get_mut(&memory.name) {
                *held = held.saturating_sub(memory.bytes);
                if *held == 0 {
                    holders.remove(&memory.name);
                }
            }
        }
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
