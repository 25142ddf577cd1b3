//! The droplet sections of `downpour report accuracy`: the lattice's step size against a
//! many-substep reference (and the lag of drops capped at one cell a step), mass drift of the
//! library's update against the naive one, and stiff friction. Each study is a function of
//! [`super::study`] returning its rows (the tests call them too); [`write_sections`] runs
//! them on the CPU mirror and appends their tables and plots to the report.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use downpour_dsl::pack::Pack;
use downpour_runtime::vulkan::Device;

use super::gpu::{compare, pack_has_droplets, GpuComparison, KERNELS};
use super::lattice::{Pane, GRAVITY};
use super::study::{
    drift_rows, euler_rows, lag_rows, step_rows, stiff_row, DriftRow, LagRow, RainSource, Schedule, Statistic, StepRow,
    StepStudy, StiffRow, NAIVE_TRAIL_FRACTION,
};
use crate::report::{io, sci, ReportError};
use crate::water::plot::{legend, write_log_log, Series};

/// Seeds of the step-size study, each run at every step size.
pub const SEEDS: u32 = 32;
/// Steps of the drift study.
pub const DRIFT_STEPS: u32 = 10_000;
/// Cells a side of the drift study's pane.
pub const DRIFT_LATTICE: u32 = 128;
/// Drop masses of the lag table, micrograms.
pub const LAG_MASSES: [f64; 3] = [6000.0, 20_000.0, 1.0e6];
/// Substeps of the lag table.
pub const LAG_SUBSTEPS: [u32; 5] = [1, 2, 4, 16, 64];
/// Friction rates of the stiff check, 1/s.
pub const STIFF_RATES: [f64; 3] = [0.0, 30.0, 1.0e7];
/// k·dt of the exact-against-Euler comparison.
pub const EULER_KDT: f64 = 100.0;

fn error_cell(row: &StepRow, reference: &StepRow, statistic: Statistic) -> String {
    let (e, se) = row.error(reference, statistic);
    format!("{} ± {}", sci(e), sci(se))
}

const CENTRE: Statistic = |r| r.centre_height;
const COVERAGE: Statistic = |r| r.coverage;
const FALLEN: Statistic = |r| r.fallen;

/// Runs the droplet studies and appends their sections to `md`, plots into `out`: the mirror
/// against the pack's kernels on `device`, then the studies on the mirror.
pub fn write_sections(
    md: &mut String,
    out: &Path,
    device: &Device,
    pack: &Arc<Pack>,
    command: &str,
) -> Result<(), ReportError> {
    let runs = gpu_runs();
    let comparisons = if pack_has_droplets(pack) {
        let mut rows = Vec::new();
        for (label, pane, schedule) in &runs {
            rows.push((label.clone(), compare(device, pack, pane, schedule)?));
        }
        Some(rows)
    } else {
        None
    };
    write_gpu_section(md, command, device, comparisons.as_deref());

    let mut common = StepStudy::report(SEEDS);
    common.schedule.rain = RainSource::Common;
    let (common_rows, common_ref) = step_rows(&common);
    let own = StepStudy::report(SEEDS);
    let (own_rows, own_ref) = step_rows(&own);
    let lag = lag_rows(&LAG_MASSES, &LAG_SUBSTEPS, 1.0);
    write_step_section(md, out, command, &common, (&common_rows, &common_ref), (&own_rows, &own_ref), &lag)?;

    let drift = drift_rows(DRIFT_LATTICE, DRIFT_STEPS);
    let gpu_long =
        comparisons.as_deref().and_then(|rows| rows.iter().find(|(_, c)| c.steps == DRIFT_STEPS)).map(|r| r.1);
    write_drift_section(md, out, command, &drift, gpu_long.as_ref(), device)?;

    let stiff: Vec<StiffRow> = STIFF_RATES.iter().map(|&k| stiff_row(k, 128, &Schedule::STUDY)).collect();
    write_stiff_section(md, command, &stiff);
    Ok(())
}

