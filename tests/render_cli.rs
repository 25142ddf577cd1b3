//! `downpour render` from the outside: the acceptance render of the ToyShop corner (three
//! 320×180 PNGs and a `report.json` with finite, non-negative per-pass timings and memory by
//! category, on the validating device), and the bad inputs a user can give it, each of which
//! exits 1 with a message that says what is wrong (and where, when it is in a file) and
//! writes nothing.
//!
//! The scene corpus `tests/render_bad_input/` holds scenes with one mistake each (a parameter
//! out of its range, a missing mesh, an unknown material). Render validates a scene the way
//! `build --scene` does, so for each one `render` (with a pack, and building one) and `build
//! --scene` print the same diagnostic, byte for byte, and that text is the case's
//! `expected.txt`. `DOWNPOUR_BLESS=1 cargo test --test render_cli` rewrites them; review the
//! diff before committing it.

mod common;

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use common::{bin, blessing, corpus_dir};

fn render(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut command = Command::new(bin());
    command.arg("render").args(args);
    for (key, value) in envs {
        command.env(key, value);
    }
    command.output().expect("run downpour render")
}

/// Asserts that `output` is a bad-input failure whose stderr has every one of `needles`, and
/// that nothing was written to `out`.
fn assert_user_error(output: &Output, out: &Path, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "exit code; stderr:\n{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks `{needle}`:\n{stderr}");
    }
    assert!(!out.exists(), "{} was created by a failed render", out.display());
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = fs::read(path).expect("read PNG");
    assert!(bytes.len() > 24 && bytes.starts_with(b"\x89PNG\r\n\x1a\n") && &bytes[12..16] == b"IHDR");
    let word = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    (word(16), word(20))
}

fn finite_non_negative(value: &serde_json::Value, what: &str) -> f64 {
    let v = value.as_f64().unwrap_or_else(|| panic!("{what} is not a number: {value}"));
    assert!(v.is_finite() && v >= 0.0, "{what} = {v}");
    v
}

#[test]
fn the_toyshop_renders_three_frames_and_a_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("toyshop");
    let out_arg = out.to_string_lossy().into_owned();
    let args = ["scenes/toyshop/scene.toml", "--frames", "3", "--size", "320x180", "--out", &out_arg, "--validate"];
    let output = render(&args, &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "exit {:?}:\n{stderr}", output.status.code());

    let mut pngs: Vec<String> = fs::read_dir(&out)
        .expect("read the output folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".png"))
        .collect();
    pngs.sort();
    assert_eq!(pngs, ["frame_0000.png", "frame_0001.png", "frame_0002.png", "passes.png"]);
    pngs.pop();
    for name in &pngs {
        assert_eq!(png_size(&out.join(name)), (320, 180), "{name}");
    }

    let text = fs::read_to_string(out.join("report.json")).expect("read report.json");
    let report: serde_json::Value = serde_json::from_str(&text).expect("report.json is JSON");
    let device = report["device"].as_str().unwrap_or_default();
    assert!(!device.is_empty(), "no device name in {text}");
    assert_eq!((report["width"].as_u64(), report["height"].as_u64()), (Some(320), Some(180)));
    assert_eq!(report["frames"].as_u64(), Some(3));
    assert_eq!(report["validation_messages"].as_u64(), Some(0));
    let passes = report["passes"].as_array().expect("passes is a list");
    let names: Vec<&str> = passes.iter().filter_map(|p| p["name"].as_str()).collect();
    for pass in ["street.shadow", "street.main"] {
        assert!(names.contains(&pass), "no `{pass}` pass timing in {names:?}");
    }
    for p in passes {
        let name = p["name"].as_str().unwrap_or("?");
        let [min, median, max] =
            ["min_ms", "median_ms", "max_ms"].map(|k| finite_non_negative(&p[k], &format!("{name}.{k}")));
        assert!(min <= median && median <= max, "{name}: min {min}, median {median}, max {max}");
    }
    finite_non_negative(&report["gpu_ms_total"], "gpu_ms_total");
    finite_non_negative(&report["cpu_ms_median"], "cpu_ms_median");
    let memory = &report["memory"];
    let categories = ["render_targets", "textures", "buffers"];
    let sum: f64 = categories.iter().map(|c| finite_non_negative(&memory[c], &format!("memory.{c}"))).sum();
    assert_eq!(finite_non_negative(&memory["total"], "memory.total"), sum);
    assert!(finite_non_negative(&memory["budget"], "memory.budget") > 0.0);
    // The Markdown report shows the passes' GPU time as a bar chart, one bar a pass, and the
    // frames.
    let md = fs::read_to_string(out.join("report.md")).expect("read report.md");
    assert!(md.contains("![GPU time per pass, median over the frames](passes.png)"), "{md}");
    for name in &pngs {
        assert!(md.contains(&format!("![{name}]({name})")), "report.md does not show {name}");
    }
    // The taxi is parked: its cube map is drawn on the first frame only, and both reports say so
    // (the reflections chapter quotes them).
    assert_eq!(report["pass_runs"]["car_environment.faces"].as_u64(), Some(1), "{}", report["pass_runs"]);
    assert_eq!(report["pass_runs"]["street.main"].as_u64(), Some(3));
    assert!(md.contains("Drawn only when their view moved: car_environment.faces (1 of 3)."), "{md}");
    let (width, height) = png_size(&out.join("passes.png"));
    assert_eq!(width, 800);
    assert!(height >= 90 + 22 * passes.len() as u32, "{} passes in a chart {height} high", passes.len());
}

