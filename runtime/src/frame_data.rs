//! What the shaders read each frame and each draw, in the std140 layouts the generated code
//! declares (`downpour_dsl::codegen::FRAME_GLOBALS`, `DRAW_DATA`, and each material's
//! parameter block from its reflection), and the scene animation they are sampled from: the
//! camera path and the lightning timeline at a frame's time.

use std::collections::HashMap;

use downpour_dsl::codegen::FRAME_GLOBALS;
use downpour_dsl::layout::{ParamBlock, DRAW_DATA_SIZE, FRAME_GLOBALS_SIZE};
use downpour_dsl::scene::{Camera, LightKind, Lightning, ParamOverride, Scene};

use crate::math::{Mat4, Vec3};
use crate::scene_gpu::VertexPacking;

/// The point lights `frame.point_lights` holds (two vec4 each).
pub const MAX_POINT_LIGHTS: usize = downpour_dsl::scene::MAX_DYNAMIC_POINT_LIGHTS;
/// The shadow map's size in texels (section 3.3.3).
pub const SHADOW_MAP_SIZE: u32 = 1024;
/// Size of the tiled texture of random PCF kernel rotations.
pub const ROTATION_TEXTURE_SIZE: u32 = 16;

/// A std140 block under construction.
pub struct Std140(Vec<u8>);

impl Std140 {
    pub fn new(size: u32) -> Self {
        Self(vec![0; size as usize])
    }