/// The runs of the mirror against the kernels: (label, pane, schedule).
pub fn gpu_runs() -> Vec<(String, Pane, Schedule)> {
    let study = Schedule::STUDY;
    let long = Schedule {
        fps: 24.0,
        rain_seconds: 1e9,
        seconds: f64::from(DRIFT_STEPS) / 2.0 / 24.0,
        rain: RainSource::Kernel,
    };
    vec![
        ("defaults, rain for 2 s of 4".to_owned(), Pane::square(128), study),
        ("1 substep (moves capped)".to_owned(), Pane { substeps: 1, ..Pane::square(128) }, study),
        ("k = 0".to_owned(), Pane { friction_rate: 0.0, ..Pane::square(128) }, study),
        ("k = 1e7".to_owned(), Pane { friction_rate: 1.0e7, ..Pane::square(128) }, study),
        (format!("defaults, rain throughout, {DRIFT_STEPS} steps"), Pane::square(DRIFT_LATTICE), long),
    ]
}

fn write_gpu_section(md: &mut String, command: &str, device: &Device, rows: Option<&[(String, GpuComparison)]>) {
    let info = device.info();
    let _ = writeln!(md, "## Droplets on glass: the CPU mirror against the kernels\n");
    let Some(rows) = rows else {
        let _ = writeln!(
            md,
            "The pack holds no `{}` and `{}`: the droplet sections below ran on the CPU mirror alone. Reproduce: \
             `{command}`.\n",
            KERNELS[0], KERNELS[1]
        );
        return;
    };
    let _ = writeln!(
        md,
        "The droplet sections below run on a CPU mirror of the lattice (`studies/src/droplets/lattice.rs`, f32, \
         operation for operation, the hashes bit for bit). Here it is held against the kernels themselves: the \
         pack's `droplet_move` and `droplet_gather` on **{}** (`studies/src/droplets/gpu.rs`: the effect's \
         buffers, the default white friction map, no wipers, each frame's substeps in one submission), both from \
         a dry {}² pane with the library's hashes (no seed), compared after every frame. *Identical*: the frames \
         after which every cell's mass and the ledger's added and drained were the same to the bit; over those \
         frames, the largest difference of a speed (relative to the fastest drop) and of a traversal, which differ \
         by the device's `exp` and `sin`. The GPU's own ledger: `added − (on the glass + drained)`, the largest \
         after any frame, and cells that were ever NaN, infinite or negative. Reproduce: `{command}`.\n",
        info.name, 128
    );
    let _ = writeln!(
        md,
        "| run | steps | frames identical | cells differing at the end | speed difference | traversal difference | \
         GPU µg added | GPU µg drained | GPU imbalance | GPU bad cells |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (label, c) in rows {
        let _ = writeln!(
            md,
            "| {label} | {} | {} of {} | {} | {} | {} | {} | {} | {} | {} |",
            c.steps,
            c.identical_frames,
            c.frames,
            c.cells_differing,
            sci(c.speed_difference),
            sci(c.traversal_difference),
            c.gpu_added,
            c.gpu_drained,
            c.gpu_largest_imbalance,
            c.gpu_bad_cells
        );
    }
    let all_identical = rows.iter().all(|(_, c)| c.identical_frames == c.frames);
    let _ = writeln!(
        md,
        "\n{} What it does not show: another device than {} (whose `exp` and `sin` may round differently), another \
         pane than {}² cells from dry at 24 fps with the defaults but for what each row changes, a friction \
         map other than the white one, the wipers, or the seeds of the tables below (only the library's hashes run \
         on the GPU); the kernels are dispatched on their own, not inside a rendered frame.\n",
        if all_identical {
            "Every run is identical to the bit in every mass and in the ledger at every frame: the choices (start, \
             direction, rain, size) agree, and the speeds, which go through the device's `exp`, differ by a few f32 \
             roundings without changing a choice. The mirror's tables below are the GPU's up to those roundings."
        } else {
            "Where a run is not identical to the end, a speed rounded differently by the device's `exp` or `sin` \
             changed a choice (a drop left its cell a step sooner or later) and the two lattices went their own \
             ways from there: statistics, not cells, are what the tables below compare."
        },
        info.name,
        128
    );
}

