#![allow(dead_code)]

//! Shared helpers of the rendering tests: the repository's material library compiled into a
//! pack (through a cache under `target/`, so reruns are fast), and scenes built in code.

use std::path::{Path, PathBuf};

use downpour_dsl::build::{build_pack, BuildOptions, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::pack::Pack;

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("runtime/ has a parent").to_owned()
}

fn build(materials: PathBuf, out: &Path) -> Pack {
    let root = repo_root();
    let paths = LibraryPaths::new(materials, "materials", root.join("includes"), "includes");
    let options = BuildOptions {
        out: out.to_owned(),
        cache: Some(root.join("target/downpour-test-cache")),
        jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
        pack_budget: DEFAULT_PACK_BUDGET,
        progress: &|_, _| {},
    };
    if let Err(d) = build_pack(&paths, &options) {
        panic!("building the pack failed:\n{}", d.render());
    }
    Pack::read(out).expect("read the pack back")
}

/// The repository's material library as one pack in `dir`.
pub fn library_pack(dir: &Path) -> Pack {
    build(repo_root().join("materials"), &dir.join("library.pack"))
}

use std::sync::Arc;

use downpour_dsl::scene::{
    Camera, CameraKey, EffectUse, Fog, Light, LightKind, Lightning, LightningKey, ParamOverride, Scene, SceneObject,
    SceneValue,
};
use downpour_dsl::SourceFile;

const QUAD_OBJ: &str = "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 1 0\n\
f 1/1/1 4/4/1 3/3/1 2/2/1\n";

const CUBE_OBJ: &str = "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
f 5/1 6/2 7/3 8/4\nf 2/1 1/2 4/3 3/4\nf 6/1 2/2 3/3 7/4\nf 1/1 5/2 8/3 4/4\nf 8/1 7/2 3/3 4/4\nf 1/1 2/2 6/3 5/4\n";

/// A scene object with the library's conventions: no features fixed, no overrides.
pub fn object(name: &str, mesh: &str, material: &str, position: [f32; 3], scale: [f32; 3]) -> SceneObject {
    SceneObject {
        name: name.into(),
        mesh: mesh.into(),
        material: material.into(),
        features: Vec::new(),
        switchable: Vec::new(),
        position,
        rotation: [0.0; 3],
        scale,
        lightmap: None,
        lightning_lightmap: None,
        lightning_mix: [1.0, 1.0],
        params: Vec::new(),
        keys: Vec::new(),
        casts_shadow: true,
        reflector: false,
        span: 0..0,
        spans: Default::default(),
    }
}

/// A small street corner built in code (until `scenes/test_*` exist): wet pavement, a brick
/// block casting a shadow, a metal box lit by a lamp whose bulb glows, distance fog, and a
/// lightning flash between 0.5 s and 1.0 s. Meshes are written to `dir`.
pub fn street_scene(dir: &Path, name: &str) -> Scene {
    std::fs::write(dir.join("quad.obj"), QUAD_OBJ).expect("write quad");
    std::fs::write(dir.join("cube.obj"), CUBE_OBJ).expect("write cube");
    let mut block = object("brick block", "cube.obj", "brick_facade", [-1.2, 1.0, -0.5], [0.8, 1.0, 0.8]);
    block.features = vec![("wet".into(), "true".into())];
    let mut crate_ = object("metal crate", "cube.obj", "painted_metal", [1.3, 0.5, 0.6], [0.5, 0.5, 0.5]);
    crate_.lightning_mix = [1.0, 0.5];
    let mut ground = object("street", "quad.obj", "wet_pavement", [0.0, 0.0, 0.0], [6.0, 1.0, 6.0]);
    ground.features = vec![("lightning".into(), "both".into())];
    // The lamp's bulb, around its point light: it glows, and casts no shadow over its own light.
    let mut bulb = object("lamp bulb", "cube.obj", "emissive_light", [1.5, 1.6, 1.8], [0.06, 0.06, 0.06]);
    bulb.params = vec![
        ("emission".into(), ParamOverride::Scalars(vec![1.0, 0.55, 0.2])),
        ("edge_dimming".into(), ParamOverride::Scalars(vec![0.0])),
    ];
    bulb.casts_shadow = false;
    let text = format!("# built in code by runtime/tests/support for `{name}`\n");
    Scene {
        name: name.into(),
        file: Arc::new(SourceFile::new(format!("{name}.toml"), dir.join(format!("{name}.toml")), text)),
        root: dir.to_owned(),
        files_root: dir.to_owned(),
        resolution: [256, 144],
        frames: 1,
        rate: 24.0,
        camera: Camera {
            fov_y: 55.0,
            near: 0.1,
            far: 60.0,
            keys: vec![CameraKey { time: 0.0, position: [0.0, 2.2, 5.5], target: [0.0, 0.6, 0.0] }],
        },
        objects: vec![ground, block, crate_, bulb],
        lights: vec![
            Light {
                kind: LightKind::Directional,
                casts_shadow: true,
                bake: false,
                position: [0.0; 3],
                direction: [0.5, -1.0, -0.4],
                color: [1.0, 0.9, 0.75],
                intensity: 2.5,
                radius: 0.0,
                cone: 0.0,
                span: 0..0,
            },
            Light {
                kind: LightKind::Point,
                casts_shadow: false,
                bake: false,
                position: [1.5, 1.6, 1.8],
                direction: [0.0, -1.0, 0.0],
                color: [1.0, 0.55, 0.2],
                intensity: 6.0,
                radius: 4.0,
                cone: 0.0,
                span: 0..0,
            },
        ],
        lightning: Lightning {
            directions: [[0.3, 1.0, 0.2], [0.0, 1.0, 0.0]],
            keys: vec![
                LightningKey { time: 0.5, brightness: [0.0, 0.0] },
                LightningKey { time: 0.6, brightness: [3.0, 2.0] },
                LightningKey { time: 1.0, brightness: [0.0, 0.0] },
            ],
            opacity_bias: 0.5,
        },
        fog: Fog { enabled: true, color: [0.25, 0.27, 0.3], start: 3.0, end: 25.0, max: 0.8, glow: 0.5 },
        effects: vec![
            effect("street", &[("shadows", SceneValue::Bool(true))]),
            effect("glow", &[]),
            effect("tonemap", &[]),
        ],
        library: Vec::new(),
        memory_budget: 256 << 20,
        water: None,
        ambient: [0.08, 0.09, 0.11],
        lightmap_range: 16.0,
        shots: Vec::new(),
    }
}

/// The library effect `name` turned on with parameter overrides, as a scene's `[effects.NAME]`.
pub fn effect(name: &str, params: &[(&str, SceneValue)]) -> EffectUse {
    EffectUse {
        name: name.into(),
        span: 0..0,
        params: params.iter().map(|(p, v)| (p.to_string(), v.clone(), 0..0)).collect(),
        keys: Vec::new(),
    }
}
