//! The droplets on glass (`studies/src/droplets`): the CPU mirror of the lattice step
//! conserves water exactly where the naive continuous update drifts, stays finite and
//! non-negative from no friction to stiff friction, drains a vertical pane and leaves a flat
//! one alone, converges with the substeps; and it matches the pack's kernels on lavapipe
//! (validation on) bit for bit in every mass.

#[path = "../../runtime/tests/common/mod.rs"]
mod common;

use std::path::Path;
use std::sync::Arc;

use downpour_dsl::build::{build_pack, BuildOptions, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::pack::Pack;
use downpour_studies::droplets::gpu::compare;
use downpour_studies::droplets::lattice::{self, Droplets, NaiveDroplets, Pane};
use downpour_studies::droplets::study::{
    lag_rows, step_rows, stiff_row, RainSource, RunStats, Schedule, StepStudy, NAIVE_TRAIL_FRACTION,
};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repository root")
}

/// 2 substeps at 24 fps: the effect's default.
const FRAME_DT: f64 = 1.0 / 24.0;

#[test]
fn the_library_update_conserves_water_exactly_over_10000_steps() {
    let mut l = Droplets::<f32>::new(Pane::square(32));
    for frame in 0..5000 {
        l.frame(frame, FRAME_DT);
        if frame % 50 == 49 {
            assert_eq!(l.imbalance(), 0, "frame {frame}: {:?}, {} µg on the glass", l.ledger, l.on_glass());
        }
    }
    assert_eq!(l.ledger.steps, 10_000);
    assert_eq!(l.imbalance(), 0);
    assert!(l.ledger.added > 10_000_000 && l.ledger.drained > 0, "{:?}", l.ledger);
    assert!(l.cells.iter().all(|c| c.mass.fract() == 0.0), "every mass a whole number of micrograms");
}

#[test]
fn the_naive_update_drifts_measurably() {
    let mut n = NaiveDroplets::<f32>::new(Pane::square(32), NAIVE_TRAIL_FRACTION);
    for frame in 0..1000 {
        n.frame(frame, FRAME_DT);
    }
    let drift = n.relative_drift();
    assert!(drift > 0.0 && drift < 1e-4, "naive f32 drift after 2000 steps: {drift:.2e}");
    assert!(n.drained.value() > 0.0);
}

#[test]
fn spilling_an_overfull_cell_keeps_the_balance() {
    // A flat pane under drops of 1e6 µg, one per cell per step: cells pass DROPLET_MAX_MASS
    // after three steps and spill the excess, counted as drained.
    let pane = Pane { tilt: 0.0, rain: 1.0e6, drop_mass: [1.0e6, 1.0e6], ..Pane::square(4) };
    let mut l = Droplets::<f32>::new(pane);
    for frame in 0..20 {
        l.frame(frame, FRAME_DT);
        assert_eq!(l.imbalance(), 0, "frame {frame}: {:?}", l.ledger);
    }
    assert!(l.ledger.drained > 0);
    assert!(l.cells.iter().all(|c| f64::from(c.mass) == lattice::MAX_MASS));
}

#[test]
fn no_nan_or_negative_masses_or_speeds_at_friction_0_and_1e7() {
    for k in [0.0, 1.0e7] {
        let r = stiff_row(k, 32, &Schedule::STUDY);
        assert_eq!(r.bad_cells, 0, "k = {k}: {r:?}");
        assert_eq!(r.overshoots, 0, "k = {k}: a speed past its terminal speed: {r:?}");
        assert!(r.updates > 100, "k = {k}: drops ran: {r:?}");
        assert!(r.max_speed >= 0.0 && r.max_speed <= r.speed_bound * (1.0 + 1e-5), "k = {k}: {r:?}");
        assert!(r.max_speed <= 1.0e4);
        assert_eq!(r.imbalance, 0, "k = {k}: {r:?}");
    }
    // k·dt ≫ 1: drops creep at drive / k and none reaches the bottom; without friction they do.
    assert_eq!(stiff_row(1.0e7, 32, &Schedule::STUDY).drained, 0);
    assert!(stiff_row(0.0, 32, &Schedule::STUDY).drained > 0);
    // The exact update at any k·dt, even huge, negative or not finite input, is finite and
    // non-negative.
    for (v, drive, k, dt) in [
        (0.0f32, 5.0, 1.0e7, 1.0 / 48.0),
        (3.0, -5.0, 1.0e7, 1.0),
        (1.0, 5.0, 0.0, 1.0e6),
        (1.0, 5.0, -3.0, 0.1),
        (f32::MAX, f32::MAX, 1.0, 1.0),
        (f32::NAN, 1.0, 1.0, 1.0),
    ] {
        let next = lattice::droplet_speed(v, drive, k, dt);
        assert!(next.is_finite() && (0.0..=1.0e4).contains(&next), "droplet_speed({v}, {drive}, {k}, {dt}) = {next}");
    }
}