#[test]
fn bad_inputs_exit_1_with_a_clear_message() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let out = dir.path().join("out");
    let out_arg = out.to_string_lossy().into_owned();

    let missing = path("missing.toml");
    assert_user_error(&render(&[&missing, "--out", &out_arg], &[]), &out, &["missing.toml", "cannot read file"]);

    let broken = path("broken.toml");
    fs::write(&broken, "[scene]\nname = \"broken\"\nresolution = [64, 36\n").expect("write scene");
    assert_user_error(&render(&[&broken, "--out", &out_arg], &[]), &out, &["broken.toml:3:21", "unclosed array"]);

    for size in ["0x0", "abc"] {
        let output = render(&["scenes/test_plane", "--size", size, "--out", &out_arg], &[]);
        assert_user_error(&output, &out, &[&format!("--size `{size}`"), "WIDTHxHEIGHT"]);
    }

    // A pack built for the plane alone lacks what the shadow scene binds.
    let plane_pack = path("test_plane.pack");
    let built = Command::new(bin())
        .args(["build", "--scene", "scenes/test_plane/scene.toml", "--out", &plane_pack])
        .output()
        .expect("run downpour build");
    assert!(built.status.success(), "build --scene: {}", String::from_utf8_lossy(&built.stderr));
    let output = render(&["scenes/test_shadow", "--pack", &plane_pack, "--out", &out_arg], &[]);
    assert_user_error(
        &output,
        &out,
        &[
            "test_shadow/scene.toml:18:1: error: pack",
            "has no permutation wet_pavement pass main with shadows=pcf_rotated",
            "needed by object `plane` in pass",
            "downpour build --scene scenes/test_shadow/scene.toml",
        ],
    );

    let corrupt = path("corrupt.pack");
    fs::write(&corrupt, "not a shader pack").expect("write pack");
    let output = render(&["scenes/test_plane", "--pack", &corrupt, "--out", &out_arg], &[]);
    assert_user_error(&output, &out, &["corrupt.pack", "not a downpour shader pack"]);

    // No driver the loader can find: say what to install.
    let args = ["scenes/test_plane", "--pack", &plane_pack, "--size", "64x36", "--out", &out_arg];
    let output = render(&args, &[("VK_DRIVER_FILES", "/nonexistent.json")]);
    assert_user_error(&output, &out, &["no Vulkan device", "apt-get install", "mesa-vulkan-drivers"]);
}

