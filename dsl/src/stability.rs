//! Stability of the ripple integrators, checked before anything runs.
//!
//! Von Neumann analysis of each integrator of `materials/water/water_ripples.toml` on the 5-point
//! lattice: a Fourier mode of the lattice is an eigenvector of the Laplacian with eigenvalue
//! `-mu`, `mu = 4 sin²(θx/2) + 4 sin²(θy/2)` in `[0, 8)`, and one substep maps its
//! (height, dt·velocity) pair by a 2×2 *amplification matrix* that depends on `mu`,
//! `r = c·dt/dx` and `a = damping·dt`. The growth factor of a configuration is the largest
//! spectral radius over the lattice's wavenumbers: above 1 some mode grows every step.
//!
//! Closed forms (derived in the matrices below and checked against them in the tests):
//! - `euler`: undamped, `|λ|² = 1 + r²·mu`, above 1 for every mode but the uniform one: unstable
//!   at every time step.
//! - `symplectic_euler` and `leapfrog` (one scheme on two states, damping implicit): stable
//!   for `r² ≤ (2 + a) / 4`, i.e. `r ≤ 1/√2` undamped.
//! - `crank_nicolson` solved exactly: growth 1 at any `r` without damping. The runtime solves
//!   it with a fixed number of Jacobi sweeps, which is a different scheme: its matrix is built
//!   with the sweeps and checked numerically, never assumed stable.
//!
//! [`plan_substeps`] turns a frame's time step into a number of equal substeps that keeps every
//! mode inside the stable region with a margin, or returns a [`StabilityError`] that names `r`,
//! the limit and the growth per step.

/// The ripple integrators, as the `integrator` axis of `water_ripples` names them (defined
/// beside the scene's `[water]` settings, so compiler and runtime share it).
pub use crate::scene::Integrator;

/// The lattice boundary, as the `boundary` axis names it (see `includes/water_ripples.glsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Boundary {
    /// The cell beyond the edge mirrors the edge cell: waves bounce back.
    Reflective,
    /// The cell beyond the edge is held at height 0: a membrane fixed at its rim.
    Clamped,
}

impl Boundary {
    pub fn axis_value(self) -> &'static str {
        match self {
            Self::Reflective => "reflective",
            Self::Clamped => "clamped",
        }
    }

    /// The Laplacian eigenvalues `4 sin²(θ/2)` of one lattice axis of `n` cells.
    pub fn axis_eigenvalues(self, n: u32) -> Vec<f64> {
        let n = n.max(1);
        let theta = |m: u32| match self {
            Self::Reflective => std::f64::consts::PI * f64::from(m) / f64::from(n),
            Self::Clamped => std::f64::consts::PI * f64::from(m + 1) / f64::from(n + 1),
        };
        (0..n).map(|m| 4.0 * (theta(m) / 2.0).sin().powi(2)).collect()
    }
}

/// The numbers one substep depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepConfig {
    pub integrator: Integrator,
    /// `c·dt/dx` of one substep.
    pub r: f64,
    /// `damping·dt` of one substep.
    pub a: f64,
    /// Jacobi sweeps per Crank–Nicolson substep (ignored by the explicit integrators).
    pub jacobi_iterations: u32,
}

