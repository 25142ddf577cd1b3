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

use crate::geometry::{Chart, Mesh, MeshBuilder, Vec3};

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
        taxi_lights("taxi_headlights", 1.0),
        taxi_lights("taxi_taillights", -1.0),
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
    // A wall rectangle in the plane at `zp` between x a..b and y c..d, facing −side·z.
    let wall = |a: f32, b: f32, c: f32, d: f32, zp: f32| {
        let cells = |l: f32| ((l / 2.0).ceil() as u32).max(1);
        if side > 0.0 {
            Chart::quad([a, c, zp], [0.0, d - c, 0.0], [b - a, 0.0, 0.0], cells(d - c), cells(b - a))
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
    b.add(Chart::cylinder_side([0.6, 0.62, 7.25], [0.0, 1.0, 0.0], 0.22, 0.3, 16));
    b.add(Chart::disc([0.6, 0.92, 7.25], [0.0, 1.0, 0.0], 0.22, 16));
    b.add(Chart::cylinder_side([1.8, 0.62, 7.3], [0.0, 1.0, 0.0], 0.12, 0.7, 12));
    b.add(Chart::disc([1.8, 1.32, 7.3], [0.0, 1.0, 0.0], 0.12, 12));
    b.finish("toys")
}

/// A street lamp at the origin: pole, an arm reaching +x and a head under its end.
fn street_lamp() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add(Chart::cylinder_side([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.07, 4.3, 10));
    b.add(Chart::disc([0.0, 4.3, 0.0], [0.0, 1.0, 0.0], 0.07, 10));
    b.add_all(Chart::cuboid([0.0, 4.15, -0.04], [0.9, 4.23, 0.04]));
    b.add_all(Chart::cuboid([0.65, 3.95, -0.18], [1.05, 4.15, 0.18]));
    b.finish("street_lamp")
}

/// The glass bowl under a street lamp's head (placed like the lamp): a short cylinder and the
/// disc closing it from below, around the point where the scene puts the lamp's light
/// (0.85, 3.90, 0) so the glow comes from where the light does. Drawn with an emissive material
/// that casts no shadow, so it does not hide its own light from the baker or the shadow map.
fn lamp_bulb() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add(Chart::cylinder_side([0.85, 3.83, 0.0], [0.0, 1.0, 0.0], 0.14, 0.12, 12));
    b.add(Chart::disc([0.85, 3.83, 0.0], [0.0, -1.0, 0.0], 0.14, 12));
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

/// The taxi's head lights (`side` +1, on its front at x = 2.2) or tail lights (`side` −1, on
/// its back at x = −2.2): two thin boxes standing 1 cm out of the body, placed like the taxi.
fn taxi_lights(name: &str, side: f32) -> Mesh {
    let mut b = MeshBuilder::default();
    let (x0, x1) = if side > 0.0 { (2.19, 2.21) } else { (-2.21, -2.19) };
    let (y0, y1, z0, z1) = if side > 0.0 { (0.62, 0.78, 0.45, 0.75) } else { (0.66, 0.84, 0.5, 0.78) };
    for flip in [1.0f32, -1.0] {
        let (za, zb) = if flip > 0.0 { (z0, z1) } else { (-z1, -z0) };
        b.add_all(Chart::cuboid([x0, y0, za], [x1, y1, zb]));
    }
    b.finish(name)
}

/// A wooden telephone pole with a cross-arm.
fn telephone_pole() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add(Chart::cylinder_side([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.14, 8.0, 12));
    b.add(Chart::disc([0.0, 8.0, 0.0], [0.0, 1.0, 0.0], 0.14, 12));
    b.add_all(Chart::cuboid([-0.08, 7.3, -0.9], [0.08, 7.45, 0.9]));
    b.finish("telephone_pole")
}

/// A taxi at the origin, facing +x: body, cabin and four wheels.
fn taxi() -> Mesh {
    let mut b = MeshBuilder::default();
    b.add_all(Chart::cuboid([-2.2, 0.3, -0.85], [2.2, 1.0, 0.85]));
    b.add_all(Chart::cuboid([-1.1, 1.0, -0.75], [0.9, 1.5, 0.75]));
    b.add_all(Chart::cuboid([-0.2, 1.5, -0.2], [0.2, 1.62, 0.2]));
    for x in [-1.35f32, 1.35] {
        for z in [-0.85f32, 0.85] {
            let (base, axis) = if z > 0.0 { ([x, 0.33, z], [0.0, 0.0, 1.0]) } else { ([x, 0.33, z], [0.0, 0.0, -1.0]) };
            b.add(Chart::cylinder_side(base, axis, 0.33, 0.2, 14));
            b.add(Chart::disc([base[0], base[1], base[2] + 0.2 * axis[2]], axis, 0.33, 14));
        }
    }
    b.finish("taxi")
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

impl Chart {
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