fn stderr_of(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A pack built for `scenes/test_plane` in `dir`: enough for every corpus scene once its
/// mistake is fixed.
fn plane_pack(dir: &Path) -> String {
    let pack = dir.join("test_plane.pack").to_string_lossy().into_owned();
    let built = Command::new(bin())
        .args(["build", "--scene", "scenes/test_plane/scene.toml", "--out", &pack])
        .output()
        .expect("run downpour build");
    assert!(built.status.success(), "build --scene: {}", stderr_of(&built));
    pack
}

/// The corpus scenes, by case name, as paths from the repository root (the tests' working
/// directory), so the diagnostics name them the same on every machine.
fn corpus_cases() -> Vec<(String, String)> {
    let mut cases: Vec<(String, String)> = fs::read_dir(corpus_dir("render_bad_input"))
        .expect("tests/render_bad_input exists")
        .filter_map(Result::ok)
        .filter(|e| e.path().join("scene.toml").is_file())
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let scene = format!("tests/render_bad_input/{name}/scene.toml");
            (name, scene)
        })
        .collect();
    cases.sort();
    cases
}

/// Checks one corpus case; the error says what differs.
fn check_case(name: &str, scene: &str, pack: &str, dir: &Path) -> Result<(), String> {
    let out = dir.join(format!("{name}.out"));
    let out_arg = out.to_string_lossy().into_owned();
    let build_out = dir.join(format!("{name}.pack"));
    let build = Command::new(bin())
        .args(["build", "--scene", scene, "--no-cache", "--out"])
        .arg(&build_out)
        .output()
        .map_err(|e| e.to_string())?;
    let runs = [
        ("build --scene", build),
        ("render --pack", render(&[scene, "--pack", pack, "--out", &out_arg], &[])),
        ("render", render(&[scene, "--out", &out_arg], &[])),
    ];
    let expected_text = stderr_of(&runs[0].1);
    for (what, output) in &runs {
        let text = stderr_of(output);
        if output.status.code() != Some(1) {
            return Err(format!("{name}: {what} exited {:?}, not 1:\n{text}", output.status.code()));
        }
        if text != expected_text {
            return Err(format!(
                "{name}: {what} differs from build --scene\n--- build\n{expected_text}\n--- {what}\n{text}"
            ));
        }
    }
    if build_out.exists() || out.exists() {
        return Err(format!("{name}: a failed build or render wrote its output"));
    }
    // Positioned like a compiler diagnostic: `scene:line:col: error:` with the line and a caret.
    let first = expected_text.lines().next().unwrap_or_default();
    let position = first.strip_prefix(scene).and_then(|rest| rest.split(": error: ").next()).unwrap_or_default();
    let numbers: Vec<&str> = position.trim_start_matches(':').split(':').collect();
    if numbers.len() != 2 || numbers.iter().any(|n| n.parse::<u32>().is_err()) || !expected_text.contains('^') {
        return Err(format!("{name}: the diagnostic is not at {scene}:line:col with a caret:\n{expected_text}"));
    }
    let expected_path = corpus_dir("render_bad_input").join(name).join("expected.txt");
    if blessing() {
        return fs::write(&expected_path, &expected_text).map_err(|e| e.to_string());
    }
    let expected = fs::read_to_string(&expected_path)
        .map_err(|_| format!("{name}: no expected.txt; run with DOWNPOUR_BLESS=1 and review it"))?;
    if expected != expected_text {
        return Err(format!("{name}: diagnostic differs\n--- expected\n{expected}\n--- actual\n{expected_text}"));
    }
    Ok(())
}

