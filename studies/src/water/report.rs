//! The water sections of `downpour report accuracy` (written by [`crate::report`]):
//!
//! - the ripple integrators across substeps per frame, against the analytic standing wave of
//!   the lattice at a fixed simulated time, with the f64 CPU time and the GPU time (timestamps)
//!   of the same run on the device the report names, and a benchmark of one ripple step at
//!   256² and 1024² on the device against the f64 CPU reference;
//! - the HDR encodings of `includes/hdr.glsl`, relative error over an HDR range against bytes
//!   per texel;
//! - the chapter's linear fog against exponential extinction.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use downpour_dsl::pack::Pack;

use super::encodings::{self, ColourSet, HdrEncoding};
use super::plot::{legend, write_log_log_labelled, PlotLabels, Series};
use super::reference::{ReferenceLattice, StandingWave, StepArgs};
use super::simulation::{RippleDesc, RippleSimulation};
use super::stability::{
    growth_any_lattice, jacobi_residual, Boundary, Integrator, StepConfig, StepRequest, DEFAULT_JACOBI_TOLERANCE,
    GROWTH_TOLERANCE,
};
use crate::report::{io, ReportError};
use downpour_runtime::vulkan::Device;

/// One row of the ripple study.
#[derive(Clone, Debug)]
pub struct RippleRow {
    pub label: String,
    pub integrator: Integrator,
    pub jacobi_iterations: u32,
    pub substeps: u32,
    pub r: f64,
    /// Velocity damping per second.
    pub damping: f64,
    pub growth: f64,
    /// Crank–Nicolson: the solve's residual ([`jacobi_residual`]); `None` for the others.
    pub residual: Option<f64>,
    pub cpu_error: f64,
    pub gpu_error: f64,
    pub cpu_ms: f64,
    pub gpu_ms: f64,
}

/// The lattice, wave and frame of the ripple study.
const STUDY_N: usize = 64;
const STUDY_FRAMES: u32 = 25;
/// `c·dt/dx` of one frame.
const STUDY_FRAME_R: f64 = 2.4;
/// The ToyShop corner's `[water]` (`scenes/toyshop/scene.toml`, checked by a test): wave speed
/// m/s, spacing m, damping per second, frames per second.
pub const TOYSHOP_WATER: [f64; 4] = [0.8, 0.04, 0.8, 24.0];

/// The damped rows' damping per second at `c/dx = 1 s⁻¹`: the ToyShop's damping over its
/// `c/dx` (0.8 s⁻¹ against 0.8 / 0.04 = 20 s⁻¹), the corner's lattice in the study's units.
pub const STUDY_DAMPING: f64 = TOYSHOP_WATER[2] / (TOYSHOP_WATER[0] / TOYSHOP_WATER[1]);

fn study_wave(damping: f64) -> StandingWave {
    StandingWave { damping, ..StandingWave::new(STUDY_N, [3, 2], 1.0, true) }
}

/// The ripple study's runs: (integrator, Jacobi sweeps, substeps per frame, damping).
fn study_cases() -> Vec<(Integrator, u32, &'static [u32], f64)> {
    vec![
        (Integrator::Euler, 0, &[16, 32, 64], 0.0),
        (Integrator::SymplecticEuler, 0, &[4, 8, 16, 32], 0.0),
        (Integrator::Leapfrog, 0, &[4, 8, 16, 32], 0.0),
        (Integrator::CrankNicolson, 8, &[1, 2, 4, 8, 16], 0.0),
        (Integrator::CrankNicolson, 32, &[1, 2, 4, 8, 16], 0.0),
        (Integrator::SymplecticEuler, 0, &[4, 8, 16, 32], STUDY_DAMPING),
        (Integrator::Leapfrog, 0, &[4, 8, 16, 32], STUDY_DAMPING),
        (Integrator::CrankNicolson, 32, &[1, 2, 4, 8, 16], STUDY_DAMPING),
    ]
}