    pub fn floats(&mut self, offset: u32, values: &[f32]) {
        for (i, v) in values.iter().enumerate() {
            let at = offset as usize + 4 * i;
            self.0[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
    }

    pub fn ints(&mut self, offset: u32, values: &[i32]) {
        for (i, v) in values.iter().enumerate() {
            let at = offset as usize + 4 * i;
            self.0[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
    }

    pub fn mat4(&mut self, offset: u32, m: &Mat4) {
        for (c, col) in m.cols.iter().enumerate() {
            self.floats(offset + 16 * c as u32, col);
        }
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.0
    }
}

/// Camera position and target at time `t`: linear between keys, Catmull–Rom with four keys or
/// more, clamped to the first and last key.
pub fn camera_at(camera: &Camera, t: f32) -> (Vec3, Vec3) {
    let keys = &camera.keys;
    let Some(first) = keys.first() else {
        return (Vec3::new(0.0, 1.0, 5.0), Vec3::default());
    };
    let last = keys.last().unwrap_or(first);
    if keys.len() == 1 || t <= first.time {
        return (Vec3(first.position), Vec3(first.target));
    }
    if t >= last.time {
        return (Vec3(last.position), Vec3(last.target));
    }
    let i = keys.windows(2).position(|w| t >= w[0].time && t < w[1].time).unwrap_or(keys.len() - 2);
    let (a, b) = (&keys[i], &keys[i + 1]);
    let s = ((t - a.time) / (b.time - a.time).max(1e-6)).clamp(0.0, 1.0);
    let pick = |j: isize| &keys[j.clamp(0, keys.len() as isize - 1) as usize];
    let interpolate = |get: &dyn Fn(&downpour_dsl::scene::CameraKey) -> [f32; 3]| -> Vec3 {
        let (p1, p2) = (Vec3(get(a)), Vec3(get(b)));
        if keys.len() < 4 {
            return p1 + (p2 - p1) * s;
        }
        let p0 = Vec3(get(pick(i as isize - 1)));
        let p3 = Vec3(get(pick(i as isize + 2)));
        let (s2, s3) = (s * s, s * s * s);
        (p1 * 2.0 + (p2 - p0) * s + (p0 * 2.0 - p1 * 5.0 + p2 * 4.0 - p3) * s2 + (p1 * 3.0 - p0 - p2 * 3.0 + p3) * s3)
            * 0.5
    };
    (interpolate(&|k| k.position), interpolate(&|k| k.target))
}

/// Brightness of the two lightning channels at time `t`: linear between keys, 0 outside them.
pub fn lightning_at(lightning: &Lightning, t: f32) -> [f32; 2] {
    let keys = &lightning.keys;
    match (keys.first(), keys.last()) {
        (Some(first), Some(last)) if t >= first.time && t <= last.time => {
            let i = keys.windows(2).position(|w| t >= w[0].time && t <= w[1].time);
            let Some(i) = i else { return first.brightness };
            let (a, b) = (&keys[i], &keys[i + 1]);
            let s = ((t - a.time) / (b.time - a.time).max(1e-6)).clamp(0.0, 1.0);
            [0, 1].map(|c| (a.brightness[c] + (b.brightness[c] - a.brightness[c]) * s).max(0.0))
        }
        _ => [0.0, 0.0],
    }
}

/// The camera of one frame.
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub eye: Vec3,
    pub view: Mat4,
    pub proj: Mat4,
}

impl View {
    pub fn of_camera(camera: &Camera, t: f32, aspect: f32) -> Self {
        let (eye, target) = camera_at(camera, t);
        let view = Mat4::look_at(eye, target, Vec3::new(0.0, 1.0, 0.0));
        let proj = Mat4::perspective(camera.fov_y.clamp(1.0, 179.0), aspect, camera.near.max(1e-4), camera.far);
        Self { eye, view, proj }
    }

    pub fn view_proj(&self) -> Mat4 {
        self.proj * self.view
    }
}

/// The view of the scene's shadowing light that covers `bounds` (world-space box): an
/// orthographic box along a directional light, a perspective cone for a spot or point light.
pub fn shadow_view(scene: &Scene, bounds: (Vec3, Vec3)) -> Option<View> {
    let light = scene.lights.iter().find(|l| l.casts_shadow)?;
    let (lo, hi) = bounds;
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let dir = Vec3(light.direction).normalize_or(Vec3::new(0.0, -1.0, 0.0));
    let up = if dir.cross(Vec3::new(0.0, 1.0, 0.0)).length() < 1e-3 {
        Vec3::new(0.0, 0.0, 1.0)
    } else {
        Vec3::new(0.0, 1.0, 0.0)
    };
    Some(match light.kind {
        LightKind::Directional => {
            let eye = centre - dir * (2.0 * radius);
            let view = Mat4::look_at(eye, centre, up);
            let proj = Mat4::orthographic(-radius, radius, -radius, radius, radius * 0.5, radius * 3.5);
            View { eye, view, proj }
        }
        LightKind::Spot | LightKind::Point => {
            let eye = Vec3(light.position);
            let target = if light.kind == LightKind::Spot { eye + dir } else { centre };
            let view = Mat4::look_at(eye, target, up);
            let fov = if light.kind == LightKind::Spot { (2.0 * light.cone).clamp(10.0, 170.0) } else { 120.0 };
            let far = ((centre - eye).length() + radius).max(1.0);
            View { eye, view, proj: Mat4::perspective(fov, 1.0, (far * 1e-3).max(0.05), far) }
        }
    })
}

/// The overhead view of a scene whose drawn objects lie in `bounds`: orthographic, straight
/// down (-y), covering the bounds' x and z extents (square, the larger of the two), from just
/// above the highest point to just below the lowest. Screen x is world +x, screen up world +z.
pub fn overhead_view(bounds: (Vec3, Vec3)) -> View {
    let (lo, hi) = bounds;
    let centre = (lo + hi) * 0.5;
    let half = ((hi.0[0] - lo.0[0]).max(hi.0[2] - lo.0[2]) * 0.5).max(1e-3);
    let margin = ((hi.0[1] - lo.0[1]) * 0.05).max(0.01);
    let eye = Vec3::new(centre.0[0], hi.0[1] + margin, centre.0[2]);
    let view = Mat4::look_at(eye, Vec3::new(centre.0[0], lo.0[1], centre.0[2]), Vec3::new(0.0, 0.0, 1.0));
    let depth = hi.0[1] - lo.0[1] + 2.0 * margin;
    View { eye, view, proj: Mat4::orthographic(-half, half, -half, half, 0.0, depth) }
}

/// The view of cube face `face` (+x, -x, +y, -y, +z, -z, Vulkan's layer order) from `origin`:
/// a 90° square frustum looking along the face's axis, oriented so that the face's image, as
/// rendered, is the texels a `samplerCube` returns for directions through that face.
pub fn cube_face_view(origin: Vec3, face: u32, near: f32, far: f32) -> View {
    // (direction, up) of each face: up is the direction of the face's first texel row.
    let (dir, up) = match face {
        0 => (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)),
        1 => (Vec3::new(-1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)),
        2 => (Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, -1.0)),
        3 => (Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.0, 0.0, 1.0)),
        4 => (Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 0.0)),
        _ => (Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 1.0, 0.0)),
    };
    let view = Mat4::look_at(origin, origin + dir, up);
    let mut proj = Mat4::perspective(90.0, 1.0, near.max(1e-3), far.max(near + 1e-3));
    // A cube map's faces are seen from inside: mirrored left to right against a camera's image.
    proj.cols[0][0] = -proj.cols[0][0];
    View { eye: origin, view, proj }
}