#[test]
fn render_and_build_scene_give_the_same_diagnostic_for_each_bad_scene() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = plane_pack(dir.path());
    let cases = corpus_cases();
    let names: Vec<&str> = cases.iter().map(|(name, _)| name.as_str()).collect();
    for case in ["missing_mesh", "unknown_material", "wetness_out_of_range"] {
        assert!(names.contains(&case), "the corpus lacks `{case}`: {names:?}");
    }
    let failures: Vec<String> =
        cases.iter().filter_map(|(name, scene)| check_case(name, scene, &pack, dir.path()).err()).collect();
    assert!(failures.is_empty(), "{} of {} cases failed:\n\n{}", failures.len(), cases.len(), failures.join("\n\n"));
}

/// Without a material library (a pack rendered outside the repository) the scene is checked
/// against the pack alone; render says so, and still stops at what the pack can tell.
#[test]
fn without_a_library_render_checks_against_the_pack_and_says_so() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = plane_pack(dir.path());
    let out = dir.path().join("out");
    let out_arg = out.to_string_lossy().into_owned();
    let no_library = dir.path().join("no_materials").to_string_lossy().into_owned();
    let scene = "tests/render_bad_input/unknown_material/scene.toml";
    let output = render(&[scene, "--pack", &pack, "--materials", &no_library, "--out", &out_arg], &[]);
    assert_user_error(
        &output,
        &out,
        &[
            "note: no material library at",
            "parameter overrides unchecked",
            "unknown_material/scene.toml:18:1",
            "uses material `wet_pavment`, which the shader pack does not contain",
        ],
    );
}

/// A command line that does not parse is the user's mistake, like any bad input: exit 1 with
/// clap's message naming what is wrong, nothing written; zero frames is such a mistake.
#[test]
fn usage_errors_exit_1_and_zero_frames_is_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out_arg = out.to_string_lossy().into_owned();
    let zero = render(&["scenes/rain/scene.toml", "--frames", "0", "--out", &out_arg], &[]);
    let stderr = String::from_utf8_lossy(&zero.stderr);
    assert_eq!(zero.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("invalid value '0' for '--frames <FRAMES>'"), "{stderr}");
    assert!(!out.exists(), "nothing is written");
    let unknown = Command::new(bin()).arg("frobnicate").output().unwrap();
    let stderr = String::from_utf8_lossy(&unknown.stderr);
    assert_eq!(unknown.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("unrecognized subcommand 'frobnicate'"), "{stderr}");
    let help = Command::new(bin()).arg("--help").output().unwrap();
    assert_eq!(help.status.code(), Some(0));
    // `--out` is a folder: a file there, or above it, is refused before anything is rendered.
    let file = dir.path().join("a_file");
    std::fs::write(&file, b"kept").unwrap();
    for (out, what) in [(file.clone(), "is a file"), (file.join("frames"), "lies under a file")] {
        let output = render(&["scenes/test_plane", "--out", out.to_str().unwrap()], &[]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(&format!("{what}: a render writes a folder")), "{stderr}");
        assert_eq!(std::fs::read(&file).unwrap(), b"kept", "the file is left as it was");
    }
    // Limits (dsl::limits): a render target no larger than 16384 on a side, at most 256 threads.
    let huge = render(&["scenes/rain/scene.toml", "--size", "20000x10", "--out", &out_arg], &[]);
    let stderr = String::from_utf8_lossy(&huge.stderr);
    assert_eq!(huge.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("--size `20000x10` is larger than 16384 texels on a side"), "{stderr}");
    let jobs = Command::new(bin())
        .args(["build", "--jobs", "100000", "--out"])
        .arg(dir.path().join("p.pack"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&jobs.stderr);
    assert_eq!(jobs.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("expected a number of threads from 1 to 256"), "{stderr}");
    assert!(!out.exists() && !dir.path().join("p.pack").exists(), "nothing is written");
}

