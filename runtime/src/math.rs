//! The little linear algebra the renderer needs: column-major 4×4 matrices in the layout
//! std140 `mat4` expects, and the camera, shadow and object transforms built from them.
//!
//! Conventions: right-handed world with +Y up; the camera looks down −Z in view space;
//! projections produce Vulkan clip space (depth 0 near .. 1 far) with Y flipped, so that world
//! up is the top row of the rendered image and counter-clockwise triangles (the OBJ
//! convention) stay front-facing. `screen.glsl` and the fullscreen vertex stage assume the same.

use std::ops::{Add, Mul, Sub};

#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Vec3(pub [f32; 3]);

impl Vec3 {
    pub fn new(x: f32, y: f32, z: f32) -> Self {
        Self([x, y, z])
    }

    pub fn dot(self, o: Self) -> f32 {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }

    pub fn cross(self, o: Self) -> Self {
        let [a, b, c] = self.0;
        let [x, y, z] = o.0;
        Self([b * z - c * y, c * x - a * z, a * y - b * x])
    }

    pub fn length(self) -> f32 {
        self.dot(self).sqrt()
    }

    /// The unit vector along `self`, or `fallback` for a zero-length or non-finite vector.
    pub fn normalize_or(self, fallback: Self) -> Self {
        let len = self.length();
        if len > 1e-12 && len.is_finite() {
            self * (1.0 / len)
        } else {
            fallback
        }
    }

    pub fn min(self, o: Self) -> Self {
        Self([self.0[0].min(o.0[0]), self.0[1].min(o.0[1]), self.0[2].min(o.0[2])])
    }

    pub fn max(self, o: Self) -> Self {
        Self([self.0[0].max(o.0[0]), self.0[1].max(o.0[1]), self.0[2].max(o.0[2])])
    }
}

impl Add for Vec3 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl Sub for Vec3 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl Mul<f32> for Vec3 {
    type Output = Self;
    fn mul(self, s: f32) -> Self {
        Self([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
}

/// A 4×4 matrix stored as four columns (`cols[c][r]`), as GLSL and std140 store `mat4`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat4 {
    pub cols: [[f32; 4]; 4],
}

impl Mat4 {
    pub const IDENTITY: Self =
        Self { cols: [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]] };

    pub fn translation(t: Vec3) -> Self {
        let mut m = Self::IDENTITY;
        m.cols[3] = [t.0[0], t.0[1], t.0[2], 1.0];
        m
    }

    pub fn scale(s: Vec3) -> Self {
        let mut m = Self::IDENTITY;
        for i in 0..3 {
            m.cols[i][i] = s.0[i];
        }
        m
    }

    /// Rotation by XYZ Euler angles in degrees: X first, then Y, then Z (`Rz · Ry · Rx`).
    pub fn euler_xyz_degrees(angles: [f32; 3]) -> Self {
        let [x, y, z] = angles.map(f32::to_radians);
        let (sx, cx) = x.sin_cos();
        let (sy, cy) = y.sin_cos();
        let (sz, cz) = z.sin_cos();
        let rx = Self { cols: [[1.0, 0.0, 0.0, 0.0], [0.0, cx, sx, 0.0], [0.0, -sx, cx, 0.0], [0.0, 0.0, 0.0, 1.0]] };
        let ry = Self { cols: [[cy, 0.0, -sy, 0.0], [0.0, 1.0, 0.0, 0.0], [sy, 0.0, cy, 0.0], [0.0, 0.0, 0.0, 1.0]] };
        let rz = Self { cols: [[cz, sz, 0.0, 0.0], [-sz, cz, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]] };
        rz * ry * rx
    }

    /// Object to world: scale, then rotate, then translate.
    pub fn model(position: [f32; 3], rotation_degrees: [f32; 3], scale: [f32; 3]) -> Self {
        Self::translation(Vec3(position)) * Self::euler_xyz_degrees(rotation_degrees) * Self::scale(Vec3(scale))
    }

    /// World to view for an eye at `eye` looking at `target`; `up` need not be orthogonal.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Self {
        let f = (target - eye).normalize_or(Vec3::new(0.0, 0.0, -1.0));
        // A view straight along `up` has no defined roll: pick another up.
        let up = if f.cross(up).length() < 1e-6 { Vec3::new(0.0, 0.0, 1.0) } else { up };
        let s = f.cross(up).normalize_or(Vec3::new(1.0, 0.0, 0.0));
        let u = s.cross(f);
        Self {
            cols: [
                [s.0[0], u.0[0], -f.0[0], 0.0],
                [s.0[1], u.0[1], -f.0[1], 0.0],
                [s.0[2], u.0[2], -f.0[2], 0.0],
                [-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0],
            ],
        }
    }