/// Everything frame-dependent that goes into `FrameGlobals`.
pub struct FrameInputs<'a> {
    pub scene: &'a Scene,
    pub time: f32,
    pub dt: f32,
    pub frame_index: u32,
    pub viewport: [u32; 2],
    pub camera: View,
    pub shadow: Option<View>,
    /// The overhead view ([`overhead_view`]) every pass can look things up in.
    pub overhead: View,
    /// `frame.reflection`: the reflector plane's height, the vertical stretch of a reflection
    /// view and the distance from the eye at which the stretch is whole (0: everywhere), 0, 1
    /// and 0 elsewhere.
    pub reflection: [f32; 3],
}

/// The std140 offset of every member of a GLSL uniform block's text (`mat4`, `vec4`,
/// `ivec4`, `uvec4` and arrays of them, one member per line), and the block's size. The frame
/// globals are written by member name from the generated declaration itself, so a member added
/// to `FRAME_GLOBALS` moves nothing here.
pub fn block_offsets(glsl: &str) -> (HashMap<String, u32>, u32) {
    let mut offsets = HashMap::new();
    let mut offset = 0u32;
    for line in glsl.lines() {
        let code = line.split("//").next().unwrap_or("").trim();
        let Some(decl) = code.strip_suffix(';') else { continue };
        let mut words = decl.split_whitespace();
        let (Some(ty), Some(name)) = (words.next(), words.next()) else { continue };
        let size = match ty {
            "mat4" => 64,
            "vec4" | "ivec4" | "uvec4" => 16,
            _ => continue,
        };
        let (name, count) = match name.split_once('[') {
            Some((n, rest)) => (n, rest.trim_end_matches(']').parse::<u32>().unwrap_or(1)),
            None => (name, 1),
        };
        offsets.insert(name.to_owned(), offset);
        offset += size * count;
    }
    (offsets, offset)
}

/// Radiance is stored in the HDR targets divided by this (`frame.hdr.y`), and the post
/// materials multiply it back: a 10-bit UNORM channel (the reflection buffer) then holds
/// [0, 4] (section 3.3.2); the scene's half-float target keeps its precision at any scale.
pub const HDR_RANGE: f32 = 4.0;

