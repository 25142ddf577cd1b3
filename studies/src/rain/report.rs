//! The raindrop sections of `downpour report accuracy`: the fall integrators' error against
//! the time step (stiff drag included), the linear model against quadratic drag, the cost of
//! one drop-update on the CPU and the GPU, and collision tunnelling. Each study is a function
//! returning its rows (the tests call them too); [`write_sections`] runs them and appends
//! their tables and plots to the report.

use std::fmt::Write as _;
use std::path::Path;

use downpour_dsl::includes::IncludeLibrary;
use downpour_runtime::vulkan::Device;

use super::collision::{tunnelling, CollisionTest, TestOutcome, TunnellingRow, TunnellingSetup, OCCLUSION_BIAS};
use super::fall::{cpu_ns_per_update, FallCase, FallError, FallMethod, QuadraticDrag};
use super::kernel::{FallKernel, KernelError};
use crate::report::{io, ReportError};
use crate::water::plot::{legend, write_log_log, Series};

/// Simulated time of every fall, seconds, from rest.
pub const FALL_TIME: f64 = 2.0;
/// The rain effect's default wind, m/s.
pub const WIND: [f64; 3] = [1.5, 0.0, 0.3];
/// The rain effect's default drag rate, 1/s (terminal speed 8.2 m/s).
pub const DEFAULT_K: f64 = 1.2;
/// `k·dt` of the stiff sweep, at one 60 fps frame a step.
pub const STIFF_KDT: [f64; 9] = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0];
/// Steps over [`FALL_TIME`] of the time-step sweep at the default drag.
pub const STEP_COUNTS: [u32; 6] = [240, 80, 24, 8, 2, 1];
/// Steps over [`FALL_TIME`] of the quadratic-drag sweep.
pub const QUADRATIC_STEPS: [u32; 8] = [480, 240, 120, 60, 30, 8, 2, 1];
/// Frame rates of the tunnelling study.
pub const TUNNELLING_FPS: [f64; 3] = [15.0, 30.0, 60.0];

/// The stiff sweep: one 60 fps frame a step for [`FALL_TIME`], `k` from `k·dt` =
/// [`STIFF_KDT`], the default wind.
pub fn stiff_cases() -> Vec<FallCase> {
    let dt = 1.0 / 60.0;
    let steps = (FALL_TIME / dt).round() as u32;
    STIFF_KDT.iter().map(|&kdt| FallCase::linear(kdt / dt, WIND, dt, steps)).collect()
}

/// The time-step sweep: the default drag and wind, [`FALL_TIME`] in [`STEP_COUNTS`] steps.
pub fn step_cases() -> Vec<FallCase> {
    STEP_COUNTS.iter().map(|&n| FallCase::linear(DEFAULT_K, WIND, FALL_TIME / f64::from(n), n)).collect()
}

/// One case of a fall sweep: the errors of every method.
#[derive(Clone, Debug)]
pub struct FallRow {
    pub case: FallCase,
    /// The library's update in f32 on the GPU.
    pub gpu: FallError,
    /// The library's update in f32 on the CPU (the mirror).
    pub cpu_f32: FallError,
    /// Every [`FallMethod`] in f64, in [`FallMethod::ALL`]'s order.
    pub f64_errors: [FallError; 4],
}

impl FallRow {
    pub fn kdt(&self) -> f64 {
        self.case.k * self.case.dt
    }

    pub fn f64_error(&self, method: FallMethod) -> FallError {
        self.f64_errors[FallMethod::ALL.iter().position(|m| *m == method).unwrap_or(0)]
    }
}

/// Runs `cases` with every method: the library's update on the GPU through `kernel`.
pub fn fall_rows(device: &Device, kernel: &mut FallKernel, cases: &[FallCase]) -> Result<Vec<FallRow>, KernelError> {
    let gpu = kernel.trajectories(device, cases)?;
    Ok(cases
        .iter()
        .zip(gpu)
        .map(|(case, gpu)| FallRow {
            case: *case,
            gpu: case.error(&gpu),
            cpu_f32: case.error(&case.run::<f32>(FallMethod::Exact)),
            f64_errors: FallMethod::ALL.map(|m| case.error(&case.run::<f64>(m))),
        })
        .collect())
}

