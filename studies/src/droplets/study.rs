//! The droplet studies, on the CPU mirror of the lattice ([`super::lattice`]):
//!
//! - [`drift_rows`]: mass drift of the library's update (whole micrograms, one target cell)
//!   against the naive one (continuous masses split over the three cells below);
//! - [`StepStudy`]: the lattice's statistics (centre of mass, distance run, trail coverage)
//!   against the substeps a frame, against a reference of many substeps, averaged over seeds;
//! - [`lag_rows`]: one drop at terminal speed where speed·dt passes a cell (a drop moves at
//!   most one cell a step: it lags);
//! - [`stiff_row`] and [`euler_rows`]: friction from 0 to k·dt ≫ 1, and the exact speed
//!   update against explicit Euler at k·dt = 100.

use std::time::Instant;

use super::lattice::{
    droplet_random, droplet_speed, Droplets, Float, NaiveDroplets, Pane, GRAVITY, MAX_MASS, SALT_RAIN, SALT_SIZE,
};
use crate::rain::fall::median;

/// A pane's run: the frame rate, how long the rain falls, how long it runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    pub fps: f64,
    /// The rain is on (at the pane's rate) for the frames that start before this, then off.
    pub rain_seconds: f64,
    pub seconds: f64,
    /// Where the rain comes from: the kernel's own (`droplet_gather`, a hash of cell and step,
    /// so a different sequence at every step size), or [`CommonRain`].
    pub rain: RainSource,
}

/// The source of a run's rain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RainSource {
    /// `droplet_gather`'s: each step, each cell, a drop with probability rain × area × dt.
    Kernel,
    /// The study's: the kernel's rain off, and at the start of each frame the same drops at any
    /// step size (a hash of cell and frame, the kernel's chance for a whole frame and its
    /// sizes), counted as added. Only the drops' choice of direction differs between step sizes.
    Common,
}

impl Schedule {
    /// The study's: 24 frames a second, rain for the first 2 s, 4 s in all.
    pub const STUDY: Schedule = Schedule { fps: 24.0, rain_seconds: 2.0, seconds: 4.0, rain: RainSource::Kernel };

    pub fn frames(&self) -> u32 {
        (self.seconds * self.fps).round() as u32
    }

    pub fn rain_frames(&self) -> u32 {
        (self.rain_seconds * self.fps).round() as u32
    }

    pub fn frame_dt(&self) -> f64 {
        1.0 / self.fps
    }
}

/// The statistics of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Height of the centre of mass of the water on the glass above the pane's bottom edge,
    /// m (a drop at its row plus its traversal), averaged over the frame ends that hold water.
    pub centre_height: f64,
    /// Fraction of the cells with wetness > 0.5 or water on them, averaged over the frame ends.
    pub coverage: f64,
    /// Metres the water ran: micrograms × distance moved over micrograms of rain, by the end.
    pub fallen: f64,
    /// Fraction of the moves capped at one cell a step.
    pub capped: f64,
    /// Fraction of the water on the glass that stands still (speed 0), averaged over the frame
    /// ends that hold water.
    pub still: f64,
    /// Seconds of CPU (one thread) in the steps, not the statistics.
    pub cpu_seconds: f64,
    pub steps: u32,
    /// `added - (on the glass + drained)` modulo 2^32 at the end.
    pub imbalance: u32,
    pub added: u32,
    pub drained: u32,
}

/// What one frame end shows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStatistics {
    /// Height of the centre of mass of the water above the bottom edge, m; `None` when dry.
    pub centre: Option<f64>,
    pub coverage: f64,
    /// Fraction of the water standing still; `None` when dry.
    pub still: Option<f64>,
}

/// The statistics of the lattice's current state.
pub fn frame_statistics<T: Float>(lattice: &Droplets<T>) -> FrameStatistics {
    let pane = &lattice.pane;
    let dy = pane.cell_height();
    let (mut mass, mut moment, mut still, mut covered) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for (i, c) in lattice.cells.iter().enumerate() {
        let m = c.mass.to_f64();
        let row = (i / pane.columns as usize) as f64;
        if m > 0.0 {
            mass += m;
            moment += m * (pane.pane_size[1] - (row + c.traversal.to_f64()) * dy);
            if c.speed.to_f64() <= 0.0 {
                still += m;
            }
        }
        if m > 0.0 || c.wetness.to_f64() > 0.5 {
            covered += 1;
        }
    }
    FrameStatistics {
        centre: (mass > 0.0).then(|| moment / mass),
        coverage: covered as f64 / lattice.cells.len().max(1) as f64,
        still: (mass > 0.0).then(|| still / mass),
    }
}