#[test]
fn a_vertical_pane_drains_and_a_flat_one_never_drains_nor_moves() {
    let mut vertical = Droplets::<f32>::new(Pane::square(32));
    let mut flat = Droplets::<f32>::new(Pane { tilt: 0.0, ..Pane::square(32) });
    for frame in 0..72 {
        vertical.frame(frame, FRAME_DT);
        flat.frame(frame, FRAME_DT);
        assert!(flat.flows.iter().all(|f| f.moving == 0.0 && f.speed == 0.0), "frame {frame}: water moved");
    }
    assert!(vertical.ledger.drained > 0, "3 s: {:?}", vertical.ledger);
    assert_eq!(vertical.imbalance(), 0);
    assert!(flat.ledger.added > 0);
    assert_eq!(flat.ledger.drained, 0);
    assert_eq!(flat.counters.moves, 0);
    assert!(flat.cells.iter().all(|c| c.speed == 0.0 && c.traversal == 0.0));
    assert_eq!(flat.on_glass(), u64::from(flat.ledger.added));
}

#[test]
fn step_size_error_at_16_substeps_is_smaller_than_at_1() {
    // One drop: capped at one cell a step at 1 substep (1.74 cells a step at terminal speed),
    // within the trapezoid's error at 16.
    let lag = lag_rows(&[1.0e6], &[1, 16], 1.0);
    let error = |s: u32| lag.iter().find(|r| r.substeps == s).map(|r| (1.0 - r.ratio()).abs()).unwrap();
    assert!(error(1) > 0.3 && error(16) < 1e-3, "lone drop: {:.2e} at 1 substep, {:.2e} at 16", error(1), error(16));

    // The pane's statistics, averaged over seeds with common rain: a 32² pane at 6 frames a
    // second has the report's 128² pane at 24 fps's speed·dt over a cell.
    let study = StepStudy {
        pane: Pane::square(32),
        schedule: Schedule { fps: 6.0, rain_seconds: 1.0, seconds: 2.0, rain: RainSource::Common },
        seeds: 4,
        substeps: vec![1, 16],
        reference: 64,
    };
    let (rows, reference) = step_rows(&study);
    let fallen = |r: &RunStats| r.fallen;
    let (e1, _) = rows[0].error(&reference, fallen);
    let (e16, se16) = rows[1].error(&reference, fallen);
    assert!(e16 < e1, "distance run: {e1:.2e} at 1 substep, {e16:.2e} ± {se16:.1e} at 16");
    assert!(rows[0].capped() > 0.1 && rows[1].capped() == 0.0);
    assert!(rows.iter().chain([&reference]).all(|r| r.imbalance() == 0));
}

/// The two kernels of a step, compiled once.
fn droplet_pack() -> Arc<Pack> {
    let dir = tempfile::tempdir().expect("temp dir");
    let materials = dir.path().join("materials");
    std::fs::create_dir_all(&materials).expect("materials folder");
    for name in ["droplet_move.toml", "droplet_gather.toml"] {
        std::fs::copy(root().join("materials/glass").join(name), materials.join(name)).expect("copy material");
    }
    let paths = LibraryPaths::new(materials, "materials", root().join("includes"), "includes");
    let out = dir.path().join("droplets.pack");
    let options = BuildOptions {
        out: out.clone(),
        cache: Some(root().join("target/downpour-test-cache")),
        jobs: 2,
        pack_budget: DEFAULT_PACK_BUDGET,
        progress: &|_, _| {},
    };
    if let Err(d) = build_pack(&paths, &options) {
        panic!("building the droplet pack failed:\n{}", d.render());
    }
    Arc::new(Pack::read(&out).expect("read the droplet pack"))
}

