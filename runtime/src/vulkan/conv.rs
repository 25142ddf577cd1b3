//! Small pure translations between downpour's descriptions and `vk` types.
//!
//! Kept in one file (as wgpu-hal does) so that every place where a domain value becomes a
//! Vulkan enum or flag can be reviewed together, and so the other modules read in domain terms.

use ash::vk;

use super::descriptor::{DescriptorKind, ShaderStages};
use super::physical::{ApiVersion, DeviceType};

pub(crate) fn map_device_type(device_type: vk::PhysicalDeviceType) -> DeviceType {
    match device_type {
        vk::PhysicalDeviceType::DISCRETE_GPU => DeviceType::DiscreteGpu,
        vk::PhysicalDeviceType::INTEGRATED_GPU => DeviceType::IntegratedGpu,
        vk::PhysicalDeviceType::VIRTUAL_GPU => DeviceType::VirtualGpu,
        vk::PhysicalDeviceType::CPU => DeviceType::Cpu,
        _ => DeviceType::Other,
    }
}

pub(crate) fn map_api_version(version: u32) -> ApiVersion {
    ApiVersion {
        major: vk::api_version_major(version),
        minor: vk::api_version_minor(version),
        patch: vk::api_version_patch(version),
    }
}

pub(crate) fn api_version_string(version: u32) -> String {
    map_api_version(version).to_string()
}

pub(crate) fn map_shader_stages(stages: ShaderStages) -> vk::ShaderStageFlags {
    let mut flags = vk::ShaderStageFlags::empty();
    if stages.contains(ShaderStages::VERTEX) {
        flags |= vk::ShaderStageFlags::VERTEX;
    }
    if stages.contains(ShaderStages::FRAGMENT) {
        flags |= vk::ShaderStageFlags::FRAGMENT;
    }
    if stages.contains(ShaderStages::COMPUTE) {
        flags |= vk::ShaderStageFlags::COMPUTE;
    }
    flags
}

pub(crate) fn map_descriptor_kind(kind: DescriptorKind) -> vk::DescriptorType {
    match kind {
        DescriptorKind::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
        DescriptorKind::CombinedImageSampler => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        DescriptorKind::StorageImage => vk::DescriptorType::STORAGE_IMAGE,
        DescriptorKind::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
    }
}

/// Which aspects of an image a format has; depth formats are never sampled as colour.
pub(crate) fn format_aspect(format: vk::Format) -> vk::ImageAspectFlags {
    match format {
        vk::Format::D16_UNORM | vk::Format::D32_SFLOAT | vk::Format::X8_D24_UNORM_PACK32 => vk::ImageAspectFlags::DEPTH,
        vk::Format::D16_UNORM_S8_UINT | vk::Format::D24_UNORM_S8_UINT | vk::Format::D32_SFLOAT_S8_UINT => {
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL
        }
        vk::Format::S8_UINT => vk::ImageAspectFlags::STENCIL,
        _ => vk::ImageAspectFlags::COLOR,
    }
}

/// The texel block of a block-compressed format (`Some((4, 4, bytes per block))` for BC1 to
/// BC5), `None` for a format stored texel by texel. A copy into a level of such a format moves
/// whole blocks: the buffer holds `ceil(w / 4) × ceil(h / 4)` of them, even for the 2×2 and
/// 1×1 levels at the end of a mip chain.
pub(crate) fn block_extent(format: vk::Format) -> Option<(u32, u32, u32)> {
    match format {
        vk::Format::BC1_RGB_UNORM_BLOCK
        | vk::Format::BC1_RGB_SRGB_BLOCK
        | vk::Format::BC1_RGBA_UNORM_BLOCK
        | vk::Format::BC1_RGBA_SRGB_BLOCK
        | vk::Format::BC4_UNORM_BLOCK
        | vk::Format::BC4_SNORM_BLOCK => Some((4, 4, 8)),
        vk::Format::BC2_UNORM_BLOCK
        | vk::Format::BC2_SRGB_BLOCK
        | vk::Format::BC3_UNORM_BLOCK
        | vk::Format::BC3_SRGB_BLOCK
        | vk::Format::BC5_UNORM_BLOCK
        | vk::Format::BC5_SNORM_BLOCK => Some((4, 4, 16)),
        _ => None,
    }
}

/// The component mapping of an image's views. BC4 textures hold grey masks, which an RGBA8
/// upload stored as (g, g, g, 1): their views repeat r into g and b so that a shader reading
/// any colour channel of a mask sees what it saw uncompressed (BC4 alone reads (r, 0, 0, 1)).
pub(crate) fn view_components(format: vk::Format) -> vk::ComponentMapping {
    match format {
        vk::Format::BC4_UNORM_BLOCK | vk::Format::BC4_SNORM_BLOCK => vk::ComponentMapping {
            r: vk::ComponentSwizzle::R,
            g: vk::ComponentSwizzle::R,
            b: vk::ComponentSwizzle::R,
            a: vk::ComponentSwizzle::ONE,
        },
        _ => vk::ComponentMapping::default(),
    }
}

/// Whether a read-back of this format is laid out as 4 bytes R, G, B, A per texel.
pub(crate) fn is_rgba8(format: vk::Format) -> bool {
    matches!(format, vk::Format::R8G8B8A8_UNORM | vk::Format::R8G8B8A8_SRGB)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_map_bit_by_bit() {
        let flags = map_shader_stages(ShaderStages::VERTEX | ShaderStages::FRAGMENT);
        assert_eq!(flags, vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT);
        assert_eq!(map_shader_stages(ShaderStages::COMPUTE), vk::ShaderStageFlags::COMPUTE);
    }

    #[test]
    fn block_formats_move_whole_blocks_and_masks_read_grey() {
        assert_eq!(block_extent(vk::Format::BC1_RGB_SRGB_BLOCK), Some((4, 4, 8)));
        assert_eq!(block_extent(vk::Format::BC5_UNORM_BLOCK), Some((4, 4, 16)));
        assert_eq!(block_extent(vk::Format::R8G8B8A8_SRGB), None);
        let grey = view_components(vk::Format::BC4_UNORM_BLOCK);
        assert_eq!(
            (grey.g, grey.b, grey.a),
            (vk::ComponentSwizzle::R, vk::ComponentSwizzle::R, vk::ComponentSwizzle::ONE)
        );
        assert_eq!(view_components(vk::Format::BC5_UNORM_BLOCK).b, vk::ComponentSwizzle::IDENTITY);
    }

    #[test]
    fn shadow_map_format_is_depth() {
        assert_eq!(format_aspect(vk::Format::D16_UNORM), vk::ImageAspectFlags::DEPTH);
        assert_eq!(format_aspect(vk::Format::A2B10G10R10_UNORM_PACK32), vk::ImageAspectFlags::COLOR);
    }
}