/// Runs `pane` (its rain rate while the rain is on) on `schedule` in arithmetic `T`.
pub fn run_pane<T: Float>(pane: &Pane, schedule: &Schedule) -> RunStats {
    let rate = pane.rain;
    let mut lattice = Droplets::<T>::new(pane.clone());
    let (mut centre_sum, mut centre_frames, mut coverage_sum, mut still_sum) = (0.0, 0u32, 0.0, 0.0);
    let mut cpu = 0.0;
    let dt = schedule.frame_dt();
    for frame in 0..schedule.frames() {
        let raining = frame < schedule.rain_frames();
        lattice.pane.rain = if raining && schedule.rain == RainSource::Kernel { rate } else { 0.0 };
        if raining && schedule.rain == RainSource::Common {
            common_rain(&mut lattice, rate, frame, dt);
        }
        let started = Instant::now();
        lattice.frame(frame, dt);
        cpu += started.elapsed().as_secs_f64();
        let f = frame_statistics(&lattice);
        if let (Some(c), Some(s)) = (f.centre, f.still) {
            centre_sum += c;
            still_sum += s;
            centre_frames += 1;
        }
        coverage_sum += f.coverage;
    }
    let counters = lattice.counters;
    let added = f64::from(lattice.ledger.added);
    RunStats {
        centre_height: centre_sum / f64::from(centre_frames.max(1)),
        coverage: coverage_sum / f64::from(schedule.frames().max(1)),
        fallen: if added > 0.0 { counters.mass_rows * pane.cell_height() / added } else { 0.0 },
        capped: counters.capped as f64 / (counters.moves.max(1)) as f64,
        still: still_sum / f64::from(centre_frames.max(1)),
        cpu_seconds: cpu,
        steps: lattice.ledger.steps,
        imbalance: lattice.imbalance(),
        added: lattice.ledger.added,
        drained: lattice.ledger.drained,
    }
}

/// [`RainSource::Common`]'s drops for frame `frame`: the kernel's rule with the frame in place
/// of the step and the frame's length in place of dt.
fn common_rain<T: Float>(lattice: &mut Droplets<T>, rate: f64, frame: u32, frame_dt: f64) {
    let pane = &lattice.pane;
    let area = pane.pane_size[0] / f64::from(pane.columns) * pane.pane_size[1] / f64::from(pane.rows);
    let chance = rate * area * frame_dt;
    let (rain, size) = (pane.salt(SALT_RAIN), pane.salt(SALT_SIZE));
    let [lo, hi] = pane.drop_mass;
    for (i, c) in lattice.cells.iter_mut().enumerate() {
        if droplet_random::<f64>(i as u32, frame, rain) < chance {
            let u = droplet_random::<f64>(i as u32, frame, size);
            let added = (lo + (hi - lo) * u * u + 0.5).floor();
            if added > 0.0 && c.mass.to_f64() + added <= MAX_MASS {
                c.mass = c.mass + T::of(added);
                lattice.ledger.added = lattice.ledger.added.wrapping_add(added as u32);
            }
        }
    }
}

/// The mean of a statistic over seeds and its standard error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimate {
    pub mean: f64,
    pub stderr: f64,
}

impl Estimate {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len().max(1) as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var =
            if values.len() > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
        Self { mean, stderr: (var / n).sqrt() }
    }
}

/// The step-size study: a pane run at several substeps a frame and at a reference number of
/// them, the same seeds at each.
#[derive(Clone, Debug, PartialEq)]
pub struct StepStudy {
    pub pane: Pane,
    pub schedule: Schedule,
    pub seeds: u32,
    pub substeps: Vec<u32>,
    pub reference: u32,
}

impl StepStudy {
    /// The report's: a 1 m pane of 128² cells, vertical, the effect's defaults, rain for 2 s
    /// of 4 at 24 frames a second, substeps 1 to 16 against 64, `seeds` seeds.
    pub fn report(seeds: u32) -> Self {
        Self {
            pane: Pane::square(128),
            schedule: Schedule::STUDY,
            seeds,
            substeps: vec![1, 2, 4, 8, 16],
            reference: 64,
        }
    }
}

/// One substep count of the study: its runs, one a seed (seeds 1, 2, …, in order).
#[derive(Clone, Debug, PartialEq)]
pub struct StepRow {
    pub substeps: u32,
    pub runs: Vec<RunStats>,
}

/// A statistic of [`RunStats`].
pub type Statistic = fn(&RunStats) -> f64;

impl StepRow {
    pub fn steps_per_second(&self, fps: f64) -> f64 {
        fps * f64::from(self.substeps)
    }

