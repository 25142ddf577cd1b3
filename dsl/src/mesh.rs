//! OBJ meshes as scenes name them: one file is one scene object with one material (from the
//! scene), triangulated. The renderer and the baker both read meshes through [`parse_obj`], so
//! both refuse the same files at the same lines.

use std::collections::HashMap;
use std::fmt;

/// A triangle corner: position, and the normal and `vt` (as stored) if the file gives them.
pub type Corner = ([f32; 3], Option<[f32; 3]>, Option<[f32; 2]>);

/// An OBJ file's triangles and its detail scale.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjMesh {
    pub triangles: Vec<[Corner; 3]>,
    /// The `# metres_per_uv X` header: uv0 = `vt` × this. 1 without one.
    pub metres_per_uv: f32,
}

/// Why an OBJ file is refused: at a line (1-based) where one is to blame, else for the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObjError {
    pub line: Option<usize>,
    pub reason: String,
}

impl fmt::Display for ObjError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}", self.reason),
            None => f.write_str(&self.reason),
        }
    }
}

impl std::error::Error for ObjError {}

/// Reads an OBJ file's text. Errors, not dropped or drawn: at their line, a face of fewer than
/// three corners, a vertex that is not finite, a second object or group, a `mtllib` or
/// `usemtl`, a `metres_per_uv` that is not a positive number; for the file, one without
/// triangles and one that is inside out (see [`inside_out`]).
pub fn parse_obj(text: &str) -> Result<ObjMesh, ObjError> {
    let at = |(line, reason): (usize, String)| ObjError { line: Some(line), reason };
    let whole = |reason: String| ObjError { line: None, reason };
    check_obj_lines(text).map_err(at)?;
    let metres_per_uv = metres_per_uv(text).map_err(at)?;
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..tobj::LoadOptions::default() };
    let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| Ok(Default::default()))
        .map_err(|e| whole(format!("not a valid OBJ file: {e}")))?;
    let mut triangles = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let vertices = m.positions.len() / 3;
        let corner = |i: usize| -> Option<Corner> {
            if i >= vertices {
                return None;
            }
            let normal = (m.normals.len() >= 3 * (i + 1))
                .then(|| [m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]]);
            // As stored: `vt` runs v downwards like the lightmap's PNG rows (the baker's
            // convention) and like Vulkan's texture coordinates.
            let uv = (m.texcoords.len() >= 2 * (i + 1)).then(|| [m.texcoords[2 * i], m.texcoords[2 * i + 1]]);
            Some(([m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]], normal, uv))
        };
        for tri in m.indices.chunks_exact(3) {
            match (corner(tri[0] as usize), corner(tri[1] as usize), corner(tri[2] as usize)) {
                (Some(a), Some(b), Some(c)) => triangles.push([a, b, c]),
                _ => return Err(whole("a face names a vertex the file does not have".to_owned())),
            }
        }
    }
    if triangles.is_empty() {
        return Err(whole("has no triangles".to_owned()));
    }
    if let Some(why) = inside_out(&triangles) {
        return Err(whole(why));
    }
    Ok(ObjMesh { triangles, metres_per_uv })
}

/// The scale from an OBJ file's `vt` to its detail coordinates: the `# metres_per_uv X` header
/// line, or 1 without one. A value that is not a positive finite number is an error at its line.
fn metres_per_uv(text: &str) -> Result<f32, (usize, String)> {
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if words.next() == Some("#") && words.next() == Some("metres_per_uv") {
            let value = words.next().unwrap_or("");
            let max = crate::limits::MAX_METRES_PER_UV;
            return match value.parse::<f32>() {
                Ok(v) if v.is_finite() && v > 0.0 && v <= max => Ok(v),
                Ok(v) if v > max => Err((n + 1, format!("metres_per_uv is {value}, more than the largest, {max}"))),
                _ => Err((n + 1, format!("metres_per_uv must be a positive number of metres, not `{value}`"))),
            };
        }
    }
    Ok(1.0)
}

