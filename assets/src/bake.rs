//! CPU lightmap baking: for every object of a scene, an HDR lightmap (RGBS in an RGBA8 PNG)
//! and a two-channel lightning lightmap, over the object's lightmap UV charts.
//!
//! What a lightmap texel holds (linear, lightmap radiance units, clamped to
//! `[0, scene.lightmap_range]`):
//!
//! * every light with `bake = true` (by default every light but the shadow caster, which the
//!   runtime lights dynamically): point lights `colour · intensity · (1 − min(d²/r², 1))² ·
//!   max(n·l, 0)`, the window of `includes/lighting.glsl`'s `light_points`; spot lights the
//!   same times `smoothstep(cos cone, cos 0.8·cone, −l·direction)`; directional lights
//!   `colour · intensity · max(n·l, 0)`; each times the visibility of a shadow ray against every
//!   triangle of the objects with `casts_shadow`;
//! * `scene.ambient` times ambient occlusion: the unoccluded fraction of [`BakeOptions::ao_rays`]
//!   stratified cosine-weighted rays no longer than [`AO_DISTANCE`], against every object.
//!
//! **RGBS** (as `rgbs_encode`/`rgbs_decode` of `includes/hdr.glsl`): with range R, alpha picks
//! one of four scales `s = 1 + a·(R − 1)`, `a ∈ {0, 1/3, 2/3, 1}` (bytes 0, 85, 170, 255) — the
//! smallest that holds the brightest channel — and `rgb = round(255 · c / s)`; the decode is
//! `rgb/255 · (1 + alpha/255 · (R − 1))`. The PNG is linear data: load it as UNORM, not sRGB.
//!
//! The **lightning lightmap** is RGBA8 with `r` = channel 0, `g` = channel 1, `b` = 0,
//! `a` = 255: channel i is `round(255 · max(n·dᵢ, 0) · visibility)` for the direction dᵢ
//! towards flash i (`lightning.directions`), so flashes cast shadows aligned with them.
//!
//! Charts are dilated by [`DILATE_TEXELS`] into the packing gutter so bilinear filtering does
//! not pull in black. Every texel's random numbers are seeded from the object's index and the
//! texel's index, and texels are computed independently, so the output is the same bytes
//! whatever the number of threads.

use std::ops::Range;
use std::path::{Path, PathBuf};

use downpour_dsl::scene::{Light, LightKind, Scene};
use downpour_dsl::{Diagnostic, Diagnostics};
use rayon::prelude::*;

use crate::geometry::{add, basis, cross, dot, length, normalize, scale, sub, Vec3, TEXELS_PER_METRE};

/// Length of ambient-occlusion rays, metres.
pub const AO_DISTANCE: f32 = 1.5;
/// Texels each chart is grown by.
pub const DILATE_TEXELS: usize = 2;
/// Origin offset of secondary rays along the normal, metres.
const RAY_BIAS: f32 = 2e-3;

#[derive(Debug, Clone)]
pub struct BakeOptions {
    /// Threads to bake with; `None` uses rayon's default. The output does not depend on it.
    pub threads: Option<usize>,
    /// Ambient-occlusion rays per texel (rounded up to a multiple of 8 for stratification).
    pub ao_rays: u32,
}

impl Default for BakeOptions {
    fn default() -> Self {
        Self { threads: None, ao_rays: 32 }
    }
}

/// A baked object: decoded values before encoding, and the encoded texels.
#[derive(Debug, Clone)]
pub struct BakedObject {
    pub name: String,
    pub size: usize,
    /// Linear lightmap value per texel, row-major from the top row.
    pub light: Vec<[f32; 3]>,
    /// Lightning channels per texel, 0..1.
    pub lightning: Vec<[f32; 2]>,
    /// The world position at each covered texel's centre (before dilation).
    pub points: Vec<Option<Vec3>>,
}

/// What a bake wrote.
#[derive(Debug, Clone, Default)]
pub struct BakeReport {
    pub files: Vec<PathBuf>,
    pub texels: usize,
}

