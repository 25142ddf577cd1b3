//! Leaving out what a scene does not need: `build --scene` compiles exactly the permutations
//! the scene can reach, each with its reasons; a pack built for one scene is refused, with
//! what is missing and who needs it, by a scene that needs more. The permutation list of every
//! committed scene is snapshot-tested under `tests/snapshots/scenes/`, and its resolved frame
//! graph under `tests/snapshots/graphs/`.

mod common;

use std::collections::BTreeSet;
use std::fs;
use std::sync::Arc;

use common::{blessing, repo};
use downpour_dsl::build::{self, Library, LibraryPaths, Plan};
use downpour_dsl::pack::Pack;
use downpour_dsl::reach;
use downpour_dsl::scene::{Scene, SceneValue};
use downpour_dsl::scene_parse::{load_scene, parse_scene};
use downpour_dsl::SourceFile;

fn library() -> Library {
    build::load_library(&LibraryPaths::in_repository(&repo())).expect("the library is valid")
}

fn scene(name: &str) -> Scene {
    load_scene(&repo().join("scenes").join(name).join("scene.toml")).expect("the scene is valid")
}

/// A scene from text, resolved as if it lived in `scenes/toyshop/` (its meshes and lightmaps).
fn scene_from(text: &str) -> Scene {
    let root = repo().join("scenes/toyshop");
    let file = Arc::new(SourceFile::new("inline.toml", root.join("inline.toml"), text));
    parse_scene(file, root).expect("the inline scene is valid")
}

fn keys(plan: &Plan) -> BTreeSet<String> {
    plan.permutations.iter().map(|p| format!("{} {}", plan.library.materials[p.material].name, p.key)).collect()
}

fn materials_of(plan: &Plan) -> BTreeSet<String> {
    plan.permutations.iter().map(|p| plan.library.materials[p.material].name.clone()).collect()
}

#[test]
fn a_scene_without_puddles_builds_no_water_permutation() {
    for name in ["test_plane", "test_shadow", "test_lightning"] {
        let s = scene(name);
        assert!(!s.enables("water"), "{name} has no ripples");
        let plan = build::plan_for_scene(library(), &s, 1000).unwrap();
        let water: Vec<String> = materials_of(&plan).into_iter().filter(|m| m.starts_with("water")).collect();
        assert!(water.is_empty(), "{name} builds water permutations: {water:?}");
    }
    // The toyshop turns ripples on, and gets the simulation's materials.
    let plan = build::plan_for_scene(library(), &scene("toyshop"), 1000).unwrap();
    assert!(materials_of(&plan).iter().any(|m| m.starts_with("water")));
}

const ONE_OBJECT: &str = r#"
[scene]
name = "one_material"
resolution = [64, 36]

[camera]
fov = 50
[[camera.keys]]
time = 0.0
position = [0.0, 2.0, -5.0]
target = [0.0, 0.0, 0.0]

[[objects]]
name = "street"
mesh = "meshes/road.obj"
material = "wet_pavement"
features = { shadows = "pcf_fixed", fog = true }
switchable = ["lightning", "puddles"]

[[lights]]
kind = "directional"
shadow = true
direction = [0.3, -1.0, 0.2]

[effects.street]
shadows = true

[effects.tonemap]
"#;

#[test]
fn one_material_builds_exactly_what_its_axis_arithmetic_predicts() {
    let lib = library();
    let s = scene_from(ONE_OBJECT);
    let m = lib.materials.iter().find(|m| m.name == "wet_pavement").unwrap().clone();
    // Per pass the scene's effects draw (the street's main and shadow passes; no effect draws
    // the reflection pass yet): the product of the sizes of the switchable axes that apply.
    let mut predicted = 0;
    for pass in m.passes.iter().filter(|p| p.name() != "reflection") {
        let mut n = 1;
        for axis in m.axes.iter().filter(|a| a.applies_to(*pass)) {
            if s.objects[0].switchable.contains(&axis.name) {
                n *= axis.values.len();
            }
        }
        predicted += n;
    }
    let plan = build::plan_for_scene(lib, &s, 1000).unwrap();
    let ours = plan.permutations.iter().filter(|p| plan.library.materials[p.material].name == "wet_pavement").count();
    assert_eq!(ours, predicted, "wet_pavement permutations");
    // lightning ×3 · puddles ×2 in main, one depth permutation.
    assert_eq!(predicted, 3 * 2 + 1);
    // The rest is the tone-map effect's material, nothing else.
    assert_eq!(materials_of(&plan), ["tonemap".to_string(), "wet_pavement".to_string()].into_iter().collect());
}

