//! Images, samplers, memory accounting, deferred destruction and the pipeline cache.

mod common;

use downpour_runtime::vulkan::{
    vk, Buffer, BufferDesc, BufferLocation, CacheOrigin, Device, Image, ImageDesc, Pipeline, PipelineCache,
    PipelineLayout, Sampler, SamplerDesc, ViewDesc, FRAMES_IN_FLIGHT,
};

#[test]
fn memory_is_accounted_by_category_and_freed_after_frames_in_flight() {
    let device = common::validating_device();
    assert_eq!(device.memory_usage().total(), 0);

    let shadow_map = Image::new(&device, "shadow map", ImageDesc::depth_target(vk::Format::D16_UNORM, 1024, 1024))
        .expect("shadow map");
    let hdr = Image::new(&device, "hdr", ImageDesc::color_target(vk::Format::A2B10G10R10_UNORM_PACK32, 320, 240))
        .expect("hdr target");
    let cube = Image::new(
        &device,
        "taxi reflection",
        ImageDesc::cube(
            vk::Format::R8G8B8A8_SRGB,
            128,
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
        ),
    )
    .expect("cube map");
    let face = cube.create_view(ViewDesc::layer(5)).expect("cube face view");
    assert!(cube.create_view(ViewDesc::layer(6)).is_err(), "a cube has 6 faces");
    let uniforms = Buffer::new(
        &device,
        "frame globals",
        BufferDesc::new(4096, vk::BufferUsageFlags::UNIFORM_BUFFER, BufferLocation::Upload),
    )
    .expect("buffer");
    let shadow_sampler = Sampler::new(&device, SamplerDesc::shadow_compare()).expect("sampler");
    assert_eq!(shadow_sampler.desc().compare, Some(vk::CompareOp::LESS_OR_EQUAL));

    let usage = device.memory_usage();
    assert!(usage.render_targets >= 1024 * 1024 * 2 + 320 * 240 * 4, "{usage:?}");
    assert!(usage.textures >= 128 * 128 * 4 * 6, "{usage:?}");
    assert!(usage.buffers >= 4096, "{usage:?}");
    assert_eq!(usage.total(), usage.render_targets + usage.textures + usage.buffers);

    drop((face, cube, shadow_map, hdr, uniforms, shadow_sampler));
    // Dropped resources are only retired: the frame they were dropped in may still be running.
    assert_eq!(device.memory_usage(), usage);
    for _ in 0..FRAMES_IN_FLIGHT - 1 {
        device.next_frame().expect("next frame");
        assert_eq!(device.memory_usage(), usage, "released too early");
    }
    device.next_frame().expect("next frame");
    assert_eq!(device.memory_usage().total(), 0);
    assert_eq!(device.frame_number(), FRAMES_IN_FLIGHT as u64);
    common::finish(device);
}

#[test]
fn bad_descriptions_are_errors_not_panics() {
    let device = common::validating_device();
    let zero = Image::new(&device, "empty", ImageDesc::color_target(vk::Format::R8G8B8A8_UNORM, 0, 16));
    assert!(zero.is_err());
    let cube = Image::new(
        &device,
        "oblong cube",
        ImageDesc { height: 64, ..ImageDesc::cube(vk::Format::R8G8B8A8_SRGB, 32, vk::ImageUsageFlags::SAMPLED) },
    );
    assert!(cube.err().is_some_and(|e| e.to_string().contains("non-square")));
    let empty = Buffer::new(&device, "nothing", BufferDesc::readback(0));
    assert!(empty.is_err());
    let mut device_local = Buffer::new(
        &device,
        "vertices",
        BufferDesc::new(64, vk::BufferUsageFlags::VERTEX_BUFFER, BufferLocation::DeviceLocal),
    )
    .expect("buffer");
    assert!(device_local.write(0, &[1, 2, 3]).is_err(), "not host visible");
    let mut upload = Buffer::new(&device, "staging", BufferDesc::upload(8)).expect("buffer");
    assert!(upload.write(4, &[0; 5]).is_err(), "out of range");
    upload.write(4, &[9; 4]).expect("in range");
    assert_eq!(&upload.mapped().expect("mapped")[4..], &[9; 4]);
    drop((device_local, upload));
    common::finish(device);
}

#[test]
fn validation_messages_are_recorded() {
    // The other tests assert an empty log; this proves the log is wired up.
    let device = common::validating_device();
    // A buffer without usage flags breaks VUID-VkBufferCreateInfo-usage-requiredbitmask.
    let buffer =
        Buffer::new(&device, "no usage", BufferDesc::new(16, vk::BufferUsageFlags::empty(), BufferLocation::Upload));
    drop(buffer);
    let messages = device.validation_messages();
    assert!(messages.iter().any(|m| m.id.contains("VkBufferCreateInfo")), "{messages:?}");
}

const SHADER: &str = r#"#version 450
layout(local_size_x = 1) in;
layout(set = 0, binding = 0) buffer Out { uint value; };
void main() { value = 42u; }
"#;

fn compute_with_cache(device: &Device, cache: &PipelineCache, spirv: &[u32]) {
    let layout = PipelineLayout::new(
        device,
        &[downpour_runtime::vulkan::DescriptorBindingDesc {
            set: 0,
            binding: 0,
            kind: downpour_runtime::vulkan::DescriptorKind::StorageBuffer,
            stages: downpour_runtime::vulkan::ShaderStages::COMPUTE,
        }],
        0,
    )
    .expect("layout");
    Pipeline::compute(device, "answer", spirv, &layout, Some(cache)).expect("pipeline");
}

#[test]
fn pipeline_cache_round_trips_through_a_file_and_rejects_others() {
    let device = common::validating_device();
    let spirv = common::compile(glslang::ShaderStage::Compute, SHADER);
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("pipelines.bin");

    let cache = PipelineCache::load(&device, &path).expect("missing file is fine");
    assert_eq!(cache.origin(), &CacheOrigin::Empty);
    compute_with_cache(&device, &cache, &spirv);
    cache.save(&path).expect("save");
    let saved = std::fs::read(&path).expect("cache file");
    assert!(saved.len() >= 32, "header at least");

    let reloaded = PipelineCache::load(&device, &path).expect("reload");
    assert_eq!(reloaded.origin(), &CacheOrigin::Loaded { bytes: saved.len() });
    compute_with_cache(&device, &reloaded, &spirv);

    let mut foreign = saved.clone();
    foreign[8] ^= 0xff; // vendor id
    std::fs::write(&path, &foreign).expect("write foreign cache");
    let rejected = PipelineCache::load(&device, &path).expect("foreign cache is not fatal");
    assert!(
        matches!(rejected.origin(), CacheOrigin::Rejected { reason } if reason.contains("vendor")),
        "{:?}",
        rejected.origin()
    );

    drop((cache, reloaded, rejected));
    common::finish(device);
}