/// Files the renderer reads (`tests/render_bad_assets/`): a mesh the OBJ loader would take in
/// silently wrong (a face of two corners, a vertex at infinity) fails the render at the mesh's
/// line, and a texture whose header claims 100000² texels is refused from its header before
/// anything is allocated; exit 1, nothing written. The compiler does not read these files, so
/// `build --scene` builds these scenes.
#[test]
fn malformed_meshes_and_huge_textures_fail_the_render() {
    let dir = tempfile::tempdir().unwrap();
    for (case, line) in [
        ("face_of_two_corners", "bad.obj: line 6: a face needs at least three corners, this one has 2"),
        ("vertex_not_finite", "bad.obj: line 3: vertex x is `inf`, not a finite number"),
        ("metres_per_uv_negative", "bad.obj: line 2: metres_per_uv must be a positive number of metres, not `-2.5`"),
        ("texture_too_large", "huge.png: 100000x100000 texels, larger than 8192 on a side, the largest texture"),
        (
            "two_objects",
            "bad.obj: line 9: a second object `right` (the first, `left`, is at line 2): one OBJ file is one \
             scene object with one material; split the file, one object per file",
        ),
        (
            "material_library",
            "bad.obj: line 2: `mtllib`: an object's material comes from the scene's `material` key, not \
             from .mtl files; remove the line",
        ),
        (
            "inside_out",
            "bad.obj: 2 of 2 triangles wind against their normals (clockwise seen from where the normals \
             point): the mesh is inside out; flip the face winding or the normals",
        ),
        (
            "closed_inside_out",
            "bad.obj: the closed mesh encloses a negative volume (-8.000e0 cubic units): its 12 triangles \
             wind clockwise seen from outside, the mesh is inside out; flip the face winding",
        ),
    ] {
        let out = dir.path().join(case);
        let out_arg = out.to_string_lossy().into_owned();
        let scene = format!("tests/render_bad_assets/{case}/scene.toml");
        let output = render(&[&scene, "--out", &out_arg], &[]);
        let stderr = stderr_of(&output);
        assert_eq!(output.status.code(), Some(1), "{case}: {stderr}");
        assert!(stderr.contains(&format!("tests/render_bad_assets/{case}/{line}")), "{case}: {stderr}");
        assert!(!out.exists(), "{case}: a failed render wrote its output");
    }
}

/// Paths that name something other than a regular file: a named pipe as the pack (whose open
/// would wait for a writer forever), `/dev/zero` as the pack (which never ends), a directory as
/// the pack, a pipe as a mesh. Each is refused at once, exit 1, naming what it is; the command
/// runs under `timeout` so a regression fails instead of hanging the suite.
#[test]
fn pipes_devices_and_directories_are_refused_where_a_file_is_expected() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    let fifo = fifo.to_string_lossy().into_owned();
    let out = dir.path().join("out");
    let out_arg = out.to_string_lossy().into_owned();
    let run = |args: &[&str]| {
        Command::new("timeout").arg("60").arg(bin()).args(args).output().expect("run downpour under timeout")
    };
    let scene = "scenes/test_plane/scene.toml";
    let mut cases: Vec<(Vec<&str>, String)> = vec![
        (vec!["render", scene, "--pack", "/dev/zero", "--out", &out_arg], "it is a device, not a regular file".into()),
        (vec!["inspect", "/dev/zero"], "it is a device, not a regular file".into()),
        (vec!["render", scene, "--pack", "scenes", "--out", &out_arg], "it is a directory, not a regular file".into()),
    ];
    if made {
        cases.push((
            vec!["render", scene, "--pack", &fifo, "--out", &out_arg],
            "it is a named pipe (FIFO), not a regular file".into(),
        ));
    }
    for (args, needle) in &cases {
        let output = run(args);
        let stderr = stderr_of(&output);
        assert_eq!(output.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(needle.as_str()), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?} wrote its output");
    }
    if made {
        // A pipe as a mesh: a copy of the plane's scene whose `meshes/plane.obj` is a pipe.
        let plane = common::repo().join("scenes/test_plane");
        let copy = dir.path().join("plane");
        fs::create_dir_all(copy.join("meshes")).unwrap();
        fs::create_dir_all(copy.join("lightmaps")).unwrap();
        for entry in fs::read_dir(plane.join("lightmaps")).unwrap() {
            let path = entry.unwrap().path();
            fs::copy(&path, copy.join("lightmaps").join(path.file_name().unwrap())).unwrap();
        }
        assert!(Command::new("mkfifo").arg(copy.join("meshes/plane.obj")).status().unwrap().success());
        let scene = copy.join("scene.toml");
        fs::copy(plane.join("scene.toml"), &scene).unwrap();
        let output = run(&["render", &scene.to_string_lossy(), "--out", &out_arg]);
        let stderr = stderr_of(&output);
        assert_eq!(output.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains("it is a named pipe (FIFO), not a regular file"), "{stderr}");
        assert!(!out.exists());
    }
}

