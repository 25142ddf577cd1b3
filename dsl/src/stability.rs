//! Stability of the ripple integrators, checked before anything runs.
//!
//! Von Neumann analysis of each integrator of `materials/water/water_ripples.toml` on the 5-point
//! lattice: a Fourier mode of the lattice is an eigenvector of the Laplacian with eigenvalue
//! `-mu`, `mu = 4 sin²(θx/2) + 4 sin²(θy/2)` in `[0, 8)`, and one substep maps its
//! (height, dt·velocity) pair by a 2×2 *amplification matrix* that depends on `mu`,
//! `r = c·dt/dx` and `a = damping·dt`. The growth factor of a configuration is the largest
//! spectral radius over the lattice's wavenumbers: above 1 some mode grows every step.
//!
//! Damping enters every scheme in a centred, time-symmetric form, so that damped runs keep the
//! scheme's order (second for all but Euler):
//! - `symplectic_euler` and `leapfrog` (one scheme on two states) take the velocity equation's
//!   damping exactly over the step, split symmetrically around the wave kick (Strang): with
//!   `E = e^{-a}` and `h = e^{-a/2}`, `u' = E u + h r² lap z`, `z' = z + u'` (`u = dt·v`), i.e.
//!   `e^{a/2} z' - 2 cosh(a/2) z + e^{-a/2} z_prev = r² lap z`, which is symmetric in time. The
//!   damping factor is exact and positive at any `a`, so stiff damping never flips a sign.
//! - `crank_nicolson` is the same split around the undamped trapezoidal step: the velocity is
//!   damped by `h` before and after it.
//! - `euler` stays the textbook explicit scheme (first order, `v' = v + dt (k lap z - damping v)`),
//!   the reference of what goes wrong.
//!
//! Closed forms (derived in the matrices below and checked against them in the tests):
//! - `euler`: `|λ|² = det = 1 - a + r²·mu`; stable exactly when `8 r² <= a <= 2`, so never
//!   without damping, and with damping only at small substeps.
//! - `symplectic_euler` and `leapfrog`: stable for `r² <= cosh(a/2) / 2`, i.e. `r <= 1/√2`
//!   undamped.
//! - `crank_nicolson` solved exactly: growth `e^{-a/2}`-bounded, 1 at any `r` without damping.
//!   The runtime solves it with a fixed number of Jacobi sweeps, which is a different scheme:
//!   its matrix is built with the sweeps and checked numerically, never assumed stable, and the
//!   solve must also converge: the sweeps shrink the worst mode's error by `r²/(1 + r²)` each
//!   ([`jacobi_residual`]), which must fall below the request's tolerance.
//!
//! [`plan_substeps`] turns a frame's time step into a number of equal substeps that keeps every
//! mode inside the stable region with a margin (and a Crank–Nicolson solve converged), or
//! returns a [`StabilityError`] that names `r`, the limit, the growth per step and what failed.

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
    // The exact damping of the velocity over a whole substep and over half of one.
    let (e, h) = ((-a).exp(), (-0.5 * a).exp());
    match config.integrator {
        Integrator::Euler => [[1.0, 1.0], [-s, 1.0 - a]],
        // u' = E u - h s z, z' = z + u'.
        Integrator::SymplecticEuler => [[1.0 - h * s, e], [-h * s, e]],
        // z' = z + E (z - z_prev) - h s z.
        Integrator::Leapfrog => [[1.0 + e - h * s, -e], [1.0, 0.0]],
        Integrator::CrankNicolson => {
            // Damping split around the undamped solve: u_h = h u, then (1 + s/4) z' =
            // (1 - s/4) z + u_h solved by Jacobi from the guess z + u_h, with diagonal 1 + r² and
            // the neighbours' share r² - s/4 of the mode; u' = h (2 (z' - z) - u_h). The velocity
            // from the increment stays neutral with an unconverged solve, where u' from the
            // velocity equation (the Laplacian of an unconverged z') amplifies its error by s.
            let exact = 1.0 + s / 4.0;
            let q = ((r2 - s / 4.0) / (1.0 + r2)).powi(config.jacobi_iterations.min(i32::MAX as u32) as i32);
            let solved = [(1.0 - s / 4.0) / exact, 1.0 / exact];
            // z' in terms of (z, u_h); the GPU iterates on the increment z' - z, the same
            // iteration in exact arithmetic without cancelling z' against z in f32.
            let z = [q + (1.0 - q) * solved[0], q + (1.0 - q) * solved[1]];
            [[z[0], h * z[1]], [h * 2.0 * (z[0] - 1.0), h * h * (2.0 * z[1] - 1.0)]]
        }
    }
}

