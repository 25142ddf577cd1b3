//! Command recording and one-shot submission.
//!
//! [`Device::submit_and_wait`] records a command buffer through a [`CommandRecorder`], submits
//! it with a fence and waits at most the device timeout: loading, read-back and tests use it,
//! and the frame layer will reuse the recorder with its own per-frame command buffers. The
//! recorder's methods are thin and named for what a pass does (transition, begin rendering,
//! draw, dispatch, copy); [`CommandRecorder::raw`] is the escape hatch for the rest.

use ash::vk;

use super::barrier::{self, Access};
use super::buffer::Buffer;
use super::conv;
use super::descriptor::PipelineLayout;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};
use super::image::Image;
use super::pipeline::Pipeline;

/// A colour attachment of a dynamic-rendering pass, in `ATTACHMENT_OPTIMAL` layout.
#[derive(Clone, Copy, Debug)]
pub struct ColorAttachment {
    pub view: vk::ImageView,
    /// `Some` clears to this colour, `None` keeps the previous contents.
    pub clear: Option<[f32; 4]>,
}

/// The depth attachment of a dynamic-rendering pass, in `ATTACHMENT_OPTIMAL` layout.
#[derive(Clone, Copy, Debug)]
pub struct DepthAttachment {
    pub view: vk::ImageView,
    pub clear: Option<f32>,
}

/// The targets of one rendering pass.
#[derive(Clone, Copy, Debug)]
pub struct RenderingDesc<'a> {
    pub extent: vk::Extent2D,
    pub color: &'a [ColorAttachment],
    pub depth: Option<DepthAttachment>,
}

/// Records commands into one command buffer.
pub struct CommandRecorder<'a> {
    device: &'a ash::Device,
    cmd: vk::CommandBuffer,
}

impl<'a> CommandRecorder<'a> {
    pub fn raw(&self) -> vk::CommandBuffer {
        self.cmd
    }

