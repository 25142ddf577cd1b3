//! Every committed scene (`scenes/*/scene.toml`) parses and checks against the repository's
//! material library: its materials, axis values, parameters, meshes and lightmaps all exist.

use std::path::PathBuf;

use downpour_dsl::build::{load_library, LibraryPaths};
use downpour_dsl::scene_parse::{check_against_library, load_scene};

#[test]
fn every_committed_scene_checks_against_the_library() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let library = load_library(&LibraryPaths::in_repository(&repo)).unwrap_or_else(|d| panic!("{d}"));
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(repo.join("scenes"))
        .expect("scenes/ exists")
        .filter_map(Result::ok)
        .map(|e| e.path().join("scene.toml"))
        .filter(|p| p.is_file())
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 4, "{} scenes", scenes.len());
    for path in scenes {
        let scene = load_scene(&path).unwrap_or_else(|d| panic!("{d}"));
        check_against_library(&scene, &library).unwrap_or_else(|d| panic!("{d}"));
    }
}
