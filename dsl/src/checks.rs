//! The named checks an effect file asks for (`[effect] checks = ["wave_equation"]`): what
//! data cannot express, run when the frame is resolved, before anything is created. A check
//! reads the scene's settings, refuses what cannot run (a diagnostic at the scene's line), and
//! sets the effect parameters it provides, by name, for the passes to use (a substep count for
//! `loop`, a time step for `args`, a bool for `when`). The effect declares the parameters it
//! wants; a scene may not override them.
//!
//! - `wave_equation`: the ripple lattice of the scene's `[water]` table. The stability planner
//!   ([`crate::stability::plan_substeps`]) turns the frame's time step into substeps that keep
//!   every mode of the lattice inside the integrator's stable region, or refuses the
//!   configuration with `r`, the limit and the growth per step.
//! - `reflectors`: whether the scene names any object a reflector (`reflector = true`), as the
//!   bool `reflectors`, for the `when` of the passes that draw and streak them: a scene with
//!   no reflector runs none of them.

use crate::diagnostic::Diagnostic;
use crate::scene::{Integrator, Scene, Water};
use crate::stability::{plan_substeps, StabilityError, StepPlan, StepRequest};

/// The parameters `wave_equation` sets (bools are 0 or 1).
pub const WAVE_EQUATION_OUTPUTS: &[&str] = &[
    "lattice_size",
    "substeps",
    "sweeps",
    "sub_dt",
    "wave_k",
    "damping",
    "drops_per_frame",
    "drop_mass",
    "normal_scale",
    "euler",
    "symplectic_euler",
    "leapfrog",
    "crank_nicolson",
    "stores_velocity",
];

/// The parameters `reflectors` sets.
pub const REFLECTORS_OUTPUTS: &[&str] = &["reflectors"];

/// The parameters a check sets.
pub fn outputs(check: &str) -> &'static [&'static str] {
    match check {
        "wave_equation" => WAVE_EQUATION_OUTPUTS,
        "reflectors" => REFLECTORS_OUTPUTS,
        _ => &[],
    }
}

/// The scene's frame rate: its `rate`, 24 frames a second when it gives none.
pub fn frame_rate(scene: &Scene) -> f32 {
    if scene.rate > 0.0 {
        scene.rate
    } else {
        24.0
    }
}

/// One frame's step request for the lattice `water` describes at `rate` frames a second.
pub fn wave_request(water: &Water, rate: f32) -> StepRequest {
    StepRequest {
        jacobi_iterations: water.jacobi_sweeps,
        jacobi_tolerance: f64::from(water.jacobi_tolerance),
        allow_unstable_euler: water.allow_euler,
        ..StepRequest::new(
            water.integrator,
            f64::from(water.wave_speed),
            f64::from(water.spacing),
            1.0 / f64::from(rate),
            f64::from(water.damping),
        )
    }
}

/// The most lattice-cell updates one frame's ripples may take: at about 0.13·10⁹ a second on
/// lavapipe (2 cores) that is two seconds, well inside the runtime's wait for a frame, and a
/// millisecond-scale share of a discrete GPU's frame. Beyond it a valid-looking scene would hang
/// the device or time out; it is refused up-front with what it would cost.
pub const MAX_RIPPLE_CELL_UPDATES: u64 = 1 << 28;

/// The lattice-cell updates of one frame: cells × substeps × dispatches per substep (one for an
/// explicit integrator; right-hand side, sweeps and finish for Crank–Nicolson).
pub fn ripple_cell_updates(water: &Water, plan: &StepPlan) -> u64 {
    let dispatches = match plan.integrator {
        Integrator::CrankNicolson => u64::from(plan.jacobi_iterations) + 2,
        _ => 1,
    };
    u64::from(water.size).pow(2) * u64::from(plan.substeps) * dispatches
}

/// The scene's lattice settings (the defaults when it has no `[water]` table), its request and
/// plan, or the refusal at the `[water]` table.
pub fn wave_plan(scene: &Scene) -> Result<(Water, StepRequest, StepPlan), Diagnostic> {
    let water = scene.water.clone().unwrap_or_default();
    let rate = frame_rate(scene);
    let request = wave_request(&water, rate);
    let refuse = |message: String, hint: &str| {
        Diagnostic::at(
            &scene.file,
            water.span.clone(),
            format!("the scene's [water] cannot run at {rate} frames per second: {message}"),
        )
        .with_hint(hint)
    };
    let plan = plan_substeps(&request).map_err(|e| {
        let hint = match e {
            StabilityError::Unconverged { .. } => {
                "raise `jacobi_sweeps` (or `jacobi_tolerance`), lower `wave_speed`, raise `spacing` or \
                 `scene.rate`, or use an explicit integrator; the runtime never runs an unconverged solve"
            }
            StabilityError::EulerRefused { .. } => {
                "use `leapfrog`, `symplectic_euler` or `crank_nicolson`, or set `allow_euler = true` to see it run"
            }
            _ => {
                "lower `wave_speed`, raise `spacing` or `scene.rate`, or use `crank_nicolson`; \
                 the runtime never runs an unstable lattice"
            }
        };
        refuse(e.to_string(), hint)
    })?;
    let updates = ripple_cell_updates(&water, &plan);
    if updates > MAX_RIPPLE_CELL_UPDATES {
        let per_substep = updates / (u64::from(water.size).pow(2) * u64::from(plan.substeps.max(1)));
        return Err(refuse(
            format!(
                "its ripples would take {updates} lattice-cell updates a frame ({}² cells × {} substeps × {per_substep} \
                 dispatches), above the limit of {MAX_RIPPLE_CELL_UPDATES} a frame",
                water.size, plan.substeps
            ),
            "use fewer cells (`size`), fewer `jacobi_sweeps`, or an explicit integrator at more substeps; the limit keeps \
             one frame's ripples to seconds on a CPU device and inside a GPU's wait for a frame",
        ));
    }
    Ok((water, request, plan))
}

