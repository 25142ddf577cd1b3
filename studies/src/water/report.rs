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

use super::encodings::{self, HdrEncoding};
use super::plot::{legend, write_log_log, Series};
use super::reference::{relative_max_error, ReferenceLattice, StandingWave, StepArgs};
use super::simulation::{RippleDesc, RippleSimulation};
use super::stability::{growth_any_lattice, Boundary, Integrator, StepConfig, GROWTH_TOLERANCE};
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
    pub growth: f64,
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

fn study_wave() -> StandingWave {
    StandingWave { n: STUDY_N, modes: [3, 2], c_over_dx: 1.0, discrete: true }
}

/// Runs the ripple study on `device` (see the module docs).
pub fn ripple_study(device: &Device, pack: &Arc<Pack>) -> Result<Vec<RippleRow>, ReportError> {
    let cases: Vec<(Integrator, u32, &[u32])> = vec![
        (Integrator::Euler, 0, &[16, 32, 64]),
        (Integrator::SymplecticEuler, 0, &[4, 8, 16, 32]),
        (Integrator::Leapfrog, 0, &[4, 8, 16, 32]),
        (Integrator::CrankNicolson, 8, &[1, 2, 4, 8, 16]),
        (Integrator::CrankNicolson, 32, &[1, 2, 4, 8, 16]),
    ];
    let wave = study_wave();
    let mut rows = Vec::new();
    for (integrator, iterations, substep_list) in cases {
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
            let args = StepArgs { dt, k: wave.c_over_dx.powi(2), damping: 0.0, jacobi_iterations: iterations };
            let growth = growth_any_lattice(&StepConfig {
                integrator,
                r: dt * wave.c_over_dx,
                a: 0.0,
                jacobi_iterations: iterations,
            });
            let total = STUDY_FRAMES * substeps;
            let exact = wave.heights(f64::from(total) * dt);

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
            let label = match integrator {
                Integrator::CrankNicolson => format!("crank_nicolson ({iterations} sweeps)"),
                other => other.axis_value().to_owned(),
            };
            rows.push(RippleRow {
                label,
                integrator,
                jacobi_iterations: iterations,
                substeps,
                r: dt * wave.c_over_dx,
                growth,
                cpu_error: finite_or_inf(relative_max_error(&cpu.z, &exact)),
                gpu_error: finite_or_inf(relative_max_error(&z, &exact)),
                cpu_ms,
                gpu_ms,
            });
        }
    }
    Ok(rows)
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
    let wave = study_wave();
    let t_end = f64::from(STUDY_FRAMES) * STUDY_FRAME_R / wave.c_over_dx;
    let _ = writeln!(md, "## Water ripples: integrators across substeps\n");
    let _ = writeln!(
        md,
        "A {n}² clamped lattice holding the standing wave of modes (3, 2), c/dx = 1 s⁻¹, run for {frames} frames of \
         r = c·dt/dx = {fr} each (t = {t_end} s, {periods:.1} periods), split into the substeps shown. The error is the \
         relative L∞ difference of the heights from the exact solution of the lattice equations (the lattice's \
         dispersion relation), so it is the time integrator's error alone. CPU: the f64 reference \
         (`studies/src/water/reference.rs`), one thread; GPU: timestamps around all substeps of the run, one \
         submission. *growth* is the largest amplification per substep over all wavenumbers \
         (`dsl/src/stability.rs`); above 1 the run is unstable and the runtime refuses it (Euler is run \
         here only to show why).\n",
        n = STUDY_N,
        frames = STUDY_FRAMES,
        fr = STUDY_FRAME_R,
        periods = wave.omega() * t_end / std::f64::consts::TAU
    );
    let _ =
        writeln!(md, "| integrator | substeps | r | growth/step | error f64 CPU | error GPU (f32) | CPU ms | GPU ms |");
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {:.6}{} | {} | {} | {:.2} | {:.2} |",
            r.label,
            r.substeps,
            r.r,
            r.growth,
            if r.growth > 1.0 + GROWTH_TOLERANCE { " (unstable)" } else { "" },
            sci(r.cpu_error),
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
    let series_of = |time: fn(&RippleRow) -> f64, error: fn(&RippleRow) -> f64| -> Vec<Series> {
        labels
            .iter()
            .map(|l| Series {
                name: l.clone(),
                points: rows.iter().filter(|r| &r.label == l).map(|r| (time(r), error(r).min(1e3))).collect(),
            })
            .collect()
    };
    for (file, what, series) in [
        ("accuracy-ripples-gpu.png", "GPU ms (timestamps)", series_of(|r| r.gpu_ms, |r| r.gpu_error)),
        ("accuracy-ripples-cpu.png", "f64 CPU ms", series_of(|r| r.cpu_ms, |r| r.cpu_error)),
    ] {
        let path = out.join(file);
        let (xd, yd) = write_log_log(&path, &series).map_err(io(&path))?;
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
         and second order: error ∝ r², a quarter per doubling of the substeps. Explicit Euler grows at every step \
         size; on the GPU it diverges sooner than in f64 because f32 rounding seeds the fastest lattice modes, \
         which grow most, while the f64 run starts from one pure mode. Crank–Nicolson is second order once its \
         Jacobi solve has converged (the 8- and 32-sweep rows meet at small r); at large r the unconverged solve \
         dominates the error, and each sweep costs one more dispatch. The GPU column takes {gpu_over_cpu:.1}× the \
         f64 reference's time (the median over the rows); on a CPU device (lavapipe) both run on the same cores, \
         and dispatch and barrier overheads weigh heavily on a 64² lattice.\n"
    );

    // Benchmark.
    let _ = writeln!(md, "## Benchmark: one ripple step\n");
    let _ = writeln!(md, "Leapfrog, reflective, one substep; GPU time from timestamps averaged over 20 substeps; CPU time of the f64 reference (one thread). Not a test: a number about speed lives here.\n");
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
    let _ = writeln!(
        md,
        "{SAMPLES} colours with channels log-uniform in [1e-3, 16] (a low-discrepancy sequence), each encoded, \
         quantised to its texel format and decoded with the Rust mirrors of `includes/hdr.glsl` \
         (`studies/src/water/encodings.rs`); RGBS and RGBM with range 16. Relative error per channel.\n"
    );
    let _ = writeln!(md, "| encoding | bytes/texel | max relative error | mean relative error |");
    let _ = writeln!(md, "|---|---:|---:|---:|");
    let mut hdr_series = Vec::new();
    for enc in HdrEncoding::ALL {
        let (max, mean) = encodings::hdr_error(enc, 1e-3, 16.0, 16.0, SAMPLES);
        let _ = writeln!(md, "| {} | {} | {} | {} |", enc.name(), enc.bytes_per_texel(), sci(max), sci(mean));
        let bytes = f64::from(enc.bytes_per_texel());
        hdr_series.push(Series { name: enc.name().to_owned(), points: vec![(bytes, mean), (bytes * 1.02, max)] });
    }
    let path = out.join("accuracy-hdr.png");
    let (_, yd) = write_log_log(&path, &hdr_series).map_err(io(&path))?;
    let _ = writeln!(
        md,
        "\n![HDR error against bytes per texel](accuracy-hdr.png)\n\n*Relative error (mean, then max, a short segment \
         per encoding) against bytes per texel (4 and 8), log-log, y from 1e{} to 1e{}. Series: {}. Reproduce: \
         `{command}`.* RGBS and RGBM \
         share one scale per texel, so a dim channel beside a bright one keeps few bits: their maximum error is large \
         where the colour is saturated. RGB9E5 shares an exponent; half float has one per channel.\n",
        yd.0,
        yd.1,
        legend(&hdr_series)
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
         and the ramp is a stylised, cheaper stand-in, not an approximation that converges.\n"
    );

    Ok(())
}