/// Runs the ripple study on `device` (see the module docs).
pub fn ripple_study(device: &Device, pack: &Arc<Pack>) -> Result<Vec<RippleRow>, ReportError> {
    let mut rows = Vec::new();
    for (integrator, iterations, substep_list, damping) in study_cases() {
        let wave = study_wave(damping);
        let desc = RippleDesc {
            width: STUDY_N as u32,
            height: STUDY_N as u32,
            integrator,
            boundary: Boundary::Clamped,
            max_drops: 1,
        };
        let mut sim = RippleSimulation::new(device, Arc::clone(pack), desc)?;
        for &substeps in substep_list {
            let dt = STUDY_FRAME_R / f64::from(substeps) / wave.c_over_dx;
            let args = StepArgs { dt, k: wave.c_over_dx.powi(2), damping, jacobi_iterations: iterations };
            let r = dt * wave.c_over_dx;
            let growth =
                growth_any_lattice(&StepConfig { integrator, r, a: damping * dt, jacobi_iterations: iterations });
            let total = STUDY_FRAMES * substeps;
            let t = f64::from(total) * dt;

            let mut cpu = wave.initial_lattice(integrator, dt);
            let started = Instant::now();
            for _ in 0..total {
                cpu.step(&args);
            }
            let cpu_ms = started.elapsed().as_secs_f64() * 1e3;

            let start = wave.initial_lattice(integrator, dt);
            let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
            sim.upload(device, &f32s(&start.z), &f32s(&start.w))?;
            let gpu_ms = sim.timed_step(device, &args, total)?;
            let (z, _) = sim.read(device)?;
            let z: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
            rows.push(RippleRow {
                label: row_label(integrator, iterations, damping),
                integrator,
                jacobi_iterations: iterations,
                substeps,
                r,
                damping,
                growth,
                residual: (integrator == Integrator::CrankNicolson).then(|| jacobi_residual(r, iterations)),
                cpu_error: finite_or_inf(wave.error(&cpu.z, t)),
                gpu_error: finite_or_inf(wave.error(&z, t)),
                cpu_ms,
                gpu_ms,
            });
        }
    }
    Ok(rows)
}

fn row_label(integrator: Integrator, sweeps: u32, damping: f64) -> String {
    let name = match integrator {
        Integrator::CrankNicolson => format!("crank_nicolson ({sweeps} sweeps)"),
        other => other.axis_value().to_owned(),
    };
    if damping > 0.0 {
        format!("{name}, damped")
    } else {
        name
    }
}

/// The order of convergence of one series of rows (same label, substeps doubling): the
/// least-squares slope of log error against log substeps over the rows whose error is below 0.3
/// and above the floor of 1e-13 and, for Crank–Nicolson, whose solve the planner accepts
/// (an unconverged solve's error is not the scheme's); `None` with fewer than two such rows.
pub fn measured_order(rows: &[&RippleRow], error: fn(&RippleRow) -> f64) -> Option<f64> {
    let points: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| error(r) < 0.3 && error(r) > 1e-13)
        .filter(|r| r.residual.is_none_or(|v| v <= DEFAULT_JACOBI_TOLERANCE))
        .map(|r| (f64::from(r.substeps).ln(), error(r).ln()))
        .collect();
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Some(-sxy / sxx)
}

/// The phase speed of a lattice wave over the continuous one's, `c_num / c`, for a wave of `p`
/// cells per wavelength travelling along an axis (`diagonal` false) or a diagonal, in space
/// alone (`scheme` None) or with a time integrator at `r = c·dt/dx`: leapfrog (and symplectic
/// Euler) has `cos(ω dt) = 1 - r² μ / 2`, converged Crank–Nicolson `tan(ω dt / 2) = r √μ / 2`,
/// where `μ = 4 Σ sin²(k_i / 2)` is the lattice's Laplacian eigenvalue. `None` where leapfrog is
/// unstable for that wave.
pub fn phase_speed_ratio(p: f64, diagonal: bool, scheme: Option<(Integrator, f64)>) -> Option<f64> {
    let k = std::f64::consts::TAU / p;
    let ki = if diagonal { k / std::f64::consts::SQRT_2 } else { k };
    let axes = if diagonal { 2.0 } else { 1.0 };
    let mu = axes * 4.0 * (ki / 2.0).sin().powi(2);
    match scheme {
        None => Some(mu.sqrt() / k),
        Some((Integrator::CrankNicolson, r)) => Some(2.0 * (0.5 * r * mu.sqrt()).atan() / (r * k)),
        Some((_, r)) => {
            let c = 1.0 - 0.5 * r * r * mu;
            (c >= -1.0).then(|| c.acos() / (r * k))
        }
    }
}

