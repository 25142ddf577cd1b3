//! The puddles' ripples in a render: one [`RippleSimulation`] for the whole scene, from its
//! `[water]` settings, stepped once per frame before the main pass samples its normal map.
//!
//! The frame's time step is `1 / rate`. [`PuddleWater::plan`] runs the stability planner on
//! it before anything is created, so a configuration that cannot be made stable is refused
//! with `r`, the limit and the growth per step (the [`StabilityError`]) before the first
//! frame. Each frame then seeds the raindrops that fell during it (a fixed-seed generator, so
//! renders repeat), takes the planned substeps and writes the Sobel normal map, in one timed
//! submission.

use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_dsl::scene::Water;

use super::seeding::{RainSeeder, SplatShape};
use super::simulation::{RippleDesc, RippleSimulation, WaterError};
use super::stability::{plan_substeps, StabilityError, StepPlan, StepRequest};
use crate::vulkan::{Device, Image, Result};

/// The seed of the raindrops: every render of a scene sees the same rain.
pub const RAIN_SEED: u64 = 0x7059_5f72_6169_6e21;

/// The splat radius of a drop, in cells.
const DROP_RADIUS: f32 = 6.0;

/// The simulation a scene's puddles sample, with its plan.
pub struct PuddleWater {
    simulation: RippleSimulation,
    request: StepRequest,
    plan: StepPlan,
    seeder: RainSeeder,
    drops_per_frame: f64,
    /// Fractional drops carried to the next frame.
    carry: f64,
    normal_strength: f32,
}

impl PuddleWater {
    /// The frame's step request for `water` at `rate` frames per second, and its plan.
    pub fn plan(water: &Water, rate: f32) -> std::result::Result<(StepRequest, StepPlan), StabilityError> {
        let request = StepRequest {
            jacobi_iterations: water.jacobi_sweeps,
            allow_unstable_euler: water.allow_euler,
            ..StepRequest::new(
                water.integrator,
                f64::from(water.wave_speed),
                f64::from(water.spacing),
                1.0 / f64::from(rate),
                f64::from(water.damping),
            )
        };
        let plan = plan_substeps(&request)?;
        Ok((request, plan))
    }

    /// The lattice `water` describes, with room for one frame's drops.
    pub fn desc(water: &Water, rate: f32) -> RippleDesc {
        let per_frame = (f64::from(water.drops_per_second) / f64::from(rate)).ceil() as u32;
        RippleDesc {
            width: water.size,
            height: water.size,
            integrator: water.integrator,
            max_drops: per_frame.clamp(1, 1 << 16),
            ..RippleDesc::toyshop()
        }
    }

    /// Plans, then creates the simulation: nothing is allocated for a refused plan.
    pub fn new(device: &Device, pack: Arc<Pack>, water: &Water, rate: f32) -> std::result::Result<Self, WaterError> {
        let (request, plan) = Self::plan(water, rate)?;
        let simulation = RippleSimulation::new(device, pack, Self::desc(water, rate))?;
        let mut seeder = RainSeeder::new(RAIN_SEED);
        seeder.mass = water.drop_mass;
        seeder.radius = DROP_RADIUS;
        Ok(Self {
            simulation,
            request,
            plan,
            seeder,
            drops_per_frame: f64::from(water.drops_per_second) / f64::from(rate),
            carry: 0.0,
            // Heights in metres over cells of `spacing` metres: slopes are dz / dx.
            normal_strength: 1.0 / water.spacing,
        })
    }

    pub fn request(&self) -> &StepRequest {
        &self.request
    }

    pub fn plan_taken(&self) -> &StepPlan {
        &self.plan
    }

    /// The normal map (`GENERAL` layout between frames) that puddle materials sample.
    pub fn normal_map(&self) -> &Image {
        self.simulation.normal_map()
    }

    pub fn simulation(&self) -> &RippleSimulation {
        &self.simulation
    }

    /// One frame: the drops that fell, the planned substeps, the normals. Returns GPU ms.
    pub fn frame(&mut self, device: &Device) -> Result<f64> {
        let due = self.drops_per_frame + self.carry;
        let count = (due.floor() as usize).min(self.simulation.desc().max_drops as usize);
        self.carry = due - count as f64;
        let desc = *self.simulation.desc();
        let drops = self.seeder.drops(count, desc.width, desc.height);
        let args = RippleSimulation::step_args(&self.request, &self.plan);
        self.simulation.frame(device, &drops, SplatShape::default(), &args, self.plan.substeps, self.normal_strength)
    }
}
