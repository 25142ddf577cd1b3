//! Function-level pruning of include modules changes what glslang reads, never what it
//! produces: every distinct stage of the library compiles to the same SPIR-V from its pruned
//! and from its whole-module flattened source, and the pruned source is smaller.

mod common;

use std::collections::BTreeMap;

use downpour_dsl::build::{self, LibraryPaths};
use downpour_dsl::compile::compile_glsl;
use downpour_dsl::material::Stage;

fn stage_of(name: &str) -> Stage {
    match name.rsplit('.').next() {
        Some("vert") => Stage::Vertex,
        Some("frag") => Stage::Fragment,
        _ => Stage::Compute,
    }
}

#[test]
fn pruned_sources_compile_to_the_same_spirv_and_are_smaller() {
    let lib = build::load_library(&LibraryPaths::in_repository(&common::repo())).unwrap();
    let plan = build::plan(lib, u64::MAX).unwrap();
    let files: Vec<_> = plan.library.materials.iter().map(|m| m.file.clone()).collect();
    let whole: BTreeMap<String, String> = build::flattened_files(&plan, false).into_iter().collect();
    let pruned: BTreeMap<String, String> = build::flattened_files(&plan, true).into_iter().collect();
    // One representative per distinct pruned source keeps the test quick.
    let mut seen = std::collections::HashSet::new();
    let (mut bytes_whole, mut bytes_pruned, mut compared) = (0usize, 0usize, 0usize);
    for (name, text) in &pruned {
        bytes_whole += whole[name].len();
        bytes_pruned += text.len();
        if !seen.insert(text.clone()) {
            continue;
        }
        let stage = stage_of(name);
        let a = compile_glsl(&whole[name], stage, &plan.library.includes, &[], &files).unwrap();
        let b = compile_glsl(text, stage, &plan.library.includes, &[], &files).unwrap();
        assert!(a == b, "{name}: pruning changed the SPIR-V");
        compared += 1;
    }
    assert!(compared > 100, "compared {compared} stages");
    assert!(bytes_pruned < bytes_whole, "pruning removed nothing: {bytes_pruned} of {bytes_whole} bytes");
}
