//! The tutorial's steps (`book/src/tutorial.md`) are files: each folder of
//! `book/examples/tutorial/` holds the material as it stands at that step, and `expected.txt`,
//! what `downpour check materials/wet_ledge.toml` prints there (stdout, then stderr), which the
//! page includes. This test runs each check and compares, so the positions the page shows are
//! the tool's. `DOWNPOUR_BLESS=1` rewrites `expected.txt`.

mod common;

use std::process::Command;

use common::{bin, blessing, repo};

#[test]
fn every_tutorial_step_prints_what_the_page_shows() {
    let steps = repo().join("book/examples/tutorial");
    let mut names: Vec<_> =
        std::fs::read_dir(&steps).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    names.sort();
    assert!(names.len() >= 4, "the tutorial has {} steps", names.len());
    let mut failures = Vec::new();
    for step in &names {
        let output = Command::new(bin())
            .current_dir(step)
            .args(["check", "--includes"])
            .arg(repo().join("includes"))
            .arg("materials/wet_ledge.toml")
            .output()
            .unwrap();
        let printed = format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
        let expected_path = step.join("expected.txt");
        if blessing() {
            std::fs::write(&expected_path, &printed).unwrap();
        }
        let expected = std::fs::read_to_string(&expected_path).unwrap_or_default();
        let code = if expected.contains(": error: ") { 1 } else { 0 };
        if printed != expected || output.status.code() != Some(code) {
            failures.push(format!("{}: exit {:?}, printed\n{printed}", step.display(), output.status.code()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