/// What a check found, for the render report: one line for people and the same figures as JSON.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckSummary {
    pub check: String,
    pub text: String,
    pub figures: serde_json::Value,
    /// What the user must hear although the check passed (an `allow_euler` lattice that grows):
    /// in the report and on stderr.
    pub warnings: Vec<String>,
}

/// A check that passed: the values of the parameters it sets, by name, and its summary.
#[derive(Clone, Debug)]
pub struct CheckOutcome {
    pub values: Vec<(&'static str, f64)>,
    pub summary: CheckSummary,
}

/// Runs `check` on `scene`: the values of the parameters it sets and what it found.
pub fn run(check: &str, scene: &Scene) -> Result<CheckOutcome, Diagnostic> {
    match check {
        "wave_equation" => {
            let (water, request, plan) = wave_plan(scene)?;
            let rate = f64::from(frame_rate(scene));
            let is = |i: Integrator| f64::from(u8::from(water.integrator == i));
            let limit = plan.limit.map_or("none: checked numerically".to_owned(), |l| format!("{l:.4}"));
            let mut warnings = Vec::new();
            if plan.grows() {
                let per_second = plan.growth.powf(f64::from(plan.substeps) * rate);
                warnings.push(format!(
                    "the [water] lattice is unstable and runs only because `allow_euler = true`: {} grows by {:.6} per \
                     substep, ×{} a second in its fastest mode; its heights will overflow",
                    plan.integrator,
                    plan.growth,
                    if per_second.is_finite() { format!("{per_second:.3e}") } else { "more than 1e308".to_owned() }
                ));
            }
            let solve = if plan.integrator == Integrator::CrankNicolson {
                format!(", Jacobi residual {:.1e} in {} sweeps", plan.residual, plan.jacobi_iterations)
            } else {
                String::new()
            };
            let summary = CheckSummary {
                check: check.to_owned(),
                text: format!(
                    "{} on {}² cells, frame r = c·dt/dx = {:.4}, {} substeps per frame at r = {:.4} (limit {limit}), \
                     growth {:.6} per substep{solve}{}",
                    plan.integrator,
                    water.size,
                    request.courant(),
                    plan.substeps,
                    plan.r,
                    plan.growth,
                    if plan.grows() { " (UNSTABLE: allow_euler)" } else { "" },
                ),
                figures: serde_json::json!({
                    "integrator": plan.integrator.to_string(),
                    "size": water.size,
                    "frame_r": request.courant(),
                    "r": plan.r,
                    "limit": plan.limit,
                    "growth": plan.growth,
                    "substeps_per_frame": plan.substeps,
                    "sub_dt": plan.sub_dt,
                    "jacobi_residual": plan.residual,
                    "cell_updates_per_frame": ripple_cell_updates(&water, &plan),
                    "unstable": plan.grows(),
                }),
                warnings,
            };
            let values = vec![
                ("lattice_size", f64::from(water.size)),
                ("substeps", f64::from(plan.substeps)),
                ("sweeps", f64::from(plan.jacobi_iterations)),
                ("sub_dt", plan.sub_dt),
                ("wave_k", (request.wave_speed / request.spacing).powi(2)),
                ("damping", request.damping),
                ("drops_per_frame", f64::from(water.drops_per_second) / rate),
                ("drop_mass", f64::from(water.drop_mass)),
                // Heights in metres over cells of `spacing` metres: slopes are dz / dx.
                ("normal_scale", 1.0 / f64::from(water.spacing)),
                ("euler", is(Integrator::Euler)),
                ("symplectic_euler", is(Integrator::SymplecticEuler)),
                ("leapfrog", is(Integrator::Leapfrog)),
                ("crank_nicolson", is(Integrator::CrankNicolson)),
                ("stores_velocity", f64::from(u8::from(!water.integrator.stores_previous_height()))),
            ];
            Ok(CheckOutcome { values, summary })
        }
        "reflectors" => {
            let names: Vec<&str> = scene.objects.iter().filter(|o| o.reflector).map(|o| o.name.as_str()).collect();
            let summary = CheckSummary {
                check: check.to_owned(),
                text: if names.is_empty() {
                    "no reflector: the reflection passes do not run".to_owned()
                } else {
                    format!("{} reflectors: {}", names.len(), names.join(", "))
                },
                figures: serde_json::json!({ "reflectors": names }),
                warnings: Vec::new(),
            };
            Ok(CheckOutcome { values: vec![("reflectors", f64::from(u8::from(!names.is_empty())))], summary })
        }
        _ => Ok(CheckOutcome {
            values: Vec::new(),
            summary: CheckSummary {
                check: check.to_owned(),
                text: String::new(),
                figures: serde_json::Value::Null,
                warnings: Vec::new(),
            },
        }),
    }
}