#[test]
fn the_mirror_matches_the_kernels_bit_for_bit_in_every_mass() {
    let device = common::validating_device();
    let pack = droplet_pack();
    for pane in
        [Pane::square(32), Pane { substeps: 1, ..Pane::square(32) }, Pane { friction_rate: 1.0e7, ..Pane::square(32) }]
    {
        let c = compare(&device, &pack, &pane, &Schedule { seconds: 2.0, ..Schedule::STUDY })
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.identical_frames, c.frames, "{pane:?}: {c:?}");
        assert_eq!((c.gpu_largest_imbalance, c.gpu_bad_cells), (0, 0), "{c:?}");
        assert_eq!(c.gpu_steps, c.steps);
        assert!(c.gpu_added > 0 && c.speed_difference < 1e-5, "{c:?}");
    }
    common::finish(device);
}

/// The constants the mirror copies from the include library.
#[test]
fn the_mirror_uses_the_include_librarys_constants() {
    let glsl = std::fs::read_to_string(root().join("includes/droplets.glsl")).expect("includes/droplets.glsl");
    let value_of = |name: &str| -> String {
        let line = glsl
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("const {name} ")))
            .unwrap_or_else(|| panic!("droplets.glsl declares {name}"));
        let value = line.split('=').nth(1).unwrap_or_default();
        value.split(';').next().unwrap_or_default().trim().to_owned()
    };
    let float = |name: &str| value_of(&format!("float {name}")).parse::<f64>().expect("a number");
    let uint = |name: &str| {
        let v = value_of(&format!("uint {name}"));
        u32::from_str_radix(v.trim_start_matches("0x").trim_end_matches('u'), 16).expect("a hex uint")
    };
    assert_eq!(float("DROPLET_MAX_MASS"), lattice::MAX_MASS);
    assert_eq!(float("DROPLET_STAYS"), lattice::STAYS);
    assert_eq!(float("DROPLET_GRAVITY"), lattice::GRAVITY);
    assert_eq!(uint("DROPLET_SALT_DIRECTION"), lattice::SALT_DIRECTION);
    assert_eq!(uint("DROPLET_SALT_RAIN"), lattice::SALT_RAIN);
    assert_eq!(uint("DROPLET_SALT_SIZE"), lattice::SALT_SIZE);
    assert_eq!(uint("DROPLET_SALT_FRICTION"), lattice::SALT_FRICTION);
    // The hash's constants, from includes/math.glsl.
    let math = std::fs::read_to_string(root().join("includes/math.glsl")).expect("includes/math.glsl");
    for constant in ["747796405u", "2891336453u", "277803737u", ">> 22u", ">> 28u) + 4u"] {
        assert!(math.contains(constant), "hash_u32 uses {constant}");
    }
    // The effect's defaults are the mirror's.
    let effect = std::fs::read_to_string(root().join("materials/glass/droplets.effect.toml")).expect("effect");
    let default_of = |name: &str| -> String {
        let line = effect.lines().find(|l| l.starts_with(&format!("{name} "))).unwrap_or_else(|| panic!("{name}"));
        line.split("default = ").nth(1).and_then(|v| v.split(", range").next()).unwrap_or_default().trim().to_owned()
    };
    let d = Pane::default();
    let scalar = |name: &str| default_of(name).parse::<f64>().unwrap_or_else(|_| panic!("{name}"));
    assert_eq!(scalar("lattice"), f64::from(d.columns));
    assert_eq!(scalar("substeps"), f64::from(d.substeps));
    for (name, value) in [
        ("tilt", d.tilt),
        ("static_mass", d.static_mass),
        ("kinetic_ratio", d.kinetic_ratio),
        ("friction_rate", d.friction_rate),
        ("roughness", d.roughness),
        ("noise_scale", d.noise_scale),
        ("trail", d.trail),
        ("straight", d.straight),
        ("wet_affinity", d.wet_affinity),
        ("rain", d.rain),
        ("dry_time", d.dry_time),
    ] {
        assert_eq!(scalar(name), value, "{name}");
    }
    assert_eq!(default_of("drop_mass"), format!("[{:.1}, {:.1}]", d.drop_mass[0], d.drop_mass[1]));
    assert_eq!(default_of("pane_size"), format!("[{:.1}, {:.1}]", d.pane_size[0], d.pane_size[1]));
}
