//! The post-processing and shading approximations of issue 13 (chapter sections 3.3.2, 3.4 and
//! 3.5): the Kawase glow against the Gaussian, its quarter size against full size, the tone
//! map's four-point spline against the curve it approximates, and the Fresnel terms against the
//! exact equations.
//!
//! - [`glow`]: the glow's passes (`materials/post/glow*.toml`, `kawase_blur.toml`) mirrored on
//!   the CPU in f64 as one linear operator, its point spread function, variance in closed form
//!   and error, for the effect's sequence of offsets and others.
//! - [`tonemap`]: `tonemap_spline_curve` for any number of control points, against the
//!   exposure curve its defaults lie on.
//! - [`fresnel`]: `fresnel_schlick` and `fresnel_power_term` against the exact dielectric
//!   Fresnel equations.
//! - [`kernel`]: those library functions and their references compiled into a compute kernel,
//!   for their values on the device and their GPU time an evaluation.
//! - [`render`]: the glow's GPU time at each of its `passes`, the plane test scene rendered.
//! - [`report`]: their sections of `downpour report accuracy`.

pub mod banding;
pub mod fresnel;
pub mod glow;
pub mod gradient;
pub mod kernel;
pub mod render;
pub mod report;
pub mod tonemap;

pub use glow::{Glow, GlowError, Upsample};
pub use kernel::{Function, ScalarKernel};