    /// The mean and standard error of `statistic` over the seeds.
    pub fn estimate(&self, statistic: Statistic) -> Estimate {
        Estimate::of(&self.runs.iter().map(statistic).collect::<Vec<_>>())
    }

    /// |mean - the reference's mean| / |the reference's mean| of `statistic`, and the standard
    /// error of that difference, relative, from the seeds' paired differences (a seed's rain
    /// is the same at every step size under [`RainSource::Common`], so the pairs are
    /// correlated and the difference is known better than either mean).
    pub fn error(&self, reference: &StepRow, statistic: Statistic) -> (f64, f64) {
        let d: Vec<f64> = self.runs.iter().zip(&reference.runs).map(|(a, b)| statistic(a) - statistic(b)).collect();
        let d = Estimate::of(&d);
        let scale = reference.estimate(statistic).mean.abs().max(1e-300);
        (d.mean.abs() / scale, d.stderr / scale)
    }

    /// Mean over the seeds of the fraction of moves capped at one cell.
    pub fn capped(&self) -> f64 {
        self.estimate(|r| r.capped).mean
    }

    /// Median over the seeds' runs of the CPU milliseconds per simulated second.
    pub fn cpu_ms_per_second(&self, seconds: f64) -> f64 {
        median(self.runs.iter().map(|r| 1e3 * r.cpu_seconds / seconds).collect())
    }

    /// The largest imbalance of any run (0: every ledger balanced).
    pub fn imbalance(&self) -> u32 {
        self.runs.iter().map(|r| r.imbalance).max().unwrap_or(0)
    }
}

/// Runs `study`: the rows of its substeps, then the reference's.
pub fn step_rows(study: &StepStudy) -> (Vec<StepRow>, StepRow) {
    let row = |substeps: u32| StepRow {
        substeps,
        runs: (1..=study.seeds)
            .map(|seed| run_pane::<f32>(&Pane { substeps, seed, ..study.pane.clone() }, &study.schedule))
            .collect(),
    };
    let rows = study.substeps.iter().map(|&s| row(s)).collect();
    (rows, row(study.reference))
}

/// One drop of `mass` on a uniform pane, how far it ran against the exact motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LagRow {
    pub mass: f64,
    pub substeps: u32,
    /// `g (1 - kinetic_ratio m_static / m) / k`, m/s.
    pub terminal: f64,
    /// Terminal speed × dt over the cell height.
    pub cells_per_step: f64,
    /// Distance run on the lattice, m (row and traversal).
    pub distance: f64,
    /// `v_t (t - (1 - e^(-k t)) / k)`: from rest under the same law, m.
    pub exact: f64,
}

impl LagRow {
    pub fn ratio(&self) -> f64 {
        self.distance / self.exact
    }
}

/// The lag study: one drop of each of `masses` micrograms, from rest at the top of the
/// middle column of a 128² pane with uniform friction (roughness 0), no trail and no rain,
/// run for `seconds` at 24 frames a second with each of `substeps`.
pub fn lag_rows(masses: &[f64], substeps: &[u32], seconds: f64) -> Vec<LagRow> {
    let schedule = Schedule { fps: 24.0, rain_seconds: 0.0, seconds, rain: RainSource::Kernel };
    let mut rows = Vec::new();
    for &mass in masses {
        for &s in substeps {
            let pane = Pane { substeps: s, roughness: 0.0, trail: 0.0, rain: 0.0, ..Pane::square(128) };
            let mut lattice = Droplets::<f32>::new(pane.clone());
            let start = pane.columns as usize / 2;
            lattice.cells[start].mass = mass as f32;
            for frame in 0..schedule.frames() {
                lattice.frame(frame, schedule.frame_dt());
            }
            let dy = pane.cell_height();
            let distance = lattice
                .cells
                .iter()
                .enumerate()
                .find(|(_, c)| c.mass > 0.0)
                .map_or(f64::NAN, |(i, c)| ((i / pane.columns as usize) as f64 + f64::from(c.traversal)) * dy);
            let terminal = pane.terminal_speed(mass, pane.static_mass);
            let k = pane.friction_rate;
            let t = f64::from(schedule.frames()) * schedule.frame_dt();
            let exact = terminal * (t - (-(-k * t).exp_m1()) / k);
            let dt = schedule.frame_dt() / f64::from(s);
            rows.push(LagRow { mass, substeps: s, terminal, cells_per_step: terminal * dt / dy, distance, exact });
        }
    }
    rows
}