/// The 2×2 amplification matrix of one substep for the Fourier mode with Laplacian eigenvalue
/// `-mu`, acting on `(z, dt·v)` (for leapfrog, on `(z, z_prev)`).
pub fn amplification_matrix(config: &StepConfig, mu: f64) -> [[f64; 2]; 2] {
    let StepConfig { r, a, .. } = *config;
    let r2 = r * r;
    let s = r2 * mu;
    match config.integrator {
        Integrator::Euler => [[1.0, 1.0], [-s, 1.0 - a]],
        Integrator::SymplecticEuler => {
            let b = 1.0 / (1.0 + a);
            [[1.0 - s * b, b], [-s * b, b]]
        }
        Integrator::Leapfrog => {
            let b = 1.0 / (1.0 + a);
            [[1.0 + (1.0 - s) * b, -b], [1.0, 0.0]]
        }
        Integrator::CrankNicolson => {
            // (1 + a + s/4) z' = (1 + a - s/4) z + (1 + a/2) u, with u = dt·v; Jacobi from the
            // damping-only guess z + u (1 + a/2) / (1 + a), with diagonal 1 + a + r² and the
            // neighbours' share r² - s/4 of the mode. Velocity from u' = 2 (z' - z) - u: with an
            // unconverged solve this stays neutral, where u' from the velocity equation (which
            // applies the Laplacian to z') amplifies the solve's error by s and diverges.
            let exact = 1.0 + a + s / 4.0;
            let diag = 1.0 + a + r2;
            let q = ((r2 - s / 4.0) / diag).powi(config.jacobi_iterations.min(i32::MAX as u32) as i32);
            let guess = [1.0, (1.0 + 0.5 * a) / (1.0 + a)];
            let solved = [(1.0 + a - s / 4.0) / exact, (1.0 + 0.5 * a) / exact];
            let z = [q * guess[0] + (1.0 - q) * solved[0], q * guess[1] + (1.0 - q) * solved[1]];
            // u' = 2 (z' - z) - u. (The GPU iterates on the increment z' - z, which is the same
            // iteration in exact arithmetic and avoids cancelling z' against z in f32.)
            [z, [2.0 * (z[0] - 1.0), 2.0 * z[1] - 1.0]]
        }
    }
}

/// The spectral radius of a 2×2 matrix.
pub fn spectral_radius(m: [[f64; 2]; 2]) -> f64 {
    let trace = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = trace * trace / 4.0 - det;
    if disc >= 0.0 {
        let root = disc.sqrt();
        (trace / 2.0 + root).abs().max((trace / 2.0 - root).abs())
    } else {
        det.max(0.0).sqrt()
    }
}

/// The largest growth factor per substep over every Fourier mode of a `size` lattice.
pub fn growth_per_step(config: &StepConfig, size: [u32; 2], boundary: Boundary) -> f64 {
    let ex = boundary.axis_eigenvalues(size[0]);
    let ey = boundary.axis_eigenvalues(size[1]);
    let mut worst: f64 = 0.0;
    for &mx in &ex {
        for &my in &ey {
            worst = worst.max(spectral_radius(amplification_matrix(config, mx + my)));
        }
    }
    worst
}

/// The growth factor over every wavenumber of an unbounded lattice (`mu` in `[0, 8]`), an upper
/// bound for any lattice size.
pub fn growth_any_lattice(config: &StepConfig) -> f64 {
    const SAMPLES: u32 = 4096;
    (0..=SAMPLES)
        .map(|i| spectral_radius(amplification_matrix(config, 8.0 * f64::from(i) / f64::from(SAMPLES))))
        .fold(0.0, f64::max)
}

/// The largest stable `r` of an integrator in closed form, where there is one: `None` for
/// unconditionally stable schemes, `Some(0.0)` for undamped Euler.
///
/// Damped Euler is stable for small `r` (`|λ|² = 1 - a + s` needs `s <= a`) and Crank–Nicolson
/// with a finite number of Jacobi sweeps has no closed form: both are checked numerically.
pub fn closed_form_limit(integrator: Integrator, a: f64) -> Option<f64> {
    match integrator {
        Integrator::Euler if a <= 0.0 => Some(0.0),
        Integrator::SymplecticEuler | Integrator::Leapfrog => Some(((2.0 + a) / 4.0).sqrt()),
        Integrator::Euler | Integrator::CrankNicolson => None,
    }
}

/// What to plan: a frame's physical step and how to take it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRequest {
    pub integrator: Integrator,
    /// Wave speed in world units per second.
    pub wave_speed: f64,
    /// Lattice spacing in world units.
    pub spacing: f64,
    /// The frame's time step in seconds.
    pub dt: f64,
    /// Velocity damping per second.
    pub damping: f64,
    pub jacobi_iterations: u32,
    /// The fraction of the stability limit a substep may use (e.g. 0.9).
    pub margin: f64,
    pub max_substeps: u32,
    /// Run `euler` even though it is unstable (only to show what goes wrong).
    pub allow_unstable_euler: bool,
}