    pub fn device(&self) -> &'a ash::Device {
        self.device
    }

    /// Orders `from` before `to` on the whole image and moves it to `to`'s layout.
    pub fn transition(&mut self, image: &Image, from: Access, to: Access) {
        let barriers = [barrier::image_barrier(image.raw(), image.full_range(), from, to)];
        let dependency = vk::DependencyInfo::default().image_memory_barriers(&barriers);
        // SAFETY: the command buffer is recording; the image belongs to this device.
        unsafe { self.device.cmd_pipeline_barrier2(self.cmd, &dependency) };
    }

    /// Orders `from` before `to` on all memory (for buffers).
    pub fn memory_barrier(&mut self, from: Access, to: Access) {
        let barriers = [barrier::memory_barrier(from, to)];
        let dependency = vk::DependencyInfo::default().memory_barriers(&barriers);
        // SAFETY: the command buffer is recording.
        unsafe { self.device.cmd_pipeline_barrier2(self.cmd, &dependency) };
    }

    /// Begins a dynamic-rendering pass and sets viewport and scissor to its whole extent.
    pub fn begin_rendering(&mut self, desc: &RenderingDesc) {
        let color: Vec<_> = desc
            .color
            .iter()
            .map(|c| {
                vk::RenderingAttachmentInfo::default()
                    .image_view(c.view)
                    .image_layout(vk::ImageLayout::ATTACHMENT_OPTIMAL)
                    .load_op(if c.clear.is_some() { vk::AttachmentLoadOp::CLEAR } else { vk::AttachmentLoadOp::LOAD })
                    .store_op(vk::AttachmentStoreOp::STORE)
                    .clear_value(vk::ClearValue { color: vk::ClearColorValue { float32: c.clear.unwrap_or_default() } })
            })
            .collect();
        let depth = desc.depth.map(|d| {
            vk::RenderingAttachmentInfo::default()
                .image_view(d.view)
                .image_layout(vk::ImageLayout::ATTACHMENT_OPTIMAL)
                .load_op(if d.clear.is_some() { vk::AttachmentLoadOp::CLEAR } else { vk::AttachmentLoadOp::LOAD })
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue { depth: d.clear.unwrap_or(1.0), stencil: 0 },
                })
        });
        let area = vk::Rect2D { offset: vk::Offset2D { x: 0, y: 0 }, extent: desc.extent };
        let mut info = vk::RenderingInfo::default().render_area(area).layer_count(1).color_attachments(&color);
        if let Some(depth) = depth.as_ref() {
            info = info.depth_attachment(depth);
        }
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: desc.extent.width as f32,
            height: desc.extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: the command buffer is recording; attachments belong to this device.
        unsafe {
            self.device.cmd_begin_rendering(self.cmd, &info);
            self.device.cmd_set_viewport(self.cmd, 0, &[viewport]);
            self.device.cmd_set_scissor(self.cmd, 0, &[area]);
        }
    }

    pub fn end_rendering(&mut self) {
        // SAFETY: paired with `begin_rendering` by the caller; Vulkan validation reports a
        // mismatch.
        unsafe { self.device.cmd_end_rendering(self.cmd) };
    }

    pub fn bind_pipeline(&mut self, pipeline: &Pipeline) {
        // SAFETY: the command buffer is recording.
        unsafe { self.device.cmd_bind_pipeline(self.cmd, pipeline.bind_point(), pipeline.raw()) };
    }

    pub fn bind_descriptor_set(
        &mut self,
        pipeline: &Pipeline,
        layout: &PipelineLayout,
        set_index: u32,
        set: vk::DescriptorSet,
    ) {
        // SAFETY: the command buffer is recording; the set matches the layout's set.
        unsafe {
            self.device.cmd_bind_descriptor_sets(self.cmd, pipeline.bind_point(), layout.raw(), set_index, &[set], &[])
        };
    }

    /// Sets push constants from offset 0 (the range covers every stage).
    pub fn push_constants(&mut self, layout: &PipelineLayout, bytes: &[u8]) {
        // SAFETY: the command buffer is recording; validation checks the range.
        unsafe { self.device.cmd_push_constants(self.cmd, layout.raw(), vk::ShaderStageFlags::ALL, 0, bytes) };
    }

    pub fn bind_vertex_buffer(&mut self, binding: u32, buffer: &Buffer) {
        // SAFETY: the command buffer is recording.
        unsafe { self.device.cmd_bind_vertex_buffers(self.cmd, binding, &[buffer.raw()], &[0]) };
    }

    pub fn draw(&mut self, vertex_count: u32, instance_count: u32) {
        // SAFETY: the command buffer is recording inside a rendering pass.
        unsafe { self.device.cmd_draw(self.cmd, vertex_count, instance_count, 0, 0) };
    }

    /// Clears every texel of a colour `image` (in `TRANSFER_DST_OPTIMAL`) to zero.
    pub fn clear_color_image(&mut self, image: &Image) {
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: vk::REMAINING_MIP_LEVELS,
            base_array_layer: 0,
            layer_count: vk::REMAINING_ARRAY_LAYERS,
        };
        let zero = vk::ClearColorValue { float32: [0.0; 4] };
        // SAFETY: the command buffer is recording outside a rendering pass; the caller moved the
        // image to TRANSFER_DST_OPTIMAL; it was created with TRANSFER_DST.
        unsafe {
            self.device.cmd_clear_color_image(
                self.cmd,
                image.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &zero,
                &[range],
            )
        };
    }

    /// Fills the whole of `buffer` with the 32-bit `value` (a transfer write).
    pub fn fill_buffer(&mut self, buffer: &Buffer, value: u32) {
        // SAFETY: the command buffer is recording outside a rendering pass; the buffer was
        // created with TRANSFER_DST.
        unsafe { self.device.cmd_fill_buffer(self.cmd, buffer.raw(), 0, vk::WHOLE_SIZE, value) };
    }

    /// Copies the whole of `from` to the start of `to` (at least as large).
    pub fn copy_buffer(&mut self, from: &Buffer, to: &Buffer) {
        let region = vk::BufferCopy { src_offset: 0, dst_offset: 0, size: from.size().min(to.size()) };
        // SAFETY: the command buffer is recording outside a rendering pass; `from` was created
        // with TRANSFER_SRC and `to` with TRANSFER_DST, and the caller ordered earlier writes.
        unsafe { self.device.cmd_copy_buffer(self.cmd, from.raw(), to.raw(), &[region]) };
    }

    pub fn dispatch(&mut self, groups_x: u32, groups_y: u32, groups_z: u32) {
        // SAFETY: the command buffer is recording with a compute pipeline bound.
        unsafe { self.device.cmd_dispatch(self.cmd, groups_x, groups_y, groups_z) };
    }

    /// Copies mip 0, layer 0 of `image` (in `TRANSFER_SRC_OPTIMAL`) to the start of `buffer`,
    /// tightly packed.
    pub fn copy_image_to_buffer(&mut self, image: &Image, buffer: &Buffer) {
        let region = whole_layer_copy(image);
        // SAFETY: the command buffer is recording; the caller transitioned the image.
        unsafe {
            self.device.cmd_copy_image_to_buffer(
                self.cmd,
                image.raw(),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer.raw(),
                &[region],
            )
        };
    }

    /// Copies mip 0, layer 0 of `from` (in `TRANSFER_SRC_OPTIMAL`) into `to` (in
    /// `TRANSFER_DST_OPTIMAL`), of the same format and size.
    pub fn copy_image(&mut self, from: &Image, to: &Image) {
        let layer = whole_layer_copy(from).image_subresource;
        let region = vk::ImageCopy {
            src_subresource: layer,
            src_offset: vk::Offset3D::default(),
            dst_subresource: layer,
            dst_offset: vk::Offset3D::default(),
            extent: vk::Extent3D { width: from.desc().width, height: from.desc().height, depth: 1 },
        };
        // SAFETY: the command buffer is recording outside a rendering pass; the caller moved
        // both images to their transfer layouts; formats and sizes match (the effect's frame
        // resolution checks copies).
        unsafe {
            self.device.cmd_copy_image(
                self.cmd,
                from.raw(),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                to.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
    }

    /// Copies tightly packed texels from the start of `buffer` into mip 0, layer 0 of `image`
    /// (in `TRANSFER_DST_OPTIMAL`).
    pub fn copy_buffer_to_image(&mut self, buffer: &Buffer, image: &Image) {
        self.copy_buffer_to_image_mip(buffer, 0, image, 0);
    }

    /// Copies tightly packed texels from `offset` bytes into `buffer` into mip `level`, layer 0
    /// of `image` (in `TRANSFER_DST_OPTIMAL`): the whole level, `max(1, size >> level)` texels
    /// on a side. For a block-compressed format the buffer holds whole 4×4 blocks,
    /// `ceil(w / 4) × ceil(h / 4)` of them (one for a 2×2 or 1×1 level): the region keeps the
    /// level's true extent, which Vulkan allows for a copy that reaches the level's edge, and a
    /// row length of 0 means rows of whole blocks.
    pub fn copy_buffer_to_image_mip(&mut self, buffer: &Buffer, offset: u64, image: &Image, level: u32) {
        debug_assert!(level < image.desc().mip_levels, "mip {level} of a {}-level image", image.desc().mip_levels);
        let mut region = whole_layer_copy(image);
        region.buffer_offset = offset;
        region.image_subresource.mip_level = level;
        region.image_extent.width = (region.image_extent.width >> level).max(1);
        region.image_extent.height = (region.image_extent.height >> level).max(1);
        debug_assert!(
            conv::block_extent(image.desc().format).is_none_or(|(_, _, bytes)| offset % u64::from(bytes) == 0),
            "a block-compressed level starts at a multiple of its block size"
        );
        // SAFETY: the command buffer is recording; the caller moved the image to
        // TRANSFER_DST_OPTIMAL; the region is one whole level of it (validation checks that the
        // buffer holds the level's texels, or blocks, from `offset`).
        unsafe {
            self.device.cmd_copy_buffer_to_image(
                self.cmd,
                buffer.raw(),
                image.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
    }
}

fn whole_layer_copy(image: &Image) -> vk::BufferImageCopy {
    vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: image.desc().aspect(),
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        },
        image_offset: vk::Offset3D::default(),
        image_extent: vk::Extent3D { width: image.desc().width, height: image.desc().height, depth: 1 },
    }
}

/// The transient pool and fence of one submission.
struct OneShot<'a> {
    shared: &'a DeviceShared,
    pool: vk::CommandPool,
    fence: vk::Fence,
    submitted: bool,
}