/// The fraction of the first iterate's error a Crank–Nicolson solve of `sweeps` Jacobi sweeps
/// leaves in its slowest-converging mode at `r = c·dt/dx`: each sweep multiplies the error of
/// the mode with Laplacian eigenvalue `-mu` by `r² (1 - mu/4) / (1 + r²)`, largest in size,
/// `r² / (1 + r²)`, for the smoothest and the checkerboard modes. At `r = 0.5` one sweep removes
/// 80% of the error; at `r = 4000` it removes 6·10⁻⁸ of it.
pub fn jacobi_residual(r: f64, sweeps: u32) -> f64 {
    let r2 = r * r;
    (r2 / (1.0 + r2)).powf(f64::from(sweeps))
}

/// The Jacobi sweeps a Crank–Nicolson substep at `r` needs for [`jacobi_residual`] to reach
/// `tolerance` (in `(0, 1)`), saturating at `u32::MAX`.
pub fn jacobi_sweeps_needed(r: f64, tolerance: f64) -> u32 {
    let r2 = r * r;
    // ln(r² / (1 + r²)) = -ln(1 + 1/r²), accurate for large r where the ratio rounds to 1.
    let per_sweep = (1.0 / r2).ln_1p();
    let needed = (-tolerance.ln() / per_sweep).ceil();
    if needed.is_finite() && needed < f64::from(u32::MAX) {
        needed.max(0.0) as u32
    } else {
        u32::MAX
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

/// The largest stable `r` of an integrator in closed form at damping `a = damping·dt` per
/// substep, where there is one: `None` for Crank–Nicolson, whose Jacobi solve has no closed
/// form and is checked numerically.
///
/// Explicit Euler is stable exactly when `8 r² <= a <= 2`: the limit is `sqrt(a/8)`, 0 without
/// damping, and 0 (nothing is stable) for `a > 2`.
pub fn closed_form_limit(integrator: Integrator, a: f64) -> Option<f64> {
    match integrator {
        Integrator::Euler if a <= 2.0 => Some((a.max(0.0) / 8.0).sqrt()),
        Integrator::Euler => Some(0.0),
        Integrator::SymplecticEuler | Integrator::Leapfrog => Some(((0.5 * a).cosh() / 2.0).sqrt()),
        Integrator::CrankNicolson => None,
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
    /// The largest [`jacobi_residual`] a Crank–Nicolson substep may leave.
    pub jacobi_tolerance: f64,
    /// The fraction of the stability limit a substep may use (e.g. 0.9).
    pub margin: f64,
    pub max_substeps: u32,
    /// Run `euler` although the planner refuses it (only to show what goes wrong).
    pub allow_unstable_euler: bool,
}

/// The default [`StepRequest::jacobi_tolerance`]: a substep's solve leaves at most 1% of its first
/// iterate's error (24 sweeps reach it up to `r ≈ 2.17`).
pub const DEFAULT_JACOBI_TOLERANCE: f64 = 1e-2;

impl StepRequest {
    /// A request with the defaults: margin 0.9, at most 64 substeps, 24 Jacobi sweeps to a
    /// residual of 1%, Euler refused.
    pub fn new(integrator: Integrator, wave_speed: f64, spacing: f64, dt: f64, damping: f64) -> Self {
        Self {
            integrator,
            wave_speed,
            spacing,
            dt,
            damping,
            jacobi_iterations: 24,
            jacobi_tolerance: DEFAULT_JACOBI_TOLERANCE,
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
    /// Crank–Nicolson: the [`jacobi_residual`] of a substep's solve (0 for the other schemes).
    pub residual: f64,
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

    /// Whether some mode grows: only an `allow_euler` plan can.
    pub fn grows(&self) -> bool {
        self.substeps > 0 && self.growth > 1.0 + GROWTH_TOLERANCE
    }
}

/// Why a step cannot be planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StabilityError {
    #[error("invalid ripple step: {what} is {value} (it must be finite and {must})")]
    Invalid { what: &'static str, value: f64, must: &'static str },
    /// Explicit Euler, which is refused unless asked for: `plan` is the best it could do.
    #[error(
        "explicit Euler is refused unless `allow_euler = true`: it is first order and kept to show what goes \
         wrong; the frame has r = c·dt/dx = {r:.4}{}",
        euler_detail(.plan, *.max_substeps, *.planned, *.margin)
    )]
    EulerRefused { r: f64, plan: StepPlan, max_substeps: u32, planned: bool, margin: f64 },
    /// Some mode grows at every substep count up to the largest.
    #[error(
        "{integrator} cannot be made stable in {max_substeps} substeps: the frame has r = c·dt/dx = {r:.4}; \
         {max_substeps} substeps give r = {sub_r:.4} against the limit {limit} with growth {growth:.6} per step"
    )]
    Unstable { integrator: Integrator, r: f64, max_substeps: u32, sub_r: f64, limit: String, growth: f64 },
    /// Stable at the largest substep count, but not with the safety margin.
    #[error(
        "{integrator} is stable at {max_substeps} substeps (growth {growth:.6} per step) but not with the safety \
         margin {margin}: the frame has r = c·dt/dx = {r:.4}; {max_substeps} substeps give r = {sub_r:.4}, {detail}"
    )]
    OutsideMargin {
        integrator: Integrator,
        r: f64,
        max_substeps: u32,
        sub_r: f64,
        margin: f64,
        growth: f64,
        detail: String,
    },
    /// Crank–Nicolson's Jacobi solve leaves more than the tolerance at every substep count.
    #[error(
        "crank_nicolson's Jacobi solve does not converge in {sweeps} sweeps: the frame has r = c·dt/dx = {r:.4}; \
         {substeps} substeps give r = {sub_r:.4}, where each sweep keeps {kept:.4}% of the error and {sweeps} \
         sweeps leave {left:.4}% of it (tolerance {tolerance_pct}%); that r needs {needed} sweeps"
    )]
    Unconverged {
        r: f64,
        substeps: u32,
        sub_r: f64,
        sweeps: u32,
        kept: f64,
        left: f64,
        tolerance_pct: f64,
        needed: u32,
    },
}