impl StepRequest {
    /// A request with the defaults: margin 0.9, at most 64 substeps, 24 Jacobi sweeps, Euler
    /// refused.
    pub fn new(integrator: Integrator, wave_speed: f64, spacing: f64, dt: f64, damping: f64) -> Self {
        Self {
            integrator,
            wave_speed,
            spacing,
            dt,
            damping,
            jacobi_iterations: 24,
            margin: 0.9,
            max_substeps: 64,
            allow_unstable_euler: false,
        }
    }

    /// `c·dt/dx` of the whole frame step.
    pub fn courant(&self) -> f64 {
        self.wave_speed * self.dt / self.spacing
    }
}

/// How a frame's step is taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepPlan {
    pub integrator: Integrator,
    /// Equal substeps per frame; 0 when the frame's step is 0.
    pub substeps: u32,
    /// Seconds per substep.
    pub sub_dt: f64,
    /// `c·dt/dx` of one substep.
    pub r: f64,
    /// The closed-form limit on `r` at this substep's damping, where there is one.
    pub limit: Option<f64>,
    /// The growth factor per substep over every wavenumber.
    pub growth: f64,
    pub jacobi_iterations: u32,
}

impl StepPlan {
    /// The per-substep configuration the plan was checked with.
    pub fn config(&self, damping: f64) -> StepConfig {
        StepConfig {
            integrator: self.integrator,
            r: self.r,
            a: damping * self.sub_dt,
            jacobi_iterations: self.jacobi_iterations,
        }
    }
}

/// Why a step cannot be planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StabilityError {
    #[error("invalid ripple step: {what} is {value} (it must be finite and {must})")]
    Invalid { what: &'static str, value: f64, must: &'static str },
    #[error(
        "explicit Euler is unstable for undamped waves: r = c·dt/dx = {r:.4} has growth {growth:.6} per step \
         (stable limit r <= {limit}); use symplectic_euler, leapfrog or crank_nicolson, or opt in to see it diverge"
    )]
    EulerRefused { r: f64, limit: f64, growth: f64 },
    #[error(
        "{integrator} cannot be made stable in {max_substeps} substeps: the frame has r = c·dt/dx = {r:.4}, \
         {substeps} substeps give r = {sub_r:.4} against the limit {limit} with growth {growth:.6} per step"
    )]
    TooManySubsteps {
        integrator: Integrator,
        r: f64,
        max_substeps: u32,
        substeps: u32,
        sub_r: f64,
        limit: String,
        growth: f64,
    },
}

/// Growth above this is instability; below it, rounding.
pub const GROWTH_TOLERANCE: f64 = 1e-12;

