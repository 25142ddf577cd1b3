//! Meshes built from charts, with a lightmap UV layout, written as OBJ.
//!
//! A [`Chart`] is a connected piece of surface that unrolls flat without distortion (a quad
//! grid, an extruded profile, a cylinder's side, a cap), with coordinates in metres on that
//! flat piece. [`MeshBuilder::finish`] packs the charts of one mesh into a square lightmap at
//! one texel density (shelf packing, tallest first, with a gutter of [`CHART_GUTTER`] texels
//! around each chart so the baker can dilate without bleeding) and turns chart coordinates
//! into `vt`. Everything is deterministic: the same calls give the same bytes.
//!
//! The solids of the street are made of a few shapes: boxes ([`Chart::cuboid`]), flat
//! polygons ([`Chart::polygon`]), lofts through a row of rings ([`loft`]: a car's body, a
//! mailbox) and solids of revolution ([`lathe`]: wheels, a hydrant, a lamp's shade). Each is
//! closed and wound outwards; [`Mesh::enclosed_volume`] checks that a mesh made of them is.

use std::fmt::Write as _;

pub type Vec3 = [f32; 3];

/// Texels of empty space kept around each chart; the baker dilates into half of it.
pub const CHART_GUTTER: f32 = 4.0;
/// Target lightmap density, texels per metre, before the size is clamped.
pub const TEXELS_PER_METRE: f32 = 12.0;
/// Smallest and largest lightmap side.
pub const LIGHTMAP_MIN: u32 = 64;
pub const LIGHTMAP_MAX: u32 = 256;

/// A triangle mesh with one lightmap UV per vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Lightmap coordinates in [0, 1], (0, 0) the first texel of the first PNG row.
    pub uvs: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
    /// Side of the square lightmap the UVs were packed for, texels.
    pub lightmap_size: u32,
    /// World metres (before the object's scale) per unit of `vt`: detail UVs are `vt * this`.
    pub metres_per_uv: f32,
}

