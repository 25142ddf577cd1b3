//! The bad-input corpus: each folder of `tests/bad_input/` is a material library with one
//! mistake in it (and its own `includes/` where the mistake is in the include library). The
//! test runs `downpour build` on it over an existing pack and checks that
//!
//! * the exit code is 1,
//! * stderr is exactly `expected.txt` (the rendered diagnostic: file:line:col, source line,
//!   caret, hint),
//! * the pack at `--out` is byte-for-byte what it was, and no temporary file is left beside it.
//!
//! `DOWNPOUR_BLESS=1 cargo test --test bad_input` rewrites the `expected.txt` files; review the
//! diff before committing it.

mod common;

use std::fs;
use std::path::Path;
use std::process::Command;

use common::{bin, blessing, corpus_dir};

const OLD_PACK: &[u8] = b"an existing pack that a failed build must not touch";

fn run_case(case: &Path) -> Result<(), String> {
    let out_dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let pack = out_dir.path().join("library.pack");
    fs::write(&pack, OLD_PACK).map_err(|e| e.to_string())?;
    let includes = if case.join("includes").is_dir() { "includes".to_string() } else { "../includes".to_string() };
    let mut args = vec![
        "build".to_string(),
        "--materials".into(),
        "materials".into(),
        "--includes".into(),
        includes,
        "--no-cache".into(),
        "--out".into(),
        pack.to_string_lossy().into_owned(),
    ];
    if let Ok(extra) = fs::read_to_string(case.join("args")) {
        args.extend(extra.split_whitespace().map(str::to_string));
    }
    let output = Command::new(bin()).args(&args).current_dir(case).output().map_err(|e| e.to_string())?;
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let name = case.file_name().unwrap_or_default().to_string_lossy();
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
    if !stderr.lines().next().is_some_and(|l| l.contains("error")) {
        return Err(format!("{name}: stderr does not start with an error:\n{stderr}"));
    }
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
fn every_bad_input_fails_cleanly_with_its_diagnostic() {
    let root = corpus_dir("bad_input");
    let mut cases: Vec<_> = fs::read_dir(&root)
        .expect("tests/bad_input exists")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.join("materials").is_dir())
        .collect();
    cases.sort();
    assert!(cases.len() >= 25, "the corpus has {} cases; it should cover at least 25", cases.len());
    let failures: Vec<String> = cases.iter().filter_map(|c| run_case(c).err()).collect();
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// Diagnostics that have a position must say `file:line:col` on their first line.
#[test]
fn positioned_diagnostics_lead_with_file_line_col() {
    let root = corpus_dir("bad_input");
    for entry in fs::read_dir(&root).expect("corpus").filter_map(Result::ok) {
        let Ok(text) = fs::read_to_string(entry.path().join("expected.txt")) else { continue };
        let first = text.lines().next().unwrap_or_default();
        if text.contains("┌─") {
            let loc = first.split(": error").next().unwrap_or_default();
            let parts: Vec<&str> = loc.rsplitn(3, ':').collect();
            assert!(
                parts.len() == 3 && parts[0].parse::<usize>().is_ok() && parts[1].parse::<usize>().is_ok(),
                "{}: first line `{first}` is not file:line:col",
                entry.path().display()
            );
        }
    }
}

/// `downpour check` reports the same problems without compiling, and also exits 1.
#[test]
fn check_rejects_what_build_rejects_before_compiling() {
    let case = corpus_dir("bad_input").join("unknown_key");
    let output = Command::new(bin())
        .args(["check", "--materials", "materials", "--includes", "../includes"])
        .current_dir(&case)
        .output()
        .expect("run downpour");
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("materials/m.toml:2:1: error: unknown key `domian` in [material]"), "{stderr}");
}

/// `downpour check` compiles the GLSL of every permutation too, so a type error in a code block
/// is found by `check` as by `build`, at the material's line; `--no-compile` checks the files
/// alone.
#[test]
fn check_compiles_the_glsl_unless_told_not_to() {
    let case = corpus_dir("bad_input").join("glsl_error");
    let cache = tempfile::tempdir().unwrap();
    let check = |extra: &[&str]| {
        Command::new(bin())
            .args(["check", "--materials", "materials", "--includes", "../includes", "--cache"])
            .arg(cache.path())
            .args(extra)
            .current_dir(&case)
            .output()
            .expect("run downpour")
    };
    let compiled = check(&[]);
    let stderr = String::from_utf8_lossy(&compiled.stderr);
    assert_eq!(compiled.status.code(), Some(1), "{stderr}");
    assert!(stderr.starts_with("materials/m.toml:18:15: error: GLSL: undeclared identifier: 'wetness'"), "{stderr}");
    let files_only = check(&["--no-compile"]);
    assert_eq!(files_only.status.code(), Some(0), "{}", String::from_utf8_lossy(&files_only.stderr));
    assert!(String::from_utf8_lossy(&files_only.stdout).contains("not compiled"));
}

