//! Scene files: a scene using every table parses to the values written, and each case of the
//! bad-scene corpus (`tests/scene_bad/<case>/scene.toml`) fails with exactly the diagnostic in
//! its `expected.txt`, whether the problem is in the file itself ([`load_scene`]) or against
//! the fixture material library and the files on disk ([`check_against_library`]).
//!
//! `DOWNPOUR_BLESS=1 cargo test -p downpour-dsl --test scene` rewrites the `expected.txt`
//! files; review the diff before committing it.

use std::fs;
use std::path::{Path, PathBuf};

use downpour_dsl::build::{load_library, Library, LibraryPaths};
use downpour_dsl::scene::{LightKind, ParamOverride, SceneValue};
use downpour_dsl::scene_parse::{check_against_library, load_scene};

fn tests_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests")
}

fn fixture_library() -> Library {
    let dir = tests_dir().join("scene_fixtures");
    let paths = LibraryPaths::new(dir.join("materials"), "materials", dir.join("includes"), "includes");
    load_library(&paths).unwrap_or_else(|d| panic!("the fixture library loads:\n{d}"))
}

/// Paths relative to the crate root, so that diagnostics name them the same on every machine.
fn relative(path: &Path) -> PathBuf {
    path.strip_prefix(env!("CARGO_MANIFEST_DIR")).map(Path::to_path_buf).unwrap_or_else(|_| path.to_path_buf())
}

#[test]
fn a_scene_using_every_table_parses_to_what_it_says() {
    let path = relative(&tests_dir().join("scene_fixtures/good/scene.toml"));
    let scene = load_scene(&path).unwrap_or_else(|d| panic!("{d}"));
    check_against_library(&scene, &fixture_library()).unwrap_or_else(|d| panic!("{d}"));

    assert_eq!(scene.name, "fixture");
    assert_eq!(scene.resolution, [320, 180]);
    assert_eq!((scene.frames, scene.rate, scene.lightmap_range), (4, 24.0, 16.0));
    assert_eq!(scene.camera.keys.len(), 2);
    assert_eq!(scene.camera.keys[1].position, [1.0, 2.0, -5.0]);
    assert_eq!(scene.camera.fov_y, 45.0);

    let ground = &scene.objects[0];
    assert_eq!(ground.mesh, scene.root.join("meshes/plane.obj"));
    assert_eq!(
        ground.features,
        vec![("shadows".to_string(), "pcf_rotated".to_string()), ("puddles".to_string(), "true".to_string())]
    );
    assert_eq!(ground.switchable, vec!["lightning".to_string()]);
    assert_eq!(ground.scale, [4.0; 3]);
    assert_eq!(ground.lightning_mix, [0.5, 1.0]);
    assert!(!ground.casts_shadow);
    assert_eq!(ground.params[0], ("wetness".to_string(), ParamOverride::Scalars(vec![0.9])));
    assert_eq!(ground.params[2], ("albedo".to_string(), ParamOverride::Texture("textures/puddles.png".into())));
    let text = &scene.file.text;
    assert_eq!(&text[ground.span.clone()], "[[objects]]");
    assert_eq!(&text[ground.spans.material.clone()], "\"wet_pavement\"");

    // Keyframed parameters: held before the first key and after the last, linear between, and
    // the static value where no key names the parameter.
    assert_eq!(ground.keys.len(), 2);
    let at = |t: f32, name: &str| match ground.params_at(t).into_iter().find(|(n, _)| n == name) {
        Some((_, ParamOverride::Scalars(v))) => v,
        other => panic!("{name} at {t}: {other:?}"),
    };
    assert_eq!(at(0.0, "wetness"), [0.2]);
    assert!((at(1.5, "wetness")[0] - 0.4).abs() < 1e-9);
    assert_eq!(at(5.0, "wetness"), [0.6]);
    assert_eq!(at(1.5, "tint"), [0.5, 0.1, 0.1]);
    assert_eq!(at(1.5, "layers"), [3.0]);

    let box_ = &scene.objects[1];
    assert_eq!((box_.rotation, box_.scale, box_.casts_shadow), ([0.0, 45.0, 0.0], [1.0, 1.0, 2.0], true));

    assert_eq!(scene.lights.len(), 2);
    let spot = &scene.lights[0];
    assert_eq!((spot.kind, spot.casts_shadow, spot.bake), (LightKind::Spot, true, false));
    assert_eq!((spot.intensity, spot.radius, spot.cone), (8.0, 12.0, 35.0));
    let point = &scene.lights[1];
    assert_eq!((point.kind, point.casts_shadow, point.bake), (LightKind::Point, false, true));

    let d0 = scene.lightning.directions[0];
    assert!(((d0[0] * d0[0] + d0[1] * d0[1] + d0[2] * d0[2]) - 1.0).abs() < 1e-6, "directions are normalised");
    assert_eq!(scene.lightning.keys[1].brightness, [4.0, 1.0]);
    assert_eq!(scene.lightning.opacity_bias, 0.25);
    assert_eq!((scene.fog.start, scene.fog.end, scene.fog.max), (5.0, 50.0, 0.8));
    let tonemap = scene.effect("tonemap").expect("the tone map is on");
    assert_eq!(
        tonemap.params.iter().find(|(p, _, _)| p == "exposure").map(|(_, v, _)| v),
        Some(&SceneValue::Float(1.5))
    );
    assert!(scene.enables("street") && scene.enables("glow") && !scene.enables("water"));

    // A shot renders the frames up to its time (0.5 s at 24 per second is frame 12) with its
    // own camera, or the camera path when it names none.
    let close = scene.shot("close_up").expect("the shot is there");
    assert_eq!((close.caption.as_str(), close.time, close.fov), ("The box from nearer", 0.5, Some(30.0)));
    let shot = scene.for_shot(close);
    assert_eq!((scene.shot_frame(close), shot.frames, shot.camera.fov_y), (12, 13, 30.0));
    assert_eq!(shot.camera.keys.len(), 1);
    assert_eq!((shot.camera.keys[0].position, shot.camera.keys[0].target), ([0.0, 1.0, -2.0], [0.0, 0.5, 0.0]));
    let path = scene.for_shot(scene.shot("on_the_path").unwrap());
    assert_eq!((path.frames, &path.camera), (7, &scene.camera));
}