/// One step size of the quadratic-drag study.
#[derive(Clone, Debug)]
pub struct QuadraticRow {
    pub dt: f64,
    pub steps: u32,
    /// The library's linear update (matched k) in f32 on the GPU, against quadratic drag.
    pub linear_gpu: FallError,
    /// The same in f64 on the CPU.
    pub linear_f64: FallError,
    /// Explicit Euler on the quadratic law, f64.
    pub euler: FallError,
    /// Euler's factor per step near terminal velocity, `1 - 2 k dt` (the law's slope there is
    /// `-2 c v_t = -2 k`).
    pub euler_factor: f64,
}

/// The quadratic law of the study: a drop with the default drag's terminal speed, 9.81 / 1.2.
pub fn study_drop() -> QuadraticDrag {
    QuadraticDrag { terminal_speed: super::fall::GRAVITY / DEFAULT_K }
}

/// The library's linear update with the matched `k`, and Euler on the quadratic law, against
/// the closed form of quadratic drag, over [`FALL_TIME`] in [`QUADRATIC_STEPS`] steps.
pub fn quadratic_rows(device: &Device, kernel: &mut FallKernel) -> Result<Vec<QuadraticRow>, KernelError> {
    let drop = study_drop();
    let cases: Vec<FallCase> =
        QUADRATIC_STEPS.iter().map(|&n| drop.matched_linear(FALL_TIME / f64::from(n), n)).collect();
    let gpu = kernel.trajectories(device, &cases)?;
    Ok(cases
        .iter()
        .zip(gpu)
        .map(|(case, gpu)| QuadraticRow {
            dt: case.dt,
            steps: case.steps,
            linear_gpu: drop.error(&gpu, case.dt),
            linear_f64: drop.error(&case.run::<f64>(FallMethod::Exact), case.dt),
            euler: drop.error(&drop.euler(case.dt, case.steps), case.dt),
            euler_factor: 1.0 - 2.0 * drop.matched_k() * case.dt,
        })
        .collect())
}

/// The cost of one drop-update of a method, nanoseconds (medians).
#[derive(Clone, Debug)]
pub struct CostRow {
    pub method: FallMethod,
    pub cpu_f64: f64,
    pub cpu_f32: f64,
    /// `None` where the GPU kernel does not take the method or the device has no timestamps.
    pub gpu: Option<f64>,
}

const CPU_DROPS: usize = 4096;
const CPU_STEPS: u32 = 64;
const CPU_REPEATS: u32 = 31;
const GPU_DROPS: u32 = 65_536;
const GPU_STEPS: u32 = 64;
const GPU_REPEATS: u32 = 7;

/// Measures every method's cost side by side.
pub fn cost_rows(device: &Device, kernel: &mut FallKernel) -> Result<Vec<CostRow>, KernelError> {
    let mut rows = Vec::new();
    for method in FallMethod::ALL {
        let gpu = match method {
            FallMethod::Exact | FallMethod::Euler => {
                kernel.ns_per_update(device, method, GPU_DROPS, GPU_STEPS, GPU_REPEATS)?
            }
            _ => None,
        };
        rows.push(CostRow {
            method,
            cpu_f64: cpu_ns_per_update::<f64>(method, CPU_DROPS, CPU_STEPS, CPU_REPEATS),
            cpu_f32: cpu_ns_per_update::<f32>(method, CPU_DROPS, CPU_STEPS, CPU_REPEATS),
            gpu,
        });
    }
    Ok(rows)
}

/// Drops of the tunnelling study.
pub const TUNNELLING_DROPS: u32 = 100_000;

/// The tunnelling study at each of [`TUNNELLING_FPS`].
pub fn tunnelling_rows(setup: &TunnellingSetup) -> Vec<TunnellingRow> {
    TUNNELLING_FPS.iter().map(|&fps| tunnelling(setup, fps)).collect()
}

fn sci(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1e}")
    } else {
        "diverged".to_owned()
    }
}

