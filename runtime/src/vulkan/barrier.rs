//! Pipeline barriers and image layout transitions, with synchronization2.
//!
//! Callers say how a resource was last used and how it will be used next, as [`Access`]
//! values; [`Access::sync`] turns each into the stage mask, access mask and image layout that
//! Vulkan wants (the approach of vk-sync and kajiya's `barrier.rs`). Keeping that table in one
//! place is what makes the barriers reviewable: a pass never spells out raw masks.
//! The generic layouts of Vulkan 1.3 (`ATTACHMENT_OPTIMAL`, `READ_ONLY_OPTIMAL`) are used so
//! that colour and depth images share one table.

use ash::vk;

/// One way a pass uses a resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Access {
    /// Not used yet (or contents may be discarded): the source of a first transition.
    Nothing,
    ColorAttachmentWrite,
    DepthAttachmentWrite,
    /// Sampled or read as a uniform/storage buffer in a fragment shader.
    FragmentShaderRead,
    /// Sampled or read in a compute shader.
    ComputeShaderRead,
    /// Read as a storage buffer (or sampled) by a draw's vertex and fragment shaders:
    /// particles from their buffer.
    VertexShaderRead,
    /// Written (and possibly read) as a storage image or buffer in a compute shader.
    ComputeShaderWrite,
    TransferRead,
    TransferWrite,
    /// Read by the CPU through a mapping, after a fence wait.
    HostRead,
    /// Written by the CPU through a mapping before submission.
    HostWrite,
    VertexBufferRead,
}

/// What one [`Access`] means to Vulkan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AccessSync {
    pub stages: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub layout: vk::ImageLayout,
}

impl Access {
    pub fn sync(self) -> AccessSync {
        use vk::AccessFlags2 as A;
        use vk::ImageLayout as L;
        use vk::PipelineStageFlags2 as S;
        let (stages, access, layout) = match self {
            Self::Nothing => (S::NONE, A::NONE, L::UNDEFINED),
            Self::ColorAttachmentWrite => (
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE | A::COLOR_ATTACHMENT_READ,
                L::ATTACHMENT_OPTIMAL,
            ),
            Self::DepthAttachmentWrite => (
                S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS,
                A::DEPTH_STENCIL_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_READ,
                L::ATTACHMENT_OPTIMAL,
            ),
            Self::FragmentShaderRead => (
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ | A::SHADER_STORAGE_READ | A::UNIFORM_READ,
                L::READ_ONLY_OPTIMAL,
            ),
            Self::ComputeShaderRead => (
                S::COMPUTE_SHADER,
                A::SHADER_SAMPLED_READ | A::SHADER_STORAGE_READ | A::UNIFORM_READ,
                L::READ_ONLY_OPTIMAL,
            ),
            Self::VertexShaderRead => (
                S::VERTEX_SHADER | S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ | A::SHADER_STORAGE_READ | A::UNIFORM_READ,
                L::READ_ONLY_OPTIMAL,
            ),
            Self::ComputeShaderWrite => {
                (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE | A::SHADER_STORAGE_READ, L::GENERAL)
            }
            Self::TransferRead => (S::ALL_TRANSFER, A::TRANSFER_READ, L::TRANSFER_SRC_OPTIMAL),
            Self::TransferWrite => (S::ALL_TRANSFER, A::TRANSFER_WRITE, L::TRANSFER_DST_OPTIMAL),
            Self::HostRead => (S::HOST, A::HOST_READ, L::GENERAL),
            Self::HostWrite => (S::HOST, A::HOST_WRITE, L::GENERAL),
            Self::VertexBufferRead => (S::VERTEX_ATTRIBUTE_INPUT, A::VERTEX_ATTRIBUTE_READ, L::UNDEFINED),
        };
        AccessSync { stages, access, layout }
    }

    /// Whether this access writes; only writes need their memory made available.
    pub fn writes(self) -> bool {
        matches!(
            self,
            Self::ColorAttachmentWrite
                | Self::DepthAttachmentWrite
                | Self::ComputeShaderWrite
                | Self::TransferWrite
                | Self::HostWrite
        )
    }
}

/// The barrier that orders `from` before `to` on the whole of an image, changing its layout.
pub fn image_barrier(
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    from: Access,
    to: Access,
) -> vk::ImageMemoryBarrier2<'static> {
    let (src, dst) = (from.sync(), to.sync());
    vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src.stages)
        // A read-only source has nothing to make available; only its execution is ordered.
        .src_access_mask(if from.writes() { src.access } else { vk::AccessFlags2::NONE })
        .dst_stage_mask(dst.stages)
        .dst_access_mask(dst.access)
        .old_layout(src.layout)
        .new_layout(dst.layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range)
}

/// The barrier that orders `from` before `to` on all memory (buffers, and images whose
/// layout stays the same).
pub fn memory_barrier(from: Access, to: Access) -> vk::MemoryBarrier2<'static> {
    let (src, dst) = (from.sync(), to.sync());
    vk::MemoryBarrier2::default()
        .src_stage_mask(src.stages)
        .src_access_mask(if from.writes() { src.access } else { vk::AccessFlags2::NONE })
        .dst_stage_mask(dst.stages)
        .dst_access_mask(dst.access)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_use_discards_and_attachment_layout_is_generic() {
        let b = image_barrier(
            vk::Image::null(),
            vk::ImageSubresourceRange::default(),
            Access::Nothing,
            Access::ColorAttachmentWrite,
        );
        assert_eq!(b.old_layout, vk::ImageLayout::UNDEFINED);
        assert_eq!(b.new_layout, vk::ImageLayout::ATTACHMENT_OPTIMAL);
        assert_eq!(b.src_access_mask, vk::AccessFlags2::NONE);
    }

    #[test]
    fn reads_make_nothing_available() {
        let b = memory_barrier(Access::TransferRead, Access::TransferWrite);
        assert_eq!(b.src_access_mask, vk::AccessFlags2::NONE);
        let b = memory_barrier(Access::ComputeShaderWrite, Access::HostRead);
        assert!(b.src_access_mask.contains(vk::AccessFlags2::SHADER_STORAGE_WRITE));
        assert_eq!(b.dst_stage_mask, vk::PipelineStageFlags2::HOST);
    }
}