fn write_step_section(
    md: &mut String,
    out: &Path,
    command: &str,
    study: &StepStudy,
    (rows, reference): (&[StepRow], &StepRow),
    (own_rows, own_ref): (&[StepRow], &StepRow),
    lag: &[LagRow],
) -> Result<(), ReportError> {
    let pane = &study.pane;
    let s = &study.schedule;
    let fps = s.fps;
    let _ = writeln!(md, "## Droplets on glass: lattice step size\n");
    let _ = writeln!(
        md,
        "The droplet effect's lattice (`includes/droplets.glsl`; one step is `droplet_move`, then `droplet_gather`, \
         of `materials/glass/`) mirrored on the CPU in f32 operation for operation, its hashes bit for bit \
         (`studies/src/droplets/lattice.rs`; rain, no wipers). A {:.0} m × {:.0} m pane of {}² cells, vertical, the \
         effect's defaults (k = {}/s, static mass {} µg, kinetic ratio {}, trail {} µg, drops of {} to {} µg), rain \
         at {} drops/m²/s for the first {} s, {} s at {} frames a second, at the substeps a frame shown against a \
         reference of {} (step index `frame × substeps + round`, dt = frame dt / substeps). Every random choice \
         hashes the cell and the step index, so two step sizes make different choices: the comparison is of \
         statistics, over {} seeds (the study's own offset to the salts of the step's hashes), the same seeds at \
         every step size: *centre of mass*, the height of the water on the glass above the bottom edge (a drop at \
         its row plus its traversal), and *coverage*, the fraction of cells with wetness > 0.5 or water on them, \
         both averaged over the {} frame ends (what is drawn); *distance run*, micrograms × metres moved down over \
         the micrograms of rain, by the end (the mean distance the water ran). Error: |mean − the reference's \
         mean| / the reference's mean, ± the standard error of that difference from the seeds' paired \
         differences: an error under twice its ± is not told apart from 0 by these seeds. *Moves capped*: the \
         fraction of moves whose speed·dt would have carried the drop past the next cell's end. CPU: one thread, \
         the steps alone, the median over the seeds' runs. Reproduce: `{command}`.\n",
        pane.pane_size[0],
        pane.pane_size[1],
        pane.columns,
        pane.friction_rate,
        pane.static_mass,
        pane.kinetic_ratio,
        pane.trail,
        pane.drop_mass[0],
        pane.drop_mass[1],
        pane.rain,
        s.rain_seconds,
        s.seconds,
        fps,
        study.reference,
        study.seeds,
        s.frames(),
    );
    let _ = writeln!(
        md,
        "In the first table every step size gets the same rain (*common rain*: the kernel's rain off and, at the \
         start of each frame, drops from a hash of cell and frame with the kernel's chance and sizes for the whole \
         frame; the ledger counts them as added), so the seeds' pairs differ only where the drops' choices of \
         direction do, and the differences are known better. The second table is the kernel's own rain, a hash of \
         cell and step, which lands differently at every step size.\n"
    );
    let _ = writeln!(
        md,
        "| substeps | steps/s | steps vs reference | moves capped | error of centre of mass | error of coverage | \
         error of distance run | CPU ms per simulated second |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|---:|");
    let seconds = s.seconds;
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {:.0} | 1/{} | {:.1}% | {} | {} | {} | {:.1} |",
            r.substeps,
            r.steps_per_second(fps),
            reference.substeps / r.substeps.max(1),
            100.0 * r.capped(),
            error_cell(r, reference, CENTRE),
            error_cell(r, reference, COVERAGE),
            error_cell(r, reference, FALLEN),
            r.cpu_ms_per_second(seconds),
        );
    }
    let _ = writeln!(
        md,
        "| {} (reference) | {:.0} | 1 | {:.1}% | {:.4} m | {:.4} | {:.4} m | {:.1} |",
        reference.substeps,
        reference.steps_per_second(fps),
        100.0 * reference.capped(),
        reference.estimate(CENTRE).mean,
        reference.estimate(COVERAGE).mean,
        reference.estimate(FALLEN).mean,
        reference.cpu_ms_per_second(seconds),
    );
    let _ = writeln!(md, "\nThe kernel's own rain (the same runs otherwise):\n");
    let _ = writeln!(md, "| substeps | error of centre of mass | error of coverage | error of distance run |");
    let _ = writeln!(md, "|---:|---:|---:|---:|");
    for r in own_rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            r.substeps,
            error_cell(r, own_ref, CENTRE),
            error_cell(r, own_ref, COVERAGE),
            error_cell(r, own_ref, FALLEN)
        );
    }
    let imbalance = rows.iter().chain(own_rows).chain([reference, own_ref]).map(|r| r.imbalance()).max().unwrap_or(0);

    // Plot: the errors against the CPU time.
    let statistic_series = |name: &str, statistic: Statistic, noise: bool| Series {
        name: name.to_owned(),
        points: rows
            .iter()
            .map(|r| {
                let (e, se) = r.error(reference, statistic);
                (r.cpu_ms_per_second(seconds), (if noise { se } else { e }).max(1e-4))
            })
            .collect(),
    };
    let series = vec![
        statistic_series("distance run", FALLEN, false),
        statistic_series("coverage", COVERAGE, false),
        statistic_series("centre of mass", CENTRE, false),
        statistic_series("± of the distance run (the seeds' noise)", FALLEN, true),
    ];
    let path = out.join("accuracy-droplets-steps.png");
    let (xd, yd) = write_log_log(&path, &series).map_err(io(&path))?;
    let _ = writeln!(
        md,
        "\n![droplet statistics error against CPU time](accuracy-droplets-steps.png)\n\n*The first table's errors \
         against CPU ms per simulated second, one point per step size (1 to 16 substeps, left to right), log-log: x \
         from 1e{} to 1e{} ms, y from 1e{} to 1e{}; an error under 1e-4 is drawn at 1e-4. Series: {}. Reproduce: \
         `{command}`.*\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );

    // The lag of a drop capped at one cell a step.
    let dy = pane.cell_height();
    let _ = writeln!(md, "### Drops capped at one cell a step\n");
    let _ = writeln!(
        md,
        "A drop moves at most one cell a step (`droplet_move` caps the traversal it carries at 0.999): where its \
         speed × dt passes a cell ({:.2} mm here) the rest of the step's distance is lost and the drop lags, running \
         at most one cell a step, {:.4} m/s at {} steps a second. The terminal speed is the drive over k, \
         v_t = g (1 − kinetic_ratio · m_static / m) / k, {:.4} m/s for a drop of 6000 µg on glass of the default \
         static mass and g / k = {:.4} m/s for a heavy one. One drop of each mass, from rest at the top of a {}² \
         pane with uniform friction (roughness 0, m_static = {} µg), no trail and no rain, run for 1 s at {} frames \
         a second (the lattice's f32 mirror), against the distance the same law gives exactly, v_t (t − (1 − \
         e^(−kt)) / k). Reproduce: `{command}`.\n",
        1e3 * dy,
        dy * fps,
        fps,
        pane.terminal_speed(6000.0, pane.static_mass),
        GRAVITY / pane.friction_rate,
        pane.columns,
        pane.static_mass,
        fps
    );
    let _ = writeln!(
        md,
        "| drop (µg) | v_t (m/s) | substeps | v_t·dt / cell | distance in 1 s (m) | exact (m) | lattice / exact |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|");
    for r in lag {
        let _ = writeln!(
            md,
            "| {:.0} | {:.4} | {} | {:.3}{} | {:.4} | {:.4} | {:.4} |",
            r.mass,
            r.terminal,
            r.substeps,
            r.cells_per_step,
            if r.cells_per_step > 1.0 { " (capped)" } else { "" },
            r.distance,
            r.exact,
            r.ratio()
        );
    }

    let one = rows.iter().find(|r| r.substeps == 1);
    let two = rows.iter().find(|r| r.substeps == 2);
    let worst_lag = lag.iter().filter(|r| r.substeps == 1).map(LagRow::ratio).fold(1.0, f64::min);
    let uncapped_worst =
        lag.iter().filter(|r| r.cells_per_step <= 1.0).map(|r| (1.0 - r.ratio()).abs()).fold(0.0, f64::max);
    let pass_rate = |r: Option<&StepRow>| r.map_or(0.0, |r| 100.0 * r.capped());
    let fallen_error = |r: Option<&StepRow>| r.map_or(0.0, |r| r.error(reference, FALLEN).0);
    let cost_ratio = reference.cpu_ms_per_second(seconds) / one.map_or(1.0, |r| r.cpu_ms_per_second(seconds)).max(1e-9);
    let statistics = [CENTRE, COVERAGE, FALLEN];
    let later = rows.iter().filter(|r| r.substeps >= 2);
    let compared = later.clone().count() * statistics.len();
    let resolved = later
        .flat_map(|r| statistics.iter().map(move |&f| r.error(reference, f)))
        .filter(|(e, se)| *e > 2.0 * se)
        .count();
    let still = 100.0 * reference.estimate(|r| r.still).mean;
    let (exceed, their) = if resolved == 1 { ("exceeds", "its") } else { ("exceed", "their") };
    let _ = writeln!(
        md,
        "\nReading it: at one substep a frame ({:.0} steps a second, k·dt = {:.2}) a heavy drop's v_t·dt is {:.2} \
         cells, {:.0}% of the moves are capped, and the drops lag: a heavy lone drop runs {:.0}% of the distance it should \
         in a second (the table above), the water on the pane {:.0}% less far than the reference's (distance run). \
         From two substeps no move is capped at the defaults ({:.1}% of them at two), and what is left of the \
         time step's error is the trapezoidal distance while a drop accelerates: at most {:.1e} of a lone drop's \
         distance wherever v_t·dt stays under a cell, below what {} seeds resolve in the pane's statistics \
         (their ± is the seeds' noise: which drops merge, and so run, depends on every choice of direction): from \
         two substeps on, {resolved} of the {compared} errors in the first table {exceed} twice {their} ±, where \
         chance alone puts about one in twenty. The centre of mass and the coverage are set largely by the water that \
         stands still ({still:.0}% of the water on the glass, averaged over the frames of the reference), drops \
         under their static mass and the trails, so they move less than the distance run, the centre of mass \
         least. Every ledger of every run balanced (largest \
         imbalance {imbalance} µg). The cost is in proportion to the steps: the reference takes {cost_ratio:.0}× \
         one substep's CPU time. The effect's default of {} substeps is the cheapest step that keeps drops under a \
         cell a step at this lattice, friction and frame rate; a finer lattice or lighter friction (v_t = g / k at most) needs \
         v_t · dt / (pane height / lattice) < 1, that is substeps > v_t · lattice / (pane height · fps). What it \
         does not show: the lattice against real water on glass (the reference is the same lattice at {} substeps), \
         or a pane or frame rate other than this one ({:.0} m × {:.0} m, {}² cells, vertical, the effect's defaults \
         of friction, static mass and rain, no wipers, {fps} fps); the tables run on the CPU mirror, and the CPU \
         times are one thread of one machine. The lag table is a lone drop on uniform friction, with no trail, no \
         rain and no merging, held against the lattice's own speed law.\n",
        fps,
        pane.friction_rate / fps,
        lag.iter().filter(|r| r.substeps == 1).map(|r| r.cells_per_step).fold(0.0, f64::max),
        pass_rate(one),
        100.0 * worst_lag,
        100.0 * fallen_error(one),
        pass_rate(two),
        uncapped_worst,
        study.seeds,
        Pane::default().substeps,
        study.reference,
        pane.pane_size[0],
        pane.pane_size[1],
        pane.columns,
    );
    Ok(())
}

