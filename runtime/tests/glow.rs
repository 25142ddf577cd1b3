//! The misty glow in the ToyShop frame (chapter section 3.4, Figure 12). The lamps' bulbs, the lit
//! shop window and the taxi's lights are emissive (`emissive_light`) and write glow into the HDR
//! target's alpha; the Kawase glow turns that into halos. The committed scene is rendered at
//! 320×180 on the validating device with `[effects.glow]` and without it, and the difference of
//! the two frames is measured in 8-bit luma levels (Rec. 709 weights on the sRGB values, what a
//! viewer sees):
//!
//! * around each lamp bulb in view, beyond the bulb's own pixels, the frame is brighter by a
//!   visible amount, and the halo is centred on the bulb: far brighter 3–8 px from it than
//!   20–28 px from it. Only the upper half of the ring is used: the lamps are the highest lights
//!   of the street, and below a bulb the shop window's own halo would mix in;
//! * far from every emissive object (beyond the reach of the blur) the frame does not change;
//! * the halo is smooth. Its radial profile (the ring's mean at each whole radius) never rises
//!   away from the bulb and its faint tail falls without steps, where banding would show as
//!   hard rings; and its gradients are the same whichever way a pixel pair lies on the
//!   quarter-size grid the glow is blurred on, where blocks (or the creases of bilinear
//!   upsampling) would put them at one phase of the grid. Each measure is also applied to a
//!   blocky and a banded copy of the same halo, which it must reject, so it is known to be able
//!   to fail.

mod common;
mod support;

use std::collections::HashSet;
use std::path::Path;
use std::sync::Arc;

use downpour_dsl::build::{build_scene_pack, BuildOptions, LibraryPaths};
use downpour_dsl::pack::Pack;
use downpour_dsl::scene::{Scene, SceneObject};
use downpour_runtime::frame_data::View;
use downpour_runtime::math::{Mat4, Vec3};
use downpour_runtime::render::{render_on, RenderOptions};
use downpour_runtime::vulkan::Rgba8Image;

const SIZE: [u32; 2] = [320, 180];
/// The material of everything that glows, and the mesh of a lamp's bulb.
const EMISSIVE: &str = "emissive_light";
const BULB_MESH: &str = "lamp_bulb.obj";
/// Pixels this bright without glow are a light's own pixels, not its halo.
const OWN_PIXEL_LUMA: f64 = 170.0;
/// Beyond this distance from an emissive object's screen box the blur cannot reach: 2 px of
/// downsample, 10 quarter-size texels of the four Kawase passes, 2 texels of the upsampling.
const HALO_REACH_PX: f64 = 64.0;

/// A luma image in 8-bit levels.
struct Field {
    width: usize,
    height: usize,
    values: Vec<f64>,
}

impl Field {
    fn luma(image: &Rgba8Image) -> Self {
        let values = image
            .pixels
            .chunks_exact(4)
            .map(|p| 0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2]))
            .collect();
        Self { width: image.width as usize, height: image.height as usize, values }
    }

    fn at(&self, x: usize, y: usize) -> f64 {
        self.values[y * self.width + x]
    }

    fn minus(&self, other: &Field) -> Field {
        let values = self.values.iter().zip(&other.values).map(|(a, b)| a - b).collect();
        Field { width: self.width, height: self.height, values }
    }

    fn map(&self, f: impl Fn(usize, usize) -> f64) -> Field {
        let values =
            (0..self.height).flat_map(|y| (0..self.width).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
        Field { width: self.width, height: self.height, values }
    }
}

/// Where an object's mesh lands on screen: its screen-space box, or `None` when it lies wholly
/// behind the near plane. An object that straddles the near plane covers the whole screen.
fn screen_box(scene: &Scene, object: &SceneObject, view: &View) -> Option<[f64; 4]> {
    let text = std::fs::read_to_string(scene.root.join(&object.mesh)).expect("read the mesh");
    let model = Mat4::model(object.position, object.rotation, object.scale);
    let (mut in_front, mut behind) = (Vec::new(), 0);
    for line in text.lines().filter(|l| l.starts_with("v ")) {
        let v: Vec<f32> = line[2..].split_whitespace().map(|t| t.parse().expect("a vertex coordinate")).collect();
        let world = model.transform_point(Vec3::new(v[0], v[1], v[2]));
        let eye = view.view.transform_point(world);
        if -eye.0[2] <= 0.1 {
            behind += 1;
            continue;
        }
        let ndc = view.proj.transform_point(eye);
        in_front.push([
            (f64::from(ndc.0[0]) + 1.0) * 0.5 * f64::from(SIZE[0]),
            (f64::from(ndc.0[1]) + 1.0) * 0.5 * f64::from(SIZE[1]),
        ]);
    }
    match (in_front.is_empty(), behind) {
        (true, _) => None,
        (false, 0) => Some(in_front.iter().fold([f64::MAX, f64::MAX, f64::MIN, f64::MIN], |b, p| {
            [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])]
        })),
        (false, _) => Some([f64::MIN, f64::MIN, f64::MAX, f64::MAX]),
    }
}