/// The device-memory budget is enforced, not only reported: a render whose meshes and
/// textures would take the device past `--memory-budget` (the scene's `memory_budget_mb` for
/// this render) fails before the allocation that would pass it, naming the largest holders;
/// exit 1, nothing written.
#[test]
fn the_memory_budget_refuses_an_allocation_past_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out_arg = out.to_string_lossy().into_owned();
    // The corner at a small size holds 21 MiB: its targets and buffers (15.6 MiB, the frame's
    // check counting 12.2 MiB of targets) fit in 16 MiB, its textures, lightmaps and meshes do not.
    let output = render(
        &["scenes/toyshop", "--size", "64x36", "--frames", "1", "--memory-budget", "16", "--out", &out_arg],
        &[],
    );
    let stderr = stderr_of(&output);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("which would take the render past its budget of 16777216 bytes (16.0 MiB)"), "{stderr}");
    assert!(stderr.contains("are held already, the most by `"), "{stderr}");
    assert!(stderr.contains("raise `memory_budget_mb`"), "{stderr}");
    assert!(!out.exists(), "a refused render wrote its output");
    // Below the frame's own targets, the frame's check refuses first, at the effect's target.
    let output =
        render(&["scenes/toyshop", "--size", "64x36", "--frames", "1", "--memory-budget", "2", "--out", &out_arg], &[]);
    let stderr = stderr_of(&output);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("over the scene's budget of 2097152 bytes (2.0 MiB)"), "{stderr}");
}

/// A shot is the frame at its time of a render from the start: `--shot drops` (frame 3 of the
/// rain scene, whose drops and splashes move from frame 0) writes `drops.png` alone, byte for
/// byte the `frame_0003.png` of a four-frame render, and no other frame or report. An unknown
/// shot, or `--shot` with `--frames`, exits 1 and writes nothing.
#[test]
fn a_shot_is_its_frame_of_a_render_from_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let (frames, shot) = (dir.path().join("frames"), dir.path().join("shot"));
    let arg = |p: &Path| p.to_string_lossy().into_owned();
    let size = ["--size", "96x54"];
    let plain = render(&[&["scenes/rain", "--frames", "4", "--out", &arg(&frames)][..], &size].concat(), &[]);
    assert!(plain.status.success(), "{}", stderr_of(&plain));
    let one = render(&[&["scenes/rain", "--shot", "drops", "--out", &arg(&shot)][..], &size].concat(), &[]);
    assert!(one.status.success(), "{}", stderr_of(&one));
    let written: Vec<String> =
        fs::read_dir(&shot).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(written, ["drops.png"], "a shot writes its image alone");
    let expected = fs::read(frames.join("frame_0003.png")).unwrap();
    assert!(fs::read(shot.join("drops.png")).unwrap() == expected, "the shot differs from frame 3 of the render");
    assert_ne!(fs::read(frames.join("frame_0000.png")).unwrap(), expected, "the rain does not move: a weak test");

    let out = dir.path().join("none");
    let unknown = render(&["scenes/rain", "--shot", "drop", "--out", &arg(&out)], &[]);
    assert_user_error(&unknown, &out, &["scene `rain` has no shot `drop`", "did you mean `drops`?"]);
    let both = render(&["scenes/rain", "--shot", "drops", "--frames", "2", "--out", &arg(&out)], &[]);
    assert_user_error(&both, &out, &["the argument '--shot <NAME>' cannot be used with '--frames <FRAMES>'"]);
}

