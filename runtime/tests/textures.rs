//! Block-compressed textures on the device: a street whose materials bind a colour map with and
//! without alpha, a normal map and two masks renders on the validating device with no message,
//! each texture in the format the rule gives it (BC1, BC3, BC5, BC4) and in less memory than
//! RGBA8; a second render reads every compressed texture from the disk cache and draws the same
//! pixels, and a damaged cache entry is encoded again, never uploaded. Without block support the
//! same textures upload uncompressed, sRGB kept for colour.

mod common;
mod support;

use std::path::Path;
use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{ParamOverride, Scene};
use downpour_runtime::render::{render_on, RenderOptions, RenderOutput};
use downpour_runtime::scene_gpu::{BlockSupport, TextureCache, TextureEncoding};
use downpour_runtime::vulkan::vk;

const SIZE: u32 = 64;

/// Writes a `SIZE`² PNG of `channels` (1 grey, 3 RGB, 4 RGBA) from `texel`.
fn write_png(path: &Path, channels: usize, texel: impl Fn(u32, u32) -> [u8; 4]) {
    let color = match channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        _ => png::ColorType::Rgba,
    };
    let data: Vec<u8> = (0..SIZE * SIZE).flat_map(|i| texel(i % SIZE, i / SIZE)[..channels].to_vec()).collect();
    let file = std::fs::File::create(path).expect("create PNG");
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), SIZE, SIZE);
    encoder.set_color(color);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header().and_then(|mut w| w.write_image_data(&data)).expect("write PNG");
}

/// Bricks, a bumpy normal map, soft puddles, chipped paint with holes in its alpha.
fn write_textures(dir: &Path) {
    write_png(&dir.join("bricks.png"), 3, |x, y| {
        let mortar = y % 16 < 2 || (x + if (y / 16) % 2 == 0 { 0 } else { 8 }) % 16 < 2;
        if mortar {
            [170, 165, 150, 255]
        } else {
            [(140 + (x * 7 + y * 3) % 40) as u8, 60, 40, 255]
        }
    });
    write_png(&dir.join("bumps.png"), 3, |x, y| {
        let [fx, fy] = [x, y].map(|v| (v as f32 / SIZE as f32 * std::f32::consts::TAU * 4.0).sin() * 0.4);
        let z = (1.0 - fx * fx - fy * fy).sqrt();
        let enc = |v: f32| ((0.5 + 0.5 * v) * 255.0).round() as u8;
        [enc(fx), enc(fy), enc(z), 255]
    });
    write_png(&dir.join("puddles.png"), 1, |x, y| {
        let d = ((x as f32 - 32.0).powi(2) + (y as f32 - 20.0).powi(2)).sqrt();
        let v = (255.0 * (1.0 - d / 24.0).clamp(0.0, 1.0)) as u8;
        [v, v, v, 255]
    });
    write_png(&dir.join("chips.png"), 1, |x, y| {
        let v = if (x * 31 + y * 17) % 23 < 4 { 255 } else { 0 };
        [v, v, v, 255]
    });
    write_png(&dir.join("decal.png"), 4, |x, y| [200, (x * 4) as u8, (y * 4) as u8, if x < 32 { 255 } else { 96 }]);
}

/// The street of `support::street_scene` with every texture its materials bind given by the
/// scene: none comes from the library, whose maps may change under a running test.
fn textured_street(dir: &Path) -> Scene {
    write_textures(dir);
    let mut scene = support::street_scene(dir, "compressed_textures");
    scene.resolution = [128, 72];
    let texture = |name: &str| ParamOverride::Texture(name.to_owned());
    for object in &mut scene.objects {
        let params: Vec<(&str, &str)> = match object.material.as_str() {
            "wet_pavement" => {
                vec![("albedo", "bricks.png"), ("normal_map", "bumps.png"), ("puddle_depth", "puddles.png")]
            }
            "painted_metal" => vec![("albedo", "decal.png"), ("chipping", "chips.png"), ("normal_map", "bumps.png")],
            "brick_facade" => {
                vec![("albedo", "bricks.png"), ("normal_map", "bumps.png"), ("rain_streaks", "chips.png")]
            }
            _ => continue,
        };
        object.params.extend(params.into_iter().map(|(p, t)| (p.to_owned(), texture(t))));
    }
    scene
}

fn render(pack: &Arc<Pack>, scene: &Scene, options: &RenderOptions) -> RenderOutput {
    let device = common::validating_device();
    let out = render_on(&device, scene, Arc::clone(pack), options).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    common::finish(device);
    out
}

