//! Descriptor set layouts, pipeline layouts, descriptor pools and descriptor writes.
//!
//! Layouts are built from a flat list of [`DescriptorBindingDesc`] values, the shape the
//! shader pack's reflection will produce: one entry per `(set, binding)`. Sets are numbered
//! densely from 0; a set with no bindings in between gets an empty layout, as Vulkan needs.

use std::collections::BTreeMap;
use std::sync::Arc;

use ash::vk;

use super::buffer::Buffer;
use super::conv;
use super::deferred::Retired;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};
use super::image::Image;
use super::sampler::Sampler;

/// Shader stages, as a small bit set independent of Vulkan (the pack format stores these).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ShaderStages(u8);

impl ShaderStages {
    pub const VERTEX: Self = Self(1);
    pub const FRAGMENT: Self = Self(2);
    pub const COMPUTE: Self = Self(4);
    pub const GRAPHICS: Self = Self(1 | 2);

    pub fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl std::ops::BitOr for ShaderStages {
    type Output = Self;
    fn bitor(self, rhs: Self) -> Self {
        Self(self.0 | rhs.0)
    }
}

/// What kind of resource a binding holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DescriptorKind {
    UniformBuffer,
    CombinedImageSampler,
    StorageImage,
    StorageBuffer,
}

/// One binding of a shader interface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DescriptorBindingDesc {
    pub set: u32,
    pub binding: u32,
    pub kind: DescriptorKind,
    pub stages: ShaderStages,
}

/// The descriptor set layouts and push-constant range of a pipeline.
pub struct PipelineLayout {
    shared: Arc<DeviceShared>,
    raw: vk::PipelineLayout,
    set_layouts: Vec<vk::DescriptorSetLayout>,
    bindings: Vec<DescriptorBindingDesc>,
}

/// The most push-constant bytes every Vulkan device guarantees.
pub const MAX_PUSH_CONSTANT_BYTES: u32 = 128;

impl PipelineLayout {
    /// Builds set layouts for `bindings` and a push-constant range of `push_constant_bytes`
    /// visible to every stage (0 for none).
    pub fn new(device: &Device, bindings: &[DescriptorBindingDesc], push_constant_bytes: u32) -> Result<Self> {
        let sets = group_by_set(bindings)?;
        if push_constant_bytes > MAX_PUSH_CONSTANT_BYTES || push_constant_bytes % 4 != 0 {
            return Err(RuntimeError::InvalidDescription {
                what: "pipeline layout",
                reason: format!(
                    "{push_constant_bytes} push-constant bytes: must be a multiple of 4, \
                     at most {MAX_PUSH_CONSTANT_BYTES}"
                ),
            });
        }
        let shared = &device.shared;
        // Dropping `layout` on an error path retires whatever was created so far.
        let mut layout = Self {
            shared: Arc::clone(shared),
            raw: vk::PipelineLayout::null(),
            set_layouts: Vec::with_capacity(sets.len()),
            bindings: bindings.to_vec(),
        };
        for set in &sets {
            let vk_bindings: Vec<_> = set
                .iter()
                .map(|b| {
                    vk::DescriptorSetLayoutBinding::default()
                        .binding(b.binding)
                        .descriptor_type(conv::map_descriptor_kind(b.kind))
                        .descriptor_count(1)
                        .stage_flags(conv::map_shader_stages(b.stages))
                })
                .collect();
            let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&vk_bindings);
            // SAFETY: the device is valid; bindings are unique within the set (checked).
            let raw = unsafe { shared.raw.create_descriptor_set_layout(&info, None) }
                .map_err(vk_error("vkCreateDescriptorSetLayout"))?;
            layout.set_layouts.push(raw);
        }
        let ranges =
            [vk::PushConstantRange { stage_flags: vk::ShaderStageFlags::ALL, offset: 0, size: push_constant_bytes }];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&layout.set_layouts);
        if push_constant_bytes > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        // SAFETY: the set layouts were created above from this device.
        layout.raw =
            unsafe { shared.raw.create_pipeline_layout(&info, None) }.map_err(vk_error("vkCreatePipelineLayout"))?;
        Ok(layout)
    }

    pub fn raw(&self) -> vk::PipelineLayout {
        self.raw
    }

    pub fn set_layout(&self, set: u32) -> Option<vk::DescriptorSetLayout> {
        self.set_layouts.get(set as usize).copied()
    }

    pub fn bindings(&self) -> &[DescriptorBindingDesc] {
        &self.bindings
    }
}

