//! The f64 CPU reference of the ripple lattice, and analytic standing waves.
//!
//! [`ReferenceLattice`] runs the same stencils, boundaries, first iterates and `dt = 0` rules as
//! `materials/water/water_ripples.toml` line for line, in double precision, so a GPU run can be held
//! against it with an f32 tolerance. [`StandingWave`] is the exact solution the integrators
//! approximate: on a clamped lattice of `n` cells per side (the rim cells at indices -1 and `n`
//! held at 0), `z = cos(ωt) sin(kx (i + 1)) sin(ky (j + 1))` with `kx = π mx / (n + 1)`. With
//! the lattice's dispersion `ω = (c/dx) sqrt(4 sin²(kx/2) + 4 sin²(ky/2))` it solves the
//! space-discrete equations exactly (what is left is the integrator's time error); with the
//! continuous `ω = (c/dx) sqrt(kx² + ky²)` it solves the PDE (for convergence in `dx` and `dt`).

use super::stability::{Boundary, Integrator};

/// One substep's coefficients, as the ripple kernel receives them in `dispatch.args`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepArgs {
    /// Seconds.
    pub dt: f64,
    /// `c² / dx²` per second squared.
    pub k: f64,
    /// Velocity damping per second.
    pub damping: f64,
    /// Crank–Nicolson Jacobi sweeps.
    pub jacobi_iterations: u32,
}

/// A lattice in double precision: heights `z` and the second channel `w` (velocity, or the
/// previous height for leapfrog), row-major, `width` cells per row.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceLattice {
    pub width: usize,
    pub height: usize,
    pub boundary: Boundary,
    pub integrator: Integrator,
    pub z: Vec<f64>,
    pub w: Vec<f64>,
}

impl ReferenceLattice {
    /// A flat lattice at rest.
    pub fn new(width: usize, height: usize, boundary: Boundary, integrator: Integrator) -> Self {
        let cells = width * height;
        Self { width, height, boundary, integrator, z: vec![0.0; cells], w: vec![0.0; cells] }
    }

    fn fetch(&self, field: &[f64], x: isize, y: isize) -> f64 {
        let (w, h) = (self.width as isize, self.height as isize);
        match self.boundary {
            Boundary::Clamped if x < 0 || y < 0 || x >= w || y >= h => 0.0,
            Boundary::Clamped => field[(y * w + x) as usize],
            Boundary::Reflective => field[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize],
        }
    }

    fn neighbour_sum(&self, field: &[f64], i: usize) -> f64 {
        let (x, y) = ((i % self.width) as isize, (i / self.width) as isize);
        self.fetch(field, x + 1, y)
            + self.fetch(field, x - 1, y)
            + self.fetch(field, x, y + 1)
            + self.fetch(field, x, y - 1)
    }

    fn laplacian(&self, field: &[f64], i: usize) -> f64 {
        self.neighbour_sum(field, i) - 4.0 * field[i]
    }

