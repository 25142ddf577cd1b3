//! The light cone meshes under `scenes/toyshop/meshes/` are exactly what the generator writes,
//! and they have the shape the materials of `materials/lights/` assume: an open cone from the
//! lamp's head (the origin) down −y, its radius growing with the half-angle, facing outwards,
//! with u once around and v down it; and a quad across the cone's width, facing +z.
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test light_cone` rewrites the meshes;
//! review the diff before committing it.

use std::path::PathBuf;

use downpour_assets::geometry::{cross, dot, normalize, sub};
use downpour_assets::light_cone::{self, DEFAULT_CONE};

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

#[test]
fn committed_light_cone_meshes_are_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        light_cone::write_all(&scenes_dir()).expect("write the meshes");
    }
    let tmp = tempfile::tempdir().unwrap();
    let written = light_cone::write_all(tmp.path()).unwrap();
    assert_eq!(written.len(), 2);
    for path in written {
        let rel = path.strip_prefix(tmp.path()).unwrap();
        let committed = std::fs::read(scenes_dir().join(rel))
            .unwrap_or_else(|_| panic!("scenes/{} is not committed; run with DOWNPOUR_BLESS=1", rel.display()));
        assert!(
            committed == std::fs::read(&path).unwrap(),
            "scenes/{} differs from the generator's output",
            rel.display()
        );
    }
}

#[test]
fn the_cone_opens_down_from_the_head_faces_outwards_and_is_parametrised_by_uv() {
    let cone = light_cone::light_cone(DEFAULT_CONE);
    let tan = DEFAULT_CONE.half_angle.to_radians().tan();
    for ((p, n), uv) in cone.positions.iter().zip(&cone.normals).zip(&cone.uvs) {
        let [u, v] = *uv;
        assert!((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v), "uv {uv:?}");
        // v is the fraction of the length down the axis, and the radius grows with it.
        assert!((p[1] + DEFAULT_CONE.length * v).abs() < 1e-5, "{p:?} at v = {v}");
        let r = p[0].hypot(p[2]);
        assert!((r - (DEFAULT_CONE.top_radius + DEFAULT_CONE.length * v * tan)).abs() < 1e-5, "radius {r} at v = {v}");
        // u turns once around, from +x towards +z.
        let phi = p[2].atan2(p[0]).rem_euclid(std::f32::consts::TAU);
        let expected = (u * std::f32::consts::TAU).rem_euclid(std::f32::consts::TAU);
        let gap = (phi - expected).abs();
        assert!(r < 1e-6 || gap < 1e-4 || (gap - std::f32::consts::TAU).abs() < 1e-4, "u {u} at angle {phi}");
        // The normal is perpendicular to the cone's slope and points out and up.
        let slope = normalize([p[0] / r.max(1e-6) * tan, -1.0, p[2] / r.max(1e-6) * tan]);
        assert!(dot(*n, slope).abs() < 1e-4, "normal {n:?} is not perpendicular to the side");
        assert!(n[1] > 0.0 && n[0] * p[0] + n[2] * p[2] > 0.0, "normal {n:?} at {p:?} points inwards");
    }
    for t in &cone.triangles {
        let [a, b, c] = t.map(|i| cone.positions[i as usize]);
        let face = normalize(cross(sub(b, a), sub(c, a)));
        assert!(dot(face, cone.normals[t[0] as usize]) > 0.9, "a triangle is wound against its normal");
    }
    let bottom = cone.positions.iter().map(|p| p[1]).fold(f32::MAX, f32::min);
    assert!((bottom + DEFAULT_CONE.length).abs() < 1e-5);
}

#[test]
fn the_rain_quad_spans_the_cone_and_faces_plus_z() {
    let quad = light_cone::light_cone_rain(DEFAULT_CONE);
    for (p, uv) in quad.positions.iter().zip(&quad.uvs) {
        let [u, v] = *uv;
        assert_eq!(p[2], 0.0);
        assert!((p[0] - (2.0 * u - 1.0) * DEFAULT_CONE.radius(v)).abs() < 1e-5, "{p:?} at {uv:?}");
        assert!((p[1] + DEFAULT_CONE.length * v).abs() < 1e-5, "{p:?} at {uv:?}");
    }
    for t in &quad.triangles {
        let [a, b, c] = t.map(|i| quad.positions[i as usize]);
        let face = normalize(cross(sub(b, a), sub(c, a)));
        assert!(face[2] > 0.99, "a triangle faces {face:?}");
    }
}