/// A linear-drag error of `method` at `kdt`, as the tables print it: never a number for a
/// run that grows without bound.
fn linear_cell(method: FallMethod, kdt: f64, e: &FallError) -> String {
    let factor = method.velocity_factor(kdt);
    if factor.abs() > 1.0 + 1e-12 || !e.worst().is_finite() {
        return format!("diverged (×{:.3}/step)", factor.abs());
    }
    let cell = format!("{} / {}", sci(e.position), sci(e.velocity));
    if factor < 0.0 {
        format!("{cell} (oscillates)")
    } else {
        cell
    }
}

/// Where a plotted error goes: diverged at 1e3, as the ripple plots draw them; 0 at `floor`.
fn plotted(error: f64, diverged: bool, floor: f64) -> f64 {
    if diverged || !error.is_finite() {
        1e3
    } else {
        error.clamp(floor, 1e3)
    }
}

fn percent(row: &TunnellingRow, count: u32) -> String {
    format!("{:.2}%", 100.0 * row.fraction(count))
}

/// Runs the raindrop studies on `device` and appends their sections to `md`, plots into `out`.
pub fn write_sections(
    md: &mut String,
    out: &Path,
    device: &Device,
    includes: &IncludeLibrary,
    command: &str,
) -> Result<(), ReportError> {
    let mut kernel = FallKernel::new(device, includes)?;
    let stiff = fall_rows(device, &mut kernel, &stiff_cases())?;
    let steps = fall_rows(device, &mut kernel, &step_cases())?;
    let quadratic = quadratic_rows(device, &mut kernel)?;
    let costs = cost_rows(device, &mut kernel)?;
    let setup = TunnellingSetup::awning(TUNNELLING_DROPS);
    let tunnels = tunnelling_rows(&setup);

    let terminal = FallCase::linear(DEFAULT_K, WIND, 0.0, 0).terminal;
    let _ = writeln!(md, "## Raindrops: the fall integrator against the time step\n");
    let _ = writeln!(
        md,
        "A drop under the rain effect's linear drag, dv/dt = g + k (wind − v) with wind ({}, {}, {}) m/s, falls from \
         rest for {FALL_TIME} s; the error is the relative L∞ difference of its position and its velocity after every \
         step from the closed-form solution (`studies/src/rain/fall.rs`), over the largest value the solution takes \
         (*position / velocity* in each cell). *exact (library)* is the update `rain_simulate` runs \
         (`particle_drag_offset` and `particle_drag_velocity` of `includes/particles.glsl`): on the GPU, the include \
         compiled into a small compute kernel (`studies/src/rain/kernel.rs`) that steps one drop per invocation in \
         f32 and writes every step back; on the CPU, an f32 mirror of it, operation for operation. The Euler \
         variants run in f64, so their error is the method's alone: explicit Euler `x += v dt; v += k (terminal − v) \
         dt`, symplectic Euler (the velocity first, the position from the new one), implicit Euler (the drag at the \
         new velocity). Explicit and symplectic Euler multiply the velocity's distance from terminal by 1 − k·dt a \
         step: a run is printed *diverged* with that factor where it exceeds 1 in magnitude, never as a number, and \
         *oscillates* where it is negative. Reproduce: `{command}`.\n",
        WIND[0], WIND[1], WIND[2]
    );
    let _ = writeln!(
        md,
        "### Stiff drag: one 60 fps frame a step (120 steps), k from 0.6/s to 6000/s\n\n\
         | k·dt | k (1/s) | exact (library), GPU f32 | exact, CPU f32 | explicit Euler | symplectic Euler | implicit Euler |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|");
    for r in &stiff {
        let kdt = r.kdt();
        let _ = writeln!(
            md,
            "| {kdt} | {:.1} | {} / {} | {} / {} | {} | {} | {} |",
            r.case.k,
            sci(r.gpu.position),
            sci(r.gpu.velocity),
            sci(r.cpu_f32.position),
            sci(r.cpu_f32.velocity),
            linear_cell(FallMethod::Euler, kdt, &r.f64_error(FallMethod::Euler)),
            linear_cell(FallMethod::SymplecticEuler, kdt, &r.f64_error(FallMethod::SymplecticEuler)),
            linear_cell(FallMethod::ImplicitEuler, kdt, &r.f64_error(FallMethod::ImplicitEuler)),
        );
    }
    let exact_f64_worst =
        stiff.iter().chain(&steps).map(|r| r.f64_error(FallMethod::Exact).worst()).fold(0.0f64, f64::max);
    let gpu_worst = stiff.iter().chain(&steps).map(|r| r.gpu.worst()).fold(0.0f64, f64::max);
    let _ = writeln!(
        md,
        "\n### The default drag (k = {DEFAULT_K}/s, terminal velocity ({:.2}, {:.2}, {:.2}) m/s), the step from 1/120 s \
         to the whole {FALL_TIME} s\n\n\
         | steps | dt (s) | k·dt | exact (library), GPU f32 | exact, CPU f32 | explicit Euler | symplectic Euler | implicit Euler |",
        terminal[0], terminal[1], terminal[2]
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &steps {
        let kdt = r.kdt();
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.2} | {} / {} | {} / {} | {} | {} | {} |",
            r.case.steps,
            r.case.dt,
            kdt,
            sci(r.gpu.position),
            sci(r.gpu.velocity),
            sci(r.cpu_f32.position),
            sci(r.cpu_f32.velocity),
            linear_cell(FallMethod::Euler, kdt, &r.f64_error(FallMethod::Euler)),
            linear_cell(FallMethod::SymplecticEuler, kdt, &r.f64_error(FallMethod::SymplecticEuler)),
            linear_cell(FallMethod::ImplicitEuler, kdt, &r.f64_error(FallMethod::ImplicitEuler)),
        );
    }

    // Plot: error against k·dt, stiff sweep.
    let stiff_series: Vec<Series> = [
        ("exact (library), GPU f32", None),
        ("exact, CPU f32", None),
        ("symplectic Euler", Some(FallMethod::SymplecticEuler)),
        ("implicit Euler", Some(FallMethod::ImplicitEuler)),
        // Last, so it is drawn over the series it meets: implicit Euler below k·dt = 0.3,
        // symplectic Euler once both diverge.
        ("explicit Euler", Some(FallMethod::Euler)),
    ]
    .iter()
    .enumerate()
    .map(|(i, (name, method))| Series {
        name: (*name).to_owned(),
        points: stiff
            .iter()
            .map(|r| {
                let (error, diverged) = match method {
                    None if i == 0 => (r.gpu.worst(), false),
                    None => (r.cpu_f32.worst(), false),
                    Some(m) => (r.f64_error(*m).worst(), m.velocity_factor(r.kdt()).abs() > 1.0 + 1e-12),
                };
                (r.kdt(), plotted(error, diverged, 1e-12))
            })
            .collect(),
    })
    .collect();
    let path = out.join("accuracy-drops-stiff.png");
    let (xd, yd) = write_log_log(&path, &stiff_series).map_err(io(&path))?;
    let _ = writeln!(
        md,
        "\n![fall error against k·dt](accuracy-drops-stiff.png)\n\n*The stiff sweep above: the larger of the position \
         and velocity errors against k·dt at one 60 fps frame a step, log-log: x from 1e{} to 1e{}, y from 1e{} to \
         1e{}, a grey line per decade; diverged runs are drawn at 1e3. Series: {}; explicit Euler, drawn last, \
         covers implicit Euler where they nearly agree (small k·dt) and symplectic Euler where both diverge. \
         Reproduce: `{command}`.*",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&stiff_series)
    );

    // Plot: work-precision at the default drag, f64 CPU.
    let cost_f64 = |m: FallMethod| costs.iter().find(|c| c.method == m).map_or(0.0, |c| c.cpu_f64);
    let work_series: Vec<Series> = FallMethod::ALL
        .iter()
        .map(|&m| Series {
            name: format!("{} (f64)", m.name()),
            points: steps
                .iter()
                .map(|r| {
                    let diverged = m.velocity_factor(r.kdt()).abs() > 1.0 + 1e-12;
                    (cost_f64(m) * f64::from(r.case.steps), plotted(r.f64_error(m).position, diverged, 1e-17))
                })
                .collect(),
        })
        .collect();
    let path = out.join("accuracy-drops-work.png");
    let (xd, yd) = write_log_log(&path, &work_series).map_err(io(&path))?;
    let _ = writeln!(
        md,
        "\n![fall error against CPU time](accuracy-drops-work.png)\n\n*Work against precision at the default drag (the \
         second table, every method in f64): the position error against the CPU time one drop's {FALL_TIME} s take \
         (steps × the f64 cost per update measured below), log-log: x from 1e{} to 1e{} ns, y from 1e{} to 1e{}; an \
         error of 0 is drawn at 1e-17. Series: {}. Reproduce: `{command}`.*",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&work_series)
    );
    // The GPU against its CPU mirror where the step is smallest: the device's exp.
    let mirror_ratio = stiff
        .iter()
        .chain(&steps)
        .filter(|r| r.kdt() < 0.05)
        .map(|r| r.gpu.worst() / r.cpu_f32.worst().max(1e-12))
        .fold(0.0f64, f64::max);
    let _ = writeln!(
        md,
        "\nReading it: the library's update is the solution itself, so its error is rounding at every step size: \
         at most {} on the GPU over both tables, within one f32 rounding a step, and at most {} when the same \
         update runs in f64 (the truncation of the series `particle_one_minus_exp_over` uses below k·dt = 0.5, made \
         for f32). It does not grow with k·dt: at k·dt = 100 one step takes the drop to its terminal velocity and \
         never past it. Where k·dt is small and the steps many, the GPU's error is up to {mirror_ratio:.0}× its CPU \
         mirror's: the operations are the same, so the difference is the device's `exp` (GLSL allows it a few ulp), \
         whose rounding of e^(−k·dt), with the same sign every step, adds up over the steps instead of averaging \
         out. Explicit Euler is first order (in the second table its error grows in proportion to the step), exactly \
         terminal after one step at k·dt = 1, oscillates beyond, and grows without bound past k·dt = 2, so stiff \
         drag (small drops, k of hundreds per second) is not an option for it at frame rate. Symplectic Euler moves \
         the velocity the same way and shares its limits. Implicit Euler is stable at any step but first order: its \
         velocity error peaks at k·dt of 1 to 3 (about 20%) and falls again for stiffer drag, where the drop spends \
         less of the run approaching terminal velocity. With the exact update, the step is chosen for the frame, \
         never for stability. What it does not show: the error of the law itself (every method is held against \
         the solution of the same linear law; the next section holds it against quadratic drag), a drag rate other \
         than {DEFAULT_K}/s in the second table (one drop size) or a step other than 1/60 s in the first, a drop \
         that does not start from rest, or a wind that changes during the fall; the Euler variants run only in f64 \
         on the CPU. The GPU column is the include in a kernel of its own on one device ({}), not the rest of \
         `rain_simulate` (birth, the occlusion test, recycling).\n",
        sci(gpu_worst),
        sci(exact_f64_worst),
        device.info().name
    );

    // Quadratic drag.
    let drop = study_drop();
    let rk4_check = {
        let n = 20_000;
        let dt = FALL_TIME / f64::from(n);
        drop.error(&drop.rk4(dt, n), dt).worst()
    };
    let _ = writeln!(md, "## Raindrops: linear drag against quadratic drag\n");
    let _ = writeln!(
        md,
        "A real raindrop's drag is quadratic, dv/dt = g − c |v| v. Straight down from rest with terminal speed v_t = \
         {:.3} m/s (the default drag's, c = g / v_t² = {:.4}/m) it has the closed form v(t) = −v_t tanh(g t / v_t), \
         y(t) = −(v_t² / g) ln cosh(g t / v_t) (checked: classical Runge–Kutta with 20000 steps of 0.1 ms agrees to \
         {}). Against it over {FALL_TIME} s: the library's linear update with k = g / v_t = {:.2}/s, which has the \
         same terminal velocity (GPU f32, and f64 on the CPU), and explicit Euler on the quadratic law itself (f64). \
         Its factor per step near terminal velocity is 1 − 2k·dt (the quadratic law's slope there is twice the \
         matched k): *unstable* where that exceeds 1 in magnitude. Position / velocity relative errors. Reproduce: \
         `{command}`.\n",
        drop.terminal_speed,
        drop.c(),
        sci(rk4_check),
        drop.matched_k()
    );
    let _ = writeln!(
        md,
        "| steps | dt (s) | linear update, GPU f32 | linear update, f64 | Euler on quadratic drag (f64) |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|");
    for r in &quadratic {
        let euler = if !r.euler.worst().is_finite() {
            "diverged".to_owned()
        } else {
            let mark = if r.euler_factor.abs() > 1.0 { " (unstable)" } else { "" };
            format!("{} / {}{mark}", sci(r.euler.position), sci(r.euler.velocity))
        };
        let _ = writeln!(
            md,
            "| {} | {:.4} | {} / {} | {} / {} | {euler} |",
            r.steps,
            r.dt,
            sci(r.linear_gpu.position),
            sci(r.linear_gpu.velocity),
            sci(r.linear_f64.position),
            sci(r.linear_f64.velocity)
        );
    }
    let quad_series = vec![
        Series {
            name: "linear update (library), GPU f32".to_owned(),
            points: quadratic.iter().map(|r| (r.dt, plotted(r.linear_gpu.worst(), false, 1e-12))).collect(),
        },
        Series {
            name: "Euler on quadratic drag, f64".to_owned(),
            points: quadratic.iter().map(|r| (r.dt, plotted(r.euler.worst(), false, 1e-12))).collect(),
        },
    ];
    let path = out.join("accuracy-drops-quadratic.png");
    let (xd, yd) = write_log_log(&path, &quad_series).map_err(io(&path))?;
    let model = quadratic.first().map_or(0.0, |r| r.linear_f64.worst());
    let _ = writeln!(
        md,
        "\n![error against quadratic drag](accuracy-drops-quadratic.png)\n\n*The larger of the position and velocity \
         errors against quadratic drag, against the step dt in seconds, log-log: x from 1e{} to 1e{}, y from 1e{} to \
         1e{}. Series: {}. Reproduce: `{command}`.*\n\n\
         Reading it: the linear law's error is the model's, {} of the motion at every step size: a linear drop \
         approaches terminal velocity as 1 − e^(−kt), a quadratic one as tanh(kt), which gets there sooner, so the \
         linear drop lags. The integrator adds nothing to it. Euler on the true law is first order and beats the \
         model's error at any step up to a quarter of a second, but becomes unstable past dt = 1/k and, like every \
         explicit method, has a stiff limit the exact linear update does not. Once a drop is at terminal velocity \
         the two laws agree, and the rain effect births every drop there: the difference lives in the first second \
         of a fall from rest (or after a gust). What it does not show: a drop in a wind or of another size (the \
         closed form holds straight down from rest, so only a terminal speed of {:.3} m/s with no horizontal \
         motion is compared), a gust met at terminal velocity, or an integrator on the quadratic law other than \
         explicit Euler in f64; the reference is the quadratic law with a constant c, not a measured drop.\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&quad_series),
        sci(model),
        drop.terminal_speed
    );

    // Cost.
    let _ = writeln!(md, "## Raindrops: cost of one drop-update\n");
    let _ = writeln!(
        md,
        "Nanoseconds per drop and step, medians. CPU: {CPU_DROPS} drops with the library's spread of drag rates (k = \
         1.2/s over sizes 0.6 to 1.4, as `rain_drop_drag`), {CPU_STEPS} steps at 60 fps, state in memory, one \
         thread, {CPU_REPEATS} runs (`studies/src/rain/fall.rs`). GPU: the kernel above, {GPU_DROPS} drops, \
         {GPU_STEPS} steps kept in registers per invocation (one dispatch; the simulation kernel also reads and \
         writes each drop's 32 bytes once a frame), timestamps around the dispatch, median of {GPU_REPEATS} after \
         a warm-up; the kernel takes only the library's update and explicit Euler. Not a test: a number about speed \
         lives here. Reproduce: `{command}`.\n"
    );
    let _ = writeln!(md, "| method | CPU f64 ns | CPU f32 ns | GPU ns |");
    let _ = writeln!(md, "|---|---:|---:|---:|");
    for c in &costs {
        let gpu = c.gpu.map_or("–".to_owned(), |g| format!("{g:.3}"));
        let _ = writeln!(md, "| {} | {:.2} | {:.2} | {gpu} |", c.method.name(), c.cpu_f64, c.cpu_f32);
    }
    let cost = |m: FallMethod| costs.iter().find(|c| c.method == m);
    if let (Some(exact), Some(euler)) = (cost(FallMethod::Exact), cost(FallMethod::Euler)) {
        let extra = exact.cpu_f32 - euler.cpu_f32;
        let _ = writeln!(
            md,
            "\nThe exact update costs an `exp` more than Euler's multiply-adds (and a branch for the series): \
             {extra:.1} ns a drop more on the CPU in f32, {:.0} µs a frame for the chapter's 15,000 drops{}. It buys \
             every row above. What it does not show: the cost of a frame of the effect. The CPU figures are one \
             thread of the machine that ran this report, the GPU figures one device ({}) running the update alone \
             with its state in registers, without `rain_simulate`'s memory traffic, occlusion test and recycling or \
             the draw; symplectic and implicit Euler have no GPU figure, and the medians are given without their \
             spread.\n",
            extra * 15_000.0 / 1e3,
            match (exact.gpu, euler.gpu) {
                (Some(e), Some(u)) => format!("; on the GPU here {:.2}× Euler's time", e / u.max(1e-9)),
                _ => String::new(),
            },
            device.info().name
        );
    }

    // Tunnelling.
    write_tunnelling(md, &setup, &tunnels, command);
    Ok(())
}