/// The dispersion section: the lattice (and each integrator) against the continuous wave
/// equation, error against cells per wavelength and the cost that buys it.
fn write_dispersion_section(md: &mut String, out: &Path, command: &str) -> Result<(), ReportError> {
    let [speed, spacing, damping, rate] = TOYSHOP_WATER;
    let toyshop = downpour_dsl::stability::plan_substeps(&StepRequest::new(
        Integrator::Leapfrog,
        speed,
        spacing,
        1.0 / rate,
        damping,
    ))
    .map_err(|e| ReportError::Io { path: "the ToyShop's [water] plan".into(), source: std::io::Error::other(e) })?;
    let margin_r = 0.9 * std::f64::consts::FRAC_1_SQRT_2;
    let _ = writeln!(md, "## Water ripples: the lattice against the continuous wave equation\n");
    let _ = writeln!(
        md,
        "The section before measures the integrators against the lattice's own solution; this one measures the \
         lattice against the wave equation it discretises. A wave of P cells per wavelength runs at the phase \
         speed c·(c_num/c); the table gives c_num/c − 1 (the phase-speed error, from the dispersion relations: \
         space alone `μ = 4 Σ sin²(kᵢ/2)` against `|k|²`; leapfrog `cos ωdt = 1 − r²μ/2`; converged Crank–Nicolson \
         `tan(ωdt/2) = r√μ/2`). *cost* is the work per simulated second relative to P = 4 at a fixed stable r: \
         P times the cells per side is P² the cells and P the substeps, so P³. The ToyShop's lattice runs leapfrog \
         at r = {tr:.4} ({ts} substeps a frame at 24 fps, 4 cm cells, c = 0.8 m/s): a 16 cm ripple is 4 cells a \
         wavelength there.\n",
        tr = toyshop.r,
        ts = toyshop.substeps,
    );
    let _ = writeln!(
        md,
        "| cells per wavelength | space only, axis | space only, diagonal | leapfrog r = {tr:.3}, axis | leapfrog r = {mr:.3}, axis | crank_nicolson r = 2, axis | cost |",
        tr = toyshop.r,
        mr = margin_r
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|");
    let cells = [4.0, 6.0, 8.0, 12.0, 16.0, 32.0, 64.0];
    let mut series: Vec<Series> =
        ["space only, axis", "space only, diagonal", "leapfrog (ToyShop r), axis", "crank_nicolson r = 2, axis"]
            .iter()
            .map(|n| Series { name: (*n).to_owned(), points: Vec::new() })
            .collect();
    let fmt = |v: Option<f64>| v.map_or("unstable".to_owned(), |v| format!("{:+.2e}", v - 1.0));
    for &p in &cells {
        let axis = phase_speed_ratio(p, false, None);
        let diagonal = phase_speed_ratio(p, true, None);
        let lf = phase_speed_ratio(p, false, Some((Integrator::Leapfrog, toyshop.r)));
        let lf_margin = phase_speed_ratio(p, false, Some((Integrator::Leapfrog, margin_r)));
        let cn = phase_speed_ratio(p, false, Some((Integrator::CrankNicolson, 2.0)));
        let cost = (p / 4.0).powi(3);
        let _ = writeln!(
            md,
            "| {p} | {} | {} | {} | {} | {} | {cost:.0}× |",
            fmt(axis),
            fmt(diagonal),
            fmt(lf),
            fmt(lf_margin),
            fmt(cn)
        );
        for (s, v) in series.iter_mut().zip([axis, diagonal, lf, cn]) {
            if let Some(v) = v {
                s.points.push((cost, (v - 1.0).abs().max(1e-9)));
            }
        }
    }
    let path = out.join("accuracy-ripples-dispersion.png");
    let labels = PlotLabels {
        title: "Phase-speed error against cost",
        x: "cost (relative work per simulated second, 1 at P = 4)",
        y: "|c_num/c − 1|",
    };
    let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
    let _ = writeln!(
        md,
        "\n![phase-speed error against cost](accuracy-ripples-dispersion.png)\n\n*|c_num/c − 1| against the cost \
         (relative work per simulated second, 1 at P = 4), log-log: x from 1e{} to 1e{}, y from 1e{} to 1e{}. \
         Series: {}. Reproduce: `{command}`.*\n\nReading it: the lattice alone is slow for short waves (−10% at 4 \
         cells, −2.5% at 8, second order in 1/P), half as much along the diagonal. Leapfrog's time error has \
         the opposite sign and cancels part of it (exactly at r = 1 in one dimension, which the 2-D limit 1/√2 does \
         not reach); Crank–Nicolson at a large r adds its own lag to the lattice's. A wave four cells long is the \
         shortest the lattice holds: at the Nyquist limit of 2 cells it stands still. What it does not show: the \
         amplitude (none of these schemes damps a wave numerically, the damping is the physical term), nor the \
         raindrop splats, whose spectrum decides how much energy sits at 4 to 8 cells; \
         `studies/src/water/reference.rs` checks the lattice's dispersion by running it.\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );
    Ok(())
}

fn finite_or_inf(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        f64::INFINITY
    }
}

/// One ripple step at `n`²: (GPU ms per step, f64 CPU ms per step).
pub fn step_benchmark(device: &Device, pack: &Arc<Pack>, n: u32) -> Result<(f64, f64), ReportError> {
    let desc = RippleDesc {
        width: n,
        height: n,
        integrator: Integrator::Leapfrog,
        boundary: Boundary::Reflective,
        max_drops: 1,
    };
    let mut sim = RippleSimulation::new(device, Arc::clone(pack), desc)?;
    let args = StepArgs { dt: 0.5, k: 1.0, damping: 0.1, jacobi_iterations: 0 };
    sim.timed_step(device, &args, 2)?; // warm-up
    const STEPS: u32 = 20;
    let gpu = sim.timed_step(device, &args, STEPS)? / f64::from(STEPS);
    let mut cpu = ReferenceLattice::new(n as usize, n as usize, Boundary::Reflective, Integrator::Leapfrog);
    cpu.z[0] = 1.0;
    let started = Instant::now();
    const CPU_STEPS: u32 = 3;
    for _ in 0..CPU_STEPS {
        cpu.step(&args);
    }
    Ok((gpu, started.elapsed().as_secs_f64() * 1e3 / f64::from(CPU_STEPS)))
}

fn sci(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2e}")
    } else {
        "diverged".to_owned()
    }
}

