//! The include library's own contract: every module opens with a comment stating what it
//! computes, its inputs and its outputs.

mod common;

use downpour_dsl::includes::IncludeLibrary;

#[test]
fn every_include_opens_with_its_contract() {
    let lib = IncludeLibrary::load(&common::repo().join("includes"), "includes").expect("the include library is valid");
    let names = lib.module_names();
    assert!(names.len() >= 7, "the core library has math, hdr, fog, fresnel, lightning, shadow, lighting");
    for required in ["math", "hdr", "fog", "fresnel", "lightning", "shadow", "lighting"] {
        assert!(names.iter().any(|n| n == required), "includes/{required}.glsl is missing");
    }
    for name in names {
        let module = lib.get(&name).unwrap();
        let header: Vec<&str> = module.file.text.lines().take_while(|l| l.starts_with("//")).collect();
        let first = header.first().copied().unwrap_or_default();
        assert!(
            first.starts_with(&format!("// {}:", name.rsplit('/').next().unwrap_or(&name))),
            "{}: the first line should be `// {name}: what it computes`, found `{first}`",
            module.file.name
        );
        for key in ["inputs:", "outputs:"] {
            assert!(
                header.iter().any(|l| l.trim_start_matches('/').trim_start().starts_with(key)),
                "{}: the opening comment has no `{key}` line",
                module.file.name
            );
        }
    }
}
