//! The shading studies (`studies/src/shading/`): the shadow map's Poisson PCF is exact where
//! the disk sees one depth and its error falls with taps, the Sobel normals are second order
//! and the 8-bit map's floor is what its rounding allows, and the lightmap bake's noise falls
//! at the rate the report gives. The sizes are smaller than the report's, to run in seconds.

#[path = "../../runtime/tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};

use downpour_dsl::includes::IncludeLibrary;
use downpour_dsl::scene_parse::load_scene;
use downpour_studies::shading::bake::{bake_noise, rays_traced};
use downpour_studies::shading::kernel::device_pcf;
use downpour_studies::shading::pcf::{self, Occluder, PcfSetup, ShadowTile};
use downpour_studies::shading::report;
use downpour_studies::shading::sobel;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn library() -> Vec<[f64; 2]> {
    report::library_disk(&root().join("includes")).unwrap_or_else(|e| panic!("{e}"))
}

/// The report's grid with a coarser reference.
fn small() -> PcfSetup {
    PcfSetup { reference_taps: 1024, ..PcfSetup::default() }
}

#[test]
fn the_librarys_disk_is_read_from_math_glsl() {
    let disk = library();
    assert_eq!(disk.len(), 8);
    assert_eq!(disk[0], [-0.6530, 0.6593]);
    assert_eq!(disk[7], [0.7243, 0.6088]);
    // What the comment above POISSON_DISK_8 claims: spread 0.68 apart, centroid within 0.01.
    assert!(pcf::min_distance(&disk) > 0.675, "{}", pcf::min_distance(&disk));
    let centroid = [0, 1].map(|c| disk.iter().map(|t| t[c]).sum::<f64>() / 8.0);
    assert!(centroid[0].hypot(centroid[1]) < 0.01, "{centroid:?}");
    assert!(pcf::library_disk("const vec2 POISSON_DISK_8[8] = vec2[8](vec2(0.1, 0.2));").is_none());
}

#[test]
fn pcf_is_exactly_lit_or_shadowed_where_the_disk_sees_one_depth() {
    let edge = Occluder::Edge { centre: [512.3, 511.7], degrees: 20.0 };
    let tile = ShadowTile::new(edge, 12.0);
    let (sin, cos) = 20f64.to_radians().sin_cos();
    let normal = [cos, sin];
    // 1.5 texels of radius plus a texel of the bilinear footprint: 4 texels clear either side.
    let lit = [512.3 + 4.0 * normal[0], 511.7 + 4.0 * normal[1]];
    let dark = [512.3 - 4.0 * normal[0], 511.7 - 4.0 * normal[1]];
    let disks = [library(), pcf::best_candidate_disk(64, pcf::POISSON_SEED), pcf::reference_disk(1024)];
    for disk in &disks {
        for cs in std::iter::once([1.0, 0.0]).chain(pcf::rotations()) {
            assert_eq!(pcf::pcf(&tile, disk, cs, lit), 1.0, "{} taps at {cs:?}", disk.len());
            assert_eq!(pcf::pcf(&tile, disk, cs, dark), 0.0, "{} taps at {cs:?}", disk.len());
        }
    }
    // The sampler's border is white (lit): at the corner of the map, a tap on the corner texel's
    // outer corner reads three border texels and the occluded one (clamp-to-edge would read the
    // occluded texel four times, 0); on its centre it reads it alone.
    let corner = ShadowTile::new(Occluder::Disc { centre: [0.5, 0.5], radius: 0.4 }, 4.0);
    assert_eq!(corner.compare_bilinear([0.0, 0.0], pcf::receiver_reference()), 0.75);
    assert_eq!(corner.compare_bilinear([0.5, 0.5], pcf::receiver_reference()), 0.0);
    assert_eq!(corner.compare_bilinear([-3.0, -3.0], pcf::receiver_reference()), 1.0);
}

