//! The committed meshes under `scenes/*/meshes/` are exactly what the generator writes, and
//! the generated meshes keep the convention the runtime relies on (see the crate docs).
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-assets --test geometry` rewrites the committed
//! meshes; review the diff before committing it.

use std::path::PathBuf;

use downpour_assets::geometry::{cross, dot, normalize, sub};
use downpour_assets::toyshop;

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

#[test]
fn committed_meshes_are_what_the_generator_writes() {
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        toyshop::write_all(&scenes_dir()).expect("write the meshes");
    }
    let tmp = tempfile::tempdir().unwrap();
    let written = toyshop::write_all(tmp.path()).unwrap();
    assert!(written.len() >= 15);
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
fn generated_meshes_are_small_wound_with_their_normals_and_inside_the_lightmap() {
    let meshes = toyshop::toyshop_meshes();
    let triangles: usize = meshes.iter().map(|m| m.triangles.len()).sum();
    assert!(triangles < 20_000, "{triangles} triangles");
    for m in toyshop::toyshop_meshes().iter().chain([toyshop::test_plane(), toyshop::test_box()].iter()) {
        assert!(m.uvs.iter().all(|uv| uv.iter().all(|x| (0.0..=1.0).contains(x))), "{}: uv outside [0, 1]", m.name);
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let face = normalize(cross(sub(b, a), sub(c, a)));
            let n = m.normals[t[0] as usize];
            assert!(dot(face, n) > 0.2, "{}: a triangle is wound against its normal", m.name);
        }
        assert!((64..=256).contains(&m.lightmap_size), "{}: lightmap {}", m.name, m.lightmap_size);
    }
}

/// No two triangles of a mesh share a lightmap texel centre (unique UVs are what let a
/// lightmap hold each surface point's own light).
#[test]
fn lightmap_charts_do_not_overlap() {
    for m in toyshop::toyshop_meshes() {
        let size = m.lightmap_size as usize;
        let mut owner = vec![usize::MAX; size * size];
        for (ti, t) in m.triangles.iter().enumerate() {
            let uv = t.map(|i| m.uvs[i as usize].map(|x| x * size as f32));
            let edge =
                |a: [f32; 2], b: [f32; 2], p: [f32; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
            let area = edge(uv[0], uv[1], uv[2]);
            for y in 0..size {
                for x in 0..size {
                    let p = [x as f32 + 0.5, y as f32 + 0.5];
                    let w = [edge(uv[1], uv[2], p), edge(uv[2], uv[0], p), edge(uv[0], uv[1], p)].map(|e| e / area);
                    if w.iter().all(|w| *w > 1e-3) {
                        let k = y * size + x;
                        assert!(
                            owner[k] == usize::MAX || m.triangles[owner[k]] == *t,
                            "{}: charts overlap at texel ({x}, {y})",
                            m.name
                        );
                        owner[k] = ti;
                    }
                }
            }
        }
    }
}