/// One flat-unrollable piece of surface.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Coordinates on the unrolled chart, metres.
    pub coords: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Chart {
    fn vertex(&mut self, p: Vec3, n: Vec3, c: [f32; 2]) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        self.coords.push(c);
        (self.positions.len() - 1) as u32
    }

    /// A planar grid of `nu × nv` cells from `origin` along `du` and `dv`, facing `du × dv`.
    pub fn quad(origin: Vec3, du: Vec3, dv: Vec3, nu: u32, nv: u32) -> Chart {
        let n = normalize(cross(du, dv));
        let (lu, lv) = (length(du), length(dv));
        let mut c = Chart::default();
        for j in 0..=nv {
            for i in 0..=nu {
                let (s, t) = (i as f32 / nu as f32, j as f32 / nv as f32);
                c.vertex(add(origin, add(scale(du, s), scale(dv, t))), n, [s * lu, t * lv]);
            }
        }
        c.grid_triangles(nu, nv);
        c
    }

    /// `profile` swept along `along` in `steps` steps; each profile segment faces
    /// `segment × along`. Normals are averaged at interior profile points (one smooth chart).
    pub fn extrusion(profile: &[Vec3], along: Vec3, steps: u32) -> Chart {
        let seg_normal = |k: usize| normalize(cross(sub(profile[k + 1], profile[k]), along));
        let mut c = Chart::default();
        let la = length(along);
        let nu = (profile.len() - 1) as u32;
        for j in 0..=steps {
            let t = j as f32 / steps as f32;
            let mut arc = 0.0;
            for (k, p) in profile.iter().enumerate() {
                if k > 0 {
                    arc += length(sub(*p, profile[k - 1]));
                }
                let n = match k {
                    0 => seg_normal(0),
                    k if k == profile.len() - 1 => seg_normal(k - 1),
                    k => normalize(add(seg_normal(k - 1), seg_normal(k))),
                };
                c.vertex(add(*p, scale(along, t)), n, [arc, t * la]);
            }
        }
        c.grid_triangles(nu, steps);
        c
    }

    /// The side of a cylinder around unit `axis` from `base`, `segments` facets, smooth normals.
    pub fn cylinder_side(base: Vec3, axis: Vec3, radius: f32, height: f32, segments: u32) -> Chart {
        let (e1, e2) = basis(axis);
        let mut c = Chart::default();
        for j in 0..=1 {
            for i in 0..=segments {
                let a = i as f32 / segments as f32 * std::f32::consts::TAU;
                let radial = add(scale(e1, a.cos()), scale(e2, a.sin()));
                let p = add(add(base, scale(radial, radius)), scale(axis, height * j as f32));
                c.vertex(p, radial, [a * radius, height * j as f32]);
            }
        }
        c.grid_triangles(segments, 1);
        c
    }

    /// A disc capping a cylinder at `centre`, facing `normal`.
    pub fn disc(centre: Vec3, normal: Vec3, radius: f32, segments: u32) -> Chart {
        let (e1, e2) = basis(normal);
        let mut c = Chart::default();
        let mid = c.vertex(centre, normal, [radius, radius]);
        for i in 0..segments {
            let a = i as f32 / segments as f32 * std::f32::consts::TAU;
            let (x, y) = (a.cos() * radius, a.sin() * radius);
            c.vertex(add(centre, add(scale(e1, x), scale(e2, y))), normal, [radius + x, radius + y]);
        }
        for i in 0..segments {
            c.triangles.push([mid, 1 + i, 1 + (i + 1) % segments]);
        }
        c
    }

    /// The six faces of an axis-aligned box, each its own chart, facing outwards.
    pub fn cuboid(min: Vec3, max: Vec3) -> Vec<Chart> {
        let [x0, y0, z0] = min;
        let [dx, dy, dz] = sub(max, min);
        let cells = |l: f32| ((l / 1.5).ceil() as u32).max(1);
        vec![
            Chart::quad([x0, y0, z0 + dz], [dx, 0.0, 0.0], [0.0, dy, 0.0], cells(dx), cells(dy)), // +z
            Chart::quad([x0 + dx, y0, z0], [-dx, 0.0, 0.0], [0.0, dy, 0.0], cells(dx), cells(dy)), // -z
            Chart::quad([x0 + dx, y0, z0 + dz], [0.0, 0.0, -dz], [0.0, dy, 0.0], cells(dz), cells(dy)), // +x
            Chart::quad([x0, y0, z0], [0.0, 0.0, dz], [0.0, dy, 0.0], cells(dz), cells(dy)),      // -x
            Chart::quad([x0, y0 + dy, z0 + dz], [dx, 0.0, 0.0], [0.0, 0.0, -dz], cells(dx), cells(dz)), // +y
            Chart::quad([x0, y0, z0], [dx, 0.0, 0.0], [0.0, 0.0, dz], cells(dx), cells(dz)),      // -y
        ]
    }

    /// A flat polygon, its corners counter-clockwise seen from the side it faces (convex or
    /// not, without holes), cut into triangles by ear clipping.
    pub fn polygon(corners: &[Vec3]) -> Chart {
        let n = newell_normal(corners);
        let (e1, e2) = basis(n);
        let mut c = Chart::default();
        for p in corners {
            c.vertex(*p, n, [dot(*p, e1), dot(*p, e2)]);
        }
        c.triangles = ear_clip(&c.coords);
        c
    }

    /// The band of quads between the polylines `a` and `b` (the same length), each quad
    /// `a[i], b[i], b[i + 1], a[i + 1]` counter-clockwise seen from outside. Normals are smooth
    /// along the band, but where two neighbouring quads meet at more than [`SMOOTH_DEGREES`]
    /// the band is cut into separate charts with a hard edge. Each chart is unfolded flat
    /// triangle by triangle, keeping every edge's length: exact where the band is developable
    /// (a plane, a cylinder, a cone), nearly so for the gently twisted quads of a loft.
    pub fn band(a: &[Vec3], b: &[Vec3]) -> Vec<Chart> {
        assert_eq!(a.len(), b.len(), "a band joins polylines of one length");
        let quad_normal = |i: usize| normalize(cross(sub(b[i + 1], a[i]), sub(a[i + 1], b[i])));
        let normals: Vec<Vec3> = (0..a.len() - 1).map(quad_normal).collect();
        let smooth = SMOOTH_DEGREES.to_radians().cos();
        let mut charts = Vec::new();
        let mut start = 0;
        for q in 1..=normals.len() {
            if q < normals.len() && dot(normals[q - 1], normals[q]) >= smooth {
                continue;
            }
            charts.push(Chart::band_run(a, b, &normals, start, q));
            start = q;
        }
        charts
    }

    /// Quads `first..end` of a band, with normals averaged between the run's quads.
    fn band_run(a: &[Vec3], b: &[Vec3], normals: &[Vec3], first: usize, end: usize) -> Chart {
        let normal_at = |i: usize| {
            let before = if i > first { normals[i - 1] } else { [0.0; 3] };
            let after = if i < end { normals[i] } else { [0.0; 3] };
            normalize(add(before, after))
        };
        let mut c = Chart::default();
        let (mut pa, mut pb) = ([0.0, 0.0], [length(sub(b[first], a[first])), 0.0]);
        let mut ia = c.vertex(a[first], normal_at(first), pa);
        let mut ib = c.vertex(b[first], normal_at(first), pb);
        for i in first..end {
            let nb = unfold(pa, pb, length(sub(b[i + 1], a[i])), length(sub(b[i + 1], b[i])));
            let na = unfold(pa, nb, length(sub(a[i + 1], a[i])), length(sub(a[i + 1], b[i + 1])));
            let jb = c.vertex(b[i + 1], normal_at(i + 1), nb);
            let ja = c.vertex(a[i + 1], normal_at(i + 1), na);
            c.triangles.push([ia, ib, jb]);
            c.triangles.push([ia, jb, ja]);
            (pa, pb, ia, ib) = (na, nb, ja, jb);
        }
        c
    }

    fn grid_triangles(&mut self, nu: u32, nv: u32) {
        let row = nu + 1;
        for j in 0..nv {
            for i in 0..nu {
                let a = j * row + i;
                let (b, c, d) = (a + 1, a + row + 1, a + row);
                self.triangles.push([a, b, c]);
                self.triangles.push([a, c, d]);
            }
        }
    }

    fn area(&self) -> f32 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                0.5 * length(cross(sub(b, a), sub(c, a)))
            })
            .sum()
    }

    fn extent(&self) -> ([f32; 2], [f32; 2]) {
        let mut lo = [f32::MAX; 2];
        let mut hi = [f32::MIN; 2];
        for c in &self.coords {
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        (lo, hi)
    }
}

