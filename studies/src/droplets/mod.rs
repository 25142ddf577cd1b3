//! Water drops running down a pane of glass (chapter section 3.8; `includes/droplets.glsl`,
//! `materials/glass/`): the lattice's step mirrored on the CPU and its numerics.
//!
//! - [`lattice`]: one step of the lattice (`droplet_move`, then `droplet_gather`, rain, no
//!   wipers) operation for operation, generic over f32 (as the GPU) and f64, the library's
//!   hashes bit for bit; and the naive continuous-mass update it was chosen over.
//! - [`gpu`]: the pack's `droplet_move` and `droplet_gather` on the device, to hold the mirror
//!   against.
//! - [`study`]: mass drift, the step size (substeps a frame) against a many-substep
//!   reference, the lag of drops capped at one cell a step, stiff friction.
//! - [`report`]: their section of `downpour report accuracy`.

pub mod gpu;
pub mod lattice;
pub mod report;
pub mod study;

pub use lattice::{Cell, Droplets, Flow, Ledger, NaiveDroplets, Pane};
pub use study::{RunStats, Schedule, StepStudy};
