//! GPU water ripples for the puddles (chapter section 3.7), with the numerics that keep them
//! honest.
//!
//! - [`stability`]: von Neumann growth factors of each integrator and the substep planner that
//!   refuses unstable configurations with the stability number.
//! - [`reference`]: the f64 CPU lattice (same stencils as the GLSL) and analytic standing waves.
//! - [`seeding`]: stochastic raindrops and the damped-sine splat.
//! - [`simulation`]: the GPU lattice on the raw Vulkan layer, from the `water_ripples`,
//!   `water_seed` and `water_normals` permutations of a pack.
//! - [`report`]: the water sections of `downpour report accuracy` ([`crate::report`]): error
//!   against run time for the ripples, the HDR encodings and the fog, with [`plot`] drawing the
//!   report's log-log PNGs and [`encodings`] mirroring `includes/hdr.glsl` and
//!   `includes/fog.glsl` in Rust.

pub mod encodings;
pub mod plot;
pub mod reference;
pub mod report;
pub mod seeding;
pub mod simulation;
/// The stability planner lives beside the effect checks that run it (`downpour_dsl::stability`).
pub use downpour_dsl::stability;

pub use reference::{ReferenceLattice, StandingWave, StepArgs};
pub use seeding::{Drop, RainSeeder, SplatShape};
pub use simulation::{LatticeImages, RippleDesc, RippleSimulation, WaterError};
pub use stability::{plan_substeps, Boundary, Integrator, StabilityError, StepPlan, StepRequest};
