//! The GPU ripple lattice on lavapipe with validation on: against the f64 CPU reference, on
//! stiff and extreme inputs, and never writing NaN or Inf (every test reads the images back).

#[path = "../../runtime/tests/common/mod.rs"]
mod common;

use std::path::Path;
use std::sync::{Arc, OnceLock};

use downpour_dsl::build::{build_pack, BuildOptions, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::pack::Pack;
use downpour_runtime::Device;
use downpour_studies::water::reference::relative_max_error;
use downpour_studies::water::simulation::WaterError;
use downpour_studies::water::{
    Boundary, Drop, Integrator, RainSeeder, ReferenceLattice, RippleDesc, RippleSimulation, SplatShape, StabilityError,
    StandingWave, StepArgs, StepRequest,
};

/// The water materials of the library, compiled once per test binary.
fn water_pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("repository root").to_owned();
        let dir = tempfile::tempdir().expect("temp dir");
        let materials = dir.path().join("materials");
        std::fs::create_dir_all(&materials).expect("materials folder");
        for name in ["water_ripples.toml", "water_seed.toml", "water_normals.toml"] {
            std::fs::copy(root.join("materials/water").join(name), materials.join(name)).expect("copy material");
        }
        let paths = LibraryPaths::new(materials, "materials", root.join("includes"), "includes");
        let out = dir.path().join("water.pack");
        let options = BuildOptions {
            out: out.clone(),
            cache: Some(root.join("target/downpour-test-cache")),
            jobs: 2,
            pack_budget: DEFAULT_PACK_BUDGET,
            progress: &|_, _| {},
        };
        if let Err(d) = build_pack(&paths, &options) {
            panic!("building the water pack failed:\n{}", d.render());
        }
        Arc::new(Pack::read(&out).expect("read the water pack"))
    }))
}

fn lattice(device: &Device, n: u32, integrator: Integrator, boundary: Boundary) -> RippleSimulation {
    let desc = RippleDesc { width: n, height: n, integrator, boundary, max_drops: 4096 };
    RippleSimulation::new(device, water_pack(), desc).unwrap_or_else(|e| panic!("{integrator}: {e}"))
}

fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn to_f64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

/// Reads the lattice back and fails on any non-finite value.
fn read_finite(device: &Device, sim: &RippleSimulation, what: &str) -> (Vec<f32>, Vec<f32>) {
    let (z, w) = sim.read(device).expect("read back");
    let bad = z.iter().chain(&w).filter(|v| !v.is_finite()).count();
    assert_eq!(bad, 0, "{what}: {bad} non-finite values in the lattice");
    (z, w)
}

/// A smooth start with every kind of mode in it: a standing wave plus an off-centre bump.
fn start(n: usize, integrator: Integrator, dt: f64) -> ReferenceLattice {
    let wave = StandingWave::new(n, [2, 3], 1.0, true);
    let mut lattice = wave.initial_lattice(integrator, dt);
    lattice.boundary = Boundary::Reflective;
    for (i, z) in lattice.z.iter_mut().enumerate() {
        let (x, y) = ((i % n) as f64 - n as f64 * 0.3, (i / n) as f64 - n as f64 * 0.6);
        *z += 0.5 * (-(x * x + y * y) / 20.0).exp();
    }
    if integrator.stores_previous_height() {
        lattice.w = lattice.z.clone();
    }
    lattice
}

