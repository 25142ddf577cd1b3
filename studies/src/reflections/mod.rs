//! The streaky reflections of issue 10 (chapter section 3.5.1; `materials/reflections/`,
//! `includes/reflections.glsl`): the vertical streak against the Gaussian it approximates, and
//! the half-size reflection buffer against a full-size one.
//!
//! - [`streak`]: the two streak passes mirrored on the CPU in f64, tap for tap (bilinear taps
//!   at fractional offsets, the truncation at ±taps, the normalisation), their variance in
//!   closed form, and their error against the continuous Gaussian of the same variance.
//! - [`resample`]: sharp reflector shapes streaked at half size and read back at full size,
//!   against the same streak at full size (CPU).
//! - [`render`]: the reflection test scene rendered by the runtime: the streak passes' GPU time
//!   at the study's taps and spacings, and the effect against a full-size copy of it.
//! - [`report`]: their sections of `downpour report accuracy`.

pub mod render;
pub mod report;
pub mod resample;
pub mod streak;

pub use resample::{half_against_full, Downsample, ResampleError, Shape};
pub use streak::{measure, Kernel, Streak, StreakError};