    /// One substep of the lattice's integrator.
    pub fn step(&mut self, args: &StepArgs) {
        let StepArgs { dt, k, damping, jacobi_iterations } = *args;
        let a = damping * dt;
        let r2 = k * dt * dt;
        let cells = self.z.len();
        let (mut z, mut w) = (vec![0.0; cells], vec![0.0; cells]);
        match self.integrator {
            Integrator::Euler => {
                for i in 0..cells {
                    let lap = self.laplacian(&self.z, i);
                    z[i] = self.z[i] + dt * self.w[i];
                    w[i] = self.w[i] + dt * (k * lap - damping * self.w[i]);
                }
            }
            Integrator::SymplecticEuler => {
                for i in 0..cells {
                    let v = (self.w[i] + dt * k * self.laplacian(&self.z, i)) / (1.0 + a);
                    z[i] = self.z[i] + dt * v;
                    w[i] = v;
                }
            }
            Integrator::Leapfrog => {
                if dt <= 0.0 {
                    return;
                }
                for i in 0..cells {
                    let lap = self.laplacian(&self.z, i);
                    z[i] = self.z[i] + (self.z[i] - self.w[i] + r2 * lap) / (1.0 + a);
                    w[i] = self.z[i];
                }
            }
            Integrator::CrankNicolson => {
                // Jacobi on the increment d = z' - z (as the GPU does, see water_ripples.toml):
                // (1 + a) d - (r²/4) lap d = (1 + a/2) dt v + (r²/2) lap z.
                let rhs: Vec<f64> = (0..cells)
                    .map(|i| (1.0 + 0.5 * a) * dt * self.w[i] + 0.5 * r2 * self.laplacian(&self.z, i))
                    .collect();
                let mut increment: Vec<f64> =
                    (0..cells).map(|i| dt * self.w[i] * (1.0 + 0.5 * a) / (1.0 + a)).collect();
                for _ in 0..jacobi_iterations {
                    increment = (0..cells)
                        .map(|i| (rhs[i] + 0.25 * r2 * self.neighbour_sum(&increment, i)) / (1.0 + a + r2))
                        .collect();
                }
                for i in 0..cells {
                    z[i] = self.z[i] + increment[i];
                    w[i] = if dt > 0.0 { 2.0 * increment[i] / dt - self.w[i] } else { self.w[i] };
                }
            }
        }
        self.z = z;
        self.w = w;
    }

    /// The wave energy `Σ v²/2 + (k/2) Σ |∇z|²` over the lattice's edges, with `v` the velocity
    /// (for leapfrog, the difference of the two heights over `dt`). Bounded for a stable scheme.
    pub fn energy(&self, dt: f64, k: f64) -> f64 {
        let kinetic: f64 = match self.integrator {
            Integrator::Leapfrog => {
                self.z.iter().zip(&self.w).map(|(z, p)| ((z - p) / dt.max(f64::MIN_POSITIVE)).powi(2)).sum()
            }
            _ => self.w.iter().map(|v| v * v).sum(),
        };
        let mut potential = 0.0;
        for i in 0..self.z.len() {
            let (x, y) = ((i % self.width) as isize, (i / self.width) as isize);
            potential += (self.fetch(&self.z, x + 1, y) - self.z[i]).powi(2);
            potential += (self.fetch(&self.z, x, y + 1) - self.z[i]).powi(2);
        }
        0.5 * kinetic + 0.5 * k * potential
    }
}

impl ReferenceLattice {
    /// The energy leapfrog and symplectic Euler conserve exactly without damping, in units of
    /// `(dt·v)²`: `Σ u² + r² Σ z_prev · (-lap z)` with `u = z - z_prev`. It is positive (a norm
    /// of the state) exactly when `r <= 1/√2`, so "bounded below the limit" can be checked
    /// to rounding rather than eyeballed. For the one-step schemes it is `Σ u² + r² Σ z · (-lap z)`.
    pub fn conserved_energy(&self, dt: f64, k: f64) -> f64 {
        let r2 = k * dt * dt;
        let previous: Vec<f64> = match self.integrator {
            Integrator::Leapfrog => self.w.clone(),
            Integrator::SymplecticEuler => self.z.iter().zip(&self.w).map(|(z, v)| z - dt * v).collect(),
            _ => self.z.clone(),
        };
        let kinetic: f64 = match self.integrator {
            Integrator::Leapfrog | Integrator::SymplecticEuler => {
                self.z.iter().zip(&previous).map(|(z, p)| (z - p).powi(2)).sum()
            }
            _ => self.w.iter().map(|v| (dt * v).powi(2)).sum(),
        };
        let potential: f64 = (0..self.z.len()).map(|i| -previous[i] * self.laplacian(&self.z, i)).sum();
        kinetic + r2 * potential
    }
}

/// A standing wave of a clamped square lattice (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandingWave {
    /// Cells per side.
    pub n: usize,
    pub modes: [u32; 2],
    /// Wave speed over lattice spacing, `c/dx`, per second.
    pub c_over_dx: f64,
    /// Use the lattice's dispersion (true) or the PDE's (false).
    pub discrete: bool,
}

