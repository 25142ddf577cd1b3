//! The banding of a smooth dark gradient on the device, before and after the HDR target became
//! half floats (issue 12): `scenes/test_gradient` (a white, dry plane lit by one dynamic point
//! light and nothing else) rendered with the library as it is and with a copy of it whose
//! scene target and its copies are `rgb10a2` again, as before.
//!
//! The measure, over the dark part of the frame (display codes below [`DARK`], where a 10-bit
//! UNORM target over [0, 4] steps by 0.004 of radiance): the largest jump of the green code
//! between horizontal neighbours, and how many distinct codes the dark part shows. The exact
//! gradient moves by a code or so a pixel there, and the tone map's dither adds one; the 10-bit
//! target's steps jump several codes at once and leave few levels.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use downpour_dsl::build::{build_scene_pack, BuildOptions, LibraryPaths};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene_parse::load_scene;
use downpour_dsl::Diagnostic;
use downpour_runtime::vulkan::{Device, Rgba8Image};

use crate::reflections::render::{render, scene_pack};
use crate::report::{io, ReportError};

pub const SCENE_FILE: &str = "scenes/test_gradient/scene.toml";
/// Display codes below this are the dark part the measure looks at.
pub const DARK: u8 = 48;
pub const SIZE: [u32; 2] = [256, 144];
/// The effect files whose half-float targets the copy turns back to `rgb10a2`.
const HALF_FLOAT_FILES: [&str; 3] = ["street/street.effect.toml", "glass/glass.effect.toml", "rain/rain.effect.toml"];

/// The dark part of a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradientBanding {
    /// The largest difference of green codes between horizontal neighbours both below [`DARK`].
    pub largest_jump: u8,
    /// Distinct green codes below [`DARK`].
    pub levels: usize,
    /// Pixels below [`DARK`].
    pub dark_pixels: usize,
}

/// The banding of `image`'s dark part.
pub fn measure(image: &Rgba8Image) -> GradientBanding {
    let (w, h) = (image.width as usize, image.height as usize);
    let g = |x: usize, y: usize| image.pixels[4 * (y * w + x) + 1];
    let (mut jump, mut levels, mut dark) = (0u8, [false; 256], 0);
    for y in 0..h {
        for x in 0..w {
            if g(x, y) < DARK {
                dark += 1;
                levels[g(x, y) as usize] = true;
                if x + 1 < w && g(x + 1, y) < DARK {
                    jump = jump.max(g(x, y).abs_diff(g(x + 1, y)));
                }
            }
        }
    }
    GradientBanding { largest_jump: jump, levels: levels.iter().filter(|&&l| l).count(), dark_pixels: dark }
}

/// A copy of `from` in `to`, folders and files.
fn copy_tree(from: &Path, to: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(to).map_err(io(to))?;
    for entry in std::fs::read_dir(from).map_err(io(from))? {
        let entry = entry.map_err(io(from))?;
        let target = to.join(entry.file_name());
        if entry.file_type().map_err(io(&entry.path()))?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target).map_err(io(&target))?;
        }
    }
    Ok(())
}

/// The library's materials with the scene target and its copies in `rgb10a2`, under `dir`.
fn ten_bit_materials(root: &Path, dir: &Path) -> Result<PathBuf, ReportError> {
    let materials = dir.join("materials");
    if materials.exists() {
        std::fs::remove_dir_all(&materials).map_err(io(&materials))?;
    }
    copy_tree(&root.join("materials"), &materials)?;
    for file in HALF_FLOAT_FILES {
        let path = materials.join(file);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        if !text.contains("format = \"rgba16f\"") {
            return Err(ReportError::Shader(
                Diagnostic::plain(format!("{file} has no half-float target to turn back into rgb10a2")).into(),
            ));
        }
        std::fs::write(&path, text.replace("format = \"rgba16f\"", "format = \"rgb10a2\"")).map_err(io(&path))?;
    }
    Ok(materials)
}

/// The gradient's banding with `rgb10a2` (before) and with the library's half floats (after),
/// rendered on `device`; the library is the repository's at `root`.
pub fn before_and_after(device: &Device, root: &Path) -> Result<(GradientBanding, GradientBanding), ReportError> {
    let scene = load_scene(&root.join(SCENE_FILE)).map_err(ReportError::Shader)?;
    let after_pack = scene_pack(root, &scene, "gradient")?;
    let dir = root.join("target/downpour/gradient-study");
    let materials = ten_bit_materials(root, &dir)?;
    let options = BuildOptions {
        out: dir.join("gradient-rgb10a2.pack"),
        cache: Some(root.join("target/downpour/cache")),
        jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
        pack_budget: downpour_dsl::build::DEFAULT_PACK_BUDGET,
        progress: &|_, _| {},
    };
    let paths = LibraryPaths::new(materials, "materials", root.join("includes"), "includes").with_scene(&scene);
    build_scene_pack(&paths, &scene, &options).map_err(ReportError::Shader)?;
    let before_pack = Arc::new(
        Pack::read(&options.out)
            .map_err(|e| ReportError::Shader(Diagnostic::plain(format!("{}: {e}", options.out.display())).into()))?,
    );
    let frame = |pack: &Arc<Pack>| -> Result<GradientBanding, ReportError> {
        let output = render(device, root, &scene, pack, 1, SIZE)?;
        Ok(measure(&output.frames[0]))
    };
    Ok((frame(&before_pack)?, frame(&after_pack)?))
}
