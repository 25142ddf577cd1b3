//! The ToyShop street corner and the small golden-test scenes, as generated meshes.
//!
//! World: metres, Y up, right-handed. The street runs along X; its crown is at z = 0, the
//! gutters at z = ±3.8, the curbs at z = ±4, the sidewalks reach the facades at z = ±7. The toy
//! shop is the north facade (z = 7, facing −z) with its window recess at x ∈ [−3, 3]. Objects
//! that repeat (street lamps, telephone poles) share one mesh, placed by the scene file. What
//! glows (the lamps' bulbs, the lit shop window, the taxi's head and tail lights) is a mesh of
//! its own, so the scene can give it an emissive material.

use std::io;
use std::path::{Path, PathBuf};

use crate::geometry::{add, cross, lathe, loft, normalize, scale, sub, Chart, Mesh, MeshBuilder, Vec3};

/// Every generated mesh, with its path relative to the `scenes/` folder.
pub fn all_meshes() -> Vec<(String, Mesh)> {
    let mut out: Vec<(String, Mesh)> =
        toyshop_meshes().into_iter().map(|m| (format!("toyshop/meshes/{}.obj", m.name), m)).collect();
    out.push(("glass/meshes/pane.obj".to_owned(), test_pane()));
    for scene in ["test_plane", "test_shadow", "test_lightning"] {
        out.push((format!("{scene}/meshes/plane.obj"), test_plane()));
        if scene != "test_plane" {
            out.push((format!("{scene}/meshes/box.obj"), test_box()));
        }
    }
    out
}

/// Write every generated mesh under `scenes`; returns the files written.
pub fn write_all(scenes: &Path) -> io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (rel, mesh) in all_meshes() {
        written.push(crate::write_generated(scenes.join(rel), mesh.to_obj())?);
    }
    Ok(written)
}

pub fn toyshop_meshes() -> Vec<Mesh> {
    vec![
        road(),
        sidewalk(1.0),
        sidewalk(-1.0),
        facade("facade_north", 1.0, (-3.0, 3.0), (0.6, 3.2), 0.5),
        facade("facade_south", -1.0, (-6.0, -4.6), (0.15, 2.4), 0.3),
        ledge(),
        grate(),
        toys(),
        street_lamp(),
        lamp_bulb(),
        shop_window(),
        shop_glass(),
        telephone_pole(),
        taxi(),
        taxi_windows(),
        taxi_wheels(),
        taxi_trim(),
        taxi_sign(),
        taxi_lights("taxi_headlights", 1.0),
        taxi_lights("taxi_taillights", -1.0),
        traffic_light(),
        traffic_lens("traffic_red", TRAFFIC_LENS_HEIGHTS[0]),
        traffic_lens("traffic_amber", TRAFFIC_LENS_HEIGHTS[1]),
        traffic_lens("traffic_green", TRAFFIC_LENS_HEIGHTS[2]),
        mailbox(),
        hydrant(),
        street_sign(),
        sign_post(),
        sign_plate(),
    ]
}

const STREET_HALF_LENGTH: f32 = 16.0;
const CURB_HEIGHT: f32 = 0.15;

/// The road: a cambered crown (6 cm high) falling to a gutter just inside each curb.
fn road() -> Mesh {
    let mut profile: Vec<Vec3> = vec![[0.0, -0.01, -4.0], [0.0, -0.025, -3.8]];
    for i in 0..=12 {
        let z = -3.6 + 7.2 * i as f32 / 12.0;
        profile.push([0.0, 0.06 * (1.0 - (z / 3.6).powi(2)), z]);
    }
    profile.extend([[0.0, -0.025, 3.8], [0.0, -0.01, 4.0]]);
    let mut b = MeshBuilder::default();
    for piece in 0..PIECES {
        let x = -STREET_HALF_LENGTH + piece as f32 * PIECE_LENGTH;
        let profile: Vec<Vec3> = profile.iter().map(|p| [x, p[1], p[2]]).collect();
        b.add(Chart::extrusion(&profile, [PIECE_LENGTH, 0.0, 0.0], 2));
    }
    b.finish("road")
}

