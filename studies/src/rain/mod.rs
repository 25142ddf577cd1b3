//! The raindrops of the rain effect (chapter section 3.6.2; `materials/rain/`): how exactly a
//! drop falls for any time step, and whether a drop can pass through a thin collider between
//! two frames.
//!
//! - [`fall`]: linear and quadratic drag, their exact solutions, and the integrators (the
//!   library's exact exponential update, explicit, symplectic and implicit Euler) on the CPU in
//!   f64 and f32, with their errors and their cost per drop-update.
//! - [`kernel`]: the library's update on the GPU, `includes/particles.glsl` compiled into a
//!   small compute kernel, with timestamps.
//! - [`collision`]: the tunnelling study: a naive inside-the-collider test, the library's
//!   rain-occlusion column test and a swept segment test, at 15, 30 and 60 fps.
//! - [`report`]: their sections of `downpour report accuracy`.

pub mod collision;
pub mod fall;
pub mod kernel;
pub mod report;

pub use collision::{tunnelling, CollisionTest, OcclusionMap, Slab, TestOutcome, TunnellingRow, TunnellingSetup};
pub use fall::{FallCase, FallError, FallMethod, QuadraticDrag, Trajectory};
pub use kernel::{FallKernel, KernelError};
