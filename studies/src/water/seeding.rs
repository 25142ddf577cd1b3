//! Raindrops for the ripple lattice: stochastic drops, uploaded as the texels the seeding kernel
//! (`materials/water/water_seed.toml`) reads.
//!
//! The chapter renders raindrops as points into a seeding texture, their colour proportional to
//! their mass, and splats each with a damped sine. Here the host draws the drops (a seeded
//! xorshift generator, so a run is reproducible) and the kernel adds every drop's splat to the
//! heights: a splat is a pure displacement, whichever state the integrator keeps.

/// One raindrop, in lattice cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drop {
    pub x: f32,
    pub y: f32,
    /// Splat amplitude at the centre, in height units (clamped to ±[`MAX_DROP_MASS`] on the GPU).
    pub mass: f32,
    /// Cells beyond which the splat is 0.
    pub radius: f32,
}

/// The largest drop mass the seeding kernel accepts (`MAX_DROP_MASS` in `water_seed.toml`).
pub const MAX_DROP_MASS: f32 = 1.0e4;

/// The splat's shape: a damped sine of `wavelength` cells decaying over `decay` cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplatShape {
    pub wavelength: f32,
    pub decay: f32,
}

impl Default for SplatShape {
    fn default() -> Self {
        Self { wavelength: 4.0, decay: 2.0 }
    }
}

/// Drops falling at random over a lattice.
#[derive(Clone, Debug)]
pub struct RainSeeder {
    state: u64,
    /// Mean drop mass and its spread (uniform in `mass · [1 - spread, 1 + spread]`).
    pub mass: f32,
    pub spread: f32,
    pub radius: f32,
}

impl RainSeeder {
    pub fn new(seed: u64) -> Self {
        Self { state: seed | 1, mass: 0.02, spread: 0.5, radius: 6.0 }
    }

    fn next_unit(&mut self) -> f32 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        (self.state >> 40) as f32 / (1u64 << 24) as f32
    }

    /// `count` drops over a `width` × `height` lattice.
    pub fn drops(&mut self, count: usize, width: u32, height: u32) -> Vec<Drop> {
        (0..count)
            .map(|_| Drop {
                x: self.next_unit() * width as f32,
                y: self.next_unit() * height as f32,
                mass: self.mass * (1.0 + self.spread * (2.0 * self.next_unit() - 1.0)),
                radius: self.radius,
            })
            .collect()
    }
}

/// The damped-sine splat of `ripple_splat` in `includes/water_ripples.glsl`, for the CPU
/// reference.
pub fn splat(d: f64, mass: f64, radius: f64, shape: SplatShape) -> f64 {
    if d.is_nan() || d >= radius {
        return 0.0;
    }
    let t = d / radius.max(1e-6);
    let window = (1.0 - t * t) * (1.0 - t * t);
    mass * window
        * (-d / f64::from(shape.decay).max(1e-6)).exp()
        * (std::f64::consts::TAU * d / f64::from(shape.wavelength).max(1e-6)).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_are_reproducible_and_inside_the_lattice() {
        let a = RainSeeder::new(7).drops(100, 64, 32);
        let b = RainSeeder::new(7).drops(100, 64, 32);
        assert_eq!(a, b);
        assert!(a.iter().all(|d| (0.0..64.0).contains(&d.x) && (0.0..32.0).contains(&d.y)));
        assert!(a.iter().all(|d| d.mass > 0.0));
    }

    #[test]
    fn the_splat_is_a_crest_at_the_centre_and_zero_at_the_radius() {
        let shape = SplatShape::default();
        assert!((splat(0.0, 2.0, 6.0, shape) - 2.0).abs() < 1e-12);
        assert_eq!(splat(6.0, 2.0, 6.0, shape), 0.0);
        assert!(splat(2.0, 2.0, 6.0, shape) < 0.0, "a trough half a wavelength out");
    }
}
