//! Images (2D and cube) and their views.
//!
//! An [`ImageDesc`] is a plain value: kind, format, size, mip count and usage. Its memory
//! category follows from the usage: anything rendered into is a render target, anything else a
//! texture, which is how the chapter's memory budget splits them. Every image gets a default
//! view covering all of it (a cube view for cube maps); [`Image::create_view`] makes others,
//! e.g. one face of a cube map to render the taxi's reflection into.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::conv;
use super::deferred::Retired;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};
use super::memory::{DeviceMemory, MemoryCategory};

/// The shape of an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageKind {
    /// One 2D layer.
    Flat,
    /// Six square 2D layers viewed as a cube (+X, -X, +Y, -Y, +Z, -Z).
    Cube,
}

/// What image to create.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ImageDesc {
    pub kind: ImageKind,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub mip_levels: u32,
    pub usage: vk::ImageUsageFlags,
}

impl ImageDesc {
    /// A 2D image with one mip level.
    pub fn flat(format: vk::Format, width: u32, height: u32, usage: vk::ImageUsageFlags) -> Self {
        Self { kind: ImageKind::Flat, format, width, height, mip_levels: 1, usage }
    }

    /// A cube map of `size`² faces with one mip level.
    pub fn cube(format: vk::Format, size: u32, usage: vk::ImageUsageFlags) -> Self {
        Self { kind: ImageKind::Cube, ..Self::flat(format, size, size, usage) }
    }

    /// A colour target that can also be sampled and read back (e.g. the HDR target).
    pub fn color_target(format: vk::Format, width: u32, height: u32) -> Self {
        Self::flat(
            format,
            width,
            height,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC,
        )
    }

    /// A depth target that can be sampled (e.g. the 16-bit shadow map).
    pub fn depth_target(format: vk::Format, width: u32, height: u32) -> Self {
        Self::flat(format, width, height, vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED)
    }

    pub fn with_mip_levels(self, mip_levels: u32) -> Self {
        Self { mip_levels, ..self }
    }

    pub fn layers(&self) -> u32 {
        match self.kind {
            ImageKind::Flat => 1,
            ImageKind::Cube => 6,
        }
    }

    pub fn aspect(&self) -> vk::ImageAspectFlags {
        conv::format_aspect(self.format)
    }

    pub fn extent(&self) -> vk::Extent2D {
        vk::Extent2D { width: self.width, height: self.height }
    }

    /// Render targets and textures are budgeted separately.
    pub fn category(&self) -> MemoryCategory {
        let rendered = vk::ImageUsageFlags::COLOR_ATTACHMENT
            | vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
            | vk::ImageUsageFlags::STORAGE;
        if self.usage.intersects(rendered) {
            MemoryCategory::RenderTarget
        } else {
            MemoryCategory::Texture
        }
    }

    fn check(&self, name: &str) -> Result<()> {
        let reason = if self.width == 0 || self.height == 0 {
            Some(format!("`{name}` is {}x{}", self.width, self.height))
        } else if self.kind == ImageKind::Cube && self.width != self.height {
            Some(format!("cube map `{name}` has non-square faces {}x{}", self.width, self.height))
        } else if self.mip_levels == 0 {
            Some(format!("`{name}` has 0 mip levels"))
        } else if self.usage.is_empty() {
            Some(format!("`{name}` has no usage"))
        } else {
            None
        };
        match reason {
            Some(reason) => Err(RuntimeError::InvalidDescription { what: "image", reason }),
            None => Ok(()),
        }
    }
}

/// Which part of an image a view covers, and how it is viewed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ViewDesc {
    pub view_type: vk::ImageViewType,
    pub base_mip: u32,
    pub mip_count: u32,
    pub base_layer: u32,
    pub layer_count: u32,
}

impl ViewDesc {
    /// One layer (e.g. a cube face) at mip 0, viewed as a 2D image.
    pub fn layer(layer: u32) -> Self {
        Self { view_type: vk::ImageViewType::TYPE_2D, base_mip: 0, mip_count: 1, base_layer: layer, layer_count: 1 }
    }
}

/// An image, its memory and its default view; dropping it retires all three.
pub struct Image {
    shared: Arc<DeviceShared>,
    raw: vk::Image,
    memory: Option<DeviceMemory>,
    view: vk::ImageView,
    desc: ImageDesc,
}