impl Drop for PipelineLayout {
    fn drop(&mut self) {
        if self.raw != vk::PipelineLayout::null() {
            self.shared.retire(Retired::PipelineLayout(self.raw));
        }
        for &set_layout in &self.set_layouts {
            self.shared.retire(Retired::DescriptorSetLayout(set_layout));
        }
    }
}

/// Groups bindings into dense sets `0..=max`, rejecting duplicates and stage-less bindings.
fn group_by_set(bindings: &[DescriptorBindingDesc]) -> Result<Vec<Vec<DescriptorBindingDesc>>> {
    let mut by_slot = BTreeMap::new();
    for b in bindings {
        if b.stages.is_empty() {
            return Err(RuntimeError::InvalidDescription {
                what: "descriptor binding",
                reason: format!("set {} binding {} is visible to no stage", b.set, b.binding),
            });
        }
        if by_slot.insert((b.set, b.binding), *b).is_some() {
            return Err(RuntimeError::InvalidDescription {
                what: "descriptor binding",
                reason: format!("set {} binding {} is declared twice", b.set, b.binding),
            });
        }
    }
    let set_count = bindings.iter().map(|b| b.set + 1).max().unwrap_or(0) as usize;
    let mut sets = vec![Vec::new(); set_count];
    for ((set, _), b) in by_slot {
        sets[set as usize].push(b);
    }
    Ok(sets)
}

/// A pool that descriptor sets are allocated from; the sets die with it.
pub struct DescriptorPool {
    shared: Arc<DeviceShared>,
    raw: vk::DescriptorPool,
}

impl DescriptorPool {
    /// A pool for `max_sets` sets with up to `per_kind` descriptors of each kind.
    pub fn new(device: &Device, max_sets: u32, per_kind: u32) -> Result<Self> {
        let sizes = [
            DescriptorKind::UniformBuffer,
            DescriptorKind::CombinedImageSampler,
            DescriptorKind::StorageImage,
            DescriptorKind::StorageBuffer,
        ]
        .map(|kind| vk::DescriptorPoolSize { ty: conv::map_descriptor_kind(kind), descriptor_count: per_kind.max(1) });
        let info = vk::DescriptorPoolCreateInfo::default().max_sets(max_sets.max(1)).pool_sizes(&sizes);
        // SAFETY: the device is valid.
        let raw = unsafe { device.shared.raw.create_descriptor_pool(&info, None) }
            .map_err(vk_error("vkCreateDescriptorPool"))?;
        Ok(Self { shared: Arc::clone(&device.shared), raw })
    }

    /// Allocates a set with the layout of `layout`'s set number `set`.
    pub fn allocate(&mut self, layout: &PipelineLayout, set: u32) -> Result<vk::DescriptorSet> {
        let set_layout = layout.set_layout(set).ok_or_else(|| RuntimeError::InvalidDescription {
            what: "descriptor set",
            reason: format!("the layout has {} sets, not set {set}", layout.set_layouts.len()),
        })?;
        let layouts = [set_layout];
        let info = vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.raw).set_layouts(&layouts);
        // SAFETY: pool and layout belong to this device; `&mut self` provides the external
        // synchronisation that allocating from a pool needs.
        let sets =
            unsafe { self.shared.raw.allocate_descriptor_sets(&info) }.map_err(vk_error("vkAllocateDescriptorSets"))?;
        sets.first()
            .copied()
            .ok_or(RuntimeError::Vulkan { call: "vkAllocateDescriptorSets", result: vk::Result::ERROR_UNKNOWN })
    }
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        self.shared.retire(Retired::DescriptorPool(self.raw));
    }
}

