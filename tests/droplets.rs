//! The droplets on glass of issue 11, an effect of data files only (`materials/glass/`): the
//! committed test scene `scenes/glass` (one pane in front of a lit background) is built into a
//! scene pack and rendered tiny on lavapipe, reading the lattice (`droplet_cells`) and its
//! ledger (`droplet_ledger`) back after every frame. Water is conserved exactly over 10,000
//! steps (added = on the glass + drained + wiped); masses never go negative or non-finite with
//! no friction at all or with friction far above the drive; a vertical pane drains and a flat
//! one holds its water still; the wipers clear exactly the arc their blades sweep and leave every
//! other cell bit for bit as a run without wipers has it, and the cleared arc refills with rain;
//! two runs are identical; and the glass shows the drops: the pane's pixels change with the
//! droplets on, the rest of the frame does not.

mod common;

use std::sync::{Arc, OnceLock};

use common::repo;
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Scene, SceneValue};
use downpour_dsl::scene_parse::load_scene;
use downpour_runtime::render::{render, RenderOptions, RenderOutput};

/// Small: the lattice is what is measured, not the picture.
const SIZE: [u32; 2] = [32, 18];

fn glass_scene() -> Scene {
    load_scene(&repo().join("scenes/glass/scene.toml")).unwrap_or_else(|d| panic!("{d}"))
}

/// The scene with the droplets effect's parameters `params` set.
fn with(mut scene: Scene, params: &[(&str, SceneValue)]) -> Scene {
    let e = scene.effects.iter_mut().find(|e| e.name == "droplets").expect("the scene enables the droplets");
    for (name, value) in params {
        e.params.retain(|(p, _, _)| p != name);
        e.params.push(((*name).to_owned(), value.clone(), 0..0));
    }
    scene
}

fn pack() -> Arc<Pack> {
    static PACK: OnceLock<Arc<Pack>> = OnceLock::new();
    Arc::clone(PACK.get_or_init(|| Arc::new(common::scene_pack(&glass_scene()))))
}

fn run(scene: &Scene, frames: u32, size: [u32; 2]) -> RenderOutput {
    let options = RenderOptions {
        capture: vec!["droplet_cells".to_owned(), "droplet_ledger".to_owned()],
        ..common::render_options(frames, size)
    };
    render(scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}"))
}

/// One cell: mass (micrograms), speed, traversal, wetness.
fn cells(bytes: &[u8]) -> Vec<[f32; 4]> {
    bytes
        .chunks_exact(16)
        .map(|c| std::array::from_fn(|i| f32::from_le_bytes(c[4 * i..4 * i + 4].try_into().unwrap())))
        .collect()
}

/// Added, drained, wiped, steps.
fn ledger(bytes: &[u8]) -> [u64; 4] {
    std::array::from_fn(|i| u64::from(u32::from_le_bytes(bytes[4 * i..4 * i + 4].try_into().unwrap())))
}

fn int(n: i64) -> SceneValue {
    SceneValue::Int(n)
}

fn float(x: f64) -> SceneValue {
    SceneValue::Float(x)
}

/// Every cell sane, and the ledger balanced exactly, after every frame; the last frame's
/// (added, on the glass, drained, wiped, steps).
fn check_balance(out: &RenderOutput, what: &str) -> (u64, u64, u64, u64, u64) {
    let mut last = (0, 0, 0, 0, 0);
    for (f, (c, l)) in out.captures[0].iter().zip(&out.captures[1]).enumerate() {
        let mut on_glass = 0u64;
        for (i, [m, v, t, w]) in cells(c).into_iter().enumerate() {
            assert!(m.is_finite() && v.is_finite() && t.is_finite() && w.is_finite(), "{what}, frame {f}, cell {i}");
            assert!(m >= 0.0 && m.fract() == 0.0, "{what}, frame {f}, cell {i}: mass {m} is not a whole number >= 0");
            assert!(
                v >= 0.0 && (0.0..1.0).contains(&t) && (0.0..=1.0).contains(&w),
                "{what}, frame {f}, cell {i}: {v} {t} {w}"
            );
            on_glass += m as u64;
        }
        let [added, drained, wiped, steps] = ledger(l);
        assert_eq!(
            added,
            on_glass + drained + wiped,
            "{what}, frame {f}: added {added} µg, on the glass {on_glass}, drained {drained}, wiped {wiped}"
        );
        last = (added, on_glass, drained, wiped, steps);
    }
    last
}