/// Long strips are cut into this many pieces along the street, so their charts pack into a
/// square lightmap at a useful density (a 32 m × 8 m chart would leave most of it empty).
const PIECES: u32 = 4;
const PIECE_LENGTH: f32 = 2.0 * STREET_HALF_LENGTH / PIECES as f32;

/// A sidewalk slab with its curb face; `side` +1 north, −1 south.
fn sidewalk(side: f32) -> Mesh {
    let along = [PIECE_LENGTH, 0.0, 0.0];
    let mut b = MeshBuilder::default();
    for piece in 0..PIECES {
        let x = -STREET_HALF_LENGTH + piece as f32 * PIECE_LENGTH;
        let (curb, top) = if side > 0.0 {
            (
                Chart::extrusion(&[[x, -0.01, 4.0], [x, CURB_HEIGHT, 4.0]], along, 1),
                Chart::extrusion(&[[x, CURB_HEIGHT, 4.0], [x, CURB_HEIGHT, 7.0]], along, 2),
            )
        } else {
            (
                Chart::extrusion(&[[x, CURB_HEIGHT, -4.0], [x, -0.01, -4.0]], along, 1),
                Chart::extrusion(&[[x, CURB_HEIGHT, -7.0], [x, CURB_HEIGHT, -4.0]], along, 2),
            )
        };
        b.add(curb).add(top);
    }
    b.finish(if side > 0.0 { "sidewalk_north" } else { "sidewalk_south" })
}

/// A facade at z = 7·side facing the street, with a rectangular recess `depth` deep.
fn facade(name: &str, side: f32, xr: (f32, f32), yr: (f32, f32), depth: f32) -> Mesh {
    let (x0, x1) = (-STREET_HALF_LENGTH, STREET_HALF_LENGTH);
    let (y0, y1) = (CURB_HEIGHT, 9.0);
    let z = 7.0 * side;
    let zb = z + depth * side;
    // A wall rectangle in the plane at `zp` between x a..b and y c..d, facing −side·z; u runs
    // along the wall (left to right seen from the street) and v up it, on both sides, so the
    // detail textures' courses and streaks lie the same way on every wall.
    let wall = |a: f32, b: f32, c: f32, d: f32, zp: f32| {
        let cells = |l: f32| ((l / 2.0).ceil() as u32).max(1);
        if side > 0.0 {
            Chart::quad([b, c, zp], [a - b, 0.0, 0.0], [0.0, d - c, 0.0], cells(b - a), cells(d - c))
        } else {
            Chart::quad([a, c, zp], [b - a, 0.0, 0.0], [0.0, d - c, 0.0], cells(b - a), cells(d - c))
        }
    };
    let mut b = MeshBuilder::default();
    b.add(wall(x0, xr.0, y0, y1, z))
        .add(wall(xr.1, x1, y0, y1, z))
        .add(wall(xr.0, xr.1, yr.1, y1, z))
        .add(wall(xr.0, xr.1, yr.0, yr.1, zb));
    if yr.0 > y0 {
        b.add(wall(xr.0, xr.1, y0, yr.0, z));
    }
    // The recess: its floor, ceiling and two jambs, facing into the opening.
    let d = zb - z;
    b.add(Chart::quad([xr.0, yr.0, z], [xr.1 - xr.0, 0.0, 0.0], [0.0, 0.0, d], 3, 1).flipped_if(side > 0.0))
        .add(Chart::quad([xr.0, yr.1, z], [0.0, 0.0, d], [xr.1 - xr.0, 0.0, 0.0], 1, 3).flipped_if(side > 0.0))
        .add(Chart::quad([xr.0, yr.0, z], [0.0, 0.0, d], [0.0, yr.1 - yr.0, 0.0], 1, 2).flipped_if(side > 0.0))
        .add(Chart::quad([xr.1, yr.0, z], [0.0, yr.1 - yr.0, 0.0], [0.0, 0.0, d], 2, 1).flipped_if(side > 0.0));
    b.finish(name)
}