/// Largest angle between neighbouring quads of a [`Chart::band`] or segments of a [`lathe`]
/// profile that is shaded smooth, degrees; beyond it the edge is hard.
pub const SMOOTH_DEGREES: f32 = 35.0;

/// A closed solid swept through `rings`: each ring a closed polygon of the same number of
/// corners, counter-clockwise seen from beyond the last ring looking back, so the bands face
/// outwards. One [`Chart::band`] per ring edge, and the first and last rings capped with flat
/// polygons (they must be planar). Corner `k` of one ring joins corner `k` of the next.
pub fn loft(rings: &[Vec<Vec3>]) -> Vec<Chart> {
    let corners = rings[0].len();
    assert!(rings.len() >= 2 && rings.iter().all(|r| r.len() == corners), "a loft joins rings of one size");
    let mut charts = Vec::new();
    for k in 0..corners {
        let a: Vec<Vec3> = rings.iter().map(|r| r[k]).collect();
        let b: Vec<Vec3> = rings.iter().map(|r| r[(k + 1) % corners]).collect();
        charts.extend(Chart::band(&a, &b));
    }
    let first: Vec<Vec3> = rings[0].iter().rev().copied().collect();
    charts.push(Chart::polygon(&first));
    charts.push(Chart::polygon(&rings[rings.len() - 1]));
    charts
}

