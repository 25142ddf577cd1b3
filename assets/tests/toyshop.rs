//! The ToyShop corner's solids: every generated mesh is wound with its normals and every solid
//! is closed, enclosing a positive volume (counter-clockwise seen from outside, what the
//! runtime's inside-out check wants), and the taxi's parts are where a taxi has them.

use downpour_assets::geometry::{cross, dot, normalize, sub, Mesh};
use downpour_assets::toyshop::{self, TAXI_AXLES, TAXI_BELTLINE, TAXI_FRONT, TAXI_WHEEL_RADIUS};
use downpour_dsl::scene_parse::load_scene;

/// The meshes that are surfaces rather than solids: the street, the sidewalks, the facades,
/// the lit interior panel, the window panes, the taxi's windows and the test scenes' floor.
const SURFACES: [&str; 10] = [
    "road",
    "sidewalk_north",
    "sidewalk_south",
    "facade_north",
    "facade_south",
    "shop_window",
    "shop_glass",
    "pane",
    "plane",
    "taxi_windows",
];

fn everything() -> Vec<Mesh> {
    toyshop::all_meshes().into_iter().map(|(_, m)| m).collect()
}

fn part(name: &str) -> Mesh {
    toyshop::toyshop_meshes().into_iter().find(|m| m.name == name).unwrap_or_else(|| panic!("no mesh `{name}`"))
}

/// (min, max) corners of the mesh's box.
fn bounds(m: &Mesh) -> ([f32; 3], [f32; 3]) {
    m.positions.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
        (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
    })
}

#[test]
fn every_mesh_winds_with_its_normals_and_every_solid_is_closed() {
    let mut solids = 0;
    for m in everything() {
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let face = normalize(cross(sub(b, a), sub(c, a)));
            let n =
                normalize(t.iter().fold([0.0; 3], |s, &i| downpour_assets::geometry::add(s, m.normals[i as usize])));
            assert!(dot(face, n) > 0.2, "{}: a triangle at {a:?} winds against its normals", m.name);
        }
        if SURFACES.contains(&m.name.as_str()) {
            continue;
        }
        let volume = m.enclosed_volume().unwrap_or_else(|why| panic!("{why}"));
        assert!(volume > 0.0, "{}: encloses {volume} m³, it is inside out", m.name);
        solids += 1;
    }
    assert!(solids >= 20, "only {solids} solids");
}

/// The corner as the scene places it (every object's mesh, shared meshes counted once per
/// object, the rain halos' fins and shells and the light cones included) stays a small scene.
#[test]
fn the_whole_corner_is_well_under_fifty_thousand_triangles() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/toyshop");
    let scene = load_scene(&root.join("scene.toml")).unwrap_or_else(|d| panic!("{d}"));
    let triangles: usize = scene
        .objects
        .iter()
        .map(|o| {
            let text = std::fs::read_to_string(scene.root.join(&o.mesh)).expect("the mesh is committed");
            text.lines().filter(|l| l.starts_with("f ")).count()
        })
        .sum();
    assert!(triangles < 25_000, "{triangles} triangles");
}

#[test]
fn the_taxis_body_is_a_sedans_size() {
    let (lo, hi) = bounds(&part("taxi"));
    let size: [f32; 3] = std::array::from_fn(|k| hi[k] - lo[k]);
    assert!((4.5..=5.0).contains(&size[0]), "{} m long", size[0]);
    assert!((1.75..=1.85).contains(&size[2]), "{} m wide", size[2]);
    assert!((1.4..=1.6).contains(&hi[1]), "{} m high", hi[1]);
    assert!((0.15..=0.35).contains(&lo[1]), "its underside is {} m up", lo[1]);
    assert!((hi[0] - TAXI_FRONT).abs() < 1e-5 && (lo[0] + TAXI_FRONT).abs() < 1e-5, "front {} back {}", hi[0], lo[0]);
    // The cabin narrows: at the roof the body is well inside its width at the beltline.
    let roof_width =
        part("taxi").positions.iter().filter(|p| p[1] > hi[1] - 1e-4).map(|p| p[2].abs()).fold(0.0, f32::max);
    assert!(roof_width < 0.75 * size[2] / 2.0, "the roof is {} m wide", 2.0 * roof_width);
}