/// The substeps that keep `request` stable with its margin (see the module docs).
pub fn plan_substeps(request: &StepRequest) -> Result<StepPlan, StabilityError> {
    let check = |what, value: f64, ok: bool, must| {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(StabilityError::Invalid { what, value, must })
        }
    };
    check("the wave speed", request.wave_speed, request.wave_speed >= 0.0, ">= 0")?;
    check("the lattice spacing", request.spacing, request.spacing > 0.0, "> 0")?;
    check("the time step", request.dt, request.dt >= 0.0, ">= 0")?;
    check("the damping", request.damping, request.damping >= 0.0, ">= 0")?;
    check("the margin", request.margin, request.margin > 0.0 && request.margin <= 1.0, "in (0, 1]")?;
    check("the frame's Courant number", request.courant(), true, "finite")?;

    let plan_with = |substeps: u32| {
        let n = f64::from(substeps.max(1));
        let sub_dt = request.dt / n;
        let config = StepConfig {
            integrator: request.integrator,
            r: request.courant() / n,
            a: request.damping * sub_dt,
            jacobi_iterations: request.jacobi_iterations,
        };
        StepPlan {
            integrator: request.integrator,
            substeps,
            sub_dt,
            r: config.r,
            limit: closed_form_limit(request.integrator, config.a),
            growth: growth_any_lattice(&config),
            jacobi_iterations: request.jacobi_iterations,
        }
    };
    if request.dt == 0.0 {
        return Ok(StepPlan { substeps: 0, ..plan_with(1) });
    }
    if request.integrator == Integrator::Euler {
        let plan = plan_with(1);
        if request.allow_unstable_euler {
            return Ok(plan);
        }
        return Err(StabilityError::EulerRefused { r: plan.r, limit: 0.0, growth: plan.growth });
    }
    // The margin applies to r: a substep must still be stable at r / margin.
    let stable_with_margin = |plan: &StepPlan| {
        let config = StepConfig { r: plan.r / request.margin, ..plan.config(request.damping) };
        match plan.limit {
            Some(limit) => plan.r <= request.margin * limit && plan.growth <= 1.0 + GROWTH_TOLERANCE,
            None => growth_any_lattice(&config) <= 1.0 + GROWTH_TOLERANCE,
        }
    };
    let first = match closed_form_limit(request.integrator, request.damping * request.dt) {
        Some(limit) if limit > 0.0 => ((request.courant() / (request.margin * limit)).ceil() as u32).max(1),
        _ => 1,
    };
    let mut substeps = first.min(request.max_substeps.max(1));
    loop {
        let plan = plan_with(substeps);
        if stable_with_margin(&plan) {
            return Ok(plan);
        }
        if substeps >= request.max_substeps {
            return Err(StabilityError::TooManySubsteps {
                integrator: request.integrator,
                r: request.courant(),
                max_substeps: request.max_substeps,
                substeps,
                sub_r: plan.r,
                limit: match plan.limit {
                    Some(limit) => format!("{:.4} (x {} margin)", limit, request.margin),
                    None => format!("of growth <= 1 at r / {}", request.margin),
                },
                growth: plan.growth,
            });
        }
        substeps += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(integrator: Integrator, r: f64, a: f64) -> StepConfig {
        StepConfig { integrator, r, a, jacobi_iterations: 24 }
    }

    #[test]
    fn undamped_euler_grows_at_every_step_as_the_closed_form_says() {
        for r in [1e-3, 0.1, 0.5, 1.0] {
            let growth = growth_any_lattice(&config(Integrator::Euler, r, 0.0));
            let closed = (1.0 + r * r * 8.0).sqrt();
            assert!(growth > 1.0, "r = {r}: {growth}");
            assert!((growth - closed).abs() < 1e-9, "r = {r}: {growth} vs {closed}");
        }
    }

    #[test]
    fn symplectic_and_leapfrog_limit_is_one_over_root_two_undamped() {
        let limit = closed_form_limit(Integrator::Leapfrog, 0.0).unwrap();
        assert!((limit - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15);
        for integrator in [Integrator::SymplecticEuler, Integrator::Leapfrog] {
            let below = growth_any_lattice(&config(integrator, 0.999 * limit, 0.0));
            let above = growth_any_lattice(&config(integrator, 1.001 * limit, 0.0));
            assert!(below <= 1.0 + 1e-9, "{integrator} below: {below}");
            assert!(above > 1.0 + 1e-3, "{integrator} above: {above}");
        }
    }

    #[test]
    fn the_damped_limit_matches_the_matrices() {
        for a in [0.1, 1.0, 10.0] {
            let limit = closed_form_limit(Integrator::SymplecticEuler, a).unwrap();
            for integrator in [Integrator::SymplecticEuler, Integrator::Leapfrog] {
                assert!(growth_any_lattice(&config(integrator, 0.999 * limit, a)) <= 1.0 + 1e-9);
                assert!(growth_any_lattice(&config(integrator, 1.01 * limit, a)) > 1.0);
            }
        }
    }

    #[test]
    fn symplectic_euler_and_leapfrog_have_the_same_spectrum() {
        for (r, a, mu) in [(0.3, 0.0, 3.0), (0.7, 0.5, 7.9), (0.1, 20.0, 1.0)] {
            let se = spectral_radius(amplification_matrix(&config(Integrator::SymplecticEuler, r, a), mu));
            let lf = spectral_radius(amplification_matrix(&config(Integrator::Leapfrog, r, a), mu));
            assert!((se - lf).abs() < 1e-12, "{se} vs {lf}");
        }
    }

    #[test]
    fn converged_crank_nicolson_is_neutral_at_any_r() {
        for r in [0.5, 5.0, 50.0] {
            let growth = growth_any_lattice(&StepConfig {
                jacobi_iterations: 100_000,
                ..config(Integrator::CrankNicolson, r, 0.0)
            });
            assert!((growth - 1.0).abs() < 1e-9, "r = {r}: {growth}");
        }
    }

    #[test]
    fn jacobi_crank_nicolson_is_checked_not_assumed() {
        // At r = 5 the sweeps converge slowly; the planner's numbers decide.
        let plan = plan_substeps(&StepRequest {
            jacobi_iterations: 24,
            ..StepRequest::new(Integrator::CrankNicolson, 5.0, 1.0, 1.0, 0.0)
        })
        .unwrap();
        assert!(plan.growth <= 1.0 + GROWTH_TOLERANCE, "{plan:?}");
        let too_few =
            growth_any_lattice(&StepConfig { jacobi_iterations: 1, ..config(Integrator::CrankNicolson, 5.0, 0.0) });
        assert!(too_few > 1.0, "{too_few}");
    }

    #[test]
    fn lattice_growth_never_exceeds_the_unbounded_bound() {
        let c = config(Integrator::SymplecticEuler, 0.75, 0.0);
        for boundary in [Boundary::Reflective, Boundary::Clamped] {
            assert!(growth_per_step(&c, [16, 16], boundary) <= growth_any_lattice(&c) + 1e-12);
        }
    }

    #[test]
    fn the_planner_substeps_inside_the_margin() {
        let request = StepRequest::new(Integrator::Leapfrog, 2.0, 1.0, 1.0, 0.0);
        let plan = plan_substeps(&request).unwrap();
        assert_eq!(plan.substeps, 4, "{plan:?}"); // r = 2 → 2 / (0.9 · 0.7071) = 3.14 → 4
        assert!(plan.r <= 0.9 * std::f64::consts::FRAC_1_SQRT_2);
        let easy = plan_substeps(&StepRequest::new(Integrator::SymplecticEuler, 0.5, 1.0, 1.0, 0.0)).unwrap();
        assert_eq!(easy.substeps, 1);
    }

    #[test]
    fn refusals_name_r_the_limit_and_the_growth() {
        let err = plan_substeps(&StepRequest::new(Integrator::Euler, 1.0, 1.0, 0.5, 0.0)).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, StabilityError::EulerRefused { .. }));
        assert!(text.contains("r = c·dt/dx = 0.5000") && text.contains("growth 1.7320"), "{text}");
        let err = plan_substeps(&StepRequest {
            max_substeps: 8,
            ..StepRequest::new(Integrator::Leapfrog, 100.0, 1.0, 1.0, 0.0)
        })
        .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("r = c·dt/dx = 100.0000") && text.contains("0.7071") && text.contains("growth"),
            "{text}"
        );
        let opted = plan_substeps(&StepRequest {
            allow_unstable_euler: true,
            ..StepRequest::new(Integrator::Euler, 1.0, 1.0, 0.5, 0.0)
        })
        .unwrap();
        assert!(opted.growth > 1.0);
    }

    #[test]
    fn bad_numbers_are_errors_and_a_zero_step_is_no_substeps() {
        for dt in [-1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                plan_substeps(&StepRequest::new(Integrator::Leapfrog, 1.0, 1.0, dt, 0.0)),
                Err(StabilityError::Invalid { .. })
            ));
        }
        assert!(plan_substeps(&StepRequest::new(Integrator::Leapfrog, 1.0, 0.0, 0.1, 0.0)).is_err());
        let plan = plan_substeps(&StepRequest::new(Integrator::Euler, 1.0, 1.0, 0.0, 0.0)).unwrap();
        assert_eq!(plan.substeps, 0);
    }

    #[test]
    fn stiff_damping_keeps_both_roots_positive() {
        // a = 100: the eigenvalues are real and in (0, 1], so nothing changes sign.
        for integrator in [Integrator::SymplecticEuler, Integrator::Leapfrog, Integrator::CrankNicolson] {
            for mu in [0.0, 1.0, 4.0, 8.0] {
                let m = amplification_matrix(&config(integrator, 0.5, 100.0), mu);
                let trace = m[0][0] + m[1][1];
                let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
                let disc = trace * trace / 4.0 - det;
                assert!(disc >= 0.0 && trace / 2.0 - disc.sqrt() >= -1e-12, "{integrator} mu = {mu}: {m:?}");
            }
        }
    }
}
