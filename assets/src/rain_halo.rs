//! The extra geometry of the misty rain halos and rain splatters on objects (ToyShop chapter,
//! section 3.8.4, Figure 36): **fins** along an object's creases, for the halo of mist where
//! heavy rain strikes its edges, and **shells** over its upward-facing surfaces, for the rain
//! splatters: the fins-and-shells technique of real-time fur (Isidoro and Mitchell, 2002). The
//! materials of `materials/rain_surface/` draw them; what their shaders read of each vertex is
//! packed into the channels the runtime loads (position, normal, `vt`; the tangent follows `vt`).
//!
//! **Fins** ([`fins`]). The mesh's vertices are welded by position (its charts repeat the
//! vertices they share), and every edge two triangles share, whose face normals differ by at
//! least [`FinOptions::min_crease_degrees`], gets one quad: its base on the edge, its tip
//! [`FinOptions::height`] metres out along the bisector `e` of the two face normals. Edges whose
//! bisector's up component is below [`FinOptions::min_up`] (under the object, where no rain
//! strikes) get none. Per vertex:
//!
//! * `vn` is `e`, the direction the fin grows in;
//! * `vt.x` is metres along the edge, so the tangent the runtime derives from `vt` is the
//!   edge's direction `t`;
//! * `vt.y` is `side + crease / π`: `side` 0 at the base and 1 at the tip, `crease` the angle
//!   between the two face normals, in (0, π). The face normals are `cos(crease/2) e ± sin(crease/2)
//!   (t × e)`, which is all the shader needs to tell whether the edge is on the silhouette: one
//!   face towards the eye and the other away.
//!
//! Quads are wound counter-clockwise seen from `t × e`; fins are drawn from both sides.
//!
//! **Shells** ([`shells`]). The triangles whose face normal has an up component of at least
//! [`ShellOptions::min_up`], copied [`ShellOptions::count`] times, copy `k` offset along the
//! vertex normals by `first + k · spacing` metres. Per vertex: `vn` is the source normal and `vt`
//! is `(k / (count − 1), offset in metres)`: the shell's place in the stack, 0 for the lowest,
//! 1 for the highest, and its height above the surface.
//!
//! None of these meshes has a lightmap. They are written by [`to_obj`] with a first line saying
//! what their channels hold; the same calls give the same bytes on every run (edges are visited
//! in the order of their welded vertex ids).

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};

use crate::geometry::{add, cross, dot, length, normalize, scale, sub, Mesh, Vec3};
use crate::toyshop;

/// How [`fins`] picks and shapes the fins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FinOptions {
    /// Smallest angle between two faces' normals that makes their edge a crease, degrees.
    pub min_crease_degrees: f32,
    /// How far a fin reaches out from its edge, metres.
    pub height: f32,
    /// Smallest up component of a fin's direction: below it the edge faces the ground.
    pub min_up: f32,
}

/// How [`shells`] stacks the shells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShellOptions {
    /// Shells in the stack, at least 2.
    pub count: u32,
    /// Height of the lowest shell above the surface, metres (clear of its depth).
    pub first: f32,
    /// Metres between consecutive shells.
    pub spacing: f32,
    /// Smallest up component of a face's normal for it to get shells.
    pub min_up: f32,
}

/// The taxi's fins (its painted body, `toyshop.rs`): the 45° shoulders of the lower body, its
/// ends, the roof's sides and the cabin's pillars are creases; the facets of the wheel arches
/// (about 20° apart) and of the roof's rounded front are not.
pub const TAXI_FINS: FinOptions = FinOptions { min_crease_degrees: 40.0, height: 0.12, min_up: -0.1 };

/// Six shells from 3 mm to 33 mm above the taxi's roof, bonnet and boot: a raindrop's crown
/// rises about 2 cm.
pub const TAXI_SHELLS: ShellOptions = ShellOptions { count: 6, first: 0.003, spacing: 0.006, min_up: 0.85 };

/// Welding tolerance, metres: charts repeat shared vertices up to rounding.
const WELD: f32 = 1e-4;

/// A triangle's use of an edge: the triangle, and the edge's two vertices in its winding.
type EdgeUse = (usize, u32, u32);