/// `FrameGlobals` (set 0, binding 0) for `inputs`, drawn from `view` (the camera, or the
/// shadowing light for the shadow pass, whose generated vertex stage uses `view_proj`).
/// Point lights that the baker put into the lightmaps (`bake`) are left out: they would count
/// twice.
pub fn frame_globals(inputs: &FrameInputs, view: &View) -> Vec<u8> {
    let (at, size) = block_offsets(FRAME_GLOBALS);
    let scene = inputs.scene;
    let mut b = Std140::new(size.max(FRAME_GLOBALS_SIZE));
    let mut put = |name: &str, values: &[f32]| {
        if let Some(&o) = at.get(name) {
            b.floats(o, values);
        }
    };
    let view_proj = view.view_proj();
    let shadow_vp = inputs.shadow.map_or(Mat4::IDENTITY, |s| s.view_proj());
    for (name, m) in [
        ("view", view.view),
        ("proj", view.proj),
        ("view_proj", view_proj),
        ("inv_view_proj", view_proj.inverse()),
        ("shadow_view_proj", shadow_vp),
        ("overhead_view_proj", inputs.overhead.view_proj()),
    ] {
        let flat: Vec<f32> = m.cols.iter().flatten().copied().collect();
        put(name, &flat);
    }
    put("camera_pos", &[view.eye.0[0], view.eye.0[1], view.eye.0[2], 1.0]);
    match scene.lights.iter().find(|l| l.casts_shadow) {
        Some(sun) => {
            let towards = (Vec3(sun.direction) * -1.0).normalize_or(Vec3::new(0.0, 1.0, 0.0));
            // A baked shadow light is already in the lightmaps: it still shadows, but adds no light.
            let intensity = if sun.bake { 0.0 } else { sun.intensity.max(0.0) };
            put("sun_dir", &[towards.0[0], towards.0[1], towards.0[2], intensity]);
            put("sun_color", &[sun.color[0], sun.color[1], sun.color[2], 0.0]);
            // A spot or point shadow light falls off with range and cone as the baker's do.
            let local = if sun.kind == LightKind::Directional { 0.0 } else { 1.0 };
            put("sun_pos", &[sun.position[0], sun.position[1], sun.position[2], local]);
            let (outer, inner) = match sun.kind {
                LightKind::Spot => {
                    let half = sun.cone.to_radians();
                    (half.cos(), (0.8 * half).cos())
                }
                _ => (0.0, 0.0),
            };
            put("sun_cone", &[outer, inner, if local > 0.0 { sun.radius.max(0.0) } else { 0.0 }, 0.0]);
        }
        None => put("sun_dir", &[0.0, 1.0, 0.0, 0.0]),
    }
    let a = scene.ambient;
    put("ambient", &[a[0], a[1], a[2], scene.lightmap_range]);
    let fog = &scene.fog;
    put("fog_color", &[fog.color[0], fog.color[1], fog.color[2], 0.0]);
    // Without fog the cap is 0, which turns Listing 2 into the identity.
    let (max_fog, fog_glow) = if fog.enabled { (fog.max, fog.glow) } else { (0.0, 0.0) };
    put("fog_params", &[fog.start, fog.end, max_fog, fog_glow]);
    let flash = lightning_at(&scene.lightning, inputs.time);
    put("lightning", &[flash[0], flash[1], scene.lightning.opacity_bias, 0.0]);
    for (i, d) in scene.lightning.directions.iter().enumerate() {
        let d = Vec3(*d).normalize_or(Vec3::new(0.0, 1.0, 0.0));
        put(&format!("lightning_dir{i}"), &[d.0[0], d.0[1], d.0[2], 0.0]);
    }
    put("time", &[inputs.time, inputs.dt, inputs.frame_index as f32, 0.0]);
    let [w, h] = inputs.viewport.map(|v| v.max(1) as f32);
    put("viewport", &[w, h, 1.0 / w, 1.0 / h]);
    put("hdr", &[1.0 / HDR_RANGE, HDR_RANGE, 0.0, 0.0]);
    put("reflection", &[inputs.reflection[0], inputs.reflection[1], inputs.reflection[2], 0.0]);
    let texel = 1.0 / SHADOW_MAP_SIZE as f32;
    put("shadow_params", &[texel, 0.0015, 1.0 / ROTATION_TEXTURE_SIZE as f32, 1.5]);
    let points: Vec<_> = scene.lights.iter().filter(|l| l.is_dynamic_point()).take(MAX_POINT_LIGHTS).collect();
    let mut lights = Vec::with_capacity(points.len() * 8);
    for l in &points {
        lights.extend_from_slice(&[l.position[0], l.position[1], l.position[2], l.radius]);
        lights.extend_from_slice(&[l.color[0], l.color[1], l.color[2], l.intensity]);
    }
    put("point_lights", &lights);
    if let Some(&o) = at.get("light_count") {
        b.ints(o, &[points.len() as i32, 0, 0, 0]);
    }
    b.into_bytes()
}

/// `DrawData` (set 2, binding 0) of an object, whose mesh is packed by `packing`.
pub fn draw_data(model: &Mat4, lightning_mix: [f32; 2], packing: &VertexPacking) -> Vec<u8> {
    let mut b = Std140::new(DRAW_DATA_SIZE);
    b.mat4(0, model);
    b.mat4(64, &model.inverse().transpose());
    b.floats(128, &[1.0, 1.0, 0.0, 0.0]);
    b.floats(144, &[lightning_mix[0], lightning_mix[1], 0.0, 0.0]);
    b.floats(160, &[1.0, 0.0, 1.0, 0.0]);
    b.floats(176, &[1.0, 1.0, 1.0, 0.0]);
    let (lo, size) = (packing.position_lo, packing.position_size);
    b.floats(192, &[lo[0], lo[1], lo[2], 0.0]);
    b.floats(208, &[size[0], size[1], size[2], packing.detail_scale]);
    b.floats(224, &[packing.uv_lo[0], packing.uv_lo[1], packing.uv_size[0], packing.uv_size[1]]);
    b.into_bytes()
}

