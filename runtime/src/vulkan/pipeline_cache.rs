//! A persistent `VkPipelineCache`, loaded from and saved to a file.
//!
//! Drivers compile SPIR-V to machine code at pipeline creation; the cache keeps that work
//! across runs. A file written by another driver, device or version is not handed to the
//! driver: its header is checked against this device first (vendor, device id and pipeline
//! cache UUID, as the spec defines the header), and a mismatch or a truncated file starts an
//! empty cache. Saving writes a temporary file beside the target and renames it over, so an
//! interrupted run never leaves a half-written cache.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ash::vk;

use super::deferred::Retired;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};

/// Where the initial contents of a [`PipelineCache`] came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CacheOrigin {
    /// Loaded from the file.
    Loaded { bytes: usize },
    /// No file existed.
    Empty,
    /// A file existed but was not for this device or was damaged; it will be overwritten.
    Rejected { reason: String },
}

pub struct PipelineCache {
    shared: Arc<DeviceShared>,
    raw: vk::PipelineCache,
    origin: CacheOrigin,
}

impl PipelineCache {
    /// An empty cache.
    pub fn new(device: &Device) -> Result<Self> {
        Self::create(device, &[], CacheOrigin::Empty)
    }

    /// A cache seeded from `path` when it holds data for this device; otherwise empty.
    pub fn load(device: &Device, path: &Path) -> Result<Self> {
        // A cache is never larger than a pack of SPIR-V would make it.
        let data = match downpour_dsl::files::read_regular(path, downpour_dsl::files::MAX_PACK_BYTES) {
            Ok(data) => data,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Self::new(device),
            Err(source) => return Err(RuntimeError::Io { path: path.to_owned(), source }),
        };
        match check_header(&data, &device.shared.properties) {
            Ok(()) => {
                let bytes = data.len();
                Self::create(device, &data, CacheOrigin::Loaded { bytes })
            }
            Err(reason) => Self::create(device, &[], CacheOrigin::Rejected { reason }),
        }
    }

    fn create(device: &Device, data: &[u8], origin: CacheOrigin) -> Result<Self> {
        let info = vk::PipelineCacheCreateInfo::default().initial_data(data);
        // SAFETY: the device is valid; data was checked to carry this device's header.
        let raw = unsafe { device.shared.raw.create_pipeline_cache(&info, None) }
            .map_err(vk_error("vkCreatePipelineCache"))?;
        Ok(Self { shared: Arc::clone(&device.shared), raw, origin })
    }

    pub fn raw(&self) -> vk::PipelineCache {
        self.raw
    }

    pub fn origin(&self) -> &CacheOrigin {
        &self.origin
    }

    /// The cache's current contents, as the driver serialises them.
    pub fn data(&self) -> Result<Vec<u8>> {
        // SAFETY: the cache belongs to this device.
        unsafe { self.shared.raw.get_pipeline_cache_data(self.raw) }.map_err(vk_error("vkGetPipelineCacheData"))
    }

    /// Writes the contents to `path` atomically (temporary file, then rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        write_atomically(path, &self.data()?)
    }
}

impl Drop for PipelineCache {
    fn drop(&mut self) {
        self.shared.retire(Retired::PipelineCache(self.raw));
    }
}

/// Checks the header `vkGetPipelineCacheData` writes (`VkPipelineCacheHeaderVersionOne`).
fn check_header(data: &[u8], props: &vk::PhysicalDeviceProperties) -> Result<(), String> {
    const HEADER_BYTES: usize = 16 + vk::UUID_SIZE;
    if data.len() < HEADER_BYTES {
        return Err(format!("{} bytes is shorter than a cache header", data.len()));
    }
    let word = |i: usize| u32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]]);
    let (length, version, vendor, device) = (word(0), word(4), word(8), word(12));
    if (length as usize) < HEADER_BYTES || length as usize > data.len() {
        return Err(format!("header length {length} is invalid"));
    }
    if version != vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32 {
        return Err(format!("header version {version} is unknown"));
    }
    if vendor != props.vendor_id || device != props.device_id {
        return Err(format!(
            "written for vendor {vendor:#x} device {device:#x}, this is vendor {:#x} device {:#x}",
            props.vendor_id, props.device_id
        ));
    }
    if data[16..HEADER_BYTES] != props.pipeline_cache_uuid {
        return Err("written by another driver version (pipeline cache UUID differs)".to_owned());
    }
    Ok(())
}

/// Writes `bytes` to a temporary file in `path`'s directory, syncs it and renames it over
/// `path`, so readers see either the old file or the complete new one.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let io_error = |path: &Path| {
        let path = path.to_owned();
        move |source| RuntimeError::Io { path, source }
    };
    let file_name = path.file_name().ok_or_else(|| RuntimeError::Io {
        path: path.to_owned(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name"),
    })?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(file_name);
    temp_name.push(format!(".{}.tmp", std::process::id()));
    let temp: PathBuf = path.with_file_name(temp_name);
    let written = std::fs::File::create(&temp).and_then(|mut file| {
        file.write_all(bytes)?;
        file.sync_all()
    });
    if let Err(source) = written {
        let _ = std::fs::remove_file(&temp);
        return Err(io_error(&temp)(source));
    }
    std::fs::rename(&temp, path).map_err(|source| {
        let _ = std::fs::remove_file(&temp);
        io_error(path)(source)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn props() -> vk::PhysicalDeviceProperties {
        vk::PhysicalDeviceProperties {
            vendor_id: 0x10005,
            device_id: 7,
            pipeline_cache_uuid: [3; vk::UUID_SIZE],
            ..Default::default()
        }
    }

    fn header(vendor: u32, uuid: u8) -> Vec<u8> {
        let mut data = Vec::new();
        for word in [32u32, 1, vendor, 7] {
            data.extend_from_slice(&word.to_le_bytes());
        }
        data.extend_from_slice(&[uuid; vk::UUID_SIZE]);
        data
    }

    #[test]
    fn header_must_match_device() {
        assert_eq!(check_header(&header(0x10005, 3), &props()), Ok(()));
        assert!(check_header(&header(0x10de, 3), &props()).unwrap_err().contains("vendor 0x10de"));
        assert!(check_header(&header(0x10005, 4), &props()).unwrap_err().contains("UUID"));
        assert!(check_header(&header(0x10005, 3)[..20], &props()).is_err());
    }

    #[test]
    fn atomic_write_replaces_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pipelines.bin");
        write_atomically(&path, b"first").unwrap();
        write_atomically(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(leftovers, 1, "temporary file left behind");
    }
}