#[test]
fn removing_an_object_removes_what_only_it_needed() {
    let full = scene("toyshop");
    let full_plan = build::plan_for_scene(library(), &full, 1000).unwrap();
    let full_keys = keys(&full_plan);
    for victim in 0..full.objects.len() {
        let mut less = full.clone();
        let removed = less.objects.remove(victim);
        // What followed it (the taxi's cube map) takes its parameter's default.
        for e in &mut less.effects {
            e.params.retain(|(_, v, _)| !matches!(v, SceneValue::Follow { object, .. } if *object == removed.name));
        }
        let plan = build::plan_for_scene(library(), &less, 1000).unwrap();
        let less_keys = keys(&plan);
        let only_it: BTreeSet<String> = full_plan
            .permutations
            .iter()
            .filter(|p| p.reasons.iter().all(|r| r.starts_with(&format!("object `{}` ", removed.name))))
            .map(|p| format!("{} {}", full_plan.library.materials[p.material].name, p.key))
            .collect();
        let gone: BTreeSet<String> = full_keys.difference(&less_keys).cloned().collect();
        assert!(gone.is_superset(&only_it), "removing `{}`: {gone:?} lacks some of {only_it:?}", removed.name);
        // Beyond its own: the effect passes whose only reader it was (a pass that makes what no
        // remaining object samples is culled, and its materials with it).
        let by_effects: BTreeSet<String> = full_plan
            .permutations
            .iter()
            .filter(|p| p.reasons.iter().all(|r| r.starts_with("effect pass")))
            .map(|p| format!("{} {}", full_plan.library.materials[p.material].name, p.key))
            .collect();
        for extra in gone.difference(&only_it) {
            assert!(
                by_effects.contains(extra),
                "removing `{}` removed {extra}, which it did not need alone",
                removed.name
            );
        }
        if removed.name == "road" {
            // The road is the only object with puddles: the ripple simulation goes with it.
            assert!(gone.iter().any(|k| k.starts_with("water_ripples ")), "removing the road keeps the ripples");
        }
        assert!(less_keys.is_subset(&full_keys));
    }
}

#[test]
fn a_pack_for_a_smaller_scene_is_refused_by_a_bigger_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("test_plane.pack");
    let options =
        build::BuildOptions { out: out.clone(), cache: None, jobs: 2, pack_budget: 1000, progress: &|_, _| {} };
    build::build_scene_pack(&LibraryPaths::in_repository(&repo()), &scene("test_plane"), &options).unwrap();
    let pack = Pack::read(&out).unwrap();
    let lib = library();
    reach::check_pack(&scene("test_plane"), &lib, &pack, "test_plane.pack").expect("a scene's own pack is enough");
    let err = reach::check_pack(&scene("test_shadow"), &lib, &pack, "test_plane.pack").unwrap_err();
    let text = err.render();
    assert!(text.contains("pack test_plane.pack has no permutation"), "{text}");
    assert!(text.contains(" pass depth"), "names the pass: {text}");
    assert!(text.contains("needed by object `"), "names the object: {text}");
    assert!(text.contains("downpour build --scene"), "says how to fix it: {text}");
    // Every missing permutation is reported, at the line of the object that needs it.
    let missing = reach::reachable(&scene("test_shadow"), &lib)
        .unwrap()
        .iter()
        .filter(|n| pack.permutation(n.key).is_none())
        .count();
    assert_eq!(err.len(), missing);
    assert!(err.0.iter().all(|d| d.location().is_some_and(|l| l.contains("scene.toml:"))));
}

