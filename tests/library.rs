//! The repository's material library as a whole: it builds, it is big enough, every SPIR-V
//! module passes `spirv-val`, builds are deterministic, and rebuilds compile only what changed.

mod common;

use std::fs;
use std::path::Path;
use std::process::Command;

use common::{bin, repo};
use downpour_dsl::build::{self, BuildOptions, LibraryPaths, DEFAULT_PACK_BUDGET};
use downpour_dsl::pack::Pack;

fn options(out: &Path, cache: Option<&Path>) -> BuildOptions<'static> {
    BuildOptions {
        out: out.to_path_buf(),
        cache: cache.map(Path::to_path_buf),
        jobs: 2,
        pack_budget: DEFAULT_PACK_BUDGET,
        progress: &|_, _| {},
    }
}

fn copy_dir(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for entry in fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn library_builds_with_inspect_counts_and_valid_spirv() {
    let dir = tempfile::tempdir().unwrap();
    let pack_path = dir.path().join("library.pack");
    let status = Command::new(bin())
        .current_dir(repo())
        .args(["build", "--jobs", "2", "--cache"])
        .arg(dir.path().join("cache"))
        .arg("--out")
        .arg(&pack_path)
        .status()
        .unwrap();
    assert!(status.success());
    let output = Command::new(bin()).arg("inspect").arg("--json").arg(&pack_path).output().unwrap();
    assert!(output.status.success());
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    for key in ["materials", "permutations", "unique_modules", "bytes"] {
        assert!(json.get(key).is_some(), "inspect --json lacks `{key}`");
    }
    // Permutations per effect family (folder of the library): they add up to the pack's, and
    // each family with an effect file names it.
    let families = json["families"].as_array().expect("inspect --json lists the families");
    let sum: u64 = families.iter().map(|f| f["permutations"].as_u64().unwrap()).sum();
    assert_eq!(sum, json["permutations"].as_u64().unwrap(), "{families:?}");
    let family = |name: &str| families.iter().find(|f| f["name"] == name).unwrap_or_else(|| panic!("no {name}"));
    for (name, effect, material) in
        [("rain", "rain", "splash"), ("water", "water", "water_ripples"), ("post", "glow", "tonemap")]
    {
        let f = family(name);
        assert!(f["effects"].as_array().unwrap().iter().any(|e| e == effect), "{f}");
        assert!(f["materials"].as_array().unwrap().iter().any(|m| m == material), "{f}");
    }
    let permutations = json["permutations"].as_u64().unwrap();
    assert!(permutations >= 150, "the library has {permutations} permutations; the first cut needs at least 150");
    assert_eq!(json["bytes"].as_u64().unwrap(), fs::metadata(&pack_path).unwrap().len());

    let pack = Pack::read(&pack_path).unwrap();
    assert_eq!(pack.manifest.permutations.len() as u64, permutations);
    // `inspect --tree`: a material's permutations as a tree of its passes and axis values,
    // one leaf (a line ending in its key) per permutation, in the material's order.
    let tree = Command::new(bin()).args(["inspect", "--tree", "wet_pavement"]).arg(&pack_path).output().unwrap();
    let text = String::from_utf8_lossy(&tree.stdout);
    assert!(tree.status.success(), "{}", String::from_utf8_lossy(&tree.stderr));
    let theirs: Vec<String> =
        pack.manifest.permutations.iter().filter(|p| p.material == "wet_pavement").map(|p| p.key.to_string()).collect();
    let leaves: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split("  ").last().filter(|k| k.len() == 16 && k.chars().all(|c| c.is_ascii_hexdigit())))
        .collect();
    assert_eq!(leaves.len(), theirs.len(), "{text}");
    assert!(theirs.iter().all(|k| leaves.contains(&k.as_str())), "{text}");
    assert!(
        text.starts_with(&format!(
            "wet_pavement ({} permutations)\n├─ pass main\n│  ├─ shadows = pcf_rotated\n",
            theirs.len()
        )),
        "{text}"
    );
    let unknown = Command::new(bin()).args(["inspect", "--tree", "no_such"]).arg(&pack_path).output().unwrap();
    assert_eq!(unknown.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("the pack has no permutations of material `no_such`"));
    assert_eq!(json["unique_modules"].as_u64().unwrap(), pack.modules.len() as u64);
    let spirv_dir = dir.path().join("spirv");
    fs::create_dir_all(&spirv_dir).unwrap();
    let mut failures = Vec::new();
    for (i, words) in pack.modules.iter().enumerate() {
        let path = spirv_dir.join(format!("{i}.spv"));
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        fs::write(&path, bytes).unwrap();
        let out = Command::new("spirv-val")
            .args(["--target-env", "vulkan1.2"])
            .arg(&path)
            .output()
            .expect("spirv-val from Debian's spirv-tools must be installed (.ci/setup installs it)");
        if !out.status.success() {
            let users: Vec<String> = pack
                .manifest
                .permutations
                .iter()
                .filter(|p| p.stages.iter().any(|s| s.module as usize == i))
                .map(|p| format!("{} {}", p.material, p.key))
                .take(3)
                .collect();
            failures.push(format!("module {i} ({}): {}", users.join(", "), String::from_utf8_lossy(&out.stderr)));
        }
    }
    assert!(failures.is_empty(), "{} modules fail spirv-val:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn two_clean_builds_are_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let paths = LibraryPaths::in_repository(&repo());
    let a = dir.path().join("a.pack");
    let b = dir.path().join("b.pack");
    build::build_pack(&paths, &options(&a, Some(&dir.path().join("cache-a")))).unwrap();
    // The second build runs on one thread, so a dependence on scheduling order would show.
    let mut opts = options(&b, Some(&dir.path().join("cache-b")));
    opts.jobs = 1;
    build::build_pack(&paths, &opts).unwrap();
    assert!(fs::read(&a).unwrap() == fs::read(&b).unwrap(), "two clean builds differ");
}

#[test]
fn rebuilds_compile_only_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&repo().join("materials"), &dir.path().join("materials"));
    copy_dir(&repo().join("includes"), &dir.path().join("includes"));
    let paths = LibraryPaths::in_repository(dir.path());
    let out = dir.path().join("library.pack");
    let cache = dir.path().join("cache");
    let cold = build::build_pack(&paths, &options(&out, Some(&cache))).unwrap();
    assert_eq!(cold.compile.cache_hits, 0);
    assert!(cold.written);

    let noop = build::build_pack(&paths, &options(&out, Some(&cache))).unwrap();
    assert_eq!(noop.compile.compiled, 0, "a no-op rebuild compiles nothing");
    assert!(!noop.written, "a no-op rebuild leaves the pack file alone");

    // Edit one material's fragment code: only its fragment sources change.
    let before = build::plan(build::load_library(&paths).unwrap(), DEFAULT_PACK_BUDGET).unwrap();
    let file = dir.path().join("materials/street/wet_pavement.toml");
    let text = fs::read_to_string(&file).unwrap();
    let edited =
        text.replacen("SurfaceOut surface(SurfaceIn s) {", "SurfaceOut surface(SurfaceIn s) {\n    // edited\n", 1);
    assert_ne!(text, edited, "wet_pavement.toml defines surface()");
    fs::write(&file, edited).unwrap();
    let after = build::plan(build::load_library(&paths).unwrap(), DEFAULT_PACK_BUDGET).unwrap();
    let sources = |p: &build::Plan| -> std::collections::HashSet<String> {
        p.permutations.iter().flat_map(|q| q.stages.iter().map(|s| s.body.clone())).collect()
    };
    let old = sources(&before);
    let changed = sources(&after).difference(&old).count();
    assert!(changed > 0);
    let edit = build::build_pack(&paths, &options(&out, Some(&cache))).unwrap();
    assert_eq!(edit.compile.compiled, changed, "an edit recompiles exactly the sources it changed");
    assert!(edit.written);
}

#[test]
fn a_corrupt_cache_entry_is_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let paths = LibraryPaths::in_repository(&repo());
    let out = dir.path().join("library.pack");
    let cache = dir.path().join("cache");
    build::build_pack(&paths, &options(&out, Some(&cache))).unwrap();
    let clean = fs::read(&out).unwrap();
    // Damage every cache entry in one folder.
    let shard = fs::read_dir(&cache).unwrap().filter_map(Result::ok).find(|e| e.path().is_dir()).unwrap().path();
    let mut damaged = 0;
    for entry in fs::read_dir(&shard).unwrap() {
        let path = entry.unwrap().path();
        let mut bytes = fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 5] ^= 0x55;
        fs::write(&path, bytes).unwrap();
        damaged += 1;
    }
    fs::remove_file(&out).unwrap();
    let report = build::build_pack(&paths, &options(&out, Some(&cache))).unwrap();
    assert_eq!(report.compile.compiled, damaged, "each damaged entry is recompiled");
    assert_eq!(fs::read(&out).unwrap(), clean, "and the pack is as before");
}