#[test]
fn the_reference_has_converged_and_the_error_falls_with_taps() {
    let setup = small();
    // The reference of 1024 taps against 4096: well below the kernels' errors.
    assert!(report::reference_change(&setup, 4096) < 2e-4);
    let (rows, pixels) = pcf::rows(&library(), &setup);
    assert!(pixels > 200, "{pixels} penumbra pixels");
    let lib = &rows[0];
    assert!(lib.kind == pcf::DiskKind::Library && lib.disk.len() == 8);
    // The figures the report gives (mean 1.8e-2, max 7.8e-2; its reference is 4096 taps, this
    // one's within 2e-4 of it).
    assert!((1.7e-2..1.85e-2).contains(&lib.error.fixed_mean), "{:?}", lib.error);
    assert!(lib.error.fixed_max < 8e-2, "{:?}", lib.error);
    // Scaled to the disk's mean r², the library's taps match the reference's penumbra better.
    let scaled = &rows[1];
    assert_eq!(scaled.kind, pcf::DiskKind::LibraryScaled);
    assert!(scaled.error.fixed_mean < lib.error.fixed_mean, "{:?} {:?}", scaled.error, lib.error);
    let generated: Vec<_> = rows.iter().filter(|r| r.kind == pcf::DiskKind::BestCandidate).collect();
    assert_eq!(generated.iter().map(|r| r.disk.len()).collect::<Vec<_>>(), pcf::TAPS);
    // A set's error depends on its pattern as well as its size: never more than 10% above the
    // next smaller set's, and below the set of a quarter its size.
    let errors: Vec<(usize, f64)> = generated.iter().map(|r| (r.disk.len(), r.error.fixed_mean)).collect();
    for pair in errors.windows(2) {
        assert!(pair[1].1 < 1.1 * pair[0].1, "{errors:?}");
    }
    for pair in errors.windows(3) {
        assert!(pair[2].1 < pair[0].1, "{errors:?}");
    }
    for r in &generated {
        assert!((pcf::second_moment(&r.disk) - 0.5).abs() < 1e-9 && (pcf::anisotropy(&r.disk) - 1.0).abs() < 1e-6);
    }
    let (few, many) = (&generated[0].error, &generated[generated.len() - 1].error);
    assert!(many.fixed_mean < 0.3 * few.fixed_mean, "{few:?} {many:?}");
    assert!(many.rotated_noise < 0.3 * few.rotated_noise, "{few:?} {many:?}");
    // Rotation turns the pattern into noise; at 8 taps neither is small beside the other.
    assert!(lib.error.rotated_noise > 0.3 * lib.error.rotated_bias, "{:?}", lib.error);
}

#[test]
fn the_devices_pcf_is_the_mirrors_to_its_sub_texel_precision() {
    let device = common::validating_device();
    let includes = IncludeLibrary::load(&root().join("includes"), "includes")
        .unwrap_or_else(|d| panic!("loading the include library:\n{}", d.render()));
    let setup = PcfSetup { half_width: 3.0, ..small() };
    let gpu = device_pcf(&device, &includes, &setup, &library(), 0).unwrap_or_else(|e| panic!("{e}"));
    assert!(gpu.pixels > 50, "{gpu:?}");
    // 8 bits of sub-texel precision move a bilinear weight by up to 1/512 a tap.
    for (what, max) in [("fixed", gpu.max_fixed), ("rotated", gpu.max_rotated), ("hard", gpu.max_hard)] {
        assert!(max < 5e-3, "{what}: the device differs from the mirror by {max} ({gpu:?})");
    }
    // (A mirror that ignored the rotation would be off by the rotated kernel's noise, 1.7e-2 RMS
    // in the report: far above the bound.)
    assert!(gpu.ms.is_empty(), "no timing asked for");
    common::finish(device);
}