#[test]
fn the_taxi_stands_on_four_wheels_in_its_arches() {
    let wheels = part("taxi_wheels");
    let body = part("taxi");
    let (_, body_hi) = bounds(&body);
    for axle in TAXI_AXLES {
        for side in [1.0f32, -1.0] {
            let wheel = Mesh {
                positions: wheels
                    .positions
                    .iter()
                    .copied()
                    .filter(|p| (p[0] - axle).abs() < 0.5 && p[2] * side > 0.0)
                    .collect(),
                ..Mesh::empty("wheel")
            };
            let (lo, hi) = bounds(&wheel);
            assert!(lo[1].abs() < 5e-3, "the wheel at x {axle}, side {side} stands {} m off the ground", lo[1]);
            let centre: [f32; 3] = std::array::from_fn(|k| (lo[k] + hi[k]) * 0.5);
            assert!((centre[1] - TAXI_WHEEL_RADIUS).abs() < 5e-3, "wheel centre at {} m", centre[1]);
            assert!((centre[0] - axle).abs() < 5e-3, "wheel centre at x {}", centre[0]);
            assert!(hi[2].abs().max(lo[2].abs()) <= body_hi[2] + 1e-4, "the wheel sticks out of the body");
            // Under its arch: no part of the body is inside the wheel's box but the arch's edge.
            let inside = body.positions.iter().filter(|p| {
                (p[0] - centre[0]).hypot(p[1] - centre[1]) < TAXI_WHEEL_RADIUS - 0.01
                    && p[2] * side > lo[2].abs().min(hi[2].abs())
            });
            assert_eq!(inside.count(), 0, "the body runs through the wheel at x {axle}");
        }
    }
    assert_eq!(wheels.enclosed_volume().map(|v| v > 0.0), Ok(true));
}

#[test]
fn the_taxis_windows_sit_on_its_cabin_above_the_beltline_and_its_lights_on_its_ends() {
    let (_, body_hi) = bounds(&part("taxi"));
    let windows = part("taxi_windows");
    assert_eq!(windows.triangles.len(), 12, "windshield, rear window, two side windows a side");
    for p in &windows.positions {
        assert!(p[1] > TAXI_BELTLINE && p[1] < body_hi[1], "a window corner at {p:?}");
    }
    // Windows face out: forwards (the windshield), backwards, and to both sides.
    let facing = |test: fn([f32; 3]) -> bool| windows.normals.iter().any(|n| test(*n));
    assert!(
        facing(|n| n[0] > 0.5 && n[1] > 0.3)
            && facing(|n| n[0] < -0.5)
            && facing(|n| n[2] > 0.9)
            && facing(|n| n[2] < -0.9)
    );

    let (lo, hi) = bounds(&part("taxi_headlights"));
    assert!(
        lo[0] < TAXI_FRONT && hi[0] > TAXI_FRONT && hi[0] - TAXI_FRONT < 0.03,
        "head lights at x {}..{}",
        lo[0],
        hi[0]
    );
    let (lo, hi) = bounds(&part("taxi_taillights"));
    assert!(
        hi[0] > -TAXI_FRONT && lo[0] < -TAXI_FRONT && -TAXI_FRONT - lo[0] < 0.03,
        "tail lights at x {}..{}",
        lo[0],
        hi[0]
    );
    let (lo, hi) = bounds(&part("taxi_sign"));
    assert!((lo[1] - body_hi[1]).abs() < 0.02 && hi[1] - lo[1] > 0.1, "the roof sign stands at {}..{}", lo[1], hi[1]);
}

#[test]
fn the_traffic_light_has_three_lenses_one_above_the_other_facing_the_street() {
    let light = part("traffic_light");
    let mut last = f32::MAX;
    for name in ["traffic_red", "traffic_amber", "traffic_green"] {
        let lens = part(name);
        let (lo, hi) = bounds(&lens);
        let centre = (lo[1] + hi[1]) * 0.5;
        assert!(centre < last, "{name} is not below the lens above it");
        last = centre;
        // On the housing's front: the light has a face right behind the lens's back, facing it.
        let behind = light.triangles.iter().any(|t| {
            let [a, b, c] = t.map(|i| light.positions[i as usize]);
            let n = light.normals[t[0] as usize];
            n[0] < -0.99
                && (a[0] - hi[0]).abs() < 0.005
                && [a, b, c].iter().any(|p| p[1] <= centre)
                && [a, b, c].iter().any(|p| p[1] >= centre)
        });
        assert!(behind && hi[0] - lo[0] < 0.05, "{name} is not on the housing's front ({}..{})", lo[0], hi[0]);
        assert!(lo[1] > 2.0, "{name} is {} m up", lo[1]);
        assert!(lens.normals.iter().any(|n| n[0] < -0.99), "{name} does not face −x");
    }
}