#[test]
fn gpu_matches_the_f64_reference_for_every_integrator_and_boundary() {
    let device = common::validating_device();
    let n = 48;
    for boundary in [Boundary::Reflective, Boundary::Clamped] {
        for integrator in Integrator::ALL {
            // Euler is unstable at any r: a short run at a small r keeps it comparable.
            let (r, steps) = if integrator == Integrator::Euler { (0.05, 20) } else { (0.6, 60) };
            let args = StepArgs { dt: r, k: 1.0, damping: 0.3, jacobi_iterations: 12 };
            let mut cpu = start(n, integrator, args.dt);
            cpu.boundary = boundary;
            let mut gpu = lattice(&device, n as u32, integrator, boundary);
            gpu.upload(&device, &to_f32(&cpu.z), &to_f32(&cpu.w)).unwrap();
            for _ in 0..steps {
                cpu.step(&args);
            }
            gpu.step(&device, &args, steps).unwrap();
            let (z, w) = read_finite(&device, &gpu, integrator.axis_value());
            let ez = relative_max_error(&to_f64(&z), &cpu.z);
            let ew = relative_max_error(&to_f64(&w), &cpu.w);
            assert!(ez < 2e-5 && ew < 1e-4, "{integrator}/{boundary:?}: height error {ez:e}, second channel {ew:e}");
        }
    }
    common::finish(device);
}

#[test]
fn energy_is_bounded_just_below_the_limit_and_grows_just_above_on_the_gpu() {
    let device = common::validating_device();
    let limit = std::f64::consts::FRAC_1_SQRT_2;
    let n = 24usize;
    // The energy leapfrog conserves (a norm of the state below the limit), and the peak height.
    let run = |r: f64, steps: u32| {
        let mut sim = lattice(&device, n as u32, Integrator::SymplecticEuler, Boundary::Clamped);
        // Alternating signs: the fastest lattice mode, the first to go unstable.
        let z: Vec<f32> = (0..n * n).map(|i| if (i % n + i / n) % 2 == 0 { 0.01 } else { -0.01 }).collect();
        sim.upload(&device, &z, &vec![0.0; n * n]).unwrap();
        let args = StepArgs { dt: r, k: 1.0, damping: 0.0, jacobi_iterations: 0 };
        let mut cpu = ReferenceLattice::new(n, n, Boundary::Clamped, Integrator::SymplecticEuler);
        cpu.z = to_f64(&z);
        let start = cpu.conserved_energy(args.dt, args.k);
        let (mut drift, mut peak) = (0.0f64, 0.0f32);
        for _ in 0..10 {
            sim.step(&device, &args, steps / 10).unwrap();
            let (z, v) = sim.read(&device).unwrap();
            peak = z.iter().fold(peak, |m, v| if v.is_finite() { m.max(v.abs()) } else { f32::INFINITY });
            (cpu.z, cpu.w) = (to_f64(&z), to_f64(&v));
            drift = drift.max((cpu.conserved_energy(args.dt, args.k) / start - 1.0).abs());
        }
        (drift, peak / 0.01)
    };
    let (drift, _) = run(0.98 * limit, 2000);
    assert!(drift < 1e-3, "below the limit the energy drifts by {drift:e} in f32");
    let (_, peak) = run(1.02 * limit, 2000);
    assert!(peak.is_nan() || peak >= 1e3, "growth above the limit: peak only {peak}× the start");
    common::finish(device);
}

#[test]
fn crank_nicolson_stays_bounded_at_r_five() {
    let device = common::validating_device();
    let n = 32usize;
    // One substep at r = 5 needs 118 sweeps to leave 1% of the solve's error; 24 would be
    // substepped (or refused).
    let request =
        StepRequest { jacobi_iterations: 120, ..StepRequest::new(Integrator::CrankNicolson, 5.0, 1.0, 1.0, 0.0) };
    let mut sim = lattice(&device, n as u32, Integrator::CrankNicolson, Boundary::Reflective);
    let cpu = start(n, Integrator::CrankNicolson, 1.0);
    let z = to_f32(&cpu.z);
    sim.upload(&device, &z, &vec![0.0; n * n]).unwrap();
    let initial = z.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    for _ in 0..40 {
        let plan = sim.advance(&device, &request).unwrap();
        assert_eq!(plan.r, 5.0);
        assert!(plan.growth <= 1.0 + 1e-12 && plan.residual <= 1e-2, "{plan:?}");
    }
    let (z, _) = read_finite(&device, &sim, "crank_nicolson at r = 5");
    let peak = z.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    assert!(peak < 3.0 * initial, "r = 5: peak {peak} from {initial}");
    common::finish(device);
}