/// One line per permutation of each committed scene, with why it is there.
#[test]
fn scene_permutation_lists_match_snapshots() {
    let dir = repo().join("tests/snapshots/scenes");
    let mut names: Vec<String> = fs::read_dir(repo().join("scenes"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.path().join("scene.toml").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.len() >= 4);
    for name in names {
        let plan = build::plan_for_scene(library(), &scene(&name), 1000).unwrap();
        let mut text = format!("# scene {name}: {} permutations of {} in the library\n", plan.permutations.len(), {
            let lib = library();
            build::count_library(&lib, u64::MAX).unwrap().total
        });
        for p in &plan.permutations {
            let m = &plan.library.materials[p.material];
            let axes: Vec<String> = p.permutation.live_axes(m).iter().map(|(a, v)| format!("{a}={v}")).collect();
            text.push_str(&format!(
                "{} {} {} {} <- {}\n",
                p.key,
                m.name,
                p.permutation.pass.name(),
                axes.join(" "),
                p.reasons.join("; ")
            ));
        }
        // The resolved frame graph beside it: passes in order, resources, what was culled.
        let frame = downpour_dsl::reach::resolve_frame(&scene(&name), &library()).unwrap();
        let graph = format!("# scene {name}: the frame graph its effects resolve to\n{}", frame.describe());
        let graph_path = repo().join("tests/snapshots/graphs").join(format!("{name}.txt"));
        let path = dir.join(format!("{name}.txt"));
        if blessing() {
            fs::create_dir_all(&dir).unwrap();
            fs::write(&path, &text).unwrap();
            fs::create_dir_all(graph_path.parent().unwrap()).unwrap();
            fs::write(&graph_path, &graph).unwrap();
            continue;
        }
        let expected_graph = fs::read_to_string(&graph_path).unwrap_or_default();
        assert!(
            expected_graph == graph,
            "the frame graph of scene {name} changed; accept with DOWNPOUR_BLESS=1 cargo test --test scene_pruning\n\
             --- expected\n{expected_graph}\n--- actual\n{graph}"
        );
        let expected = fs::read_to_string(&path).unwrap_or_default();
        assert!(
            expected == text,
            "the permutations of scene {name} changed; accept with DOWNPOUR_BLESS=1 cargo test --test scene_pruning\n\
             --- expected\n{expected}\n--- actual\n{text}"
        );
    }
}

/// The scene's `[water]` integrator picks the ripple permutations: Crank–Nicolson needs its
/// three phases (right-hand side, Jacobi sweep, finish), leapfrog its single step.
#[test]
fn the_water_integrator_selects_the_ripple_permutations() {
    let text = |integrator: &str| {
        format!(
            "{ONE_OBJECT}\n[effects.water]\n\n[water]\nintegrator = \"{integrator}\"\nsize = 64\nspacing = 0.05\n\
             wave_speed = 0.5\ndamping = 0.5\njacobi_sweeps = 8\n"
        )
    };
    let phases = |integrator: &str| -> BTreeSet<String> {
        let plan = build::plan_for_scene(library(), &scene_from(&text(integrator)), 1000).unwrap();
        plan.permutations
            .iter()
            .filter(|p| plan.library.materials[p.material].name == "water_ripples")
            .map(|p| {
                let m = &plan.library.materials[p.material];
                let axes = p.permutation.live_axes(m);
                assert!(axes.contains(&("integrator", integrator.to_string())), "{axes:?}");
                axes.iter().find(|(a, _)| *a == "phase").map(|(_, v)| v.clone()).unwrap_or_default()
            })
            .collect()
    };
    assert_eq!(phases("leapfrog"), ["step".to_string()].into_iter().collect());
    assert_eq!(
        phases("crank_nicolson"),
        ["cn_finish", "cn_jacobi", "cn_rhs"].into_iter().map(str::to_string).collect()
    );
}

/// A fullscreen pass's `features` pick the axis values of its material's permutation, and
/// pruning reaches that permutation and no other.
#[test]
fn a_pass_reaches_the_axis_values_its_features_name() {
    let mut lib = library();
    let text = r#"
[effect]
stage = "display"

[targets.final]
format = "rgba8_srgb"
output = true

[[passes]]
name = "film"
kind = "fullscreen"
material = "tonemap"
features = { curve = "per_channel" }
inputs = { hdr_color = "hdr" }
writes = ["final"]
"#;
    let file = Arc::new(SourceFile::new("graded.effect.toml", "graded.effect.toml", text));
    lib.effects.push(downpour_dsl::effect_parse::parse_effect(file).expect("the effect is valid"));
    let s = scene_from(&format!(
        "{}\n[effects.street]\nshadows = false\n\n[effects.graded]\n",
        fs::read_to_string(repo().join("scenes/test_plane/scene.toml"))
            .unwrap()
            .split("\n[effects.")
            .next()
            .unwrap()
            .replace("meshes/", "../test_plane/meshes/")
            .replace("lightmaps/", "../test_plane/lightmaps/")
            .replacen("[scene]\n", "[scene]\nroot = \"..\"\n", 1)
    ));
    let plan = build::plan_for_scene(lib, &s, 1000).unwrap();
    let tonemaps: Vec<String> = plan
        .permutations
        .iter()
        .filter(|p| plan.library.materials[p.material].name == "tonemap")
        .map(|p| {
            let m = &plan.library.materials[p.material];
            p.permutation.live_axes(m).iter().map(|(a, v)| format!("{a}={v}")).collect::<Vec<_>>().join(" ")
        })
        .collect();
    assert_eq!(tonemaps.len(), 1, "{tonemaps:?}");
    assert!(tonemaps[0].contains("curve=per_channel"), "{tonemaps:?}");
}
