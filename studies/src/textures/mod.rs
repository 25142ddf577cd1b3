//! Block-compressed textures held against RGBA8 (issue 12): the runtime compresses colour
//! to BC1/BC3, masks to BC4 and normal maps to BC5, every mip level; this measures what that
//! costs in error and saves in memory, per texture.
//!
//! - [`images`]: the generated 256² test images (bricks, a puddle mask, brick normals) and the
//!   library's street textures, each with its kind.
//! - [`study`]: the runtime's encoder decoded by texpresso's decoder against the RGBA8 mip
//!   chain: PSNR and the largest error for colour and masks, angles for normal maps, bytes and
//!   encode time.
//! - [`kernel`]: `normal_from_map` on the device, for the tests to hold its contract and the
//!   study's CPU mirror of it to the shader.
//! - [`report`]: the section of `downpour report accuracy` and the error each kind is held to.

pub mod images;
pub mod kernel;
pub mod report;
pub mod study;