/// The stiff-friction check of one friction rate on the study pane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StiffRow {
    pub friction_rate: f64,
    /// k·dt of one step.
    pub kdt: f64,
    pub steps: u32,
    /// Cells, over every step, whose mass or speed was NaN, infinite or negative.
    pub bad_cells: u64,
    /// Flows whose new speed was negative, not finite, or past the terminal speed of their
    /// cell from the side it started on (beyond f32 rounding).
    pub overshoots: u64,
    /// Running drops' speed updates checked.
    pub updates: u64,
    pub max_speed: f64,
    /// `g sin(tilt) / k`: no drop of any mass may run faster (infinite at k = 0).
    pub speed_bound: f64,
    pub drained: u32,
    pub imbalance: u32,
}

/// Runs the study pane (128², rain 2 s of 4, 24 fps, 2 substeps) with `friction_rate`,
/// checking every cell after every step and every speed update against its cell's terminal
/// speed (the update moves the speed towards it and never past it).
pub fn stiff_row(friction_rate: f64, lattice_size: u32, schedule: &Schedule) -> StiffRow {
    let pane = Pane { friction_rate, ..Pane::square(lattice_size) };
    let rate = pane.rain;
    let mut lattice = Droplets::<f32>::new(pane.clone());
    let dt = lattice.substep_dt(schedule.frame_dt());
    let sin_tilt = lattice.sin_tilt();
    let (mut bad, mut overshoots, mut updates, mut max_speed) = (0u64, 0u64, 0u64, 0.0f64);
    let slack = 8.0 * f64::from(f32::EPSILON);
    for frame in 0..schedule.frames() {
        lattice.pane.rain = if frame < schedule.rain_frames() { rate } else { 0.0 };
        for round in 0..pane.substeps {
            lattice.move_pass(frame, round, schedule.frame_dt());
            for (i, (c, f)) in lattice.cells.iter().zip(&lattice.flows).enumerate() {
                let (v0, v1) = (f64::from(c.speed), f64::from(f.speed));
                if c.mass <= 0.0 || (v1 <= 0.0 && v0 <= 0.0) {
                    continue;
                }
                updates += 1;
                let ms = lattice.cell_static_mass(i);
                let drive = f64::from(GRAVITY as f32 * (sin_tilt - pane.kinetic_ratio as f32 * ms / c.mass));
                let ok = if !v1.is_finite() || v1 < 0.0 {
                    false
                } else if friction_rate > 0.0 {
                    let terminal = (drive / friction_rate).max(0.0);
                    let (lo, hi) = (v0.min(terminal), v0.max(terminal));
                    v1 >= lo * (1.0 - slack) - 1e-30 && v1 <= hi * (1.0 + slack) + 1e-30
                } else {
                    // No friction: the speed grows by drive·dt (or falls to 0 for a light drop).
                    (v1 - (v0 + drive * f64::from(dt)).max(0.0)).abs() <= slack * v1.max(v0) + 1e-6
                };
                overshoots += u64::from(!ok);
            }
            lattice.gather_pass(frame, round, schedule.frame_dt());
            for c in &lattice.cells {
                let finite = c.mass.is_finite() && c.speed.is_finite() && c.traversal.is_finite();
                if !finite || c.mass < 0.0 || c.speed < 0.0 || c.traversal < 0.0 {
                    bad += 1;
                }
                max_speed = max_speed.max(f64::from(c.speed));
            }
        }
    }
    let g_sin = GRAVITY * pane.tilt.to_radians().sin();
    StiffRow {
        friction_rate,
        kdt: friction_rate * f64::from(dt),
        steps: lattice.ledger.steps,
        bad_cells: bad,
        overshoots,
        updates,
        max_speed,
        speed_bound: if friction_rate > 0.0 { g_sin / friction_rate } else { f64::INFINITY },
        drained: lattice.ledger.drained,
        imbalance: lattice.imbalance(),
    }
}

/// A drop's speed over its first steps from rest, as a fraction of terminal speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerRow {
    pub step: u32,
    /// `droplet_speed`, f32.
    pub exact: f64,
    /// `v += dt (drive - k v)`, f32, unclamped.
    pub euler: f64,
}

/// The exact speed update against explicit Euler for a drop of 6000 µg on the default glass
/// (static mass 4000), k chosen so that k·dt = `kdt` at 48 steps a second.
pub fn euler_rows(kdt: f64, steps: u32) -> (f64, Vec<EulerRow>) {
    let dt = 1.0f32 / 48.0;
    let k = kdt as f32 / dt;
    let pane = Pane::default();
    let drive = (GRAVITY * (1.0 - pane.kinetic_ratio * pane.static_mass / 6000.0)) as f32;
    let terminal = drive / k;
    let (mut exact, mut euler) = (0.0f32, 0.0f32);
    let rows = (1..=steps)
        .map(|step| {
            exact = droplet_speed(exact, drive, k, dt);
            euler += dt * (drive - k * euler);
            EulerRow { step, exact: f64::from(exact / terminal), euler: f64::from(euler / terminal) }
        })
        .collect();
    (f64::from(k), rows)
}