    /// Perspective projection into Vulkan clip space (see the module docs).
    pub fn perspective(fov_y_degrees: f32, aspect: f32, near: f32, far: f32) -> Self {
        let f = 1.0 / (fov_y_degrees.to_radians() * 0.5).tan();
        let mut m = Self { cols: [[0.0; 4]; 4] };
        m.cols[0][0] = f / aspect;
        m.cols[1][1] = -f;
        m.cols[2][2] = far / (near - far);
        m.cols[2][3] = -1.0;
        m.cols[3][2] = near * far / (near - far);
        m
    }

    /// Orthographic projection of the view-space box into Vulkan clip space.
    pub fn orthographic(left: f32, right: f32, bottom: f32, top: f32, near: f32, far: f32) -> Self {
        let mut m = Self::IDENTITY;
        m.cols[0][0] = 2.0 / (right - left);
        m.cols[1][1] = -2.0 / (top - bottom);
        m.cols[2][2] = 1.0 / (near - far);
        m.cols[3][0] = -(right + left) / (right - left);
        m.cols[3][1] = (top + bottom) / (top - bottom);
        m.cols[3][2] = near / (near - far);
        m
    }

    pub fn transpose(&self) -> Self {
        let mut m = Self { cols: [[0.0; 4]; 4] };
        for c in 0..4 {
            for r in 0..4 {
                m.cols[c][r] = self.cols[r][c];
            }
        }
        m
    }

    /// The inverse, or the identity for a singular matrix (a zero scale), which keeps every
    /// derived matrix finite.
    pub fn inverse(&self) -> Self {
        let m: Vec<f32> = self.cols.iter().flatten().copied().collect();
        let mut inv = [0.0f32; 16];
        inv[0] = m[5] * m[10] * m[15] - m[5] * m[11] * m[14] - m[9] * m[6] * m[15]
            + m[9] * m[7] * m[14]
            + m[13] * m[6] * m[11]
            - m[13] * m[7] * m[10];
        inv[4] = -m[4] * m[10] * m[15] + m[4] * m[11] * m[14] + m[8] * m[6] * m[15]
            - m[8] * m[7] * m[14]
            - m[12] * m[6] * m[11]
            + m[12] * m[7] * m[10];
        inv[8] = m[4] * m[9] * m[15] - m[4] * m[11] * m[13] - m[8] * m[5] * m[15]
            + m[8] * m[7] * m[13]
            + m[12] * m[5] * m[11]
            - m[12] * m[7] * m[9];
        inv[12] = -m[4] * m[9] * m[14] + m[4] * m[10] * m[13] + m[8] * m[5] * m[14]
            - m[8] * m[6] * m[13]
            - m[12] * m[5] * m[10]
            + m[12] * m[6] * m[9];
        inv[1] = -m[1] * m[10] * m[15] + m[1] * m[11] * m[14] + m[9] * m[2] * m[15]
            - m[9] * m[3] * m[14]
            - m[13] * m[2] * m[11]
            + m[13] * m[3] * m[10];
        inv[5] = m[0] * m[10] * m[15] - m[0] * m[11] * m[14] - m[8] * m[2] * m[15]
            + m[8] * m[3] * m[14]
            + m[12] * m[2] * m[11]
            - m[12] * m[3] * m[10];
        inv[9] = -m[0] * m[9] * m[15] + m[0] * m[11] * m[13] + m[8] * m[1] * m[15]
            - m[8] * m[3] * m[13]
            - m[12] * m[1] * m[11]
            + m[12] * m[3] * m[9];
        inv[13] = m[0] * m[9] * m[14] - m[0] * m[10] * m[13] - m[8] * m[1] * m[14]
            + m[8] * m[2] * m[13]
            + m[12] * m[1] * m[10]
            - m[12] * m[2] * m[9];
        inv[2] =
            m[1] * m[6] * m[15] - m[1] * m[7] * m[14] - m[5] * m[2] * m[15] + m[5] * m[3] * m[14] + m[13] * m[2] * m[7]
                - m[13] * m[3] * m[6];
        inv[6] = -m[0] * m[6] * m[15] + m[0] * m[7] * m[14] + m[4] * m[2] * m[15]
            - m[4] * m[3] * m[14]
            - m[12] * m[2] * m[7]
            + m[12] * m[3] * m[6];
        inv[10] =
            m[0] * m[5] * m[15] - m[0] * m[7] * m[13] - m[4] * m[1] * m[15] + m[4] * m[3] * m[13] + m[12] * m[1] * m[7]
                - m[12] * m[3] * m[5];
        inv[14] = -m[0] * m[5] * m[14] + m[0] * m[6] * m[13] + m[4] * m[1] * m[14]
            - m[4] * m[2] * m[13]
            - m[12] * m[1] * m[6]
            + m[12] * m[2] * m[5];
        inv[3] =
            -m[1] * m[6] * m[11] + m[1] * m[7] * m[10] + m[5] * m[2] * m[11] - m[5] * m[3] * m[10] - m[9] * m[2] * m[7]
                + m[9] * m[3] * m[6];
        inv[7] =
            m[0] * m[6] * m[11] - m[0] * m[7] * m[10] - m[4] * m[2] * m[11] + m[4] * m[3] * m[10] + m[8] * m[2] * m[7]
                - m[8] * m[3] * m[6];
        inv[11] =
            -m[0] * m[5] * m[11] + m[0] * m[7] * m[9] + m[4] * m[1] * m[11] - m[4] * m[3] * m[9] - m[8] * m[1] * m[7]
                + m[8] * m[3] * m[5];
        inv[15] =
            m[0] * m[5] * m[10] - m[0] * m[6] * m[9] - m[4] * m[1] * m[10] + m[4] * m[2] * m[9] + m[8] * m[1] * m[6]
                - m[8] * m[2] * m[5];
        let det = m[0] * inv[0] + m[1] * inv[4] + m[2] * inv[8] + m[3] * inv[12];
        if det.abs() < 1e-30 || !det.is_finite() {
            return Self::IDENTITY;
        }
        let mut out = Self { cols: [[0.0; 4]; 4] };
        for (i, v) in inv.iter().enumerate() {
            out.cols[i / 4][i % 4] = v / det;
        }
        out
    }

    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        let v = *self * [p.0[0], p.0[1], p.0[2], 1.0];
        let w = if v[3].abs() > 1e-12 { v[3] } else { 1.0 };
        Vec3::new(v[0] / w, v[1] / w, v[2] / w)
    }
}