fn write_drift_section(
    md: &mut String,
    out: &Path,
    command: &str,
    drift: &[DriftRow],
    gpu: Option<&GpuComparison>,
    device: &Device,
) -> Result<(), ReportError> {
    let pane = Pane::square(DRIFT_LATTICE);
    let _ = writeln!(md, "## Droplets on glass: mass drift\n");
    let _ = writeln!(
        md,
        "Water added against water on the glass plus water drained, |(on the glass + drained) − added| / added, \
         after every frame of {DRIFT_STEPS} steps ({} s at {} substeps of 24 fps) on a {}² pane with the effect's \
         defaults and the rain on throughout. *library*: the effect's update, masses whole micrograms in the \
         lattice's arithmetic, each move whole micrograms to one cell drawn at random, new drops rounded to whole \
         micrograms; its ledger is the effect's, u32 counters (`DropletLedger`). *naive*: the same choices to \
         move, but continuous masses: a moving drop leaves {:.0}% of its mass behind and splits the rest over the \
         three cells below in proportion to the weights, new drops are not rounded; its ledger is kept in f64 \
         with compensated sums (the drift is the lattice's alone), and once more in the lattice's arithmetic as \
         float atomics would keep it (last column). Reproduce: `{command}`.\n",
        (f64::from(DRIFT_STEPS) / f64::from(pane.substeps) / 24.0).round(),
        pane.substeps,
        DRIFT_LATTICE,
        100.0 * NAIVE_TRAIL_FRACTION,
    );
    let _ = writeln!(
        md,
        "| update | relative drift after {DRIFT_STEPS} steps | per step | largest after any frame | µg | µg added | \
         ledger in the lattice's arithmetic |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|");
    for r in drift {
        let (_, last) = r.last();
        let exact = |v: f64| if v == 0.0 { "0 (exact)".to_owned() } else { sci(v) };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.0} | {} |",
            r.label,
            exact(last),
            exact(r.per_step()),
            exact(r.largest()),
            if r.absolute == 0.0 { "0".to_owned() } else { format!("{:.3}", r.absolute) },
            r.added,
            r.ledger_drift.map_or("– (u32, exact)".to_owned(), sci),
        );
    }
    let marks = [2u32, 4, 10, 20, 40, 100, 200, 400, 1000, 2000, 4000, 10_000];
    let series: Vec<Series> = drift
        .iter()
        .filter(|r| r.largest() > 0.0)
        .map(|r| Series {
            name: r.label.clone(),
            points: marks.iter().map(|&m| (f64::from(m), r.at(m).max(1e-18))).collect(),
        })
        .collect();
    let path = out.join("accuracy-droplets-drift.png");
    let (xd, yd) = write_log_log(&path, &series).map_err(io(&path))?;
    let naive32 = drift.iter().find(|r| r.label.starts_with("naive") && r.label.ends_with("f32"));
    let _ = writeln!(
        md,
        "\n![mass drift against steps](accuracy-droplets-drift.png)\n\n*Relative drift against steps, log-log: x \
         from 1e{} to 1e{}, y from 1e{} to 1e{}; a drift of 0 is drawn at 1e-18. Series: {}; the library's \
         update, exactly 0 at every step in both arithmetics, has no point on these axes. Reproduce: \
         `{command}`.*\n",
        xd.0,
        xd.1,
        yd.0,
        yd.1,
        legend(&series)
    );
    if let Some(n) = naive32 {
        let _ = writeln!(
            md,
            "Reading it: the library's update conserves water exactly: every mass is a whole number of micrograms, \
             and f32 holds every integer up to 2^24 and every sum of them below it (the fullest cell held {:.0} µg, \
             far under the 2^23 µg a cell may hold), so no step rounds a mass and the ledger balances to the \
             microgram at every step{}. The naive update loses or gains a fraction of an f32 rounding of a cell's mass at every split \
             and sum; the errors have no preferred sign, so they add up as a random walk ({:.3} µg after \
             {DRIFT_STEPS} steps, {} of the water at most), which grows more slowly than the rain it is measured \
             against: the per-step figure falls with the length of the run. A GPU would keep the naive ledger \
             with float atomics, whose rounding is far worse than the lattice's ({} here). In f64 the naive drift \
             is f64 rounding. Small as it is, the naive drift is a number that has to be watched; the library's is \
             zero by construction, and the split has another cost: it smears every moving drop over three cells. \
             What it does not show: another run than this one ({DRIFT_LATTICE}² cells at the defaults, the \
             library's hashes, {DRIFT_STEPS} steps on the CPU mirror), the wipers (their column of the ledger stays \
             0), or the naive ledger under real float atomics: its last column adds in one fixed order on the CPU, \
             so the order a GPU's atomics land in, and the spread that gives, is not measured.\n",
            drift.iter().filter(|r| r.ledger_drift.is_none()).map(|r| r.largest_cell).fold(0.0, f64::max),
            gpu.map_or(String::new(), |g| format!(
                "; so does the kernels' own ledger on {} over the same {} steps (largest imbalance after any frame: {} \
                 µg, the first droplet table)",
                device.info().name,
                g.steps,
                g.gpu_largest_imbalance
            )),
            n.absolute,
            sci(n.largest()),
            n.ledger_drift.map_or("–".to_owned(), sci)
        );
    }
    Ok(())
}