/// The ToyShop corner at 1920×1080, every effect on, fits the budget of 128 MB of
/// device memory (half the chapter's 240 MB), and its block-compressed textures take less than
/// RGBA8 would. One frame on lavapipe: a few seconds.
#[test]
fn the_corner_at_1080p_holds_under_128_mb() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out_arg = out.to_string_lossy().into_owned();
    let output = render(&["scenes/toyshop", "--size", "1920x1080", "--frames", "1", "--out", &out_arg], &[]);
    assert!(output.status.success(), "{}", stderr_of(&output));
    let report: serde_json::Value = serde_json::from_slice(&fs::read(out.join("report.json")).unwrap()).unwrap();
    let memory = &report["memory"];
    let total = finite_non_negative(&memory["total"], "memory.total");
    assert!(total < 128e6, "the corner at 1080p holds {:.1} MB: {memory}", total / 1e6);
    let textures = &report["textures"];
    let rgba8: f64 = textures["formats"]
        .as_array()
        .expect("textures by format")
        .iter()
        .map(|f| finite_non_negative(&f["rgba8_bytes"], "rgba8_bytes"))
        .sum();
    let bytes = finite_non_negative(&textures["bytes"], "textures.bytes");
    assert!(textures["block_compressed"].as_u64() > Some(0), "no texture is block-compressed: {textures}");
    assert!(bytes < 0.75 * rgba8, "textures take {bytes} bytes, {rgba8} as RGBA8");
}

/// A pack whose SPIR-V was altered and whose hashes and checksum were recomputed (what a pack
/// from elsewhere may be) passes `inspect`'s structural checks, but no module reaches the
/// driver before `spirv-val` has passed it: the render exits 1 naming the pipeline and the
/// validator's complaint, and writes nothing.
#[test]
fn altered_spirv_with_a_recomputed_checksum_is_refused_before_the_driver_sees_it() {
    let dir = tempfile::tempdir().unwrap();
    let pack_path = plane_pack(dir.path());
    let mut pack = downpour_dsl::pack::Pack::read(Path::new(&pack_path)).unwrap();
    // Every module's first OpTypeFloat (opcode 22) becomes a 33-bit float: structurally sound,
    // invalid SPIR-V.
    let mut altered = 0;
    for (words, hash) in pack.modules.iter_mut().zip(pack.module_hashes.iter_mut()) {
        let mut at = 5;
        while at < words.len() {
            let (count, opcode) = ((words[at] >> 16) as usize, words[at] & 0xffff);
            if opcode == 22 && count == 3 {
                words[at + 2] = 33;
                altered += 1;
                break;
            }
            at += count.max(1);
        }
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        *hash = *blake3::hash(&bytes).as_bytes();
    }
    assert!(altered > 0, "no module declares a float");
    let bad = dir.path().join("altered.pack");
    fs::write(&bad, pack.to_bytes()).unwrap();
    let inspect = Command::new(bin()).arg("inspect").arg(&bad).output().unwrap();
    assert!(inspect.status.success(), "the altered pack is structurally sound: {}", stderr_of(&inspect));
    let out = dir.path().join("out");
    let args =
        ["scenes/test_plane", "--pack", bad.to_str().unwrap(), "--size", "32x18", "--out", out.to_str().unwrap()];
    assert_user_error(&render(&args, &[]), &out, &["is not valid: spirv-val", "rebuild it"]);
}