/// An include that is a symbolic link to a file outside the include library is refused, and
/// nothing of that file is read into the diagnostic.
#[cfg(unix)]
#[test]
fn an_include_linking_outside_the_library_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    let outside = dir.path().join("secret.glsl");
    fs::write(&outside, "// the secret first line\nfloat secret() { return 1.0; }\n").unwrap();
    let includes = dir.path().join("includes");
    fs::create_dir_all(&includes).unwrap();
    for f in ["fog.glsl", "math.glsl"] {
        fs::copy(corpus_dir("bad_input").join("includes").join(f), includes.join(f)).unwrap();
    }
    std::os::unix::fs::symlink(&outside, includes.join("evil.glsl")).unwrap();
    let materials = dir.path().join("materials");
    fs::create_dir_all(&materials).unwrap();
    let text = fs::read_to_string(corpus_dir("bad_input").join("glsl_error/materials/m.toml")).unwrap();
    fs::write(materials.join("m.toml"), text.replace("o.alpha = wetness;", "o.alpha = 1.0;")).unwrap();
    let output = Command::new(bin())
        .args(["build", "--no-cache", "--materials", "materials", "--includes", "includes", "--out", "p.pack"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("includes/evil.glsl: error: include is a link to a file outside the include library"),
        "{stderr}"
    );
    assert!(!stderr.contains("secret"), "the diagnostic shows the outside file: {stderr}");
    assert!(!dir.path().join("p.pack").exists());
}

fn build_small_pack(dir: &Path) -> std::path::PathBuf {
    let case = corpus_dir("bad_input").join("glsl_error");
    let good = dir.join("materials");
    fs::create_dir_all(&good).unwrap();
    let text = fs::read_to_string(case.join("materials/m.toml")).unwrap().replace("wetness", "1.0");
    fs::write(good.join("m.toml"), text).unwrap();
    let pack = dir.join("p.pack");
    let includes = corpus_dir("bad_input").join("includes");
    let status = Command::new(bin())
        .args(["build", "--no-cache", "--materials"])
        .arg(&good)
        .arg("--includes")
        .arg(&includes)
        .arg("--out")
        .arg(&pack)
        .status()
        .unwrap();
    assert!(status.success());
    pack
}

fn inspect_error(pack: &Path) -> (Option<i32>, String) {
    let output = Command::new(bin()).arg("inspect").arg(pack).output().unwrap();
    (output.status.code(), String::from_utf8_lossy(&output.stderr).into_owned())
}

#[test]
fn damaged_packs_are_refused_with_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let pack = build_small_pack(dir.path());
    let bytes = fs::read(&pack).unwrap();
    assert_eq!(inspect_error(&pack).0, Some(0));

    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", bytes[..bytes.len() / 2].to_vec(), "is truncated"),
        (
            "flipped",
            {
                let mut b = bytes.clone();
                let mid = b.len() - 100;
                b[mid] ^= 0x40;
                b
            },
            "checksum does not match",
        ),
        (
            "version",
            {
                let mut b = bytes.clone();
                b[8] = 99;
                b
            },
            "format version 99",
        ),
        ("not a pack", b"PK\x03\x04 a zip file".to_vec(), "not a downpour shader pack"),
        ("empty", Vec::new(), "not a downpour shader pack"),
        ("trailing", [bytes.as_slice(), b"xx"].concat(), "trailing bytes"),
    ];
    for (name, data, needle) in cases {
        let path = dir.path().join(format!("{}.pack", name.replace(' ', "_")));
        fs::write(&path, data).unwrap();
        let (code, stderr) = inspect_error(&path);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        assert!(stderr.contains(needle), "{name}: `{stderr}` should say `{needle}`");
    }
    let (code, stderr) = inspect_error(&dir.path().join("missing.pack"));
    assert_eq!(code, Some(1));
    assert!(stderr.contains("cannot read pack"), "{stderr}");
}

