//! The block-compression study (`studies/src/textures/`) and the acceptance: the
//! compressed textures decode within their stated error (`report::bounds`) — BC1 colour, BC4
//! masks and BC5 normal maps, the generated images and the library's own textures — at the
//! memory their formats promise; and `normal_from_map`, which rebuilds z from a BC5 texel's x
//! and y, keeps its contract on the device and agrees with the study's CPU mirror of it.

#[path = "../../runtime/tests/common/mod.rs"]
mod common;

use std::path::Path;

use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::scene_gpu::mips::normal_from_xy;
use downpour_runtime::vulkan::vk;
use downpour_studies::textures::images::{self, Kind};
use downpour_studies::textures::kernel::normal_from_map_on_device;
use downpour_studies::textures::report::{self, bounds};
use downpour_studies::textures::study::{self, TextureRow};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repository root")
}

fn assert_within_bounds(r: &TextureRow) {
    match r.kind {
        Kind::Colour => {
            assert!(r.level0.psnr_db >= bounds::COLOUR_PSNR_DB, "{}: {:?}", r.name, r.level0);
            assert!(r.chain.psnr_db >= bounds::COLOUR_PSNR_DB, "{}: the chain {:?}", r.name, r.chain);
        }
        Kind::Mask => {
            for e in [&r.level0, &r.chain] {
                assert!(e.psnr_db >= bounds::MASK_PSNR_DB, "{}: {e:?}", r.name);
                assert!(e.max_error <= bounds::MASK_MAX_ERROR, "{}: {e:?}", r.name);
            }
        }
        Kind::Normal => {
            for e in [&r.level0, &r.chain] {
                assert!(e.mean_deg <= bounds::NORMAL_MEAN_DEG, "{}: {e:?}", r.name);
                assert!(e.p99_deg <= bounds::NORMAL_P99_DEG, "{}: {e:?}", r.name);
            }
        }
    }
}

#[test]
fn the_generated_images_decode_within_their_stated_error_in_a_quarter_of_the_memory() {
    let rows: Vec<TextureRow> = images::generated().iter().map(study::study).collect();
    let formats: Vec<(Kind, vk::Format, f64)> = rows.iter().map(|r| (r.kind, r.format, r.bits_per_texel)).collect();
    assert_eq!(
        formats,
        [
            (Kind::Colour, vk::Format::BC1_RGB_SRGB_BLOCK, 4.0),
            (Kind::Mask, vk::Format::BC4_UNORM_BLOCK, 4.0),
            (Kind::Normal, vk::Format::BC5_UNORM_BLOCK, 8.0)
        ]
    );
    for r in &rows {
        assert_within_bounds(r);
        // 256² with its chain: 87 381 texels, the last two levels padded to a block.
        assert_eq!(r.rgba8_bytes, 4 * 87_381, "{}", r.name);
        let blocks: u64 = [4096, 1024, 256, 64, 16, 4, 1, 1, 1].iter().sum();
        assert_eq!(r.bytes, blocks * if r.bits_per_texel == 4.0 { 8 } else { 16 }, "{}", r.name);
        // Not exact either: the images are hard enough to lose something.
        assert!(r.level0.psnr_db.is_finite() || r.level0.mean_deg > 0.0, "{}: {:?}", r.name, r.level0);
    }
}

#[test]
fn the_library_textures_decode_within_their_stated_error() {
    let samples = images::library(&root().join(report::LIBRARY_TEXTURES));
    for sample in &samples {
        assert_within_bounds(&study::study(sample));
    }
}

#[test]
fn the_section_has_a_row_for_every_texture() {
    let mut md = String::new();
    report::write_section(&mut md, root(), "downpour report accuracy");
    for name in ["generated bricks", "generated puddle mask", "generated brick normals"] {
        assert!(md.contains(&format!("| {name} |")), "no row for {name}:\n{md}");
    }
    assert!(md.contains("BC1 RGB SRGB") && md.contains("BC5 UNORM"), "{md}");
}

#[test]
fn normal_from_map_rebuilds_z_and_keeps_its_contract_on_the_device() {
    let device = common::validating_device();
    let includes = IncludeLibrary::load(&root().join("includes"), "includes")
        .unwrap_or_else(|d| panic!("loading the include library:\n{}", d.render()));
    let mut inputs: Vec<([f32; 3], f32)> = vec![
        ([0.5, 0.5, 1.0], 1.0),
        ([0.5, 0.5, 0.0], 1.0),
        ([1.0, 1.0, 0.5], 1.0),
        ([0.0, 0.0, 0.0], 1.0),
        ([1.0, 0.5, 0.0], 1.0),
        ([1.0, 1.0, 0.0], 0.0),
        ([0.8, 0.3, 0.0], 0.0),
        ([f32::NAN, 0.5, 0.5], 1.0),
        ([0.8, 0.3, 0.0], 2.0),
    ];
    // A sweep of 8-bit texels, to hold the CPU mirror to the shader.
    let sweep: Vec<(u8, u8)> =
        (0..=255u8).step_by(17).flat_map(|x| (0..=255u8).step_by(15).map(move |y| (x, y))).collect();
    let first_swept = inputs.len();
    inputs.extend(sweep.iter().map(|&(x, y)| ([f32::from(x) / 255.0, f32::from(y) / 255.0, 0.0], 1.0)));
    let out = normal_from_map_on_device(&device, &includes, &inputs).unwrap_or_else(|e| panic!("{e}"));
    for (n, (texel, strength)) in out.iter().zip(&inputs) {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!(n.iter().all(|c| c.is_finite()) && (len - 1.0).abs() < 1e-5, "{texel:?} × {strength}: {n:?}");
    }
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    let up = [0.0, 1.0, 0.0];
    // (0.5, 0.5) is the surface normal, whatever b holds.
    assert!(close(out[0], up) && close(out[1], up), "{:?} {:?}", out[0], out[1]);
    // On or beyond the unit disc: a normal lying in the surface (no +y), along its xy.
    let diagonal = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(out[2], [diagonal, 0.0, -diagonal]), "{:?}", out[2]);
    assert!(close(out[3], [-diagonal, 0.0, diagonal]), "{:?}", out[3]);
    assert!(close(out[4], [1.0, 0.0, 0.0]), "{:?}", out[4]);
    // Strength 0 is the surface normal, beyond the disc too. A NaN texel gives some unit
    // normal (checked above: GLSL leaves clamp(NaN) to the implementation), never NaN.
    assert!(close(out[5], up) && close(out[6], up), "{:?} {:?}", out[5], out[6]);
    // Strength 2 doubles x and y against the same z: tilted further than strength 1.
    let once = normal_from_xy(204, 77);
    assert!(out[8][1] < once[2] - 0.05, "{:?} against {once:?}", out[8]);
    // The mirror: tangent (x, y, z) is world (x, z, −y) in this frame.
    for (&(x, y), n) in sweep.iter().zip(&out[first_swept..]) {
        let m = normal_from_xy(x, y);
        assert!(close(*n, [m[0], m[2], -m[1]]), "texel ({x}, {y}): device {n:?}, mirror {m:?}");
    }
    common::finish(device);
}
