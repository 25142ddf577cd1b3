//! The rain halo fins and rain splatter shells (`scenes/toyshop/meshes/taxi_{fins,shells}.obj`,
//! `tests/rain_halos/box_{fins,shells}.obj`) are exactly what the generator writes, and hold what
//! the materials of `materials/rain_surface/` read: a fin on every crease the rain reaches, its
//! base on the edge and its tip out along the bisector of the two faces, with the crease angle
//! and the side packed in `vt.y`; a stack of shells over the upward-facing faces only, each at its
//! offset, with its place in the stack in `vt`.
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test rain_halo` rewrites the meshes; review
//! the diff before committing it.

use std::path::PathBuf;

use downpour_assets::geometry::{cross, dot, length, normalize, scale, sub, Mesh};
use downpour_assets::rain_halo::{self, BOX_FINS, TAXI_SHELLS};
use downpour_assets::toyshop::{self, TAXI_ROOF};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn mesh(name: &str) -> Mesh {
    rain_halo::all_meshes().into_iter().find(|(_, _, m)| m.name == name).map(|(_, _, m)| m).unwrap()
}

#[test]
fn committed_halo_and_splatter_meshes_are_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        rain_halo::write_all(&repo()).expect("write the meshes");
    }
    let tmp = tempfile::tempdir().unwrap();
    let written = rain_halo::write_all(tmp.path()).unwrap();
    assert_eq!(written.len(), 4);
    for path in written {
        let rel = path.strip_prefix(tmp.path()).unwrap();
        let committed = std::fs::read(repo().join(rel))
            .unwrap_or_else(|_| panic!("{} is not committed; run with DOWNPOUR_BLESS=1", rel.display()));
        assert!(committed == std::fs::read(&path).unwrap(), "{} differs from the generator's output", rel.display());
    }
}

/// The fin's side (0 base, 1 tip) and crease angle in radians from its `vt.y`.
fn unpack(v: f32) -> (f32, f32) {
    (v.floor(), v.fract() * std::f32::consts::PI)
}

#[test]
fn a_box_has_a_fin_on_each_edge_but_the_bottom_ones_out_along_the_bisector() {
    let fins = mesh("box_fins");
    assert_eq!(fins.triangles.len(), 16, "eight fins: four round the top, four up the sides");
    for quad in 0..8 {
        let v: Vec<usize> = (4 * quad..4 * quad + 4).collect();
        let e = fins.normals[v[0]];
        assert!((length(e) - 1.0).abs() < 1e-5);
        // A cube's creases are right angles: the bisector is half-way between two axes.
        let axes = e.iter().filter(|c| (c.abs() - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-5).count();
        assert_eq!(axes, 2, "bisector {e:?}");
        assert!(e[1] >= 0.0, "no fin points down: {e:?}");
        for &i in &v {
            assert_eq!(fins.normals[i], e, "one direction per fin");
            let (side, crease) = unpack(fins.uvs[i][1]);
            assert!((crease - std::f32::consts::FRAC_PI_2).abs() < 1e-4, "crease {crease}");
            let p = fins.positions[i];
            let base = sub(p, scale(e, side * BOX_FINS.height));
            // The base lies on an edge of the cube [-0.5, 0.5] × [0, 1] × [-0.5, 0.5].
            let on_sides =
                [(base[0].abs() - 0.5).abs(), (base[1] - 1.0).abs().min(base[1].abs()), (base[2].abs() - 0.5).abs()];
            assert!(on_sides.iter().filter(|d| **d < 1e-5).count() >= 2, "base {base:?} is on no edge");
        }
        // vt.x runs along the edge in metres: the derived tangent is the edge's direction.
        let (a, b) = (fins.positions[v[0]], fins.positions[v[1]]);
        assert!((fins.uvs[v[1]][0] - fins.uvs[v[0]][0] - length(sub(b, a))).abs() < 1e-5);
        assert!(dot(normalize(sub(b, a)), e).abs() < 1e-5, "the edge is across the fin's direction");
        // Wound counter-clockwise seen from t × e.
        let w = cross(normalize(sub(b, a)), e);
        for t in &fins.triangles[2 * quad..2 * quad + 2] {
            let [p, q, r] = t.map(|i| fins.positions[i as usize]);
            assert!(dot(cross(sub(q, p), sub(r, p)), w) > 0.0);
        }
    }
}

#[test]
fn the_taxis_fins_follow_its_creases_and_none_faces_the_ground() {
    let fins = mesh("taxi_fins");
    let quads = fins.triangles.len() / 2;
    assert!((40..200).contains(&quads), "{quads} fins");
    for (i, e) in fins.normals.iter().enumerate() {
        assert!(e[1] >= -0.1 - 1e-6, "fin vertex {i} points to the ground: {e:?}");
        let (side, crease) = unpack(fins.uvs[i][1]);
        assert!(side == 0.0 || side == 1.0);
        assert!(crease >= 40f32.to_radians() - 1e-4 && crease < std::f32::consts::PI, "crease {crease}");
    }
    // The roof's edges are there: fins along the sides of the cabin's top.
    assert!(fins.positions.iter().any(|p| (p[1] - TAXI_ROOF).abs() < 1e-5 && p[2].abs() > 0.5));
}

#[test]
fn shells_stack_over_the_upward_faces_only() {
    let cube = toyshop::test_box();
    let shells = mesh("box_shells");
    assert_eq!(shells.triangles.len(), 2 * TAXI_SHELLS.count as usize, "the top face, once per shell");
    for ((p, n), uv) in shells.positions.iter().zip(&shells.normals).zip(&shells.uvs) {
        assert_eq!(*n, [0.0, 1.0, 0.0]);
        let [fraction, offset] = *uv;
        let k = (fraction * (TAXI_SHELLS.count - 1) as f32).round();
        assert!((fraction * (TAXI_SHELLS.count - 1) as f32 - k).abs() < 1e-5);
        assert!((offset - (TAXI_SHELLS.first + k * TAXI_SHELLS.spacing)).abs() < 1e-6);
        assert!((p[1] - 1.0 - offset).abs() < 1e-6, "shell {k} at height {}", p[1]);
        assert!(p[0].abs() <= 0.5 + 1e-6 && p[2].abs() <= 0.5 + 1e-6);
    }
    assert!(cube.triangles.len() > shells.triangles.len() / TAXI_SHELLS.count as usize);

    let taxi = mesh("taxi_shells");
    assert!(!taxi.triangles.is_empty());
    for t in &taxi.triangles {
        let [a, b, c] = t.map(|i| taxi.positions[i as usize]);
        let n = normalize(cross(sub(b, a), sub(c, a)));
        assert!(n[1] >= TAXI_SHELLS.min_up - 1e-4, "a shell faces {n:?}");
    }
    let top = taxi.positions.iter().map(|p| p[1]).fold(f32::MIN, f32::max);
    let highest = TAXI_SHELLS.first + (TAXI_SHELLS.count - 1) as f32 * TAXI_SHELLS.spacing;
    assert!((top - (TAXI_ROOF + highest)).abs() < 1e-5, "the highest shell is over the roof: {top}");
}
