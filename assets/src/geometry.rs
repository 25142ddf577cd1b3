//! Meshes built from charts, with a lightmap UV layout, written as OBJ.
//!
//! A [`Chart`] is a connected piece of surface that unrolls flat without distortion (a quad
//! grid, an extruded profile, a cylinder's side, a cap), with coordinates in metres on that
//! flat piece. [`MeshBuilder::finish`] packs the charts of one mesh into a square lightmap at
//! one texel density (shelf packing, tallest first, with a gutter of [`CHART_GUTTER`] texels
//! around each chart so the baker can dilate without bleeding) and turns chart coordinates
//! into `vt`. Everything is deterministic: the same calls give the same bytes.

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
}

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