#[test]
fn sobel_normals_are_second_order_and_the_8_bit_floor_is_its_rounding() {
    let rows: Vec<_> = [8.0, 16.0, 32.0, 64.0].iter().map(|&w| sobel::measure(w, 64)).collect();
    let order = |of: fn(&sobel::SobelRow) -> f64| {
        -pcf::log_slope(&rows.iter().map(|r| (r.wavelength, of(r))).collect::<Vec<_>>())
    };
    assert!((order(|r| r.sobel_max) - 2.0).abs() < 0.2, "Sobel's order {}", order(|r| r.sobel_max));
    assert!((order(|r| r.central_max) - 2.0).abs() < 0.2, "the central difference's {}", order(|r| r.central_max));
    for r in &rows {
        // Sobel's smoothing adds k²/4 to the central difference's k²/6: 2.5× the error.
        let ratio = r.sobel_max / r.central_max;
        assert!((2.2..2.7).contains(&ratio), "{r:?}");
    }
    let bound = sobel::quantisation_bound_degrees();
    assert!((bound - 0.3892).abs() < 1e-3, "{bound}");
    let floor = rows.iter().map(|r| r.quantised_max).fold(0.0, f64::max);
    assert!(floor <= bound && floor > 0.75 * bound, "floor {floor}, bound {bound}");
    // The closed form at 4 cells a wavelength: (sin k / k) · (1 + cos k) / 2 with k = π/2.
    let (central, sobel) = sobel::slope_factors(std::f64::consts::FRAC_PI_2);
    assert!((central - 2.0 / std::f64::consts::PI).abs() < 1e-12);
    assert!((sobel - 1.0 / std::f64::consts::PI).abs() < 1e-12);
}

#[test]
fn the_bakes_noise_falls_faster_than_one_over_root_n_and_two_seeds_agree() {
    let scene = load_scene(&root().join(report::BAKE_SCENE)).unwrap_or_else(|d| panic!("{d}"));
    let study = bake_noise(&scene, &[8, 64], 512, 2, 1).unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(study.rows.iter().map(|r| rays_traced(r.ao_rays)).collect::<Vec<_>>(), [8, 64]);
    let slope = study.slope();
    // Stratified: between plain Monte Carlo's −0.5 and −1 (the report measures −0.84).
    assert!((-1.0..-0.65).contains(&slope), "slope {slope}");
    for r in &study.rows {
        let q = r.seeds_rms / r.ao_rms;
        assert!((0.85..1.15).contains(&q), "{r:?}");
        assert!(r.ao_rms > 0.0 && r.rms_relative > 0.0);
    }
    // 4 rays are traced as 8.
    assert_eq!(rays_traced(4), 8);
}

/// The report's sections on their own, written into a temporary folder (about 9 s on
/// lavapipe): the three headings and their plots; `DOWNPOUR_SHADING_OUT` keeps a copy.
#[test]
fn the_report_sections_write_their_markdown_and_plots() {
    let out = tempfile::tempdir().unwrap();
    let device = common::validating_device();
    let mut md = String::new();
    report::write_sections(&mut md, out.path(), &device, &root().join("includes"), "downpour report accuracy")
        .unwrap_or_else(|e| panic!("{e}"));
    common::finish(device);
    for heading in ["## Shadows:", "## Ripple normals:", "## Lightmaps:"] {
        assert!(md.contains(heading), "{heading} missing");
    }
    for png in ["accuracy-shading-pcf.png", "accuracy-shading-sobel.png", "accuracy-shading-bake.png"] {
        let path: &Path = &out.path().join(png);
        assert!(std::fs::metadata(path).map(|m| m.len() > 1000).unwrap_or(false), "{png}");
    }
    if let Ok(dir) = std::env::var("DOWNPOUR_SHADING_OUT") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(Path::new(&dir).join("shading.md"), &md).unwrap();
        for png in ["accuracy-shading-pcf.png", "accuracy-shading-sobel.png", "accuracy-shading-bake.png"] {
            std::fs::copy(out.path().join(png), Path::new(&dir).join(png)).unwrap();
        }
    }
}