#[test]
fn stiff_damping_decays_monotonically_without_sign_flips() {
    let device = common::validating_device();
    let n = 32usize;
    for integrator in [Integrator::SymplecticEuler, Integrator::Leapfrog, Integrator::CrankNicolson] {
        // damping · dt = 200 ≫ 1.
        let request = StepRequest::new(integrator, 0.5, 1.0, 1.0, 200.0);
        let mut sim = lattice(&device, n as u32, integrator, Boundary::Reflective);
        let z: Vec<f32> = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32 - 16.0, (i / n) as f32 - 16.0);
                (-(x * x + y * y) / 8.0).exp()
            })
            .collect();
        let w = if integrator.stores_previous_height() { z.clone() } else { vec![0.0; n * n] };
        sim.upload(&device, &z, &w).unwrap();
        let centre = n / 2 * n + n / 2;
        let mut previous = z[centre];
        for frame in 0..30 {
            sim.advance(&device, &request).unwrap();
            let (z, _) = read_finite(&device, &sim, integrator.axis_value());
            assert!(z[centre] <= previous + 1e-7, "{integrator} frame {frame}: centre {previous} → {}", z[centre]);
            let lowest = z.iter().fold(f32::MAX, |m, &v| m.min(v));
            assert!(lowest >= -1e-6, "{integrator} frame {frame}: a sign flip to {lowest}");
            previous = z[centre];
        }
        assert!(previous > 0.0, "{integrator}: decayed to {previous}");
    }
    common::finish(device);
}

#[test]
fn extreme_seeding_stays_finite() {
    let device = common::validating_device();
    let n = 64u32;
    for integrator in [Integrator::Leapfrog, Integrator::CrankNicolson] {
        let mut sim = lattice(&device, n, integrator, Boundary::Reflective);
        let shape = SplatShape::default();
        let huge = [
            Drop { x: 32.0, y: 32.0, mass: 1.0e30, radius: 8.0 },
            Drop { x: 10.0, y: 10.0, mass: -f32::MAX, radius: f32::INFINITY },
            Drop { x: f32::NAN, y: 3.0, mass: 1.0, radius: 4.0 },
            Drop { x: 5.0, y: 5.0, mass: f32::NAN, radius: 4.0 },
        ];
        let border: Vec<Drop> = [(0.0, 0.0), (63.99, 0.0), (0.0, 63.99), (63.99, 63.99), (32.0, 0.0), (-3.0, 70.0)]
            .iter()
            .map(|&(x, y)| Drop { x, y, mass: 5.0, radius: 6.0 })
            .collect();
        let every: Vec<Drop> =
            (0..n * n).map(|i| Drop { x: (i % n) as f32, y: (i / n) as f32, mass: 1.0, radius: 3.0 }).collect();
        for drops in [&huge[..], &border, &every] {
            sim.seed(&device, drops, shape).unwrap();
            read_finite(&device, &sim, "after seeding");
            sim.advance(&device, &StepRequest::new(integrator, 1.0, 1.0, 0.5, 0.5)).unwrap();
            read_finite(&device, &sim, "after stepping");
        }
        sim.compute_normals(&device, 1.0e9).unwrap();
        let normals = sim.read_normals(&device).unwrap();
        // n.z >= 0 always: a normal map never points into the surface.
        assert!(normals.chunks_exact(4).all(|t| t[2] >= 127), "{integrator}: a normal points down");
    }
    common::finish(device);
}

