//! Numerical studies of the library's effects: each one runs an effect's kernels on the
//! runtime's public API (a [`downpour_runtime::Device`], the pack's permutations through
//! [`downpour_runtime::shaders::PipelineLibrary`]) beside an f64 reference, and measures error
//! against run time. They sit outside the runtime, which knows generic pass kinds only; the
//! frame a scene renders never goes through them. `downpour report accuracy` writes their report
//! ([`report`]).
//!
//! - [`water`]: the ripple lattice of the water effect, its encodings and the fog.
//! - [`rain`]: the raindrops' fall integrator (stiff and quadratic drag) and collision
//!   tunnelling.
//! - [`droplets`]: the drops running down a pane of glass: the lattice step mirrored on the
//!   CPU, its mass conservation, its step size and stiff friction.
//! - [`reflections`]: the streaky reflections' vertical blur against the Gaussian of the same
//!   variance, and the half-size reflection buffer against a full-size one.
//! - [`post`]: the Kawase glow against the Gaussian and its quarter size against full size, the
//!   tone map's spline against the exposure curve, and the Fresnel terms against the exact
//!   equations.
//! - [`shading`]: the shadow map's Poisson PCF against the disk it samples, the ripple normals'
//!   Sobel filter and 8-bit map against a standing wave's gradient, and the lightmap bake's
//!   noise against its rays per texel.
//! - [`textures`]: the block-compressed textures (BC1, BC3, BC4, BC5) against RGBA8: error,
//!   memory and encode time per texture.

pub mod droplets;
pub mod kernel;
pub mod post;
pub mod rain;
pub mod reflections;
pub mod report;
pub mod shading;
pub mod textures;
pub mod water;