fn distance_to_box(x: f64, y: f64, b: &[f64; 4]) -> f64 {
    let dx = (b[0] - x).max(x - b[2]).max(0.0);
    let dy = (b[1] - y).max(y - b[3]).max(0.0);
    dx.hypot(dy)
}

/// The ring of pixels around one bulb's centre; `plain` is the frame without glow, which tells
/// the light's own pixels.
struct Ring<'a> {
    plain: &'a Field,
    centre: [f64; 2],
}

impl Ring<'_> {
    /// Pixels between `inner` and `outer` px from the bulb that are not a light's own: the upper
    /// half ring, or with `all_round` the whole ring.
    fn pixels(&self, inner: f64, outer: f64, all_round: bool) -> impl Iterator<Item = (usize, usize)> + '_ {
        let [cx, cy] = self.centre;
        let (width, height) = (self.plain.width, self.plain.height);
        (0..height).flat_map(move |y| {
            (0..width)
                .filter(move |&x| {
                    // Pixel centres lie at half-integer screen coordinates.
                    let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                    let r = dx.hypot(dy);
                    (all_round || dy <= 0.5) && r >= inner && r < outer && self.plain.at(x, y) < OWN_PIXEL_LUMA
                })
                .map(move |x| (x, y))
        })
    }

    /// The mean of `field` over the upper half ring between `inner` and `outer` px.
    fn mean(&self, field: &Field, inner: f64, outer: f64) -> f64 {
        let (sum, n) = self.pixels(inner, outer, false).fold((0.0, 0), |(s, n), (x, y)| (s + field.at(x, y), n + 1));
        assert!(n > 0, "no pixels between {inner} and {outer} px of the bulb at {:?}", self.centre);
        sum / f64::from(n)
    }

    /// The mean of `field` over the upper half ring at each whole radius in `radii`.
    fn profile(&self, field: &Field, radii: std::ops::Range<u32>) -> Vec<(u32, f64)> {
        radii.map(|r| (r, self.mean(field, f64::from(r), f64::from(r + 1)))).collect()
    }

    /// The mean |difference| of neighbouring pixels of `field` within 3–20 px of the bulb, by
    /// the phase (x or y of the pair's second pixel, mod 4) of the quarter-size grid: the largest
    /// phase over the mean of the other three. About 1 for a smooth halo; blocks put their steps
    /// at the texel edges (phase 0), bilinear upsampling its creases at the texel centres (2).
    fn grid_preference(&self, field: &Field) -> f64 {
        let near: HashSet<(usize, usize)> = self.pixels(3.0, 20.0, true).collect();
        let mut phases = [(0.0, 0u32); 4];
        for &(x, y) in &near {
            for (nx, ny, phase) in [(x + 1, y, (x + 1) % 4), (x, y + 1, (y + 1) % 4)] {
                if near.contains(&(nx, ny)) {
                    phases[phase].0 += (field.at(nx, ny) - field.at(x, y)).abs();
                    phases[phase].1 += 1;
                }
            }
        }
        let means = phases.map(|(sum, n)| sum / f64::from(n.max(1)));
        let top = (0..4).max_by(|&a, &b| means[a].total_cmp(&means[b])).unwrap_or(0);
        let others = (0..4).filter(|&k| k != top).map(|k| means[k]).sum::<f64>() / 3.0;
        means[top] / others.max(1e-9)
    }
}

