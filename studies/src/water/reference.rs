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
        let half_decay = (-0.5 * a).exp();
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
                    let v = half_decay * (half_decay * self.w[i] + dt * k * self.laplacian(&self.z, i));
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
                    z[i] = self.z[i] + half_decay * (half_decay * (self.z[i] - self.w[i]) + r2 * lap);
                    w[i] = self.z[i];
                }
            }
            Integrator::CrankNicolson => {
                // Jacobi on the increment d = z' - z (as the GPU does, see water_ripples.toml),
                // the damping split around the undamped solve:
                // d - (r²/4) lap d = dt v_h + (r²/2) lap z, v_h = e^{-a/2} v.
                let rhs: Vec<f64> =
                    (0..cells).map(|i| dt * half_decay * self.w[i] + 0.5 * r2 * self.laplacian(&self.z, i)).collect();
                let mut increment: Vec<f64> = (0..cells).map(|i| dt * half_decay * self.w[i]).collect();
                for _ in 0..jacobi_iterations {
                    increment = (0..cells)
                        .map(|i| (rhs[i] + 0.25 * r2 * self.neighbour_sum(&increment, i)) / (1.0 + r2))
                        .collect();
                }
                for i in 0..cells {
                    z[i] = self.z[i] + increment[i];
                    w[i] = if dt > 0.0 {
                        half_decay * (2.0 * increment[i] / dt - half_decay * self.w[i])
                    } else {
                        self.w[i]
                    };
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

/// A standing wave of a clamped square lattice (see the module docs), damped at `damping` per
/// second: `z = T(t) sin(kx (i + 1)) sin(ky (j + 1))` where `T` solves `T'' + damping T' + ω² T =
/// 0` from `T(0) = 1`, `T'(0) = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandingWave {
    /// Cells per side.
    pub n: usize,
    pub modes: [u32; 2],
    /// Wave speed over lattice spacing, `c/dx`, per second.
    pub c_over_dx: f64,
    /// Use the lattice's dispersion (true) or the PDE's (false).
    pub discrete: bool,
    /// Velocity damping per second.
    pub damping: f64,
}

impl StandingWave {
    /// The undamped wave.
    pub fn new(n: usize, modes: [u32; 2], c_over_dx: f64, discrete: bool) -> Self {
        Self { n, modes, c_over_dx, discrete, damping: 0.0 }
    }

    /// Wavenumbers per cell.
    pub fn wavenumbers(&self) -> [f64; 2] {
        self.modes.map(|m| std::f64::consts::PI * f64::from(m) / (self.n as f64 + 1.0))
    }

    /// Undamped angular frequency, radians per second.
    pub fn omega(&self) -> f64 {
        let [kx, ky] = self.wavenumbers();
        let mu = if self.discrete {
            4.0 * (kx / 2.0).sin().powi(2) + 4.0 * (ky / 2.0).sin().powi(2)
        } else {
            kx * kx + ky * ky
        };
        self.c_over_dx * mu.sqrt()
    }

    /// `T(t)` and the amplitude of its oscillation at `t` (`e^{-βt} sqrt(1 + (β/ω_d)²)` for
    /// `β = damping/2 < ω`, where `T = e^{-βt} (cos ω_d t + (β/ω_d) sin ω_d t)`); overdamped,
    /// `|T|` itself.
    fn time_factor(&self, t: f64) -> (f64, f64) {
        let (omega, beta) = (self.omega(), 0.5 * self.damping);
        if beta <= 0.0 {
            return ((omega * t).cos(), 1.0);
        }
        let decay = (-beta * t).exp();
        if beta < omega {
            let wd = (omega * omega - beta * beta).sqrt();
            let ratio = beta / wd;
            (decay * ((wd * t).cos() + ratio * (wd * t).sin()), decay * ratio.hypot(1.0))
        } else {
            let g = (beta * beta - omega * omega).sqrt().max(f64::MIN_POSITIVE);
            let value = decay * ((g * t).cosh() + beta / g * (g * t).sinh());
            (value, value.abs())
        }
    }

    /// The spatial shape, row-major, peak 1 at most.
    fn profile(&self) -> Vec<f64> {
        let [kx, ky] = self.wavenumbers();
        (0..self.n * self.n)
            .map(|i| {
                let (x, y) = ((i % self.n) as f64 + 1.0, (i / self.n) as f64 + 1.0);
                (kx * x).sin() * (ky * y).sin()
            })
            .collect()
    }

    /// The heights at time `t`, row-major.
    pub fn heights(&self, t: f64) -> Vec<f64> {
        let (factor, _) = self.time_factor(t);
        self.profile().into_iter().map(|p| factor * p).collect()
    }

    /// The wave's amplitude at `t`: the largest height it reaches on the lattice in the
    /// oscillation under way then (not the height now, which passes 0 at every node of `T`).
    pub fn amplitude(&self, t: f64) -> f64 {
        let peak = self.profile().iter().fold(0.0f64, |m, p| m.max(p.abs()));
        self.time_factor(t).1 * peak
    }

    /// The largest absolute difference of `heights` from the wave at `t`, over its amplitude
    /// then ([`Self::amplitude`]): a phase error reads the same at a node of `T` as at a crest.
    pub fn error(&self, heights: &[f64], t: f64) -> f64 {
        let exact = self.heights(t);
        let worst = heights.iter().zip(&exact).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        worst / self.amplitude(t).max(f64::MIN_POSITIVE)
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

/// The largest absolute difference over the largest absolute value of `reference`: for two
/// runs of one scheme (GPU against its f64 mirror), not for errors against a wave, whose
/// values pass 0 (use [`StandingWave::error`]).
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
        let args = StepArgs { dt, k: wave.c_over_dx.powi(2), damping: wave.damping, jacobi_iterations: iterations };
        for _ in 0..steps {
            lattice.step(&args);
        }
        wave.error(&lattice.z, steps as f64 * dt)
    }

    #[test]
    fn the_discrete_standing_wave_solves_the_lattice_equations() {
        // A very small time step leaves only the space-discrete solution.
        let wave = StandingWave::new(12, [2, 3], 1.0, true);
        let error = run(&wave, Integrator::Leapfrog, 0.01, 2.0, 0);
        assert!(error < 1e-4, "{error}");
    }

    #[test]
    fn leapfrog_converges_at_second_order_against_the_pde() {
        // A unit square: n + 1 spacings of 1 / (n + 1); c = 1; r = 0.5; t = 0.5.
        let errors: Vec<f64> = [15usize, 31, 63]
            .iter()
            .map(|&n| {
                let wave = StandingWave::new(n, [1, 1], n as f64 + 1.0, false);
                run(&wave, Integrator::Leapfrog, 0.5, 0.5, 0)
            })
            .collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!((order - 2.0).abs() < 0.15, "errors {errors:?}, order {order}");
        }
    }

    #[test]
    fn damped_runs_converge_at_second_order() {
        // The ToyShop's damping relative to its wave speed (0.8 s⁻¹ against c/dx = 15 s⁻¹),
        // and ten times as much: the centred damping keeps every scheme but Euler second order.
        for damping in [0.8 / 15.0, 0.8 / 1.5] {
            let wave = StandingWave { damping, ..StandingWave::new(24, [3, 2], 1.0, true) };
            for (integrator, sweeps) in
                [(Integrator::Leapfrog, 0), (Integrator::SymplecticEuler, 0), (Integrator::CrankNicolson, 400)]
            {
                let errors: Vec<f64> =
                    [0.4, 0.2, 0.1].iter().map(|&r| run(&wave, integrator, r, 12.0, sweeps)).collect();
                for pair in errors.windows(2) {
                    let order = (pair[0] / pair[1]).log2();
                    assert!(
                        (order - 2.0).abs() < 0.15,
                        "{integrator} at damping {damping}: errors {errors:?}, order {order}"
                    );
                }
            }
        }
    }

    #[test]
    fn stiff_damping_decays_without_flipping_sign() {
        // damping·dt = 50 per substep: the velocity is all but gone after one substep and the
        // heights stay finite and of one sign.
        for integrator in [Integrator::Leapfrog, Integrator::SymplecticEuler, Integrator::CrankNicolson] {
            // At rest: the previous height is the height (leapfrog), the velocity 0 (the others).
            let wave = StandingWave::new(12, [1, 1], 1.0, true);
            let mut lattice = wave.initial_lattice(Integrator::CrankNicolson, 0.1);
            lattice.integrator = integrator;
            if integrator == Integrator::Leapfrog {
                lattice.w = lattice.z.clone();
            }
            let args = StepArgs { dt: 0.1, k: 1.0, damping: 500.0, jacobi_iterations: 24 };
            let start = lattice.z.clone();
            for _ in 0..200 {
                lattice.step(&args);
                for (z, z0) in lattice.z.iter().zip(&start) {
                    assert!(
                        z.is_finite() && z * z0 >= 0.0 && z.abs() <= z0.abs() + 1e-12,
                        "{integrator}: {z} from {z0}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_amplitude_is_the_envelope_not_the_height_at_a_node() {
        let wave = StandingWave::new(16, [1, 1], 1.0, true);
        // At a quarter period the heights are 0, the amplitude is not.
        let t = std::f64::consts::FRAC_PI_2 / wave.omega();
        assert!(wave.heights(t).iter().all(|z| z.abs() < 1e-12));
        assert!((wave.amplitude(t) - wave.amplitude(0.0)).abs() < 1e-12);
        let damped = StandingWave { damping: 0.2, ..wave };
        let ratio = damped.amplitude(10.0) / damped.amplitude(0.0);
        assert!((ratio - (-1.0f64).exp()).abs() < 1e-12, "{ratio}");
    }

    #[test]
    fn symplectic_euler_is_leapfrog_on_another_state() {
        let wave = StandingWave::new(10, [1, 2], 1.0, true);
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
        let wave = StandingWave::new(24, [3, 2], 5.0, true);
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
            let wave = StandingWave::new(8, [1, 1], 1.0, true);
            let mut lattice = wave.initial_lattice(integrator, 0.3);
            let before = lattice.clone();
            lattice.step(&StepArgs { dt: 0.0, k: 1.0, damping: 5.0, jacobi_iterations: 8 });
            assert_eq!(lattice, before, "{integrator}");
        }
    }
}