/// The granite sill under the toy-shop window.
fn ledge() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([-3.2, 0.5, 6.7], [3.2, 0.62, 7.05]));
    b.finish("ledge")
}

/// A storm-drain grate in the north gutter.
fn grate() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([5.0, -0.03, 3.6], [5.9, 0.012, 3.98]));
    b.finish("grate")
}

/// Toys in the shop window: blocks, a drum and a ball-ish column.
fn toys() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([-2.4, 0.62, 7.1], [-1.9, 1.12, 7.4]));
    b.add_all(Chart::cuboid([-1.7, 0.62, 7.15], [-1.35, 0.97, 7.45]));
    b.add_all(Chart::cuboid([-1.62, 0.97, 7.2], [-1.42, 1.17, 7.4]));
    b.add_all(closed_cylinder([0.6, 0.62, 7.25], 0.22, 0.3, 16));
    b.add_all(closed_cylinder([1.8, 0.62, 7.3], 0.12, 0.7, 12));
    b.finish("toys")
}

/// A street lamp at the origin: pole, an arm reaching +x and a conical shade under its end,
/// over the bulb. The shade's underside is at 3.95 m, the bulb's top, above the point where
/// the scene puts the lamp's light (3.90 m), so it hides none of the light below it.
fn street_lamp() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(closed_cylinder([0.0, 0.0, 0.0], 0.07, 4.3, 10));
    b.add_all(Chart::cuboid([0.0, 4.15, -0.04], [0.9, 4.23, 0.04]));
    let shade = [[0.0, 0.0], [0.26, 0.0], [0.28, 0.02], [0.1, 0.2], [0.04, 0.22], [0.0, 0.22]];
    b.add_all(lathe([0.85, 3.95, 0.0], UP, &shade, 16));
    b.finish("street_lamp")
}

/// The glass bowl under a street lamp's shade (placed like the lamp): a short closed cylinder
/// around the point where the scene puts the lamp's light (0.85, 3.90, 0) so the glow comes
/// from where the light does. Drawn with an emissive material
/// that casts no shadow, so it does not hide its own light from the baker or the shadow map.
fn lamp_bulb() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(closed_cylinder([0.85, 3.83, 0.0], 0.14, 0.12, 12));
    b.finish("lamp_bulb")
}

/// The lit interior seen through the toy-shop window: one panel 1 cm in front of the window
/// recess's back wall (z = 7.5), facing the street, with a 10 cm brick frame left around it.
/// The toys stand in front of it, so they show as silhouettes against the light.
fn shop_window() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add(Chart::quad([-2.9, 0.7, 7.49], [0.0, 2.4, 0.0], [5.8, 0.0, 0.0], 1, 3));
    b.finish("shop_window")
}

/// The toy shop's window pane: glass across the recess at z = 7.06, in front of the toys and
/// just behind the ledge's front, from the ledge's top to the recess's ceiling.
fn shop_glass() -> Mesh {
    pane("shop_glass", [3.0, 3.2, 7.06], [-6.0, 0.0, 0.0], [0.0, -2.58, 0.0])
}

/// The glass test scene's pane: 1.2 m by 0.9 m at z = 0, facing −z, its bottom 0.5 m up.
pub fn test_pane() -> Mesh {
    pane("pane", [0.6, 1.4, 0.0], [-1.2, 0.0, 0.0], [0.0, -0.9, 0.0])
}

/// A pane of glass from its top-left corner as seen from the side it faces, along `right` and
/// `down`: two triangles whose texture coordinates run 0..1 from that corner, u right and v
/// down (the droplet lattice's rows), with one metre per unit so that `uv0` is the same 0..1
/// (a pane has no lightmap of its own). It faces `down × right`.
fn pane(name: &str, top_left: Vec3, right: Vec3, down: Vec3) -> Mesh {
    let at = |u: f32, v: f32| std::array::from_fn(|k| top_left[k] + right[k] * u + down[k] * v);
    let n = crate::geometry::normalize(crate::geometry::cross(down, right));
    Mesh {
        name: name.to_owned(),
        positions: vec![at(0.0, 0.0), at(1.0, 0.0), at(1.0, 1.0), at(0.0, 1.0)],
        normals: vec![n; 4],
        uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        // Counter-clockwise seen from the side `n` points to.
        triangles: vec![[0, 2, 1], [0, 3, 2]],
        lightmap_size: 64,
        metres_per_uv: 1.0,
    }
}