/// Radial profiles that rise away from the bulb by more than noise, or whose tail (where the
/// halo adds at most 10 levels) falls by more than 3 levels between neighbouring radii, as a
/// hard ring of a banded halo does; the first offending radius.
fn profile_fault(profile: &[(u32, f64)]) -> Option<String> {
    for pair in profile.windows(2) {
        let [(r0, p0), (r1, p1)] = [pair[0], pair[1]];
        if p1 > p0 + 1.0 {
            return Some(format!("the halo rises from {p0:.1} at {r0} px to {p1:.1} at {r1} px"));
        }
        if p0 <= 10.0 && p0 - p1 > 3.0 {
            return Some(format!("the tail steps from {p0:.1} at {r0} px to {p1:.1} at {r1} px"));
        }
    }
    None
}

/// `diff` averaged over the 4×4 blocks of the quarter-size grid: what a glow buffer drawn
/// without filtering looks like.
fn blocky(diff: &Field) -> Field {
    diff.map(|x, y| {
        let (bx, by) = (x / 4 * 4, y / 4 * 4);
        let cells: Vec<f64> = (by..(by + 4).min(diff.height))
            .flat_map(|yy| (bx..(bx + 4).min(diff.width)).map(move |xx| (xx, yy)))
            .map(|(xx, yy)| diff.at(xx, yy))
            .collect();
        cells.iter().sum::<f64>() / cells.len() as f64
    })
}

/// A halo with the measured radial profile, exactly round and in bands 8 levels deep: what a
/// glow rounded to a coarse step draws (one step of the 10-bit target is 15 levels near black).
fn banded(profile: &[(u32, f64)], centre: [f64; 2], like: &Field) -> Field {
    like.map(|x, y| {
        let r = (x as f64 + 0.5 - centre[0]).hypot(y as f64 + 0.5 - centre[1]);
        let above = profile.iter().position(|(pr, _)| f64::from(*pr) > r).unwrap_or(profile.len() - 1).max(1);
        let ((r0, p0), (r1, p1)) = (profile[above - 1], profile[above]);
        let t = ((r - f64::from(r0)) / f64::from(r1 - r0)).clamp(0.0, 1.0);
        ((p0 + (p1 - p0) * t) / 8.0).floor() * 8.0
    })
}

fn scene_pack(dir: &Path, scene: &Scene) -> Arc<Pack> {
    let root = support::repo_root();
    let options = BuildOptions {
        out: dir.join("toyshop.pack"),
        cache: Some(root.join("target/downpour-test-cache")),
        jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
        pack_budget: 1000,
        progress: &|_, _| {},
    };
    build_scene_pack(&LibraryPaths::in_repository(&root).with_scene(scene), scene, &options)
        .unwrap_or_else(|d| panic!("{}", d.render()));
    Arc::new(Pack::read(&options.out).expect("read the pack back"))
}

fn first_frame(pack: &Arc<Pack>, scene: &Scene) -> Rgba8Image {
    let device = common::validating_device();
    let options = RenderOptions {
        frames: Some(1),
        size: Some(SIZE),
        keep_frames: true,
        // Texture defaults the materials name (the rainfall, the splash flipbook).
        texture_dirs: vec![support::repo_root().join("materials")],
        ..RenderOptions::default()
    };
    let out = render_on(&device, scene, Arc::clone(pack), &options).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    assert_eq!(out.report.validation_messages, 0);
    common::finish(device);
    out.frames.into_iter().next().expect("one frame")
}