fn euler_detail(plan: &StepPlan, max_substeps: u32, planned: bool, margin: f64) -> String {
    let limit = plan.limit.unwrap_or(0.0);
    if planned {
        format!(
            "; it would be stable in {} substeps (r = {:.4}, growth {:.6} per step) only because the damping \
             outweighs the growth (8 r² <= damping·dt per substep)",
            plan.substeps, plan.r, plan.growth
        )
    } else if plan.growth <= 1.0 + GROWTH_TOLERANCE {
        format!(
            "; even {max_substeps} substeps give r = {:.4} (growth {:.6} per step), above {margin} x its stable limit \
             sqrt(damping·dt / 8) = {limit:.4}",
            plan.r, plan.growth
        )
    } else {
        format!(
            "; it is unstable here: {max_substeps} substeps give r = {:.4} with growth {:.6} per step (stable only \
             for r <= sqrt(damping·dt / 8) = {limit:.4}, never without damping)",
            plan.r, plan.growth
        )
    }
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
    check(
        "the Jacobi tolerance",
        request.jacobi_tolerance,
        request.jacobi_tolerance > 0.0 && request.jacobi_tolerance < 1.0,
        "in (0, 1)",
    )?;
    check("the frame's Courant number", request.courant(), true, "finite")?;

    let cn = request.integrator == Integrator::CrankNicolson;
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
            residual: if cn { jacobi_residual(config.r, request.jacobi_iterations) } else { 0.0 },
        }
    };
    if request.dt == 0.0 {
        return Ok(StepPlan { substeps: 0, ..plan_with(1) });
    }
    // The margin applies to r: a substep must still be stable at r / margin.
    let stable = |plan: &StepPlan| plan.growth <= 1.0 + GROWTH_TOLERANCE;
    let within_margin = |plan: &StepPlan| match plan.limit {
        Some(limit) => plan.r <= request.margin * limit,
        None => {
            let config = StepConfig { r: plan.r / request.margin, ..plan.config(request.damping) };
            growth_any_lattice(&config) <= 1.0 + GROWTH_TOLERANCE
        }
    };
    let converged = |plan: &StepPlan| plan.residual <= request.jacobi_tolerance;
    let first = match closed_form_limit(request.integrator, request.damping * request.dt) {
        Some(limit) if limit > 0.0 => ((request.courant() / (request.margin * limit)).ceil() as u32).max(1),
        _ => 1,
    };
    let max = request.max_substeps.max(1);
    let mut substeps = first.min(max);
    let last = loop {
        let plan = plan_with(substeps);
        if stable(&plan) && within_margin(&plan) && converged(&plan) {
            if request.integrator == Integrator::Euler && !request.allow_unstable_euler {
                return Err(StabilityError::EulerRefused {
                    r: request.courant(),
                    plan,
                    max_substeps: max,
                    planned: true,
                    margin: request.margin,
                });
            }
            return Ok(plan);
        }
        if substeps >= max {
            break plan;
        }
        substeps += 1;
    };
    if request.integrator == Integrator::Euler {
        if request.allow_unstable_euler {
            // What goes wrong: one substep a frame, growing (the report and stderr say so).
            return Ok(plan_with(1));
        }
        return Err(StabilityError::EulerRefused {
            r: request.courant(),
            plan: last,
            max_substeps: max,
            planned: false,
            margin: request.margin,
        });
    }
    let limit_text = match last.limit {
        Some(limit) => format!("{limit:.4} (x {} margin)", request.margin),
        None => format!("of growth <= 1 at r / {}", request.margin),
    };
    if !stable(&last) {
        return Err(StabilityError::Unstable {
            integrator: request.integrator,
            r: request.courant(),
            max_substeps: max,
            sub_r: last.r,
            limit: limit_text,
            growth: last.growth,
        });
    }
    if !within_margin(&last) {
        let detail = match last.limit {
            Some(limit) => format!("above {} x the limit {limit:.4} = {:.4}", request.margin, request.margin * limit),
            None => {
                let config = StepConfig { r: last.r / request.margin, ..last.config(request.damping) };
                format!("and at r / {} some mode grows by {:.6} per step", request.margin, growth_any_lattice(&config))
            }
        };
        return Err(StabilityError::OutsideMargin {
            integrator: request.integrator,
            r: request.courant(),
            max_substeps: max,
            sub_r: last.r,
            margin: request.margin,
            growth: last.growth,
            detail,
        });
    }
    let r2 = last.r * last.r;
    Err(StabilityError::Unconverged {
        r: request.courant(),
        substeps: max,
        sub_r: last.r,
        sweeps: request.jacobi_iterations,
        kept: 100.0 * r2 / (1.0 + r2),
        left: 100.0 * last.residual,
        // Six significant digits: a tolerance given in f32 reads as written.
        tolerance_pct: (1e8 * request.jacobi_tolerance).round() / 1e6,
        needed: jacobi_sweeps_needed(last.r, request.jacobi_tolerance),
    })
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
        assert!(plan.residual <= DEFAULT_JACOBI_TOLERANCE && plan.substeps == 3, "{plan:?}");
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
        assert!(
            text.contains("the frame has r = c·dt/dx = 0.5000; it is unstable here: 64 substeps give r = 0.0078")
                && text.contains("never without damping")
                && text.contains("sqrt(damping·dt / 8) = 0.0000"),
            "{text}"
        );
        let err = plan_substeps(&StepRequest {
            max_substeps: 8,
            ..StepRequest::new(Integrator::Leapfrog, 100.0, 1.0, 1.0, 0.0)
        })
        .unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, StabilityError::Unstable { .. }), "{err:?}");
        assert!(
            text.contains("r = c·dt/dx = 100.0000") && text.contains("0.7071") && text.contains("growth"),
            "{text}"
        );
        let opted = plan_substeps(&StepRequest {
            allow_unstable_euler: true,
            ..StepRequest::new(Integrator::Euler, 1.0, 1.0, 0.5, 0.0)
        })
        .unwrap();
        assert!(opted.grows() && opted.substeps == 1, "{opted:?}");
    }

    #[test]
    fn stable_damped_euler_is_refused_for_what_it_is() {
        // a = 1 per frame, r = 0.1: 8 r² = 0.08 <= a / n for n up to 12, so it is stable, and
        // the message must not call it unstable.
        let err = plan_substeps(&StepRequest::new(Integrator::Euler, 0.1, 1.0, 1.0, 1.0)).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, StabilityError::EulerRefused { plan, .. } if !plan.grows()), "{text}");
        assert!(text.contains("allow_euler = true") && text.contains("would be stable in 1 substeps"), "{text}");
        assert!(!text.contains("unstable"), "{text}");
        let opted = plan_substeps(&StepRequest {
            allow_unstable_euler: true,
            ..StepRequest::new(Integrator::Euler, 0.1, 1.0, 1.0, 1.0)
        })
        .unwrap();
        assert!(!opted.grows(), "{opted:?}");
    }

    #[test]
    fn a_stable_step_outside_the_margin_says_so() {
        // r = 0.68 in one substep: below leapfrog's limit 0.7071, above 0.9 of it.
        let err = plan_substeps(&StepRequest {
            max_substeps: 1,
            ..StepRequest::new(Integrator::Leapfrog, 0.68, 1.0, 1.0, 0.0)
        })
        .unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, StabilityError::OutsideMargin { .. }), "{text}");
        assert!(
            text.contains("is stable at 1 substeps (growth 1.000000 per step) but not with the safety margin 0.9")
                && text.contains("above 0.9 x the limit 0.7071 = 0.6364"),
            "{text}"
        );
    }

    #[test]
    fn euler_is_stable_exactly_below_its_damped_limit() {
        for a in [0.05, 0.5, 1.9] {
            let limit = closed_form_limit(Integrator::Euler, a).unwrap();
            assert!((limit - (a / 8.0).sqrt()).abs() < 1e-15);
            assert!(growth_any_lattice(&config(Integrator::Euler, 0.999 * limit, a)) <= 1.0 + 1e-12, "a = {a}");
            assert!(growth_any_lattice(&config(Integrator::Euler, 1.01 * limit, a)) > 1.0, "a = {a}");
        }
        assert!(growth_any_lattice(&config(Integrator::Euler, 0.01, 2.5)) > 1.0);
    }

    #[test]
    fn crank_nicolson_refuses_a_solve_that_does_not_converge() {
        // r ≈ 4000 a frame with 24 sweeps: each sweep keeps 1 - 6e-8 of the error.
        let request =
            StepRequest { jacobi_iterations: 24, ..StepRequest::new(Integrator::CrankNicolson, 4000.0, 1.0, 1.0, 0.0) };
        let err = plan_substeps(&request).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, StabilityError::Unconverged { .. }), "{text}");
        let needed = jacobi_sweeps_needed(4000.0 / 64.0, DEFAULT_JACOBI_TOLERANCE);
        assert!(
            text.contains("does not converge in 24 sweeps")
                && text.contains("64 substeps give r = 62.5000")
                && text.contains(&format!("needs {needed} sweeps")),
            "{text}"
        );
        // With the sweeps it names, the same substeps pass.
        let plan = plan_substeps(&StepRequest { jacobi_iterations: needed, ..request }).unwrap();
        assert!(plan.residual <= DEFAULT_JACOBI_TOLERANCE, "{plan:?}");
        // The residual is the worst mode's contraction: one sweep at r = 1 halves it.
        assert!((jacobi_residual(1.0, 1) - 0.5).abs() < 1e-15);
        assert_eq!(jacobi_sweeps_needed(1.0, 0.25), 2);
        assert_eq!(jacobi_sweeps_needed(1e9, 1e-3), u32::MAX);
    }

    #[test]
    fn the_jacobi_residual_is_the_slowest_modes_contraction() {
        // Iterate the Jacobi map of each mode alone and compare with the bound.
        for r in [0.5f64, 2.0, 20.0] {
            let r2 = r * r;
            let worst = (0..=64)
                .map(|i| {
                    let mu = 8.0 * f64::from(i) / 64.0;
                    ((r2 - r2 * mu / 4.0) / (1.0 + r2)).abs()
                })
                .fold(0.0, f64::max);
            assert!((worst - jacobi_residual(r, 1)).abs() < 1e-12, "r = {r}");
        }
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