fn run_case(case: &Path, library: &Library) -> Result<(), String> {
    let name = case.file_name().unwrap_or_default().to_string_lossy().into_owned();
    let scene_path = relative(&case.join("scene.toml"));
    let rendered = match load_scene(&scene_path) {
        Err(d) => d.render(),
        Ok(scene) => match check_against_library(&scene, library) {
            Err(d) => d.render(),
            Ok(()) => return Err(format!("{name}: the scene was accepted")),
        },
    };
    if !rendered.starts_with(&format!("{}:", scene_path.display())) {
        return Err(format!("{name}: the diagnostic does not lead with the scene file:\n{rendered}"));
    }
    let expected_path = case.join("expected.txt");
    if std::env::var_os("DOWNPOUR_BLESS").is_some_and(|v| v == "1") {
        fs::write(&expected_path, &rendered).map_err(|e| e.to_string())?;
        return Ok(());
    }
    let expected = fs::read_to_string(&expected_path)
        .map_err(|_| format!("{name}: no expected.txt; run with DOWNPOUR_BLESS=1 and review it"))?;
    if expected != rendered {
        return Err(format!("{name}: diagnostic differs\n--- expected\n{expected}\n--- actual\n{rendered}"));
    }
    Ok(())
}

#[test]
fn every_bad_scene_fails_with_its_diagnostic() {
    let library = fixture_library();
    let mut cases: Vec<PathBuf> = fs::read_dir(tests_dir().join("scene_bad"))
        .expect("tests/scene_bad exists")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.join("scene.toml").is_file())
        .collect();
    cases.sort();
    assert!(cases.len() >= 20, "the corpus has {} cases; it should cover at least 20", cases.len());
    let failures: Vec<String> = cases.iter().filter_map(|c| run_case(c, &library).err()).collect();
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}
