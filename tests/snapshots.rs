//! Snapshot tests of generated code. The GLSL of every permutation and stage of the
//! repository's library is committed under `tests/snapshots/glsl/`, and the permutation list
//! under `tests/snapshots/permutations.txt`; any difference fails with the files that changed.
//!
//! Accept intended changes with `DOWNPOUR_BLESS=1 cargo test --test snapshots` (or
//! `cargo run -- snapshot` for the GLSL alone), then review the diff.

mod common;

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use common::{blessing, repo};
use downpour_dsl::build::{self, LibraryPaths};

fn read_tree(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for entry in entries.filter_map(Result::ok) {
        let path = entry.path();
        if path.is_dir() {
            read_tree(root, &path, out);
        } else if let (Ok(rel), Ok(text)) = (path.strip_prefix(root), fs::read_to_string(&path)) {
            out.insert(rel.to_string_lossy().replace('\\', "/"), text);
        }
    }
}

fn plan() -> build::Plan {
    let lib = build::load_library(&LibraryPaths::in_repository(&repo())).expect("the library is valid");
    build::plan(lib, u64::MAX).expect("the library plans")
}

#[test]
fn generated_glsl_matches_snapshots() {
    let plan = plan();
    let actual: BTreeMap<String, String> = build::snapshot_files(&plan).into_iter().collect();
    let root = repo().join("tests/snapshots/glsl");
    if blessing() {
        let _ = fs::remove_dir_all(&root);
        for (rel, text) in &actual {
            let path = root.join(rel);
            fs::create_dir_all(path.parent().unwrap()).unwrap();
            fs::write(path, text).unwrap();
        }
        return;
    }
    let mut expected = BTreeMap::new();
    read_tree(&root, &root, &mut expected);
    let added: Vec<&String> = actual.keys().filter(|k| !expected.contains_key(*k)).collect();
    let removed: Vec<&String> = expected.keys().filter(|k| !actual.contains_key(*k)).collect();
    let changed: Vec<&String> =
        actual.iter().filter(|(k, v)| expected.get(*k).is_some_and(|e| e != *v)).map(|(k, _)| k).collect();
    if !(added.is_empty() && removed.is_empty() && changed.is_empty()) {
        let first_diff = changed.first().map(|k| first_difference(&expected[*k], &actual[*k])).unwrap_or_default();
        panic!(
            "generated GLSL differs from tests/snapshots/glsl: {} added, {} removed, {} changed\n\
             added: {:?}\nremoved: {:?}\nchanged: {:?}\n{first_diff}\n\
             accept with DOWNPOUR_BLESS=1 cargo test --test snapshots, then review the diff",
            added.len(),
            removed.len(),
            changed.len(),
            added.iter().take(10).collect::<Vec<_>>(),
            removed.iter().take(10).collect::<Vec<_>>(),
            changed.iter().take(10).collect::<Vec<_>>(),
        );
    }
}

fn first_difference(expected: &str, actual: &str) -> String {
    for (i, (e, a)) in expected.lines().zip(actual.lines()).enumerate() {
        if e != a {
            return format!("first difference at line {}:\n- {e}\n+ {a}", i + 1);
        }
    }
    format!("lengths differ: {} vs {} lines", expected.lines().count(), actual.lines().count())
}

/// One line per permutation: a review sees "this change adds 64 permutations" as 64 lines.
#[test]
fn permutation_list_matches_snapshot() {
    let plan = plan();
    let mut lines: Vec<String> = plan
        .permutations
        .iter()
        .map(|p| {
            let m = &plan.library.materials[p.material];
            let axes: Vec<String> = p.permutation.live_axes(m).iter().map(|(a, v)| format!("{a}={v}")).collect();
            format!("{} {} {} {}", p.key, m.name, p.permutation.pass.name(), axes.join(" "))
        })
        .collect();
    lines.sort();
    let mut text = format!("# {} permutations: key material pass axes\n", lines.len());
    for (name, c) in &plan.count.materials {
        text.push_str(&format!("# {name}: {}\n", c.total));
    }
    for l in &lines {
        text.push_str(l.trim_end());
        text.push('\n');
    }
    let path = repo().join("tests/snapshots/permutations.txt");
    if blessing() {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(&path, &text).unwrap();
        return;
    }
    let expected = fs::read_to_string(&path).unwrap_or_default();
    assert!(
        expected == text,
        "the permutation list changed: accept with DOWNPOUR_BLESS=1 cargo test --test snapshots\n{}",
        first_difference(&expected, &text)
    );
}