/// A wooden telephone pole with a cross-arm.
fn telephone_pole() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(closed_cylinder([0.0, 0.0, 0.0], 0.14, 8.0, 12));
    b.add_all(Chart::cuboid([-0.08, 7.3, -0.9], [0.08, 7.45, 0.9]));
    b.finish("telephone_pole")
}

// The taxi, at the origin facing +x with its wheels on the ground (y = 0): a sedan of 4.84 m by
// 1.8 m, 1.48 m to its roof. Its parts are separate meshes so the scene gives each its
// material: the painted body (also the source of its rain halo fins and splatter shells), the
// windows, the wheels, the dark trim, the lit roof sign and the head and tail lights.

/// The taxi's wheels: tyre radius, metres; the wheels stand on y = 0.
pub const TAXI_WHEEL_RADIUS: f32 = 0.33;
/// The height of the taxi's roof, metres (its lit sign stands on it).
pub const TAXI_ROOF: f32 = 1.48;
/// The x of the taxi's rear and front axles, metres (a 2.85 m wheelbase).
pub const TAXI_AXLES: [f32; 2] = [-1.4, 1.45];
/// The height of the taxi's beltline, where the lower body ends and the windows begin.
pub const TAXI_BELTLINE: f32 = 0.96;
/// Half the taxi's width, metres.
const TAXI_HALF_WIDTH: f32 = 0.9;
/// The body's front (and, negated, its back) face, where the lights sit.
pub const TAXI_FRONT: f32 = 2.42;
/// Radius of the wheel arches around the axles.
const ARCH_RADIUS: f32 = 0.41;
/// The 45° shoulder between the lower body's sides and its top, metres.
const SHOULDER: f32 = 0.07;

/// `y` at `x` on the polyline through `keys` (sorted by x), held at its ends.
fn profile_at(keys: &[[f32; 2]], x: f32) -> f32 {
    let i = keys.iter().position(|k| k[0] >= x).unwrap_or(keys.len() - 1).max(1);
    let ([x0, y0], [x1, y1]) = (keys[i - 1], keys[i]);
    let t = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
    y0 + (y1 - y0) * t
}

/// The lower body's side view and plan: its top (bonnet, the flat under the cabin, the boot),
/// its underside (the sills, lifted at the bumpers) and its half-width (rounded in at the ends).
const BODY_TOP: [[f32; 2]; 8] = [
    [-2.42, 0.84],
    [-2.38, 0.89],
    [-2.3, 0.92],
    [-1.35, TAXI_BELTLINE],
    [1.05, TAXI_BELTLINE],
    [2.28, 0.85],
    [2.37, 0.81],
    [2.42, 0.74],
];
const BODY_BOTTOM: [[f32; 2]; 4] = [[-2.42, 0.32], [-2.25, 0.22], [2.25, 0.22], [2.42, 0.32]];
const BODY_HALF_WIDTH: [[f32; 2]; 8] = [
    [-2.42, 0.83],
    [-2.38, 0.87],
    [-2.3, 0.895],
    [-2.0, TAXI_HALF_WIDTH],
    [2.0, TAXI_HALF_WIDTH],
    [2.3, 0.895],
    [2.37, 0.87],
    [2.42, 0.83],
];

/// The greenhouse's rings from the beltline up: (height, rear x, front x, half-width, corner
/// cut). The windshield and rear window slope between the first two; the third rounds the
/// roof's edge.
const CABIN_RINGS: [[f32; 5]; 3] =
    [[TAXI_BELTLINE - 0.01, -1.3, 1.0, 0.8, 0.1], [1.43, -0.78, 0.3, 0.67, 0.08], [TAXI_ROOF, -0.7, 0.22, 0.62, 0.07]];