impl Image {
    pub fn new(device: &Device, name: &str, desc: ImageDesc) -> Result<Self> {
        desc.check(name)?;
        let shared = &device.shared;
        let flags = match desc.kind {
            ImageKind::Flat => vk::ImageCreateFlags::empty(),
            ImageKind::Cube => vk::ImageCreateFlags::CUBE_COMPATIBLE,
        };
        let info = vk::ImageCreateInfo::default()
            .flags(flags)
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D { width: desc.width, height: desc.height, depth: 1 })
            .mip_levels(desc.mip_levels)
            .array_layers(desc.layers())
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: the device is valid and info is fully initialised.
        let raw = unsafe { shared.raw.create_image(&info, None) }.map_err(|result| match result {
            vk::Result::ERROR_FORMAT_NOT_SUPPORTED => RuntimeError::InvalidDescription {
                what: "image",
                reason: format!("format {:?} is not supported for `{name}`", desc.format),
            },
            other => vk_error("vkCreateImage")(other),
        })?;
        // From here on, dropping `image` retires what has been created.
        let mut image = Self { shared: Arc::clone(shared), raw, memory: None, view: vk::ImageView::null(), desc };
        // SAFETY: raw was just created from this device.
        let requirements = unsafe { shared.raw.get_image_memory_requirements(raw) };
        let memory = image.memory.insert(shared.memory.allocate(
            name,
            requirements,
            MemoryLocation::GpuOnly,
            false,
            desc.category(),
        )?);
        // SAFETY: the allocation satisfies `requirements` and is bound to nothing else.
        unsafe { shared.raw.bind_image_memory(raw, memory.allocation.memory(), memory.allocation.offset()) }
            .map_err(vk_error("vkBindImageMemory"))?;
        let whole = ViewDesc {
            view_type: match desc.kind {
                ImageKind::Flat => vk::ImageViewType::TYPE_2D,
                ImageKind::Cube => vk::ImageViewType::CUBE,
            },
            base_mip: 0,
            mip_count: desc.mip_levels,
            base_layer: 0,
            layer_count: desc.layers(),
        };
        image.view = create_raw_view(shared, raw, &desc, &whole)?;
        Ok(image)
    }

    pub fn raw(&self) -> vk::Image {
        self.raw
    }

    /// The view of the whole image (cube view for cube maps).
    pub fn view(&self) -> vk::ImageView {
        self.view
    }

    pub fn desc(&self) -> &ImageDesc {
        &self.desc
    }

    pub fn extent(&self) -> vk::Extent2D {
        self.desc.extent()
    }

    /// The subresource range of the whole image.
    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: self.desc.aspect(),
            base_mip_level: 0,
            level_count: self.desc.mip_levels,
            base_array_layer: 0,
            layer_count: self.desc.layers(),
        }
    }

    /// A further view of part of this image. It must be dropped before the image is used for
    /// the last time; it is retired like any other resource.
    pub fn create_view(&self, desc: ViewDesc) -> Result<ImageView> {
        let raw = create_raw_view(&self.shared, self.raw, &self.desc, &desc)?;
        Ok(ImageView { shared: Arc::clone(&self.shared), raw, desc })
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        if self.view != vk::ImageView::null() {
            self.shared.retire(Retired::ImageView(self.view));
        }
        self.shared.retire(Retired::Image(self.raw, self.memory.take()));
    }
}

/// A view of part of an image.
pub struct ImageView {
    shared: Arc<DeviceShared>,
    raw: vk::ImageView,
    desc: ViewDesc,
}

impl ImageView {
    pub fn raw(&self) -> vk::ImageView {
        self.raw
    }

    pub fn desc(&self) -> &ViewDesc {
        &self.desc
    }
}

impl Drop for ImageView {
    fn drop(&mut self) {
        self.shared.retire(Retired::ImageView(self.raw));
    }
}

fn create_raw_view(
    shared: &DeviceShared,
    image: vk::Image,
    image_desc: &ImageDesc,
    desc: &ViewDesc,
) -> Result<vk::ImageView> {
    let in_range = desc.mip_count >= 1
        && desc.layer_count >= 1
        && desc.base_mip + desc.mip_count <= image_desc.mip_levels
        && desc.base_layer + desc.layer_count <= image_desc.layers();
    if !in_range {
        return Err(RuntimeError::InvalidDescription {
            what: "image view",
            reason: format!(
                "mips {}+{} / layers {}+{} exceed an image of {} mips and {} layers",
                desc.base_mip,
                desc.mip_count,
                desc.base_layer,
                desc.layer_count,
                image_desc.mip_levels,
                image_desc.layers()
            ),
        });
    }
    let info = vk::ImageViewCreateInfo::default()
        .image(image)
        .view_type(desc.view_type)
        .format(image_desc.format)
        .components(conv::view_components(image_desc.format))
        .subresource_range(vk::ImageSubresourceRange {
            aspect_mask: image_desc.aspect(),
            base_mip_level: desc.base_mip,
            level_count: desc.mip_count,
            base_array_layer: desc.base_layer,
            layer_count: desc.layer_count,
        });
    // SAFETY: image belongs to this device and the range was checked above.
    unsafe { shared.raw.create_image_view(&info, None) }.map_err(vk_error("vkCreateImageView"))
}