/// An object's mesh in world space.
struct WorldMesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<[f32; 2]>,
    triangles: Vec<[u32; 3]>,
    lightmap_size: usize,
}

/// Bake every object of `scene` that names a lightmap or a lightning lightmap and write the PNGs
/// (atomically, each through a temporary file beside it).
pub fn bake_scene(scene: &Scene, options: &BakeOptions) -> Result<BakeReport, Diagnostics> {
    let baked = bake_objects(scene, options)?;
    let mut report = BakeReport::default();
    let mut diags = Diagnostics::default();
    for (object, baked) in scene.objects.iter().zip(&baked) {
        report.texels += baked.size * baked.size;
        let outputs = [
            (object.lightmap.as_ref(), encode_rgbs(&baked.light, scene.lightmap_range)),
            (object.lightning_lightmap.as_ref(), encode_lightning(&baked.lightning)),
        ];
        for (path, bytes) in outputs {
            let Some(path) = path else { continue };
            match write_png(path, baked.size as u32, &bytes) {
                Ok(()) => report.files.push(path.clone()),
                Err(e) => diags.push(Diagnostic::plain(format!("cannot write lightmap `{}`: {e}", path.display()))),
            }
        }
    }
    if diags.is_empty() {
        Ok(report)
    } else {
        Err(diags)
    }
}