#[test]
fn water_is_conserved_exactly_over_ten_thousand_steps() {
    // 64 steps a frame for 157 frames, heavy rain, wipers sweeping: every path of the water.
    let scene = with(
        glass_scene(),
        &[
            ("lattice", int(32)),
            ("substeps", int(64)),
            ("rain", float(2000.0)),
            ("wipers", int(2)),
            ("wiper_pivots", SceneValue::Numbers(vec![0.3, 0.9, 0.9, 0.9])),
        ],
    );
    let out = run(&scene, 157, SIZE);
    let (added, on_glass, drained, wiped, steps) = check_balance(&out, "heavy rain");
    assert_eq!(steps, 157 * 64);
    assert!(added > 1_000_000 && drained > 0 && wiped > 0 && on_glass > 0, "{added} {on_glass} {drained} {wiped}");
    eprintln!("10,048 steps: added {added} µg = {on_glass} on the glass + {drained} drained + {wiped} wiped");
}

#[test]
fn no_friction_and_stiff_friction_stay_finite_and_non_negative() {
    for (k, what) in [(0.0, "no friction"), (1.0e7, "k dt = 2e5")] {
        let scene = with(glass_scene(), &[("lattice", int(32)), ("friction_rate", float(k)), ("rain", float(3000.0))]);
        let out = run(&scene, 24, SIZE);
        check_balance(&out, what);
        let last = cells(out.captures[0].last().unwrap());
        let fastest = last.iter().map(|c| c[1]).fold(0.0f32, f32::max);
        if k == 0.0 {
            // Free acceleration for up to a second: well under g * 1 s, above a stiff run's.
            assert!(fastest > 0.5 && fastest <= 9.81, "{what}: fastest drop {fastest} m/s");
        } else {
            // Terminal speed is the drive over k: micrometres a second.
            assert!(fastest < 1e-5, "{what}: fastest drop {fastest} m/s");
        }
    }
}

#[test]
fn a_vertical_pane_drains_and_a_flat_one_holds_still() {
    let vertical = run(&with(glass_scene(), &[("lattice", int(32)), ("rain", float(3000.0))]), 48, SIZE);
    let (_, _, drained, _, _) = check_balance(&vertical, "vertical");
    assert!(drained > 0, "nothing left the bottom of a vertical pane in 2 s");
    let flat =
        run(&with(glass_scene(), &[("lattice", int(32)), ("rain", float(3000.0)), ("tilt", float(0.0))]), 48, SIZE);
    let (added, on_glass, drained, _, _) = check_balance(&flat, "flat");
    assert_eq!((drained, on_glass), (0, added), "water left a flat pane");
    for (f, c) in flat.captures[0].iter().enumerate() {
        assert!(cells(c).iter().all(|c| c[1] == 0.0), "frame {f}: water moves on a flat pane");
    }
}

/// Pane metres of cell (x, y) of an n-cell lattice over the 1.2 m x 0.9 m pane, y down.
fn centre(x: usize, y: usize, n: usize) -> (f64, f64) {
    ((x as f64 + 0.5) * 1.2 / n as f64, (y as f64 + 0.5) * 0.9 / n as f64)
}

