//! `downpour render` and the scene's `[water]`: settings the stability planner cannot make
//! stable at the scene's frame rate (leapfrog past the substep cap, explicit Euler without
//! `allow_euler`) exit 1 before the first frame with `r`, the limit and the growth per step,
//! pointing at the `[water]` table; settings that need substeps render, and `report.json`
//! says how many; an `allow_euler` run that grows renders with a warning on stderr and in the
//! report.

mod common;

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use common::{bin, repo};
use downpour_dsl::stability::{plan_substeps, Integrator, StepRequest};

/// `scenes/test_plane` with puddles and ripples on and `water` as its `[water]` table, in `dir`.
fn water_scene(dir: &Path, water: &str) -> String {
    let plane = repo().join("scenes/test_plane");
    for folder in ["meshes", "lightmaps"] {
        fs::create_dir_all(dir.join(folder)).expect("create folder");
        for entry in fs::read_dir(plane.join(folder)).expect("read folder") {
            let path = entry.expect("entry").path();
            fs::copy(&path, dir.join(folder).join(path.file_name().expect("name"))).expect("copy");
        }
    }
    let text = fs::read_to_string(plane.join("scene.toml")).expect("read test_plane");
    let text = text.replace("puddles = false", "puddles = true");
    let text = format!("{text}[effects.water]\n\n[water]\n{water}\n");
    let path = dir.join("scene.toml");
    fs::write(&path, text).expect("write scene");
    path.to_string_lossy().into_owned()
}

fn render(scene: &str, out: &Path) -> Output {
    Command::new(bin())
        .args(["render", scene, "--frames", "2", "--size", "64x36", "--validate", "--out"])
        .arg(out)
        .output()
        .expect("run downpour render")
}

fn assert_refused(output: &Output, out: &Path, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "exit code; stderr:\n{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "stderr lacks `{needle}`:\n{stderr}");
    }
    assert!(!out.exists(), "{} was created by a refused render", out.display());
}

#[test]
fn unstable_water_is_refused_with_the_stability_number() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    // 30 frames per second: r = 100 · (1/30) / 0.01 = 333, which 64 substeps cannot bring
    // under leapfrog's limit.
    let scene = water_scene(dir.path(), "integrator = \"leapfrog\"\nwave_speed = 100\nspacing = 0.01\ndamping = 0");
    let line = fs::read_to_string(&scene).unwrap().lines().position(|l| l == "[water]").unwrap() + 1;
    assert_refused(
        &render(&scene, &out),
        &out,
        &[
            &format!("scene.toml:{line}:"),
            "cannot run at 30 frames per second",
            "leapfrog cannot be made stable in 64 substeps",
            "r = c·dt/dx = 333.3333",
            "against the limit 0.7071",
            "growth",
        ],
    );

    let scene = water_scene(dir.path(), "integrator = \"euler\"\nwave_speed = 0.5\nspacing = 0.04");
    assert_refused(
        &render(&scene, &out),
        &out,
        &[
            "explicit Euler is refused unless `allow_euler = true`",
            "r = c·dt/dx = 0.4167",
            "even 64 substeps give r = 0.0065 (growth 1.000000 per step), above 0.9 x its stable limit \
             sqrt(damping·dt / 8) = 0.0072",
        ],
    );
}

#[test]
fn water_that_needs_substeps_renders_and_reports_them() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    let scene = water_scene(
        dir.path(),
        "integrator = \"leapfrog\"\nsize = 64\nwave_speed = 2.0\nspacing = 0.04\ndamping = 0.5\ndrops_per_second = 60",
    );
    let output = render(&scene, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "exit {:?}:\n{stderr}", output.status.code());
    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("report.json")).expect("report.json")).expect("JSON");
    let effects = report["effects"].as_array().expect("effects");
    let effect = effects.iter().find(|e| e["name"] == "water").expect("the water effect's report");
    assert_eq!(effect["checks"][0]["check"].as_str(), Some("wave_equation"), "{effect}");
    let water = &effect["checks"][0]["figures"];
    let expected = plan_substeps(&StepRequest::new(Integrator::Leapfrog, 2.0, 0.04, 1.0 / 30.0, 0.5)).unwrap();
    assert!(expected.substeps > 1, "{expected:?}");
    assert_eq!(water["substeps_per_frame"].as_u64(), Some(u64::from(expected.substeps)), "{water}");
    assert_eq!(water["integrator"].as_str(), Some("leapfrog"));
    let (r, limit) = (water["r"].as_f64().unwrap(), water["limit"].as_f64().unwrap());
    assert!(r <= limit && water["frame_r"].as_f64().unwrap() > limit, "{water}");
    let ms = effect["gpu_ms_median"].as_f64().unwrap();
    assert!(ms.is_finite() && ms >= 0.0, "{effect}");
    let markdown = fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(markdown.contains(&format!("{} substeps per frame", expected.substeps)), "{markdown}");
    assert_eq!(report["validation_messages"].as_u64(), Some(0));
}

#[test]
fn an_allowed_euler_run_that_grows_is_flagged_on_stderr_and_in_the_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("out");
    // Undamped explicit Euler: some mode grows at every substep; `allow_euler` runs it anyway.
    let scene = water_scene(
        dir.path(),
        "integrator = \"euler\"\nsize = 32\nwave_speed = 0.5\nspacing = 0.04\ndamping = 0\nallow_euler = true",
    );
    let output = render(&scene, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "exit {:?}:\n{stderr}", output.status.code());
    assert!(
        stderr.contains("warning: water: the [water] lattice is unstable and runs only because `allow_euler = true`"),
        "{stderr}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("report.json")).expect("report.json")).expect("JSON");
    let effect = report["effects"].as_array().unwrap().iter().find(|e| e["name"] == "water").unwrap().clone();
    let check = &effect["checks"][0];
    assert_eq!(check["figures"]["unstable"].as_bool(), Some(true), "{check}");
    assert_eq!(check["warnings"].as_array().map(Vec::len), Some(1), "{check}");
    let markdown = fs::read_to_string(out.join("report.md")).expect("report.md");
    assert!(markdown.contains("(UNSTABLE: allow_euler)") && markdown.contains("**Warning**"), "{markdown}");

    // A stable lattice warns of nothing.
    let out = dir.path().join("out_stable");
    let scene = water_scene(dir.path(), "integrator = \"leapfrog\"\nsize = 32");
    let output = render(&scene, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success() && !stderr.contains("warning:"), "{stderr}");
}