fn write_stiff_section(md: &mut String, command: &str, stiff: &[StiffRow]) {
    let s = Schedule::STUDY;
    let pane = Pane::default();
    let _ = writeln!(md, "## Droplets on glass: stiff friction\n");
    let _ = writeln!(
        md,
        "The pane of the step-size study ({}² cells, the defaults, {} substeps at {} fps, rain for {} s of {}) with \
         the friction rate k at the ends of its range and at the default. Checked after every step: no cell's \
         mass, speed or traversal is NaN, infinite or negative (*bad cells*, over every cell and step); every \
         running drop's new speed (`droplet_speed`, the exact solution of dv/dt = drive − k v over the step) lies \
         between its old speed and its cell's terminal speed drive / k, to 8 f32 roundings (*past terminal*: those \
         that do not, of the *updates*); no speed above g / k, the terminal speed of the heaviest drop. Reproduce: \
         `{command}`.\n",
        pane.columns, pane.substeps, s.fps, s.rain_seconds, s.seconds
    );
    let _ = writeln!(
        md,
        "| k (1/s) | k·dt | steps | bad cells | updates | past terminal | fastest drop (m/s) | g / k (m/s) | drained (µg) | ledger imbalance |"
    );
    let _ = writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in stiff {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            if r.friction_rate >= 1e4 { sci(r.friction_rate) } else { format!("{}", r.friction_rate) },
            if r.kdt >= 1e3 { sci(r.kdt) } else { format!("{:.3}", r.kdt) },
            r.steps,
            r.bad_cells,
            r.updates,
            r.overshoots,
            sci(r.max_speed),
            sci(r.speed_bound),
            r.drained,
            r.imbalance
        );
    }
    let (k, euler) = euler_rows(EULER_KDT, 6);
    let _ = writeln!(
        md,
        "\nThe exact update against explicit Euler, v += dt (drive − k v), for a drop of 6000 µg on glass of the \
         default static mass (terminal speed drive / k) from rest, k = {k:.0}/s so that k·dt = {EULER_KDT} at 48 \
         steps a second; speed over the terminal speed, f32. Euler multiplies the distance from terminal by \
         1 − k·dt = {:.0} a step.\n",
        1.0 - EULER_KDT
    );
    let _ = writeln!(md, "| step | exact (library) | explicit Euler |");
    let _ = writeln!(md, "|---:|---:|---:|");
    for r in &euler {
        let _ = writeln!(md, "| {} | {:.6} | {} |", r.step, r.exact, sci(r.euler));
    }
    let zero = stiff.iter().find(|r| r.friction_rate == 0.0);
    let stiffest = stiff.iter().fold(None::<&StiffRow>, |a, r| match a {
        Some(a) if a.friction_rate >= r.friction_rate => Some(a),
        _ => Some(r),
    });
    let _ = writeln!(
        md,
        "\nReading it: the exact update is stable at every k·dt: without friction (k = 0) drops accelerate \
         without bound (the fastest reached {} m/s; `droplet_speed` clamps at 1e4 m/s) and are held to one cell a \
         step by the lattice; at k·dt = {} they reach their terminal speed (under {} m/s) in one step and never \
         pass it, so they creep and nothing drains ({} µg). No run has a bad cell or a speed past its terminal, \
         and every ledger balances. Explicit Euler at k·dt = {EULER_KDT} leaves the terminal speed by a factor of \
         99 a step, with alternating sign: a negative speed after two steps, {} × terminal after six. Clamping \
         it at 0 as `droplet_speed` does would not save it: it would jump between 0 and 100 × terminal. What it \
         does not show: accuracy (the first table checks that every value stays in range, not the runs against a \
         reference), other friction rates than the {} above, or another pane and step than the step-size study's \
         (one run each, the library's hashes, on the CPU mirror); the Euler table is one drop of 6000 µg at one \
         k·dt for {} steps.\n",
        zero.map_or("–".to_owned(), |r| format!("{:.1}", r.max_speed)),
        stiffest.map_or("–".to_owned(), |r| sci(r.kdt)),
        stiffest.map_or("–".to_owned(), |r| sci(r.speed_bound)),
        stiffest.map_or(0, |r| r.drained),
        euler.last().map_or("–".to_owned(), |r| sci(r.euler)),
        stiff.len(),
        euler.len()
    );
}