/// A solid of revolution around unit `axis` through `base`: `profile` holds (radius, height
/// along the axis) points, walked with the solid on its left (from the axis at the bottom,
/// out and up, back to the axis at the top: a closed solid when it starts and ends at radius
/// 0). `segments` facets around. One chart per profile segment: flat rings and
/// discs are laid out as seen along the axis, the rest unrolled (angle × mean radius, distance
/// along the profile). Normals are smooth around the axis, and across profile points where
/// the profile turns by less than [`SMOOTH_DEGREES`].
pub fn lathe(base: Vec3, axis: Vec3, profile: &[[f32; 2]], segments: u32) -> Vec<Chart> {
    let (e1, e2) = basis(axis);
    let radial = |phi: f32| add(scale(e1, phi.cos()), scale(e2, phi.sin()));
    let at = |p: [f32; 2], phi: f32| add(add(base, scale(radial(phi), p[0])), scale(axis, p[1]));
    // Each segment's normal in the (radius, height) half-plane: its direction turned clockwise.
    let seg_normal = |j: usize| {
        let (dr, da) = (profile[j + 1][0] - profile[j][0], profile[j + 1][1] - profile[j][1]);
        let l = (dr * dr + da * da).sqrt();
        [da / l, -dr / l]
    };
    let smooth = SMOOTH_DEGREES.to_radians().cos();
    let normal_at = |j: usize, end: usize| {
        let own = seg_normal(j);
        let other = if end == 0 && j > 0 { Some(seg_normal(j - 1)) } else { None };
        let other = other.or_else(|| (end == 1 && j + 2 < profile.len()).then(|| seg_normal(j + 1)));
        match other {
            Some(o) if own[0] * o[0] + own[1] * o[1] >= smooth => {
                let s = [own[0] + o[0], own[1] + o[1]];
                let l = (s[0] * s[0] + s[1] * s[1]).sqrt();
                [s[0] / l, s[1] / l]
            }
            _ => own,
        }
    };
    let normal3 = |n: [f32; 2], phi: f32| normalize(add(scale(radial(phi), n[0]), scale(axis, n[1])));
    let step = std::f32::consts::TAU / segments as f32;
    let mut charts = Vec::new();
    for j in 0..profile.len() - 1 {
        let (p, q) = (profile[j], profile[j + 1]);
        if p[0] <= 0.0 && q[0] <= 0.0 {
            continue;
        }
        let (np, nq) = (normal_at(j, 0), normal_at(j, 1));
        let flat = (q[1] - p[1]).abs() < 1e-6;
        let mirror = if seg_normal(j)[1] < 0.0 { -1.0 } else { 1.0 };
        let (mid_r, slant) = ((p[0] + q[0]) * 0.5, ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt());
        let coord = |r: f32, phi: f32, s: f32| {
            if flat {
                [r * phi.cos(), mirror * r * phi.sin()]
            } else {
                [phi * mid_r, s]
            }
        };
        let mut c = Chart::default();
        if p[0] <= 0.0 || q[0] <= 0.0 {
            // A fan around the axis: a disc when flat, a cone's tip otherwise.
            let (tip, rim, rim_n, tip_n, tip_s, rim_s) =
                if p[0] <= 0.0 { (p, q, nq, np, 0.0, slant) } else { (q, p, np, nq, slant, 0.0) };
            let rim_first = c.positions.len() as u32;
            for i in 0..=segments {
                let phi = i as f32 * step;
                c.vertex(at(rim, phi), normal3(rim_n, phi), coord(rim[0], phi, rim_s));
            }
            // A disc shares one centre; a cone's tip is repeated under each facet's middle, so
            // its unrolled chart stays a row of triangles.
            let centre = flat.then(|| c.vertex(at(tip, 0.0), normal3(tip_n, 0.0), [0.0, 0.0]));
            for i in 0..segments {
                let phi = (i as f32 + 0.5) * step;
                let t =
                    centre.unwrap_or_else(|| c.vertex(at(tip, phi), normal3(tip_n, phi), coord(tip[0], phi, tip_s)));
                let (r0, r1) = (rim_first + i, rim_first + i + 1);
                c.triangles.push(if p[0] <= 0.0 { [t, r1, r0] } else { [r0, r1, t] });
            }
        } else {
            for (pt, n, s) in [(p, np, 0.0), (q, nq, slant)] {
                for i in 0..=segments {
                    let phi = i as f32 * step;
                    c.vertex(at(pt, phi), normal3(n, phi), coord(pt[0], phi, s));
                }
            }
            let row = segments + 1;
            for i in 0..segments {
                c.triangles.push([i, i + 1, row + i + 1]);
                c.triangles.push([i, row + i + 1, row + i]);
            }
        }
        charts.push(c);
    }
    charts
}