#[test]
fn seeding_matches_the_splat_and_normals_of_a_flat_lattice_are_up() {
    let device = common::validating_device();
    let n = 32u32;
    let mut sim = lattice(&device, n, Integrator::SymplecticEuler, Boundary::Reflective);
    sim.compute_normals(&device, 1.0).unwrap();
    let flat = sim.read_normals(&device).unwrap();
    assert!(flat.chunks_exact(4).all(|t| t[0] == 128 && t[1] == 128 && t[2] == 255), "flat normals");
    let drops = RainSeeder::new(3).drops(20, n, n);
    let shape = SplatShape::default();
    sim.seed(&device, &drops, shape).unwrap();
    let (z, _) = read_finite(&device, &sim, "seeded");
    let expected: Vec<f64> = (0..(n * n) as usize)
        .map(|i| {
            let (x, y) = ((i % n as usize) as f64, (i / n as usize) as f64);
            drops
                .iter()
                .map(|d| {
                    let dist = ((x - f64::from(d.x)).powi(2) + (y - f64::from(d.y)).powi(2)).sqrt();
                    downpour_studies::water::seeding::splat(dist, f64::from(d.mass), f64::from(d.radius), shape)
                })
                .sum()
        })
        .collect();
    let error = relative_max_error(&to_f64(&z), &expected);
    assert!(error < 1e-5, "splat error {error:e}");
    common::finish(device);
}

#[test]
fn a_zero_time_step_changes_nothing() {
    let device = common::validating_device();
    let n = 16usize;
    for integrator in Integrator::ALL {
        let cpu = start(n, integrator, 0.4);
        let mut sim = lattice(&device, n as u32, integrator, Boundary::Clamped);
        let (z, w) = (to_f32(&cpu.z), to_f32(&cpu.w));
        sim.upload(&device, &z, &w).unwrap();
        sim.step(&device, &StepArgs { dt: 0.0, k: 1.0, damping: 3.0, jacobi_iterations: 5 }, 3).unwrap();
        let plan = sim
            .advance(
                &device,
                &StepRequest { allow_unstable_euler: true, ..StepRequest::new(integrator, 1.0, 1.0, 0.0, 3.0) },
            )
            .unwrap();
        assert_eq!(plan.substeps, 0);
        let (z2, w2) = read_finite(&device, &sim, integrator.axis_value());
        assert_eq!((z2, w2), (z, w), "{integrator}");
    }
    common::finish(device);
}

#[test]
fn unstable_requests_are_refused_before_anything_runs() {
    let device = common::validating_device();
    let n = 16usize;
    let mut sim = lattice(&device, n as u32, Integrator::Euler, Boundary::Reflective);
    let err = sim.advance(&device, &StepRequest::new(Integrator::Euler, 1.0, 1.0, 0.1, 0.0)).unwrap_err();
    assert!(matches!(err, WaterError::Stability(StabilityError::EulerRefused { .. })), "{err}");
    assert!(err.to_string().contains("r = c·dt/dx = 0.1000"), "{err}");
    let mut sim = lattice(&device, n as u32, Integrator::Leapfrog, Boundary::Reflective);
    let err = sim
        .advance(
            &device,
            &StepRequest { max_substeps: 4, ..StepRequest::new(Integrator::Leapfrog, 10.0, 1.0, 1.0, 0.0) },
        )
        .unwrap_err();
    assert!(err.to_string().contains("limit 0.7071"), "{err}");
    let plan = sim.advance(&device, &StepRequest::new(Integrator::Leapfrog, 2.0, 1.0, 1.0, 0.0)).unwrap();
    assert_eq!(plan.substeps, 4);
    read_finite(&device, &sim, "after the planned step");
    common::finish(device);
}

#[test]
fn the_reports_toyshop_lattice_is_the_scenes() {
    // The accuracy report's damped rows and dispersion table stand for the corner's [water].
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/toyshop/scene.toml");
    let scene = downpour_dsl::scene_parse::load_scene(&path).unwrap();
    let water = scene.water.clone().unwrap();
    let [speed, spacing, damping, rate] = downpour_studies::water::report::TOYSHOP_WATER;
    assert_eq!(water.wave_speed, speed as f32);
    assert_eq!(water.spacing, spacing as f32);
    assert_eq!(water.damping, damping as f32);
    assert_eq!(scene.rate, rate as f32);
    assert_eq!(water.integrator, Integrator::Leapfrog);
}
