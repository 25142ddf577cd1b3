//! Buffers: device-local, upload (host to device) and read-back (device to host).
//!
//! A [`BufferDesc`] is a plain value (size, usage, where it lives) that can key a cache. Host
//! visible buffers stay mapped for their whole life; gpu-allocator picks host-coherent memory
//! for both [`BufferLocation::Upload`] and [`BufferLocation::Readback`], so reads and writes
//! through the mapping need no explicit flush or invalidate.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::deferred::Retired;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};
use super::memory::{DeviceMemory, MemoryCategory};

/// Where a buffer's memory lives, by how it is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BufferLocation {
    /// Fastest for the GPU; not mappable. Filled by copies or shaders.
    DeviceLocal,
    /// Mapped, written by the CPU and read by the GPU (uniforms, staging for uploads).
    Upload,
    /// Mapped, written by the GPU and read by the CPU (results, screenshots).
    Readback,
}

impl BufferLocation {
    fn memory_location(self) -> MemoryLocation {
        match self {
            Self::DeviceLocal => MemoryLocation::GpuOnly,
            Self::Upload => MemoryLocation::CpuToGpu,
            Self::Readback => MemoryLocation::GpuToCpu,
        }
    }
}

/// What buffer to create.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BufferDesc {
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub location: BufferLocation,
}

impl BufferDesc {
    pub fn new(size: u64, usage: vk::BufferUsageFlags, location: BufferLocation) -> Self {
        Self { size, usage, location }
    }

    /// A mapped buffer a copy or shader writes and the CPU reads.
    pub fn readback(size: u64) -> Self {
        Self::new(
            size,
            vk::BufferUsageFlags::TRANSFER_DST | vk::BufferUsageFlags::STORAGE_BUFFER,
            BufferLocation::Readback,
        )
    }

    /// A mapped buffer the CPU fills and a copy or shader reads.
    pub fn upload(size: u64) -> Self {
        Self::new(
            size,
            vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::UNIFORM_BUFFER,
            BufferLocation::Upload,
        )
    }
}

/// A buffer and its memory; dropping it retires both to the current frame.
pub struct Buffer {
    shared: Arc<DeviceShared>,
    raw: vk::Buffer,
    // `None` only after `Drop` took it.
    memory: Option<DeviceMemory>,
    desc: BufferDesc,
}

impl Buffer {
    pub fn new(device: &Device, name: &str, desc: BufferDesc) -> Result<Self> {
        if desc.size == 0 {
            return Err(RuntimeError::InvalidDescription { what: "buffer", reason: format!("`{name}` has size 0") });
        }
        let shared = &device.shared;
        let info =
            vk::BufferCreateInfo::default().size(desc.size).usage(desc.usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: the device is valid and info is fully initialised.
        let raw = unsafe { shared.raw.create_buffer(&info, None) }.map_err(vk_error("vkCreateBuffer"))?;
        // From here on, dropping `buffer` retires the handle (and memory, once bound).
        let mut buffer = Self { shared: Arc::clone(shared), raw, memory: None, desc };
        // SAFETY: raw was just created from this device.
        let requirements = unsafe { shared.raw.get_buffer_memory_requirements(raw) };
        let memory = buffer.memory.insert(shared.memory.allocate(
            name,
            requirements,
            desc.location.memory_location(),
            true,
            MemoryCategory::Buffer,
        )?);
        // SAFETY: the allocation satisfies `requirements` and is bound to nothing else.
        unsafe { shared.raw.bind_buffer_memory(raw, memory.allocation.memory(), memory.allocation.offset()) }
            .map_err(vk_error("vkBindBufferMemory"))?;
        Ok(buffer)
    }

    pub fn raw(&self) -> vk::Buffer {
        self.raw
    }

    pub fn desc(&self) -> &BufferDesc {
        &self.desc
    }

    pub fn size(&self) -> u64 {
        self.desc.size
    }

    /// The mapped contents of an upload or read-back buffer.
    ///
    /// Only meaningful once the GPU work that wrote it has completed (a fence was waited for).
    pub fn mapped(&self) -> Result<&[u8]> {
        self.check_host_visible()?;
        let size = self.desc.size as usize;
        self.memory
            .as_ref()
            .and_then(|m| m.allocation.mapped_slice())
            .map(|slice| &slice[..size.min(slice.len())])
            .ok_or_else(|| self.not_mapped())
    }

    /// Copies `bytes` into an upload or read-back buffer at `offset`.
    pub fn write(&mut self, offset: u64, bytes: &[u8]) -> Result<()> {
        self.check_host_visible()?;
        let size = self.desc.size;
        let end = offset.checked_add(bytes.len() as u64);
        if end.is_none_or(|end| end > size) {
            return Err(RuntimeError::InvalidDescription {
                what: "buffer write",
                reason: format!("{} bytes at offset {offset} do not fit a {size}-byte buffer", bytes.len()),
            });
        }
        let not_mapped = self.not_mapped();
        let slice = self.memory.as_mut().and_then(|m| m.allocation.mapped_slice_mut()).ok_or(not_mapped)?;
        let start = offset as usize;
        slice[start..start + bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    // Decided by location, not by whether the memory happens to be mapped: on lavapipe and
    // integrated GPUs device-local memory is host visible too, and code that relied on that
    // would break on a discrete GPU.
    fn check_host_visible(&self) -> Result<()> {
        match self.desc.location {
            BufferLocation::DeviceLocal => Err(self.not_mapped()),
            BufferLocation::Upload | BufferLocation::Readback => Ok(()),
        }
    }

    fn not_mapped(&self) -> RuntimeError {
        RuntimeError::InvalidDescription {
            what: "buffer access",
            reason: format!("a {:?} buffer is not host-visible; use Upload or Readback", self.desc.location),
        }
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        self.shared.retire(Retired::Buffer(self.raw, self.memory.take()));
    }
}
