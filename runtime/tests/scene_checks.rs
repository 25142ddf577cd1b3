//! Before the first frame the renderer checks that the pack holds every permutation the scene
//! binds; a missing one is a user error naming the material, the axis values, the object and
//! the pass.

mod common;
mod support;

use std::sync::Arc;

use downpour_runtime::render::{render_on, RenderError, RenderOptions};

#[test]
fn a_permutation_missing_from_the_pack_names_material_axes_object_and_pass() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut pack = support::library_pack(dir.path());
    let mut scene = support::street_scene(dir.path(), "missing");
    scene.objects[0].features.push(("fog".into(), "false".into()));
    // A pack built without the unfogged pavement.
    pack.manifest.permutations.retain(|p| {
        !(p.material == "wet_pavement" && p.pass == "main" && p.axes.iter().any(|(a, v)| a == "fog" && v == "false"))
    });
    let device = common::validating_device();
    let err = render_on(&device, &scene, Arc::new(pack), &RenderOptions::default()).err().expect("an error");
    assert!(err.is_user_error());
    let RenderError::MissingPermutation { material, pass, axes, object, .. } = &err else { panic!("{err}") };
    assert_eq!((material.as_str(), pass.as_str(), object.as_str()), ("wet_pavement", "main", "street"));
    assert!(axes.contains("fog = false") && axes.contains("lightning = both"), "{axes}");
    common::finish(device);
}

#[test]
fn an_unknown_feature_value_is_a_user_error_at_the_object() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pack = Arc::new(support::library_pack(dir.path()));
    let mut scene = support::street_scene(dir.path(), "bad_feature");
    scene.objects[1].features = vec![("wet".into(), "soaking".into())];
    scene.objects[1].span = 3..9;
    let device = common::validating_device();
    let err = render_on(&device, &scene, pack, &RenderOptions::default()).err().expect("an error");
    assert!(err.is_user_error());
    assert_eq!(err.span(), Some(3..9));
    assert!(err.to_string().contains("soaking") && err.to_string().contains("brick block"), "{err}");
    common::finish(device);
}