/// One ring of the greenhouse, counter-clockwise seen from above: front, right side (−z), back,
/// left side, with the corners cut at 45°.
fn cabin_ring([y, x0, x1, hw, d]: [f32; 5]) -> Vec<Vec3> {
    vec![
        [x1, y, hw - d],
        [x1, y, -(hw - d)],
        [x1 - d, y, -hw],
        [x0 + d, y, -hw],
        [x0, y, -(hw - d)],
        [x0, y, hw - d],
        [x0 + d, y, hw],
        [x1 - d, y, hw],
    ]
}

/// The taxi's painted body: the lower body lofted along its length through sections that
/// follow the side view (wheel arches cut into the sills), with a 45° shoulder, and the cabin
/// above it, narrowing from the beltline to the roof (tumblehome), lofted upwards.
fn taxi() -> Mesh {
    // The arches meet the sills this far below the axles' height (as an angle round them).
    let arch_lift = ((TAXI_WHEEL_RADIUS - BODY_BOTTOM[1][1]) / ARCH_RADIUS).asin();
    let mut stations: Vec<f32> = BODY_TOP.iter().chain(&BODY_BOTTOM).chain(&BODY_HALF_WIDTH).map(|k| k[0]).collect();
    for axle in TAXI_AXLES {
        for i in 0..=10 {
            let angle = std::f32::consts::PI + arch_lift - (std::f32::consts::PI + 2.0 * arch_lift) * i as f32 / 10.0;
            stations.push(axle + ARCH_RADIUS * angle.cos());
        }
    }
    stations.sort_by(f32::total_cmp);
    stations.dedup_by(|a, b| (*a - *b).abs() < 0.01);
    let bottom = |x: f32| {
        let sill = profile_at(&BODY_BOTTOM, x);
        TAXI_AXLES.iter().fold(sill, |y, &axle| {
            let dx = x - axle;
            if dx.abs() < ARCH_RADIUS {
                y.max(TAXI_WHEEL_RADIUS + (ARCH_RADIUS * ARCH_RADIUS - dx * dx).sqrt())
            } else {
                y
            }
        })
    };
    // Counter-clockwise seen from the front: the underside from left (+z) to right, up the
    // right side, over the shoulders and the top, down the left side.
    let rings: Vec<Vec<Vec3>> = stations
        .iter()
        .map(|&x| {
            let (yb, yt, w) = (bottom(x), profile_at(&BODY_TOP, x), profile_at(&BODY_HALF_WIDTH, x));
            let c = SHOULDER;
            vec![[x, yb, w], [x, yb, -w], [x, yt - c, -w], [x, yt, c - w], [x, yt, w - c], [x, yt - c, w]]
        })
        .collect();
    let mut b = MeshBuilder::default();
    b.add_all(loft(&rings));
    b.add_all(loft(&CABIN_RINGS.map(cabin_ring)));
    b.finish("taxi")
}

/// The taxi's windows: the windshield, the rear window and two side windows each side with a
/// pillar between them, flat panes 8 mm out from the cabin's faces between the beltline and
/// the roof's edge, inset from the corners (the pillars are the body's paint).
fn taxi_windows() -> Mesh {
    let (low, high) = (cabin_ring(CABIN_RINGS[0]), cabin_ring(CABIN_RINGS[1]));
    // (cabin face from corner k to k + 1, its span along the face, its span upwards).
    let panes: [(usize, [f32; 2], [f32; 2]); 6] = [
        (0, [0.03, 0.97], [0.1, 0.93]),
        (4, [0.05, 0.95], [0.12, 0.9]),
        (2, [0.05, 0.47], [0.12, 0.9]),
        (2, [0.53, 0.93], [0.12, 0.9]),
        (6, [0.07, 0.47], [0.12, 0.9]),
        (6, [0.53, 0.95], [0.12, 0.9]),
    ];
    let mut b = MeshBuilder::default();
    for (k, [s0, s1], [t0, t1]) in panes {
        let (a, bb) = (low[k], low[(k + 1) % 8]);
        let (d, c) = (high[k], high[(k + 1) % 8]);
        let n = normalize(cross(sub(c, a), sub(d, bb)));
        let at = |s: f32, t: f32| {
            let lower = add(a, scale(sub(bb, a), s));
            let upper = add(d, scale(sub(c, d), s));
            add(add(lower, scale(sub(upper, lower), t)), scale(n, 0.008))
        };
        b.add(Chart::polygon(&[at(s0, t0), at(s1, t0), at(s1, t1), at(s0, t1)]));
    }
    b.finish("taxi_windows")
}

