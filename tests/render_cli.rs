//! `downpour render` from the outside: the acceptance render of the ToyShop corner (three
//! 320×180 PNGs and a `report.json` with finite, non-negative per-pass timings and memory by
//! category, on the validating device), and the bad inputs a user can give it, each of which
//! exits 1 with a message that says what is wrong (and where, when it is in a file) and
//! writes nothing.

mod common;

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use common::bin;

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
    assert_eq!(pngs, ["frame_0000.png", "frame_0001.png", "frame_0002.png"]);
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
    for pass in ["shadow", "main"] {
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
            "test_shadow/scene.toml:",
            "material `wet_pavement`",
            "shadows = pcf_rotated",
            "object `plane`",
            "pass `main`",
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
