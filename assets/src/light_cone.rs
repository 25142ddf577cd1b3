//! The foggy light cones under the street lamps (chapter section 3.8.1, Figure 34b): an open
//! cone from a lamp's head down to the ground, and the rain quad inserted in the middle of it.
//!
//! Both meshes are drawn with the materials of `materials/lights/`, whose vertex hooks give them
//! their final shape from the material's parameters (the cone's half-angle, its length and the
//! radius at the lamp's head): a point of the cone keeps its azimuth round the axis and its v,
//! a corner of the quad its u and v. So one pair of meshes serves every lamp. The files hold
//! the shape of the default parameters, [`DEFAULT_CONE`]: what a reader or a tool sees before
//! the hook runs, and the bounds the runtime takes for the scene.
//!
//! Object space is the lamp's head: the origin at the centre of the cone's top ring, the axis
//! down −y. These meshes have no lightmap; their `vt` is the cone's own parametrisation, which
//! the shaders read as uv0:
//!
//! * `u` runs once around the axis, 0 to 1, from +x towards +z (the seam repeats its column
//!   at u = 0 and u = 1 so the coordinates stay continuous; the shaders' noise wraps in u);
//! * `v` runs down the cone, 0 at the lamp's head and 1 at the bottom ring.
//!
//! The cone's side faces outwards with smooth normals, the normal of a cone of half-angle α
//! (`(cos α cos φ, sin α, cos α sin φ)`): the fade at its silhouette reads the angle between the
//! view and that normal. The rain quad spans the cone's width in the x–y plane (u = 0 at −x,
//! 1 at +x), facing +z; its vertex hook turns it about the world's up axis towards the camera.
//! Written as OBJ by [`crate::geometry::Mesh::to_obj`], so the output is the same byte for byte
//! on every run.

use std::io;
use std::path::{Path, PathBuf};

use crate::geometry::Mesh;

/// The shape of a light cone: the parameters `materials/lights/*.toml` default to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeShape {
    /// Radius of the top ring, at the lamp's head, metres.
    pub top_radius: f32,
    /// Length along the axis, from the head to the bottom ring, metres.
    pub length: f32,
    /// Half-angle of the cone, degrees.
    pub half_angle: f32,
}

/// A ToyShop street lamp's cone: the bulb's underside is 3.83 m above the lamp's foot
/// (`toyshop::lamp_bulb`), the glass 14 cm in radius.
pub const DEFAULT_CONE: ConeShape = ConeShape { top_radius: 0.12, length: 3.83, half_angle: 28.0 };

/// Facets around the cone: its silhouette fades out over a few of them.
pub const CONE_SEGMENTS: u32 = 32;
/// Rings down the cone; the scene's fog is interpolated between them.
pub const CONE_RINGS: u32 = 8;
/// Rows down the rain quad.
pub const RAIN_QUAD_ROWS: u32 = 4;

impl ConeShape {
    /// Radius of the cone at `v` (0 at the head, 1 at the bottom ring).
    pub fn radius(&self, v: f32) -> f32 {
        self.top_radius + self.length * v * self.half_angle.to_radians().tan()
    }
}

/// The open side of the cone, [`CONE_SEGMENTS`] × [`CONE_RINGS`] quads.
pub fn light_cone(shape: ConeShape) -> Mesh {
    let alpha = shape.half_angle.to_radians();
    let mut mesh = Mesh::empty("light_cone");
    for j in 0..=CONE_RINGS {
        let v = j as f32 / CONE_RINGS as f32;
        let r = shape.radius(v);
        for i in 0..=CONE_SEGMENTS {
            let u = i as f32 / CONE_SEGMENTS as f32;
            let (sin, cos) = (u * std::f32::consts::TAU).sin_cos();
            mesh.positions.push([r * cos, -shape.length * v, r * sin]);
            mesh.normals.push([alpha.cos() * cos, alpha.sin(), alpha.cos() * sin]);
            mesh.uvs.push([u, v]);
        }
    }
    grid_triangles(&mut mesh, CONE_SEGMENTS, CONE_RINGS, false);
    mesh
}

/// The rain quad: the cone's width at each height in the x–y plane, facing +z.
pub fn light_cone_rain(shape: ConeShape) -> Mesh {
    let mut mesh = Mesh::empty("light_cone_rain");
    for j in 0..=RAIN_QUAD_ROWS {
        let v = j as f32 / RAIN_QUAD_ROWS as f32;
        let r = shape.radius(v);
        for i in 0..=1 {
            let u = i as f32;
            mesh.positions.push([(2.0 * u - 1.0) * r, -shape.length * v, 0.0]);
            mesh.normals.push([0.0, 0.0, 1.0]);
            mesh.uvs.push([u, v]);
        }
    }
    grid_triangles(&mut mesh, 1, RAIN_QUAD_ROWS, true);
    mesh
}

/// Two triangles per cell of a grid of `nu + 1` vertices a row, rows down v. The triangles face
/// the direction of (step along u) × (step along v), or the opposite one when `flip`: the cone's
/// u turns from +x to +z, so u × v points out of it; the quad's u runs along +x, so u × v is −z
/// and its triangles are flipped to face +z, as its normals do.
fn grid_triangles(mesh: &mut Mesh, nu: u32, nv: u32, flip: bool) {
    let row = nu + 1;
    for j in 0..nv {
        for i in 0..nu {
            let a = j * row + i;
            let (b, c, d) = (a + 1, a + row + 1, a + row);
            if flip {
                mesh.triangles.push([a, c, b]);
                mesh.triangles.push([a, d, c]);
            } else {
                mesh.triangles.push([a, b, c]);
                mesh.triangles.push([a, c, d]);
            }
        }
    }
}

/// The mesh as OBJ text, its first line saying what its `vt` holds (no lightmap).
pub fn to_obj(mesh: &Mesh) -> String {
    mesh.to_obj_with_header("vt is (u around the axis, v down from the lamp's head), no lightmap")
}

/// Both meshes at the default shape, with their paths relative to the `scenes/` folder.
pub fn all_meshes() -> Vec<(String, Mesh)> {
    [light_cone(DEFAULT_CONE), light_cone_rain(DEFAULT_CONE)]
        .into_iter()
        .map(|m| (format!("toyshop/meshes/{}.obj", m.name), m))
        .collect()
}

/// Writes both meshes under `scenes`; returns the files written.
pub fn write_all(scenes: &Path) -> io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (rel, mesh) in all_meshes() {
        written.push(crate::write_generated(scenes.join(rel), to_obj(&mesh))?);
    }
    Ok(written)
}