/// Packs forged to pass the whole-file checksum: a module altered after the blob table was
/// written, a module made malformed with its hash and the checksum recomputed, and a manifest
/// whose layouts lack bindings the modules declare. Each is refused before anything reaches a
/// driver, naming the module and the permutation.
#[test]
fn forged_packs_with_valid_checksums_are_refused() {
    use downpour_dsl::pack::Pack;
    let dir = tempfile::tempdir().unwrap();
    let pack = build_small_pack(dir.path());
    let good = Pack::read(&pack).unwrap();

    let mut altered = good.clone();
    altered.modules[0][10] ^= 0x1;
    let mut malformed = good.clone();
    // The first instruction claims more words than the module holds.
    malformed.modules[0][5] = (0xffff << 16) | (malformed.modules[0][5] & 0xffff);
    let bytes: Vec<u8> = malformed.modules[0].iter().flat_map(|w| w.to_le_bytes()).collect();
    malformed.module_hashes[0] = *blake3::hash(&bytes).as_bytes();
    let mut not_spirv = good.clone();
    not_spirv.modules[0][0] = 0xdead_beef;
    let bytes: Vec<u8> = not_spirv.modules[0].iter().flat_map(|w| w.to_le_bytes()).collect();
    not_spirv.module_hashes[0] = *blake3::hash(&bytes).as_bytes();

    for (name, forged, needle) in [
        ("altered", altered, "does not match its hash in the blob table"),
        ("malformed", malformed, "is not valid SPIR-V: instruction at word 5"),
        ("not_spirv", not_spirv, "is not valid SPIR-V: magic number 0xdeadbeef"),
    ] {
        let path = dir.path().join(format!("{name}.pack"));
        fs::write(&path, forged.to_bytes()).unwrap();
        let (code, stderr) = inspect_error(&path);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(needle) && stderr.contains("module 0 (permutation"),
            "{name}: `{stderr}` should say `{needle}`"
        );
    }

    // A manifest whose layouts lack a binding the modules declare: the runtime would build a
    // pipeline layout without the descriptor the shader reads.
    let mut short = good.clone();
    for layout in &mut short.manifest.layouts {
        layout.bindings.retain(|b| b.set != 1);
    }
    let path = dir.path().join("short_layout.pack");
    fs::write(&path, short.to_bytes()).unwrap();
    let (code, stderr) = inspect_error(&path);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("declares set 1 binding 0, which its layout in the manifest does not"), "{stderr}");
    assert!(stderr.contains("permutation "), "{stderr}");
}

/// A reader that stops early (`downpour inspect PACK | head -1`) ends `inspect` by SIGPIPE, as
/// any command-line tool, and never in a panic: the pipe is closed before the pack is read.
#[cfg(unix)]
#[test]
fn a_closed_output_pipe_ends_inspect_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let pack = build_small_pack(dir.path());
    for _ in 0..3 {
        let mut child = Command::new(bin())
            .arg("inspect")
            .arg(&pack)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
        let status = output.status;
        assert!(status.success() || status.signal() == Some(13), "inspect ended with {status:?}: {stderr}");
    }
}

/// `downpour check FILE.effect.toml` reads an effect file as an effect (not as a material) and
/// checks it against the library's materials: the library's glow passes; an effect whose pass
/// runs a material the library lacks fails at that line.
#[test]
fn check_reads_effect_files_as_effects() {
    let ok = Command::new(bin())
        .args(["check", "--no-compile", "materials/post/glow.effect.toml"])
        .current_dir(common::repo())
        .output()
        .expect("run downpour");
    let stdout = String::from_utf8_lossy(&ok.stdout);
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(stdout.contains("glow: effect, ") && stdout.contains("ok: 1 effect files, checked against"), "{stdout}");
    let dir = tempfile::tempdir().unwrap();
    let effect = dir.path().join("broken.effect.toml");
    std::fs::write(
        &effect,
        "[effect]\ndescription = \"x\"\nstage = \"post\"\n\n[[passes]]\nname = \"a\"\nkind = \"fullscreen\"\n\
         material = \"no_such\"\nwrites = [\"hdr\"]\n",
    )
    .unwrap();
    let bad = Command::new(bin())
        .args(["check", "--no-compile"])
        .arg(&effect)
        .current_dir(common::repo())
        .output()
        .expect("run downpour");
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("broken.effect.toml:8:12: error: pass `a` runs material `no_such`"), "{stderr}");
}

/// A pack budget past the most permutations a build will enumerate is a usage error, exit 1,
/// before anything is read.
#[test]
fn a_pack_budget_past_the_limit_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.pack");
    let output = Command::new(bin())
        .args(["build", "--pack-budget", "99999999999", "--out"])
        .arg(&out)
        .current_dir(common::repo())
        .output()
        .expect("run downpour");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("99999999999 is not in 1..=1048576"), "{stderr}");
    assert!(!out.exists());
}