/// The four wheels, each turned about its axle from a profile: the inner face, the tread
/// rounded into the sidewalls, and a hub set 1.5 cm into the outer face.
fn taxi_wheels() -> Mesh {
    let r = TAXI_WHEEL_RADIUS;
    let width = 0.22;
    let profile = [
        [0.0, 0.0],
        [r - 0.05, 0.0],
        [r, 0.04],
        [r, width - 0.04],
        [r - 0.04, width],
        [0.21, width],
        [0.21, width - 0.015],
        [0.0, width - 0.015],
    ];
    let mut b = MeshBuilder::default();
    for axle in TAXI_AXLES {
        for side in [1.0f32, -1.0] {
            let inner = [axle, r, side * (TAXI_HALF_WIDTH - 0.02 - width)];
            b.add_all(lathe(inner, [0.0, 0.0, side], &profile, 16));
        }
    }
    b.finish("taxi_wheels")
}

/// The dark trim: the bumpers, wrapped round the body's ends, the grille between the head
/// lights and the door mirrors.
fn taxi_trim() -> Mesh {
    let mut b = MeshBuilder::default();
    for end in [1.0f32, -1.0] {
        // A rounded bar across the car, counter-clockwise seen from +z; its ends turn back.
        let bar = |z: f32, back: f32| {
            let (x0, x1) = (TAXI_FRONT - 0.06, TAXI_FRONT + 0.08 - back);
            let (y0, y1, c) = (0.24, 0.44, 0.04);
            let ring = [[x0, y0], [x1 - c, y0], [x1, y0 + c], [x1, y1 - c], [x1 - c, y1], [x0, y1]];
            // Mirrored to the back, the ring keeps its winding by running backwards.
            let mut ring: Vec<Vec3> = ring.iter().map(|&[x, y]| [end * x, y, z]).collect();
            if end < 0.0 {
                ring.reverse();
            }
            ring
        };
        let w = TAXI_HALF_WIDTH - 0.02;
        b.add_all(loft(&[bar(-w, 0.05), bar(0.05 - w, 0.0), bar(w - 0.05, 0.0), bar(w, 0.05)]));
    }
    b.add_all(Chart::cuboid([TAXI_FRONT - 0.01, 0.48, -0.42], [TAXI_FRONT + 0.012, 0.64, 0.42]));
    for side in [1.0f32, -1.0] {
        let (z0, z1) = if side > 0.0 { (0.78, 0.98) } else { (-0.98, -0.78) };
        b.add_all(Chart::cuboid([0.78, 1.0, z0], [0.9, 1.12, z1]));
    }
    b.finish("taxi_trim")
}

/// The lit sign on the middle of the roof, across the car, sunk 1 cm into it.
fn taxi_sign() -> Mesh {
    let [y, x0, x1, ..] = CABIN_RINGS[2];
    let mid = (x0 + x1) * 0.5;
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([mid - 0.12, y - 0.01, -0.3], [mid + 0.12, y + 0.16, 0.3]));
    b.finish("taxi_sign")
}