#[test]
fn wipers_clear_exactly_the_swept_arc_and_it_refills() {
    // Nothing runs (friction no drop overcomes), so a cell's water is the rain it caught. One
    // blade, pivot at the bottom middle, reach 0.1-0.8 m, rest 10 degrees, sweeping 150 degrees
    // up and back in 2 s; 12 frames at 24 per second, 4 steps a frame: the blade turns from 10
    // to 10 + 150 * 0.5 / 1 = 85 degrees.
    let n = 48;
    let common = [
        ("lattice", int(n as i64)),
        ("substeps", int(4)),
        ("rain", float(6000.0)),
        ("static_mass", float(1.0e6)),
        ("wiper_pivots", SceneValue::Numbers(vec![0.6, 0.9, 0.0, 0.0])),
        ("wiper_reach", SceneValue::Numbers(vec![0.1, 0.8])),
        ("wiper_rest", float(10.0)),
        ("wiper_sweep", float(150.0)),
        ("wiper_period", float(2.0)),
        ("wiper_width", float(2.0)),
    ];
    let frames = 12;
    let mut with_wiper: Vec<(&str, SceneValue)> = common.to_vec();
    with_wiper.push(("wipers", int(1)));
    let wiped = run(&with(glass_scene(), &with_wiper), frames, SIZE);
    let dry = run(&with(glass_scene(), &common), frames, SIZE);
    check_balance(&wiped, "wiped");
    let a = cells(wiped.captures[0].last().unwrap());
    let b = cells(dry.captures[0].last().unwrap());

    // The blade's angle over the run, as droplet_wiper_angle has it: 10 degrees at t = 0 up to
    // 85 at t = 0.5 s; it sweeps [10 - 2, 85 + 2] degrees, and in the last step alone
    // [10 + 150 * (0.5 - 1/96) / 1, 85] +- 2.
    let last_low = 10.0 + 150.0 * (0.5 - 1.0 / 96.0);
    let (mut inside, mut outside, mut refilled, mut swept_before) = (0, 0, 0, 0);
    for y in 0..n {
        for x in 0..n {
            let (px, py) = centre(x, y, n);
            let (dx, dy) = (px - 0.6, py - 0.9);
            let r = dx.hypot(dy);
            let angle = (-dy).atan2(dx).to_degrees();
            // Cells within a margin of the arc's edges (f32 against f64 there) are not judged.
            let near_edge = (r - 0.1).abs() < 0.005
                || (r - 0.8).abs() < 0.005
                || (angle - 8.0).abs() < 0.3
                || (angle - 87.0).abs() < 0.3
                || (angle - (last_low - 2.0)).abs() < 0.3;
            if near_edge {
                continue;
            }
            let (ma, mb) = (a[y * n + x][0], b[y * n + x][0]);
            let in_reach = (0.1..=0.8).contains(&r);
            if in_reach && (last_low - 2.0..=87.0).contains(&angle) {
                assert_eq!(ma, 0.0, "cell ({x}, {y}) under the blade in the last step holds {ma} µg");
                inside += 1;
            } else if in_reach && (8.0..=87.0).contains(&angle) {
                // Swept earlier: what rain fell on it since, never more than the dry run's.
                assert!(ma <= mb, "cell ({x}, {y}) swept earlier holds {ma} µg, more than the {mb} of no wipers");
                swept_before += 1;
                refilled += usize::from(ma > 0.0);
            } else {
                assert_eq!(ma, mb, "cell ({x}, {y}) outside the swept arc differs from the run without wipers");
                outside += 1;
            }
        }
    }
    assert!(inside > 10 && outside > 500 && swept_before > 100, "{inside} {outside} {swept_before}");
    assert!(refilled * 4 > swept_before, "only {refilled} of {swept_before} swept cells caught rain again");
    eprintln!(
        "wiper: {inside} cells under the blade, {swept_before} swept before ({refilled} refilled), {outside} outside"
    );
}

/// The frames of `scene` at `size`, with and without the droplets effect.
fn wet_and_dry(
    scene: &Scene,
    frames: u32,
    size: [u32; 2],
) -> (RenderOutput, Vec<downpour_runtime::vulkan::Rgba8Image>) {
    let wet = run(scene, frames, size);
    let mut dry = scene.clone();
    dry.effects.retain(|e| e.name != "droplets");
    let options = common::render_options(frames, size);
    (wet, render(&dry, pack(), &options).unwrap_or_else(|e| panic!("render: {e}")).frames)
}

/// Whether pixel (px, py) is well inside the pane's image, and whether it is well outside it.
fn on_pane(scene: &Scene, size: [u32; 2], px: usize, py: usize) -> (bool, bool) {
    let (sx, sy) = common::project(scene, [0.6, 1.4, 0.0], size[0], size[1]);
    let (ex, ey) = common::project(scene, [-0.6, 0.5, 0.0], size[0], size[1]);
    let (x0, x1, y0, y1) = (sx.min(ex), sx.max(ex), sy.min(ey), sy.max(ey));
    let (x, y) = (px as f64 + 0.5, py as f64 + 0.5);
    (
        x > x0 + 1.0 && x < x1 - 1.0 && y > y0 + 1.0 && y < y1 - 1.0,
        x < x0 - 1.0 || x > x1 + 1.0 || y < y0 - 1.0 || y > y1 + 1.0,
    )
}

/// The largest channel difference of pixel `i` (an index into the RGBA bytes).
fn difference(a: &[u8], b: &[u8], i: usize) -> u32 {
    (0..3).map(|c| u32::from(a[i + c].abs_diff(b[i + c]))).max().unwrap_or(0)
}