/// Where the third corner of a triangle lands when unfolded onto the plane beside the edge
/// `p → q` already placed: `to_p` and `to_q` from it, on the left of the edge (the triangle
/// `p, q, new` counter-clockwise).
fn unfold(p: [f32; 2], q: [f32; 2], to_p: f32, to_q: f32) -> [f32; 2] {
    let d = [q[0] - p[0], q[1] - p[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
    let e = [d[0] / len, d[1] / len];
    let along = (to_p * to_p - to_q * to_q + len * len) / (2.0 * len);
    let out = (to_p * to_p - along * along).max(0.0).sqrt();
    [p[0] + e[0] * along - e[1] * out, p[1] + e[1] * along + e[0] * out]
}

/// The normal of a planar polygon from its corners (Newell's method: exact for a plane,
/// robust to collinear corners).
fn newell_normal(corners: &[Vec3]) -> Vec3 {
    let mut n = [0.0; 3];
    for (i, a) in corners.iter().enumerate() {
        let b = corners[(i + 1) % corners.len()];
        n = add(n, cross(*a, b));
    }
    normalize(n)
}

/// Triangles of a simple counter-clockwise polygon, by clipping its convex corners that hold
/// no other corner.
fn ear_clip(points: &[[f32; 2]]) -> Vec<[u32; 3]> {
    let area2 = |a: [f32; 2], b: [f32; 2], c: [f32; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let mut left: Vec<usize> = (0..points.len()).collect();
    let mut out = Vec::with_capacity(points.len().saturating_sub(2));
    while left.len() > 3 {
        let n = left.len();
        let ear = (0..n).find(|&i| {
            let (a, b, c) = (points[left[(i + n - 1) % n]], points[left[i]], points[left[(i + 1) % n]]);
            area2(a, b, c) > 1e-9
                && left.iter().all(|&k| {
                    let p = points[k];
                    p == a || p == b || p == c || area2(a, b, p) < 0.0 || area2(b, c, p) < 0.0 || area2(c, a, p) < 0.0
                })
        });
        // A polygon with no clean ear (collinear corners only) falls back to its first corner.
        let i = ear.unwrap_or(0);
        out.push([left[(i + n - 1) % n], left[i], left[(i + 1) % n]].map(|k| k as u32));
        left.remove(i);
    }
    if left.len() == 3 {
        out.push([left[0], left[1], left[2]].map(|k| k as u32));
    }
    out
}

/// Collects the charts of one mesh.
#[derive(Debug, Clone, Default)]
pub struct MeshBuilder {
    pub charts: Vec<Chart>,
}

impl MeshBuilder {
    pub fn add(&mut self, chart: Chart) -> &mut Self {
        self.charts.push(chart);
        self
    }

    pub fn add_all(&mut self, charts: impl IntoIterator<Item = Chart>) -> &mut Self {
        self.charts.extend(charts);
        self
    }

    /// Pack the charts into one lightmap and join them into a mesh.
    pub fn finish(&self, name: &str) -> Mesh {
        let area: f32 = self.charts.iter().map(Chart::area).sum();
        let side = (area.sqrt() * TEXELS_PER_METRE * 1.4).max(1.0);
        let size = (side.ceil() as u32).next_power_of_two().clamp(LIGHTMAP_MIN, LIGHTMAP_MAX);
        // Start at the density that fills about half the map and shrink until everything fits.
        let mut density = (size as f32 * size as f32 * 0.5 / area.max(1e-6)).sqrt();
        let placements = loop {
            if let Some(p) = self.pack(size as f32, density) {
                break p;
            }
            density *= 0.92;
        };
        let mut mesh = Mesh {
            name: name.to_string(),
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            triangles: Vec::new(),
            lightmap_size: size,
            metres_per_uv: size as f32 / density,
        };
        for (chart, offset) in self.charts.iter().zip(placements) {
            let base = mesh.positions.len() as u32;
            let (lo, _) = chart.extent();
            for ((p, n), c) in chart.positions.iter().zip(&chart.normals).zip(&chart.coords) {
                mesh.positions.push(*p);
                mesh.normals.push(*n);
                let u = (offset[0] + (c[0] - lo[0]) * density) / size as f32;
                let v = (offset[1] + (c[1] - lo[1]) * density) / size as f32;
                mesh.uvs.push([u, v]);
            }
            mesh.triangles.extend(chart.triangles.iter().map(|t| t.map(|i| i + base)));
        }
        mesh
    }

    /// Shelf packing, tallest chart first; the texel offset of each chart, or `None` if the
    /// charts do not fit at this density.
    fn pack(&self, size: f32, density: f32) -> Option<Vec<[f32; 2]>> {
        let dims: Vec<[f32; 2]> = self
            .charts
            .iter()
            .map(|c| {
                let (lo, hi) = c.extent();
                [(hi[0] - lo[0]) * density, (hi[1] - lo[1]) * density]
            })
            .collect();
        let mut order: Vec<usize> = (0..dims.len()).collect();
        order.sort_by(|&a, &b| dims[b][1].total_cmp(&dims[a][1]).then(a.cmp(&b)));
        let mut out = vec![[0.0; 2]; dims.len()];
        let (mut x, mut y, mut shelf) = (CHART_GUTTER, CHART_GUTTER, 0.0f32);
        for i in order {
            let [w, h] = dims[i];
            if x + w + CHART_GUTTER > size {
                x = CHART_GUTTER;
                y += shelf + CHART_GUTTER;
                shelf = 0.0;
            }
            if x + w + CHART_GUTTER > size || y + h + CHART_GUTTER > size {
                return None;
            }
            // Snap to whole texels so chart edges fall on texel boundaries.
            out[i] = [x.round(), y.round()];
            x = (x + w).ceil() + CHART_GUTTER;
            shelf = shelf.max(h.ceil());
        }
        Some(out)
    }
}

impl Mesh {
    /// A mesh with nothing in it yet and no lightmap, for generators that fill the arrays
    /// themselves.
    pub fn empty(name: &str) -> Self {
        Self {
            name: name.to_string(),
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            triangles: Vec::new(),
            lightmap_size: 0,
            metres_per_uv: 1.0,
        }
    }

    /// The OBJ text with its first line replaced by `header` (for meshes with no lightmap,
    /// whose channels hold what the header says).
    pub fn to_obj_with_header(&self, header: &str) -> String {
        let text = self.to_obj();
        let body = text.split_once('\n').map_or("", |(_, rest)| rest);
        format!("# downpour generated mesh `{}`: {header}\n{body}", self.name)
    }

    /// The mesh as OBJ text: a header of `#` lines (`lightmap_size`, `metres_per_uv`), then
    /// `v`, `vt`, `vn` with one entry each per vertex, and `f a/a/a b/b/b c/c/c` faces,
    /// counter-clockwise seen from the side the normal points to.
    pub fn to_obj(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# downpour generated mesh `{}`: vt is the lightmap UV (uv1)", self.name);
        let _ = writeln!(s, "# lightmap_size {}", self.lightmap_size);
        let _ = writeln!(s, "# metres_per_uv {:.4}", self.metres_per_uv);
        let _ = writeln!(s, "o {}", self.name);
        let f = |x: f32| if x.abs() < 5e-7 { 0.0 } else { x };
        for p in &self.positions {
            let _ = writeln!(s, "v {:.5} {:.5} {:.5}", f(p[0]), f(p[1]), f(p[2]));
        }
        for t in &self.uvs {
            let _ = writeln!(s, "vt {:.6} {:.6}", f(t[0]), f(t[1]));
        }
        for n in &self.normals {
            let _ = writeln!(s, "vn {:.5} {:.5} {:.5}", f(n[0]), f(n[1]), f(n[2]));
        }
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| i + 1);
            let _ = writeln!(s, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
        }
        s
    }

    /// The volume the mesh encloses, cubic metres, if it is closed: with its corners welded by
    /// position (charts repeat the corners they share), every directed edge is used by exactly
    /// one triangle and its reverse by exactly one other. Positive when the triangles wind
    /// counter-clockwise seen from outside, as the runtime requires. `Err` says what is open.
    pub fn enclosed_volume(&self) -> Result<f32, String> {
        let key = |p: Vec3| p.map(|x| (x / WELD_METRES).round() as i64);
        let mut ids = std::collections::BTreeMap::new();
        let welded: Vec<usize> = self
            .positions
            .iter()
            .map(|p| {
                let next = ids.len();
                *ids.entry(key(*p)).or_insert(next)
            })
            .collect();
        let mut edges = std::collections::BTreeMap::<(usize, usize), u32>::new();
        let mut volume = 0.0f64;
        for t in &self.triangles {
            let w = t.map(|i| welded[i as usize]);
            for k in 0..3 {
                if w[k] != w[(k + 1) % 3] {
                    *edges.entry((w[k], w[(k + 1) % 3])).or_default() += 1;
                }
            }
            let [a, b, c] = t.map(|i| self.positions[i as usize].map(f64::from));
            let ab = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            volume += (ab[0] * c[0] + ab[1] * c[1] + ab[2] * c[2]) / 6.0;
        }
        for (&(a, b), &count) in &edges {
            let back = edges.get(&(b, a)).copied().unwrap_or(0);
            if count != 1 || back != 1 {
                let p = self.positions[welded.iter().position(|&w| w == a).unwrap_or(0)];
                return Err(format!(
                    "`{}`: an edge from {p:?} is used {count} times one way and {back} the other",
                    self.name
                ));
            }
        }
        Ok(volume as f32)
    }
}

/// Corners closer than this are one corner to [`Mesh::enclosed_volume`], metres.
const WELD_METRES: f32 = 1e-4;

pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn scale(a: Vec3, s: f32) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
pub fn length(a: Vec3) -> f32 {
    dot(a, a).sqrt()
}
pub fn normalize(a: Vec3) -> Vec3 {
    let l = length(a);
    if l > 0.0 {
        scale(a, 1.0 / l)
    } else {
        [0.0, 1.0, 0.0]
    }
}

/// Two unit vectors with `(e1, e2, axis)` right-handed.
pub fn basis(axis: Vec3) -> (Vec3, Vec3) {
    let helper = if axis[1].abs() < 0.9 { [0.0, 1.0, 0.0] } else { [1.0, 0.0, 0.0] };
    let e1 = normalize(cross(helper, axis));
    let e2 = cross(axis, e1);
    (e1, e2)
}