/// The taxi's head lights (`side` +1) or tail lights (`side` −1): two thin boxes standing
/// 1.5 cm out of the body's front or back face, placed like the taxi.
fn taxi_lights(name: &str, side: f32) -> Mesh {
    let (y0, y1, z0, z1) = if side > 0.0 { (0.5, 0.62, 0.5, 0.76) } else { (0.56, 0.72, 0.54, 0.78) };
    let (x0, x1) = (TAXI_FRONT - 0.005, TAXI_FRONT + 0.015);
    let (x0, x1) = if side > 0.0 { (x0, x1) } else { (-x1, -x0) };
    let mut b = MeshBuilder::default();
    for flip in [1.0f32, -1.0] {
        let (za, zb) = if flip > 0.0 { (z0, z1) } else { (-z1, -z0) };
        b.add_all(Chart::cuboid([x0, y0, za], [x1, y1, zb]));
    }
    b.finish(name)
}

// The street furniture, each at the origin standing on y = 0 (the scene puts it on the
// sidewalk): a traffic light whose lenses face −x (the street's traffic coming from the west,
// and the camera), a mailbox, a fire hydrant and signs on poles.

/// Heights of the traffic light's red, amber and green lenses' centres, metres.
pub const TRAFFIC_LENS_HEIGHTS: [f32; 3] = [3.26, 2.92, 2.58];
/// The traffic light's housing front face (x), where the lenses sit.
const TRAFFIC_FACE: f32 = -0.14;

/// The traffic light: a pole on a flared foot, the housing of three lenses with a visor over
/// each, and the backboard behind it.
fn traffic_light() -> Mesh {
    let pole = [[0.0, 0.0], [0.13, 0.0], [0.13, 0.05], [0.08, 0.16], [0.065, 0.2], [0.065, 2.45], [0.0, 2.45]];
    let mut b = MeshBuilder::default();
    b.add_all(lathe([0.0; 3], UP, &pole, 12));
    b.add_all(Chart::cuboid([TRAFFIC_FACE, 2.4, -0.17], [0.14, 3.44, 0.17]));
    b.add_all(Chart::cuboid([0.14, 2.3, -0.27], [0.16, 3.54, 0.27]));
    for y in TRAFFIC_LENS_HEIGHTS {
        b.add_all(Chart::cuboid([TRAFFIC_FACE - 0.22, y + 0.13, -0.15], [TRAFFIC_FACE, y + 0.15, 0.15]));
        for z in [-0.15f32, 0.13] {
            b.add_all(Chart::cuboid([TRAFFIC_FACE - 0.16, y - 0.02, z], [TRAFFIC_FACE, y + 0.13, z + 0.02]));
        }
    }
    b.finish("traffic_light")
}

/// One lens of the traffic light, 2 mm proud of its housing: a shallow dome 24 cm across,
/// facing −x, its own mesh so the scene lights each on its own.
fn traffic_lens(name: &str, height: f32) -> Mesh {
    let dome = [[0.0, 0.0], [0.12, 0.0], [0.12, 0.01], [0.08, 0.025], [0.0, 0.03]];
    let mut b = MeshBuilder::default();
    b.add_all(lathe([TRAFFIC_FACE - 0.002, height, 0.0], [-1.0, 0.0, 0.0], &dome, 16));
    b.finish(name)
}

/// A street-corner mailbox: a box with a rounded top on four short legs, its slot's lip on
/// the face towards the street (−z).
fn mailbox() -> Mesh {
    let (half, depth, shoulder, foot) = (0.25, 0.24, 0.95, 0.14);
    // Counter-clockwise seen from +x: under the box, up its street face, over the top, down.
    let mut ring = vec![[foot, depth], [foot, -depth]];
    for i in 0..=8 {
        let a = std::f32::consts::PI * i as f32 / 8.0;
        ring.push([shoulder + depth * a.sin(), -depth * a.cos()]);
    }
    let section = |x: f32| ring.iter().map(|&[y, z]| [x, y, z]).collect::<Vec<Vec3>>();
    let mut b = MeshBuilder::default();
    b.add_all(loft(&[section(-half), section(half)]));
    for x in [-half + 0.02, half - 0.07] {
        for z in [-depth + 0.02, depth - 0.07] {
            b.add_all(Chart::cuboid([x, 0.0, z], [x + 0.05, foot + 0.01, z + 0.05]));
        }
    }
    b.add_all(Chart::cuboid([-0.13, 0.86, -depth - 0.025], [0.13, 0.9, -depth + 0.005]));
    b.finish("mailbox")
}