/// One resource to bind into a descriptor set.
pub enum DescriptorWrite<'a> {
    UniformBuffer {
        binding: u32,
        buffer: &'a Buffer,
    },
    StorageBuffer {
        binding: u32,
        buffer: &'a Buffer,
    },
    /// Sampled in `READ_ONLY_OPTIMAL` layout (i.e. after `Access::*ShaderRead`).
    CombinedImageSampler {
        binding: u32,
        image: &'a Image,
        sampler: &'a Sampler,
    },
    /// Accessed in `GENERAL` layout (i.e. after `Access::ComputeShaderWrite`).
    StorageImage {
        binding: u32,
        image: &'a Image,
    },
}

/// Points the bindings of `set` at resources. The set must not be in use by pending work.
pub fn write_descriptor_set(device: &Device, set: vk::DescriptorSet, writes: &[DescriptorWrite]) {
    // Infos are collected first so the write structs can borrow them.
    let buffer_infos: Vec<_> = writes
        .iter()
        .map(|w| match w {
            DescriptorWrite::UniformBuffer { buffer, .. } | DescriptorWrite::StorageBuffer { buffer, .. } => {
                [vk::DescriptorBufferInfo { buffer: buffer.raw(), offset: 0, range: vk::WHOLE_SIZE }]
            }
            _ => [vk::DescriptorBufferInfo::default()],
        })
        .collect();
    let image_infos: Vec<_> = writes
        .iter()
        .map(|w| match w {
            DescriptorWrite::CombinedImageSampler { image, sampler, .. } => [vk::DescriptorImageInfo {
                sampler: sampler.raw(),
                image_view: image.view(),
                image_layout: vk::ImageLayout::READ_ONLY_OPTIMAL,
            }],
            DescriptorWrite::StorageImage { image, .. } => [vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: image.view(),
                image_layout: vk::ImageLayout::GENERAL,
            }],
            _ => [vk::DescriptorImageInfo::default()],
        })
        .collect();
    let vk_writes: Vec<_> = writes
        .iter()
        .enumerate()
        .map(|(i, w)| {
            let base = vk::WriteDescriptorSet::default().dst_set(set);
            match *w {
                DescriptorWrite::UniformBuffer { binding, .. } => base
                    .dst_binding(binding)
                    .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                    .buffer_info(&buffer_infos[i]),
                DescriptorWrite::StorageBuffer { binding, .. } => base
                    .dst_binding(binding)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(&buffer_infos[i]),
                DescriptorWrite::CombinedImageSampler { binding, .. } => base
                    .dst_binding(binding)
                    .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                    .image_info(&image_infos[i]),
                DescriptorWrite::StorageImage { binding, .. } => base
                    .dst_binding(binding)
                    .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                    .image_info(&image_infos[i]),
            }
        })
        .collect();
    // SAFETY: every handle referenced belongs to this device and outlives the call.
    unsafe { device.shared.raw.update_descriptor_sets(&vk_writes, &[]) };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(set: u32, binding: u32) -> DescriptorBindingDesc {
        DescriptorBindingDesc { set, binding, kind: DescriptorKind::UniformBuffer, stages: ShaderStages::FRAGMENT }
    }

    #[test]
    fn sets_are_dense_and_sorted() {
        let sets = group_by_set(&[b(2, 1), b(0, 3), b(2, 0)]).unwrap();
        assert_eq!(sets.len(), 3);
        assert!(sets[1].is_empty());
        assert_eq!(sets[2].iter().map(|b| b.binding).collect::<Vec<_>>(), [0, 1]);
    }

    #[test]
    fn duplicate_binding_is_an_error() {
        let err = group_by_set(&[b(0, 1), b(0, 1)]).unwrap_err();
        assert!(err.to_string().contains("set 0 binding 1"), "{err}");
    }
}