impl Drop for OneShot<'_> {
    fn drop(&mut self) {
        if self.submitted {
            // SAFETY: the fence belongs to this device.
            let status = unsafe { self.shared.raw.get_fence_status(self.fence) };
            // Still executing (the wait timed out): the pool must outlive the command buffer,
            // so the device keeps it until teardown. A lost device executes nothing more.
            if status == Ok(false) {
                self.shared.abandon(self.fence, self.pool);
                return;
            }
        }
        // SAFETY: the command buffer is not pending (never submitted, or its fence signalled).
        unsafe {
            if self.fence != vk::Fence::null() {
                self.shared.raw.destroy_fence(self.fence, None);
            }
            self.shared.raw.destroy_command_pool(self.pool, None);
        }
    }
}

impl Device {
    /// Records commands with `record`, submits them and waits for completion.
    ///
    /// `what` names the work in errors. A wait longer than the device timeout returns
    /// [`RuntimeError::Timeout`]; a lost device returns [`RuntimeError::DeviceLost`].
    pub fn submit_and_wait<R>(
        &self,
        what: &'static str,
        record: impl FnOnce(&mut CommandRecorder<'_>) -> Result<R>,
    ) -> Result<R> {
        let shared = &*self.shared;
        if shared.is_hung() {
            return Err(RuntimeError::Timeout { what: "an earlier submission", timeout: shared.timeout });
        }
        let raw = &shared.raw;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .flags(vk::CommandPoolCreateFlags::TRANSIENT)
            .queue_family_index(shared.queue_family);
        // SAFETY: the device is valid.
        let pool = unsafe { raw.create_command_pool(&pool_info, None) }.map_err(vk_error("vkCreateCommandPool"))?;
        let mut one_shot = OneShot { shared, pool, fence: vk::Fence::null(), submitted: false };
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool is owned by this call.
        let cmd = unsafe { raw.allocate_command_buffers(&alloc) }
            .map_err(vk_error("vkAllocateCommandBuffers"))?
            .first()
            .copied()
            .ok_or(RuntimeError::Vulkan { call: "vkAllocateCommandBuffers", result: vk::Result::ERROR_UNKNOWN })?;
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the command buffer was just allocated.
        unsafe { raw.begin_command_buffer(cmd, &begin) }.map_err(vk_error("vkBeginCommandBuffer"))?;
        let mut recorder = CommandRecorder { device: raw, cmd };
        let value = record(&mut recorder)?;
        // SAFETY: recording began above.
        unsafe { raw.end_command_buffer(cmd) }.map_err(vk_error("vkEndCommandBuffer"))?;

        // SAFETY: the device is valid.
        one_shot.fence =
            unsafe { raw.create_fence(&vk::FenceCreateInfo::default(), None) }.map_err(vk_error("vkCreateFence"))?;
        let cmds = [cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&cmds);
        {
            let queue = shared.lock_queue();
            // SAFETY: the queue lock provides external synchronisation; cmd is executable.
            unsafe { raw.queue_submit(*queue, &[submit], one_shot.fence) }.map_err(vk_error("vkQueueSubmit"))?;
            one_shot.submitted = true;
        }
        shared.wait_fence(one_shot.fence, what)?;
        Ok(value)
    }

    /// Whether a wait has timed out on this device (after which it refuses new work).
    pub fn is_hung(&self) -> bool {
        self.shared.is_hung()
    }
}