impl Mul for Mat4 {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut m = Self { cols: [[0.0; 4]; 4] };
        for c in 0..4 {
            m.cols[c] = self * o.cols[c];
        }
        m
    }
}

impl Mul<[f32; 4]> for Mat4 {
    type Output = [f32; 4];
    fn mul(self, v: [f32; 4]) -> [f32; 4] {
        let mut out = [0.0; 4];
        for (c, col) in self.cols.iter().enumerate() {
            for r in 0..4 {
                out[r] += col[r] * v[c];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn perspective_maps_near_and_far_to_vulkan_depth_and_flips_y() {
        let proj = Mat4::perspective(60.0, 1.0, 0.5, 100.0);
        let near = proj.transform_point(Vec3::new(0.0, 0.0, -0.5));
        let far = proj.transform_point(Vec3::new(0.0, 0.0, -100.0));
        assert!((near.0[2]).abs() < 1e-5 && (far.0[2] - 1.0).abs() < 1e-5, "{near:?} {far:?}");
        // A point above the axis lands in the top half (negative NDC y in Vulkan).
        assert!(proj.transform_point(Vec3::new(0.0, 1.0, -5.0)).0[1] < 0.0);
    }

    #[test]
    fn look_at_puts_the_target_straight_ahead() {
        let view = Mat4::look_at(Vec3::new(3.0, 2.0, 5.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 1.0, 0.0));
        let t = view.transform_point(Vec3::new(0.0, 1.0, 0.0));
        assert!(t.0[0].abs() < 1e-5 && t.0[1].abs() < 1e-5 && t.0[2] < 0.0, "{t:?}");
    }

    #[test]
    fn inverse_undoes_a_model_matrix() {
        let m = Mat4::model([1.0, -2.0, 3.0], [10.0, 20.0, 30.0], [2.0, 0.5, 1.5]);
        let p = Vec3::new(0.3, 0.7, -1.1);
        assert!(close(m.inverse().transform_point(m.transform_point(p)), p));
        assert_eq!(Mat4::scale(Vec3::new(0.0, 1.0, 1.0)).inverse(), Mat4::IDENTITY);
    }

    #[test]
    fn orthographic_maps_the_box_to_the_unit_depth_range() {
        let o = Mat4::orthographic(-2.0, 2.0, -1.0, 1.0, 1.0, 11.0);
        assert!(close(o.transform_point(Vec3::new(2.0, 1.0, -1.0)), Vec3::new(1.0, -1.0, 0.0)));
        assert!(close(o.transform_point(Vec3::new(-2.0, -1.0, -11.0)), Vec3::new(-1.0, 1.0, 1.0)));
    }
}
