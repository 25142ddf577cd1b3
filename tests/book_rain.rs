//! The examples the rain chapters of the book show (`rain.md`, `lights.md`, `rain_halos.md`,
//! `glass.md`, `reflections.md`)
//! are what the tool takes: a block of scene effects is appended to the rain scene's objects and
//! resolved against the library; a block of objects is an excerpt of the ToyShop scene, line for
//! line; a block of an effect file's tables is an excerpt of that effect file. Blocks that
//! include a whole file (`{{#include …}}`) show the file itself. A block of any other kind fails
//! the test, so no example goes unchecked. The scene-file chapter's whole scene is built too.

mod common;

use std::sync::Arc;

use common::repo;
use downpour_dsl::build::{self, LibraryPaths};
use downpour_dsl::scene_parse::parse_scene;
use downpour_dsl::SourceFile;

/// The ```toml blocks of a book page.
fn toml_blocks(page: &str) -> Vec<String> {
    let text = std::fs::read_to_string(repo().join("book/src").join(page)).expect("book page");
    let mut blocks = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in text.lines() {
        match (&mut current, line.trim_start()) {
            (None, l) if l.starts_with("```toml") => current = Some(Vec::new()),
            (Some(lines), l) if l.starts_with("```") => {
                blocks.push(lines.join("\n"));
                current = None;
            }
            (Some(lines), _) => lines.push(line),
            (None, _) => {}
        }
    }
    blocks
}

/// A line without its trailing `#` comment and surrounding space (no example puts `#` in a string).
fn code(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

/// Every line of code in `block` stands, as code, in the file at `path`.
fn assert_excerpt(page: &str, block: &str, path: &str) {
    let file = std::fs::read_to_string(repo().join(path)).expect("excerpted file");
    let lines: Vec<&str> = file.lines().map(code).collect();
    for line in block.lines().map(code).filter(|l| !l.is_empty()) {
        assert!(lines.contains(&line), "{page}: `{line}` is not in {path}");
    }
}

/// The rain scene's objects with `effects` as its effects, resolved against the library.
fn assert_resolves(page: &str, effects: &str) {
    let path = repo().join("scenes/rain/scene.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let objects = text.split("\n[effects.").next().unwrap();
    let file = Arc::new(SourceFile::new("scenes/rain/scene.toml", path.clone(), format!("{objects}\n{effects}\n")));
    let scene = parse_scene(file, path.parent().unwrap().to_path_buf())
        .unwrap_or_else(|d| panic!("{page}: the example's effects do not parse:\n{d}\n{effects}"));
    let library = build::load_library(&LibraryPaths::in_repository(&repo())).unwrap_or_else(|d| panic!("{d}"));
    downpour_dsl::reach::resolve_frame(&scene, &library)
        .unwrap_or_else(|d| panic!("{page}: the example's effects do not resolve:\n{d}\n{effects}"));
}

#[test]
fn the_rain_chapters_examples_are_what_the_tool_takes() {
    let mut checked = 0;
    for page in ["rain.md", "lights.md", "rain_halos.md", "glass.md", "reflections.md"] {
        for block in toml_blocks(page) {
            if block.trim_start().starts_with("{{#include") {
                continue;
            }
            if block.contains("[effects.") {
                assert_resolves(page, &block);
            } else if block.contains("[[objects]]") {
                assert_excerpt(page, &block, "scenes/toyshop/scene.toml");
            } else if block.contains("[buffers.") || block.contains("[targets.") || block.contains("[[passes]]") {
                let effect = if page == "glass.md" {
                    "materials/glass/droplets.effect.toml"
                } else {
                    "materials/rain/rain.effect.toml"
                };
                assert_excerpt(page, &block, effect);
            } else {
                panic!("{page}: a TOML example no test checks:\n{block}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 5, "only {checked} examples found");
}

/// The scene-file chapter (`scenes.md`) shows one whole scene: it parses as a scene of the
/// ToyShop folder (whose meshes and lightmaps it names) and builds against the library, so its
/// keys, commented options included once uncommented, are the tool's.
#[test]
fn the_scene_chapters_example_is_a_scene_that_builds() {
    let blocks = toml_blocks("scenes.md");
    assert_eq!(blocks.len(), 1, "scenes.md shows one scene");
    let folder = repo().join("scenes/toyshop");
    let parse = |text: String| {
        let file = Arc::new(SourceFile::new("book/src/scenes.md", folder.join("book_example.toml"), text));
        parse_scene(file, folder.clone())
    };
    let scene = parse(blocks[0].clone()).unwrap_or_else(|d| panic!("scenes.md's example does not parse:\n{d}"));
    let library = build::load_library(&LibraryPaths::in_repository(&repo())).unwrap_or_else(|d| panic!("{d}"));
    build::plan_for_scene(library, &scene, 1000).unwrap_or_else(|d| panic!("scenes.md's example does not build:\n{d}"));
    // The optional keys it shows commented out are keys of the tool too.
    let uncommented: String = blocks[0]
        .lines()
        .map(|l| match l.trim_start().strip_prefix("# ") {
            Some(rest) if rest.starts_with("root =") || rest.starts_with("jacobi_tolerance =") => {
                rest.split('#').next().unwrap_or("").to_owned()
            }
            _ => l.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(uncommented.contains("root = \"..\"") && uncommented.contains("jacobi_tolerance = 0.01"));
    parse(uncommented).unwrap_or_else(|d| panic!("scenes.md's commented options do not parse:\n{d}"));
}