impl StandingWave {
    /// Wavenumbers per cell.
    pub fn wavenumbers(&self) -> [f64; 2] {
        self.modes.map(|m| std::f64::consts::PI * f64::from(m) / (self.n as f64 + 1.0))
    }

    /// Angular frequency, radians per second.
    pub fn omega(&self) -> f64 {
        let [kx, ky] = self.wavenumbers();
        let mu = if self.discrete {
            4.0 * (kx / 2.0).sin().powi(2) + 4.0 * (ky / 2.0).sin().powi(2)
        } else {
            kx * kx + ky * ky
        };
        self.c_over_dx * mu.sqrt()
    }

    /// The heights at time `t`, row-major.
    pub fn heights(&self, t: f64) -> Vec<f64> {
        let [kx, ky] = self.wavenumbers();
        let amplitude = (self.omega() * t).cos();
        (0..self.n * self.n)
            .map(|i| {
                let (x, y) = ((i % self.n) as f64 + 1.0, (i / self.n) as f64 + 1.0);
                amplitude * (kx * x).sin() * (ky * y).sin()
            })
            .collect()
    }

    /// A clamped lattice holding this wave at `t = 0`, its second channel set so that the
    /// integrator's first step is as accurate as its later ones: the exact height at `-dt` for
    /// leapfrog, the backward difference `(z(0) - z(-dt)) / dt` for symplectic Euler (which
    /// makes it the same sequence as leapfrog), the exact velocity 0 for the one-step schemes.
    pub fn initial_lattice(&self, integrator: Integrator, dt: f64) -> ReferenceLattice {
        let mut lattice = ReferenceLattice::new(self.n, self.n, Boundary::Clamped, integrator);
        lattice.z = self.heights(0.0);
        lattice.w = match integrator {
            Integrator::Leapfrog => self.heights(-dt),
            Integrator::SymplecticEuler if dt > 0.0 => {
                self.heights(-dt).iter().zip(&lattice.z).map(|(p, z)| (z - p) / dt).collect()
            }
            _ => vec![0.0; self.n * self.n],
        };
        lattice
    }
}