/// Runs the ripple study and the step benchmark on `device` and appends their sections to
/// `md`, plots into `out`; `command` regenerates them.
pub fn write_ripple_sections(
    md: &mut String,
    out: &Path,
    device: &Device,
    pack: &Arc<Pack>,
    command: &str,
) -> Result<(), ReportError> {
    let rows = ripple_study(device, pack)?;
    let bench: Vec<(u32, (f64, f64))> =
        [256u32, 1024].iter().map(|&n| step_benchmark(device, pack, n).map(|b| (n, b))).collect::<Result<_, _>>()?;

    // Ripples.
    let wave = study_wave(0.0);
    let t_end = f64::from(STUDY_FRAMES) * STUDY_FRAME_R / wave.c_over_dx;
    let _ = writeln!(md, "## Water ripples: integrators across substeps\n");
    let _ = writeln!(
        md,
        "A {n}² clamped lattice holding the standing wave of modes (3, 2), c/dx = 1 s⁻¹, run for {frames} frames of \
         r = c·dt/dx = {fr} each (t = {t_end} s, {periods:.1} periods), split into the substeps shown; undamped, and \
         *damped* at {damping:.4} s⁻¹, the ToyShop's 0.8 s⁻¹ in these units (its c/dx is 20 s⁻¹), whose amplitude \
         falls to {left:.2} of the start over the run. The error is the largest difference of the heights from the \
         exact solution of the lattice equations (the lattice's dispersion relation, damped), over the wave's \
         amplitude at that time (its envelope, which does not pass 0 at a node of cos ωt as the heights do), so it \
         is the time integrator's error alone. *order* is log₂ of the error's fall from the row before, per doubling \
         of the substeps, in f64. CPU: the f64 reference (`studies/src/water/reference.rs`), one thread; GPU: \
         timestamps around all substeps of the run, one submission. *growth* is the largest amplification per \
         substep over all wavenumbers (`dsl/src/stability.rs`); above 1 the run is unstable and the runtime refuses \
         it (Euler is run here only to show why). *residual* is what a Crank–Nicolson substep's Jacobi solve leaves \
         of its first iterate's error in the slowest mode, `(r²/(1+r²))^sweeps`; the planner refuses a substep above \
         {tol} (\"refused\").\n",
        n = STUDY_N,
        frames = STUDY_FRAMES,
        fr = STUDY_FRAME_R,
        periods = wave.omega() * t_end / std::f64::consts::TAU,
        damping = STUDY_DAMPING,
        left = (-0.5 * STUDY_DAMPING * t_end).exp(),
        tol = DEFAULT_JACOBI_TOLERANCE,
    );
    let _ = writeln!(
        md,
        "| integrator | substeps | r | growth/step | residual | error f64 CPU | order | error GPU (f32) | CPU ms | GPU ms |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (i, r) in rows.iter().enumerate() {
        let order = match i.checked_sub(1).map(|j| &rows[j]) {
            Some(p) if p.label == r.label && r.cpu_error.is_finite() && p.cpu_error.is_finite() => format!(
                "{:.2}",
                (p.cpu_error / r.cpu_error).log2() / (f64::from(r.substeps) / f64::from(p.substeps)).log2()
            ),
            _ => "—".to_owned(),
        };
        let residual = match r.residual {
            Some(v) if v > DEFAULT_JACOBI_TOLERANCE => format!("{v:.1e} (refused)"),
            Some(v) => format!("{v:.1e}"),
            None => "—".to_owned(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {:.6}{} | {} | {} | {} | {} | {:.2} | {:.2} |",
            r.label,
            r.substeps,
            r.r,
            r.growth,
            if r.growth > 1.0 + GROWTH_TOLERANCE { " (unstable)" } else { "" },
            residual,
            sci(r.cpu_error),
            order,
            sci(r.gpu_error),
            r.cpu_ms,
            r.gpu_ms
        );
    }
    let mut labels: Vec<String> = Vec::new();
    for r in &rows {
        if !labels.contains(&r.label) {
            labels.push(r.label.clone());
        }
    }
    let orders: Vec<String> = labels
        .iter()
        .map(|l| {
            let series: Vec<&RippleRow> = rows.iter().filter(|r| &r.label == l).collect();
            match measured_order(&series, |r| r.cpu_error) {
                Some(order) => format!("{l} {order:.2}"),
                None => format!("{l} none (fewer than two rows to fit)"),
            }
        })
        .collect();
    let _ = writeln!(
        md,
        "\nMeasured order, the least-squares slope of log error against log substeps over each series' rows with an \
         error below 0.3 and, for Crank–Nicolson, a residual the planner accepts (f64; Euler's f64 run starts from \
         one pure mode, which is why it does not diverge there): {}.",
        orders.join("; ")
    );
    let series_of = |time: fn(&RippleRow) -> f64, error: fn(&RippleRow) -> f64| -> Vec<Series> {
        labels
            .iter()
            .map(|l| Series {
                name: l.clone(),
                points: rows.iter().filter(|r| &r.label == l).map(|r| (time(r), error(r).min(1e3))).collect(),
            })
            .collect()
    };
    for (file, what, title, series) in [
        (
            "accuracy-ripples-gpu.png",
            "GPU ms (timestamps)",
            "Ripple error against GPU time (f32, on the device)",
            series_of(|r| r.gpu_ms, |r| r.gpu_error),
        ),
        (
            "accuracy-ripples-cpu.png",
            "f64 CPU ms",
            "Ripple error against CPU time (the f64 reference)",
            series_of(|r| r.cpu_ms, |r| r.cpu_error),
        ),
    ] {
        let path = out.join(file);
        let labels = PlotLabels { title, x: what, y: "height error / amplitude (diverged: 10³)" };
        let (xd, yd) = write_log_log_labelled(&path, &series, &labels).map_err(io(&path))?;
        let _ = writeln!(
            md,
            "\n![error against {what}]({file})\n\n*Error against {what}, log-log: x from 1e{} to 1e{} ms, y from 1e{} to \
             1e{}, a grey line per decade; diverged runs are drawn at 1e3. Series: {}. Reproduce: `{command}`.*",
            xd.0,
            xd.1,
            yd.0,
            yd.1,
            legend(&series)
        );
    }
    let gpu_over_cpu = {
        let mut ratios: Vec<f64> = rows.iter().map(|r| r.gpu_ms / r.cpu_ms.max(1e-9)).collect();
        ratios.sort_by(f64::total_cmp);
        ratios.get(ratios.len() / 2).copied().unwrap_or(0.0)
    };
    let _ = writeln!(
        md,
        "\nReading it: symplectic Euler and leapfrog are one scheme on two states (the same errors up to rounding) \
         and second order, damped or not: the damping is exact over each substep and split symmetrically around \
         the wave kick, so the scheme stays time-symmetric (a one-sided damping term, the form before, made damped \
         runs first order). Explicit Euler grows at every step size without damping; on the GPU it diverges sooner \
         than in f64 because f32 rounding seeds the fastest lattice modes, which grow most, while the f64 run \
         starts from one pure mode. Crank–Nicolson is second order once its Jacobi solve has converged (the 8- and \
         32-sweep rows meet at small r); at large r the unconverged solve dominates the error, which is why the \
         planner now refuses a residual above {tol} and substeps until it holds, and each sweep costs one more \
         dispatch. The GPU column takes {gpu_over_cpu:.1}× the f64 reference's time (the median over the rows); on a \
         CPU device (lavapipe) both run on the same cores, and dispatch and barrier overheads weigh heavily on a \
         64² lattice.\n\nWhat it does not show: one smooth mode on a small clamped lattice, not the reflective \
         256² lattice with raindrop splats the scenes run (whose energy sits in short waves, where the lattice's \
         own dispersion, the next section, matters more than the integrator's); and the time error alone, against \
         the lattice's solution, not against the continuous wave equation.\n",
        tol = DEFAULT_JACOBI_TOLERANCE,
    );

    write_dispersion_section(md, out, command)?;

    // Benchmark.
    let _ = writeln!(md, "## Benchmark: one ripple step\n");
    let _ = writeln!(md, "Leapfrog, reflective, one substep; GPU time from timestamps averaged over 20 substeps; CPU time of the f64 reference (one thread). Not a test: a number about speed lives here. What it does not show: Crank–Nicolson (sweeps + 2 \
         dispatches a substep), the seeding and normal passes, and any device but the one named above.\n");
    let _ = writeln!(md, "| lattice | GPU ms/step | f64 CPU ms/step | CPU / GPU |");
    let _ = writeln!(md, "|---|---:|---:|---:|");
    for (n, (gpu, cpu)) in &bench {
        let _ = writeln!(md, "| {n}² | {gpu:.3} | {cpu:.3} | {:.1}× |", cpu / gpu.max(1e-9));
    }

    Ok(())
}

/// Appends the HDR-encoding and fog sections to `md`, plots into `out` (CPU only); `command`
/// regenerates them.
pub fn write_encoding_sections(md: &mut String, out: &Path, command: &str) -> Result<(), ReportError> {
    let _ = writeln!(md, "\n## HDR encodings: quantisation error against memory\n");
    const SAMPLES: usize = 20_000;
    let sets = [
        (ColourSet::Independent, 1e-3f32),
        (ColourSet::Greys, 1e-3),
        (ColourSet::BoundedRatio(4.0), 1e-3),
        (ColourSet::BoundedRatio(4.0), 0.05),
    ];
    let _ = writeln!(
        md,
        "{SAMPLES} colours of each set, encoded, quantised to the texel format and decoded with the Rust mirrors of \
         `includes/hdr.glsl` (`studies/src/water/encodings.rs`); RGBS and RGBM with range 16, the lightmaps' range. \
         The sets: *independent channels*, each log-uniform in [1e-3, 16] (most colours then have channel ratios \
         above 10, which no shared-scale encoding holds: it is the hardest set, not a typical one); *greys*, r = g = b \
         log-uniform; *channel ratio <= 4*, the brightest channel log-uniform and the others below it by a factor \
         log-uniform in [1, 4], as lit surfaces and lamps are, from 1e-3 and from 0.05 (the floor below which the \
         tone map shows nothing distinct at the corner's exposure). Per channel: `max |Δc|/c` and its mean; \
         luminance-weighted: `Σ wᵢ|Δcᵢ| / Y` (Rec. 709 weights), where a dim channel beside a bright one counts by \
         its share of the light.\n"
    );
    let _ = writeln!(md, "| encoding | bytes/texel | colours | from | max per channel | mean per channel | max luminance-weighted | mean luminance-weighted |");
    let _ = writeln!(md, "|---|---:|---|---:|---:|---:|---:|---:|");
    let mut hdr_series = Vec::new();
    for enc in HdrEncoding::ALL {
        let bytes = f64::from(enc.bytes_per_texel());
        let mut points = Vec::new();
        for (set, lo) in sets {
            let e = encodings::hdr_errors(enc, set, lo, 16.0, 16.0, SAMPLES);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {lo} | {} | {} | {} | {} |",
                enc.name(),
                enc.bytes_per_texel(),
                set.name(),
                sci(e.channel_max),
                sci(e.channel_mean),
                sci(e.luminance_max),
                sci(e.luminance_mean)
            );
            if set == ColourSet::BoundedRatio(4.0) && lo > 1e-2 {
                points = vec![(bytes, e.luminance_mean), (bytes * 1.02, e.luminance_max)];
            }
        }
        hdr_series.push(Series { name: enc.name().to_owned(), points });
    }
    let grey = |enc| encodings::hdr_errors(enc, ColourSet::Greys, 1e-3, 16.0, 16.0, SAMPLES);
    let dim_grey = encodings::hdr_errors(HdrEncoding::Rgbs, ColourSet::Greys, 1e-3, 0.01, 16.0, 2_000);
    let path = out.join("accuracy-hdr.png");
    let labels = PlotLabels {
        title: "HDR error against bytes per texel (channel ratio ≤ 4, from 0.05)",
        x: "bytes per texel",
        y: "luminance-weighted error (mean, then max)",
    };
    let (_, yd) = write_log_log_labelled(&path, &hdr_series, &labels).map_err(io(&path))?;
    let _ = writeln!(
        md,
        "\n![HDR error against bytes per texel](accuracy-hdr.png)\n\n*Luminance-weighted error on colours of channel \
         ratio <= 4 from 0.05 (mean, then max, a short segment per encoding) against bytes per texel (4 and 8), \
         log-log, y from 1e{} to 1e{}. Series: {}. Reproduce: `{command}`.*\n\nReading it: RGBS and RGBM share one \
         scale per texel, so a dim channel beside a bright one keeps few bits: on independent channels every \
         shared-scale encoding loses some channel entirely (maximum 1.0), which says nothing about the colours a \
         scene holds. On bounded ratios they separate: RGB9E5's shared exponent keeps 9 bits for the brightest \
         channel; RGBM's multiplier is finer than RGBS's four scales. Dim greys are RGBS's weak point: its smallest \
         scale is 1, so a grey at 1e-3 is 1 code of 1023 and greys in [1e-3, 1e-2] are off by up to {dim:.0}% \
         (mean {dim_mean:.0}%), against {e9:.1}% for RGB9E5 and {half:.2}% for half floats over all greys. What it does \
         not show: the banding those codes make after the tone map, nor the bilinear filtering of encoded texels \
         (RGBS and RGBM filter the scale with the colour, which is not linear).\n",
        yd.0,
        yd.1,
        legend(&hdr_series),
        dim = 100.0 * dim_grey.channel_max,
        dim_mean = 100.0 * dim_grey.channel_mean,
        e9 = 100.0 * grey(HdrEncoding::Rgb9e5).channel_max,
        half = 100.0 * grey(HdrEncoding::Half).channel_max,
    );

    // Fog.
    let _ = writeln!(md, "## Fog: linear ramp against exponential extinction\n");
    let _ = writeln!(
        md,
        "The chapter's linear fog `saturate((d - start) / (end - start))` against `1 - exp(-σ d)`, eye distances \
         in [0, 3·end]. σ = 3/end makes the exponential reach 95% at `end`; the best σ minimises the largest \
         difference (golden-section search).\n"
    );
    let _ = writeln!(md, "| start | end | σ | max difference | at distance |");
    let _ = writeln!(md, "|---:|---:|---|---:|---:|");
    for (start, end) in [(0.0, 100.0), (10.0, 50.0), (20.0, 200.0), (50.0, 60.0)] {
        for (label, sigma) in [("3/end", 3.0 / end), ("best", encodings::fog_best_density(start, end))] {
            let (diff, at) = encodings::fog_max_difference(start, end, sigma);
            let _ = writeln!(md, "| {start} | {end} | {label} = {sigma:.4} | {diff:.3} | {at:.1} |");
        }
    }
    let _ = writeln!(
        md,
        "\nThe linear ramp is clear before `start` and opaque after `end`; exponential extinction is neither, so \
         no density makes them agree to better than the differences above: a match at both ends is impossible, \
         and the ramp is a stylised, cheaper stand-in, not an approximation that converges. What it does not \
         show: height fog, in-scattering of the lamps, or the cost (both are a few ALU operations a pixel).\n"
    );

    Ok(())
}