#[test]
fn the_lamps_glow_with_smooth_halos_and_nothing_else_changes() {
    let path = support::repo_root().join("scenes/toyshop/scene.toml");
    let mut scene = downpour_dsl::scene_parse::load_scene(&path).unwrap_or_else(|d| panic!("{}", d.render()));
    assert!(scene.enables("glow"), "the ToyShop frame has its glow on");
    // The rain (drops, splashes, composite layers, halos on the taxi, the rain in the light
    // cones) and the cones' fog add light and glow all over the frame and move from frame to
    // frame: the glow is measured on the corner without them.
    scene.effects.retain(|e| e.name != "rain" && e.name != "rain_composite");
    scene.objects.retain(|o| {
        !o.name.starts_with("light_cone") && !o.name.starts_with("taxi_halo") && !o.name.starts_with("taxi_splatter")
    });
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = scene_pack(dir.path(), &scene);
    let mut plain_scene = scene.clone();
    plain_scene.effects.retain(|e| e.name != "glow");
    let (with, without) = (Field::luma(&first_frame(&pack, &scene)), Field::luma(&first_frame(&pack, &plain_scene)));
    let diff = with.minus(&without);

    let view = View::of_camera(&scene.camera, 0.0, SIZE[0] as f32 / SIZE[1] as f32);
    let emitters: Vec<(&SceneObject, [f64; 4])> = scene
        .objects
        .iter()
        .filter(|o| o.material == EMISSIVE)
        .filter_map(|o| screen_box(&scene, o, &view).map(|b| (o, b)))
        .collect();
    let bulbs: Vec<(&str, [f64; 2])> = emitters
        .iter()
        .filter(|(o, _)| o.mesh.file_name().is_some_and(|n| n == BULB_MESH))
        .map(|(o, b)| (o.name.as_str(), [(b[0] + b[2]) * 0.5, (b[1] + b[3]) * 0.5]))
        .filter(|(_, [x, y])| (30.0..f64::from(SIZE[0]) - 30.0).contains(x) && (30.0..f64::from(SIZE[1])).contains(y))
        .collect();
    let on_screen: Vec<(&str, [f64; 4])> = emitters.iter().map(|(o, b)| (o.name.as_str(), *b)).collect();
    assert!(!bulbs.is_empty(), "no lamp bulb in view; emissive objects on screen: {on_screen:?}");

    for (name, centre) in &bulbs {
        let ring = Ring { plain: &without, centre: *centre };
        let near = ring.mean(&diff, 3.0, 8.0);
        let far = ring.mean(&diff, 20.0, 28.0);
        assert!(near >= 20.0, "{name}: the halo 3–8 px from the bulb adds {near:.1} levels; visible is 20");
        assert!(
            near >= 4.0 * far,
            "{name}: the halo is not centred on the bulb: {near:.1} levels near it, {far:.1} at 20–28 px"
        );

        let profile = ring.profile(&diff, 3..28);
        let shown: Vec<String> = profile.iter().map(|(r, p)| format!("{r}:{p:.1}")).collect();
        if let Some(fault) = profile_fault(&profile) {
            panic!("{name}: {fault}; profile {}", shown.join(" "));
        }
        let grid = ring.grid_preference(&diff);
        assert!(grid < 1.3, "{name}: the halo's gradients prefer one phase of the quarter-size grid by {grid:.2}");

        // The same measures reject a blocky and a banded copy of this halo.
        let blocks = ring.grid_preference(&blocky(&diff));
        assert!(blocks >= 1.3, "{name}: the grid measure misses blocks ({blocks:.2})");
        let bands = banded(&profile, *centre, &diff);
        let bands_profile = ring.profile(&bands, 3..28);
        assert!(profile_fault(&bands_profile).is_some(), "{name}: the profile measure misses bands");
    }

    // Beyond the blur's reach from every emissive object, the frame is the same, in light: the
    // half-float HDR target keeps the halos' faint tails (a thousandth of the display's white),
    // which the sRGB display spreads over a few codes near black.
    let linear = |v: f64| {
        let e = v / 255.0;
        255.0 * if e <= 0.04045 { e / 12.92 } else { ((e + 0.055) / 1.055).powf(2.4) }
    };
    let diff = Field {
        width: with.width,
        height: with.height,
        values: with.values.iter().zip(&without.values).map(|(a, b)| linear(*a) - linear(*b)).collect(),
    };
    let reach = |x: usize, y: usize| {
        emitters.iter().map(|(_, b)| distance_to_box(x as f64 + 0.5, y as f64 + 0.5, b)).fold(f64::MAX, f64::min)
    };
    let far: Vec<f64> = (0..diff.height)
        .flat_map(|y| (0..diff.width).map(move |x| (x, y)))
        .filter(|&(x, y)| reach(x, y) > HALO_REACH_PX)
        .map(|(x, y)| diff.at(x, y).abs())
        .collect();
    assert!(far.len() > diff.values.len() / 8, "only {} pixels lie beyond the halos' reach", far.len());
    let mean = far.iter().sum::<f64>() / far.len() as f64;
    let worst = far.iter().copied().fold(0.0, f64::max);
    assert!(
        mean < 0.05 && worst <= 2.0,
        "far from every light the glow changes the frame: mean {mean:.3}, worst {worst:.1} linear levels"
    );
}
