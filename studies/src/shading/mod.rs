//! Three of the library's fixed approximations held against references (issue 13): the shadow
//! map's 8-tap Poisson PCF, the ripple normals' Sobel filter and 8-bit map, and the lightmap
//! bake's sample count.
//!
//! - [`pcf`]: `shadow_pcf_kernel` of `includes/shadow.glsl` mirrored in f64 with the hardware's
//!   2×2 compare-bilinear, fixed and rotated, against the same disk integrated with many taps,
//!   for the library's 8 taps and generated Poisson sets of 4 to 64.
//! - [`kernel`]: the library's own `shadow_hard` / `shadow_pcf_fixed` / `shadow_pcf_rotated` in
//!   a compute kernel on the device: the mirror held against it, and the filters' GPU time.
//! - [`sobel`]: `materials/water/water_normals.toml`'s Sobel slope and 8-bit normal map against
//!   the analytic normal of a standing wave, by cells per wavelength (CPU only).
//! - [`bake`]: `assets/src/bake.rs`'s ambient-occlusion noise against its rays per texel, with
//!   the bake's CPU time.
//! - [`report`]: their sections of `downpour report accuracy`.

pub mod bake;
pub mod kernel;
pub mod pcf;
pub mod report;
pub mod rgbs_filter;
pub mod sobel;