/// The fins of `mesh` (see the module docs), named `name`.
pub fn fins(mesh: &Mesh, name: &str, options: FinOptions) -> Mesh {
    let welded = weld(&mesh.positions);
    // Each edge (lower welded id first) with the triangles that have it, in order.
    let mut edges: BTreeMap<(u32, u32), Vec<EdgeUse>> = BTreeMap::new();
    let mut face_normals = Vec::with_capacity(mesh.triangles.len());
    for (f, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        face_normals.push(if length(n) > 1e-10 { Some(normalize(n)) } else { None });
        for k in 0..3 {
            let (i, j) = (welded[tri[k] as usize], welded[tri[(k + 1) % 3] as usize]);
            if i != j {
                edges.entry((i.min(j), i.max(j))).or_default().push((f, tri[k], tri[(k + 1) % 3]));
            }
        }
    }
    let min_cos = options.min_crease_degrees.to_radians().cos();
    let mut out = Mesh::empty(name);
    for faces in edges.values() {
        let [(fa, i0, i1), (fb, _, _)] = faces[..] else { continue };
        let (Some(na), Some(nb)) = (face_normals[fa], face_normals[fb]) else { continue };
        let cos = dot(na, nb).clamp(-1.0, 1.0);
        let sum = add(na, nb);
        if cos > min_cos || length(sum) < 1e-3 {
            continue;
        }
        let e = normalize(sum);
        if e[1] < options.min_up {
            continue;
        }
        // The first triangle's direction along the edge.
        let (p0, p1) = (mesh.positions[i0 as usize], mesh.positions[i1 as usize]);
        let len = length(sub(p1, p0));
        let crease = (cos.acos() / std::f32::consts::PI).min(0.999);
        let tip = scale(e, options.height);
        let base = out.positions.len() as u32;
        for (p, s, side) in [(p0, 0.0, 0.0), (p1, len, 0.0), (add(p1, tip), len, 1.0), (add(p0, tip), 0.0, 1.0)] {
            out.positions.push(p);
            out.normals.push(e);
            out.uvs.push([s, side + crease]);
        }
        // Counter-clockwise seen from t × e: base0, base1, tip1 turns from t towards e.
        out.triangles.push([base, base + 1, base + 2]);
        out.triangles.push([base, base + 2, base + 3]);
    }
    out
}

/// The shells over the upward-facing surfaces of `mesh` (see the module docs), named `name`.
pub fn shells(mesh: &Mesh, name: &str, options: ShellOptions) -> Mesh {
    assert!(options.count >= 2, "a stack of shells needs at least two");
    let up: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .copied()
        .filter(|tri| {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            length(n) > 1e-10 && normalize(n)[1] >= options.min_up
        })
        .collect();
    // The vertices those triangles use, in order of first use.
    let mut remap: BTreeMap<u32, u32> = BTreeMap::new();
    let mut used = Vec::new();
    for &i in up.iter().flatten() {
        remap.entry(i).or_insert_with(|| {
            used.push(i);
            (used.len() - 1) as u32
        });
    }
    let mut out = Mesh::empty(name);
    for k in 0..options.count {
        let offset = options.first + k as f32 * options.spacing;
        let fraction = k as f32 / (options.count - 1) as f32;
        let base = out.positions.len() as u32;
        for &i in &used {
            let n = normalize(mesh.normals[i as usize]);
            out.positions.push(add(mesh.positions[i as usize], scale(n, offset)));
            out.normals.push(n);
            out.uvs.push([fraction, offset]);
        }
        out.triangles.extend(up.iter().map(|t| t.map(|i| base + remap[&i])));
    }
    out
}

/// One id per distinct position (to [`WELD`]), in order of first appearance.
fn weld(positions: &[Vec3]) -> Vec<u32> {
    let mut ids: BTreeMap<[i64; 3], u32> = BTreeMap::new();
    positions
        .iter()
        .map(|p| {
            let key = p.map(|x| (x / WELD).round() as i64);
            let next = ids.len() as u32;
            *ids.entry(key).or_insert(next)
        })
        .collect()
}

/// The mesh as OBJ text, its first line saying what its channels hold (no lightmap).
pub fn to_obj(mesh: &Mesh, kind: Kind) -> String {
    let what = match kind {
        Kind::Fins => "rain halo fins: vn the fin's direction, vt (metres along the edge, side + crease / pi)",
        Kind::Shells => {
            "rain splatter shells: vn the surface normal, vt (shell / (count - 1), metres above the surface)"
        }
    };
    mesh.to_obj_with_header(&format!("{what}, no lightmap"))
}

/// Which of the two meshes a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Fins,
    Shells,
}

/// The halo fins of the tests' box (`scenes/test_shadow/meshes/box.obj`, a 1 m cube): taller
/// than the taxi's, so they cover a few pixels of a small test render.
pub const BOX_FINS: FinOptions = FinOptions { min_crease_degrees: 40.0, height: 0.15, min_up: -0.1 };

/// The taxi's and the tests' box's meshes, with their paths relative to the repository root.
pub fn all_meshes() -> Vec<(String, Kind, Mesh)> {
    let taxi = toyshop::toyshop_meshes().into_iter().find(|m| m.name == "taxi").expect("the ToyShop has a taxi");
    let cube = toyshop::test_box();
    vec![
        ("scenes/toyshop/meshes/taxi_fins.obj".into(), Kind::Fins, fins(&taxi, "taxi_fins", TAXI_FINS)),
        ("scenes/toyshop/meshes/taxi_shells.obj".into(), Kind::Shells, shells(&taxi, "taxi_shells", TAXI_SHELLS)),
        ("tests/rain_halos/box_fins.obj".into(), Kind::Fins, fins(&cube, "box_fins", BOX_FINS)),
        ("tests/rain_halos/box_shells.obj".into(), Kind::Shells, shells(&cube, "box_shells", TAXI_SHELLS)),
    ]
}

/// Writes every mesh under the repository root `root`; returns the files written.
pub fn write_all(root: &Path) -> io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (rel, kind, mesh) in all_meshes() {
        written.push(crate::write_generated(root.join(rel), to_obj(&mesh, kind))?);
    }
    Ok(written)
}