/// Bake every object of `scene` in memory, in scene order.
pub fn bake_objects(scene: &Scene, options: &BakeOptions) -> Result<Vec<BakedObject>, Diagnostics> {
    let meshes = load_world_meshes(scene)?;
    let bvh = Bvh::build(&meshes, &scene.objects.iter().map(|o| o.casts_shadow).collect::<Vec<_>>());
    let work = || -> Vec<BakedObject> {
        meshes.iter().enumerate().map(|(i, mesh)| bake_object(scene, i, mesh, &bvh, options)).collect()
    };
    match options.threads {
        None => Ok(work()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map(|pool| pool.install(work))
            .map_err(|e| Diagnostic::plain(format!("cannot start {n} bake threads: {e}")).into()),
    }
}

fn load_world_meshes(scene: &Scene) -> Result<Vec<WorldMesh>, Diagnostics> {
    let mut diags = Diagnostics::default();
    let mut out = Vec::new();
    for o in &scene.objects {
        let span: Range<usize> = o.spans.mesh.clone();
        let fail = |msg: String| Diagnostic::at(&scene.file, span.clone(), msg).with_label("this mesh");
        let text = match downpour_dsl::files::read_regular(&o.mesh, downpour_dsl::files::MAX_MESH_BYTES)
            .map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
        {
            Ok(t) => t,
            Err(e) => {
                diags.push(fail(format!("object `{}`: cannot read mesh `{}`: {e}", o.name, o.mesh.display())));
                continue;
            }
        };
        // The renderer's reader: a file it would refuse is refused here, at the same line.
        let mesh = match downpour_dsl::mesh::parse_obj(&text) {
            Ok(mesh) => mesh,
            Err(e) => {
                diags.push(fail(format!("object `{}`: mesh `{}`: {e}", o.name, o.mesh.display())));
                continue;
            }
        };
        let mut local =
            WorldMesh { positions: vec![], normals: vec![], uvs: vec![], triangles: vec![], lightmap_size: 0 };
        let Some(corners) =
            mesh.triangles.iter().flatten().map(|&(p, n, uv)| Some((p, n?, uv?))).collect::<Option<Vec<_>>>()
        else {
            diags.push(fail(format!(
                "object `{}`: mesh `{}` needs a normal and a lightmap UV (`vt`) on every vertex",
                o.name,
                o.mesh.display()
            )));
            continue;
        };
        for (p, n, uv) in corners {
            local.positions.push(p);
            local.normals.push(n);
            local.uvs.push(uv);
        }
        local.triangles = (0..mesh.triangles.len() as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        let transform = Transform::new(o.position, o.rotation, o.scale);
        for p in &mut local.positions {
            *p = transform.point(*p);
        }
        for n in &mut local.normals {
            *n = transform.normal(*n);
        }
        local.lightmap_size = header_value(&text, "lightmap_size")
            .map(|s| s as usize)
            .unwrap_or_else(|| default_size(&local))
            .clamp(4, 4096);
        out.push(local);
    }
    if diags.is_empty() {
        Ok(out)
    } else {
        Err(diags)
    }
}

/// A `# key value` header line of a generated OBJ file.
fn header_value(text: &str, key: &str) -> Option<f32> {
    text.lines()
        .take_while(|l| l.starts_with('#'))
        .find_map(|l| l.trim_start_matches('#').trim().strip_prefix(key).and_then(|v| v.trim().parse().ok()))
}

fn default_size(mesh: &WorldMesh) -> usize {
    let area: f32 = mesh.triangles.iter().map(|t| tri_area(t.map(|i| mesh.positions[i as usize]))).sum();
    ((area.sqrt() * TEXELS_PER_METRE * 1.4).ceil() as usize).next_power_of_two().clamp(64, 256)
}

fn tri_area([a, b, c]: [Vec3; 3]) -> f32 {
    0.5 * length(cross(sub(b, a), sub(c, a)))
}

/// Scale, then rotate about X, Y and Z in that order (`R = Rz·Ry·Rx`), then translate.
#[derive(Debug, Clone, Copy)]
pub struct Transform {
    rows: [Vec3; 3],
    scale: Vec3,
    offset: Vec3,
}

impl Transform {
    pub fn new(position: Vec3, rotation_degrees: Vec3, scale: Vec3) -> Self {
        let [x, y, z] = rotation_degrees.map(f32::to_radians);
        let (sx, cx, sy, cy, sz, cz) = (x.sin(), x.cos(), y.sin(), y.cos(), z.sin(), z.cos());
        let rows = [
            [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
            [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
            [-sy, cy * sx, cy * cx],
        ];
        Self { rows, scale, offset: position }
    }

    fn rotate(&self, v: Vec3) -> Vec3 {
        [dot(self.rows[0], v), dot(self.rows[1], v), dot(self.rows[2], v)]
    }

    pub fn point(&self, p: Vec3) -> Vec3 {
        add(self.rotate([p[0] * self.scale[0], p[1] * self.scale[1], p[2] * self.scale[2]]), self.offset)
    }

    /// Normals go through the inverse transpose: divide by the scale, then rotate.
    pub fn normal(&self, n: Vec3) -> Vec3 {
        normalize(self.rotate([n[0] / self.scale[0], n[1] / self.scale[1], n[2] / self.scale[2]]))
    }
}

/// One texel's surface point.
#[derive(Clone, Copy)]
struct Sample {
    position: Vec3,
    normal: Vec3,
}

fn bake_object(scene: &Scene, index: usize, mesh: &WorldMesh, bvh: &Bvh, options: &BakeOptions) -> BakedObject {
    let size = mesh.lightmap_size;
    let samples = rasterize(mesh, size);
    let lights: Vec<&Light> = scene.lights.iter().filter(|l| l.bake).collect();
    let strata = options.ao_rays.div_ceil(8).max(1);
    let range = scene.lightmap_range;
    let texels: Vec<([f32; 3], [f32; 2])> = samples
        .par_iter()
        .enumerate()
        .map(|(t, s)| match s {
            None => ([0.0; 3], [0.0; 2]),
            Some(s) => {
                let mut rng = Rng::new(((index as u64) << 32) ^ t as u64);
                let mut c = [0.0f32; 3];
                for l in &lights {
                    c = add(c, direct(l, s, bvh));
                }
                let ao = occlusion(s, bvh, strata, &mut rng);
                c = add(c, scale(scene.ambient, ao));
                let flash = scene.lightning.directions.map(|d| {
                    let ndl = dot(s.normal, d);
                    if ndl > 0.0 && !bvh.occluded(offset(s, d), d, f32::INFINITY, true) {
                        ndl
                    } else {
                        0.0
                    }
                });
                (c.map(|x| x.clamp(0.0, range)), flash)
            }
        })
        .collect();
    let covered: Vec<bool> = samples.iter().map(Option::is_some).collect();
    let points = samples.iter().map(|s| s.map(|s| s.position)).collect();
    let mut light: Vec<[f32; 3]> = texels.iter().map(|t| t.0).collect();
    let mut lightning: Vec<[f32; 2]> = texels.iter().map(|t| t.1).collect();
    dilate(&mut light, &covered, size);
    dilate(&mut lightning, &covered, size);
    let name = scene.objects[index].name.clone();
    BakedObject { name, size, light, lightning, points }
}

fn offset(s: &Sample, dir: Vec3) -> Vec3 {
    add(add(s.position, scale(s.normal, RAY_BIAS)), scale(dir, RAY_BIAS))
}

/// The light a baked light adds at a surface point, shadowed.
fn direct(l: &Light, s: &Sample, bvh: &Bvh) -> Vec3 {
    let radiance = scale(l.color, l.intensity);
    let (dir, dist, factor) = match l.kind {
        LightKind::Directional => (scale(l.direction, -1.0), f32::INFINITY, 1.0),
        LightKind::Point | LightKind::Spot => {
            let to = sub(l.position, s.position);
            let d2 = dot(to, to);
            let x = (d2 / (l.radius * l.radius)).min(1.0);
            let mut f = (1.0 - x) * (1.0 - x);
            let dir = normalize(to);
            if l.kind == LightKind::Spot {
                let outer = l.cone.to_radians().cos();
                let inner = (0.8 * l.cone).to_radians().cos();
                f *= smoothstep(outer, inner, -dot(dir, l.direction));
            }
            (dir, d2.sqrt(), f)
        }
    };
    let ndl = dot(s.normal, dir);
    if ndl <= 0.0 || factor <= 0.0 {
        return [0.0; 3];
    }
    if bvh.occluded(offset(s, dir), dir, dist - 2.0 * RAY_BIAS, true) {
        return [0.0; 3];
    }
    scale(radiance, ndl * factor)
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Unoccluded fraction of `8 · strata` stratified cosine-weighted rays.
fn occlusion(s: &Sample, bvh: &Bvh, strata: u32, rng: &mut Rng) -> f32 {
    let (e1, e2) = basis(s.normal);
    let (nu, nv) = (8, strata);
    let mut open = 0;
    for i in 0..nu {
        for j in 0..nv {
            let u1 = (i as f32 + rng.next()) / nu as f32;
            let u2 = (j as f32 + rng.next()) / nv as f32;
            let r = u1.sqrt();
            let phi = std::f32::consts::TAU * u2;
            let local = [r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt()];
            let dir = add(add(scale(e1, local[0]), scale(e2, local[1])), scale(s.normal, local[2]));
            if !bvh.occluded(offset(s, dir), dir, AO_DISTANCE, false) {
                open += 1;
            }
        }
    }
    open as f32 / (nu * nv) as f32
}

/// The surface point at the centre of every texel that a triangle covers (the first triangle
/// in mesh order wins where charts touch).
fn rasterize(mesh: &WorldMesh, size: usize) -> Vec<Option<Sample>> {
    let mut out = vec![None; size * size];
    let sz = size as f32;
    for t in &mesh.triangles {
        let [i0, i1, i2] = t.map(|i| i as usize);
        let uv = [mesh.uvs[i0], mesh.uvs[i1], mesh.uvs[i2]].map(|u| [u[0] * sz, u[1] * sz]);
        let area = edge(uv[0], uv[1], uv[2]);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = uv.iter().map(|u| u[0]).fold(f32::MAX, f32::min).floor().max(0.0) as usize;
        let x1 = (uv.iter().map(|u| u[0]).fold(f32::MIN, f32::max).ceil() as usize).min(size);
        let y0 = uv.iter().map(|u| u[1]).fold(f32::MAX, f32::min).floor().max(0.0) as usize;
        let y1 = (uv.iter().map(|u| u[1]).fold(f32::MIN, f32::max).ceil() as usize).min(size);
        for y in y0..y1 {
            for x in x0..x1 {
                let p = [x as f32 + 0.5, y as f32 + 0.5];
                let w = [edge(uv[1], uv[2], p) / area, edge(uv[2], uv[0], p) / area, edge(uv[0], uv[1], p) / area];
                if w.iter().any(|w| *w < -1e-5) || out[y * size + x].is_some() {
                    continue;
                }
                let lerp = |a: Vec3, b: Vec3, c: Vec3| add(add(scale(a, w[0]), scale(b, w[1])), scale(c, w[2]));
                let position = lerp(mesh.positions[i0], mesh.positions[i1], mesh.positions[i2]);
                let normal = normalize(lerp(mesh.normals[i0], mesh.normals[i1], mesh.normals[i2]));
                out[y * size + x] = Some(Sample { position, normal });
            }
        }
    }
    out
}

fn edge(a: [f32; 2], b: [f32; 2], p: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Grow covered texels outwards: each pass fills an empty texel with the mean of its covered
/// 8-neighbours from the pass before.
fn dilate<const N: usize>(values: &mut [[f32; N]], covered: &[bool], size: usize) {
    let mut filled = covered.to_vec();
    for _ in 0..DILATE_TEXELS {
        let before = filled.clone();
        let snapshot = values.to_vec();
        for y in 0..size {
            for x in 0..size {
                if before[y * size + x] {
                    continue;
                }
                let mut sum = [0.0f32; N];
                let mut n = 0;
                for (dx, dy) in [(-1i32, -1i32), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx < 0 || ny < 0 || nx >= size as i32 || ny >= size as i32 {
                        continue;
                    }
                    let k = ny as usize * size + nx as usize;
                    if before[k] {
                        for c in 0..N {
                            sum[c] += snapshot[k][c];
                        }
                        n += 1;
                    }
                }
                if n > 0 {
                    values[y * size + x] = sum.map(|s| s / n as f32);
                    filled[y * size + x] = true;
                }
            }
        }
    }
}

/// RGBS-encode linear values into RGBA8 texels (see the module documentation).
pub fn encode_rgbs(values: &[[f32; 3]], range: f32) -> Vec<u8> {
    let r = range.max(1.0);
    let mut out = Vec::with_capacity(values.len() * 4);
    for v in values {
        let v = v.map(|x| if x.is_finite() { x.clamp(0.0, r) } else { 0.0 });
        let peak = v[0].max(v[1]).max(v[2]);
        let steps = if r > 1.0 {
            ((((peak - 1.0) / (r - 1.0)).clamp(0.0, 1.0) * 3.0) - 1e-4).ceil().clamp(0.0, 3.0)
        } else {
            0.0
        };
        let s = 1.0 + steps / 3.0 * (r - 1.0);
        out.extend(v.map(|x| ((x / s).clamp(0.0, 1.0) * 255.0).round() as u8));
        out.push((steps as u8) * 85);
    }
    out
}

/// The decode of [`encode_rgbs`], `rgbs_decode` in `includes/hdr.glsl`.
pub fn decode_rgbs(texel: [u8; 4], range: f32) -> [f32; 3] {
    let s = 1.0 + texel[3] as f32 / 255.0 * (range.max(1.0) - 1.0);
    [0, 1, 2].map(|c| texel[c] as f32 / 255.0 * s)
}

fn encode_lightning(values: &[[f32; 2]]) -> Vec<u8> {
    values
        .iter()
        .flat_map(|v| {
            let [a, b] = v.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8);
            [a, b, 0, 255]
        })
        .collect()
}

fn write_png(path: &Path, size: u32, rgba: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, size, size);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(rgba).map_err(std::io::Error::other)?;
    }
    let tmp = path.with_extension("png.tmp");
    std::fs::write(&tmp, &bytes)?;
    std::fs::rename(&tmp, path)
}

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A bounding-volume hierarchy over every scene triangle, for any-hit visibility queries.
struct Bvh {
    nodes: Vec<Node>,
    triangles: Vec<Tri>,
}

struct Tri {
    v: [Vec3; 3],
    casts_shadow: bool,
}

struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first triangle and count; inner: `count == 0` and `first` is the right child.
    first: u32,
    count: u32,
}

impl Bvh {
    fn build(meshes: &[WorldMesh], casts_shadow: &[bool]) -> Bvh {
        let mut triangles = Vec::new();
        for (m, &shadow) in meshes.iter().zip(casts_shadow) {
            for t in &m.triangles {
                triangles.push(Tri { v: t.map(|i| m.positions[i as usize]), casts_shadow: shadow });
            }
        }
        let mut bvh = Bvh { nodes: Vec::new(), triangles: Vec::new() };
        let mut order: Vec<usize> = (0..triangles.len()).collect();
        if !order.is_empty() {
            bvh.split_range(&triangles, &mut order, 0);
        }
        let mut slots: Vec<Option<Tri>> = triangles.into_iter().map(Some).collect();
        bvh.triangles = order.iter().filter_map(|&i| slots[i].take()).collect();
        bvh
    }

    fn split_range(&mut self, tris: &[Tri], order: &mut [usize], start: usize) -> usize {
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        let (mut clo, mut chi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for &i in order.iter() {
            let c = centroid(&tris[i]);
            for k in 0..3 {
                clo[k] = clo[k].min(c[k]);
                chi[k] = chi[k].max(c[k]);
                for v in &tris[i].v {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
        }
        let index = self.nodes.len();
        self.nodes.push(Node { lo, hi, first: start as u32, count: order.len() as u32 });
        if order.len() <= 4 {
            return index;
        }
        let axis = (0..3).max_by(|&a, &b| (chi[a] - clo[a]).total_cmp(&(chi[b] - clo[b]))).unwrap_or(0);
        order.sort_by(|&a, &b| centroid(&tris[a])[axis].total_cmp(&centroid(&tris[b])[axis]).then(a.cmp(&b)));
        let mid = order.len() / 2;
        let (left, right) = order.split_at_mut(mid);
        self.split_range(tris, left, start);
        let r = self.split_range(tris, right, start + mid);
        self.nodes[index].first = r as u32;
        self.nodes[index].count = 0;
        index
    }

    /// Whether anything lies along `origin + t·dir` for `0 < t < max`; `shadow` rays see only
    /// the triangles of shadow-casting objects.
    fn occluded(&self, origin: Vec3, dir: Vec3, max: f32, shadow: bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let inv = dir.map(|d| 1.0 / d);
        let mut stack = [0usize; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top];
            let node = &self.nodes[index];
            if !slab(node, origin, inv, max) {
                continue;
            }
            if node.count > 0 {
                let tris = &self.triangles[node.first as usize..(node.first + node.count) as usize];
                if tris.iter().any(|t| (!shadow || t.casts_shadow) && hit(t, origin, dir, max)) {
                    return true;
                }
            } else if top + 2 <= stack.len() {
                // The left child is stored right after its parent.
                stack[top] = index + 1;
                stack[top + 1] = node.first as usize;
                top += 2;
            }
        }
        false
    }
}

fn centroid(t: &Tri) -> Vec3 {
    scale(add(add(t.v[0], t.v[1]), t.v[2]), 1.0 / 3.0)
}

fn slab(node: &Node, o: Vec3, inv: Vec3, max: f32) -> bool {
    let (mut t0, mut t1) = (0.0f32, max);
    for k in 0..3 {
        let a = (node.lo[k] - o[k]) * inv[k];
        let b = (node.hi[k] - o[k]) * inv[k];
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        // NaN (a zero direction component exactly on a slab plane) keeps the interval open.
        if near > t0 {
            t0 = near;
        }
        if far < t1 {
            t1 = far;
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Möller–Trumbore, both faces.
fn hit(t: &Tri, o: Vec3, d: Vec3, max: f32) -> bool {
    let e1 = sub(t.v[1], t.v[0]);
    let e2 = sub(t.v[2], t.v[0]);
    let p = cross(d, e2);
    let det = dot(e1, p);
    if det.abs() < 1e-12 {
        return false;
    }
    let inv = 1.0 / det;
    let s = sub(o, t.v[0]);
    let u = dot(s, p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let dist = dot(e2, q) * inv;
    dist > 0.0 && dist < max
}