/// One update's drift against the number of steps.
#[derive(Clone, Debug, PartialEq)]
pub struct DriftRow {
    pub label: String,
    /// (steps, |on the glass + drained - added| / added) after every frame.
    pub drift: Vec<(u32, f64)>,
    /// |on the glass + drained - added| at the end, micrograms.
    pub absolute: f64,
    /// The relative drift at the end by a ledger kept in the lattice's arithmetic (float
    /// atomics: the naive update's only).
    pub ledger_drift: Option<f64>,
    /// Micrograms of rain added.
    pub added: f64,
    /// The most water any cell held at any frame end, micrograms.
    pub largest_cell: f64,
}

impl DriftRow {
    /// (steps, drift) at the end.
    pub fn last(&self) -> (u32, f64) {
        self.drift.last().copied().unwrap_or((0, 0.0))
    }

    /// The relative drift at the end over its steps.
    pub fn per_step(&self) -> f64 {
        let (steps, drift) = self.last();
        drift / f64::from(steps.max(1))
    }

    /// The largest relative drift after any frame.
    pub fn largest(&self) -> f64 {
        self.drift.iter().map(|d| d.1).fold(0.0, f64::max)
    }

    /// The drift after the frame that ends at `steps` or the last before it.
    pub fn at(&self, steps: u32) -> f64 {
        self.drift.iter().rev().find(|d| d.0 <= steps).map_or(0.0, |d| d.1)
    }
}

/// The naive update's trail: the fraction of a moving drop it leaves behind.
pub const NAIVE_TRAIL_FRACTION: f64 = 0.01;

/// Drift of the library's update (f32, f64) and of the naive one (f32, f64) over `steps`
/// steps on a pane of `lattice` cells a side with the effect's defaults (2 substeps at 24
/// fps), the rain on throughout, measured after every frame.
pub fn drift_rows(lattice: u32, steps: u32) -> Vec<DriftRow> {
    vec![
        library_drift::<f32>("library: whole µg to one cell, f32", lattice, steps),
        library_drift::<f64>("library: whole µg to one cell, f64", lattice, steps),
        naive_drift::<f32>("naive: continuous, split over three cells, f32", lattice, steps),
        naive_drift::<f64>("naive: continuous, split over three cells, f64", lattice, steps),
    ]
}

const DRIFT_FRAME_DT: f64 = 1.0 / 24.0;

/// The library's update's drift, exact: `added - (on the glass + drained)` in integers.
pub fn library_drift<T: Float>(label: &str, lattice: u32, steps: u32) -> DriftRow {
    let pane = Pane::square(lattice);
    let mut l = Droplets::<T>::new(pane.clone());
    let mut drift = Vec::new();
    let mut largest_cell = 0.0f64;
    for frame in 0..steps / pane.substeps {
        l.frame(frame, DRIFT_FRAME_DT);
        let balance = f64::from(l.imbalance() as i32).abs();
        drift.push((l.ledger.steps, balance / f64::from(l.ledger.added.max(1))));
        largest_cell = l.cells.iter().map(|c| c.mass.to_f64()).fold(largest_cell, f64::max);
    }
    DriftRow {
        label: label.to_owned(),
        drift,
        absolute: f64::from(l.imbalance() as i32).abs(),
        ledger_drift: None,
        added: f64::from(l.ledger.added),
        largest_cell,
    }
}

/// The naive update's drift, by its f64 ledger (and, at the end, by its ledger in `T`).
pub fn naive_drift<T: Float>(label: &str, lattice: u32, steps: u32) -> DriftRow {
    let pane = Pane::square(lattice);
    let mut l = NaiveDroplets::<T>::new(pane.clone(), NAIVE_TRAIL_FRACTION);
    let mut drift = Vec::new();
    let mut largest_cell = 0.0f64;
    for frame in 0..steps / pane.substeps {
        l.frame(frame, DRIFT_FRAME_DT);
        drift.push((l.lattice.ledger.steps, l.relative_drift()));
        largest_cell = l.lattice.cells.iter().map(|c| c.mass.to_f64()).fold(largest_cell, f64::max);
    }
    DriftRow {
        label: label.to_owned(),
        drift,
        absolute: l.relative_drift() * l.added.value(),
        ledger_drift: Some(l.relative_drift_of_t_ledger()),
        added: l.added.value(),
        largest_cell,
    }
}