/// A fire hydrant: the barrel on its flange, the bonnet and its nut, a side outlet each way
/// along the street and the pumper outlet towards it (−z).
fn hydrant() -> Mesh {
    let barrel = [
        [0.0, 0.0],
        [0.17, 0.0],
        [0.17, 0.05],
        [0.12, 0.08],
        [0.11, 0.12],
        [0.11, 0.52],
        [0.145, 0.54],
        [0.145, 0.575],
        [0.12, 0.595],
        [0.105, 0.64],
        [0.075, 0.68],
        [0.035, 0.7],
        [0.035, 0.745],
        [0.0, 0.745],
    ];
    let outlet = |r: f32| [[0.0, 0.0], [r, 0.0], [r, 0.09], [r + 0.01, 0.095], [r + 0.01, 0.12], [0.0, 0.12]];
    let mut b = MeshBuilder::default();
    b.add_all(lathe([0.0; 3], UP, &barrel, 16));
    for (dir, r) in [([1.0, 0.0, 0.0], 0.045), ([-1.0, 0.0, 0.0], 0.045), ([0.0, 0.0, -1.0], 0.065)] {
        b.add_all(lathe(scale(dir, 0.08), dir, &outlet(r), 12).into_iter().map(|c| c.lifted(0.4)));
    }
    b.finish("hydrant")
}

/// A street-name sign: a pole with two blades at its top, one along the street, one across.
fn street_sign() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(closed_cylinder([0.0; 3], 0.035, 3.1, 8));
    b.add_all(Chart::cuboid([-0.45, 2.7, -0.012], [0.45, 2.9, 0.012]));
    b.add_all(Chart::cuboid([-0.012, 2.92, -0.45], [0.012, 3.12, 0.45]));
    b.finish("street_sign")
}

/// The post of a parking sign, with the bracket that holds the plate ([`sign_plate`]).
fn sign_post() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(closed_cylinder([0.0; 3], 0.03, 2.55, 8));
    b.add_all(Chart::cuboid([-0.035, 2.1, -0.02], [0.0, 2.14, 0.02]));
    b.finish("sign_post")
}

/// The plate of the parking sign, 45 cm by 60 cm, facing −x on its post's bracket.
fn sign_plate() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([-0.055, 1.85, -0.225], [-0.035, 2.45, 0.225]));
    b.finish("sign_plate")
}

/// A 6 m square floor at y = 0 centred on the origin.
pub fn test_plane() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add(Chart::quad([-3.0, 0.0, 3.0], [6.0, 0.0, 0.0], [0.0, 0.0, -6.0], 4, 4));
    b.finish("plane")
}

/// A 1 m cube standing on the origin.
pub fn test_box() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5]));
    b.finish("box")
}

/// A vertical cylinder standing on `base`, closed at both ends.
fn closed_cylinder(base: Vec3, radius: f32, height: f32, segments: u32) -> Vec<Chart> {
    vec![
        Chart::cylinder_side(base, UP, radius, height, segments),
        Chart::disc(add(base, [0.0, height, 0.0]), UP, radius, segments),
        Chart::disc(base, [0.0, -1.0, 0.0], radius, segments),
    ]
}

const UP: Vec3 = [0.0, 1.0, 0.0];

impl Chart {
    /// The same chart `dy` metres higher.
    fn lifted(mut self, dy: f32) -> Chart {
        for p in &mut self.positions {
            p[1] += dy;
        }
        self
    }

    /// The same chart facing the other way (winding and normals reversed).
    fn flipped_if(mut self, flip: bool) -> Chart {
        if flip {
            for n in &mut self.normals {
                *n = [-n[0], -n[1], -n[2]];
            }
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
        self
    }
}