/// The OBJ statements tobj would silently drop, pass on or merge: faces (`f`) of fewer than
/// three corners; vertices (`v`), texture coordinates (`vt`) and normals (`vn`) with a
/// component that is not a finite number, and `v` and `vt` beyond
/// [`crate::limits::MAX_MESH_COORDINATE`]; a second object
/// (`o`) or group (`g`) with faces, which would merge into the first under its one material;
/// `mtllib` and `usemtl`, since materials come from the scene. The first, as (1-based line,
/// reason).
fn check_obj_lines(text: &str) -> Result<(), (usize, String)> {
    // The object or group faces go to (its name, the line naming it), and the first that had faces.
    let mut current: (Option<String>, usize) = (None, 0);
    let mut first: Option<(Option<String>, usize)> = None;
    let quoted = |name: &Option<String>| name.as_ref().map_or_else(|| "unnamed".to_owned(), |n| format!("`{n}`"));
    // Positions, texture coordinates and normals: in the whole file, and so far.
    let count = |keyword: &str| text.lines().filter(|l| l.split_whitespace().next() == Some(keyword)).count();
    let totals = [count("v"), count("vt"), count("vn")];
    let mut so_far = [0usize; 3];
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next();
        let args = words.take_while(|w| !w.starts_with('#'));
        match keyword {
            Some("f") => {
                let corners: Vec<&str> = args.collect();
                if corners.len() < 3 {
                    return Err((
                        n + 1,
                        format!("a face needs at least three corners, this one has {}", corners.len()),
                    ));
                }
                for corner in &corners {
                    face_corner(corner, totals, so_far)
                        .map_err(|why| (n + 1, format!("face corner `{corner}`: {why}")))?;
                }
                match &first {
                    // Faces before any `o` or `g` are an unnamed object starting at the first.
                    None if current.1 == 0 => first = Some((None, n + 1)),
                    None => first = Some(current.clone()),
                    Some((name, at)) if *name != current.0 => {
                        return Err((
                            current.1,
                            format!(
                                "a second object {} (the first, {}, is at line {at}): one OBJ file is one \
                                 scene object with one material; split the file, one object per file",
                                quoted(&current.0),
                                quoted(name),
                            ),
                        ));
                    }
                    Some(_) => {}
                }
            }
            Some(keyword @ ("v" | "vt" | "vn")) => {
                so_far[["v", "vt", "vn"].iter().position(|k| *k == keyword).expect("one of three")] += 1;
                let (what, names): (&str, &[&str]) = match keyword {
                    "v" => ("vertex", &["x", "y", "z"]),
                    "vt" => ("texture coordinate", &["u", "v", "w"]),
                    _ => ("normal", &["x", "y", "z"]),
                };
                let max = crate::limits::MAX_MESH_COORDINATE;
                for (axis, w) in names.iter().zip(args) {
                    match w.parse::<f32>() {
                        Ok(x) if x.is_finite() && (keyword == "vn" || x.abs() <= max) => {}
                        Ok(x) if x.is_finite() => {
                            return Err((n + 1, format!("{what} {axis} is {w}, beyond ±{max:e}, the largest")));
                        }
                        _ => return Err((n + 1, format!("{what} {axis} is `{w}`, not a finite number"))),
                    }
                }
            }
            Some("o" | "g") => {
                let name = args.collect::<Vec<_>>().join(" ");
                current = ((!name.is_empty()).then_some(name), n + 1);
            }
            Some(keyword @ ("mtllib" | "usemtl")) => {
                return Err((
                    n + 1,
                    format!(
                        "`{keyword}`: an object's material comes from the scene's `material` key, not from \
                         .mtl files; remove the line"
                    ),
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// Checks a face corner, `v`, `v/vt`, `v//vn` or `v/vt/vn`: each index a non-zero integer
/// naming an element the file has, a positive one counted from the file's first (of
/// `totals`), a negative one back from the last before the face (of `so_far`).
fn face_corner(corner: &str, totals: [usize; 3], so_far: [usize; 3]) -> Result<(), String> {
    let parts: Vec<&str> = corner.split('/').collect();
    // Only the texture index may be left out, and only before a normal index (`v//vn`).
    let shapeless = parts.iter().enumerate().any(|(k, p)| p.is_empty() && !(k == 1 && parts.len() == 3));
    if parts.len() > 3 || shapeless {
        return Err("a corner is v, v/vt, v//vn or v/vt/vn".to_owned());
    }
    let names = ["vertex", "texture coordinate", "normal"];
    for (k, part) in parts.iter().enumerate() {
        if part.is_empty() {
            continue;
        }
        let Ok(index) = part.parse::<i64>() else {
            return Err(format!("{} index `{part}` is not a whole number", names[k]));
        };
        let (what, keyword) = (names[k], ["v", "vt", "vn"][k]);
        let fits = match index {
            0 => return Err(format!("{what} index 0: OBJ counts from 1 (or back from -1)")),
            i if i > 0 => usize::try_from(i).is_ok_and(|i| i <= totals[k]),
            i => usize::try_from(i.unsigned_abs()).is_ok_and(|back| back <= so_far[k]),
        };
        if !fits {
            let has = if index > 0 { totals[k] } else { so_far[k] };
            let place = if index > 0 { "the file has" } else { "before this face there are" };
            return Err(format!("{what} {index} does not exist: {place} {has} `{keyword}`"));
        }
    }
    Ok(())
}

/// |cos| of the angle between a triangle's geometric normal and its corner normals below which
/// the normals lie in its plane (within about 6°) and say nothing about its winding.
const EDGE_ON: f32 = 0.1;

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `v` scaled to unit length, or zero where it has none.
fn unit(v: [f32; 3]) -> [f32; 3] {
    let len = dot(v, v).sqrt();
    if len > 0.0 && len.is_finite() {
        v.map(|c| c / len)
    } else {
        [0.0; 3]
    }
}

/// Why a mesh is inside out, if it is: seen from where its normals point, its faces should wind
/// counter-clockwise, the pipelines' front face.
///
/// Triangles with normals are counted against them: a triangle winds against its normals when
/// its geometric normal (`e1 × e2`) and the mean of its corner normals are more than 90° apart.
/// Most of them (over half) winding against is an error; a few are allowed (seams, thin
/// shells). A triangle whose normals lie within [`EDGE_ON`] of its plane says nothing about its
/// winding and is not counted: the rain halo's fins carry their direction there, not a facing.
///
/// A mesh without normals is lit by its face normals, so its winding is its facing: closed
/// (every edge shared by two triangles that run it in opposite directions, corners welded by
/// position), it is inside out when the volume it encloses is negative. An open one has no
/// inside to check.
pub fn inside_out(triangles: &[[Corner; 3]]) -> Option<String> {
    let (mut against, mut counted) = (0usize, 0usize);
    for &[(p0, n0, _), (p1, n1, _), (p2, n2, _)] in triangles {
        let (Some(n0), Some(n1), Some(n2)) = (n0, n1, n2) else { continue };
        let face = unit(cross(sub(p1, p0), sub(p2, p0)));
        let (n0, n1, n2) = (unit(n0), unit(n1), unit(n2));
        let normal = unit([n0[0] + n1[0] + n2[0], n0[1] + n1[1] + n2[1], n0[2] + n1[2] + n2[2]]);
        let cos = dot(face, normal);
        // Degenerate triangles and cancelling normals give 0 here, edge-on like the fins.
        if cos.abs() >= EDGE_ON {
            counted += 1;
            against += usize::from(cos < 0.0);
        }
    }
    if counted > 0 {
        return (2 * against > counted).then(|| {
            format!(
                "{against} of {counted} triangles wind against their normals (clockwise seen from where \
                 the normals point): the mesh is inside out; flip the face winding or the normals"
            )
        });
    }
    if triangles.iter().flatten().any(|c| c.1.is_some()) {
        return None;
    }
    // Without normals: each directed edge of welded corners must appear once, its reverse once.
    let key = |p: [f32; 3]| p.map(f32::to_bits);
    let mut edges: HashMap<([u32; 3], [u32; 3]), u32> = HashMap::new();
    let mut volume = 0.0f64;
    for tri in triangles {
        for k in 0..3 {
            *edges.entry((key(tri[k].0), key(tri[(k + 1) % 3].0))).or_default() += 1;
        }
        let [a, b, c] = tri.map(|corner| corner.0.map(f64::from));
        let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
        volume += (cross[0] * c[0] + cross[1] * c[1] + cross[2] * c[2]) / 6.0;
    }
    let closed = edges.iter().all(|(&(a, b), &count)| count == 1 && edges.get(&(b, a)) == Some(&1));
    (closed && volume < 0.0).then(|| {
        format!(
            "the closed mesh encloses a negative volume ({volume:.3e} cubic units): its {} triangles wind \
             clockwise seen from outside, the mesh is inside out; flip the face winding",
            triangles.len()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_object_per_file_and_no_material_libraries() {
        let square = "v 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 2 3\n";
        assert_eq!(check_obj_lines(&format!("g default\no a\n{square}g a\n{square}")), Ok(()));
        let err = check_obj_lines(&format!("{square}o b\n{square}")).unwrap_err();
        assert_eq!(err.0, 5);
        assert!(err.1.contains("a second object `b` (the first, unnamed, is at line 4)"), "{}", err.1);
        let err = check_obj_lines(&format!("o a\n{square}g b c # two groups\n{square}")).unwrap_err();
        assert_eq!(err.0, 6);
        assert!(err.1.contains("a second object `b c` (the first, `a`, is at line 1)"), "{}", err.1);
        let err = check_obj_lines(&format!("{square}usemtl red\n")).unwrap_err();
        assert_eq!(err.0, 5);
        assert!(err.1.starts_with("`usemtl`"), "{}", err.1);
    }

    /// Found by the `mesh` fuzz target: a `vt` of `0.461e388750` parsed to infinity and reached
    /// the vertex buffer. Every component of `v`, `vt` and `vn` must be finite, and positions and
    /// texture coordinates within the limit, so that edges, normals and tangents stay finite.
    #[test]
    fn texture_coordinates_and_normals_must_be_finite_and_coordinates_bounded() {
        let tri = "v 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 3 2\n";
        let err = parse_obj(&format!("vt 0.461e388750 0.5\n{tri}")).unwrap_err();
        assert_eq!(err.to_string(), "line 1: texture coordinate u is `0.461e388750`, not a finite number");
        let err = parse_obj(&format!("{tri}vn 0 nan 0\n")).unwrap_err();
        assert_eq!(err.to_string(), "line 5: normal y is `nan`, not a finite number");
        let err = parse_obj("v 0 0 0\nv 3e38 0 0\nv 3e38 0 3e38\nf 1 3 2\n").unwrap_err();
        assert_eq!(err.to_string(), "line 2: vertex x is 3e38, beyond ±1e7, the largest");
        let err = parse_obj(&format!("# metres_per_uv 1e30\n{tri}")).unwrap_err();
        assert_eq!(err.to_string(), "line 1: metres_per_uv is 1e30, more than the largest, 10000");
    }

    /// Found by the `mesh` fuzz target: a corner `4/-31` made tobj compute its texture index
    /// with a multiplication that overflows (a panic, or a wrong index in a release build).
    /// Every corner's indices are checked against what the file has before tobj reads it.
    #[test]
    fn a_face_naming_a_missing_vertex_is_refused() {
        let err = parse_obj("v 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 2 9\n").unwrap_err();
        assert_eq!(err.to_string(), "line 4: face corner `9`: vertex 9 does not exist: the file has 3 `v`");
        let err = parse_obj("v 0 0 0\nv 1 0 0\nv 1 0 1\nvt 0 0\nf 1/1 3/1 4/-31\n").unwrap_err();
        assert_eq!(err.to_string(), "line 5: face corner `4/-31`: vertex 4 does not exist: the file has 3 `v`");
        let err = parse_obj("v 0 0 0\nv 1 0 0\nv 1 0 1\nvt 0 0\nf 1/1 3/1 2/-31\n").unwrap_err();
        assert_eq!(
            err.to_string(),
            "line 5: face corner `2/-31`: texture coordinate -31 does not exist: before this face there are 1 `vt`"
        );
        let err = parse_obj("v 0 0 0\nf 1 1 0\n").unwrap_err();
        assert_eq!(err.to_string(), "line 2: face corner `0`: vertex index 0: OBJ counts from 1 (or back from -1)");
        let err = parse_obj("v 0 0 0\nf 1 1 1/\n").unwrap_err();
        assert_eq!(err.to_string(), "line 2: face corner `1/`: a corner is v, v/vt, v//vn or v/vt/vn");
        assert!(parse_obj("v 0 0 0\nv 1 0 0\nv 1 0 1\nvn 0 1 0\nf -3//1 -1//-1 -2//1\n").is_ok());
        let mesh = parse_obj("# metres_per_uv 2.5\nv 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 3 2\n").unwrap();
        assert_eq!((mesh.triangles.len(), mesh.metres_per_uv), (1, 2.5));
    }

    #[test]
    fn winding_against_normals_or_a_negative_volume_is_inside_out() {
        let up = Some([0.0, 1.0, 0.0]);
        let corner = |x: f32, z: f32, n: Option<[f32; 3]>| ([x, 0.0, z], n, None);
        // Counter-clockwise seen from +y, and its mirror.
        let front = [corner(0.0, 0.0, up), corner(0.0, 1.0, up), corner(1.0, 0.0, up)];
        let back = [front[0], front[2], front[1]];
        assert_eq!(inside_out(&[front, front, back]), None);
        let why = inside_out(&[front, back, back]).unwrap();
        assert!(why.starts_with("2 of 3 triangles wind against their normals"), "{why}");
        // Normals in the triangle's plane, as the rain halo's fins carry, count for neither side.
        let side = Some([1.0, 0.0, 0.0]);
        let fin = [corner(0.0, 0.0, side), corner(1.0, 0.0, side), corner(0.0, 1.0, side)];
        assert!(inside_out(&[back, fin, fin]).unwrap().starts_with("1 of 1 triangles"));
        assert_eq!(inside_out(&[fin, fin]), None);
        // A tetrahedron without normals, wound outwards, then inwards; open, it is not judged.
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let tri = |a: usize, b: usize, c: usize| [(p[a], None, None), (p[b], None, None), (p[c], None, None)];
        let outwards = [tri(0, 2, 1), tri(0, 1, 3), tri(0, 3, 2), tri(1, 2, 3)];
        assert_eq!(inside_out(&outwards), None);
        let inwards = outwards.map(|[a, b, c]| [a, c, b]);
        assert!(inside_out(&inwards).unwrap().contains("negative volume"));
        assert_eq!(inside_out(&inwards[..3]), None);
    }
}