#[test]
fn two_runs_are_identical_and_the_glass_shows_the_drops() {
    // Without the toys, whose shadows the drops darken (the next test), only the pane changes.
    let mut scene = with(glass_scene(), &[("rain", float(1500.0))]);
    scene.objects.retain(|o| o.name != "toys");
    let size = [96, 54];
    let (first, dry) = wet_and_dry(&scene, 12, size);
    let second = run(&scene, 12, size);
    assert_eq!(first.captures, second.captures, "the lattice differs between two runs");
    for (f, (a, b)) in first.frames.iter().zip(&second.frames).enumerate() {
        assert!(a.pixels == b.pixels, "frame {f} differs between two runs");
    }
    let (wet, dry) = (first.frames.last().unwrap(), dry.last().unwrap());
    let (mut changed, mut inside, mut outside_changed) = (0, 0, 0);
    for py in 0..size[1] as usize {
        for px in 0..size[0] as usize {
            let d = difference(&wet.pixels, &dry.pixels, 4 * (py * size[0] as usize + px));
            match on_pane(&scene, size, px, py) {
                (true, _) => {
                    inside += 1;
                    changed += usize::from(d > 4);
                }
                (_, true) => outside_changed += usize::from(d > 0),
                _ => {}
            }
        }
    }
    assert_eq!(outside_changed, 0, "the droplets changed pixels off the pane");
    assert!(changed * 20 > inside, "the droplets changed only {changed} of the pane's {inside} pixels");
}

/// The pane reflects the cube map of the environment effect (what is on the camera's side), and
/// a scene without glass makes no cube map.
#[test]
fn the_glass_reflects_the_environment_and_a_scene_without_glass_makes_none() {
    let scene = glass_scene();
    let size = [96, 54];
    let options = common::render_options(2, size);
    let with_env = render(&scene, pack(), &options).unwrap_or_else(|e| panic!("render: {e}")).frames;
    let mut without_env = scene.clone();
    without_env.effects.retain(|e| e.name != "environment");
    let without_env = render(&without_env, pack(), &options).unwrap_or_else(|e| panic!("render: {e}")).frames;
    let (a, b) = (with_env.last().unwrap(), without_env.last().unwrap());
    let (mut on, mut off) = (0, 0);
    for py in 0..size[1] as usize {
        for px in 0..size[0] as usize {
            let d = difference(&a.pixels, &b.pixels, 4 * (py * size[0] as usize + px));
            match on_pane(&scene, size, px, py) {
                (true, _) => on += usize::from(d > 0),
                (_, true) => off += usize::from(d > 0),
                _ => {}
            }
        }
    }
    assert_eq!(off, 0, "the environment changed pixels off the pane");
    // The bulb behind the camera shows in the pane.
    assert!(on > 10, "the environment changed only {on} of the pane's pixels");
    // Without the pane nothing samples the cube map: no pass draws it, no cube is made.
    let mut paneless = scene;
    paneless.objects.retain(|o| o.name != "pane");
    let library = downpour_dsl::build::load_library(&downpour_dsl::build::LibraryPaths::in_repository(&repo()))
        .unwrap_or_else(|d| panic!("{d}"));
    let frame = downpour_dsl::reach::resolve_frame(&paneless, &library).unwrap_or_else(|d| panic!("{d}"));
    assert!(frame.order.iter().all(|&p| !frame.passes[p].name.starts_with("environment.")), "a cube pass runs");
    assert!(
        !frame.resources.iter().enumerate().any(|(i, r)| r.name == "environment_map" && frame.live(i)),
        "the cube map is made"
    );
}

#[test]
fn the_drops_shadow_the_toys_behind_the_pane() {
    // Without the glass drawn, what the droplets change is the light on the toys behind it.
    let mut scene = with(glass_scene(), &[("rain", float(1500.0))]);
    scene.objects.retain(|o| o.name != "pane");
    let size = [96, 54];
    let (wet, dry) = wet_and_dry(&scene, 12, size);
    let (wet, dry) = (wet.frames.last().unwrap(), dry.last().unwrap());
    let (mut darker, mut brighter) = (0, 0);
    for i in (0..wet.pixels.len()).step_by(4) {
        let (a, b) = (
            u32::from(wet.pixels[i]) + u32::from(wet.pixels[i + 1]),
            u32::from(dry.pixels[i]) + u32::from(dry.pixels[i + 1]),
        );
        darker += usize::from(a + 4 < b);
        brighter += usize::from(a > b + 4);
    }
    assert!(darker > 8 && darker > brighter, "the drops darken {darker} pixels of the toys and brighten {brighter}");
}
