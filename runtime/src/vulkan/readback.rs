//! Reading rendered images back to the host and writing them as PNG.
//!
//! This is how headless rendering produces output: the final tone-mapped RGBA8 target is
//! copied into a read-back buffer, the fence is waited for, and the tightly packed rows are
//! encoded with the `png` crate. The file is written atomically like every other output.

use std::path::Path;

use super::barrier::Access;
use super::buffer::{Buffer, BufferDesc};
use super::conv;
use super::device::Device;
use super::error::{Result, RuntimeError};
use super::image::Image;
use super::pipeline_cache::write_atomically;

/// Tightly packed 8-bit RGBA pixels, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rgba8Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

impl Rgba8Image {
    /// The pixel at `(x, y)`, or `None` outside the image.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = ((y as usize) * (self.width as usize) + x as usize) * 4;
        self.pixels.get(i..i + 4).map(|p| [p[0], p[1], p[2], p[3]])
    }
}

/// Copies mip 0 of an `R8G8B8A8_UNORM`/`_SRGB` image to the host.
///
/// `current` is how the image was last used; afterwards it is in [`Access::TransferRead`].
pub fn read_rgba8(device: &Device, image: &Image, current: Access) -> Result<Rgba8Image> {
    let desc = *image.desc();
    if !conv::is_rgba8(desc.format) {
        return Err(RuntimeError::UnsupportedReadbackFormat { format: desc.format });
    }
    let bytes = u64::from(desc.width) * u64::from(desc.height) * 4;
    let readback = Buffer::new(device, "rgba8 read-back", BufferDesc::readback(bytes))?;
    device.submit_and_wait("image read-back", |rec| {
        rec.transition(image, current, Access::TransferRead);
        rec.copy_image_to_buffer(image, &readback);
        rec.memory_barrier(Access::TransferWrite, Access::HostRead);
        Ok(())
    })?;
    Ok(Rgba8Image { width: desc.width, height: desc.height, pixels: readback.mapped()?.to_vec() })
}

/// Encodes `image` as an 8-bit RGBA PNG and writes it to `path` atomically.
pub fn write_png(path: &Path, image: &Rgba8Image) -> Result<()> {
    let encode_error = |source| RuntimeError::PngEncode { path: path.to_owned(), source };
    let mut encoded = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut encoded, image.width, image.height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(encode_error)?;
        writer.write_image_data(&image.pixels).map_err(encode_error)?;
        writer.finish().map_err(encode_error)?;
    }
    write_atomically(path, &encoded)
}

/// Reads `image` back and writes it to `path` as PNG; returns the pixels too.
pub fn save_png(device: &Device, image: &Image, current: Access, path: &Path) -> Result<Rgba8Image> {
    let pixels = read_rgba8(device, image, current)?;
    write_png(path, &pixels)?;
    Ok(pixels)
}
