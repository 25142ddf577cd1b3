//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The repository root (integration tests run with it as the working directory too).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A folder under `tests/`.
pub fn corpus_dir(name: &str) -> PathBuf {
    repo().join("tests").join(name)
}

/// The `downpour` binary built for this test run.
pub fn bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_downpour"))
}

/// `DOWNPOUR_BLESS=1` accepts the current output as the new expectation.
pub fn blessing() -> bool {
    std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1")
}

/// Where a world point lands in a `w`×`h` image from the scene's first camera key.
pub fn project(scene: &downpour_dsl::scene::Scene, p: [f64; 3], w: u32, h: u32) -> (f64, f64) {
    let key = &scene.camera.keys[0];
    let (eye, target) = (key.position.map(f64::from), key.target.map(f64::from));
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let norm = |a: [f64; 3]| {
        let l = dot(a, a).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let forward = norm(sub(target, eye));
    let right = norm(cross(forward, [0.0, 1.0, 0.0]));
    let up = cross(right, forward);
    let d = sub(p, eye);
    let (x, y, z) = (dot(d, right), dot(d, up), dot(d, forward));
    let f = 1.0 / (f64::from(scene.camera.fov_y).to_radians() / 2.0).tan();
    let aspect = f64::from(w) / f64::from(h);
    let ndc = (f * x / (z * aspect), f * y / z);
    ((ndc.0 + 1.0) / 2.0 * f64::from(w), (1.0 - ndc.1) / 2.0 * f64::from(h))
}

/// The scene pack of `scene` built from the repository's library into a temporary file
/// (through the shared test cache), read back.
pub fn scene_pack(scene: &downpour_dsl::scene::Scene) -> downpour_dsl::pack::Pack {
    use downpour_dsl::build::{build_scene_pack, BuildOptions, LibraryPaths};
    let dir = tempfile::tempdir().expect("temp dir");
    let options = BuildOptions {
        out: dir.path().join("scene.pack"),
        cache: Some(repo().join("target/downpour-test-cache")),
        jobs: 2,
        pack_budget: 1000,
        progress: &|_, _| {},
    };
    build_scene_pack(&LibraryPaths::in_repository(&repo()), scene, &options).unwrap_or_else(|d| panic!("{d}"));
    downpour_dsl::pack::Pack::read(&options.out).expect("read the pack back")
}

/// Render options for `frames` frames at `size`, keeping them, with the texture defaults the
/// materials name (the splash flipbook, the rainfall) found in the library's folder, as
/// `downpour render` finds them.
pub fn render_options(frames: u32, size: [u32; 2]) -> downpour_runtime::render::RenderOptions {
    downpour_runtime::render::RenderOptions {
        frames: Some(frames),
        size: Some(size),
        keep_frames: true,
        texture_dirs: vec![repo().join("materials")],
        ..Default::default()
    }
}

/// Rec. 709 luminance of each pixel, on the 0-255 scale of the encoded bytes.
pub fn luminance(image: &downpour_runtime::vulkan::Rgba8Image) -> Vec<f64> {
    image
        .pixels
        .chunks_exact(4)
        .map(|p| 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]))
        .collect()
}