/// The largest absolute difference over the largest absolute value of `reference`.
pub fn relative_max_error(value: &[f64], reference: &[f64]) -> f64 {
    let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    value.iter().zip(reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::water::stability::{plan_substeps, StepRequest};

    fn run(wave: &StandingWave, integrator: Integrator, r: f64, t_end: f64, iterations: u32) -> f64 {
        let dt = r / wave.c_over_dx;
        let steps = (t_end / dt).round() as usize;
        let mut lattice = wave.initial_lattice(integrator, dt);
        let args = StepArgs { dt, k: wave.c_over_dx.powi(2), damping: 0.0, jacobi_iterations: iterations };
        for _ in 0..steps {
            lattice.step(&args);
        }
        relative_max_error(&lattice.z, &wave.heights(steps as f64 * dt))
    }

    #[test]
    fn the_discrete_standing_wave_solves_the_lattice_equations() {
        // A very small time step leaves only the space-discrete solution.
        let wave = StandingWave { n: 12, modes: [2, 3], c_over_dx: 1.0, discrete: true };
        let error = run(&wave, Integrator::Leapfrog, 0.01, 2.0, 0);
        assert!(error < 1e-4, "{error}");
    }

    #[test]
    fn leapfrog_converges_at_second_order_against_the_pde() {
        // A unit square: n + 1 spacings of 1 / (n + 1); c = 1; r = 0.5; t = 0.5.
        let errors: Vec<f64> = [15usize, 31, 63]
            .iter()
            .map(|&n| {
                let wave = StandingWave { n, modes: [1, 1], c_over_dx: n as f64 + 1.0, discrete: false };
                run(&wave, Integrator::Leapfrog, 0.5, 0.5, 0)
            })
            .collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!((order - 2.0).abs() < 0.15, "errors {errors:?}, order {order}");
        }
    }

    #[test]
    fn symplectic_euler_is_leapfrog_on_another_state() {
        let wave = StandingWave { n: 10, modes: [1, 2], c_over_dx: 1.0, discrete: true };
        let a = run(&wave, Integrator::Leapfrog, 0.6, 20.0, 0);
        let b = run(&wave, Integrator::SymplecticEuler, 0.6, 20.0, 0);
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }

    #[test]
    fn energy_stays_bounded_just_below_the_limit_and_grows_just_above() {
        let limit = std::f64::consts::FRAC_1_SQRT_2;
        let energy_ratio = |r: f64, steps: usize| -> (f64, f64) {
            let mut lattice = ReferenceLattice::new(16, 16, Boundary::Clamped, Integrator::Leapfrog);
            // A checkerboard-rich start: every mode, the fastest included.
            let mut seed = 0x2545_f491_4f6c_dd1du64;
            for z in &mut lattice.z {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                *z = (seed % 2001) as f64 / 1000.0 - 1.0;
            }
            lattice.w = lattice.z.clone();
            let args = StepArgs { dt: r, k: 1.0, damping: 0.0, jacobi_iterations: 0 };
            let start = lattice.conserved_energy(args.dt, args.k);
            let mut drift: f64 = 0.0;
            for _ in 0..steps {
                lattice.step(&args);
                drift = drift.max((lattice.conserved_energy(args.dt, args.k) / start - 1.0).abs());
            }
            (drift, lattice.z.iter().fold(0.0f64, |m, z| m.max(z.abs())))
        };
        let (drift, _) = energy_ratio(0.99 * limit, 10_000);
        assert!(drift < 1e-9, "below the limit the energy drifts by {drift:e}");
        let (_, peak) = energy_ratio(1.01 * limit, 2_000);
        assert!(peak.is_nan() || peak >= 1e6, "above the limit the heights stay at {peak}");
    }

    #[test]
    fn crank_nicolson_is_stable_at_r_five_with_its_planned_sweeps() {
        let request =
            StepRequest { jacobi_iterations: 24, ..StepRequest::new(Integrator::CrankNicolson, 5.0, 1.0, 1.0, 0.0) };
        let plan = plan_substeps(&request).unwrap();
        let wave = StandingWave { n: 24, modes: [3, 2], c_over_dx: 5.0, discrete: true };
        let mut lattice = wave.initial_lattice(Integrator::CrankNicolson, 1.0);
        for (i, z) in lattice.z.iter_mut().enumerate() {
            *z += if i % 2 == 0 { 0.5 } else { -0.5 };
        }
        let args = StepArgs { dt: plan.sub_dt, k: 25.0, damping: 0.0, jacobi_iterations: plan.jacobi_iterations };
        // The measured energy is not the one Crank–Nicolson conserves, so it oscillates; stable
        // means it stays within a bound and shows no trend.
        let start = lattice.energy(args.dt, args.k);
        let mut peaks = [0.0f64; 2];
        for step in 0..4000 * plan.substeps {
            lattice.step(&args);
            let half = usize::from(step >= 2000 * plan.substeps);
            peaks[half] = peaks[half].max(lattice.energy(args.dt, args.k));
        }
        assert!(peaks[1].is_finite() && peaks[1] < 1.5 * start, "{start} → {peaks:?} with {plan:?}");
        assert!(peaks[1] <= peaks[0] * 1.001, "a trend: {peaks:?}");
    }

    #[test]
    fn zero_time_step_changes_nothing() {
        for integrator in Integrator::ALL {
            let wave = StandingWave { n: 8, modes: [1, 1], c_over_dx: 1.0, discrete: true };
            let mut lattice = wave.initial_lattice(integrator, 0.3);
            let before = lattice.clone();
            lattice.step(&StepArgs { dt: 0.0, k: 1.0, damping: 5.0, jacobi_iterations: 8 });
            assert_eq!(lattice, before, "{integrator}");
        }
    }
}