fn write_tunnelling(md: &mut String, setup: &TunnellingSetup, tunnels: &[TunnellingRow], command: &str) {
    let texel = setup.map.texel();
    let thickness = setup.thickness();
    let _ = writeln!(md, "## Raindrops: tunnelling through a thin collider\n");
    let _ = writeln!(
        md,
        "An awning {:.0} m × {:.1} m, {:.0} cm thick, its underside at {:.2} m, in a {:.0} m square overhead view of \
         512² texels ({:.1} cm a texel, as the rain effect's `rain_occlusion`). {} drops at the default terminal \
         velocity ({:.2}, {:.2}, {:.2}) m/s (the library's update, f64 on the CPU) cross its top plane at \
         counter-based random points of its footprint widened by {:.2} m, at a random phase against the frames, and \
         are followed until a metre below it. A drop is stopped (recycled) the first frame its test fires: (a) the \
         new position is inside the slab; (b) the library's rule, `rain_occluded` mirrored \
         (`studies/src/rain/collision.rs`): the new position is more than RAIN_OCCLUSION_BIAS = {OCCLUSION_BIAS} m \
         below the top surface the overhead map holds at the 2×2 texels nearest it (a texel holds the awning where \
         its centre lies over it); (b′) the same with a bias of {:.0} cm, more than the awning is thick (the library's until this study); (c) the segment moved \
         this frame meets the slab (exact here: paths at terminal velocity are straight). Of the drops whose path \
         meets the awning (*hits*), a drop *tunnelled* when its test never stopped it and it was drawn under the \
         awning (over its footprint, below its underside) on some frame. Fractions of the hits. Reproduce: \
         `{command}`.\n",
        setup.slab.max[0] - setup.slab.min[0],
        setup.slab.max[2] - setup.slab.min[2],
        100.0 * thickness,
        setup.slab.min[1],
        texel * 512.0,
        100.0 * texel,
        setup.drops,
        setup.terminal()[0],
        setup.terminal()[1],
        setup.terminal()[2],
        setup.margin,
        100.0 * setup.compared_bias,
    );
    let _ = writeln!(
        md,
        "| fps | fall per frame (m) | hits | (a) inside the slab | (b) occlusion column (library) | (b′) column, {:.0} cm \
         bias | (c) swept segment |",
        100.0 * setup.compared_bias
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|");
    for r in tunnels {
        let t = |test| percent(r, r.outcome(test).tunnelled);
        let _ = writeln!(
            md,
            "| {} | {:.3} | {} | {} | {} | {} | {} |",
            r.fps,
            r.step_length,
            r.hits,
            t(CollisionTest::InsideSlab),
            t(CollisionTest::OcclusionColumn),
            t(CollisionTest::OcclusionColumnComparedBias),
            t(CollisionTest::SweptSegment)
        );
    }
    let _ = writeln!(
        md,
        "\nEvery outcome, as fractions of the hits: *clipped an edge*: never stopped, never drawn under it (it left \
         the footprint between two frames); *under, then stopped*: drawn under it on a frame before its test fired; \
         *deepest*: the lowest any hitting drop was drawn below the underside (a drop that fell through is followed \
         until it is more than a metre below); *stopped though missing*: drops whose path misses the awning but \
         whose test fired, as a fraction of the hits too.\n"
    );
    let _ = writeln!(
        md,
        "| fps | test | tunnelled | clipped an edge | under, then stopped | deepest (cm) | stopped though missing |"
    );
    let _ = writeln!(md, "|---:|---|---:|---:|---:|---:|---:|");
    for r in tunnels {
        for test in CollisionTest::ALL {
            let o = r.outcome(test);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {:.1} | {} |",
                r.fps,
                test.name(),
                percent(r, o.tunnelled),
                percent(r, o.clipped_edge),
                percent(r, o.under_before_stop),
                100.0 * o.deepest_under,
                percent(r, o.false_stops)
            );
        }
    }
    let worst = |test: CollisionTest, of: fn(&TestOutcome) -> u32| {
        tunnels.iter().map(|r| 100.0 * r.fraction(of(r.outcome(test)))).fold(0.0f64, f64::max)
    };
    let library = (
        worst(CollisionTest::OcclusionColumn, |o| o.tunnelled),
        worst(CollisionTest::OcclusionColumn, |o| o.under_before_stop),
    );
    let compared = (
        worst(CollisionTest::OcclusionColumnComparedBias, |o| o.tunnelled),
        worst(CollisionTest::OcclusionColumnComparedBias, |o| o.under_before_stop),
    );
    let steps = tunnels.iter().map(|r| r.step_length);
    let (shortest, longest) = (steps.clone().fold(f64::INFINITY, f64::min), steps.fold(0.0f64, f64::max));
    let _ = writeln!(
        md,
        "\nReading it: the inside-the-slab test sees a drop only on a frame that ends inside the slab, a chance of \
         thickness / fall per frame ({:.0} cm against {:.0} to {:.0} cm), so most drops step over the awning at \
         every frame rate and rain falls under it. The column test cannot be stepped over: the map keeps only the \
         top surface, so everything beneath it is inside, and the 2×2 lookup reaches over the whole footprint. What \
         it lets through is within its bias. With the library's RAIN_OCCLUSION_BIAS ({:.0} cm, under the awning's \
         thickness) at most {:.2}% of the hits are drawn under the awning, at most {:.2}% never stopped. With a bias \
         more than the awning is thick (b′, {:.0} cm, the library's until this study), a frame that ends up to {:.0} \
         cm under the underside is drawn there (*under, then stopped*, up to {:.1}% of the hits, more at higher \
         frame rates, where more frames land in that band), and the few such drops whose next frame is already past \
         a downwind edge are never stopped (*tunnelled*, at most {:.2}%): the reason the bias is now 1 cm. Only the \
         swept test sees the path between frames; the column tests let drops cut the downwind corner (*clipped an \
         edge*, in proportion to the wind's drift per frame). The column's shadow is vertical, so it also stops \
         wind-blown drops that would pass under the awning's upwind edge (*stopped though missing*, counted over the \
         metre followed below it; the texels' reach past the edges adds a little). What it does not show: one \
         collider alone in one overhead map of {:.1} cm texels, a horizontal slab {:.0} cm thick (walls, slopes, \
         thicker roofs and occluders under one another are not tried), drops of one terminal velocity (the default \
         drag and wind: one drop size, straight paths, no gusts) at the three frame rates above, and the map and \
         the tests mirrored on the CPU in f64, not the GPU's rasterised depth map or `rain_occluded` run in f32.\n",
        100.0 * thickness,
        100.0 * shortest,
        100.0 * longest,
        100.0 * OCCLUSION_BIAS,
        library.1,
        library.0,
        100.0 * setup.compared_bias,
        100.0 * (setup.compared_bias - thickness),
        compared.1,
        compared.0,
        100.0 * texel,
        100.0 * thickness,
    );
}
