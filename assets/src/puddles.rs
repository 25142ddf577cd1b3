//! The ToyShop road's puddle depth map (chapter section 3.7, Figure 29): where the rain stands
//! and how deep, as an artist would paint it, here a few soft blobs placed in world metres.
//!
//! The material samples the map with the road's `uv1`, which is its lightmap layout (the
//! mesh convention in the crate docs), so the generator rasterises every road triangle into
//! the map and evaluates the blobs at the world position of each texel. Texels between charts
//! take their neighbours' values, so filtering at a chart's edge does not darken it.

use std::io;
use std::path::Path;

use crate::geometry::Mesh;
use crate::toyshop;

/// Side of the puddle map, texels.
pub const PUDDLE_MAP_SIZE: u32 = 128;

/// A puddle: centre (x, z) in metres, radii along x and z, depth at the centre (0..1).
struct Blob {
    x: f32,
    z: f32,
    rx: f32,
    rz: f32,
    depth: f32,
}

/// The road's puddles: in the gutters and the ruts, where the camera sees them.
const BLOBS: [Blob; 6] = [
    Blob { x: -6.5, z: -2.9, rx: 2.2, rz: 0.9, depth: 1.0 },
    Blob { x: -3.0, z: 1.4, rx: 1.6, rz: 1.1, depth: 0.9 },
    Blob { x: 0.5, z: -1.2, rx: 2.4, rz: 1.3, depth: 1.0 },
    Blob { x: 3.5, z: 3.0, rx: 2.0, rz: 0.7, depth: 0.8 },
    Blob { x: -10.0, z: 0.3, rx: 1.5, rz: 1.5, depth: 0.85 },
    Blob { x: 7.0, z: -0.5, rx: 1.8, rz: 1.2, depth: 0.9 },
];

/// Puddle depth at world (x, z): the deepest blob, each a smooth dome falling to 0 at its rim.
pub fn depth_at(x: f32, z: f32) -> f32 {
    BLOBS
        .iter()
        .map(|b| {
            let d2 = ((x - b.x) / b.rx).powi(2) + ((z - b.z) / b.rz).powi(2);
            let t = (1.0 - d2).max(0.0);
            b.depth * t * t * (3.0 - 2.0 * t)
        })
        .fold(0.0, f32::max)
}

/// The depth map of `mesh` (its uv layout): grey levels, row-major, `size` × `size`.
pub fn depth_map(mesh: &Mesh, size: u32) -> Vec<u8> {
    let n = size as usize;
    let mut value: Vec<Option<f32>> = vec![None; n * n];
    for tri in &mesh.triangles {
        let p = tri.map(|i| mesh.positions[i as usize]);
        let uv = tri.map(|i| mesh.uvs[i as usize]);
        let t = uv.map(|[u, v]| [u * size as f32, v * size as f32]);
        let lo = |k: usize| t.iter().map(|c| c[k]).fold(f32::MAX, f32::min).floor().max(0.0) as usize;
        let hi = |k: usize| (t.iter().map(|c| c[k]).fold(f32::MIN, f32::max).ceil() as usize).min(n);
        let area = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1]);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in lo(1)..hi(1) {
            for x in lo(0)..hi(0) {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let edge =
                    |a: [f32; 2], b: [f32; 2]| ((b[0] - a[0]) * (py - a[1]) - (px - a[0]) * (b[1] - a[1])) / area;
                let (w0, w1, w2) = (edge(t[1], t[2]), edge(t[2], t[0]), edge(t[0], t[1]));
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let wx = w0 * p[0][0] + w1 * p[1][0] + w2 * p[2][0];
                let wz = w0 * p[0][2] + w1 * p[1][2] + w2 * p[2][2];
                value[y * n + x] = Some(depth_at(wx, wz));
            }
        }
    }
    // Grow the charts into their gutters, a few texels, from the covered neighbours.
    for _ in 0..3 {
        let before = value.clone();
        for y in 0..n {
            for x in 0..n {
                if before[y * n + x].is_some() {
                    continue;
                }
                let mut sum = 0.0;
                let mut count = 0;
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (sx, sy) = (x as i32 + dx, y as i32 + dy);
                    if (0..n as i32).contains(&sx) && (0..n as i32).contains(&sy) {
                        if let Some(v) = before[sy as usize * n + sx as usize] {
                            sum += v;
                            count += 1;
                        }
                    }
                }
                if count > 0 {
                    value[y * n + x] = Some(sum / count as f32);
                }
            }
        }
    }
    value.iter().map(|v| (v.unwrap_or(0.0).clamp(0.0, 1.0) * 255.0).round() as u8).collect()
}

/// The road mesh's depth map, encoded as an 8-bit grey PNG.
pub fn road_puddles_png() -> io::Result<Vec<u8>> {
    let road = toyshop::toyshop_meshes()
        .into_iter()
        .find(|m| m.name == "road")
        .ok_or_else(|| io::Error::other("the toyshop has no road mesh"))?;
    let grey = depth_map(&road, PUDDLE_MAP_SIZE);
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, PUDDLE_MAP_SIZE, PUDDLE_MAP_SIZE);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(io::Error::other)?;
    writer.write_image_data(&grey).map_err(io::Error::other)?;
    writer.finish().map_err(io::Error::other)?;
    Ok(bytes)
}

/// Writes `toyshop/textures/road_puddles.png` under `scenes`.
pub fn write_road_puddles(scenes: &Path) -> io::Result<std::path::PathBuf> {
    crate::write_generated(scenes.join("toyshop/textures/road_puddles.png"), road_puddles_png()?)
}