#[test]
fn compressed_textures_render_cleanly_and_come_back_from_the_disk_cache() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let scene = textured_street(dir.path());
    let cache = dir.path().join("cache");
    std::fs::create_dir_all(&cache).expect("cache folder");
    let root = support::repo_root();
    let options = RenderOptions {
        frames: Some(1),
        keep_frames: true,
        pipeline_cache: Some(cache.join("pipelines.bin")),
        texture_dirs: vec![root.join("materials"), root.join("assets")],
        ..RenderOptions::default()
    };
    let first = render(&pack, &scene, &options);
    let t = &first.report.textures;
    assert_eq!(first.report.validation_messages, 0);
    assert_eq!(t.cache_dir.as_deref(), Some(cache.join("textures").as_path()));
    if t.compression != "BC1, BC3, BC4, BC5" {
        // lavapipe samples every BC format; another device may not, and then renders uncompressed.
        assert!(t.compression.starts_with("none") || t.compression.contains("uncompressed"), "{}", t.compression);
        return;
    }
    let ours = ["bricks.png", "bumps.png", "puddles.png", "decal.png", "chips.png"];
    let formats: Vec<&str> = t.formats.iter().map(|f| f.format.as_str()).collect();
    for format in ["BC1_RGB_SRGB_BLOCK", "BC3_SRGB_BLOCK", "BC4_UNORM_BLOCK", "BC5_UNORM_BLOCK"] {
        assert!(formats.contains(&format), "no {format} texture in {:?}", t.formats);
    }
    // The scene's five (every material's own maps are overridden), each once.
    let compressed = t.block_compressed();
    assert_eq!(compressed, ours.len(), "{:?}", t.formats);
    for f in t.formats.iter().filter(|f| f.block_compressed) {
        // 4 or 8 bits a texel against 32 (a little more: the last levels are padded to a block).
        assert!(f.bytes * 3 < f.rgba8_bytes, "{f:?}");
    }
    assert!(t.bytes() < t.rgba8_bytes());
    assert_eq!(t.cache_hits, 0, "a fresh cache holds nothing");
    let report = first.report.to_markdown();
    assert!(report.contains("block-compressed") && report.contains("BC5_UNORM_BLOCK"), "{report}");
    let json = first.report.to_json();
    assert_eq!(json["textures"]["block_compressed"].as_u64(), Some(compressed as u64));

    let second = render(&pack, &scene, &options);
    assert_eq!(second.report.textures.cache_hits, compressed, "every compressed texture from the cache");
    assert_eq!(second.report.textures.formats, t.formats);
    assert!(second.frames[0].pixels == first.frames[0].pixels, "the cached textures draw the same frame");

    // Damage one entry: it is encoded again (and rewritten), the others still come from the cache.
    let entry = std::fs::read_dir(cache.join("textures"))
        .expect("the texture cache")
        .flat_map(|d| std::fs::read_dir(d.expect("entry").path()).expect("a key folder"))
        .map(|e| e.expect("entry").path())
        .next()
        .expect("a cache entry");
    let mut bytes = std::fs::read(&entry).expect("read the entry");
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x5a;
    std::fs::write(&entry, &bytes).expect("damage the entry");
    let third = render(&pack, &scene, &options);
    assert_eq!(third.report.textures.cache_hits, compressed - 1, "the damaged entry is a miss");
    assert!(third.frames[0].pixels == first.frames[0].pixels, "a damaged entry is never uploaded");
    assert_ne!(std::fs::read(&entry).expect("read the entry"), bytes, "the entry was rewritten");
}

#[test]
fn without_block_support_textures_upload_uncompressed() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_textures(dir.path());
    let search = [(dir.path().to_owned(), dir.path().to_owned())];
    let device = common::validating_device();
    let cases = [
        ("bricks.png", TextureEncoding::Color, vk::Format::BC1_RGB_SRGB_BLOCK, vk::Format::R8G8B8A8_SRGB),
        ("decal.png", TextureEncoding::Color, vk::Format::BC3_SRGB_BLOCK, vk::Format::R8G8B8A8_SRGB),
        ("puddles.png", TextureEncoding::Mask, vk::Format::BC4_UNORM_BLOCK, vk::Format::R8G8B8A8_UNORM),
        ("bumps.png", TextureEncoding::Normal, vk::Format::BC5_UNORM_BLOCK, vk::Format::R8G8B8A8_UNORM),
        ("black", TextureEncoding::Normal, vk::Format::R8G8B8A8_UNORM, vk::Format::R8G8B8A8_UNORM),
    ];
    let mut on = TextureCache::new(BlockSupport::of(&device), None);
    let mut off = TextureCache::new(BlockSupport::none("turned off by the test"), None);
    for (name, encoding, block, plain) in cases {
        let choose = move |_: &downpour_runtime::scene_gpu::Pixels| encoding;
        let i = off.load(&device, name, &choose, &search).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(off.image(i).desc().format, plain, "{name} without block support");
        assert_eq!(off.image(i).desc().mip_levels, if name == "black" { 1 } else { 7 });
        if device.has_texture_compression_bc() {
            let i = on.load(&device, name, &choose, &search).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(on.image(i).desc().format, block, "{name}");
        }
    }
    assert_eq!(off.stats().block_compressed(), 0);
    assert_eq!(off.stats().bytes(), off.stats().rgba8_bytes());
    assert!(off.stats().compression.starts_with("none (turned off by the test)"), "{}", off.stats().compression);
    drop((on, off));
    common::finish(device);
}
