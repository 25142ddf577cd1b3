//! The bad-input corpus of effects: each folder of `tests/effect_bad_input/` is a small scene
//! with one mistake in its effect settings, or in an effect file of its own library folder
//! (`effects/`, named by `[scene] library = ["effects"]`). `_good/` is the scene and effect they
//! are all made from, without the mistake. The test runs
//! `downpour build --scene <case>/scene.toml --no-cache` from the repository root, over an
//! existing pack, and checks that
//!
//! * the exit code is 1,
//! * stderr is exactly `expected.txt` (file:line:col, source line, caret, label, hint),
//! * the caret sits at the column the first line names,
//! * the pack at `--out` is byte-for-byte what it was, and no temporary file is left beside it.
//!
//! `DOWNPOUR_BLESS=1 cargo test --test effect_bad_input` rewrites the `expected.txt` files;
//! review the diff before committing it.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{bin, blessing, corpus_dir, repo};

const CORPUS: &str = "effect_bad_input";
const MIN_CASES: usize = 24;
const OLD_PACK: &[u8] = b"an existing pack that a failed build must not touch";

/// `downpour build --scene tests/effect_bad_input/<case>/scene.toml` with the repository's
/// library, from the repository root (so that diagnostics name repository-relative files).
fn build(case: &str, pack: &Path) -> Output {
    Command::new(bin())
        .args(["build", "--materials", "materials", "--includes", "includes", "--no-cache", "--scene"])
        .arg(format!("tests/{CORPUS}/{case}/scene.toml"))
        .arg("--out")
        .arg(pack)
        .current_dir(repo())
        .output()
        .expect("run downpour")
}

/// The cases: every folder of the corpus except those starting with `_`.
fn cases() -> Vec<PathBuf> {
    let mut cases: Vec<PathBuf> = fs::read_dir(corpus_dir(CORPUS))
        .expect("tests/effect_bad_input exists")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir() && !p.file_name().unwrap_or_default().to_string_lossy().starts_with('_'))
        .collect();
    cases.sort();
    cases
}

/// The first line is `file:line:col: error: ...`, and the caret under the source line sits at
/// that column.
fn check_position(stderr: &str) -> Result<(), String> {
    let first = stderr.lines().next().unwrap_or_default();
    let loc = first.split(": error").next().unwrap_or_default();
    let parts: Vec<&str> = loc.rsplitn(3, ':').collect();
    let (Some(col), Some(_line)) =
        (parts.first().and_then(|c| c.parse::<usize>().ok()), parts.get(1).and_then(|l| l.parse::<usize>().ok()))
    else {
        return Err(format!("first line `{first}` is not file:line:col"));
    };
    let caret = stderr
        .lines()
        .skip_while(|l| !l.contains("┌─"))
        .find(|l| l.trim_start().starts_with('│') && l.contains('^'))
        .ok_or_else(|| "no caret line under the source".to_string())?;
    let after_bar = caret.split_once('│').map(|(_, rest)| rest).unwrap_or_default();
    // The gutter is `│ `; the caret's column counts characters from there.
    let at = after_bar.chars().position(|c| c == '^').unwrap_or(0);
    if at != col {
        return Err(format!("the caret is at column {at}, but the first line says column {col}"));
    }
    Ok(())
}

fn run_case(case: &Path) -> Result<(), String> {
    let name = case.file_name().unwrap_or_default().to_string_lossy().into_owned();
    if !case.join("scene.toml").is_file() {
        return Err(format!("{name}: no scene.toml"));
    }
    let out_dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let pack = out_dir.path().join("scene.pack");
    fs::write(&pack, OLD_PACK).map_err(|e| e.to_string())?;
    let output = build(&name, &pack);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    if output.status.code() != Some(1) {
        return Err(format!("{name}: expected exit code 1, got {:?}\n{stderr}", output.status.code()));
    }
    if fs::read(&pack).map_err(|e| e.to_string())? != OLD_PACK {
        return Err(format!("{name}: the existing pack was modified"));
    }
    let leftovers: Vec<_> = fs::read_dir(out_dir.path()).map_err(|e| e.to_string())?.collect();
    if leftovers.len() != 1 {
        return Err(format!("{name}: the build left {} files beside the pack", leftovers.len() - 1));
    }
    check_position(&stderr).map_err(|e| format!("{name}: {e}\n{stderr}"))?;
    let expected_path = case.join("expected.txt");
    if blessing() {
        fs::write(&expected_path, &stderr).map_err(|e| e.to_string())?;
        return Ok(());
    }
    let expected = fs::read_to_string(&expected_path)
        .map_err(|_| format!("{name}: no expected.txt; run with DOWNPOUR_BLESS=1 and review it"))?;
    if expected != stderr {
        return Err(format!("{name}: diagnostic differs\n--- expected\n{expected}\n--- actual\n{stderr}"));
    }
    Ok(())
}

#[test]
fn every_effect_mistake_fails_cleanly_with_its_diagnostic() {
    let cases = cases();
    let failures: Vec<String> = cases.iter().filter_map(|c| run_case(c).err()).collect();
    println!("ran {} effect bad-input cases, {} failed", cases.len(), failures.len());
    assert!(cases.len() >= MIN_CASES, "the corpus has {} cases; it should cover at least {MIN_CASES}", cases.len());
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// The scene the cases are made from builds: each case fails for its one mistake, and the
/// scene's own library folder (`_good/effects/`, an effect the library does not have) is loaded.
#[test]
fn the_corpus_base_scene_builds() {
    let out_dir = tempfile::tempdir().unwrap();
    let pack = out_dir.path().join("scene.pack");
    fs::write(&pack, OLD_PACK).unwrap();
    let output = build("_good", &pack);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let bytes = fs::read(&pack).unwrap();
    assert_ne!(bytes, OLD_PACK, "the pack was not written");
    // Only the scene's own `soften` effect binds these two; the pack holds their permutations.
    for material in ["kawase_blur", "glow_combine"] {
        assert!(bytes.windows(material.len()).any(|w| w == material.as_bytes()), "the pack lacks `{material}`");
    }
}