/// A material's parameter block: the pack's defaults with `overrides` applied. Scalar
/// overrides must have the member's component count; angles are given in degrees, as in
/// material files. Returns `(param, reason)` for an override that does not fit.
pub fn param_block(block: &ParamBlock, overrides: &[(String, ParamOverride)]) -> Result<Vec<u8>, (String, String)> {
    let mut b = Std140::new(block.size.max(16));
    for m in &block.members {
        let given = overrides.iter().find(|(name, _)| *name == m.name).map(|(_, v)| v);
        let values: Vec<f64> = match given {
            None => m.default.clone(),
            Some(ParamOverride::Scalars(v)) => {
                let expected = m.default.len().max(1);
                // A colour may leave out its alpha, which keeps the default.
                let padded = m.param_type == "color" && v.len() == 3 && expected == 4;
                if v.len() != expected && !padded {
                    return Err((m.name.clone(), format!("has {expected} components, the scene gives {}", v.len())));
                }
                let mut v = v.clone();
                v.extend(m.default.iter().skip(v.len()));
                if m.param_type == "angle" {
                    v.iter().map(|d| d.to_radians()).collect()
                } else {
                    v
                }
            }
            Some(ParamOverride::Texture(t)) => {
                return Err((m.name.clone(), format!("is a {}, not a texture (`{t}` given)", m.param_type)))
            }
        };
        if m.glsl_type.starts_with('u') || m.glsl_type.starts_with('i') || m.glsl_type.starts_with("bool") {
            let ints: Vec<i32> = values.iter().map(|v| *v as i32).collect();
            b.ints(m.offset, &ints);
        } else {
            let floats: Vec<f32> = values.iter().map(|v| *v as f32).collect();
            b.floats(m.offset, &floats);
        }
    }
    Ok(b.into_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use downpour_dsl::scene::{CameraKey, LightningKey};

    #[test]
    fn lightning_is_linear_between_keys_and_dark_outside() {
        let l = Lightning {
            directions: [[0.0, 1.0, 0.0]; 2],
            keys: vec![
                LightningKey { time: 1.0, brightness: [0.0, 0.0] },
                LightningKey { time: 2.0, brightness: [4.0, 2.0] },
            ],
            opacity_bias: 0.5,
        };
        assert_eq!(lightning_at(&l, 0.5), [0.0, 0.0]);
        assert_eq!(lightning_at(&l, 1.5), [2.0, 1.0]);
        assert_eq!(lightning_at(&l, 2.5), [0.0, 0.0]);
    }

    #[test]
    fn camera_interpolates_and_clamps() {
        let key = |time, x| CameraKey { time, position: [x, 0.0, 0.0], target: [0.0, 0.0, -1.0] };
        let camera = Camera { fov_y: 60.0, near: 0.1, far: 100.0, keys: vec![key(0.0, 0.0), key(2.0, 4.0)] };
        assert_eq!(camera_at(&camera, 1.0).0, Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(camera_at(&camera, 9.0).0, Vec3::new(4.0, 0.0, 0.0));
        let spline = Camera { keys: vec![key(0.0, 0.0), key(1.0, 1.0), key(2.0, 2.0), key(3.0, 3.0)], ..camera };
        // Catmull–Rom through evenly spaced collinear keys is linear.
        assert!((camera_at(&spline, 1.5).0 .0[0] - 1.5).abs() < 1e-5);
    }

    #[test]
    fn frame_globals_offsets_follow_the_generated_block() {
        let (at, size) = block_offsets(FRAME_GLOBALS);
        assert_eq!(size, FRAME_GLOBALS_SIZE);
        assert_eq!(at["view"], 0);
        assert_eq!(at["camera_pos"], 384);
        assert_eq!(at["point_lights"] + 16 * 2 * MAX_POINT_LIGHTS as u32, size);
        assert_eq!(draw_data(&Mat4::IDENTITY, [1.0, 0.0], &VertexPacking::IDENTITY).len(), DRAW_DATA_SIZE as usize);
    }
}
